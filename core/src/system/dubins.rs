//! The Dubins car of the paper.
//!
//! State `(x, y, θ)`, control `(u_s, u_φ)`:
//!
//! ```text
//! ẋ = u_s cos θ,   ẏ = u_s sin θ,   θ̇ = u_s / L · tan u_φ
//! 0 < u_s ≤ v_max,  |u_φ| ≤ atan(L · Ω)
//! ```
//!
//! `Ω` is the turn-rate limit `dθ/ds` (curvature, 1 / minimum turning
//! radius). It is the parameter the paper conditions its network on. With
//! a constant control the motion is an arc, so [`System::step`] is exact:
//! the chord of the arc has length `u_s·dt·sinc(h)` at heading `θ + h`,
//! with `h = θ̇·dt / 2`, which is stable for straight motion too.
//!
//! The body is a disc of radius `car_radius` (0 is a point). The arc swept
//! by one step lies within `sagitta` of its chord, so the capsule around the
//! chord, thickened by `car_radius + sagitta`, contains the swept body:
//! [`System::transition_valid`] is exact and conservative, and no step can
//! tunnel through an obstacle.
//!
//! ## Time lower bound
//!
//! The car drives forward at most `v_max` along a path of curvature at
//! most `Ω`, so the time between two poses is at least the length of the
//! shortest such path (the Dubins length) over `v_max`.
//! [`System::time_lower_bound`] bounds that length from below without
//! computing it ([`heading_aware_length`]): not only the straight-line
//! distance `d`, but also what turning costs — a car must turn by the
//! heading difference at radius `ρ = 1/Ω` or more, and a start (or goal)
//! heading at angle `α` to the line between the two positions loses
//! `ρ(α − sin α)` against the straight line while it swings round. A
//! goal one metre straight behind the car, for example, is `ρπ ≈ 2.3` m
//! away, not 1 m. Two relaxations add to it ([`length_lower_bound`]):
//! the shortest path to the goal's *position* with any final heading, and
//! its mirror from the start's position ([`pose_to_point_length`]). Those
//! have closed forms (Bui et al.): a turn then a straight line outside
//! both turning circles, and a right turn then a left one (RL) inside one,
//! which is never shorter than `πρ`, so a node whose turning circle holds
//! the target — the car parked right beside it, the case a Euclidean
//! selector gets most wrong — is bounded by at least a half turn. The
//! learned and exact selectors clamp their scores to this bound and prune
//! by it, so a tighter bound scores fewer nodes: the RL term cut the nodes
//! the exact selector scores per query on the maze at Ω = 0.5 from 80 to
//! 12. Once those terms show the path is long enough for both turns
//! (`both_turns_lanes`), the losses of both ends add up,
//! `d + ρ(g(α) + g(β))`: for a far goal that is what the Dubins length
//! is, up to the straight part's slight tilt. Learned AO-RRT on the open
//! scene at Ω = 0.5 then runs 6 000 iterations in 9.5 % fewer
//! instructions, the same tree; learned RRT on the maze in 7.2 % fewer
//! and the trailer's in 7.0 % fewer (their trees change a little: a
//! prediction below the raised bound is clamped up to it).
//! [`System::time_lower_bound_box`] evaluates the heading-aware formula
//! at the smallest distance and angles over an index cell, and the
//! backward relaxation's `ρ·β` plus the tangent from the target's nearer
//! turning circle to the cell (`backward_tangent`): with that term the
//! exact selector runs 6 000 RRT iterations on the maze at Ω = 0.5 in 23 %
//! fewer instructions, the same tree.

use super::{PositionGoal, Prepared, System};
use crate::lanes::{F32x4, Lanes};
use crate::math::{
    angle_diff, atan2_approx, atan2_lanes, cos, sin, wrap_angle, ATAN2_APPROX_ERROR,
};
use crate::rng::Rng;
use crate::world::World;
use core::f32::consts::PI;

/// The physical parameters of the car. Defaults: `turn_rate = 1.38`,
/// `axle_length = 1`, `speed_max = 1`, `car_radius = 0.2`,
/// `heading_weight = 0.5`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DubinsParams {
    /// Ω, the maximum curvature `dθ/ds` in 1/m (minimum turning radius 1/Ω).
    pub turn_rate: f32,
    /// `L`, the axle length in m.
    pub axle_length: f32,
    /// `v_max`, the top (forward) speed in m/s.
    pub speed_max: f32,
    /// Radius of the car's disc footprint in m (0 = point robot).
    pub car_radius: f32,
    /// Weight of the heading difference (rad) in the baseline metric.
    pub heading_weight: f32,
}

impl Default for DubinsParams {
    fn default() -> Self {
        DubinsParams {
            turn_rate: 1.38,
            axle_length: 1.0,
            speed_max: 1.0,
            car_radius: 0.2,
            heading_weight: 0.5,
        }
    }
}

/// A system parameter that is out of its domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter's name, as in scene files.
    pub field: &'static str,
    /// What the parameter must satisfy.
    pub expected: &'static str,
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "parameter `{}` must be {}", self.field, self.expected)
    }
}

impl core::error::Error for ParamError {}

pub(crate) fn check(
    value: f32,
    ok: bool,
    field: &'static str,
    expected: &'static str,
) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ParamError { field, expected })
    }
}

/// The Dubins car (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DubinsCar {
    params: DubinsParams,
    max_steer: f32,
}

