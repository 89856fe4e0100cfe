//! How wide the band of nodes is that an exact bounded search must score:
//! `cargo run --release -p l4kde --example score_band`.
//!
//! A bounded search (`IndexedSelector`) can rule a node out only when its
//! lower bound `b` is at least the best score `p*` found; every node with
//! `b < p*` is scored whatever the search order. So the scored count of a
//! query is at least `#{b < p*}`, and it is large when the winner's score
//! sits far above the smallest bound `b_min` of the tree. This grows RRT
//! trees with the Euclidean selector (seeds 1–5, 1 500 iterations, as
//! `l4kde evaluate` does), asks 100 planner targets per tree
//! (`Problem::sample_target`), scores **every** node with the selector's
//! scorer and its lower bound, and prints per scene and scorer, as means
//! over the queries:
//!
//! * `b < p*`: the nodes an exact search must score at least (`b` is the
//!   bound the search prunes with: the scorer's node bound, raised by its
//!   refinement where it has one, the car's six-word bound);
//! * `p* / b_min`: how far the winner's score sits above the smallest bound;
//! * `p* / b(argmin)`, median: how far above its own bound the winner is;
//! * `b < x · b_min` for x = 1.05, 1.2, 1.5: how the band's population
//!   grows with its width (what a tighter bound or score would leave).
//!
//! With `-- --pairs`, the first 12 queries of seed 1 are printed too:
//! the target, the node of smallest bound and the winner, with their
//! bounds and scores (states as the system stores them).
//!
//! With the exact Dubins cost as the scorer, `p* / b_min` measures the
//! bound alone (the score is the truth); with a network, bound and
//! prediction together.

mod common;

use l4kde_core::prelude::*;
use l4kde_core::rng::Rng;
use l4kde_core::select::TransitionScorer;

const SEEDS: u64 = 5;
const ITERATIONS: u64 = 1_500;
const QUERIES: usize = 100;
const WIDTHS: [f32; 3] = [1.05, 1.2, 1.5];
/// Queries of seed 1 printed pair by pair with `-- --pairs`.
const PAIRS: usize = 12;

/// One row of the table for `scorer` on the trees of `p`.
fn report<S: System>(
    name: &str,
    p: &Problem<'_, S>,
    scorer: &mut impl TransitionScorer<S>,
    pairs: bool,
) {
    let sys = p.system();
    let (mut must, mut spread, mut queries, mut nodes) = (0.0f64, 0.0f64, 0usize, 0usize);
    let mut within = [0.0f64; WIDTHS.len()];
    let mut own = Vec::new();
    for seed in 1..=SEEDS {
        let (states, prepared) = common::euclidean_rrt_states(p, seed, ITERATIONS);
        nodes += states.len();
        let mut qrng = Rng::seed(seed ^ 0x5155_4552);
        let mut scores = vec![0.0f32; states.len()];
        let mut bounds = vec![0.0f32; states.len()];
        for _ in 0..QUERIES {
            let t = p.sample_target(0.0, &mut qrng);
            common::pruning_bounds(sys, scorer, &states, &prepared, &t, &mut bounds);
            scorer.score_batch(sys, &states, &t, &mut scores);
            let Some((best, p_star)) = scores
                .iter()
                .copied()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
            else {
                continue;
            };
            let b_min = bounds.iter().copied().fold(f32::INFINITY, f32::min);
            if !(b_min > 0.0 && p_star.is_finite()) {
                continue;
            }
            queries += 1;
            must += bounds.iter().filter(|&&b| b < p_star).count() as f64;
            spread += f64::from(p_star / b_min);
            own.push(p_star / bounds[best].max(f32::MIN_POSITIVE));
            if pairs && seed == 1 && queries <= PAIRS {
                let nearest = bounds
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(0, |(i, _)| i);
                println!("{name}, query {queries}: target {:?}", t);
                for (what, i) in [("smallest bound", nearest), ("winner", best)] {
                    println!(
                        "    {what}: node {:?}, bound {:.2}, score {:.2}",
                        states[i], bounds[i], scores[i]
                    );
                }
            }
            for (w, x) in within.iter_mut().zip(WIDTHS) {
                *w += bounds.iter().filter(|&&b| b < x * b_min).count() as f64;
            }
        }
    }
    own.sort_by(f32::total_cmp);
    let q = queries.max(1) as f64;
    let median = own.get(own.len() / 2).copied().unwrap_or(f32::NAN);
    print!(
        "| {name} | {:.0} | {queries} | {:.1} | {:.2} | {median:.2} |",
        nodes as f64 / SEEDS as f64,
        must / q,
        spread / q
    );
    for w in within {
        print!(" {:.1} |", w / q);
    }
    println!();
}

/// [`report`] for every scorer, printing pairs or not.
struct Report {
    pairs: bool,
}

impl common::ScorerVisitor for Report {
    fn visit<S: System>(
        &mut self,
        name: &str,
        problem: &Problem<'_, S>,
        scorer: &mut impl TransitionScorer<S>,
    ) {
        report(name, problem, scorer, self.pairs);
    }
}

fn main() {
    let pairs = std::env::args().any(|a| a == "--pairs");
    println!(
        "| scene, scorer | tree nodes | queries | b < p* | p* / b_min | p* / b(argmin), median \
         | b < 1.05 b_min | b < 1.2 b_min | b < 1.5 b_min |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let scenes: [(&str, Option<f64>); 5] = [
        ("dubins_pocket", Some(0.5)),
        ("dubins_open_behind", Some(0.5)),
        ("dubins_pocket", Some(std::f64::consts::PI)),
        ("trailer_walls", None),
        ("pendulum_obstacles", None),
    ];
    for (file, turn_rate) in scenes {
        let (name, scene) = common::shipped_scene(file, turn_rate);
        common::with_scorers(&name, &scene, &mut Report { pairs });
    }
}
