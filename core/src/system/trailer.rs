//! A car-like tractor towing a gooseneck trailer, forward only.
//!
//! ## State, controls, kinematics
//!
//! State `(x, y, θ1, θ2)`: `(x, y)` is the middle of the tractor's rear
//! axle, `θ1` the tractor's heading and `θ2` the trailer's, both wrapped
//! into `[-π, π)`. Control `(u_s, u_φ)`: the speed and the steering angle.
//!
//! ```text
//! ẋ = u_s cos θ1,   ẏ = u_s sin θ1,   θ̇1 = u_s / L1 · tan u_φ
//! θ̇2 = (u_s sin(θ1 − θ2) − a θ̇1 cos(θ1 − θ2)) / L2
//! 0 < u_s ≤ v_max,   |u_φ| ≤ atan(L1 Ω),   |θ1 − θ2| ≤ jackknife_limit
//! ```
//!
//! `L1` is the tractor's wheelbase, `L2` the distance from the hitch to the
//! trailer's axle, and `a` the **hitch offset**: how far the hitch sits
//! *behind* the tractor's rear axle (negative: ahead of it, as on a
//! gooseneck hitched over the tractor's bed). With the default `a = 0` the
//! hitch is on the rear axle and the last equation is exactly
//! `θ̇2 = u_s / L2 · sin(θ1 − θ2)`. (The `a` term is the standard off-axle
//! correction: the trailer turns with the part of the hitch's velocity
//! `u_s e(θ1) − a θ̇1 e⊥(θ1)` that is perpendicular to it.)
//!
//! `Ω` is the tractor's turn-rate limit `dθ1/ds` (its maximum curvature),
//! parameterised like the Dubins car. While turning at constant curvature
//! `κ` the hitch angle `φ = θ1 − θ2` settles where `θ̇2 = θ̇1`, i.e.
//! `sin φ − a κ cos φ = L2 κ`; with `L2 Ω < 1` a steady full-lock turn exists.
//! The **jackknife limit** `|θ1 − θ2| ≤ limit` is a state constraint.
//!
//! [`System::step`] integrates with RK4 ([`rk4`]) in `⌈dt / max_substep⌉`
//! equal substeps (default `max_substep = 0.05` s).
//!
//! ## Bodies and the swept check
//!
//! The tractor is a `tractor_length × tractor_width` rectangle along `θ1`
//! whose back edge is `tractor_rear_overhang` behind the rear axle; the
//! trailer a `trailer_length × trailer_width` rectangle along `θ2` whose back
//! edge is `trailer_rear_overhang` behind the trailer's axle
//! ([`Trailer::bodies`]). Both must lie inside the world's bounds and touch
//! no obstacle; they may overlap each other (the gooseneck rides over the
//! tractor), self-collision being what the jackknife limit prevents.
//!
//! Between two integration states `h` seconds apart under a constant
//! control, every point of the tractor moves at speed at most
//! `u_s + |θ̇1| ρ1` (`ρ1`: the farthest tractor corner from the rear axle;
//! `θ̇1 = u_s tan u_φ / L1` is constant). The hitch moves at most at
//! `v_H = u_s + |a| |θ̇1|`, the trailer's axle no faster than the hitch
//! (its velocity is the hitch's projected on the trailer's axis), and
//! `|θ̇2| ≤ v_H / L2`; so a trailer point moves at most at
//! `v_H (1 + ρ2 / L2)` (`ρ2`: the farthest trailer corner from its axle).
//! A point travelling a curve of length `ℓ` stays within `ℓ / 2` of its
//! start or its end, so each swept body lies inside the union of its two
//! end rectangles thickened by `ℓ / 2`, which [`World::rect_free`] checks
//! exactly. The hitch angle changes at most at `β = |θ̇1| + v_H / L2`, so
//! `|φ(t)| ≤ (|φ(a)| + |φ(b)| + β h) / 2`: when that is within the limit the
//! jackknife limit holds throughout. [`System::transition_valid`] applies
//! this to the whole step, and, when it is too loose there, to each RK4
//! substep re-integrated bit-identically to [`System::step`].
//!
//! ## Goal and bound
//!
//! The goal is a [`PositionGoal`] on the tractor's reference point, with
//! an optional tolerance on the tractor's heading `θ1`.
//! [`System::time_lower_bound`] is the larger of two bounds:
//!
//! * **the tractor's Dubins time.** The tractor alone obeys
//!   `ẋ = u_s cos θ1, ẏ = u_s sin θ1, θ̇1 = u_s tan u_φ / L1` whatever the
//!   trailer does (its equations do not involve `θ2`), with
//!   `0 < u_s ≤ v_max` and `|tan u_φ| ≤ L1 Ω`, so `|θ̇1| ≤ Ω u_s`: its
//!   reference point traces a forward path of curvature at most `Ω`, of
//!   length `∫ u_s dt ≤ v_max T` in time `T`. Such a path from pose
//!   `(x, y, θ1)` of `a` to that of `b` is at least as long as the Dubins
//!   path between them, so `T ≥ L_Dubins / v_max`; the jackknife limit,
//!   the trailer and the obstacles only remove trajectories, which cannot
//!   make the minimum smaller. The bound is the car's
//!   ([`super::dubins::length_lower_bound`],
//!   itself below the Dubins length, with its proofs) on the tractor's
//!   poses over `v_max`, less a relative `2⁻¹⁶` that covers the
//!   difference between the exact arcs and the RK4 steps that
//!   [`System::step`] takes (under a constant control the tractor's RK4
//!   step is Simpson's rule on the exact arc, relative error
//!   `(θ̇1 h)⁴ / 2880`, below 10⁻⁹ at the default substep) and the float
//!   rounding of the integrated positions;
//! * **the trailer's heading**: `|Δθ2| / (v_max (1 + |a| Ω) / L2)`, as
//!   `|θ̇2| ≤ v_H / L2` with the hitch speed `v_H ≤ v_max (1 + |a| Ω)`.
//!
//! Both, and their maximum, run on the lanes of the car's node bound
//! (`dubins::time_and_gap_bounds_of`: sixteen poses per register with
//! AVX-512), the trailer's heading gap wrapped by
//! `math::wrap_angle_lanes`: 10.2 ns per node
//! on leaves of 48 against 16.5 ns with the heading term one node at a
//! time (`cargo bench -p l4kde --bench node_bounds`, Zen 5), learned RRT
//! on `trailer_walls` −4.6 % and −3.1 % wall time (`scripts/ab-wall.sh`,
//! 40 seeds × 3, both orders, the same trees), AO-RRT −1.0 %.
//!
//! It therefore covers the straight-line distance over `v_max` and the
//! tractor's heading change over `Ω v_max` (terms of the Dubins bound),
//! and adds what turning costs: a goal behind the tractor, for example, is
//! at least `π / Ω` away, not its distance. [`System::time_lower_bound_box`]
//! is the car's box bound
//! ([`DubinsCar`](super::dubins::DubinsCar)'s) on the tractor's
//! coordinates, with the same relative `2⁻¹⁶`, and the trailer's heading
//! gap to the box.
//!
//! The trailer does not refine its bound
//! ([`System::refine_time_lower_bounds`]): raising it to the six-word
//! Dubins bound of the tractor's poses ([`dubins_words`](super::dubins_words))
//! before scoring was measured (learned RRT and AO-RRT on
//! `trailer_walls`, 20 seeds) to drop only a tenth of the candidates and
//! to make an iteration dearer (88 → 112 µs for RRT), so it is left out.
//!
//! [`System::goal_time_lower_bound`] is the larger of the distance from the
//! tractor's reference point to the goal disc over `v_max`, and, with a
//! heading tolerance, the heading error beyond the tolerance over the
//! largest turn rate `Ω v_max`. Each drops by at most `T` along a motion of
//! duration `T` (the reference point moves at most at `v_max`, the heading
//! turns at most at `Ω v_max`), so the bound is consistent.

