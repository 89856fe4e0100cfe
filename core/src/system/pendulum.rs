//! A torque-limited double pendulum in a vertical plane with obstacles.
//!
//! ## State, conventions, controls
//!
//! State `(θ1, ω1, θ2, ω2)`, control `(u1, u2)`:
//!
//! * `θ1`, `θ2` are the **absolute** angles of the two links, measured from
//!   the **downward** vertical, counter-clockwise positive, wrapped into
//!   `[-π, π)`; `θ = 0` hangs down, `θ = ±π` points up. `ω1`, `ω2` are their
//!   rates (rad/s).
//! * The pivot (the shoulder) is fixed at `pivot` (default the world origin);
//!   link `i` points along `e(θ_i) = (sin θ_i, −cos θ_i)`, so
//!   `elbow = pivot + L1 e(θ1)`, `tip = elbow + L2 e(θ2)` and the **tip
//!   height** is `pivot_y − L1 cos θ1 − L2 cos θ2` (world y, up positive).
//! * `u1` is the shoulder torque (on link 1, against the world) and `u2` the
//!   elbow torque (on link 2, against link 1), bounded by `|u_i| ≤ torque_i_max`.
//! * Both rates are bounded, `|ω_i| ≤ velocity_max`: a state constraint that
//!   validity enforces (see *Validity*).
//!
//! ## Two models
//!
//! [`PendulumModel::Coupled`] (the default) is the real rigid-body dynamics
//! with **point masses** `m1`, `m2` at the ends of massless links (at the
//! elbow and at the tip). Its Lagrangian `T − V` with
//! `T = ½ (m1 + m2) L1² ω1² + ½ m2 L2² ω2² + m2 L1 L2 cos(θ1 − θ2) ω1 ω2` and
//! `V = −(m1 + m2) g L1 cos θ1 − m2 g L2 cos θ2` gives
//!
//! ```text
//! M(q) q̈ + C(q, q̇) q̇ + G(q) = Q
//! M = [(m1 + m2) L1²           m2 L1 L2 cos Δ]     Δ = θ1 − θ2
//!     [m2 L1 L2 cos Δ          m2 L2²        ]
//! C = [0                       m2 L1 L2 sin Δ ω2]
//!     [−m2 L1 L2 sin Δ ω1      0                ]
//! G = [(m1 + m2) g L1 sin θ1,  m2 g L2 sin θ2]
//! Q = [u1 − u2 + d1 − d2,      u2 + d2],   d1 = −b ω1,  d2 = −b (ω2 − ω1)
//! ```
//!
//! (`Q` are the generalised forces of the joint torques in absolute angles;
//! `b` is an optional viscous joint damping, default 0.) `det M =
//! m2 L1² L2² (m1 + m2 sin² Δ) > 0`, so `q̈ = M⁻¹ (Q − C q̇ − G)` is always defined.
//!
//! [`PendulumModel::Paper`] is the simplified, decoupled model of the L4KDE
//! paper, each link an independent pendulum driven by its own torque:
//! `ω̇_i = u_i / (m_i L_i²) − g sin θ_i / L_i` (the paper writes one mass
//! `m`; here it is `m_i`, equal by default), plus `− b ω_i / (m_i L_i²)`
//! when `damping` is set.
//!
//! ## Integration
//!
//! [`System::step`] integrates `dt` with classical RK4 ([`rk4`]) in
//! `n = ⌈dt / max_substep⌉` equal substeps (default `max_substep = 0.01` s:
//! a 0.05 s propagation step is five RK4 steps). The energy of the
//! undamped, unforced coupled model then drifts by less than 10⁻³ of
//! `(m1 + m2) g (L1 + L2)` over 20 s (tested).
//!
//! ## Validity, and why the swept check is conservative
//!
//! A state is valid when it is finite, within the velocity bound, and both
//! links – segments thickened by `link_radius` – touch no obstacle. The
//! world's *bounds* are not checked: they only frame the picture (the pivot
//! is usually the origin at the centre of the world).
//!
//! Between two consecutive integration states `a` and `b`, `h` seconds
//! apart, [`System::transition_valid`] proves two things.
//!
//! 1. **The velocity bound holds throughout.** Let `α_i` bound `|ω̇_i|` over
//!    every state with `|ω| ≤ velocity_max` and every admissible torque
//!    ([`DoublePendulum::acceleration_bound`], computed from the parameters
//!    with `|sin|, |cos| ≤ 1`, `det M ≥ m1 m2 L1² L2²` and the Coriolis terms
//!    at full speed). Call `s(x) = min_i (ω_max − |ω_i|) / α_i` the *slack
//!    time* of a state. Leaving the velocity box forwards from `a` takes at
//!    least `s(a)` (the rates are `α`-Lipschitz while inside), and backwards
//!    from `b` at least `s(b)`; so if `s(a) + s(b) ≥ h` the motion cannot
//!    leave the box anywhere in between. This is slightly conservative near
//!    the bound: a piece whose two ends are both within `α h / 2` of
//!    `velocity_max` is refused.
//! 2. **The swept links miss every obstacle.** Inside the box `|ω̇_i| ≤ α_i`,
//!    so `|ω_i(t)| ≤ min(|ω_i(a)| + α_i t, |ω_i(b)| + α_i (h − t))` and link `i`
//!    turns through at most `φ_i = min(h ω_max, h max(|ω_i(a)|, |ω_i(b)|) + α_i h² / 4)`.
//!    A point of link 1 (thickness included) moves at most
//!    `ℓ1 = (L1 + r) φ1`, a point of link 2 at most `ℓ2 = L1 φ1 + (L2 + r) φ2`.
//!    A curve of length `ℓ` from `p` to `q` stays within `ℓ / 2` of `p` or of
//!    `q` (the point at arc length `s` is within `s` of `p` and `ℓ − s` of
//!    `q`), so each swept link lies inside the union of its two end
//!    positions thickened by `ℓ_i / 2`: two capsule queries per link.
//!
//! The check is tried once over the whole step `a → b`; if it fails (the
//! bound is loose over a long step), the step is re-integrated in its RK4
//! substeps – bit-identical to [`System::step`] – and every substep is
//! checked the same way. Every motion that is accepted is therefore
//! collision free and inside the velocity bound for the *whole* time, not
//! just at the sampled states: no step can tunnel through a thin obstacle.
//!
//! ## Goal and bounds
//!
//! [`PendulumGoal`]: the tip reaches an altitude, `tip_y ≥ tip_height`
//! (the paper's red line).
//!
//! ## Time between two states: each joint a double integrator
//!
//! [`System::time_lower_bound`] is the largest over the two joints of the
//! least time a *double integrator* with the joint's limits needs, taken
//! over the turns the joint may make (the angle is only known modulo 2π).
//!
//! **Claim.** Along any valid motion of duration `T` from `a` to `b`, each
//! joint's unwrapped angle `θ(t)` and rate `ω(t) = θ̇` satisfy `|ω| ≤ w =
//! ω_max` (validity keeps the rates in the box for the whole motion, see
//! *Validity*) and `|ω̇| ≤ α_i` (inside the box, [`DoublePendulum::acceleration_bound`]).
//! The angle changes by `d = Δ + 2πk` for some integer `k`, where `Δ` is
//! the wrapped difference `θ(b) − θ(a)`. Then `T ≥ τ(d, ω(a), ω(b))`, the
//! minimum time of `ẍ = u`, `|u| ≤ α`, `|ẋ| ≤ w` from `(0, v0)` to `(d, v1)`:
//!
//! * Let `t0 = |v1 − v0| / α` and `d0 = (v0 + v1) t0 / 2`, the time and
//!   displacement of the straight change of rate. Every motion has
//!   `T ≥ t0`.
//! * Suppose `d ≥ d0` (otherwise mirror: negate `d`, `v0`, `v1`). The rate
//!   is at most `v0 + αt` (it started at `v0`), at most `v1 + α(T − t)` (it
//!   must come down to `v1`) and at most `w`, so `d = ∫ ω ≤ D(T) = ∫₀ᵀ
//!   min(v0 + αt, v1 + α(T − t), w) dt`. For `T ≥ t0` the integrand is a
//!   tent whose peak `p(T) = (v0 + v1 + αT)/2` is cut at `w`, and `D′(T) =
//!   min(p(T), w)`, which is nondecreasing: `D` is convex on `[t0, ∞)`,
//!   starts at `D(t0) = d0 ≤ d` and grows at rate `w > 0` in the end. So
//!   the least `T ≥ t0` with `D(T) ≥ d` is the larger root of `D(T) = d`:
//!   with the peak `v_p = √((2αd + v0² + v1²)/2)`, `τ = (2 v_p − v0 − v1)/α`
//!   when `v_p ≤ w`, else the profile cruises at `w`:
//!   `τ = (2w − v0 − v1)/α + (d − (2w² − v0² − v1²)/(2α)) / w`.
//! * `τ` grows with `|d − d0|` on either side of `d0` (it may jump just
//!   beyond `d0`: going forward while the rate starts and ends negative
//!   means reversing twice), so its least value over the turns `k` is at
//!   one of the candidates `Δ + 2πk` nearest `d0` on either side, which the
//!   bound evaluates (the two of them). Within a relative 10⁻⁴ of `d0`, where
//!   rounding could misplace `d`, the bound is just `t0`.
//!
//! The bound is the larger of `0.99 · max_i min_k τ` (the factor covers
//! float rounding and the RK4 integrator, whose discrete steps are not
//! exactly a continuous double integrator) and the cruder
//! `max_i max(|Δ_i| / ω_max, |ω_i(b) − ω_i(a)| / α_i)`, which `τ` already
//! dominates before the factor (`|d| ≤ wT` and `T ≥ t0`).
//!
//! The box form ([`System::time_lower_bound_box`]) is the larger of the
//! cruder form at the box's gaps and a one-sided relaxation of `τ`: going
//! forward by at least the box's smallest positive displacement `d⁺`, the
//! rate is at most `v_hi + αt` (the box's fastest start) and at most `v1 +
//! α(T − t)`, each alone bounding `T`; backward, mirrored (`box_joint_time`).
//! Both are below the point bound of every state in the box.
//!
//! ## Time to the goal: an energy argument
//!
//! [`System::goal_time_lower_bound`] bounds the time the tip needs to reach
//! the line from a state `x`, as the largest of three bounds, each of which
//! drops by at most `T` along any motion of duration `T` (so their maximum
//! is consistent):
//!
//! 1. **Rise.** The tip height changes at `ẏ = L1 sin θ1 ω1 + L2 sin θ2 ω2`,
//!    at most `(L1 + L2) ω_max`, so the rise `h − y(x)` takes at least
//!    `(h − y) / ((L1 + L2) ω_max)`.
//! 2. **Power.** Write the potential as `V = −k1 cos θ1 − k2 cos θ2`
//!    (`k1 = (m1 + m2) g L1` coupled, `m1 g L1` paper; `k2 = m2 g L2`). Any
//!    state of the goal region has mechanical energy `E ≥ V_goal`, the
//!    least potential of a configuration whose tip is on or above the line
//!    (a two-variable linear programme in `(−cos θ1, −cos θ2)`, solved by
//!    raising the link with the lower `k_i / L_i` first). The torques do
//!    work at a rate `P = u1 ω1 + u2 (ω2 − ω1)` (coupled; `u1 ω1 + u2 ω2`
//!    paper) and damping only removes energy, so
//!    `P ≤ P_max = (τ1 + 2 τ2) ω_max` (paper `(τ1 + τ2) ω_max`), and reaching
//!    the goal takes at least `(V_goal − E(x)) / P_max`.
//! 3. **Power at low speed.** By Cauchy–Schwarz in the metric of the mass
//!    matrix, `P = Qᵀ q̇ ≤ √(Qᵀ M⁻¹ Q) · √(2 T) ≤ c √(2 z)`, where `T` is
//!    the kinetic energy, `z = E − V_low ≥ T` the energy above the lowest
//!    potential `V_low = −k1 − k2`, and `c² = max |Q|² / λ_min(M)` over the
//!    torque box and all configurations (paper: `c² = Σ τ_i² / (m_i L_i²)`).
//!    Then `d√z/dt ≤ c / √2`, and the goal takes at least
//!    `√2 (√z_goal − √z(x)) / c`. This is the bound that matters when the
//!    arm starts near rest.
//!
//! The result is scaled by 0.99 to cover the integrator's energy drift and
//! float rounding. With the default parameters, from hanging at rest to a
//! line at 1.5 m it is 0.383 s (coupled) and 0.734 s (paper): far below the
//! several seconds of swinging that a torque-limited arm really needs, but
//! true.