impl DubinsCar {
    /// A car with validated parameters.
    pub fn new(params: DubinsParams) -> Result<Self, ParamError> {
        let p = params;
        check(
            p.turn_rate,
            p.turn_rate > 0.0,
            "turn_rate",
            "a positive number",
        )?;
        check(
            p.axle_length,
            p.axle_length > 0.0,
            "axle_length",
            "a positive number",
        )?;
        check(
            p.speed_max,
            p.speed_max > 0.0,
            "speed_max",
            "a positive number",
        )?;
        check(
            p.car_radius,
            p.car_radius >= 0.0,
            "car_radius",
            "zero or positive",
        )?;
        check(
            p.heading_weight,
            p.heading_weight >= 0.0,
            "heading_weight",
            "zero or positive",
        )?;
        Ok(DubinsCar {
            params,
            max_steer: libm::atanf(p.axle_length * p.turn_rate),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &DubinsParams {
        &self.params
    }

    /// The steering limit `atan(L·Ω)` in rad.
    pub fn max_steer(&self) -> f32 {
        self.max_steer
    }

    /// Turn rate θ̇ of a control, in rad/s.
    #[inline]
    pub fn yaw_rate(&self, u: &[f32; 2]) -> f32 {
        u[0] / self.params.axle_length * libm::tanf(u[1])
    }
}

impl Default for DubinsCar {
    fn default() -> Self {
        DubinsCar {
            params: DubinsParams::default(),
            max_steer: libm::atanf(1.38),
        }
    }
}

/// `sin(h)/h`, stable at 0.
#[inline]
fn sinc(h: f32) -> f32 {
    if h.abs() < 1e-4 {
        1.0 - h * h / 6.0
    } else {
        sin(h) / h
    }
}

impl System for DubinsCar {
    type State = [f32; 3];
    type Control = [f32; 2];
    type Goal = PositionGoal;
    const NAME: &'static str = "dubins";

    fn angular(&self) -> &'static [bool] {
        &[false, false, true]
    }

    fn metric_weights(&self) -> [f32; 3] {
        [1.0, 1.0, self.params.heading_weight]
    }

    fn step(&self, x: &[f32; 3], u: &[f32; 2], dt: f32) -> [f32; 3] {
        let w = self.yaw_rate(u);
        let h = 0.5 * w * dt;
        let chord = u[0] * dt * sinc(h);
        let mid = x[2] + h;
        [
            x[0] + chord * cos(mid),
            x[1] + chord * sin(mid),
            wrap_angle(x[2] + 2.0 * h),
        ]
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

    fn sample_state(&self, world: &World<'_>, rng: &mut Rng) -> [f32; 3] {
        let (lo, hi) = (world.min(), world.max());
        [
            rng.range(lo[0], hi[0]),
            rng.range(lo[1], hi[1]),
            rng.range(-PI, PI),
        ]
    }

    fn state_valid(&self, world: &World<'_>, x: &[f32; 3]) -> bool {
        x.iter().all(|v| v.is_finite()) && world.disc_free([x[0], x[1]], self.params.car_radius)
    }

    fn transition_valid(
        &self,
        world: &World<'_>,
        a: &[f32; 3],
        b: &[f32; 3],
        u: &[f32; 2],
        dt: f32,
    ) -> bool {
        let h = (0.5 * self.yaw_rate(u) * dt).abs();
        // Sagitta of the arc over its chord: ρ(1 − cos h) = u_s·dt·sin²(h/2)/h.
        let sagitta = if h < 1e-6 {
            0.0
        } else {
            let s = sin(0.5 * h);
            u[0] * dt * s * s / h
        };
        // A hair of margin covers float rounding in the chord computation.
        let r = self.params.car_radius + sagitta + 1e-5;
        b.iter().all(|v| v.is_finite()) && world.capsule_free([a[0], a[1]], [b[0], b[1]], r)
    }

    fn in_goal(&self, goal: &PositionGoal, x: &[f32; 3]) -> bool {
        goal.contains(x[0], x[1], x[2])
    }

    fn sample_goal(&self, goal: &PositionGoal, _world: &World<'_>, rng: &mut Rng) -> [f32; 3] {
        let (x, y, th) = goal.sample(rng);
        [x, y, th]
    }

    fn goal_distance(&self, goal: &PositionGoal, x: &[f32; 3]) -> f32 {
        goal.distance(x[0], x[1])
    }

    /// [`length_lower_bound`] over `v_max` (see the module docs).
    fn time_lower_bound(&self, a: &[f32; 3], b: &[f32; 3]) -> f32 {
        self.time_lower_bound_prepared(a, &self.prepare(a), b, &self.prepare(b))
    }

    /// `[cos θ, sin θ, 0, 0]`.
    #[inline]
    fn prepare(&self, x: &[f32; 3]) -> Prepared {
        [cos(x[2]), sin(x[2]), 0.0, 0.0]
    }

    #[inline]
    fn time_lower_bound_prepared(
        &self,
        a: &[f32; 3],
        pa: &Prepared,
        b: &[f32; 3],
        pb: &Prepared,
    ) -> f32 {
        let rho = 1.0 / self.params.turn_rate;
        length_lower_bound(a, pa, b, pb, rho) / self.params.speed_max
    }

    /// The six-word bound ([`dubins_words`](super::dubins_words)): within
    /// a relative 10⁻⁵ (and the arctangent's error) of the Dubins time.
    fn refines_bounds(&self) -> bool {
        true
    }

    /// Each bound raised to the six-word bound over `v_max`, skipping the
    /// words that can only show a bound to exceed `limit` where the bound
    /// runs one pose at a time (targets without SIMD registers; see
    /// `dubins_words`).
    fn refine_time_lower_bounds(
        &self,
        from: &[[f32; 3]],
        pf: &[Prepared],
        to: &[f32; 3],
        pt: &Prepared,
        bounds: &mut [f32],
        limit: f32,
    ) {
        let rho = 1.0 / self.params.turn_rate;
        let scale = 1.0 / self.params.speed_max;
        raise_to_words_of(
            from,
            pf,
            [to[0], to[1]],
            pt,
            rho,
            scale,
            bounds,
            limit,
            |x| [x[0], x[1]],
        );
    }

    /// [`length_lower_bounds`] over `v_max`.
    fn time_lower_bounds_prepared(
        &self,
        from: &[[f32; 3]],
        pf: &[Prepared],
        to: &[f32; 3],
        pt: &Prepared,
        out: &mut [f32],
        limit: f32,
    ) {
        let rho = 1.0 / self.params.turn_rate;
        let v = self.params.speed_max;
        // Eight or four poses at a time in SIMD registers: all exact.
        #[cfg(target_arch = "x86_64")]
        {
            let _ = limit;
            length_lower_bounds(from, pf, to, pt, rho, out);
            for o in out.iter_mut().take(from.len().min(pf.len())) {
                *o /= v;
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        chord_first_time_bounds(
            from,
            pf,
            to,
            pt,
            rho,
            v,
            out,
            limit,
            length_lower_bound_scalar,
        );
    }

    fn goal_time_lower_bound(&self, goal: &PositionGoal, x: &[f32; 3]) -> f32 {
        // The car moves at most `speed_max` toward the goal disc.
        goal.distance(x[0], x[1]) / self.params.speed_max
    }

    /// The heading-aware part of [`System::time_lower_bound`]
    /// ([`heading_aware_length`]) with each of its four inputs replaced by
    /// its smallest value over the box: the distance to the box's
    /// rectangle, the heading gap to the box's heading interval, and the
    /// angles between the headings and the directions from the rectangle
    /// to `b` (an arc spanned by the rectangle's corners, as `b` lies
    /// outside it), then raised by both turns' losses (`both_turns_lanes`,
    /// at the cell's bound so far), as the node bound is.
    /// [`heading_aware_length`] and the raise grow with each input, so this
    /// never exceeds the bound of a pose in the box (whose bound is at least
    /// its heading-aware part); the angles lose `ANGLE_SLACK` and twice the
    /// arctangent approximation's error, and the result `2⁻¹⁸`, so that
    /// neither approximation nor float rounding can break that.
    fn time_lower_bound_box(&self, lo: &[f32; 3], hi: &[f32; 3], b: &[f32; 3]) -> f32 {
        let p = &self.params;
        let cos_sin_b = [cos(b[2]), sin(b[2])];
        box_time_lower_bound(lo, hi, b, cos_sin_b, p.turn_rate, p.speed_max)
    }

    /// [`System::time_lower_bound_box`] with `b`'s cosine and sine from
    /// `pb` (the same bits: [`System::prepare`] computes them alike).
    fn time_lower_bound_box_prepared(
        &self,
        lo: &[f32; 3],
        hi: &[f32; 3],
        b: &[f32; 3],
        pb: &Prepared,
    ) -> f32 {
        let p = &self.params;
        box_time_lower_bound(lo, hi, b, [pb[0], pb[1]], p.turn_rate, p.speed_max)
    }

    /// `N` cells in the lanes of one register on x86-64
    /// (`box_time_lower_bounds_lanes`), the same bits as `N` calls.
    #[cfg(target_arch = "x86_64")]
    fn time_lower_bound_boxes_prepared<const N: usize>(
        &self,
        lo: [&[f32; 3]; N],
        hi: [&[f32; 3]; N],
        b: &[f32; 3],
        pb: &Prepared,
    ) -> [f32; N] {
        let p = &self.params;
        box_time_lower_bounds_lanes(lo, hi, b, [pb[0], pb[1]], p.turn_rate, p.speed_max)
    }
}

/// [`System::time_lower_bound_box`] of a car with turn rate `turn_rate`
/// and top speed `speed_max` (see [`DubinsCar`]'s implementation), `b`'s
/// heading given by its cosine and sine `cos_sin_b`: never above
/// [`DubinsCar`]'s [`System::time_lower_bound`] from a pose in the box
/// `lo ≤ a ≤ hi` to `b`. The larger of the heading-aware formula, `ρ·α`,
/// and `ρ·β` plus [`backward_tangent`]. The trailer's tractor reuses it.
pub(crate) fn box_time_lower_bound(
    lo: &[f32; 3],
    hi: &[f32; 3],
    b: &[f32; 3],
    cos_sin_b: [f32; 2],
    turn_rate: f32,
    speed_max: f32,
) -> f32 {
    let (dx, dy) = rectangle_gap(lo, hi, b[0], b[1]);
    let d = crate::math::sqrt(crate::math::norm2_sq([dx, dy]));
    let rho = 1.0 / turn_rate;
    // Heading interval of the box as centre ± half-width.
    let (h_mid, h_half) = (0.5 * (lo[2] + hi[2]), 0.5 * (hi[2] - lo[2]));
    let slack = |x: f32| (x - ANGLE_SLACK).max(0.0);
    // A point's bound takes up to 2·ATAN2_APPROX_ERROR off its heading
    // difference (approximation and margin): the cell's loses as much.
    let turn = slack(angle_diff(b[2], h_mid).abs() - h_half - 2.0 * ATAN2_APPROX_ERROR);
    let (alpha, beta) = if dx > 0.0 || dy > 0.0 {
        let (p_mid, p_half) = direction_arc(lo, hi, b);
        // A point's bound may take up to 2·ATAN2_APPROX_ERROR off its
        // true angles (its own approximation, less its margin), so the
        // cell's angles lose that much more: the cell's bound stays
        // below the bound of every pose inside it.
        let margin = p_half + 2.0 * ATAN2_APPROX_ERROR;
        let gap = |c: f32, half: f32| slack(angle_diff(c, p_mid).abs() - half - margin);
        (gap(h_mid, h_half), gap(b[2], 0.0))
    } else {
        (0.0, 0.0)
    };
    // `alpha` and `beta` never exceed a pose's bearings (as computed, less
    // their error): each is `ρ` times at most the relaxation it bounds.
    let (ga, gb) = (turn_loss(alpha), turn_loss(beta));
    let length = heading_aware_of(d, turn, alpha, beta, ga, gb, rho)
        .max(bearing_length(alpha, rho))
        .max(bearing_length(beta, rho) + backward_tangent(lo, hi, b, cos_sin_b, rho));
    let length = both_turns_lanes(d, ga, gb, rho, length);
    let t = length / speed_max * crate::index::BOX_SLACK;
    if t.is_nan() {
        0.0
    } else {
        t
    }
}

/// [`box_time_lower_bound`] of `N` cells at once (2 or 4), their
/// arithmetic in the lanes of one [`F32x4`] (on x86-64, SSE2): the same
/// bits as `N` calls (`core/tests/lower_bounds.rs` checks them on random
/// and degenerate cells). Most of a cell bound is a chain of dependent
/// square roots, divisions and polynomials that one cell alone leaves the
/// vector units idle in, so two cells cost about one, and four (a search
/// bounding a node's grandchildren) little more. Each rectangle's
/// direction arc is computed per cell as in [`box_time_lower_bound`];
/// cells or targets with a non-finite coordinate or a heading outside
/// `[−π, π]` take the one-cell path.
#[cfg(target_arch = "x86_64")]
pub(crate) fn box_time_lower_bounds_lanes<const N: usize>(
    lo: [&[f32; 3]; N],
    hi: [&[f32; 3]; N],
    b: &[f32; 3],
    cos_sin_b: [f32; 2],
    turn_rate: f32,
    speed_max: f32,
) -> [f32; N] {
    // Finite coordinates and canonical headings (what the index holds):
    // `wrap_lanes` needs the angle differences within (−3π, 3π).
    let usual = |x: &[f32; 3]| x[0].is_finite() && x[1].is_finite() && x[2].abs() <= PI;
    let mut all_usual = usual(b);
    for k in 0..N {
        all_usual &= usual(lo[k]) & usual(hi[k]);
    }
    if N > 4 || !(all_usual && cos_sin_b.iter().all(|v| v.is_finite())) {
        return core::array::from_fn(|k| {
            box_time_lower_bound(lo[k], hi[k], b, cos_sin_b, turn_rate, speed_max)
        });
    }
    type V = F32x4;
    let c = V::splat;
    // Lane k holds cell min(k, N − 1): with two cells the last two lanes
    // repeat the second, and are ignored.
    // Per cell: the gap to the rectangle and, where `b` lies outside it,
    // the arc of directions from it to `b`.
    // (Plain loops rather than `array::from_fn`, whose closures the
    // compiler keeps out of line: the cells' chains would not interleave.)
    let mut gaps = [(0.0f32, 0.0f32); N];
    for (g, (l, h)) in gaps.iter_mut().zip(lo.iter().zip(&hi)) {
        *g = rectangle_gap(l, h, b[0], b[1]);
    }
    // Every arc is computed (an unused one costs nothing but lanes).
    let all = direction_arcs(lo, hi, b);
    let mut arcs = [(0.0f32, 0.0f32, 0.0f32); N];
    for (a, (&(dx, dy), &(mid, half))) in arcs.iter_mut().zip(gaps.iter().zip(&all)) {
        if dx > 0.0 || dy > 0.0 {
            *a = (mid, half, 1.0);
        }
    }
    let (dx, dy) = (spread::<N>(|k| gaps[k].0), spread::<N>(|k| gaps[k].1));
    let d = (dx * dx + dy * dy).sqrt();
    let rho = 1.0 / turn_rate;
    let (lo2, hi2) = (spread::<N>(|k| lo[k][2]), spread::<N>(|k| hi[k][2]));
    let (h_mid, h_half) = (c(0.5) * (lo2 + hi2), c(0.5) * (hi2 - lo2));
    let slack = |x: V| (x - c(ANGLE_SLACK)).max(c(0.0));
    let eps2 = c(2.0 * ATAN2_APPROX_ERROR);
    let b2 = c(b[2]);
    let turn = slack(wrap_lanes(b2 - h_mid).abs() - h_half - eps2);
    let (p_mid, p_half) = (spread::<N>(|k| arcs[k].0), spread::<N>(|k| arcs[k].1));
    let outside = spread::<N>(|k| arcs[k].2).gt(c(0.0));
    let margin = p_half + eps2;
    let gap = |a: V, half: V| slack(wrap_lanes(a - p_mid).abs() - half - margin);
    let alpha = V::select(outside, gap(h_mid, h_half), c(0.0));
    let beta = V::select(outside, gap(b2, c(0.0)), c(0.0));
    let (ga, gb) = (turn_loss(alpha), turn_loss(beta));
    let corner = |k: usize| [lo[k][0], lo[k][1], hi[k][0], hi[k][1]];
    let rects = [
        spread::<N>(|k| corner(k)[0]),
        spread::<N>(|k| corner(k)[1]),
        spread::<N>(|k| corner(k)[2]),
        spread::<N>(|k| corner(k)[3]),
    ];
    let tangent = backward_tangent_lanes(rects, b, cos_sin_b, rho);
    let length = heading_aware_of(d, turn, alpha, beta, ga, gb, rho)
        .max(bearing_length(alpha, rho))
        .max(bearing_length(beta, rho) + tangent);
    let length = both_turns_lanes(d, ga, gb, rho, length);
    let t = length / c(speed_max) * c(crate::index::BOX_SLACK);
    let t = V::select(t.is_nan(), c(0.0), t).to_array();
    let mut out = [0.0f32; N];
    for (o, v) in out.iter_mut().zip(t) {
        *o = v;
    }
    out
}

/// The lanes `[f(0), …, f(N − 1), f(N − 1), …]`: one value per cell, the
/// last cell's repeated in the lanes beyond `N`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn spread<const N: usize>(f: impl Fn(usize) -> f32) -> F32x4 {
    let last = N - 1;
    F32x4::from_array([f(0), f(last.min(1)), f(last.min(2)), f(last.min(3))])
}

/// [`direction_arc`] of `N ≤ 4` rectangles to the same `b`: their
/// references' arctangents in one call, each rectangle's corners in one:
/// the same bits.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn direction_arcs<const N: usize>(
    lo: [&[f32; 3]; N],
    hi: [&[f32; 3]; N],
    b: &[f32; 3],
) -> [(f32, f32); N] {
    let mut r = [(0.0f32, 0.0f32); N];
    for (o, (l, h)) in r.iter_mut().zip(lo.iter().zip(&hi)) {
        *o = nearest_offset(l, h, b);
    }
    let references = atan2_lanes(spread::<N>(|k| r[k].1), spread::<N>(|k| r[k].0)).to_array();
    let mut out = [(0.0f32, 0.0f32); N];
    for k in 0..N {
        out[k] = arc_of(references[k], corner_offsets(lo[k], hi[k], b, r[k]));
    }
    out
}

/// [`wrap_angle`](crate::math::wrap_angle) on lanes for angles in
/// `(−3π, 3π)` (differences of a canonical angle and an arc's centre):
/// the same bits, as one turn added or taken away is exact there
/// (Sterbenz) and `wrap_angle` takes exactly one.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn wrap_lanes<V: Lanes>(a: V) -> V {
    let (pi, tau) = (V::splat(PI), V::splat(crate::math::TAU));
    V::select(a.ge(pi), a - tau, V::select(a.lt(-pi), a + tau, a))
}

/// [`backward_tangent`] of the cells of [`box_time_lower_bounds_lanes`]
/// in lanes, their rectangles given as the lanes of `lo[0]`, `lo[1]`,
/// `hi[0]`, `hi[1]`: the same bits.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn backward_tangent_lanes(rects: [F32x4; 4], b: &[f32; 3], cos_sin_b: [f32; 2], rho: f32) -> F32x4 {
    type V = F32x4;
    let c = V::splat;
    let [lo0, lo1, hi0, hi1] = rects;
    let [cb, sb] = cos_sin_b;
    let dist = |x: f32, y: f32| {
        let (x, y) = (c(x), c(y));
        let gx = (lo0 - x).max(x - hi0).max(c(0.0));
        let gy = (lo1 - y).max(y - hi1).max(c(0.0));
        (gx * gx + gy * gy).sqrt()
    };
    let left = dist(b[0] - rho * sb, b[1] + rho * cb);
    let right = dist(b[0] + rho * sb, b[1] - rho * cb);
    let near = left.min(right) * c(1.0 - 1e-5) - c(1e-5 * rho);
    let t2 = near * near - c(rho * rho);
    let t = t2.sqrt() * c(1.0 - 1e-5);
    V::select(near.gt(c(rho)), V::select(t2.gt(c(0.0)), t, c(0.0)), c(0.0))
}

/// The backward relaxation's tangent over a cell: a lower bound on
/// `√(D² − ρ²)` (0 where `D ≤ ρ`) for every position `p` of the rectangle
/// `[lo, hi]`, `D` being the distance from `p` to the nearer of `b`'s two
/// turning-circle centres `b ± ρ·(−sin θ_b, cos θ_b)` (`cos_sin_b`: the
/// heading's cosine and sine, as [`System::prepare`] gives them).
///
/// Why it bounds: the backward relaxation of [`length_lower_bound`] is the
/// shortest path from `b` with its heading turned by π to `p`, any final
/// heading, whose turning circles are `b`'s. Outside them it turns by
/// `φ` and then drives the tangent `t = √(D² − ρ²)` from the circle on the
/// point's side, the nearer one; `φ` is at least the bearing
/// ([`bearing_length`]), and a path that turns the other way first has a
/// tangent at least as long from the farther circle. Inside a circle the
/// term is 0. So the relaxation is at least `ρ·β + t`, and `β`, `t` only
/// shrink over the cell. `D` loses a relative and an absolute 10⁻⁵ (of
/// `ρ`) and `t` a relative 10⁻⁵, far more than the node bound's float
/// error in `D² − ρ²`.
fn backward_tangent(
    lo: &[f32; 3],
    hi: &[f32; 3],
    b: &[f32; 3],
    cos_sin_b: [f32; 2],
    rho: f32,
) -> f32 {
    let [cb, sb] = cos_sin_b;
    let dist = |x: f32, y: f32| {
        let (dx, dy) = rectangle_gap(lo, hi, x, y);
        crate::math::sqrt(crate::math::norm2_sq([dx, dy]))
    };
    let left = dist(b[0] - rho * sb, b[1] + rho * cb);
    let right = dist(b[0] + rho * sb, b[1] - rho * cb);
    let near = left.min(right) * (1.0 - 1e-5) - 1e-5 * rho;
    let t2 = near * near - rho * rho;
    if near > rho && t2 > 0.0 {
        crate::math::sqrt(t2) * (1.0 - 1e-5)
    } else {
        0.0
    }
}

/// How far the point `(x, y)` lies outside the rectangle `[lo, hi]` (first
/// two coordinates) along each axis: 0 on an axis whose range holds it.
#[inline]
fn rectangle_gap(lo: &[f32; 3], hi: &[f32; 3], x: f32, y: f32) -> (f32, f32) {
    (
        (lo[0] - x).max(x - hi[0]).max(0.0),
        (lo[1] - y).max(y - hi[1]).max(0.0),
    )
}

/// Angular slack (radians) the box bound takes off its angles.
const ANGLE_SLACK: f32 = 1e-4;

/// A lower bound on `g(x) = x − sin x` for `x ≥ 0` (the length a turn of
/// `x` radians at unit radius loses against a straight line), increasing
/// on `[0, π]`, without a transcendental:
///
/// ```text
/// g(x) ≥ x³/3! − x⁵/5! + x⁷/7! − x⁹/9!
/// ```
///
/// *Why.* From `cos t ≤ 1` integrate four times pairwise over `[0, x]`:
/// `sin x ≤ x`, `cos x ≥ 1 − x²/2`, `sin x ≥ x − x³/6`, … ; every partial
/// Taylor sum of `sin` ending in a `+` term bounds it from above for all
/// `x ≥ 0`, here the one ending in `x⁹/9!`. Its derivative is `1 − C(x)`
/// with `C` the cosine sum to `x⁸/8!`, which stays below 1 on `(0, π]`
/// (`C(x) − 1 = x²(−1/2 + x²/24 − x⁴/720 + x⁶/40320)`, a cubic in `x²`
/// with no critical point, increasing from −1/2 to −0.2 at `x = π`), so the
/// bound grows with `x`. At `x = π` it is 3.135 against `g(π) = π`.
/// Larger inputs are clamped to π.
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline(never))]
fn turn_loss<V: Lanes>(x: V) -> V {
    let c = V::splat;
    let x = x.max(c(0.0)).min(c(PI));
    let x2 = x * x;
    x * x2 * (c(1.0 / 6.0) - x2 * (c(1.0 / 120.0) - x2 * (c(1.0 / 5040.0) - x2 / c(362_880.0))))
}

