//! Systems: the dynamics a planner plans for, in OMPL's decomposition.
//!
//! A [`System`] bundles what OMPL splits over `StatePropagator`,
//! `ControlSampler` and `StateValidityChecker`:
//!
//! * **dynamics**: [`System::step`] advances a state by one fixed integration
//!   step `dt` under a control held constant (RK4 via [`rk4`], or a closed form
//!   where one exists);
//! * **control sampling**: [`System::sample_control`] draws a control inside
//!   the bounds; the *directed* sampler (best of `k` toward a target) is shared
//!   by all systems and lives in [`crate::problem::Problem::extend_toward`];
//! * **validity**: [`System::state_valid`] for one state and
//!   [`System::transition_valid`] for the swept set between two consecutive
//!   integration states, so that a whole motion is checked, not just its end;
//! * **the baseline metric** ([`System::distance`]): weighted Euclidean with
//!   angles compared on the circle, the "standard" selector of the paper;
//! * **goals**: a system-specific goal region with a membership test and a
//!   sampler for goal bias.
//!
//! Every trajectory cost in this crate is its duration.

pub mod dubins;
pub mod dubins_words;
pub mod pendulum;
pub mod trailer;

use crate::math::angle_diff;
use crate::rng::Rng;
use crate::world::World;
use core::fmt::Debug;

/// A fixed-size vector of `f32` coordinates (states and controls).
pub trait Vector: Copy + Default + PartialEq + Debug + AsRef<[f32]> + AsMut<[f32]> {
    /// The all-zero vector, usable in `const` items.
    const ZERO: Self;
    /// Number of coordinates.
    const DIM: usize;
}

impl<const N: usize> Vector for [f32; N]
where
    [f32; N]: Default,
{
    const ZERO: Self = [0.0; N];
    const DIM: usize = N;
}

/// What a system computes once per state so that the bounds and feature
/// maps evaluated for many pairs need no transcendental per pair: for the
/// three systems here, the cosine and sine of up to two of the state's
/// angles (see each system's [`System::prepare`]).
///
/// A selector's index computes it when a node is inserted and keeps it
/// beside the node; a query computes it once for its target.
pub type Prepared = [f32; 4];

/// A state together with its [`Prepared`] quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedState<X> {
    /// The state.
    pub state: X,
    /// `system.prepare(&state)`.
    pub prepared: Prepared,
}

impl<X: Vector> PreparedState<X> {
    /// Prepares `state` for `system`.
    #[inline]
    pub fn new<S: System<State = X>>(system: &S, state: &X) -> Self {
        PreparedState {
            state: *state,
            prepared: system.prepare(state),
        }
    }
}

/// A dynamical system with its validity rules and its baseline metric.
pub trait System {
    /// The state vector.
    type State: Vector;
    /// The control vector (held constant for a control's duration).
    type Control: Vector;
    /// The goal region.
    type Goal: Copy + Debug;

    /// Short machine name, as used in scene files (`"dubins"`, ...).
    const NAME: &'static str;

    /// For each state coordinate, whether it is an angle (compared on the circle).
    fn angular(&self) -> &'static [bool];

    /// Per-coordinate weights of the baseline metric.
    fn metric_weights(&self) -> Self::State;

    /// Advances `x` by one integration step of `dt` seconds under `u`.
    fn step(&self, x: &Self::State, u: &Self::Control, dt: f32) -> Self::State;

    /// A control drawn uniformly inside the control bounds.
    fn sample_control(&self, rng: &mut Rng) -> Self::Control;

    /// `true` when `u` lies inside the control bounds.
    fn control_valid(&self, u: &Self::Control) -> bool;