use super::dubins::{check, ParamError};
use super::{angle_gap, interval_gap, rk4, System};
use crate::lanes::{F32x4, Lanes};
use crate::math::{angle_diff, cos, floor_lanes, sin, wrap_angle, wrap_angle_lanes};
use crate::problem::Propagation;
use crate::rng::Rng;
use crate::world::World;
use core::f32::consts::PI;

/// Which equations of motion the pendulum follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PendulumModel {
    /// The real coupled rigid-body dynamics `M q̈ + C q̇ + G = Q` (point masses).
    #[default]
    Coupled,
    /// The paper's decoupled simplification `ω̇_i = u_i / (m_i L_i²) − g sin θ_i / L_i`.
    Paper,
}

impl PendulumModel {
    /// The name used in scene files: `"coupled"` or `"paper"`.
    pub fn name(self) -> &'static str {
        match self {
            PendulumModel::Coupled => "coupled",
            PendulumModel::Paper => "paper",
        }
    }

    /// Parses [`PendulumModel::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "coupled" => Some(PendulumModel::Coupled),
            "paper" => Some(PendulumModel::Paper),
            _ => None,
        }
    }
}

/// The pendulum's parameters (SI units). Defaults: coupled model,
/// `length1 = length2 = 1`, `mass1 = mass2 = 1`, `gravity = 9.81`,
/// `damping = 0`, `torque1_max = 10`, `torque2_max = 5`,
/// `velocity_max = 8`, `pivot = [0, 0]`, `link_radius = 0.05`,
/// `max_substep = 0.01`, `velocity_weight = 0.25`.
///
/// With these torques the coupled arm cannot hold itself horizontal (that
/// takes `(m1 + m2) g L1 + m2 g L2 ≈ 29.4` N·m at the shoulder), and in the
/// paper's model the torque's reach `u / (m L²) = 10` barely exceeds gravity's
/// `g / L = 9.81`: reaching a high line needs a swing, as in the paper.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PendulumParams {
    /// The equations of motion.
    pub model: PendulumModel,
    /// `L1`, length of the upper link (pivot to elbow), m.
    pub length1: f32,
    /// `L2`, length of the lower link (elbow to tip), m.
    pub length2: f32,
    /// `m1`, the point mass at the elbow, kg.
    pub mass1: f32,
    /// `m2`, the point mass at the tip, kg.
    pub mass2: f32,
    /// `g`, gravity, m/s² (≥ 0).
    pub gravity: f32,
    /// `b`, viscous damping of each joint, N·m·s/rad (≥ 0).
    pub damping: f32,
    /// Bound on the shoulder torque `|u1|`, N·m.
    pub torque1_max: f32,
    /// Bound on the elbow torque `|u2|`, N·m.
    pub torque2_max: f32,
    /// Bound on both link rates `|ω_i|`, rad/s.
    pub velocity_max: f32,
    /// The pivot (shoulder) position in the world, m.
    pub pivot: [f32; 2],
    /// Half thickness of the links for collisions, m (0 = segments).
    pub link_radius: f32,
    /// Longest RK4 substep, s.
    pub max_substep: f32,
    /// Weight of the rate differences (rad/s) in the baseline metric
    /// (angle differences have weight 1).
    pub velocity_weight: f32,
}

