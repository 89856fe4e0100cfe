//! How far the trailer's index-cell bound sits below the node bounds it
//! stands in for: `cargo run --release -p l4kde --example cell_bound_gap`
//! (about 30 s).
//!
//! A bounded search opens an index leaf when the leaf's cell bound
//! ([`System::time_lower_bound_box`]) is below the best score so far, and
//! then bounds each of its nodes ([`System::time_lower_bound`]). A leaf
//! whose cell bound is far below its nodes' smallest bound is opened for
//! nothing. This draws random cells of the trailer (default parameters:
//! turning radius 2 m, 1 m/s, so times are lengths) around random centres,
//! a target pose within `R` metres of the centre (any heading, any hitch
//! angle within 0.9 rad), and compares, as means over 400 cells:
//!
//! * `cell / nodes`: the cell bound over the smallest bound of 32 nodes
//!   drawn uniformly in the cell (a leaf's population);
//! * `cell / continuum`: the cell bound over the smallest bound of 20 000
//!   poses drawn in the cell (about the tightest any cell bound could be);
//! * `continuum / nodes`: what a perfect cell bound would still lose to
//!   the sparse population;
//! * `+ pose-to-point`: the cell bound raised to the smallest
//!   pose-to-point length ([`pose_to_point_length`]) over those poses,
//!   forward (from the cell's pose to the target's position) and backward
//!   (from the cell's position to the target's pose, reversed): the two
//!   relaxations the node bound has and the cell bound has only in part,
//!   taken at their exact minimum over the cell (sampled), over the
//!   nodes' smallest bound.
//!
//! Cell sizes (x, y, tractor heading, trailer heading, in m and rad): a
//! tiny cell, a small one, and the size of the leaves the learned selector
//! opens on `trailer_walls` (the mean widths of opened leaves, measured).

use l4kde_core::math::{cos, sin};
use l4kde_core::rng::Rng;
use l4kde_core::system::dubins::pose_to_point_length;
use l4kde_core::system::trailer::Trailer;
use l4kde_core::system::System;

/// Cells per row.
const CELLS: usize = 400;
/// Nodes per cell (a leaf).
const NODES: usize = 32;
/// Poses sampled per cell for the continuum minimum.
const SAMPLES: usize = 20_000;

/// The target's position in the frame of pose `a`, and `a`'s position in
/// the frame of the target pose `b`: the arguments of the forward and the
/// backward pose-to-point length (which mirrors them to `y ≥ 0` itself).
fn frames(a: &[f32; 4], b: &[f32; 4]) -> ([f32; 2], [f32; 2]) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (ca, sa) = (cos(a[2]), sin(a[2]));
    let (cb, sb) = (cos(b[2]), sin(b[2]));
    (
        [ca * dx + sa * dy, ca * dy - sa * dx],
        [cb * dx + sb * dy, cb * dy - sb * dx],
    )
}

fn main() {
    let trailer = Trailer::default();
    let rho = 1.0 / trailer.params().turn_rate;
    let sizes: [(&str, [f32; 4]); 3] = [
        ("tiny  0.2 × 0.2 m, 0.1 × 0.1 rad", [0.2, 0.2, 0.1, 0.1]),
        ("small 0.6 × 0.6 m, 0.4 × 0.4 rad", [0.6, 0.6, 0.4, 0.4]),
        ("leaf  1.3 × 1.8 m, 1.4 × 1.0 rad", [1.3, 1.8, 1.4, 1.0]),
    ];
    println!(
        "| cell | R, m | cell / nodes | cell / continuum | continuum / nodes | + pose-to-point |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, w) in sizes {
        for r in [1.5f32, 3.0, 5.0] {
            let mut rng = Rng::seed(5);
            let mut sums = [0.0f64; 4];
            let mut n = 0usize;
            for _ in 0..CELLS {
                let c = [
                    rng.range(1.0, 15.0),
                    rng.range(1.0, 15.0),
                    rng.range(-2.4, 2.4),
                ];
                let c3 = c[2] + rng.range(-0.5, 0.5);
                let centre = [c[0], c[1], c[2], c3];
                let lo: [f32; 4] = core::array::from_fn(|i| centre[i] - 0.5 * w[i]);
                let hi: [f32; 4] = core::array::from_fn(|i| centre[i] + 0.5 * w[i]);
                let th = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
                let b = [
                    c[0] + rng.range(-r, r),
                    c[1] + rng.range(-r, r),
                    th,
                    th + rng.range(-0.9, 0.9),
                ];
                let pose = |rng: &mut Rng| -> [f32; 4] {
                    core::array::from_fn(|i| rng.range(lo[i], hi[i]))
                };
                let cell = trailer.time_lower_bound_box(&lo, &hi, &b);
                let nodes = (0..NODES)
                    .map(|_| trailer.time_lower_bound(&pose(&mut rng), &b))
                    .fold(f32::INFINITY, f32::min);
                let (mut continuum, mut forward, mut backward) =
                    (f32::INFINITY, f32::INFINITY, f32::INFINITY);
                for _ in 0..SAMPLES {
                    let a = pose(&mut rng);
                    continuum = continuum.min(trailer.time_lower_bound(&a, &b));
                    let (f, k) = frames(&a, &b);
                    forward = forward.min(pose_to_point_length(f[0], f[1], rho));
                    backward = backward.min(pose_to_point_length(k[0], k[1], rho));
                }
                if !(nodes > 0.0 && nodes.is_finite() && continuum > 0.0) {
                    continue;
                }
                let v = trailer.params().speed_max;
                let raised = cell.max(forward / v).max(backward / v);
                let ratios = [
                    cell / nodes,
                    cell / continuum,
                    continuum / nodes,
                    raised / nodes,
                ];
                for (s, x) in sums.iter_mut().zip(ratios) {
                    *s += f64::from(x);
                }
                n += 1;
            }
            let m = |i: usize| sums[i] / n.max(1) as f64;
            println!(
                "| {name} | {r} | {:.3} | {:.3} | {:.3} | {:.3} |",
                m(0),
                m(1),
                m(2),
                m(3)
            );
        }
    }
}