/// A lower bound on the length of every path of curvature at most `1/ρ`
/// between two poses `d` apart whose headings differ by `turn` (the
/// absolute wrapped difference) and make the angles `α` (start heading)
/// and `β` (goal heading) with the segment from the start to the goal
/// position, all in `[0, π]`:
///
/// ```text
/// L ≥ max( d,  ρ·turn,  min(ρα, d + ρ·g(α)),  min(ρβ, d + ρ·g(β)),
///          min(ρ(α+β), d + ρ·(g(α) + g(β))) ),     g(x) = x − sin x
/// ```
///
/// *Proof.* Parametrise the path by arc length `s ∈ [0, L]` with heading
/// `θ(s)`, `|θ'| ≤ 1/ρ`. The net heading change is `≡ b_θ − a_θ (mod 2π)`
/// and at most `L/ρ` in size, so `L ≥ ρ·turn`; the chord gives `L ≥ d`.
/// Let `ψ` be the direction of the chord. Then
/// `d = ∫ cos(θ(s) − ψ) ds`, and the circular distance of `θ(s)` from
/// `ψ` is at least `α − s/ρ` (it changes at rate ≤ `1/ρ`) and at least
/// `β − (L − s)/ρ`; `cos` falls on `[0, π]`, so
/// `d ≤ ∫ cos(max(0, α − s/ρ, β − (L−s)/ρ)) ds`. If `L ≥ ρα` the first
/// ramp alone integrates to `ρ sin α + L − ρα`, which gives
/// `L ≥ d + ρ g(α)`; otherwise `L < ρα`: hence the minimum. The same holds
/// for `β`, and for both ramps together when `L ≥ ρ(α + β)` (they do not
/// overlap). ∎
///
/// `g` is evaluated through the lower bound `turn_loss` (the Taylor sum
/// to `x⁹/9!`, see its proof in the source), which keeps
/// every term a bound. Every term grows with each input, so smaller inputs
/// (as on an index cell) give a smaller bound. `core/tests/systems.rs`
/// checks it against exact Dubins lengths.
pub fn heading_aware_length(d: f32, turn: f32, alpha: f32, beta: f32, rho: f32) -> f32 {
    heading_aware_lanes(d, turn, alpha, beta, rho)
}

/// [`heading_aware_length`] on [`Lanes`].
#[inline(always)]
fn heading_aware_lanes<V: Lanes>(d: V, turn: V, alpha: V, beta: V, rho: f32) -> V {
    let (ga, gb) = (turn_loss(alpha), turn_loss(beta));
    heading_aware_of(d, turn, alpha, beta, ga, gb, rho)
}