impl Default for PendulumParams {
    fn default() -> Self {
        PendulumParams {
            model: PendulumModel::Coupled,
            length1: 1.0,
            length2: 1.0,
            mass1: 1.0,
            mass2: 1.0,
            gravity: 9.81,
            damping: 0.0,
            torque1_max: 10.0,
            torque2_max: 5.0,
            velocity_max: 8.0,
            pivot: [0.0, 0.0],
            link_radius: 0.05,
            max_substep: 0.01,
            velocity_weight: 0.25,
        }
    }
}

/// The goal of the pendulum: the tip at or above an altitude.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PendulumGoal {
    /// The altitude (world y) the tip must reach, m.
    pub tip_height: f32,
}

/// Most RK4 substeps of one integration step (a guard for absurd `dt`).
const MAX_SUBSTEPS: u32 = 4096;

/// Safety factor on the time-to-goal bound (integrator energy drift, rounding).
const GOAL_BOUND_SAFETY: f32 = 0.99;

/// Relative safety margin on the derived bounds, covering float rounding.
const MARGIN: f32 = 1.0 + 1e-4;

/// Safety factor on the double-integrator state-to-state bound (float
/// rounding, the RK4 integrator; module docs, *Time between two states*).
const JOINT_BOUND_SAFETY: f32 = 0.99;

/// `τ(d, v0, v1)`: the least time of `ẍ = u`, `|u| ≤ a`, `|ẋ| ≤ w` from
/// `(0, v0)` to `(d, v1)` (module docs, *Time between two states*).
#[cfg(test)]
fn joint_time(d: f32, v0: f32, v1: f32, a: f32, w: f32) -> f32 {
    joint_time_lanes(d, v0, v1, a, w)
}

/// [`joint_time`] on [`Lanes`]: the same operations in the same order,
/// its branches as selects.
#[inline(always)]
fn joint_time_lanes<V: Lanes>(d: V, v0: V, v1: V, a: V, w: V) -> V {
    let c = V::splat;
    let t0 = (v1 - v0).abs() / a;
    let d0 = c(0.5) * (v0 + v1) * t0;
    // At `d = d0` the least time is `t0`, but just above it (when the rate
    // is negative throughout) it jumps: near `d0`, where rounding could put
    // `d` on the wrong side, answer `t0`, which is always a bound.
    let near = (c(1e-4) * (c(1.0) + d0.abs())).ge((d - d0).abs());
    // Mirror so that the displacement is at least the straight change's.
    let ahead = d.ge(d0);
    let (d, v0, v1) = (
        V::select(ahead, d, -d),
        V::select(ahead, v0, -v0),
        V::select(ahead, v1, -v1),
    );
    let peak2 = max_num(c(0.5) * (c(2.0) * a * d + v0 * v0 + v1 * v1), c(0.0));
    let vp = peak2.sqrt();
    let t = V::select(
        w.ge(vp),
        (c(2.0) * vp - v0 - v1) / a,
        (c(2.0) * w - v0 - v1) / a + (d - (c(2.0) * w * w - v0 * v0 - v1 * v1) / (c(2.0) * a)) / w,
    );
    V::select(near, t0, max_num(t, t0))
}

/// `f32::max` on lanes: the larger, or the number when one is NaN.
#[inline(always)]
fn max_num<V: Lanes>(a: V, b: V) -> V {
    V::select(b.is_nan(), a, a.max(b))
}

/// `f32::min` on lanes: the smaller, or the number when one is NaN.
#[inline(always)]
fn min_num<V: Lanes>(a: V, b: V) -> V {
    V::select(b.is_nan(), a, a.min(b))
}

/// Per lane, whether `x` is finite (`|x| < ∞` is false for NaN too).
#[inline(always)]
fn finite<V: Lanes>(x: V) -> V::Mask {
    x.abs().lt(V::splat(f32::INFINITY))
}

/// The least `T` with `∫₀ᵀ min(w, v + a s) ds ≥ d` (`d ≥ 0`): a double
/// integrator starting (or, in reverse, ending) at rate `v` covers `d` no
/// sooner, whatever happens at the other end. Decreasing in `v`,
/// increasing in `d`.
fn one_sided_time(d: f32, v: f32, a: f32, w: f32) -> f32 {
    let v = v.min(w);
    let tw = (w - v) / a;
    let dw = 0.5 * (v + w) * tw;
    if d >= dw {
        tw + (d - dw) / w
    } else {
        (libm::sqrtf((v * v + 2.0 * a * d).max(0.0)) - v) / a
    }
}

/// A lower bound on the least time of one joint from any start with angle
/// in `[t_lo, t_hi]` and rate in `[v_lo, v_hi]` to angle `tb` and rate
/// `vb`: the angle must move by a displacement `d` in `[c − h, c + h] +
/// 2πk` (`c` the circular difference from the interval's centre, `h` its
/// half-width); when 0 is not among them, by at least the smallest
/// positive one `d⁺` forward or the largest negative one `d⁻` backward.
/// Forward, the rate is at most `v_hi + a t` from the start and `vb + a
/// (T − t)` toward the end, so `T ≥ max(one_sided(d⁺, v_hi),
/// one_sided(d⁺, vb))`; backward, mirrored. [`joint_time`] of any start
/// in the box, at any turn, is at least the smaller of the two.
#[allow(clippy::too_many_arguments)]
fn box_joint_time(
    t_lo: f32,
    t_hi: f32,
    v_lo: f32,
    v_hi: f32,
    tb: f32,
    vb: f32,
    a: f32,
    w: f32,
) -> f32 {
    const TAU: f32 = 2.0 * PI;
    let mid = 0.5 * (t_lo + t_hi);
    let half = 0.5 * (t_hi - t_lo) + 1e-4;
    let c = angle_diff(tb, mid);
    if c.is_nan() || half.is_nan() || c.abs() <= half {
        return 0.0;
    }
    let (d_pos, d_neg) = if c > 0.0 {
        (c - half, c + half - TAU)
    } else {
        (c - half + TAU, c + half)
    };
    if !(d_pos > 0.0 && d_neg < 0.0) {
        return 0.0;
    }
    let fwd = one_sided_time(d_pos, v_hi, a, w).max(one_sided_time(d_pos, vb, a, w));
    let back = one_sided_time(-d_neg, -v_lo, a, w).max(one_sided_time(-d_neg, -vb, a, w));
    let t = fwd.min(back);
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// The least [`joint_time`] over the turns `d = delta + 2πk`: at one of the
/// two candidates nearest the straight change's displacement `d0`, the
/// last below it and the first above it; 0 when that is not finite. On
/// [`Lanes`], branches as selects.
///
/// `k = ⌊(d0 − delta) / 2π⌋` puts `lo = delta + 2πk` at or below `d0` and
/// `lo + 2π` above it; when rounding makes `k` one too large, `lo` is the
/// first candidate above `d0` and `lo − 2π` the last below. Any other turn
/// lies 2π farther from `d0` on the same side, where `τ` is larger. (An
/// earlier form took the least of `lo − 2π`, `lo` and `lo + 2π`; this one
/// evaluates the same two that can win, and a test checks that it gives
/// that form's bits.)
#[inline(always)]
fn joint_time_over_turns<V: Lanes>(delta: V, v0: V, v1: V, a: V, w: V) -> V {
    let c = V::splat;
    let tau = c(2.0 * PI);
    let d0 = c(0.5) * (v0 + v1) * (v1 - v0).abs() / a;
    let k = floor_lanes((d0 - delta) / tau);
    let lo = delta + k * tau;
    let above = lo.gt(d0);
    let below = V::select(above, lo - tau, lo);
    let next = V::select(above, lo, lo + tau);
    let t = min_num(
        joint_time_lanes(below, v0, v1, a, w),
        joint_time_lanes(next, v0, v1, a, w),
    );
    V::select(finite(k), V::select(finite(t), t, c(0.0)), c(0.0))
}

/// The double pendulum (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoublePendulum {
    params: PendulumParams,
    /// `α_i`: bounds on `|ω̇_i|` inside the velocity box.
    accel: [f32; 2],
}