use super::dubins::{self, check, ParamError};
use super::{angle_gap, rk4, PositionGoal, System};
use crate::math::{angle_diff, cos, sin, sqrt, wrap_angle};
use crate::problem::Propagation;
use crate::rng::Rng;
use crate::world::{OrientedRect, World};
use core::f32::consts::PI;

/// The trailer's parameters (m, m/s, rad, s). Defaults: `turn_rate = 0.5`,
/// `wheelbase = 1`, `trailer_wheelbase = 1.5`, `hitch_offset = 0`,
/// `speed_max = 1`, `jackknife_limit = π/3`, tractor `1.6 × 0.8` with rear
/// overhang `0.3`, trailer `2.0 × 0.8` with rear overhang `0.4`,
/// `max_substep = 0.05`, `heading_weight = 1`, `trailer_weight = 0.5`.
///
/// With `L2 Ω = 0.75` a steady full-lock turn settles at a hitch angle of
/// `asin 0.75 ≈ 0.85` rad, inside the default limit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TrailerParams {
    /// Ω, the tractor's maximum curvature `dθ1/ds`, 1/m.
    pub turn_rate: f32,
    /// `L1`, the tractor's wheelbase, m.
    pub wheelbase: f32,
    /// `L2`, hitch to trailer axle, m.
    pub trailer_wheelbase: f32,
    /// `a`, the hitch's distance behind the tractor's rear axle, m (negative: ahead).
    pub hitch_offset: f32,
    /// `v_max`, the top (forward) speed, m/s.
    pub speed_max: f32,
    /// Largest hitch angle `|θ1 − θ2|`, rad, in `(0, π)`.
    pub jackknife_limit: f32,
    /// Tractor body length, m.
    pub tractor_length: f32,
    /// Tractor body width, m.
    pub tractor_width: f32,
    /// How far the tractor body extends behind its rear axle, m.
    pub tractor_rear_overhang: f32,
    /// Trailer body length, m.
    pub trailer_length: f32,
    /// Trailer body width, m.
    pub trailer_width: f32,
    /// How far the trailer body extends behind the trailer axle, m.
    pub trailer_rear_overhang: f32,
    /// Longest RK4 substep, s.
    pub max_substep: f32,
    /// Weight of the tractor heading difference (rad) in the baseline metric.
    pub heading_weight: f32,
    /// Weight of the trailer heading difference (rad) in the baseline metric.
    pub trailer_weight: f32,
}

