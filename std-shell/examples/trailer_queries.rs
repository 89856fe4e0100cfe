//! How right the trailer's network is on the planner's own queries,
//! checked against the lattice search the labels come from:
//! `cargo run --release -p l4kde --example trailer_queries` (about 4 min).
//!
//! The trailer's labels are lattice-search costs to states the search
//! reached; a planner's target has a uniform hitch angle and lies anywhere.
//! This grows the Euclidean RRT tree of `trailer_walls` (seed 1, 1 500
//! iterations), asks the first 12 planner targets of `score_band`'s query
//! stream, and for two nodes of each query – the one of smallest lower
//! bound and the network's winner (the argmin of the clamped prediction) –
//! runs the obstacle-free lattice search from the node
//! ([`uniform_cost_search`] at the labels' coarsest scale, up to 25 s) and
//! takes the cheapest state it reached within 0.3 m and 0.2 rad (both
//! headings) of the target: a real trajectory's duration to near the
//! target, `∞` when no state is that close (an unreachable hitch angle, or
//! more than 25 s). Printed per query: the hitch angles `θ1 − θ2` of node
//! and target, the bound, the prediction and that cost, for both nodes.

// Only the scene loader of the shared module is used here.
#[allow(dead_code)]
mod common;

use l4kde::dataset::planner_labels::SearchLabeled;
use l4kde::dataset::search::{uniform_cost_search, SearchOptions};
use l4kde::scene::SceneProblem;
use l4kde_core::math::angle_diff;
use l4kde_core::nn::embedded;
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::prelude::*;
use l4kde_core::problem::Propagation;
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::EuclideanScan;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::trailer::Trailer;
use l4kde_core::tree::{Node, Tree};
use l4kde_core::world::World;

const ITERATIONS: u64 = 1_500;
const QUERIES: usize = 12;
/// How near (m, rad) a reached state must be to the target to count.
const NEAR: (f32, f32) = (0.3, 0.2);

fn main() {
    let (_, scene) = common::shipped_scene("trailer_walls", None);
    let SceneProblem::Trailer(p) = scene.problem().expect("the scene's problem") else {
        panic!("trailer_walls is a trailer scene");
    };
    let sys = *p.system();
    let net = embedded::trailer().expect("the embedded trailer network");
    let mut scorer = LearnedScorer::new::<Trailer>(net).expect("a trailer network");
    let mut slots = vec![Node::EMPTY; ITERATIONS as usize + 2];
    let mut tree = Tree::new(&mut slots);
    let mut rng = Rng::seed(1);
    Rrt::default().solve(
        &p,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut rng,
        &mut IterationLimit(ITERATIONS),
    );
    let states: Vec<[f32; 4]> = tree.iter().map(|(_, n)| n.state).collect();
    let scale = sys
        .search_scales()
        .last()
        .cloned()
        .expect("the trailer's search scales");
    let world = World::new([-40.0, -40.0], [60.0, 60.0], &[]).expect("an open world");
    let controls = sys.search_controls();
    let lattice = |from: &[f32; 4], to: &[f32; 4]| {
        let step = Propagation {
            step: scale.step,
            min_steps: 1,
            max_steps: 1,
        };
        let problem = Problem::new(sys, world, *from, *p.goal(), step).expect("a search problem");
        let opts = SearchOptions {
            hold_steps: 1,
            resolution: scale.resolution.clone(),
            max_cost: 25.0,
            max_states: 3_000_000,
        };
        uniform_cost_search(&problem, &controls, &opts)
            .iter()
            .filter(|r| {
                let s = r.state;
                (s[0] - to[0]).hypot(s[1] - to[1]) < NEAR.0
                    && angle_diff(s[2], to[2]).abs() < NEAR.1
                    && angle_diff(s[3], to[3]).abs() < NEAR.1
            })
            .map(|r| r.cost)
            .fold(f32::INFINITY, f32::min)
    };
    println!(
        "| query | target hitch | node | node hitch | distance, m | bound, s | predicted, s | lattice, s |"
    );
    println!("|---:|---:|---|---:|---:|---:|---:|---:|");
    let mut qrng = Rng::seed(1 ^ 0x5155_4552);
    let mut scores = vec![0.0f32; states.len()];
    for q in 1..=QUERIES {
        let t = p.sample_target(0.0, &mut qrng);
        let bounds: Vec<f32> = states
            .iter()
            .map(|s| scorer.lower_bound(&sys, s, &t))
            .collect();
        scorer.score_batch(&sys, &states, &t, &mut scores);
        let argmin = |v: &[f32]| {
            v.iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(i, _)| i)
        };
        for (what, i) in [
            ("smallest bound", argmin(&bounds)),
            ("winner", argmin(&scores)),
        ] {
            let s = &states[i];
            println!(
                "| {q} | {:.2} | {what} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                sys.hitch_angle(&t),
                sys.hitch_angle(s),
                (s[0] - t[0]).hypot(s[1] - t[1]),
                bounds[i],
                scores[i],
                lattice(s, &t)
            );
        }
    }
}