impl Default for DoublePendulum {
    fn default() -> Self {
        let params = PendulumParams::default();
        DoublePendulum {
            params,
            accel: acceleration_bounds(&params),
        }
    }
}

/// `α_i` for the parameters (see the module docs).
fn acceleration_bounds(p: &PendulumParams) -> [f32; 2] {
    let (l1, l2, m1, m2, g, b, w) = (
        p.length1,
        p.length2,
        p.mass1,
        p.mass2,
        p.gravity,
        p.damping,
        p.velocity_max,
    );
    let a = match p.model {
        PendulumModel::Paper => [
            (p.torque1_max + b * w) / (m1 * l1 * l1) + g / l1,
            (p.torque2_max + b * w) / (m2 * l2 * l2) + g / l2,
        ],
        PendulumModel::Coupled => {
            let cor = m2 * l1 * l2 * w * w;
            let r1 = p.torque1_max + p.torque2_max + 3.0 * b * w + cor + (m1 + m2) * g * l1;
            let r2 = p.torque2_max + 2.0 * b * w + cor + m2 * g * l2;
            [
                (l2 * r1 + l1 * r2) / (m1 * l1 * l1 * l2),
                (m2 * l2 * r1 + (m1 + m2) * l1 * r2) / (m1 * m2 * l1 * l2 * l2),
            ]
        }
    };
    [a[0] * MARGIN, a[1] * MARGIN]
}

impl DoublePendulum {
    /// [`System::time_lower_bound`] from the nodes `a` (one coordinate per
    /// array, a node per lane) to `b`, on [`Lanes`].
    #[inline(always)]
    fn time_lower_bound_lanes<V: Lanes>(&self, a: [V; 4], b: &[f32; 4]) -> V {
        let c = V::splat;
        let w = c(self.params.velocity_max);
        let (acc1, acc2) = (c(self.accel[0]), c(self.accel[1]));
        let (b0, b1, b2, b3) = (c(b[0]), c(b[1]), c(b[2]), c(b[3]));
        let d1 = wrap_angle_lanes(b0 - a[0]);
        let d2 = wrap_angle_lanes(b2 - a[2]);
        let t_angle = max_num(d1.abs(), d2.abs()) / w;
        let t_rate = max_num((b1 - a[1]).abs() / acc1, (b3 - a[3]).abs() / acc2);
        let crude = max_num(t_angle, t_rate);
        let tau = max_num(
            joint_time_over_turns(d1, a[1], b1, acc1, w),
            joint_time_over_turns(d2, a[3], b3, acc2, w),
        );
        let t = max_num(crude, c(JOINT_BOUND_SAFETY) * tau);
        V::select(t.is_nan(), c(0.0), t)
    }