impl Default for TrailerParams {
    fn default() -> Self {
        TrailerParams {
            turn_rate: 0.5,
            wheelbase: 1.0,
            trailer_wheelbase: 1.5,
            hitch_offset: 0.0,
            speed_max: 1.0,
            jackknife_limit: PI / 3.0,
            tractor_length: 1.6,
            tractor_width: 0.8,
            tractor_rear_overhang: 0.3,
            trailer_length: 2.0,
            trailer_width: 0.8,
            trailer_rear_overhang: 0.4,
            max_substep: 0.05,
            heading_weight: 1.0,
            trailer_weight: 0.5,
        }
    }
}

/// Most RK4 substeps of one integration step (a guard for absurd `dt`).
const MAX_SUBSTEPS: u32 = 4096;

/// Relative safety margin on the derived bounds, covering float rounding.
const MARGIN: f32 = 1.0 + 1e-4;

/// What the tractor's Dubins bound keeps of itself: `1 − 2⁻¹⁶`, for the
/// RK4 steps and the rounding of integrated positions (see the module docs).
const TRACTOR_SLACK: f32 = 1.0 - 1.0 / 65_536.0;

/// The tractor-trailer (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trailer {
    params: TrailerParams,
    max_steer: f32,
    /// Farthest tractor corner from the rear axle.
    reach1: f32,
    /// Farthest trailer corner from the trailer axle.
    reach2: f32,
}

impl Default for Trailer {
    fn default() -> Self {
        Self::build(TrailerParams::default())
    }
}