/// [`heading_aware_lanes`] with the turn losses `ga = turn_loss(α)` and
/// `gb = turn_loss(β)` given (the same bits).
#[inline(always)]
fn heading_aware_of<V: Lanes>(d: V, turn: V, alpha: V, beta: V, ga: V, gb: V, rho: f32) -> V {
    let rho = V::splat(rho);
    let start = (rho * alpha).min(d + rho * ga);
    let end = (rho * beta).min(d + rho * gb);
    let both = (rho * (alpha + beta)).min(d + rho * (ga + gb));
    d.max(rho * turn).max(start).max(end).max(both)
}

/// A lower bound on the length of every forward path of curvature at most
/// `1/ρ` from pose `a` to pose `b` (the Dubins length), from the states and
/// their [`Prepared`] cosines and sines (`[cos θ, sin θ, …]`):
///
/// ```text
/// K = max( heading_aware_length(d, turn, α, β, ρ),
///          pose_to_point(b in a's frame),  pose_to_point(a in b's reversed frame) )
/// L ≥ K raised by both turns' losses once K allows them (`both_turns_lanes`)
/// ```
///
/// The first term is [`heading_aware_length`]. The other two are
/// *relaxations*: forgetting the goal heading leaves the shortest path from
/// `a` to `b`'s position, forgetting the start heading the shortest path
/// from `a`'s position to `b`, which is the reverse of a forward path of
/// the car from `b` with its heading turned by π to `a`'s position; both
/// are [`pose_to_point_length`]. Dropping a constraint never lengthens the
/// shortest path, so each term bounds the Dubins length.
///
/// No transcendental is evaluated: the frames come from the prepared
/// cosines and sines, `sin α = |y_a| / d` is exact, and the angles
/// `α`, `β` go through [`atan2_approx`] less its error bound.
#[inline]
pub fn length_lower_bound(
    a: &[f32; 3],
    pa: &Prepared,
    b: &[f32; 3],
    pb: &Prepared,
    rho: f32,
) -> f32 {
    length_lower_bound_lane(b[0] - a[0], b[1] - a[1], pa[0], pa[1], pb[0], pb[1], rho)
}

/// [`length_lower_bound`] from the offset `(dx, dy)` of `b`'s position
/// from `a`'s and the prepared cosines and sines of both headings.
#[inline]
pub(crate) fn length_lower_bound_offset(
    dx: f32,
    dy: f32,
    pa: &Prepared,
    pb: &Prepared,
    rho: f32,
) -> f32 {
    length_lower_bound_lane(dx, dy, pa[0], pa[1], pb[0], pb[1], rho)
}

/// [`length_lower_bound`] of many poses `from[i]` (prepared `pf[i]`) to
/// one pose `to`, into `out[i]`, for `i` below the shortest slice: the
/// same bits as one call each, four poses per step through [`F32x4`]
/// (one SSE2 instruction per operation on x86-64), or eight through
/// `F32x8` on x86-64 CPUs with AVX2, or sixteen per register, two
/// registers at once, with AVX-512 (detected once).
#[inline]
pub fn length_lower_bounds(
    from: &[[f32; 3]],
    pf: &[Prepared],
    to: &[f32; 3],
    pt: &Prepared,
    rho: f32,
    out: &mut [f32],
) {
    length_lower_bounds_of(from, pf, [to[0], to[1]], pt, rho, out, |x| [x[0], x[1]]);
}

/// [`length_lower_bounds`] of any states whose pose is `(xy(x),
/// heading)`, the heading's cosine and sine being the first two prepared
/// quantities (the trailer's tractor): the same bits as
/// [`length_lower_bound`] of each pose.
#[inline]
pub(crate) fn length_lower_bounds_of<X>(
    from: &[X],
    pf: &[Prepared],
    to: [f32; 2],
    pt: &Prepared,
    rho: f32,
    out: &mut [f32],
    xy: impl Fn(&X) -> [f32; 2],
) {
    #[cfg(target_arch = "x86_64")]
    run_poses(
        from,
        pf,
        to,
        pt,
        rho,
        out,
        with_no_gap(&xy),
        PoseBound::Length,
    );
    // Without SIMD registers four lanes are four scalars kept in memory:
    // one pose at a time keeps them in registers (the same bits per pose).
    #[cfg(not(target_arch = "x86_64"))]
    for ((x, p), o) in from.iter().zip(pf).zip(out.iter_mut()) {
        let q = xy(x);
        *o = length_lower_bound_scalar(to[0] - q[0], to[1] - q[1], p[0], p[1], pt[0], pt[1], rho);
    }
}

/// The car's [`System::time_lower_bounds_prepared`] one pose at a time
/// (targets without SIMD registers), `length` being the length bound of
/// one pose from its offset, both headings' cosines and sines and `ρ`: a
/// pose whose chord alone (`d` less a relative 10⁻⁶, below every path's
/// length) already takes longer than `limit` keeps that cheaper bound,
/// above `limit` as the trait's contract allows, and the others get
/// `length / v` bit for bit. In a bounded search most of the nodes of an
/// opened leaf that its bound drops are dropped by the chord (the
/// Cortex-M4F's learned selection: 234 k → 181 k instructions).
#[cfg(any(not(target_arch = "x86_64"), test))]
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn chord_first_time_bounds(
    from: &[[f32; 3]],
    pf: &[Prepared],
    to: &[f32; 3],
    pt: &Prepared,
    rho: f32,
    v: f32,
    out: &mut [f32],
    limit: f32,
    length: impl Fn(f32, f32, f32, f32, f32, f32, f32) -> f32,
) {
    // Without a finite limit (a rule that weighs cost, or nothing scored
    // yet) the chord could decide nothing: its square root (a library call
    // without an FPU) is skipped.
    let finite = limit < f32::INFINITY;
    for ((x, p), o) in from.iter().zip(pf).zip(out.iter_mut()) {
        let (dx, dy) = (to[0] - x[0], to[1] - x[1]);
        if finite {
            let chord = crate::math::sqrt(dx * dx + dy * dy) * (1.0 - 1e-6) / v;
            if chord > limit {
                *o = chord;
                continue;
            }
        }
        *o = length(dx, dy, p[0], p[1], pt[0], pt[1], rho) / v;
    }
}

/// [`length_lower_bound_lane`] of one pose, out of line (see
/// [`length_lower_bounds_of`]).
#[cfg(not(target_arch = "x86_64"))]
#[inline(never)]
fn length_lower_bound_scalar(
    dx: f32,
    dy: f32,
    ca: f32,
    sa: f32,
    cb: f32,
    sb: f32,
    rho: f32,
) -> f32 {
    length_lower_bound_lane::<f32>(dx, dy, ca, sa, cb, sb, rho)
}

#[cfg(any(target_arch = "x86_64", test))]
/// Per-pose work on lanes of any width, for [`run_lanes`].
trait PoseLanes {
    /// Poses in the batch.
    fn len(&self) -> usize;
    /// The work for poses `lo..hi`, `V::WIDTH` at a time.
    fn run<V: crate::lanes::Packed>(&mut self, lo: usize, hi: usize);
}

/// Runs a batch through four lanes ([`F32x4`]), or on x86-64 CPUs with
/// AVX2 eight at a time ([`F32x8`](crate::lanes::F32x8)), the last group
/// too however short, or with AVX-512 sixteen at a time
/// ([`F32x16`](crate::lanes::F32x16)): the same bits, as every lane
/// computes what one scalar would.
#[cfg(any(target_arch = "x86_64", test))]
#[inline(always)]
fn run_lanes<B: PoseLanes>(b: &mut B) {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::wider_lanes() {
        // SAFETY: the CPU runs AVX-512F and AVX-512BW (just checked).
        unsafe { run_lanes_wider(b) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::wide_lanes() {
        // SAFETY: the CPU runs AVX2 (just checked).
        unsafe { run_lanes_wide(b) };
        return;
    }
    let n = b.len();
    b.run::<F32x4>(0, n);
}

/// [`run_lanes`] with eight lanes: groups of 16 poses on two registers of
/// eight at once ([`Twice`](crate::lanes::Twice), two independent chains),
/// a last group of 9–15 there too (padded), of at most eight on one
/// register. On a Zen 3 EPYC (AVX2, no AVX-512), six interleaved runs of
/// each build of `cargo bench -p l4kde --bench node_bounds`, medians, two
/// rounds: the car's cheap bound 6–13 % and 5–17 % less per node on
/// batches of 16 to 48 than eight lanes one group at a time, with the
/// six-word bound 7–24 %, the trailer's −2 % to +8 % (one round); the
/// batches of 8, the same code in both builds, moved by −6 % to +12 %,
/// the machine's noise. In the same
/// process (`scripts/ab-wall.sh`, both orders, the same trees) learned
/// RRT on the maze at Ω = 0.5 −3.4 % and −0.4 % (10 seeds × 3, 15 000
/// iterations), on the pocket −0.2 % and +1.0 % (40 × 3), on the trailer
/// +2.9 % (20 × 2) and +0.7 % (40 × 3): within the machine's noise.
/// (Not measured on a 128-bit FPU such as Zen 1, which splits each
/// 256-bit operation in two.)
///
/// # Safety
/// The CPU supports AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_lanes_wide<B: PoseLanes>(b: &mut B) {
    // A short last group goes through eight lanes too: with one-instruction
    // selects that is faster than four lanes even for one to four poses
    // (learned maze RRT: 3–6 % less wall time on Zen 1).
    let n = b.len();
    let pairs = n - n % 16;
    if n - pairs > 8 {
        b.run::<crate::lanes::Twice<crate::lanes::F32x8>>(0, n);
    } else {
        b.run::<crate::lanes::Twice<crate::lanes::F32x8>>(0, pairs);
        b.run::<crate::lanes::F32x8>(pairs, n);
    }
}

/// [`run_lanes`] on AVX-512: groups of 32 poses on two registers of
/// sixteen lanes at once ([`Twice`](crate::lanes::Twice), two independent
/// chains), a last group of 17–31 poses there too (padded), of 9–16 on
/// sixteen lanes and of at most eight on eight (a leaf of 48 poses: one
/// pair and one register; of 20: a padded pair). Against sixteen lanes
/// one group at a time, in the same process with the same trees
/// (`scripts/ab-wall.sh`, Zen 5, both orders): learned RRT on the pocket
/// at Ω = 0.5 −5.4 % and −4.1 % (40 seeds × 3), on the maze −5.0 %, SST
/// on the forest −6.5 % (20 × 3), AO-RRT on the open scene over 40 000
/// iterations −5.4 % and −4.9 % (3 seeds); the trailer's RRT and AO-RRT
/// −0.6 % to +0.8 % (40 × 3, noise). Pairs only for rests of 25–31 (17–24
/// on sixteen lanes and eight) were 1–3 % slower on the car; sixteen
/// lanes for rests of one to eight too (the eight-lane path's selects are
/// `vblendvps`, the hottest instructions of `perf annotate` here) changed
/// learned RRT by −0.3 % on the maze and −1.8 % on the pocket (20 seeds ×
/// 2, the mean of both orders, the same trees): noise, so eight lanes
/// stay.
///
/// # Safety
/// The CPU supports AVX-512F (and AVX2, which it implies).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn run_lanes_wider<B: PoseLanes>(b: &mut B) {
    let n = b.len();
    let pairs = n - n % 32;
    let rest = n - pairs;
    if rest > 16 {
        b.run::<crate::lanes::Twice<crate::lanes::F32x16>>(0, n);
    } else {
        b.run::<crate::lanes::Twice<crate::lanes::F32x16>>(0, pairs);
        if rest > 8 {
            b.run::<crate::lanes::F32x16>(pairs, n);
        } else {
            b.run::<crate::lanes::F32x8>(pairs, n);
        }
    }
}

