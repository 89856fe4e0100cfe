//! The car's backward relaxation bounded over an index leaf.
//!
//! The car's node bound ([`length_lower_bound`](super::dubins::length_lower_bound))
//! is the largest of three relaxations of the Dubins length from a node's
//! pose `a` to a target pose `b`. One of them, the *backward* relaxation,
//! is the shortest forward path from `a`'s **position** (any heading) to
//! `b`'s pose. Reversed and turned by π it is a forward path from
//! `b⁻ = (b, θ_b + π)` to the point `a`, any final heading: the
//! pose-to-point length of [`pose_to_point_length`](super::dubins::pose_to_point_length)
//! in `b⁻`'s frame. It does not depend on `a`'s heading, so over an index
//! leaf it is a minimum over the leaf's rectangle alone, and
//! [`backward_leaf_length`] bounds that minimum far more tightly than the
//! cell formula's `ρ·β` plus tangent: of the leaves it refined, the exact
//! selector's RRT search at Ω = 0.5 never opened 19 % on the pocket and
//! 32 % on the maze (README, Status). It costs a four-lane arctangent and
//! a few square roots, so the search asks for it only for a leaf it is
//! about to open ([`System::time_lower_bound_leaf_prepared`](super::System::time_lower_bound_leaf_prepared)),
//! not for every cell it bounds.
//!
//! ## The bound
//!
//! `b⁻` has a left (counter-clockwise) and a right turning circle, radius
//! `ρ`, centres `c_L`, `c_R`, which touch at `b`. For a point `p` outside
//! both, the relaxation is the shorter of LS and RS (Bui et al.); for a
//! point inside one, the shortest RL (or LR) path; on a thin band inside a
//! circle's edge the node bound takes the smaller of that and `ρ·φ_c`
//! ([`pose_to_point_length`](super::dubins::pose_to_point_length)). So the
//! minimum over the rectangle is at least the smallest of, per circle `c`:
//!
//! * **outside `c`**, in polar coordinates `(D, ψ)` about `c`: LS is
//!   `ρ·φ + t` with `t = √(D² − ρ²)`, `φ = (ψ − σ − γ(D)) mod 2π`, `σ` the
//!   start's angle about `c`, `γ(D) = acos(ρ/D)`. At fixed `ψ` its
//!   derivative in `D` is `t/D > 0`, at fixed `D` in `ψ` it is `ρ`, as long
//!   as `φ` does not wrap. The rectangle lies in the polar box
//!   `[D_lo, D_max] × [ψ_lo, ψ_hi]` (nearest and farthest distance, the arc
//!   of directions from `c` to it), on which the unwrapped angle ranges
//!   over `a + [−(γ(D_max) − γ(D_lo)), ψ_hi − ψ_lo]` with
//!   `a = ψ_lo − σ − γ(D_lo)`. Where that range stays inside `[0, 2π)`,
//!   LS is at least its value at the corner `(D_lo, ψ_lo)`, `ρ·a + t(D_lo)`;
//!   elsewhere at least `t(D_lo)`. With `D_lo = ρ` (a rectangle reaching
//!   into the circle) this is `ρ·min φ_c`, which covers the band too. RS
//!   about `c_R` is the mirror image.
//! * **inside `c`**: with `q = p − c'`, `c'` the *other* centre, `r = |q|/ρ`
//!   and `θ` the angle of `q` from the direction `c − c'`, measured towards
//!   where the car's straight line lies, the RL length is
//!   `ρ·(π + θ + g(r))`, `g(r) = 2δ + ε`, `cos δ = (r² + 3)/(4r)`,
//!   `cos ε = (r² − 3)/(2r)` (the triangle of the proof of
//!   `inside_left_circle_lanes`: `a = θ + δ`, `b = π + δ + ε`). Inside the
//!   circle `1 < r < 3` and `|θ| < π/6`. `g` falls from π at `r = 1` to 0
//!   at `r = 3` and is concave ([`rl_turn_floor`] interpolates it linearly
//!   below), so over the rectangle the length is at least
//!   `ρ·(π + max(θ_min, −π/6) + g(min(r_max, 3)))`.
//!
//! The corners that open and close the arc (and the one of least `θ`) are
//! found by the signs of cross products (from a centre outside the
//! rectangle its corners span less than π); `γ(D_max) = atan(t/ρ)` is
//! taken at most `t/ρ` and the arc's width at most its tangent, so one
//! arctangent of four lanes gives both circles' `a` and `θ_min`. A
//! rectangle that holds a centre gets `t(D_lo)` outside and `θ_min = −π/6`
//! inside. Every angle loses the arctangent's error (and the node bound's
//! own, which takes up to 2ε off each turn it computes and reads a turn
//! within ε below 2π as 0, so the box's turns keep 3ε more from 2π),
//! every length a relative 10⁻⁵, so the bound stays below the node bound
//! as computed (`core/tests/lower_bounds.rs` checks it against random
//! poses in random rectangles at, across and inside the circles, and on
//! the band).