/// Distance from the axle to the farthest corner of a body.
fn corner_reach(length: f32, width: f32, rear: f32) -> f32 {
    let along = rear.abs().max((length - rear).abs());
    sqrt(along * along + 0.25 * width * width)
}

impl Trailer {
    fn build(params: TrailerParams) -> Self {
        let p = &params;
        Trailer {
            params,
            max_steer: libm::atanf(p.wheelbase * p.turn_rate),
            reach1: corner_reach(p.tractor_length, p.tractor_width, p.tractor_rear_overhang),
            reach2: corner_reach(p.trailer_length, p.trailer_width, p.trailer_rear_overhang),
        }
    }

    /// A trailer with validated parameters; the error names the bad field.
    pub fn new(params: TrailerParams) -> Result<Self, ParamError> {
        let p = params;
        let pos = "a positive number";
        let nonneg = "zero or positive";
        check(p.turn_rate, p.turn_rate > 0.0, "turn_rate", pos)?;
        check(p.wheelbase, p.wheelbase > 0.0, "wheelbase", pos)?;
        check(
            p.trailer_wheelbase,
            p.trailer_wheelbase > 0.0,
            "trailer_wheelbase",
            pos,
        )?;
        check(p.hitch_offset, true, "hitch_offset", "finite")?;
        check(p.speed_max, p.speed_max > 0.0, "speed_max", pos)?;
        check(
            p.jackknife_limit,
            p.jackknife_limit > 0.0 && p.jackknife_limit < PI,
            "jackknife_limit",
            "in (0, π)",
        )?;
        check(
            p.tractor_length,
            p.tractor_length > 0.0,
            "tractor_length",
            pos,
        )?;
        check(p.tractor_width, p.tractor_width > 0.0, "tractor_width", pos)?;
        check(
            p.tractor_rear_overhang,
            true,
            "tractor_rear_overhang",
            "finite",
        )?;
        check(
            p.trailer_length,
            p.trailer_length > 0.0,
            "trailer_length",
            pos,
        )?;
        check(p.trailer_width, p.trailer_width > 0.0, "trailer_width", pos)?;
        check(
            p.trailer_rear_overhang,
            true,
            "trailer_rear_overhang",
            "finite",
        )?;
        check(p.max_substep, p.max_substep > 0.0, "max_substep", pos)?;
        check(
            p.heading_weight,
            p.heading_weight >= 0.0,
            "heading_weight",
            nonneg,
        )?;
        check(
            p.trailer_weight,
            p.trailer_weight >= 0.0,
            "trailer_weight",
            nonneg,
        )?;
        Ok(Self::build(params))
    }

    /// The parameters.
    pub fn params(&self) -> &TrailerParams {
        &self.params
    }

    /// The recommended propagation for this system: 0.1 s steps, controls
    /// held for 2 to 20 steps (0.2 s to 2 s).
    pub fn default_propagation() -> Propagation {
        Propagation {
            step: 0.1,
            min_steps: 2,
            max_steps: 20,
        }
    }

    /// The steering limit `atan(L1 Ω)`, rad.
    pub fn max_steer(&self) -> f32 {
        self.max_steer
    }

    /// The hitch angle `θ1 − θ2` of a state, on the circle.
    #[inline]
    pub fn hitch_angle(&self, x: &[f32; 4]) -> f32 {
        angle_diff(x[2], x[3])
    }

    /// The hitch point.
    pub fn hitch(&self, x: &[f32; 4]) -> [f32; 2] {
        let a = self.params.hitch_offset;
        [x[0] - a * cos(x[2]), x[1] - a * sin(x[2])]
    }

    /// The middle of the trailer's axle.
    pub fn trailer_axle(&self, x: &[f32; 4]) -> [f32; 2] {
        let h = self.hitch(x);
        let l2 = self.params.trailer_wheelbase;
        [h[0] - l2 * cos(x[3]), h[1] - l2 * sin(x[3])]
    }