/// [`run_lanes`] on a [`Poses`] batch of these fields.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn run_poses<X>(
    from: &[X],
    pf: &[Prepared],
    to: [f32; 2],
    pt: &Prepared,
    rho: f32,
    out: &mut [f32],
    xy: impl Fn(&X) -> [f32; 3],
    bound: PoseBound,
) {
    run_lanes(&mut Poses {
        from,
        pf,
        to,
        pt,
        rho,
        out,
        xy: &xy,
        bound,
    });
}

/// A position `xy` with a gap angle of 0, for the bounds without a gap term.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn with_no_gap<X>(xy: &impl Fn(&X) -> [f32; 2]) -> impl Fn(&X) -> [f32; 3] + '_ {
    move |x| {
        let [px, py] = xy(x);
        [px, py, 0.0]
    }
}

/// What a [`Poses`] batch computes per pose.
#[cfg(any(target_arch = "x86_64", test))]
#[derive(Clone, Copy)]
enum PoseBound {
    /// `out[i]` ← [`length_lower_bound`].
    Length,
    /// `out[i]` raised to the six-word bound times `scale`
    /// ([`raise_to_words_of`]).
    Words {
        /// Factor from a length to the bound's unit.
        scale: f32,
    },
    /// `out[i]` ← [`time_and_gap_lane`] of [`length_lower_bound`] and the
    /// gap from the pose's third coordinate to `to_angle`
    /// ([`time_and_gap_bounds_of`]).
    TimeAndGap {
        /// Top speed: the length over it is a time.
        speed: f32,
        /// Factor on that time (a relative slack).
        slack: f32,
        /// The target's angle of the gap term.
        to_angle: f32,
        /// Largest rate of that angle.
        rate: f32,
    },
}

/// The poses `(xy(from[i]), heading)` (cosine and sine the first two of
/// `pf[i]`; the third coordinate of `xy` is the angle of a gap term, read
/// only by [`PoseBound::TimeAndGap`]) against the pose `to` (`pt`), for
/// [`run_lanes`]: [`length_lower_bounds_of`], [`raise_to_words_of`] and
/// [`time_and_gap_bounds_of`].
#[cfg(any(target_arch = "x86_64", test))]
struct Poses<'a, X, F> {
    from: &'a [X],
    pf: &'a [Prepared],
    to: [f32; 2],
    pt: &'a Prepared,
    rho: f32,
    out: &'a mut [f32],
    xy: &'a F,
    bound: PoseBound,
}

#[cfg(any(target_arch = "x86_64", test))]
impl<X, F: Fn(&X) -> [f32; 3]> PoseLanes for Poses<'_, X, F> {
    #[inline(always)]
    fn len(&self) -> usize {
        self.from.len().min(self.pf.len()).min(self.out.len())
    }

    #[inline(always)]
    fn run<V: crate::lanes::Packed>(&mut self, lo: usize, hi: usize) {
        match self.bound {
            PoseBound::Length => pose_lanes::<V, X, F, false, false>(self, lo, hi),
            PoseBound::Words { .. } => pose_lanes::<V, X, F, true, false>(self, lo, hi),
            PoseBound::TimeAndGap { .. } => pose_lanes::<V, X, F, false, true>(self, lo, hi),
        }
    }
}

/// [`Poses`]' work for poses `lo..hi`, `V::WIDTH` per step: offsets and
/// headings gathered into lanes, the length bound, or (`WORDS`) the bound
/// raised to the six-word bound times the bound's `scale`, or (`GAP`) the
/// length's time combined with the gap term, the lanes stored.
#[cfg(any(target_arch = "x86_64", test))]
#[inline(always)]
fn pose_lanes<
    V: crate::lanes::Packed,
    X,
    F: Fn(&X) -> [f32; 3],
    const WORDS: bool,
    const GAP: bool,
>(
    b: &mut Poses<'_, X, F>,
    lo: usize,
    hi: usize,
) {
    let (scale, speed, slack, to_angle, rate) = match b.bound {
        PoseBound::Length => (0.0, 1.0, 1.0, 0.0, 1.0),
        PoseBound::Words { scale } => (scale, 1.0, 1.0, 0.0, 1.0),
        PoseBound::TimeAndGap {
            speed,
            slack,
            to_angle,
            rate,
        } => (0.0, speed, slack, to_angle, rate),
    };
    let w = V::WIDTH;
    let (cb, sb) = (V::splat(b.pt[0]), V::splat(b.pt[1]));
    let (to, rho, xy) = (b.to, b.rho, b.xy);
    let from = &b.from[lo..hi];
    let pf = &b.pf[lo..hi];
    let out = &mut b.out[lo..hi];
    for ((xs, ps), os) in from.chunks(w).zip(pf.chunks(w)).zip(out.chunks_mut(w)) {
        let n = xs.len().min(ps.len()).min(os.len());
        let (mut dx, mut dy, mut ca, mut sa) =
            (V::array(0.0), V::array(0.0), V::array(1.0), V::array(0.0));
        // The bound to raise (`WORDS`) or the gap angle (`GAP`), per lane.
        let mut extra = V::array(0.0);
        for k in 0..n {
            let p = xy(&xs[k]);
            dx.as_mut()[k] = to[0] - p[0];
            dy.as_mut()[k] = to[1] - p[1];
            ca.as_mut()[k] = ps[k][0];
            sa.as_mut()[k] = ps[k][1];
            if WORDS {
                extra.as_mut()[k] = os[k];
            }
            if GAP {
                extra.as_mut()[k] = to_angle - p[2];
            }
        }
        let (ca, sa) = (V::load(&ca), V::load(&sa));
        let t = if WORDS {
            let inv = V::splat(1.0 / rho);
            let (dx, dy) = (V::load(&dx) * inv, V::load(&dy) * inv);
            let l = super::dubins_words::words_lower_bound_lanes(dx, dy, ca, sa, cb, sb);
            raise(V::load(&extra), l, rho * scale)
        } else {
            let l = length_lower_bound_lane(V::load(&dx), V::load(&dy), ca, sa, cb, sb, rho);
            if GAP {
                time_and_gap_lane(l, speed, slack, V::load(&extra), rate)
            } else {
                l
            }
        }
        .store();
        os[..n].copy_from_slice(&t.as_ref()[..n]);
    }
}

/// The larger of a Dubins length's time and a heading gap's time:
///
/// ```text
/// max( length / speed · slack,  |wrap(gap)| / rate ),   NaN → the other,  both NaN → 0
/// ```
///
/// (`wrap` into `[-π, π)`, [`wrap_angle_lanes`](crate::math::wrap_angle_lanes)),
/// as `f32::max` would combine the two, except that of two equal values
/// the second is kept (only the sign of a zero can differ). The trailer's
/// bound ([`Trailer`](super::trailer::Trailer)): the tractor's Dubins time
/// and the trailer's heading change over its largest rate. The same bits
/// per lane for one `f32` or many.
#[inline(always)]
pub(crate) fn time_and_gap_lane<V: Lanes>(
    length: V,
    speed: f32,
    slack: f32,
    gap: V,
    rate: f32,
) -> V {
    let c = V::splat;
    let time = length / c(speed) * c(slack);
    let turn = crate::math::wrap_angle_lanes(gap).abs() / c(rate);
    let t = V::select(turn.is_nan(), time, time.max(turn));
    V::select(t.is_nan(), c(0.0), t)
}

/// [`time_and_gap_lane`] of every pose `(xy(from[i])[..2], heading)`
/// (cosine and sine the first two of `pf[i]`) to the pose `to` (`pt`):
/// its [`length_lower_bound`], and the gap `to_angle − xy(from[i])[2]`,
/// into `out[i]`; the same bits as one pose at a time, through the lanes
/// of [`length_lower_bounds_of`].
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn time_and_gap_bounds_of<X>(
    from: &[X],
    pf: &[Prepared],
    to: [f32; 2],
    pt: &Prepared,
    rho: f32,
    (speed, slack): (f32, f32),
    (to_angle, rate): (f32, f32),
    out: &mut [f32],
    xy: impl Fn(&X) -> [f32; 3],
) {
    #[cfg(target_arch = "x86_64")]
    {
        let bound = PoseBound::TimeAndGap {
            speed,
            slack,
            to_angle,
            rate,
        };
        run_poses(from, pf, to, pt, rho, out, xy, bound);
    }
    #[cfg(not(target_arch = "x86_64"))]
    for ((x, p), o) in from.iter().zip(pf).zip(out.iter_mut()) {
        let q = xy(x);
        let l =
            length_lower_bound_scalar(to[0] - q[0], to[1] - q[1], p[0], p[1], pt[0], pt[1], rho);
        *o = time_and_gap_lane(l, speed, slack, to_angle - q[2], rate);
    }
}

/// A bound `cur` raised to `l · k`; a NaN or −∞ one (a NaN bound passed on
/// as "none") stays as it is, so a clamp to it clamps nothing either way.
#[inline(always)]
fn raise<V: Lanes>(cur: V, l: V, k: f32) -> V {
    let raised = (l * V::splat(k)).max(cur);
    let raised = V::select(cur.lt(V::splat(f32::MIN)), cur, raised);
    V::select(cur.is_nan(), cur, raised)
}

