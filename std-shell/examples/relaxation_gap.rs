//! Which part of the car's node bound a cell bound would have to match:
//! `cargo run --release -p l4kde --example relaxation_gap` (about 2 s).
//!
//! The car's node bound is the largest of three relaxations of the Dubins
//! length (`length_lower_bound`): the heading-aware chord
//! ([`heading_aware_length`]), the shortest path from the node's pose to
//! the target's *position* (forward, [`pose_to_point_length`]) and the
//! shortest path from the node's *position* to the target's pose (the
//! reverse of a forward path from the target turned by π; backward). It is
//! then raised to the six-word bound. This takes the leaves that an exact
//! search opens in vain (as `leaf_waste` does: Euclidean RRT trees, seeds
//! 1–2, 3 000 iterations, leaves of 8 and 48 nodes, the exact Dubins cost
//! as the score, 40 planner targets per tree) and prints, per scene and
//! leaf size:
//!
//! * how often each relaxation is the largest at the leaf's node of
//!   smallest bound;
//! * the median over those leaves of each relaxation's smallest value over
//!   3 000 poses drawn uniformly in the leaf's box, over the leaf's
//!   smallest node bound: what a cell bound built on that relaxation alone
//!   could reach at most (a sampled minimum lies above the box's true
//!   one: with 300 poses the pocket's leaves of 48 gave 0.71 and 0.86 for
//!   the forward and backward relaxations, with 3 000 0.57 and 0.78);
//! * the median of the cell bound the search uses, over the same.
//!
//! The relaxations' angles are evaluated with `f32` arithmetic of the
//! standard library (not the core's approximations): they describe, they bound
//! nothing here.

// The scorer visitor of the shared module is not used here.
#[allow(dead_code)]
mod common;

use l4kde::scene::SceneProblem;
use l4kde_core::math::angle_diff;
use l4kde_core::prelude::*;
use l4kde_core::rng::Rng;
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::{heading_aware_length, pose_to_point_length};
use std::f32::consts::PI;

const SEEDS: u64 = 2;
const ITERATIONS: u64 = 3_000;
const QUERIES: usize = 40;
const SAMPLES: usize = 3000;

/// The three relaxations' lengths from pose `q` to pose `t` at radius `rho`:
/// heading-aware, forward and backward.
fn relaxations(q: &[f32; 3], t: &[f32; 3], rho: f32) -> [f32; 3] {
    let (dx, dy) = (t[0] - q[0], t[1] - q[1]);
    let d = dx.hypot(dy);
    let chord = dy.atan2(dx);
    let alpha = angle_diff(chord, q[2]).abs();
    let beta = angle_diff(t[2], chord).abs();
    let turn = angle_diff(t[2], q[2]).abs();
    let (c, s) = (q[2].cos(), q[2].sin());
    let forward = pose_to_point_length(c * dx + s * dy, c * dy - s * dx, rho);
    let back = t[2] + PI;
    let (cb, sb) = (back.cos(), back.sin());
    let backward = pose_to_point_length(-cb * dx - sb * dy, sb * dx - cb * dy, rho);
    [
        heading_aware_length(d, turn, alpha, beta, rho),
        forward,
        backward,
    ]
}

/// One table row: the leaves of `bucket` nodes opened in vain on `p`'s trees.
fn report(name: &str, p: &Problem<'_, DubinsCar>, turn_rate: f32, bucket: usize) {
    let sys = p.system();
    let rho = 1.0 / turn_rate;
    let speed = sys.params().speed_max;
    let mut scorer = ExactDubinsScorer::default();
    let mut largest = [0usize; 3];
    let mut reach: [Vec<f32>; 3] = Default::default();
    let mut cells = Vec::new();
    let mut rng = Rng::seed(0x5245_4c41);
    for seed in 1..=SEEDS {
        let (states, prepared) = common::euclidean_rrt_states(p, seed, ITERATIONS);
        let leaves = common::kd_leaves(&states, &sys.metric_weights(), bucket);
        let mut qrng = Rng::seed(seed ^ 0x5155_4552);
        let mut scores = vec![0.0f32; states.len()];
        let mut bounds = vec![0.0f32; states.len()];
        for _ in 0..QUERIES {
            let t = p.sample_target(0.0, &mut qrng);
            common::pruning_bounds(sys, &mut scorer, &states, &prepared, &t, &mut bounds);
            scorer.score_batch(sys, &states, &t, &mut scores);
            let p_star = scores.iter().copied().fold(f32::INFINITY, f32::min);
            for ids in &leaves {
                let (lo, hi) = common::bounding_box(ids, &states);
                let cell = scorer.lower_bound_box(sys, &lo, &hi, &t);
                let Some(&best) = ids
                    .iter()
                    .min_by(|&&a, &&b| bounds[a].total_cmp(&bounds[b]))
                else {
                    continue;
                };
                let node_min = bounds[best];
                if cell >= p_star || node_min < p_star || node_min <= 0.0 {
                    continue;
                }
                let at_best = relaxations(&states[best], &t, rho);
                let top = (0..3)
                    .max_by(|&a, &b| at_best[a].total_cmp(&at_best[b]))
                    .unwrap_or(0);
                largest[top] += 1;
                let mut smallest = [f32::INFINITY; 3];
                for _ in 0..SAMPLES {
                    let q: [f32; 3] = core::array::from_fn(|k| rng.range(lo[k], hi[k]));
                    for (m, r) in smallest.iter_mut().zip(relaxations(&q, &t, rho)) {
                        *m = m.min(r);
                    }
                }
                for (v, m) in reach.iter_mut().zip(smallest) {
                    v.push(m / speed / node_min);
                }
                cells.push(cell / node_min);
            }
        }
    }
    let [a, b, c] = reach.map(common::median);
    println!(
        "| {name} | {bucket} | {} | {} / {} / {} | {a:.2} / {b:.2} / {c:.2} | {:.2} |",
        cells.len(),
        largest[0],
        largest[1],
        largest[2],
        common::median(cells)
    );
}

fn main() {
    println!(
        "| scene | leaf size | leaves opened in vain | largest at the best node: heading-aware / forward / backward \
         | box minimum over the node minimum: heading-aware / forward / backward | cell bound over the node minimum |"
    );
    println!("|---|---:|---:|---|---|---:|");
    for (file, turn_rate) in [
        ("dubins_pocket", 0.5),
        ("dubins_maze", 0.5),
        ("dubins_pocket", PI),
    ] {
        let (name, scene) = common::shipped_scene(file, Some(f64::from(turn_rate)));
        let Ok(SceneProblem::Dubins(p)) = scene.problem() else {
            panic!("{file} is a car scene");
        };
        for bucket in [8, 48] {
            report(&name, &p, turn_rate, bucket);
        }
    }
}
