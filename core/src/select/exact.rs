//! The exact obstacle-free cost of the Dubins car: a perfect L4KDE.
//!
//! With unit cost per second and a forward-only car of top speed `v_max`
//! and minimum turning radius `ρ = 1 / Ω`, the obstacle-free minimum time
//! from one pose to another is the length of the shortest Dubins path
//! (Dubins 1957: one of LSL, LSR, RSL, RSR, RLR, LRL) divided by `v_max`:
//! driving at top speed is never slower, and a path driven slower than its
//! curvature limit allows is still a Dubins-feasible path. The
//! [`ExactDubinsScorer`] returns exactly that, computed by the
//! [`dubins_paths`] crate (`default-features = false, features = ["libm"]`:
//! no_std, every transcendental through `libm`; its `f32 % f32` becomes
//! `fmodf`, which `compiler_builtins` provides on Cortex-M and which is
//! exact, so host and Cortex-M agree bit for bit; a thumbv7m firmware
//! calling it links).
//!
//! **Its lower bound** is the car's [`System::time_lower_bound`]: the
//! straight-line distance between the two positions, raised by what the
//! turns at either end must cost
//! ([`heading_aware_length`](crate::system::dubins::heading_aware_length)),
//! over `v_max`. On an index cell the same formula at the cell's smallest
//! distance and angles ([`System::time_lower_bound_box`]).
//!
//! **Robustness.** OMPL's Dubins code aborts on an assertion for some
//! inputs; this scorer never panics and never returns NaN: non-finite poses
//! or a non-finite radius score `+∞`, coincident poses score 0, and the
//! result is clamped from below to the lower bound (so float rounding on
//! a straight path can never push the score under its bound, which the
//! bounded search relies on). Within about 10⁻⁶ of a discontinuity of the
//! Dubins distance (a goal exactly on the start's tangent, say) rounding may
//! land on the other side of it, as in any float implementation.

use super::TransitionScorer;
use crate::system::dubins::DubinsCar;
use crate::system::{Prepared, PreparedState, System};
use dubins_paths::f32::{DubinsPath, PosRot};

/// The length of the shortest Dubins path from pose `from` to pose `to`
/// (`[x, y, θ]`) with turning radius `rho`. Never NaN, never panics:
/// `+∞` for non-finite input or `rho ≤ 0`, 0 for identical poses.
pub fn dubins_length(from: &[f32; 3], to: &[f32; 3], rho: f32) -> f32 {
    let finite = from.iter().chain(to.iter()).all(|v| v.is_finite());
    if !(finite && rho > 0.0 && rho.is_finite()) {
        return f32::INFINITY;
    }
    let dx = to[0] - from[0];
    let dy = to[1] - from[1];
    if dx == 0.0 && dy == 0.0 && crate::math::angle_diff(to[2], from[2]) == 0.0 {
        return 0.0;
    }
    let q0 = PosRot::from_floats(from[0], from[1], from[2]);
    let q1 = PosRot::from_floats(to[0], to[1], to[2]);
    if let Ok(path) = DubinsPath::shortest_from(q0, q1, rho) {
        let len = path.length();
        if len.is_finite() {
            return len;
        }
    }
    // LSL and RSR cannot both fail (their p² add up to 4 + 2d² − 4cos(α−β)
    // ≥ 0) unless rounding makes both a hair negative, which no test has
    // produced; answer a length above the bound rather than NaN.
    crate::math::sqrt(dx * dx + dy * dy) + 2.0 * core::f32::consts::TAU * rho
}

/// The exact obstacle-free minimum time of `car` from `from` to `to`:
/// the Dubins length with radius `1 / turn_rate` over `speed_max`, never
/// below [`System::time_lower_bound`].
pub fn dubins_time(car: &DubinsCar, from: &[f32; 3], to: &[f32; 3]) -> f32 {
    let lb = car.time_lower_bound(from, to);
    dubins_time_above(car, from, to, lb)
}

/// The Dubins time, never below `lb`.
fn dubins_time_above(car: &DubinsCar, from: &[f32; 3], to: &[f32; 3], lb: f32) -> f32 {
    let p = car.params();
    let len = dubins_length(from, to, 1.0 / p.turn_rate);
    let t = len / p.speed_max;
    if t.is_nan() {
        f32::INFINITY
    } else {
        t.max(lb)
    }
}

/// Scores a transition by its exact obstacle-free minimum time (see the
/// module docs): the "perfect L4KDE" selector, `--selector exact`.
#[derive(Clone, Copy, Debug)]
pub struct ExactDubinsScorer {
    /// Candidates per [`TransitionScorer::score_batch`] call in a bounded
    /// search (default 1: each Dubins evaluation is independent, so small
    /// batches only tighten the bound sooner).
    pub batch: usize,
}