    /// The tractor's and the trailer's body rectangles, for collisions and drawing.
    pub fn bodies(&self, x: &[f32; 4]) -> [OrientedRect; 2] {
        let p = &self.params;
        let (c1, s1) = (cos(x[2]), sin(x[2]));
        let (c2, s2) = (cos(x[3]), sin(x[3]));
        let o1 = 0.5 * p.tractor_length - p.tractor_rear_overhang;
        let tractor = OrientedRect {
            center: [x[0] + o1 * c1, x[1] + o1 * s1],
            axis: [c1, s1],
            half: [0.5 * p.tractor_length, 0.5 * p.tractor_width],
        };
        let axle = self.trailer_axle(x);
        let o2 = 0.5 * p.trailer_length - p.trailer_rear_overhang;
        let trailer = OrientedRect {
            center: [axle[0] + o2 * c2, axle[1] + o2 * s2],
            axis: [c2, s2],
            half: [0.5 * p.trailer_length, 0.5 * p.trailer_width],
        };
        [tractor, trailer]
    }

    /// `ẋ = f(x, u)`.
    pub fn derivative(&self, x: &[f32; 4], u: &[f32; 2]) -> [f32; 4] {
        self.derivative_at_rate(x, u, self.yaw_rate(u))
    }

    /// `ẋ = f(x, u)` with the tractor's turn rate `w1 = yaw_rate(u)`
    /// computed by the caller, once per control: the same bits as
    /// [`Trailer::derivative`]. The hitch-offset term `a·w1·cos φ` is left
    /// out when it is a zero that cannot change the difference: `a = 0`,
    /// `w1` finite (so the term is ±0) and `y = u·sin φ` a non-zero number
    /// (so `y − (±0) = y` exactly).
    #[inline]
    fn derivative_at_rate(&self, x: &[f32; 4], u: &[f32; 2], w1: f32) -> [f32; 4] {
        let p = &self.params;
        let phi = x[2] - x[3];
        let a = p.hitch_offset;
        let y = u[0] * sin(phi);
        let w2 = if a == 0.0 && w1.is_finite() && y != 0.0 {
            y / p.trailer_wheelbase
        } else {
            (y - a * w1 * cos(phi)) / p.trailer_wheelbase
        };
        [u[0] * cos(x[2]), u[0] * sin(x[2]), w1, w2]
    }

    /// The tractor's turn rate `θ̇1` under a control, rad/s.
    #[inline]
    pub fn yaw_rate(&self, u: &[f32; 2]) -> f32 {
        u[0] / self.params.wheelbase * libm::tanf(u[1])
    }

    fn substeps(&self, dt: f32) -> (u32, f32) {
        let n = libm::ceilf(dt / self.params.max_substep);
        let n = if n.is_finite() && n >= 1.0 {
            (n as u32).min(MAX_SUBSTEPS)
        } else {
            1
        };
        (n, dt / n as f32)
    }

    /// The largest rate of the trailer's heading, `v_max (1 + |a| Ω) / L2`, rad/s.
    #[inline]
    fn trailer_rate(&self) -> f32 {
        let p = &self.params;
        p.speed_max * (1.0 + p.hitch_offset.abs() * p.turn_rate) / p.trailer_wheelbase
    }

    /// [`System::time_lower_bound_box`], the tractor's heading given by its
    /// cosine and sine `cos_sin_b`: the car's box bound on the tractor's
    /// coordinates and the trailer's heading gap, each less its slack.
    fn box_bound(&self, lo: &[f32; 4], hi: &[f32; 4], b: &[f32; 4], cos_sin_b: [f32; 2]) -> f32 {
        let p = &self.params;
        let pose = |x: &[f32; 4]| [x[0], x[1], x[2]];
        let tractor = dubins::box_time_lower_bound(
            &pose(lo),
            &pose(hi),
            &pose(b),
            cos_sin_b,
            p.turn_rate,
            p.speed_max,
        );
        self.box_bound_of_tractor(tractor, lo[3], hi[3], b[3])
    }