use super::Prepared;
use crate::lanes::{F32x4, Lanes};
use crate::math::{atan2_lanes, ATAN2_APPROX_ERROR, TAU};
use core::f32::consts::PI;

/// Margin (radians) taken off every angle beyond the arctangents' error.
const SLACK: f32 = 1e-4;

/// The leaf bound of a car with turn rate `turn_rate` and top speed
/// `speed_max` from the poses of the box `[lo, hi]` to `b` (prepared `pb`:
/// its heading's cosine and sine first): [`backward_leaf_length`] over
/// `v_max`, less the index's `BOX_SLACK`. 0 for a leaf wider or taller
/// than `3ρ`: over a rectangle that large the relaxation is little more
/// than the cell bound, and computing it cost more than it spared
/// (learned RRT on the maze at Ω = π, 20 seeds: 1.9× a Euclidean
/// iteration with every leaf refined, 1.8× so). The trailer's tractor
/// reuses it.
pub fn leaf_time_lower_bound(
    lo: &[f32; 3],
    hi: &[f32; 3],
    b: &[f32; 3],
    pb: &Prepared,
    turn_rate: f32,
    speed_max: f32,
) -> f32 {
    let rho = 1.0 / turn_rate;
    if (hi[0] - lo[0]).max(hi[1] - lo[1]) > 3.0 * rho {
        return 0.0;
    }
    let length = backward_leaf_length(lo, hi, b, [pb[0], pb[1]], rho);
    length / speed_max * crate::index::BOX_SLACK
}