    /// A state drawn uniformly from the state space (positions inside the world).
    fn sample_state(&self, world: &World<'_>, rng: &mut Rng) -> Self::State;

    /// `true` when the state satisfies every constraint and its body is collision free.
    fn state_valid(&self, world: &World<'_>, x: &Self::State) -> bool;

    /// `true` when the whole motion from `a` to `b` (one integration step
    /// under `u`) is valid. Implementations must check the swept body, not
    /// only `b`; `a` is known to be valid.
    fn transition_valid(
        &self,
        world: &World<'_>,
        a: &Self::State,
        b: &Self::State,
        u: &Self::Control,
        dt: f32,
    ) -> bool;

    /// `true` when `x` is in the goal region.
    fn in_goal(&self, goal: &Self::Goal, x: &Self::State) -> bool;

    /// A state drawn from the goal region (used for goal bias).
    fn sample_goal(&self, goal: &Self::Goal, world: &World<'_>, rng: &mut Rng) -> Self::State;

    /// How far `x` is from the goal region, in the units of the goal (0 inside).
    fn goal_distance(&self, goal: &Self::Goal, x: &Self::State) -> f32;

    /// Puts a state into canonical form (angles wrapped into `[-π, π)`).
    fn normalize(&self, x: &mut Self::State) {
        let ang = self.angular();
        for (v, &is_angle) in x.as_mut().iter_mut().zip(ang) {
            if is_angle {
                *v = crate::math::wrap_angle(*v);
            }
        }
    }

    /// The baseline ("Euclidean") metric: weighted Euclidean distance with
    /// angles compared on the circle.
    fn distance(&self, a: &Self::State, b: &Self::State) -> f32 {
        crate::math::sqrt(weighted_sq_distance(
            a.as_ref(),
            b.as_ref(),
            self.metric_weights().as_ref(),
            self.angular(),
        ))
    }

    /// A lower bound on the obstacle-free minimum time from `a` to `b`,
    /// cheap enough to prune candidate nodes before scoring them.
    fn time_lower_bound(&self, a: &Self::State, b: &Self::State) -> f32;

    /// The per-state quantities ([`Prepared`]) that
    /// [`System::time_lower_bound_prepared`] and the system's feature maps
    /// reuse. The default, all zeros, is for systems that need none.
    fn prepare(&self, _x: &Self::State) -> Prepared {
        [0.0; 4]
    }

    /// [`System::time_lower_bound`] from states prepared with
    /// [`System::prepare`]: it must return exactly the same bits (systems
    /// implement the unprepared form through this one, or leave this
    /// default, which ignores the prepared quantities).
    fn time_lower_bound_prepared(
        &self,
        a: &Self::State,
        _pa: &Prepared,
        b: &Self::State,
        _pb: &Prepared,
    ) -> f32 {
        self.time_lower_bound(a, b)
    }

    /// [`System::time_lower_bound_prepared`] of each `from[i]` (prepared
    /// `pf[i]`) to `to`, into `out[i]`, for `i` below the shortest slice:
    /// the same bits as one call each. Systems override it with a loop the
    /// compiler can vectorise; the default calls the single form.
    ///
    /// A caller that only needs the bounds at most `limit` (a bounded
    /// search drops the nodes above its current best) passes that limit:
    /// each `out[i]` whose bound is `≤ limit` gets exactly that bound's
    /// bits, every other one a lower bound on the true time `> limit`
    /// (possibly a cheaper, looser one), as in
    /// [`System::refine_time_lower_bounds`]; with `f32::INFINITY` (or NaN)
    /// every bound is exact. The default ignores `limit`.
    fn time_lower_bounds_prepared(
        &self,
        from: &[Self::State],
        pf: &[Prepared],
        to: &Self::State,
        pt: &Prepared,
        out: &mut [f32],
        _limit: f32,
    ) {
        for ((o, x), p) in out.iter_mut().zip(from).zip(pf) {
            *o = self.time_lower_bound_prepared(x, p, to, pt);
        }
    }

    /// Whether [`System::refine_time_lower_bounds`] can raise bounds (the
    /// default refines nothing).
    fn refines_bounds(&self) -> bool {
        false
    }

    /// Raises each `bounds[i]`, the [`System::time_lower_bounds_prepared`]
    /// of `from[i]` (prepared `pf[i]`) to `to`, to a tighter lower bound
    /// that costs more to compute, for the candidates a bounded search is
    /// about to score: a pure function of its inputs (the same bits for
    /// the same bound, state and target), never below the bound it was
    /// given and still a lower bound on the true time. The default leaves
    /// the bounds as they are.
    ///
    /// A caller that only needs the raised bounds at most `limit` (a
    /// bounded search drops the rest) passes that limit: each `bounds[i]`
    /// whose raised bound is `≤ limit` gets exactly that bound's bits,
    /// every other one some value `> limit`, so that work which can only
    /// show a bound to be above `limit` may be skipped; with
    /// `f32::INFINITY` every bound is exact.
    fn refine_time_lower_bounds(
        &self,
        _from: &[Self::State],
        _pf: &[Prepared],
        _to: &Self::State,
        _pt: &Prepared,
        _bounds: &mut [f32],
        _limit: f32,
    ) {
    }

    /// A lower bound on the time from `x` to any state of `goal` (0 inside
    /// it). Planners that prune by cost-to-come plus cost-to-go
    /// (Anytime-RRT, AO-RRT, SST, AO-EST) add it to a node's cost; it must
    /// never exceed the true remaining time, and should be *consistent*
    /// (it drops by at most `T` along any motion of duration `T`). The
    /// default, 0, is always safe and prunes by cost-to-come alone.
    fn goal_time_lower_bound(&self, _goal: &Self::Goal, _x: &Self::State) -> f32 {
        0.0
    }

    /// A lower bound on the obstacle-free minimum time to `b` from *any*
    /// state `a` whose canonical coordinates (angles wrapped into
    /// `[-π, π)`) lie in the box `lo ≤ a ≤ hi`; it must never exceed
    /// [`System::time_lower_bound`] of such an `a`, float rounding included.
    /// Spatial indexes evaluate it on their cells. The default, 0, is always
    /// valid and never prunes.
    fn time_lower_bound_box(&self, _lo: &Self::State, _hi: &Self::State, _b: &Self::State) -> f32 {
        0.0
    }

    /// [`System::time_lower_bound_box`] with `b`'s [`Prepared`] quantities
    /// `pb` ([`System::prepare`]), for systems whose cell bound reads them:
    /// the same bits. The default ignores `pb`.
    fn time_lower_bound_box_prepared(
        &self,
        lo: &Self::State,
        hi: &Self::State,
        b: &Self::State,
        pb: &Prepared,
    ) -> f32 {
        let _ = pb;
        self.time_lower_bound_box(lo, hi, b)
    }

    /// [`System::time_lower_bound_box_prepared`] of `N` cells at once (a
    /// search bounds an index node's two children, or up to four of its
    /// grandchildren, together): the same bits as `N` calls, which the
    /// default makes. Systems whose cell bound runs faster on several
    /// lanes together override it.
    fn time_lower_bound_boxes_prepared<const N: usize>(
        &self,
        lo: [&Self::State; N],
        hi: [&Self::State; N],
        b: &Self::State,
        pb: &Prepared,
    ) -> [f32; N] {
        core::array::from_fn(|k| self.time_lower_bound_box_prepared(lo[k], hi[k], b, pb))
    }
}

/// A lower bound on `|t − a|` for every `a` in `[lo, hi]` (0 inside),
/// for the box versions of the time lower bounds.
#[inline]
pub(crate) fn interval_gap(lo: f32, hi: f32, t: f32) -> f32 {
    (lo - t).max(t - hi).max(0.0)
}

/// A lower bound on the circular distance from angle `t` to every angle
/// in the canonical interval `[lo, hi]` (`-π ≤ lo ≤ hi < π`; 0 inside):
/// the distance to the interval's centre less its half-width, less
/// 10⁻⁴ rad so that float rounding never lifts it above the distance of
/// an angle inside.
#[inline]
pub(crate) fn angle_gap(lo: f32, hi: f32, t: f32) -> f32 {
    let mid = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo);
    let g = crate::math::angle_diff(t, mid).abs() - half - 1e-4;
    if g > 0.0 {
        g
    } else {
        0.0
    }
}

/// Squared weighted distance with angular coordinates compared on the circle.
#[inline]
pub fn weighted_sq_distance(a: &[f32], b: &[f32], w: &[f32], angular: &[bool]) -> f32 {
    let mut s = 0.0;
    for i in 0..a.len().min(b.len()).min(w.len()) {
        let d = if angular.get(i).copied().unwrap_or(false) {
            angle_diff(a[i], b[i])
        } else {
            a[i] - b[i]
        };
        let wd = w[i] * d;
        s += wd * wd;
    }
    s
}

/// One classical Runge–Kutta step for `ẋ = f(x)` with `f` given as a closure:
///
/// ```text
/// x' = x + dt/6 · (k1 + 2 k2 + 2 k3 + k4),   k1 = f(x), k2 = f(x + dt/2 k1), …
/// ```
///
/// The stages are [`nalgebra::SVector`] arithmetic (element-wise, evaluated
/// in the order written, nothing fused), so the result is the same bits on
/// every target; `core/src/system/mod.rs`'s tests pin it against a plain
/// array loop.
#[inline]
pub fn rk4<const N: usize>(x: &[f32; N], dt: f32, f: impl Fn(&[f32; N]) -> [f32; N]) -> [f32; N] {
    type V<const M: usize> = nalgebra::SVector<f32, M>;
    let eval = |v: &V<N>| V::<N>::from(f(&(*v).into()));
    let x0 = V::<N>::from(*x);
    let k1 = eval(&x0);
    let k2 = eval(&(x0 + k1 * (0.5 * dt)));
    let k3 = eval(&(x0 + k2 * (0.5 * dt)));
    let k4 = eval(&(x0 + k3 * dt));
    let sum = k1 + k2 * 2.0 + k3 * 2.0 + k4;
    (x0 + sum * (dt / 6.0)).into()
}

/// A goal region in the plane: a disc around a position, optionally with a
/// heading tolerance. Used by the car and the trailer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGoal {
    /// Centre of the goal disc.
    pub center: [f32; 2],
    /// Radius of the goal disc, > 0.
    pub radius: f32,
    /// Optional `(heading, tolerance)`: the heading must be within
    /// `tolerance` of `heading` on the circle.
    pub heading: Option<(f32, f32)>,
}

impl PositionGoal {
    /// A position-only goal.
    pub const fn disc(center: [f32; 2], radius: f32) -> Self {
        PositionGoal {
            center,
            radius,
            heading: None,
        }
    }