/// Raises each `out[i]` to at least the six-word Dubins bound
/// ([`dubins_words`](super::dubins_words)) of the pose `(xy(from[i]),
/// heading)` (cosine and sine the first two of `pf[i]`) to `to` (`pt`),
/// scaled by `scale` (`1/v_max` for a time): the same bits per pose
/// through the lanes of [`run_lanes`] on x86-64 (sixteen per register,
/// two registers at once, with AVX-512; eight with AVX2; four
/// otherwise), or one pose at a time on targets without SIMD registers. Only the raised
/// bounds at most `limit` are needed (the contract of
/// [`System::refine_time_lower_bounds`]; `+∞`: all of them): one
/// pose at a time, the words that can only show a bound to exceed `limit`
/// are left out
/// ([`words_lower_bound_below`](super::dubins_words::words_lower_bound_below));
/// on x86-64 every bound is raised.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn raise_to_words_of<X>(
    from: &[X],
    pf: &[Prepared],
    to: [f32; 2],
    pt: &Prepared,
    rho: f32,
    scale: f32,
    out: &mut [f32],
    limit: f32,
    xy: impl Fn(&X) -> [f32; 2],
) {
    #[cfg(target_arch = "x86_64")]
    {
        let _ = limit;
        let bound = PoseBound::Words { scale };
        run_poses(from, pf, to, pt, rho, out, with_no_gap(&xy), bound);
    }
    // Without SIMD registers four lanes are four scalars: one pose at a
    // time through one out-of-line copy of the bound keeps the code small
    // (the same bits per pose).
    // The words whose pieces reach the length `cap` (`+∞`: none) are left out.
    #[cfg(not(target_arch = "x86_64"))]
    {
        let cap = super::dubins_words::words_cap(limit, rho * scale);
        let inv = 1.0 / rho;
        for ((x, p), o) in from.iter().zip(pf).zip(out.iter_mut()) {
            let q = xy(x);
            let l = words_lower_bound_scalar(
                (to[0] - q[0]) * inv,
                (to[1] - q[1]) * inv,
                p[0],
                p[1],
                pt[0],
                pt[1],
                cap,
            );
            *o = raise(*o, l, rho * scale);
        }
    }
}

/// The six-word bound of one pose, out of line (see [`raise_to_words_of`]).
#[cfg(not(target_arch = "x86_64"))]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn words_lower_bound_scalar(dx: f32, dy: f32, ca: f32, sa: f32, cb: f32, sb: f32, cap: f32) -> f32 {
    super::dubins_words::words_lower_bound_below(dx, dy, ca, sa, cb, sb, cap)
}

/// The body of [`length_lower_bound`], from the offset `(dx, dy)` of `b`
/// from `a` and both headings' cosines and sines, on [`Lanes`]. The
/// heading difference is the approximate angle of
/// `(cos(θb − θa), |sin(θb − θa)|)` less its error, like `α` and `β`.
#[inline(always)]
fn length_lower_bound_lane<V: Lanes>(dx: V, dy: V, ca: V, sa: V, cb: V, sb: V, rho: f32) -> V {
    let c = V::splat;
    let eps = c(ATAN2_APPROX_ERROR);
    // b's position in a's frame, and the chord a → b in b's frame.
    let (ax, ay) = (ca * dx + sa * dy, (ca * dy - sa * dx).abs());
    let (bx, by) = (cb * dx + sb * dy, (cb * dy - sb * dx).abs());
    let d = (dx * dx + dy * dy).sqrt();
    let (cos_turn, sin_turn) = (cb * ca + sb * sa, (sb * ca - cb * sa).abs());
    let turn = (atan2_lanes(sin_turn, cos_turn) - eps).max(c(0.0));
    let alpha = (atan2_lanes(ay, ax) - eps).max(c(0.0));
    let beta = (atan2_lanes(by, bx) - eps).max(c(0.0));
    // With d = 0 the angles are 0 and the bound is max(0, ρ·turn).
    let (ga, gb) = (turn_loss(alpha), turn_loss(beta));
    let heading = heading_aware_of(d, turn, alpha, beta, ga, gb, rho);
    let forward = pose_to_point_lanes(ax, ay, rho);
    let backward = pose_to_point_lanes(bx, by, rho);
    // Each relaxation is at least ρ times its bearing (`bearing_length`),
    // which covers the band where `pose_to_point_lanes` answers less.
    let bearings = bearing_length(alpha, rho).max(bearing_length(beta, rho));
    let l = heading.max(forward).max(backward).max(bearings);
    let l = both_turns_lanes(d, ga, gb, rho, l);
    V::select(l.is_nan(), c(0.0), l)
}

/// `known`, raised by what turning at both ends costs once `known` (a
/// lower bound on `L`) says the path is long enough for it, from the turn
/// losses `ga = turn_loss(α)`, `gb = turn_loss(β)`:
///
/// ```text
/// L ≥ d + ρ·(g(α') + g(β')),   α' = min(α, K/(2ρ)),  β' = min(β, K/(2ρ)),  K = known
/// ```
///
/// less a relative 10⁻⁶, `g(α')` taken as `min(ga, turn_loss(K/(2ρ)))`
/// (`g` grows, and [`turn_loss`] is below it).
///
/// *Proof.* In the proof of [`heading_aware_length`] the ramps may start
/// lower: the circular distance of `θ(s)` from the chord's direction is at
/// least `α' − s/ρ` and `β' − (L − s)/ρ` for any `α' ≤ α`, `β' ≤ β`. When
/// `L ≥ ρ(α' + β')` the two ramps do not overlap and
/// `L ≥ d + ρ(g(α') + g(β'))`; with `α' + β' ≤ K/ρ ≤ L/ρ` that always
/// holds. ∎
///
/// For a far goal (`K ≥ d ≥ 2πρ`) this is the whole sum `d + ρ(g(α) +
/// g(β))`, where [`heading_aware_length`] can only take the larger of the
/// two turns (it must allow `L < ρ(α + β)`, which `K` rules out). It grows
/// with each input, `known` included, so on an index cell, whose inputs
/// are smaller, it stays below the bound of every pose inside.
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline(never))]
fn both_turns_lanes<V: Lanes>(d: V, ga: V, gb: V, rho: f32, known: V) -> V {
    let c = V::splat;
    let cap = turn_loss(known / c(2.0 * rho));
    let both = d + c(rho) * (ga.min(cap) + gb.min(cap));
    known.max(both * c(1.0 - 1e-6))
}

/// `ρ·ψ`, less a relative 10⁻⁶: a lower bound on [`pose_to_point_length`]'s
/// exact value (the shortest path to a point, any final heading) at
/// bearing `|ψ| ≤ π` from the start. Outside the turning circles the path
/// turns by `φ ≥ |ψ|` before its straight part (after a left turn by
/// `φ ≤ π` the car is at bearing `φ/2` and heads along `φ`, so every point
/// of the straight part lies at a bearing between the two; a point on the
/// left reached by a right turn needs `φ ≥ 2π − |ψ|`); inside one the RL
/// path is longer than `πρ`. So the Dubins length is at least `ρ` times
/// the bearing of each pose's position from the other's frame, which
/// holds for index cells too ([`box_time_lower_bound`]).
#[inline(always)]
fn bearing_length<V: Lanes>(psi: V, rho: f32) -> V {
    psi * V::splat(rho * (1.0 - 1e-6))
}

/// A lower bound on the length of every forward path of curvature at most
/// `1/ρ` from the origin, heading along `+x`, to the point `(x, y)`, any
/// final heading. The point is mirrored to `y ≥ 0` first (the length is
/// symmetric in `y`), where:
///
/// * if the point lies outside both turning circles (centres `(0, ±ρ)`,
///   radius `ρ`), the length of the shorter of the two paths *turn at full
///   lock, then drive straight* (LS and RS), which for `y ≥ 0` is LS (see
///   below): `ρ·φ + t`, where `t = √(|p − c|² − ρ²)` is the tangent from
///   the circle's centre `c` and `φ ∈ [0, 2π)` the turn until the heading
///   points at `p`, `φ = angle(p − c) + atan(ρ / t)` for LS (mirrored for
///   RS). This *is* the shortest such path: Bui, Boissonnat, Souères and
///   Laumond ("Shortest path synthesis for Dubins non-holonomic robot",
///   ICRA 1994) show that the shortest path to a point with free final
///   heading is of type CS outside both circles (and CC inside one);
/// * inside the left circle (`y ≥ 0` puts the point outside the right one)
///   the length of the shortest RL path, the optimum there
///   (`inside_left_circle_lanes` in the source), more than `πρ`; on a band of relative
///   width `INSIDE_MARGIN` inside the circle's edge, where float rounding
///   could put a point on the wrong side of the jump between the two
///   formulas, the smaller of that and `ρ·φ_c`, `φ_c ∈ [0, 2π)` being the
///   turn along the circle from the start to the point's direction from
///   the centre `c`. That bounds LS to every point outside the circle:
///   LS turns by `φ = φ_c − atan(t/ρ)` (mod 2π, as the tangent point lies
///   `atan(t/ρ)` short of that direction) and then drives `t`, and
///   `t ≥ ρ·atan(t/ρ)`; where the subtraction wraps, `φ` is near 2π and
///   longer still.
///
/// `φ` is the angle of the complex product `(p − c)·(t + iρ)`, computed
/// with one [`atan2_approx`]: its raw value is within `ε` of an angle
/// congruent to `φ`, and `φ` is its wrap into `[0, 2π)`; where the raw
/// value is at least `−ε` the bound takes `max(raw − ε, 0)` (a true value
/// just below 0 wraps to almost 2π, which that is below too), elsewhere
/// `raw − ε + 2π`. The result loses a relative 10⁻⁶ for float rounding.
///
/// *LS is the shorter for `y ≥ 0`* (`ρ = 1`). RS is LS to the mirror point
/// `(x, −y)`; its tangent `t_R = √(x² + (y + 1)² − 1)` is at least LS's
/// `t_L = √(x² + (y − 1)² − 1)`, and `h(t) = t + atan(1/t)` grows
/// (`h' = t²/(1 + t²)`). For `x ≥ 0` and `y > 0`: LS's raw angle
/// `angle(x, y − 1) + atan(1/t_L)` lies in `[0, π]` (for `y < 1` it is
/// `≥ 0` because `(1 − y)²(x² + (1 − y)² − 1) ≤ x²`), so `φ_L ≤ π`; RS's,
/// `angle(x, −y − 1) + atan(1/t_R)`, lies in `[−π/2, 0)` (as
/// `(y + 1)²(x² + (y + 1)² − 1) > x²`), so `φ_R > 3π/2`, and
/// `LS ≤ π + t_L < 3π/2 + t_R < RS`. For `x < 0` both turns pass π:
/// `φ_L = π − atan((y − 1)/|x|) + atan(1/t_L)` (with or without a wrap)
/// and `φ_R = π + atan((y + 1)/|x|) + atan(1/t_R)`, so
/// `RS − LS = atan((y + 1)/|x|) + atan((y − 1)/|x|) + h(t_R) − h(t_L) ≥ 0`
/// since `y + 1 ≥ |y − 1|`. On `y = 0` the two are mirror images. ∎ (Two
/// million random points agree, in `f64`.) So only LS is computed.
#[inline]
pub fn pose_to_point_length(x: f32, y: f32, rho: f32) -> f32 {
    pose_to_point_lanes(x, y.abs(), rho)
}