/// The smallest backward relaxation
/// ([`pose_to_point_length`](super::dubins::pose_to_point_length) of each
/// position in the frame of `b` turned by π) over the positions of the
/// rectangle `[lo, hi]` (first two coordinates; the third is ignored), at
/// turning radius `rho`, `b`'s heading given by its cosine and sine: never
/// above what the car's node bound computes for that relaxation at any
/// position of the rectangle (see the [module docs](self)). 0 where it
/// cannot tell (a non-finite input).
pub fn backward_leaf_length(
    lo: &[f32; 3],
    hi: &[f32; 3],
    b: &[f32; 3],
    cos_sin_b: [f32; 2],
    rho: f32,
) -> f32 {
    type V = F32x4;
    let c = V::splat;
    let eps = ATAN2_APPROX_ERROR;
    let [cb, sb] = cos_sin_b;
    // Lanes 0 and 2: the left (counter-clockwise) circle, 1 and 3: the
    // right one; `s` is the turn's sign. b⁻ heads along (−cb, −sb); its
    // left normal is n = (sb, −cb). Per circle: the unit vector `u` from
    // the other centre to this one (s·n), the centre `b + ρu`, the other
    // centre `b − ρu`, and the start's direction from the centre, −u.
    let s = V::from_array([1.0, -1.0, 1.0, -1.0]);
    let (ux, uy) = (s * c(sb), s * c(-cb));
    let r = c(rho);
    let (cx, cy) = (c(b[0]) + r * ux, c(b[1]) + r * uy);
    let (ox, oy) = (c(b[0]) - r * ux, c(b[1]) - r * uy);
    let (x0, y0, x1, y1) = (c(lo[0]), c(lo[1]), c(hi[0]), c(hi[1]));
    let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)];
    let cross = |a: (V, V), b: (V, V)| a.0 * b.1 - a.1 * b.0;
    let dot = |a: (V, V), b: (V, V)| a.0 * b.0 + a.1 * b.1;
    let pick = |m: <V as Lanes>::Mask, a: (V, V), b: (V, V)| {
        (V::select(m, a.0, b.0), V::select(m, a.1, b.1))
    };

    // Outside: the corners seen from the centre, the first and the last
    // in the turn's sense (from a centre outside the rectangle they span
    // less than π, where the sign of a cross product orders directions).
    let v = corners.map(|(x, y)| (x - cx, y - cy));
    let (mut first, mut last) = (v[0], v[0]);
    let mut far2 = dot(v[0], v[0]);
    for &vk in &v[1..] {
        first = pick((s * cross(first, vk)).lt(c(0.0)), vk, first);
        last = pick((s * cross(last, vk)).gt(c(0.0)), vk, last);
        far2 = far2.max(dot(vk, vk));
    }
    let gap = |l: V, h: V, x: V| (l - x).max(x - h).max(c(0.0));
    let (gx, gy) = (gap(x0, x1, cx), gap(y0, y1, cy));
    let near = (gx * gx + gy * gy).sqrt();
    let d_lo = (near * c(1.0 - 1e-5) - c(1e-5 * rho)).max(r);
    let t_lo = (d_lo * d_lo - r * r).max(c(0.0)).sqrt();
    // ψ_first − σ − γ(D_lo) in the turn's sense as one angle: the first
    // corner's direction times conj(e(σ)) (e(σ) = −u), mirrored for the
    // right circle, times (ρ − i·t_lo).
    let (ex, ey) = (c(0.0) - ux, c(0.0) - uy);
    let (px, py) = (
        first.0 * ex + first.1 * ey,
        s * (first.1 * ex - first.0 * ey),
    );
    let (zx, zy) = (px * r + py * t_lo, py * r - px * t_lo);
    let t_hi = (far2 - r * r).max(c(0.0)).sqrt() * c(1.0 + 1e-5);

    // Inside: the corners seen from the other centre, their angle θ from
    // `u` towards the car's straight line, the smallest (the first in the
    // sense of decreasing θ).
    let q = corners.map(|(x, y)| (x - ox, y - oy));
    let polar = |q: (V, V)| (q.0 * ux + q.1 * uy, s * (q.0 * uy - q.1 * ux));
    let mut low = polar(q[0]);
    let mut r2_max = dot(q[0], q[0]);
    for &qk in &q[1..] {
        let pk = polar(qk);
        low = pick(cross(low, pk).lt(c(0.0)), pk, low);
        r2_max = r2_max.max(dot(qk, qk));
    }

    // One arctangent of four lanes: the turn per circle, then θ_min.
    let lane = |v: V, k: usize| v.to_array()[k];
    let two = |a: V, b: V| V::from_array([lane(a, 0), lane(a, 1), lane(b, 0), lane(b, 1)]);
    let raw = atan2_lanes(two(zy, low.1), two(zx, low.0)).to_array();
    let turn = V::from_array([raw[0], raw[1], raw[0], raw[1]]);
    let theta = V::from_array([raw[2], raw[3], raw[2], raw[3]]);

    let err = c(eps + SLACK);
    let t_lo = t_lo * c(1.0 - 1e-5);
    let a = V::select(turn.lt(c(0.0)), turn + c(TAU), turn);
    // γ(D_max) = atan(t_hi/ρ) ≤ t_hi/ρ, and below π/2; the spread from the
    // first corner to the last, an angle in [0, π), at most the tangent
    // of it where that is positive.
    let gamma_hi = (t_hi / r * c(1.0 + 1e-6)).min(c(PI / 2.0));
    let (sc, sd) = ((s * cross(first, last)).max(c(0.0)), dot(first, last));
    let spread = V::select(sd.gt(c(0.0)), (sc / sd * c(1.0 + 1e-6)).min(c(PI)), c(PI));
    // The node bound reads a turn within 2ε below 2π as about 0
    // (`turn_lower`): the box's turns stay 3ε further from 2π.
    let wraps_not = (a + err + spread + c(3.0 * eps + SLACK)).lt(c(TAU));
    let ok = V::select(
        (a - err).ge(gamma_hi),
        V::select(wraps_not, c(1.0), c(0.0)),
        c(0.0),
    );
    // The node bound's own turn loses up to 2ε: that too.
    let turned = (r * (a - err - c(2.0 * eps)).max(c(0.0)) + t_lo) * c(1.0 - 1e-5);
    let outside = V::select(ok.gt(c(0.0)), turned, t_lo);
    // The centre inside the rectangle: every direction, `t_lo` only.
    let outside = V::select(near.gt(c(0.0)), outside, t_lo);
    // Every position deep inside (the node bound's band starts at
    // `1 − 10⁻³` of ρ²): the inside bound alone.
    let deep = (far2 * c(1.0 + 1e-4)).lt(c(rho * rho * (1.0 - 1e-3)));
    let outside = V::select(deep, c(f32::INFINITY), outside);
    let meets = near.lt(c(rho * (1.0 + 1e-5)));
    let value = if V::any(meets) {
        // Inside θ > −π/6; a rectangle holding the other centre has
        // corners all round it, and a first corner at θ ≥ π/6 reaches the
        // inside only after the arc wraps: −π/6 then.
        let floor = c(-PI / 6.0);
        let theta_min = (theta - err).max(floor);
        let theta_min = V::select(theta.ge(c(PI / 6.0)), floor, theta_min);
        let (gx_o, gy_o) = (gap(x0, x1, ox), gap(y0, y1, oy));
        let theta_min = V::select((gx_o + gy_o).gt(c(0.0)), theta_min, floor);
        let r_max = r2_max.sqrt() / r * c(1.0 + 1e-5);
        // The node's RL length loses 2ε per turn.
        let turn = c(PI) + theta_min + rl_turn_floor_lanes(r_max) - c(4.0 * eps + SLACK);
        let inside = r * turn.max(c(0.0)) * c(1.0 - 1e-5);
        V::select(meets, outside.min(inside), outside)
    } else {
        outside
    };
    let value = value.to_array();
    let length = value[0].min(value[1]) * (1.0 - 1e-5);
    if length.is_nan() {
        0.0
    } else {
        length.max(0.0)
    }
}