    /// Membership of the pose `(x, y, θ)`.
    pub fn contains(&self, x: f32, y: f32, theta: f32) -> bool {
        let d2 = crate::math::norm2_sq([x - self.center[0], y - self.center[1]]);
        d2 <= self.radius * self.radius
            && self
                .heading
                .is_none_or(|(h, tol)| angle_diff(theta, h).abs() <= tol)
    }

    /// Distance from `(x, y)` to the disc (0 inside).
    pub fn distance(&self, x: f32, y: f32) -> f32 {
        let d = crate::math::sqrt(crate::math::norm2_sq([
            x - self.center[0],
            y - self.center[1],
        ]));
        (d - self.radius).max(0.0)
    }

    /// A pose drawn uniformly from the goal set.
    pub fn sample(&self, rng: &mut Rng) -> (f32, f32, f32) {
        let r = self.radius * crate::math::sqrt(rng.unit());
        let a = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
        let th = match self.heading {
            Some((h, tol)) => crate::math::wrap_angle(h + rng.range(-tol, tol)),
            None => rng.range(-core::f32::consts::PI, core::f32::consts::PI),
        };
        (
            self.center[0] + r * crate::math::cos(a),
            self.center[1] + r * crate::math::sin(a),
            th,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The array form `rk4` had before it used nalgebra.
    fn rk4_arrays<const N: usize>(
        x: &[f32; N],
        dt: f32,
        f: impl Fn(&[f32; N]) -> [f32; N],
    ) -> [f32; N] {
        let add = |a: &[f32; N], k: &[f32; N], h: f32| {
            let mut r = *a;
            for i in 0..N {
                r[i] = a[i] + k[i] * h;
            }
            r
        };
        let k1 = f(x);
        let k2 = f(&add(x, &k1, 0.5 * dt));
        let k3 = f(&add(x, &k2, 0.5 * dt));
        let k4 = f(&add(x, &k3, dt));
        let mut r = *x;
        for i in 0..N {
            r[i] = x[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (dt / 6.0);
        }
        r
    }

    #[test]
    fn rk4_equals_the_array_loop_bit_for_bit() {
        let mut rng = crate::rng::Rng::seed(4);
        let f = |y: &[f32; 4]| {
            [
                y[1],
                -libm::sinf(y[0]) + 0.3 * y[3],
                y[3],
                y[0] * y[2] - 1.0,
            ]
        };
        for _ in 0..20_000 {
            let x = [
                rng.range(-4.0, 4.0),
                rng.range(-9.0, 9.0),
                rng.range(-4.0, 4.0),
                rng.range(-9.0, 9.0),
            ];
            let dt = rng.range(0.0, 0.1);
            let (a, b) = (rk4(&x, dt, f), rk4_arrays(&x, dt, f));
            for (u, v) in a.iter().zip(&b) {
                assert_eq!(u.to_bits(), v.to_bits());
            }
        }
    }
}