    /// The box bound from the car's box bound `tractor` of the tractor's
    /// coordinates: that less its slack, or the time the trailer's heading
    /// needs to reach `b3` from the cell's interval `[lo3, hi3]` (less its
    /// slack), whichever is larger.
    #[inline]
    fn box_bound_of_tractor(&self, tractor: f32, lo3: f32, hi3: f32, b3: f32) -> f32 {
        let t_trailer = angle_gap(lo3, hi3, b3) / self.trailer_rate() * crate::index::BOX_SLACK;
        let t = (tractor * TRACTOR_SLACK).max(t_trailer);
        if t.is_nan() {
            0.0
        } else {
            t
        }
    }

    /// `true` when the bodies of `x`, thickened by `r`, are inside the bounds and clear.
    pub fn bodies_free(&self, world: &World<'_>, x: &[f32; 4], r: [f32; 2]) -> bool {
        let [a, b] = self.bodies(x);
        world.rect_free(&a, r[0]) && world.rect_free(&b, r[1])
    }

    /// Checks one piece `a → b` of `h` seconds under `u` (see the module docs).
    fn piece_valid(
        &self,
        world: &World<'_>,
        a: &[f32; 4],
        b: &[f32; 4],
        u: &[f32; 2],
        h: f32,
    ) -> bool {
        if !b.iter().all(|v| v.is_finite()) {
            return false;
        }
        let p = &self.params;
        let w1 = self.yaw_rate(u).abs();
        let vh = u[0] + p.hitch_offset.abs() * w1;
        let beta = (w1 + vh / p.trailer_wheelbase) * MARGIN;
        let lim = p.jackknife_limit;
        let (ja, jb) = (self.hitch_angle(a).abs(), self.hitch_angle(b).abs());
        if !(ja <= lim && jb <= lim && (lim - ja) + (lim - jb) >= beta * h) {
            return false;
        }
        let grow1 = 0.5 * h * (u[0] + w1 * self.reach1) * MARGIN;
        let grow2 = 0.5 * h * vh * (1.0 + self.reach2 / p.trailer_wheelbase) * MARGIN;
        self.bodies_free(world, a, [grow1, grow2]) && self.bodies_free(world, b, [grow1, grow2])
    }
}

impl System for Trailer {
    type State = [f32; 4];
    type Control = [f32; 2];
    type Goal = PositionGoal;
    const NAME: &'static str = "trailer";