impl Default for ExactDubinsScorer {
    fn default() -> Self {
        ExactDubinsScorer { batch: 1 }
    }
}

impl TransitionScorer<DubinsCar> for ExactDubinsScorer {
    fn name(&self) -> &'static str {
        "exact"
    }

    super::prepared_time_scorer!(DubinsCar);

    fn lower_bound(&self, car: &DubinsCar, from: &[f32; 3], to: &[f32; 3]) -> f32 {
        car.time_lower_bound(from, to)
    }

    fn score_prepared(
        &mut self,
        car: &DubinsCar,
        from: &[[f32; 3]],
        prepared: &[Prepared],
        to: &PreparedState<[f32; 3]>,
        out: &mut [f32],
    ) {
        // The clamps first (the bound, raised to the six-word bound), four
        // or eight lanes at a time, then the Dubins lengths.
        super::raised_time_bounds(car, from, prepared, to, out);
        for (o, x) in out.iter_mut().zip(from) {
            *o = dubins_time_above(car, x, &to.state, *o);
        }
    }

    /// The Dubins lengths clamped to the bounds given in `scores` (the
    /// same bits as [`TransitionScorer::score_prepared`]: a NaN bound
    /// passed as `−∞` clamps nothing either way).
    fn score_prepared_bounded(
        &mut self,
        car: &DubinsCar,
        from: &[[f32; 3]],
        _prepared: &[Prepared],
        to: &PreparedState<[f32; 3]>,
        scores: &mut [f32],
    ) {
        for (o, x) in scores.iter_mut().zip(from) {
            *o = dubins_time_above(car, x, &to.state, *o);
        }
    }

    /// The car's six-word bound ([`System::refine_time_lower_bounds`]).
    fn refines(&self, _car: &DubinsCar) -> bool {
        true
    }

    fn refine_bounds(
        &self,
        car: &DubinsCar,
        from: &[[f32; 3]],
        prepared: &[Prepared],
        to: &PreparedState<[f32; 3]>,
        bounds: &mut [f32],
        limit: f32,
    ) {
        car.refine_time_lower_bounds(from, prepared, &to.state, &to.prepared, bounds, limit);
    }

    fn lower_bound_prepared(
        &self,
        car: &DubinsCar,
        from: &[f32; 3],
        prepared: &Prepared,
        to: &PreparedState<[f32; 3]>,
    ) -> f32 {
        car.time_lower_bound_prepared(from, prepared, &to.state, &to.prepared)
    }

    fn lower_bounds_prepared(
        &self,
        car: &DubinsCar,
        from: &[[f32; 3]],
        prepared: &[Prepared],
        to: &PreparedState<[f32; 3]>,
        out: &mut [f32],
        limit: f32,
    ) {
        car.time_lower_bounds_prepared(from, prepared, &to.state, &to.prepared, out, limit);
    }

    fn lower_bound_box(&self, car: &DubinsCar, lo: &[f32; 3], hi: &[f32; 3], to: &[f32; 3]) -> f32 {
        car.time_lower_bound_box(lo, hi, to)
    }

    fn lower_bound_box_prepared(
        &self,
        car: &DubinsCar,
        lo: &[f32; 3],
        hi: &[f32; 3],
        to: &PreparedState<[f32; 3]>,
    ) -> f32 {
        car.time_lower_bound_box_prepared(lo, hi, &to.state, &to.prepared)
    }

    fn lower_bound_boxes_prepared<const N: usize>(
        &self,
        car: &DubinsCar,
        lo: [&[f32; 3]; N],
        hi: [&[f32; 3]; N],
        to: &PreparedState<[f32; 3]>,
    ) -> [f32; N] {
        car.time_lower_bound_boxes_prepared(lo, hi, &to.state, &to.prepared)
    }

    fn batch_hint(&self) -> usize {
        self.batch
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::system::dubins::DubinsParams;
    use core::f32::consts::PI;

    fn oracle(from: &[f32; 3], to: &[f32; 3], rho: f64) -> f64 {
        use dubins_paths::f64::{DubinsPath, PosRot};
        let p0 = PosRot::from_floats(from[0].into(), from[1].into(), from[2].into());
        let p1 = PosRot::from_floats(to[0].into(), to[1].into(), to[2].into());
        DubinsPath::shortest_from(p0, p1, rho).unwrap().length()
    }

    #[test]
    fn known_lengths() {
        // Straight ahead.
        assert!((dubins_length(&[0.0, 0.0, 0.0], &[3.0, 0.0, 0.0], 1.0) - 3.0).abs() < 1e-5);
        // A half circle to the left: π ρ.
        let l = dubins_length(&[0.0, 0.0, 0.0], &[0.0, 2.0, PI], 1.0);
        assert!((l - PI).abs() < 1e-4, "{l}");
        // Same pose.
        assert_eq!(dubins_length(&[1.0, 2.0, 0.5], &[1.0, 2.0, 0.5], 0.7), 0.0);
        // Just behind, same heading: the car must loop around.
        let behind = dubins_length(&[0.0, 0.0, 0.0], &[-0.1, 0.0, 0.0], 1.0);
        assert!(behind > PI, "{behind}");
    }

    #[test]
    fn robust_on_awkward_inputs() {
        let cases: [([f32; 3], [f32; 3], f32); 8] = [
            ([0.0; 3], [f32::NAN, 0.0, 0.0], 1.0),
            ([0.0; 3], [f32::INFINITY, 0.0, 0.0], 1.0),
            ([0.0; 3], [1.0, 0.0, 0.0], 0.0),
            ([0.0; 3], [1.0, 0.0, 0.0], f32::INFINITY),
            ([0.0; 3], [1e-30, 0.0, 0.0], 1.0),
            ([1e6, -1e6, 3.0], [-1e6, 1e6, -3.0], 1e-6),
            ([0.0, 0.0, PI], [0.0, 0.0, -PI], 1.0),
            ([0.0, 0.0, 0.0], [2.0, 0.0, PI], 1.0),
        ];
        for (a, b, rho) in cases {
            let l = dubins_length(&a, &b, rho);
            assert!(!l.is_nan(), "{a:?} {b:?} {rho}");
            assert!(l >= 0.0);
        }
        let car = DubinsCar::default();
        assert_eq!(dubins_time(&car, &[0.0; 3], &[f32::NAN; 3]), f32::INFINITY);
        // Exactly opposite headings on the same spot, and grid-aligned poses.
        let mut rng = Rng::seed(11);
        for _ in 0..2000 {
            let q = |rng: &mut Rng| -> f32 { (rng.below(9) as f32 - 4.0) * 0.5 };
            let a = [
                q(&mut rng),
                q(&mut rng),
                (rng.below(8) as f32 - 4.0) * PI / 4.0,
            ];
            let b = [
                q(&mut rng),
                q(&mut rng),
                (rng.below(8) as f32 - 4.0) * PI / 4.0,
            ];
            let t = dubins_time(&car, &a, &b);
            assert!(
                t.is_finite() && t >= car.time_lower_bound(&a, &b),
                "{a:?} {b:?} {t}"
            );
        }
    }

    #[test]
    fn matches_the_f64_oracle_and_bounds_hold() {
        let mut rng = Rng::seed(5);
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let omega = rng.range(0.2, 3.0);
            let car = DubinsCar::new(DubinsParams {
                turn_rate: omega,
                speed_max: rng.range(0.5, 2.0),
                ..Default::default()
            })
            .unwrap();
            let span = if i % 2 == 0 { 2.0 } else { 30.0 };
            let a = [
                rng.range(-span, span),
                rng.range(-span, span),
                rng.range(-PI, PI),
            ];
            let b = [
                rng.range(-span, span),
                rng.range(-span, span),
                rng.range(-PI, PI),
            ];
            let rho = 1.0 / omega;
            let l = dubins_length(&a, &b, rho);
            let o = oracle(&a, &b, f64::from(rho));
            // f32 against f64: the same word almost always; rare near-ties
            // between words differ by rounding only.
            let err = (f64::from(l) - o).abs() / (1.0 + o);
            worst = worst.max(err);
            assert!(err < 1e-3, "{a:?} {b:?} rho {rho}: {l} vs {o}");
            // The lower bound never exceeds the exact time (unclamped).
            let lb = car.time_lower_bound(&a, &b);
            let exact = o / f64::from(car.params().speed_max);
            assert!(
                f64::from(lb) <= exact * (1.0 + 1e-6) + 1e-6,
                "{lb} > {exact}"
            );
            // ... and the box bound never exceeds the point bound.
            let lo = [a[0] - rng.range(0.0, 1.0), a[1] - rng.range(0.0, 1.0), -PI];
            let hi = [a[0] + rng.range(0.0, 1.0), a[1] + rng.range(0.0, 1.0), PI];
            assert!(car.time_lower_bound_box(&lo, &hi, &b) <= lb);
            let t = dubins_time(&car, &a, &b);
            assert!(t >= lb);
        }
        assert!(worst < 1e-3, "{worst}");
    }
}