    /// [`System::time_lower_bounds_prepared`] eight states at a time
    /// through [`F32x8`](crate::lanes::F32x8) (the last group too, however
    /// short): the same bits as four lanes and as one, as every lane
    /// computes what one scalar would.
    ///
    /// # Safety
    /// The CPU supports AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn time_lower_bounds_wide(&self, from: &[[f32; 4]], to: &[f32; 4], out: &mut [f32]) {
        self.time_lower_bounds_in::<crate::lanes::F32x8>(from, to, out);
    }

    /// [`System::time_lower_bounds_prepared`] `V::WIDTH` states at a time:
    /// the states' coordinates gathered into lanes, the bound, the lanes
    /// stored.
    #[inline(always)]
    fn time_lower_bounds_in<V: crate::lanes::Packed>(
        &self,
        from: &[[f32; 4]],
        to: &[f32; 4],
        out: &mut [f32],
    ) {
        for (xs, os) in from.chunks(V::WIDTH).zip(out.chunks_mut(V::WIDTH)) {
            let mut lanes = [V::array(0.0); 4];
            for (k, x) in xs.iter().enumerate() {
                for (lane, v) in lanes.iter_mut().zip(x) {
                    lane.as_mut()[k] = *v;
                }
            }
            let t = self
                .time_lower_bound_lanes(lanes.map(|l| V::load(&l)), to)
                .store();
            os.copy_from_slice(&t.as_ref()[..os.len()]);
        }
    }

    /// A pendulum with validated parameters; the error names the bad field.
    pub fn new(params: PendulumParams) -> Result<Self, ParamError> {
        let p = params;
        let pos = "a positive number";
        let nonneg = "zero or positive";
        check(p.length1, p.length1 > 0.0, "length1", pos)?;
        check(p.length2, p.length2 > 0.0, "length2", pos)?;
        check(p.mass1, p.mass1 > 0.0, "mass1", pos)?;
        check(p.mass2, p.mass2 > 0.0, "mass2", pos)?;
        check(p.gravity, p.gravity >= 0.0, "gravity", nonneg)?;
        check(p.damping, p.damping >= 0.0, "damping", nonneg)?;
        check(p.torque1_max, p.torque1_max > 0.0, "torque1_max", pos)?;
        check(p.torque2_max, p.torque2_max > 0.0, "torque2_max", pos)?;
        check(p.velocity_max, p.velocity_max > 0.0, "velocity_max", pos)?;
        check(p.pivot[0], true, "pivot", "finite")?;
        check(p.pivot[1], true, "pivot", "finite")?;
        check(p.link_radius, p.link_radius >= 0.0, "link_radius", nonneg)?;
        check(p.max_substep, p.max_substep > 0.0, "max_substep", pos)?;
        check(
            p.velocity_weight,
            p.velocity_weight >= 0.0,
            "velocity_weight",
            nonneg,
        )?;
        let accel = acceleration_bounds(&p);
        if !(accel[0].is_finite() && accel[1].is_finite()) {
            return Err(ParamError {
                field: "velocity_max",
                expected: "small enough for finite acceleration bounds",
            });
        }
        Ok(DoublePendulum { params, accel })
    }

    /// The parameters.
    pub fn params(&self) -> &PendulumParams {
        &self.params
    }

    /// The recommended propagation for this system: 0.05 s steps, controls
    /// held for 2 to 20 steps (0.1 s to 1 s).
    pub fn default_propagation() -> Propagation {
        Propagation {
            step: 0.05,
            min_steps: 2,
            max_steps: 20,
        }
    }

    /// `α_i`, the bounds on `|ω̇_i|` over every state within the velocity
    /// bound and every admissible torque (rad/s²).
    pub fn acceleration_bound(&self) -> [f32; 2] {
        self.accel
    }

    /// Total reach `L1 + L2`.
    pub fn reach(&self) -> f32 {
        self.params.length1 + self.params.length2
    }

    /// Pivot, elbow and tip of a state, for collision checks and drawing.
    pub fn link_segments(&self, x: &[f32; 4]) -> [[f32; 2]; 3] {
        let p = self.params.pivot;
        let (l1, l2) = (self.params.length1, self.params.length2);
        let elbow = [p[0] + l1 * sin(x[0]), p[1] - l1 * cos(x[0])];
        let tip = [elbow[0] + l2 * sin(x[2]), elbow[1] - l2 * cos(x[2])];
        [p, elbow, tip]
    }

    /// The tip position.
    pub fn tip(&self, x: &[f32; 4]) -> [f32; 2] {
        self.link_segments(x)[2]
    }

    /// The tip's altitude (world y).
    pub fn tip_height(&self, x: &[f32; 4]) -> f32 {
        self.params.pivot[1] - self.params.length1 * cos(x[0]) - self.params.length2 * cos(x[2])
    }

    /// The coupled model's mass matrix `M(q)` at `q = (θ1, θ2)`.
    pub fn mass_matrix(&self, q: [f32; 2]) -> [[f32; 2]; 2] {
        let p = &self.params;
        let m12 = p.mass2 * p.length1 * p.length2 * cos(q[0] - q[1]);
        [
            [(p.mass1 + p.mass2) * p.length1 * p.length1, m12],
            [m12, p.mass2 * p.length2 * p.length2],
        ]
    }

    /// The coupled model's Coriolis/centrifugal matrix `C(q, q̇)` (the term is `C q̇`).
    pub fn coriolis_matrix(&self, q: [f32; 2], qd: [f32; 2]) -> [[f32; 2]; 2] {
        let p = &self.params;
        let k = p.mass2 * p.length1 * p.length2 * sin(q[0] - q[1]);
        [[0.0, k * qd[1]], [-k * qd[0], 0.0]]
    }

    /// The coupled model's gravity vector `G(q)`.
    pub fn gravity_vector(&self, q: [f32; 2]) -> [f32; 2] {
        let p = &self.params;
        [
            (p.mass1 + p.mass2) * p.gravity * p.length1 * sin(q[0]),
            p.mass2 * p.gravity * p.length2 * sin(q[1]),
        ]
    }

    /// The generalised forces `Q` of the joint torques `u` and the joint
    /// damping at rates `q̇` (absolute angles; see the module docs).
    pub fn generalized_force(&self, qd: [f32; 2], u: &[f32; 2]) -> [f32; 2] {
        let b = self.params.damping;
        let d1 = -b * qd[0];
        let d2 = -b * (qd[1] - qd[0]);
        [u[0] - u[1] + d1 - d2, u[1] + d2]
    }

    /// `ẋ = f(x, u)` of the selected model.
    pub fn derivative(&self, x: &[f32; 4], u: &[f32; 2]) -> [f32; 4] {
        let p = &self.params;
        let (l1, l2, m1, m2, g) = (p.length1, p.length2, p.mass1, p.mass2, p.gravity);
        match p.model {
            PendulumModel::Paper => {
                let b = p.damping;
                let a1 = (u[0] - b * x[1]) / (m1 * l1 * l1) - g * sin(x[0]) / l1;
                let a2 = (u[1] - b * x[3]) / (m2 * l2 * l2) - g * sin(x[2]) / l2;
                [x[1], a1, x[3], a2]
            }
            PendulumModel::Coupled => {
                let d = x[0] - x[2];
                let (sd, cd) = (sin(d), cos(d));
                let q = self.generalized_force([x[1], x[3]], u);
                let k = m2 * l1 * l2;
                let r1 = q[0] - k * sd * x[3] * x[3] - (m1 + m2) * g * l1 * sin(x[0]);
                let r2 = q[1] + k * sd * x[1] * x[1] - m2 * g * l2 * sin(x[2]);
                let m11 = (m1 + m2) * l1 * l1;
                let m12 = k * cd;
                let m22 = m2 * l2 * l2;
                let det = m2 * l1 * l1 * l2 * l2 * (m1 + m2 * sd * sd);
                [
                    x[1],
                    (m22 * r1 - m12 * r2) / det,
                    x[3],
                    (m11 * r2 - m12 * r1) / det,
                ]
            }
        }
    }

    /// Total mechanical energy `T + V` of the coupled model (J), with the
    /// potential zero at the pivot's height.
    pub fn energy(&self, x: &[f32; 4]) -> f32 {
        let p = &self.params;
        let (l1, l2, m1, m2, g) = (p.length1, p.length2, p.mass1, p.mass2, p.gravity);
        let t = 0.5 * (m1 + m2) * l1 * l1 * x[1] * x[1]
            + 0.5 * m2 * l2 * l2 * x[3] * x[3]
            + m2 * l1 * l2 * cos(x[0] - x[2]) * x[1] * x[3];
        let v = -(m1 + m2) * g * l1 * cos(x[0]) - m2 * g * l2 * cos(x[2]);
        t + v
    }

    /// Number of RK4 substeps for a step of `dt`, and their length.
    fn substeps(&self, dt: f32) -> (u32, f32) {
        let n = libm::ceilf(dt / self.params.max_substep);
        let n = if n.is_finite() && n >= 1.0 {
            (n as u32).min(MAX_SUBSTEPS)
        } else {
            1
        };
        (n, dt / n as f32)
    }

    /// The slack time `s(x) = min_i (ω_max − |ω_i|) / α_i` (negative outside the box).
    fn slack_time(&self, x: &[f32; 4]) -> f32 {
        let w = self.params.velocity_max;
        ((w - x[1].abs()) / self.accel[0]).min((w - x[3].abs()) / self.accel[1])
    }

    /// Checks one piece `a → b` of `h` seconds (see the module docs).
    fn piece_valid(&self, world: &World<'_>, a: &[f32; 4], b: &[f32; 4], h: f32) -> bool {
        if !b.iter().all(|v| v.is_finite()) {
            return false;
        }
        let (sa, sb) = (self.slack_time(a), self.slack_time(b));
        if !(sa >= 0.0 && sb >= 0.0 && sa + sb >= h) {
            return false;
        }
        if world.obstacles().is_empty() {
            return true;
        }
        let p = &self.params;
        let turn = |i: usize, wa: f32, wb: f32| {
            let quad = h * wa.abs().max(wb.abs()) + 0.25 * self.accel[i] * h * h;
            (h * p.velocity_max).min(quad) * MARGIN
        };
        let phi1 = turn(0, a[1], b[1]);
        let phi2 = turn(1, a[3], b[3]);
        let r = p.link_radius;
        let grow1 = 0.5 * (p.length1 + r) * phi1;
        let grow2 = 0.5 * (p.length1 * phi1 + (p.length2 + r) * phi2);
        let clear = |x: &[f32; 4]| {
            let [o, e, t] = self.link_segments(x);
            world.capsule_clear(o, e, r + grow1) && world.capsule_clear(e, t, r + grow2)
        };
        clear(a) && clear(b)
    }

    /// The potential's coefficients `(k1, k2)`, `V = −k1 cos θ1 − k2 cos θ2`,
    /// of the selected model.
    fn potential_coefficients(&self) -> [f32; 2] {
        let p = &self.params;
        let k1 = match p.model {
            PendulumModel::Coupled => (p.mass1 + p.mass2) * p.gravity * p.length1,
            PendulumModel::Paper => p.mass1 * p.gravity * p.length1,
        };
        [k1, p.mass2 * p.gravity * p.length2]
    }

    /// The mechanical energy of the selected model: [`DoublePendulum::energy`]
    /// for the coupled model, the sum of the two independent pendulums'
    /// energies `½ m_i L_i² ω_i² − m_i g L_i cos θ_i` for the paper's.
    fn model_energy(&self, x: &[f32; 4]) -> f32 {
        let p = &self.params;
        match p.model {
            PendulumModel::Coupled => self.energy(x),
            PendulumModel::Paper => {
                let [k1, k2] = self.potential_coefficients();
                let t = 0.5 * p.mass1 * p.length1 * p.length1 * x[1] * x[1]
                    + 0.5 * p.mass2 * p.length2 * p.length2 * x[3] * x[3];
                t - k1 * cos(x[0]) - k2 * cos(x[2])
            }
        }
    }

    /// The least potential energy of a configuration whose tip is at or
    /// above `goal` (see the module docs), and the lowest potential `V_low`.
    fn goal_potential(&self, goal: &PendulumGoal) -> (f32, f32) {
        let p = &self.params;
        let [k1, k2] = self.potential_coefficients();
        let low = -k1 - k2;
        // Height still needed above the lowest configuration (both links down).
        let mut need = goal.tip_height - p.pivot[1] + p.length1 + p.length2;
        if need.is_nan() || need <= 0.0 {
            return (low, low);
        }
        // Raise the link with the cheaper potential per metre first; each
        // link gives at most 2 L_i of height.
        let links = if k1 * p.length2 <= k2 * p.length1 {
            [(k1, p.length1), (k2, p.length2)]
        } else {
            [(k2, p.length2), (k1, p.length1)]
        };
        let mut v = low;
        for (k, l) in links {
            let rise = need.min(2.0 * l);
            v += k / l * rise;
            need -= rise;
        }
        (v, low)
    }

    /// `(P_max, c)`: the torques' power is at most `P_max`, and at most
    /// `c √(2 T)` with `T` the kinetic energy (see the module docs).
    fn power_bounds(&self) -> (f32, f32) {
        let p = &self.params;
        let (t1, t2, w) = (p.torque1_max, p.torque2_max, p.velocity_max);
        match p.model {
            PendulumModel::Coupled => {
                let a = (p.mass1 + p.mass2) * p.length1 * p.length1;
                let c = p.mass2 * p.length2 * p.length2;
                let b = p.mass2 * p.length1 * p.length2;
                // λ_min of M over all configurations: at cos² Δ = 1.
                let lambda = 0.5 * ((a + c) - libm::sqrtf((a - c) * (a - c) + 4.0 * b * b));
                // max |Q|² over the torque box, Q = (u1 − u2, u2).
                let q2 = (t1 + t2) * (t1 + t2) + t2 * t2;
                ((t1 + 2.0 * t2) * w, libm::sqrtf(q2 / lambda))
            }
            PendulumModel::Paper => {
                let i1 = p.mass1 * p.length1 * p.length1;
                let i2 = p.mass2 * p.length2 * p.length2;
                ((t1 + t2) * w, libm::sqrtf(t1 * t1 / i1 + t2 * t2 / i2))
            }
        }
    }

    /// `true` when both links of `x`, thickened by `link_radius`, touch no obstacle.
    pub fn links_clear(&self, world: &World<'_>, x: &[f32; 4]) -> bool {
        let [o, e, t] = self.link_segments(x);
        let r = self.params.link_radius;
        world.capsule_clear(o, e, r) && world.capsule_clear(e, t, r)
    }
}