    fn angular(&self) -> &'static [bool] {
        &[false, false, true, true]
    }

    fn metric_weights(&self) -> [f32; 4] {
        [
            1.0,
            1.0,
            self.params.heading_weight,
            self.params.trailer_weight,
        ]
    }

    fn step(&self, x: &[f32; 4], u: &[f32; 2], dt: f32) -> [f32; 4] {
        if dt.is_nan() || dt <= 0.0 {
            return *x;
        }
        let (n, h) = self.substeps(dt);
        let w1 = self.yaw_rate(u);
        let mut s = *x;
        for _ in 0..n {
            s = rk4(&s, h, |y| self.derivative_at_rate(y, u, w1));
        }
        s[2] = wrap_angle(s[2]);
        s[3] = wrap_angle(s[3]);
        s
    }

    fn sample_control(&self, rng: &mut Rng) -> [f32; 2] {
        [
            self.params.speed_max * rng.unit_open_low(),
            rng.range(-self.max_steer, self.max_steer),
        ]
    }

    fn control_valid(&self, u: &[f32; 2]) -> bool {
        u[0] > 0.0 && u[0] <= self.params.speed_max && u[1].abs() <= self.max_steer
    }

    /// Position uniform in the world's bounds, `θ1` uniform in `[-π, π)`,
    /// hitch angle uniform within the jackknife limit.
    fn sample_state(&self, world: &World<'_>, rng: &mut Rng) -> [f32; 4] {
        let (lo, hi) = (world.min(), world.max());
        let lim = self.params.jackknife_limit;
        let t1 = rng.range(-PI, PI);
        [
            rng.range(lo[0], hi[0]),
            rng.range(lo[1], hi[1]),
            t1,
            wrap_angle(t1 - rng.range(-lim, lim)),
        ]
    }

    fn state_valid(&self, world: &World<'_>, x: &[f32; 4]) -> bool {
        x.iter().all(|v| v.is_finite())
            && self.hitch_angle(x).abs() <= self.params.jackknife_limit
            && self.bodies_free(world, x, [0.0, 0.0])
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
        if self.piece_valid(world, a, b, u, dt) {
            return true;
        }
        let (n, h) = self.substeps(dt);
        if n == 1 {
            return false;
        }
        let w1 = self.yaw_rate(u);
        let mut s = *a;
        for _ in 0..n {
            let next = rk4(&s, h, |y| self.derivative_at_rate(y, u, w1));
            if !self.piece_valid(world, &s, &next, u, h) {
                return false;
            }
            s = next;
        }
        true
    }

    fn in_goal(&self, goal: &PositionGoal, x: &[f32; 4]) -> bool {
        goal.contains(x[0], x[1], x[2])
    }

    /// A pose from the goal set for the tractor, hitch angle uniform within the limit.
    fn sample_goal(&self, goal: &PositionGoal, _world: &World<'_>, rng: &mut Rng) -> [f32; 4] {
        let (x, y, th) = goal.sample(rng);
        let lim = self.params.jackknife_limit;
        [x, y, th, wrap_angle(th - rng.range(-lim, lim))]
    }

    fn goal_distance(&self, goal: &PositionGoal, x: &[f32; 4]) -> f32 {
        goal.distance(x[0], x[1])
    }

    /// `[cos θ1, sin θ1, cos h, sin h]`, `h` the hitch angle.
    fn prepare(&self, x: &[f32; 4]) -> super::Prepared {
        let h = self.hitch_angle(x);
        [cos(x[2]), sin(x[2]), cos(h), sin(h)]
    }

    /// The larger of the tractor's Dubins bound and the trailer's heading
    /// bound (see the module docs).
    fn time_lower_bound(&self, a: &[f32; 4], b: &[f32; 4]) -> f32 {
        self.time_lower_bound_prepared(a, &self.prepare(a), b, &self.prepare(b))
    }

    #[inline]
    fn time_lower_bound_prepared(
        &self,
        a: &[f32; 4],
        pa: &super::Prepared,
        b: &[f32; 4],
        pb: &super::Prepared,
    ) -> f32 {
        let rho = 1.0 / self.params.turn_rate;
        let l = dubins::length_lower_bound_offset(b[0] - a[0], b[1] - a[1], pa, pb, rho);
        let v = self.params.speed_max;
        dubins::time_and_gap_lane(l, v, TRACTOR_SLACK, b[3] - a[3], self.trailer_rate())
    }

    /// [`super::dubins::length_lower_bounds`]
    /// on the tractors' poses, four at a time, then the trailer's term.
    fn time_lower_bounds_prepared(
        &self,
        from: &[[f32; 4]],
        pf: &[super::Prepared],
        to: &[f32; 4],
        pt: &super::Prepared,
        out: &mut [f32],
        _limit: f32,
    ) {
        let rho = 1.0 / self.params.turn_rate;
        dubins::time_and_gap_bounds_of(
            from,
            pf,
            [to[0], to[1]],
            pt,
            rho,
            (self.params.speed_max, TRACTOR_SLACK),
            (to[3], self.trailer_rate()),
            out,
            |x| [x[0], x[1], x[3]],
        );
    }

    /// The car's box bound on the tractor's coordinates and the trailer's
    /// heading gap, each less its slack (see the module docs).
    fn time_lower_bound_box(&self, lo: &[f32; 4], hi: &[f32; 4], b: &[f32; 4]) -> f32 {
        self.box_bound(lo, hi, b, [cos(b[2]), sin(b[2])])
    }

    /// [`System::time_lower_bound_box`] with the tractor's cosine and sine
    /// from `pb` (the same bits: [`System::prepare`] computes them alike).
    fn time_lower_bound_box_prepared(
        &self,
        lo: &[f32; 4],
        hi: &[f32; 4],
        b: &[f32; 4],
        pb: &super::Prepared,
    ) -> f32 {
        self.box_bound(lo, hi, b, [pb[0], pb[1]])
    }

    /// `N` cells' tractor terms in the lanes of one register on x86-64
    /// (`dubins::box_time_lower_bounds_lanes`, as the car's), then each
    /// cell's trailer term: the same bits as `N` calls.
    #[cfg(target_arch = "x86_64")]
    fn time_lower_bound_boxes_prepared<const N: usize>(
        &self,
        lo: [&[f32; 4]; N],
        hi: [&[f32; 4]; N],
        b: &[f32; 4],
        pb: &super::Prepared,
    ) -> [f32; N] {
        let p = &self.params;
        let pose = |x: &[f32; 4]| [x[0], x[1], x[2]];
        let (lo_t, hi_t) = (lo.map(pose), hi.map(pose));
        let tractor = dubins::box_time_lower_bounds_lanes(
            lo_t.each_ref(),
            hi_t.each_ref(),
            &pose(b),
            [pb[0], pb[1]],
            p.turn_rate,
            p.speed_max,
        );
        core::array::from_fn(|k| self.box_bound_of_tractor(tractor[k], lo[k][3], hi[k][3], b[3]))
    }
    /// Distance to the goal disc over `v_max`, or the heading error beyond
    /// the tolerance over `Ω v_max`, whichever is larger (see the module docs).
    fn goal_time_lower_bound(&self, goal: &PositionGoal, x: &[f32; 4]) -> f32 {
        let p = &self.params;
        let v = p.speed_max;
        let t_pos = goal.distance(x[0], x[1]) / v;
        let t_head = goal.heading.map_or(0.0, |(h, tol)| {
            (angle_diff(x[2], h).abs() - tol).max(0.0) / (p.turn_rate * v)
        });
        let t = t_pos.max(t_head);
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
    fn bad_parameters_name_their_field() {
        let e = Trailer::new(TrailerParams {
            jackknife_limit: 4.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "jackknife_limit");
        let e = Trailer::new(TrailerParams {
            trailer_width: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "trailer_width");
        assert_eq!(
            Trailer::new(TrailerParams::default()).unwrap(),
            Trailer::default()
        );
    }

    #[test]
    fn goal_time_bound_by_hand() {
        let t = Trailer::default();
        let mut g = PositionGoal::disc([10.0, 0.0], 1.0);
        assert_eq!(t.goal_time_lower_bound(&g, &[0.0, 0.0, 0.0, 0.0]), 9.0);
        assert_eq!(t.goal_time_lower_bound(&g, &[10.5, 0.0, 2.0, 2.0]), 0.0);
        // Heading π/2 ± 0.1 from heading 0: (π/2 − 0.1) / (Ω v) = 2.94 s
        // inside the disc, the position bound outside.
        g.heading = Some((PI / 2.0, 0.1));
        let got = t.goal_time_lower_bound(&g, &[10.0, 0.0, 0.0, 0.0]);
        assert!((got - (PI / 2.0 - 0.1) / 0.5).abs() < 1e-5, "{got}");
        assert_eq!(t.goal_time_lower_bound(&g, &[0.0, 0.0, 0.0, 0.0]), 9.0);
        assert_eq!(t.goal_time_lower_bound(&g, &[10.0, 0.0, 1.6, 1.6]), 0.0);
    }

    #[test]
    fn bodies_follow_the_state() {
        let t = Trailer::default();
        let [a, b] = t.bodies(&[0.0, 0.0, 0.0, 0.0]);
        assert!((a.center[0] - 0.5).abs() < 1e-6 && a.center[1] == 0.0);
        // Trailer axle at x = −1.5, body from −1.9 to 0.1.
        assert!((b.center[0] + 0.9).abs() < 1e-6, "{b:?}");
        assert_eq!(t.trailer_axle(&[0.0; 4]), [-1.5, 0.0]);
    }
}