/// [`pose_to_point_length`] on [`Lanes`], without branches.
#[inline(always)]
fn pose_to_point_lanes<V: Lanes>(x: V, y: V, rho: f32) -> V {
    let c = V::splat;
    let (r, r2) = (c(rho), c(rho * rho));
    let yl = y - r;
    let dl2 = x * x + yl * yl;
    // Inside the left circle the tangent is taken as 0: `l` is then `ρ`
    // times the turn along the circle to the point's direction from its
    // centre (`φ_c`), what the band below needs.
    let tl = (dl2 - r2).max(c(0.0)).sqrt();
    // φ = angle(p − c) + atan(ρ/t) is the angle of the product of the
    // complex numbers (p − c) and (t + iρ): one arctangent. LS, centre
    // (0, ρ), is never longer than RS for y ≥ 0 (see above). (Plain
    // calls, no closures: the lanes must inline into a caller compiled
    // for wider registers.)
    let l = (r * tangent_turn(x, yl, tl, r) + tl) * c(1.0 - 1e-6);
    // Inside the left circle the shortest path is a right turn then a left
    // one (`inside_left_circle_lanes`); on a thin band inside the circle's
    // edge, where float rounding could put a point on the wrong side of
    // the discontinuity, the bound is the smaller of that and `ρ·φ_c`,
    // which bounds LS everywhere outside the circle (below).
    let deep = dl2.lt(r2 * c(1.0 - INSIDE_MARGIN));
    // Most groups of nodes have none inside: skip the RL lengths then (the
    // lanes that would read them are none).
    let inside = if V::any(dl2.lt(r2)) {
        inside_left_circle_lanes(x, y, rho)
    } else {
        c(0.0)
    };
    V::select(dl2.ge(r2), l, V::select(deep, inside, inside.min(l)))
}

/// The relative band `1 − INSIDE_MARGIN ≤ |p − c|² / ρ² < 1` inside a
/// turning circle on which [`pose_to_point_length`] answers the smaller
/// of the RL length and `ρ·φ_c`.
const INSIDE_MARGIN: f32 = 1e-3;

/// The length of the shortest *right turn, then left turn* (RL) path from
/// the origin, heading along `+x`, to the point `(x, y)` inside the left
/// turning circle (centre `(0, ρ)`), both arcs of radius `ρ`, less the
/// arctangent's error: a right turn by `a` puts the car at `c_R + ρu`
/// with `c_R = (0, −ρ)` and `u = (sin a, cos a)`, and the left circle it
/// then follows has its centre at `c' = c_R + 2ρu`; it passes through `p`
/// when `|q − 2ρu| = ρ` with `q = p − c_R`, that is when `u` makes the
/// angle `δ`, `cos δ = (|q|² + 3ρ²) / (4ρ|q|)`, with `q`. Each of the two
/// solutions `u` gives the turns `a` (the angle of `(u_y, u_x)`) and `b`
/// (the counter-clockwise angle from `−u` to `p − c'`), and the length
/// `ρ(a + b)`; the shorter counts, and that is always the solution with
/// `u` clockwise of `q` (so only it is computed).
///
/// *Proof* (angles in degrees, `ρ = 1`). `p` inside the left circle puts
/// `q` inside the circle of radius 1 about `(0, 2)`, so `1 < |q| < 3`, `q`
/// lies within 30° of `+y` (clockwise angle `θ ∈ (−30, 30)`), and
/// `cos δ ≥ √3/2` (the AM–GM bound of `(|q|² + 3)/(4|q|)`), `δ ≤ 30`. At
/// `a = 0` the left circle *is* the car's left turning circle, which holds
/// `p`, so `|q − 2u| < 1` there: `u = +y` lies within `δ` of `q`,
/// `|θ| < δ`, and the clockwise solution turns by `a₋ = θ + δ > 0`, the
/// other by `a₊ = 360 + θ − δ`. Let `ε` be the angle
/// between `q` and `w = p − c' = q − 2u`, the triangle `(0, 2u, q)`'s
/// angle at `q`, and `σ = δ + ε`; then `b₋ = σ + 180` and `b₊ = 180 − σ`
/// for `σ < 180` (`b₋ = σ − 180`, `b₊ = 540 − σ` otherwise). For
/// `σ ≥ 180`, `a₋ + b₋ = θ + δ + σ − 180 < 900 + θ − δ − σ = a₊ + b₊`
/// since `δ + σ ≤ 240`. For `σ < 180`, `a₋ + b₋ ≤ a₊ + b₊` comes down to
/// `2δ + ε ≤ 180`, i.e. the triangle's angle at `2u`, `γ = 180 − δ − ε`,
/// is at least `δ`: by the law of sines `sin γ = |q| sin δ > sin δ`,
/// so `γ > δ` if `γ ≤ 90`, and `γ > 90 > δ` otherwise. ∎ (A million
/// random points inside the circle agree, in `f64`.) Bounding that one
/// length from below bounds the shortest.
///
/// By Bui et al. (see
/// [`pose_to_point_length`]) the shortest path to a point inside the left
/// circle is of type CC, and only RL reaches the inside (an L arc runs
/// along the circle, and the R circle that follows it touches the left
/// circle from outside), so this is the free-heading optimum there.
#[inline(always)]
fn inside_left_circle_lanes<V: Lanes>(x: V, y: V, rho: f32) -> V {
    let c = V::splat;
    let r = c(rho);
    let (qx, qy) = (x, y + r);
    let dq = (qx * qx + qy * qy).sqrt();
    let cos_d = (dq * dq + c(3.0 * rho * rho)) / (c(4.0 * rho) * dq);
    let cos_d = cos_d.min(c(1.0));
    let sin_d = (c(1.0) - cos_d * cos_d).max(c(0.0)).sqrt();
    let (hx, hy) = (qx / dq, qy / dq);
    rl_length([hx, hy, cos_d, sin_d], [qx, qy], r) * c(1.0 - 1e-6)
}

/// The RL length of [`inside_left_circle_lanes`] for its solution with
/// `u = q̂` (`h = [q̂x, q̂y, cos δ, sin δ]`) turned clockwise by `δ`.
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline)]
fn rl_length<V: Lanes>(h: [V; 4], q: [V; 2], r: V) -> V {
    let [hx, hy, cos_d, sin_d] = h;
    let [qx, qy] = q;
    let two = V::splat(2.0);
    let ux = hx * cos_d + hy * sin_d;
    let uy = hy * cos_d - hx * sin_d;
    let a = turn_lower(atan2_lanes(ux, uy));
    let (wx, wy) = (qx - two * r * ux, qy - two * r * uy);
    let b = turn_lower(atan2_lanes(uy * wx - ux * wy, -(ux * wx + uy * wy)));
    r * (a + b)
}

/// `φ` of [`pose_to_point_lanes`] for the circle centre offset `(cx, cy)`
/// and tangent `t`: the angle of `(c + i·…)·(t + iρ)`, as a turn in
/// `[0, 2π)` ([`turn_lower`]).
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline)]
fn tangent_turn<V: Lanes>(cx: V, cy: V, t: V, r: V) -> V {
    turn_lower(atan2_lanes(cx * r + cy * t, cx * t - cy * r))
}

/// A lower bound on the turn `φ ∈ [0, 2π)` congruent to an angle whose
/// approximation `raw` ([`atan2_lanes`], within `ε`) is given: where `raw`
/// is at least `−ε`, `max(raw − ε, 0)` (a true value just below 0 wraps
/// to almost 2π, which that is below too), elsewhere `raw − ε + 2π`.
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline)]
fn turn_lower<V: Lanes>(raw: V) -> V {
    let c = V::splat;
    let eps = c(ATAN2_APPROX_ERROR);
    V::select(
        raw.ge(-eps),
        (raw - eps).max(c(0.0)),
        raw - eps + c(crate::math::TAU),
    )
}