/// The knots `(r, g(r))` of [`rl_turn_floor`], each value rounded down.
const RL_KNOTS: [(f32, f32); 9] = [
    // g(1) = π, rounded down.
    (1.0, PI - 1e-4),
    (1.5, 2.8341),
    (2.0, 2.3288),
    (2.3, 1.9467),
    (2.6, 1.4678),
    (2.8, 1.0355),
    (2.9, 0.7312),
    (2.96, 0.4621),
    (3.0, 0.0),
];

/// A lower bound on `g(r) = 2δ + ε` of the module docs for `r ≥ 1` (`g(r)`
/// for `r ≥ 3` counts as 0), falling: the linear interpolation of its
/// values at nine knots, rounded down, less 10⁻⁵. `g` is concave on
/// `[1, 3]` (its second difference is negative on a grid of 200 000
/// points), so each chord lies below it; within 0.12 rad of it.
pub fn rl_turn_floor(r: f32) -> f32 {
    rl_turn_floor_lanes(r)
}

/// [`rl_turn_floor`] on [`Lanes`]: the interpolation as its first segment
/// plus one hinge `max(r − k, 0)` per further knot, weighted by the change
/// of slope there (the same bits per lane).
#[inline(always)]
fn rl_turn_floor_lanes<V: Lanes>(r: V) -> V {
    let c = V::splat;
    let x = r.max(c(1.0)).min(c(3.0));
    let slope = |w: &[(f32, f32)]| (w[1].1 - w[0].1) / (w[1].0 - w[0].0);
    let mut g = c(RL_KNOTS[0].1) + c(slope(&RL_KNOTS[..2])) * (x - c(1.0));
    // Each inner knot: the slope after it less the slope before it.
    for w in RL_KNOTS.windows(3) {
        let bend = slope(&w[1..]) - slope(&w[..2]);
        g = g + c(bend) * (x - c(w[1].0)).max(c(0.0));
    }
    let g = (g - c(1e-5)).max(c(0.0));
    V::select(r.lt(c(3.0)), g, c(0.0))
}