impl System for DoublePendulum {
    type State = [f32; 4];
    type Control = [f32; 2];
    type Goal = PendulumGoal;
    const NAME: &'static str = "pendulum";

    fn angular(&self) -> &'static [bool] {
        &[true, false, true, false]
    }

    fn metric_weights(&self) -> [f32; 4] {
        let w = self.params.velocity_weight;
        [1.0, w, 1.0, w]
    }

    fn step(&self, x: &[f32; 4], u: &[f32; 2], dt: f32) -> [f32; 4] {
        if dt.is_nan() || dt <= 0.0 {
            return *x;
        }
        let (n, h) = self.substeps(dt);
        let mut s = *x;
        for _ in 0..n {
            s = rk4(&s, h, |y| self.derivative(y, u));
        }
        s[0] = wrap_angle(s[0]);
        s[2] = wrap_angle(s[2]);
        s
    }

    fn sample_control(&self, rng: &mut Rng) -> [f32; 2] {
        let (t1, t2) = (self.params.torque1_max, self.params.torque2_max);
        [rng.range(-t1, t1), rng.range(-t2, t2)]
    }

    fn control_valid(&self, u: &[f32; 2]) -> bool {
        u[0].abs() <= self.params.torque1_max && u[1].abs() <= self.params.torque2_max
    }

    /// Angles uniform in `[-π, π)`, rates uniform in `[-velocity_max, velocity_max)`;
    /// the world is not used (the pendulum is anchored at its pivot).
    fn sample_state(&self, _world: &World<'_>, rng: &mut Rng) -> [f32; 4] {
        let w = self.params.velocity_max;
        [
            rng.range(-PI, PI),
            rng.range(-w, w),
            rng.range(-PI, PI),
            rng.range(-w, w),
        ]
    }

    fn state_valid(&self, world: &World<'_>, x: &[f32; 4]) -> bool {
        let w = self.params.velocity_max;
        x.iter().all(|v| v.is_finite())
            && x[1].abs() <= w
            && x[3].abs() <= w
            && self.links_clear(world, x)
    }

    fn transition_valid(
        &self,
        world: &World<'_>,
        a: &[f32; 4],
        b: &[f32; 4],
        u: &[f32; 2],
        dt: f32,
    ) -> bool {
        if dt.is_nan() || dt <= 0.0 || !self.control_valid(u) {
            return false;
        }
        if self.piece_valid(world, a, b, dt) {
            return true;
        }
        let (n, h) = self.substeps(dt);
        if n == 1 {
            return false;
        }
        let mut s = *a;
        for _ in 0..n {
            let next = rk4(&s, h, |y| self.derivative(y, u));
            if !self.piece_valid(world, &s, &next, h) {
                return false;
            }
            s = next;
        }
        true
    }

    fn in_goal(&self, goal: &PendulumGoal, x: &[f32; 4]) -> bool {
        self.tip_height(x) >= goal.tip_height
    }

    /// A state whose tip is on or above the line: `θ1` uniform among the
    /// angles for which some `θ2` reaches the line (rejection, then `θ1 = π`
    /// as a fallback), `θ2` uniform on the arc that reaches it, rates uniform.
    fn sample_goal(&self, goal: &PendulumGoal, _world: &World<'_>, rng: &mut Rng) -> [f32; 4] {
        let p = &self.params;
        let w = p.velocity_max;
        // Needed: cos θ2 ≤ c(θ1) = (pivot_y − h − L1 cos θ1) / L2.
        let bound = |t1: f32| (p.pivot[1] - goal.tip_height - p.length1 * cos(t1)) / p.length2;
        let mut t1 = PI;
        for _ in 0..16 {
            let cand = rng.range(-PI, PI);
            if bound(cand) >= -1.0 {
                t1 = cand;
                break;
            }
        }
        let c = bound(t1).clamp(-1.0, 1.0);
        // |θ2| ∈ [acos c, π].
        let lo = libm::acosf(c);
        let mag = rng.range(lo, PI);
        let t2 = if rng.chance(0.5) { mag } else { -mag };
        [
            wrap_angle(t1),
            rng.range(-w, w),
            wrap_angle(t2),
            rng.range(-w, w),
        ]
    }

    fn goal_distance(&self, goal: &PendulumGoal, x: &[f32; 4]) -> f32 {
        (goal.tip_height - self.tip_height(x)).max(0.0)
    }

    /// `[cos θ1, sin θ1, cos θ2, sin θ2]`.
    fn prepare(&self, x: &[f32; 4]) -> super::Prepared {
        [cos(x[0]), sin(x[0]), cos(x[2]), sin(x[2])]
    }

    /// The double-integrator bound of the module docs (*Time between two
    /// states*).
    fn time_lower_bound(&self, a: &[f32; 4], b: &[f32; 4]) -> f32 {
        self.time_lower_bound_lanes([a[0], a[1], a[2], a[3]], b)
    }

    /// [`System::time_lower_bound`] four nodes at a time on
    /// [`crate::lanes::F32x4`]: the same bits.
    fn time_lower_bounds_prepared(
        &self,
        from: &[[f32; 4]],
        pf: &[super::Prepared],
        to: &[f32; 4],
        _pt: &super::Prepared,
        out: &mut [f32],
        _limit: f32,
    ) {
        let n = from.len().min(pf.len()).min(out.len());
        #[cfg(target_arch = "x86_64")]
        if crate::lanes::wide_lanes() {
            // SAFETY: the CPU runs AVX2 (just checked).
            unsafe { self.time_lower_bounds_wide(&from[..n], to, &mut out[..n]) };
            return;
        }
        self.time_lower_bounds_in::<F32x4>(&from[..n], to, &mut out[..n]);
    }

    /// The larger of the crude form of [`System::time_lower_bound`] (angle
    /// gap over `ω_max`, rate gap over `α_i`) at the smallest gaps between
    /// `b` and the box, and the one-sided double-integrator bound of
    /// `box_joint_time` (times the point bound's factor, less 10⁻⁴),
    /// less a relative 2⁻¹⁸. Neither exceeds the bound of a state in the
    /// box (module docs, *Time between two states*).
    fn time_lower_bound_box(&self, lo: &[f32; 4], hi: &[f32; 4], b: &[f32; 4]) -> f32 {
        let w = self.params.velocity_max;
        let t_angle = angle_gap(lo[0], hi[0], b[0]).max(angle_gap(lo[2], hi[2], b[2])) / w;
        let t_rate = (interval_gap(lo[1], hi[1], b[1]) / self.accel[0])
            .max(interval_gap(lo[3], hi[3], b[3]) / self.accel[1]);
        let one_sided =
            box_joint_time(lo[0], hi[0], lo[1], hi[1], b[0], b[1], self.accel[0], w).max(
                box_joint_time(lo[2], hi[2], lo[3], hi[3], b[2], b[3], self.accel[1], w),
            );
        let t = t_angle
            .max(t_rate)
            .max(JOINT_BOUND_SAFETY * (1.0 - 1e-4) * one_sided)
            * crate::index::BOX_SLACK;
        if t.is_nan() {
            0.0
        } else {
            t
        }
    }

    /// The largest of the rise, power and low-speed power bounds of the
    /// module docs, times 0.99; 0 in the goal region.
    fn goal_time_lower_bound(&self, goal: &PendulumGoal, x: &[f32; 4]) -> f32 {
        let p = &self.params;
        let rise = goal.tip_height - self.tip_height(x);
        if rise.is_nan() || rise <= 0.0 {
            return 0.0;
        }
        let t_rise = rise / (self.reach() * p.velocity_max);
        let (v_goal, v_low) = self.goal_potential(goal);
        let e = self.model_energy(x);
        let (p_max, c) = self.power_bounds();
        let t_power = (v_goal - e).max(0.0) / p_max;
        let z_goal = (v_goal - v_low).max(0.0);
        let z = (e - v_low).max(0.0);
        let t_slow = (libm::sqrtf(2.0 * z_goal) - libm::sqrtf(2.0 * z)).max(0.0) / c;
        let t = GOAL_BOUND_SAFETY * t_rise.max(t_power).max(t_slow);
        if t.is_finite() {
            t
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hanging_still_is_an_equilibrium() {
        let p = DoublePendulum::default();
        let x = p.step(&[0.0; 4], &[0.0, 0.0], 1.0);
        assert!(x.iter().all(|v| v.abs() < 1e-6), "{x:?}");
        assert_eq!(p.tip_height(&[0.0; 4]), -2.0);
        let up = [PI, 0.0, PI, 0.0];
        assert!((p.tip_height(&up) - 2.0).abs() < 1e-5);
    }

    #[test]
    fn bad_parameters_name_their_field() {
        let e = DoublePendulum::new(PendulumParams {
            mass2: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "mass2");
        let e = DoublePendulum::new(PendulumParams {
            pivot: [f32::NAN, 0.0],
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "pivot");
        assert_eq!(
            DoublePendulum::new(PendulumParams::default()).unwrap(),
            DoublePendulum::default()
        );
    }

    #[test]
    fn goal_time_bound_by_hand() {
        let w = World::new([-3.0, -3.0], [3.0, 3.0], &[]).unwrap();
        let g = PendulumGoal { tip_height: 1.5 };
        // Coupled, hanging at rest: E = −29.43 J, V_goal = 19.62 J (link 2
        // up, link 1 horizontal), z_goal = 49.05 J; λ_min(M) = (3 − √5) / 2,
        // c² = (15² + 5²) / λ_min; the low-speed bound √(2 z_goal) / c wins.
        let p = DoublePendulum::default();
        let c = libm::sqrtf(250.0 / (0.5 * (3.0 - libm::sqrtf(5.0))));
        let want = 0.99 * libm::sqrtf(2.0 * 49.05) / c;
        let got = p.goal_time_lower_bound(&g, &[0.0; 4]);
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        assert!((got - 0.3833).abs() < 1e-3);
        // Paper model: V_goal = 14.715 J over V_low = −19.62 J, c² = 125.
        let paper = DoublePendulum::new(PendulumParams {
            model: PendulumModel::Paper,
            ..Default::default()
        })
        .unwrap();
        let want = 0.99 * libm::sqrtf(2.0 * 34.335) / libm::sqrtf(125.0);
        let got = paper.goal_time_lower_bound(&g, &[0.0; 4]);
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        // Fast and low: at θ = 0, ω = (8, 8) the energy, 64 + 32 + 64 −
        // 29.43 J, already exceeds V_goal; only the rise bound 3.5 / 16 remains.
        let x = [0.0, 8.0, 0.0, 8.0];
        assert!((p.energy(&x) - (160.0 - 29.43)).abs() < 1e-3);
        let got = p.goal_time_lower_bound(&g, &x);
        let rise = 3.5 / 16.0;
        assert!((got - 0.99 * rise).abs() < 1e-4, "{got}");
        // At rest with link 1 horizontal and link 2 hanging: E = −9.81 J,
        // the power bound (19.62 + 9.81) / 160 = 0.184 s beats the rise
        // bound 2.5 / 16 = 0.156 s and the low-speed one (z = 19.62 J).
        let x = [PI / 2.0, 0.0, 0.0, 0.0];
        let power = (19.62 + 9.81) / 160.0;
        let slow = (libm::sqrtf(2.0 * 49.05) - libm::sqrtf(2.0 * 19.62)) / c;
        assert!(power > 2.5 / 16.0 && power > slow, "{power} {slow}");
        let got = p.goal_time_lower_bound(&g, &x);
        assert!((got - 0.99 * power).abs() < 1e-4, "{got} vs {power}");
        // In the goal: 0; below it, never negative, and 0 without gravity
        // only through the rise bound.
        assert_eq!(p.goal_time_lower_bound(&g, &[PI, 0.0, PI, 0.0]), 0.0);
        let mut rng = Rng::seed(9);
        for _ in 0..1000 {
            let x = p.sample_state(&w, &mut rng);
            let t = p.goal_time_lower_bound(&g, &x);
            assert!(t.is_finite() && t >= 0.0);
        }
        let no_g = DoublePendulum::new(PendulumParams {
            gravity: 0.0,
            ..Default::default()
        })
        .unwrap();
        let got = no_g.goal_time_lower_bound(&g, &[0.0; 4]);
        assert!((got - 0.99 * rise).abs() < 1e-4, "{got}");
    }

    #[test]
    fn goal_samples_reach_the_line() {
        let p = DoublePendulum::default();
        let w = World::new([-3.0, -3.0], [3.0, 3.0], &[]).unwrap();
        let mut rng = Rng::seed(5);
        for h in [-1.0, 0.5, 1.5, 1.99] {
            let g = PendulumGoal { tip_height: h };
            for _ in 0..500 {
                let x = p.sample_goal(&g, &w, &mut rng);
                assert!(p.tip_height(&x) >= h - 1e-4, "{h} {x:?}");
                assert!(x[1].abs() <= 8.0 && x[3].abs() <= 8.0);
            }
        }
    }

    /// Random motions of a double integrator (piecewise-constant
    /// accelerations in `[−a, a]`, the rate held in `[−w, w]`, integrated
    /// exactly) never beat [`joint_time`]; the bang–bang profiles it
    /// describes reach it.
    #[test]
    fn joint_time_is_a_double_integrators_least_time() {
        let mut rng = Rng::seed(41);
        let (a, w) = (3.0f32, 2.0f32);
        let mut tightest = f32::INFINITY;
        for _ in 0..20_000 {
            let v0 = rng.range(-w, w);
            let (mut x, mut v, mut t) = (0.0f64, f64::from(v0), 0.0f64);
            let pieces = 1 + rng.below(6);
            for _ in 0..pieces {
                let u = f64::from(rng.range(-a, a)) * if rng.chance(0.5) { 1.0 } else { 0.2 };
                let dt = f64::from(rng.range(0.0, 1.5));
                // Integrate exactly up to the rate bound, then cruise.
                let v_end = (v + u * dt).clamp(-f64::from(w), f64::from(w));
                let t_acc = if u == 0.0 {
                    0.0
                } else {
                    ((v_end - v) / u).clamp(0.0, dt)
                };
                x += v * t_acc + 0.5 * u * t_acc * t_acc + v_end * (dt - t_acc);
                v = v_end;
                t += dt;
            }
            let tau = joint_time(x as f32, v0, v as f32, a, w);
            assert!(
                tau <= t as f32 * (1.0 + 1e-4) + 1e-5,
                "τ {tau} > T {t} for d {x}, v0 {v0}, v1 {v}"
            );
            if t > 0.1 {
                tightest = tightest.min(t as f32 / tau);
            }
        }
        assert!(tightest < 1.05, "the bound is nearly reached: {tightest}");
        // Closed forms: rest to rest over d without the rate cap is
        // 2·√(d/a); with it, a cruise at w.
        assert!((joint_time(0.75, 0.0, 0.0, a, w) - 1.0).abs() < 1e-6);
        let cruise = 2.0 * w / a + (10.0 - w * w / a) / w;
        assert!((joint_time(10.0, 0.0, 0.0, a, w) - cruise).abs() < 1e-5);
        // Moving on at full speed costs the distance over the speed.
        assert!((joint_time(4.0, w, w, a, w) - 2.0).abs() < 1e-6);
        assert!((joint_time(-4.0, -w, -w, a, w) - 2.0).abs() < 1e-6);
        // Reversing at full speed to the same angle: decelerate, come back.
        assert!((joint_time(0.0, w, -w, a, w) - 2.0 * w / a).abs() < 1e-6);
    }

    /// The earlier form of [`joint_time_over_turns`]: the least of the
    /// three candidates `lo − 2π`, `lo`, `lo + 2π`.
    fn joint_time_over_three_turns(delta: f32, v0: f32, v1: f32, a: f32, w: f32) -> f32 {
        let tau = 2.0 * PI;
        let d0 = 0.5 * (v0 + v1) * (v1 - v0).abs() / a;
        let k = floor_lanes((d0 - delta) / tau);
        let lo = delta + k * tau;
        let t = min_num(
            min_num(
                joint_time_lanes(lo, v0, v1, a, w),
                joint_time_lanes(lo + tau, v0, v1, a, w),
            ),
            joint_time_lanes(lo - tau, v0, v1, a, w),
        );
        if finite(k) && finite(t) {
            t
        } else {
            0.0
        }
    }

    #[test]
    fn two_turn_candidates_give_the_three_candidate_bits() {
        // Random differences and rates (inside the rate box and far
        // beyond it), the acceleration bounds of the shipped pendulums and
        // of extreme ones, and displacements placed exactly on and next
        // to the turn boundaries where the floor's rounding matters.
        let mut rng = Rng::seed(0x7475_726e);
        let specials = [0.0f32, -0.0, 1e-30, 1e30, f32::INFINITY, f32::NAN];
        let mut checked = 0u32;
        for i in 0..2_000_000u32 {
            let w = [8.0f32, 1.0, 30.0][(i % 3) as usize];
            let a = [20.0f32, 3.0, 150.0, 0.5][(i % 4) as usize];
            let span = [1.0f32, 1.5, 4.0][(i % 5 % 3) as usize] * w;
            let v0 = rng.range(-span, span);
            let v1 = rng.range(-span, span);
            let d0 = 0.5 * (v0 + v1) * (v1 - v0).abs() / a;
            let delta = match i % 7 {
                // On a turn boundary of d0, and one ulp either side.
                0 => {
                    let k = rng.range(-3.0, 3.0) as i32 as f32;
                    let x = d0 - k * 2.0 * PI;
                    [
                        x,
                        f32::from_bits(x.to_bits() + 1),
                        f32::from_bits(x.to_bits().wrapping_sub(1)),
                    ][(i / 7 % 3) as usize]
                }
                1 if i % 1000 == 1 => specials[(i / 7 % 6) as usize],
                _ => rng.range(-PI, PI),
            };
            let (v0, v1) = if i % 1000 == 2 {
                (specials[(i / 11 % 6) as usize], v1)
            } else {
                (v0, v1)
            };
            let new = joint_time_over_turns(delta, v0, v1, a, w);
            let old = joint_time_over_three_turns(delta, v0, v1, a, w);
            assert_eq!(
                new.to_bits(),
                old.to_bits(),
                "Δ {delta}, v0 {v0}, v1 {v1}, α {a}, w {w}: {new} vs {old}"
            );
            checked += 1;
        }
        assert_eq!(checked, 2_000_000);
    }

    #[test]
    fn state_bound_takes_the_cheapest_turn_and_dominates_the_crude_one() {
        let p = DoublePendulum::default();
        let mut rng = Rng::seed(43);
        let w = p.params.velocity_max;
        let alpha = p.accel;
        let mut sum_ratio = 0.0f64;
        for _ in 0..20_000 {
            let a = [
                rng.range(-PI, PI),
                rng.range(-w, w),
                rng.range(-PI, PI),
                rng.range(-w, w),
            ];
            let b = [
                rng.range(-PI, PI),
                rng.range(-w, w),
                rng.range(-PI, PI),
                rng.range(-w, w),
            ];
            let lb = p.time_lower_bound(&a, &b);
            let crude = (angle_diff(b[0], a[0])
                .abs()
                .max(angle_diff(b[2], a[2]).abs())
                / w)
                .max(((b[1] - a[1]).abs() / alpha[0]).max((b[3] - a[3]).abs() / alpha[1]));
            assert!(lb >= crude && lb.is_finite());
            sum_ratio += f64::from(lb / crude.max(1e-6));
            // The turns: no multiple of 2π added to the angle is cheaper.
            for k in -3..=3 {
                let turn = 2.0 * PI * k as f32;
                let t1 = joint_time(angle_diff(b[0], a[0]) + turn, a[1], b[1], alpha[0], w);
                let j1 = joint_time_over_turns(angle_diff(b[0], a[0]), a[1], b[1], alpha[0], w);
                assert!(j1 <= t1 * (1.0 + 1e-5) + 1e-6, "{j1} > {t1} at turn {k}");
            }
        }
        let mean = sum_ratio / 20_000.0;
        {
            extern crate std;
            std::eprintln!("pendulum: mean bound / crude bound {mean:.3}");
        }
        assert!(
            mean > 1.2,
            "tighter than the crude bound on average: {mean}"
        );
        // Non-finite states give a finite, non-negative answer.
        let nan = p.time_lower_bound(&[f32::NAN, 0.0, 0.0, 0.0], &[0.0; 4]);
        assert!(nan >= 0.0 && nan.is_finite());
        assert_eq!(
            p.time_lower_bound(&[0.3, 1.0, -2.0, 4.0], &[0.3, 1.0, -2.0, 4.0]),
            0.0
        );
    }
}