/// `x` moved into `[lo, hi]`: [`f32::clamp`]'s bits, without its panic on
/// a NaN or inverted range (a cell built from a non-finite state), where
/// it answers whatever the comparisons give.
#[inline(always)]
fn into_range(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

/// The arc of directions from points of the rectangle `[lo, hi]` (first
/// two coordinates) to `b`, which lies outside it, as `(centre,
/// half-width)`, widened by [`ANGLE_SLACK`] and by the error of the
/// approximate arctangent it is computed with. The directions from a
/// convex polygon to an outside point span less than π and are bounded by
/// those from its corners.
fn direction_arc(lo: &[f32; 3], hi: &[f32; 3], b: &[f32; 3]) -> (f32, f32) {
    let r = nearest_offset(lo, hi, b);
    arc_of(atan2_approx(r.1, r.0), corner_offsets(lo, hi, b, r))
}

/// The offset of `b` from the nearest point of the rectangle `[lo, hi]`:
/// the reference direction of [`direction_arc`].
#[inline(always)]
fn nearest_offset(lo: &[f32; 3], hi: &[f32; 3], b: &[f32; 3]) -> (f32, f32) {
    (
        b[0] - into_range(b[0], lo[0], hi[0]),
        b[1] - into_range(b[1], lo[1], hi[1]),
    )
}

/// The directions from the rectangle's corners to `b` relative to the
/// reference direction `(rx, ry)`, all four in one arctangent of (cross,
/// dot) with the reference vector: within (−π, π) as the directions span
/// less than π, so no wrapping is needed.
#[inline(always)]
fn corner_offsets(lo: &[f32; 3], hi: &[f32; 3], b: &[f32; 3], (rx, ry): (f32, f32)) -> [f32; 4] {
    let vx = F32x4::from_array([b[0] - lo[0], b[0] - hi[0], b[0] - lo[0], b[0] - hi[0]]);
    let vy = F32x4::from_array([b[1] - lo[1], b[1] - lo[1], b[1] - hi[1], b[1] - hi[1]]);
    let (rxv, ryv) = (F32x4::splat(rx), F32x4::splat(ry));
    atan2_lanes(rxv * vy - ryv * vx, rxv * vx + ryv * vy).to_array()
}

/// The arc `(centre, half-width)` from the reference direction's angle and
/// the corners' offsets from it; the reference and each offset err by up
/// to the approximation's error.
#[inline(always)]
fn arc_of(reference: f32, off: [f32; 4]) -> (f32, f32) {
    let min = off.iter().fold(0.0f32, |m, &o| m.min(o));
    let max = off.iter().fold(0.0f32, |m, &o| m.max(o));
    let mid = reference + 0.5 * (min + max);
    (
        mid,
        0.5 * (max - min) + ANGLE_SLACK + 2.0 * ATAN2_APPROX_ERROR,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car() -> DubinsCar {
        DubinsCar::new(DubinsParams {
            turn_rate: 1.0,
            ..Default::default()
        })
        .unwrap()
    }

    /// `n` random poses within `reach` of the origin (in every seventh
    /// round a third of them at special, non-finite or huge positions),
    /// prepared, and a target pose near the origin, prepared.
    fn random_poses<const N: usize>(
        rng: &mut Rng,
        round: usize,
        reach: f32,
        n: usize,
    ) -> ([[f32; 3]; N], [Prepared; N], [f32; 3], Prepared) {
        let special = [0.0, -0.0, 1e-30, 1e30, f32::NAN, f32::INFINITY, -1.0, 2.0];
        let mut from = [[0.0f32; 3]; N];
        let mut pf = [[0.0f32; 4]; N];
        for (x, p) in from.iter_mut().zip(pf.iter_mut()).take(n) {
            *x = if round.is_multiple_of(7) && rng.below(3) == 0 {
                let (i, j) = (rng.below(8) as usize, rng.below(8) as usize);
                [special[i], special[j], rng.range(-PI, PI)]
            } else {
                let r = rng.range(0.0, reach);
                let a = rng.range(-PI, PI);
                [r * cos(a), r * sin(a), rng.range(-PI, PI)]
            };
            *p = [cos(x[2]), sin(x[2]), 0.0, 0.0];
        }
        let to = [
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
            rng.range(-PI, PI),
        ];
        let pt = [cos(to[2]), sin(to[2]), 0.0, 0.0];
        (from, pf, to, pt)
    }

    /// The one-pose-at-a-time bounds with a limit (what the boards run)
    /// keep the contract of `System::time_lower_bounds_prepared`: a bound
    /// at most `limit` has exactly the bits of the full bound, every other
    /// one is above `limit` and at most the full bound; `+∞` and NaN
    /// limits give every bound exact. Random poses at ρ = 0.5, 2 and 1/π,
    /// limits around the bounds, special values.
    #[test]
    fn chord_first_bounds_keep_the_limit_contract() {
        let mut rng = Rng::seed(29);
        let mut chord_only = 0usize;
        for round in 0..4_000 {
            let rho = [0.5, 2.0, 1.0 / PI][round % 3];
            let v = [1.0, 0.7, 3.0][round % 3];
            let (from, pf, to, pt) = random_poses::<16>(&mut rng, round, 6.0 * rho, 16);
            let full: [f32; 16] =
                core::array::from_fn(|i| length_lower_bound(&from[i], &pf[i], &to, &pt, rho) / v);
            let limit = match round % 5 {
                0 => f32::INFINITY,
                1 => f32::NAN,
                _ => full[rng.below(16) as usize] * rng.range(0.5, 1.5),
            };
            let mut out = [0.0f32; 16];
            chord_first_time_bounds(
                &from,
                &pf,
                &to,
                &pt,
                rho,
                v,
                &mut out,
                limit,
                length_lower_bound_lane::<f32>,
            );
            for i in 0..16 {
                let (o, f) = (out[i], full[i]);
                if o.to_bits() != f.to_bits() {
                    chord_only += 1;
                    assert!(
                        o > limit && o <= f,
                        "{:?}: {o} vs {f}, limit {limit}",
                        from[i]
                    );
                }
                if limit.is_nan() || limit == f32::INFINITY || f <= limit {
                    assert_eq!(o.to_bits(), f.to_bits(), "{:?}, limit {limit}", from[i]);
                }
            }
        }
        // The cheap bound does decide some poses (else the test proves nothing).
        assert!(chord_only > 1_000, "{chord_only}");
    }

    /// The node bound on pairs of sixteen lanes and on sixteen (AVX-512,
    /// where the CPU has it), on eight (AVX2), on four and on one give the
    /// same bits, for every batch length up to 72 (full pairs, rests of 17–31
    /// taken on a padded pair, of 9–16 on sixteen lanes, of one to eight on
    /// eight; full groups of eight and four), random poses at ρ = 0.5,
    /// 2 and 1/π and special values: the selection and the trees cannot
    /// depend on the CPU.
    #[test]
    fn wide_narrow_and_scalar_node_bounds_agree_bit_for_bit() {
        let mut rng = Rng::seed(23);
        for round in 0..4_000 {
            let rho = [0.5, 2.0, 1.0 / PI][round % 3];
            let n = round % 73;
            let (from, pf, to, pt) = random_poses::<72>(&mut rng, round, 4.0 * rho, n);
            let xy = |x: &[f32; 3]| [x[0], x[1], 0.0];
            let mut narrow = [0.0f32; 72];
            Poses {
                from: &from[..n],
                pf: &pf[..n],
                to: [to[0], to[1]],
                pt: &pt,
                rho,
                out: &mut narrow[..n],
                xy: &xy,
                bound: PoseBound::Length,
            }
            .run::<F32x4>(0, n);
            let mut any = [0.0f32; 72];
            length_lower_bounds(&from[..n], &pf[..n], &to, &pt, rho, &mut any[..n]);
            for i in 0..n {
                let one = length_lower_bound(&from[i], &pf[i], &to, &pt, rho);
                assert_eq!(narrow[i].to_bits(), one.to_bits(), "4 lanes, {:?}", from[i]);
                assert_eq!(any[i].to_bits(), one.to_bits(), "dispatched, {:?}", from[i]);
            }
            #[cfg(target_arch = "x86_64")]
            {
                let widths = [
                    (8, crate::lanes::wide_lanes()),
                    (16, crate::lanes::wider_lanes()),
                ];
                for (lanes, available) in widths {
                    if !available {
                        continue;
                    }
                    let mut wide = [0.0f32; 72];
                    let mut batch = Poses {
                        from: &from[..n],
                        pf: &pf[..n],
                        to: [to[0], to[1]],
                        pt: &pt,
                        rho,
                        out: &mut wide[..n],
                        xy: &xy,
                        bound: PoseBound::Length,
                    };
                    // SAFETY: the CPU has the width's features (checked).
                    unsafe {
                        if lanes == 16 {
                            run_lanes_wider(&mut batch)
                        } else {
                            run_lanes_wide(&mut batch)
                        }
                    };
                    for i in 0..n {
                        assert_eq!(
                            wide[i].to_bits(),
                            narrow[i].to_bits(),
                            "{lanes} lanes, {:?}",
                            from[i]
                        );
                    }
                }
            }
        }
    }

    /// The time-and-gap combination is `f32::max` of the two times with a
    /// NaN answered by 0 (what the trailer's bound computed one pose at a
    /// time before it ran on lanes), bit for bit but for the sign of a
    /// zero, over random and special lengths and gaps.
    #[test]
    fn time_and_gap_is_the_larger_time() {
        let mut rng = Rng::seed(31);
        let special = [
            0.0f32,
            -0.0,
            1e-30,
            1e30,
            f32::NAN,
            f32::INFINITY,
            -PI,
            PI,
            7.0,
        ];
        for round in 0..200_000 {
            let pick = |rng: &mut Rng, span: f32| {
                if rng.below(4) == 0 {
                    special[rng.below(special.len() as u32) as usize]
                } else {
                    rng.range(-span, span)
                }
            };
            let (l, gap) = (pick(&mut rng, 20.0).abs(), pick(&mut rng, 2.0 * PI));
            let (v, slack, rate) = ([1.0, 0.7, 3.0][round % 3], 1.0 - 1.0 / 65_536.0, 0.75);
            let want = {
                let t = (l / v * slack).max(crate::math::wrap_angle(gap).abs() / rate);
                if t.is_nan() {
                    0.0
                } else {
                    t
                }
            };
            let got = time_and_gap_lane::<f32>(l, v, slack, gap, rate);
            assert!(
                got.to_bits() == want.to_bits() || (got == 0.0 && want == 0.0),
                "length {l}, gap {gap}: {got} against {want}"
            );
        }
    }

    #[test]
    fn straight_and_full_circle() {
        let c = car();
        let x = c.step(&[0.0, 0.0, 0.0], &[1.0, 0.0], 2.0);
        assert!((x[0] - 2.0).abs() < 1e-6 && x[1].abs() < 1e-6 && x[2] == 0.0);
        // Full-lock left turn at Ω = 1: radius 1; a quarter circle takes π/2 s.
        let u = [1.0, c.max_steer()];
        let mut s = [0.0, 0.0, 0.0];
        for _ in 0..100 {
            s = c.step(&s, &u, core::f32::consts::FRAC_PI_2 / 100.0);
        }
        assert!(
            (s[0] - 1.0).abs() < 1e-4 && (s[1] - 1.0).abs() < 1e-4,
            "{s:?}"
        );
        assert!((s[2] - core::f32::consts::FRAC_PI_2).abs() < 1e-4);
        // One big step equals many small ones: the integration is exact.
        let big = c.step(&[0.0, 0.0, 0.0], &u, core::f32::consts::FRAC_PI_2);
        assert!((big[0] - s[0]).abs() < 1e-5 && (big[1] - s[1]).abs() < 1e-5);
    }

    #[test]
    fn controls_respect_the_bounds() {
        let c = car();
        let mut rng = Rng::seed(3);
        for _ in 0..1000 {
            let u = c.sample_control(&mut rng);
            assert!(c.control_valid(&u));
            assert!(
                c.yaw_rate(&u).abs() <= u[0] * 1.0 + 1e-5,
                "curvature within Ω"
            );
        }
        assert!(!c.control_valid(&[0.0, 0.0]), "forward only");
        assert!(!c.control_valid(&[0.5, 1.0]));
    }

    #[test]
    fn bad_parameters_name_their_field() {
        let e = DubinsCar::new(DubinsParams {
            turn_rate: -1.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "turn_rate");
        let e = DubinsCar::new(DubinsParams {
            car_radius: f32::NAN,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "car_radius");
    }

    #[test]
    fn the_swept_arc_is_checked_not_just_its_ends() {
        use crate::world::Obstacle;
        // A thin wall the arc bulges into although the chord misses it.
        let obs = [Obstacle::Rect {
            min: [0.9, 0.95],
            max: [1.1, 0.96],
        }];
        let w = World::new([-5.0, -5.0], [5.0, 5.0], &obs).unwrap();
        let c = DubinsCar::new(DubinsParams {
            turn_rate: 1.0,
            car_radius: 0.0,
            ..Default::default()
        })
        .unwrap();
        let u = [1.0, -c.max_steer()];
        // Right turn of radius 1 around (1, 0), starting at (0, 0) heading +y: passes (1, 1).
        let a = [0.0, 0.0, core::f32::consts::FRAC_PI_2];
        let b = c.step(&a, &u, core::f32::consts::PI);
        assert!((b[0] - 2.0).abs() < 1e-4 && b[1].abs() < 1e-4, "{b:?}");
        assert!(c.state_valid(&w, &a) && c.state_valid(&w, &b));
        assert!(!c.transition_valid(&w, &a, &b, &u, core::f32::consts::PI));
    }
}
