//! How much a cell bound through *pivots* would spare of the leaves an
//! exact search opens in vain: `cargo run --release -p l4kde --example
//! pivot_gap` (a few seconds; results in
//! `std-shell/bench/results/pivot_gap.md`).
//!
//! The Dubins time `d` obeys the triangle inequality, so for any pose `c`
//! and every node `a` of a leaf, `d(a, t) ≥ d(c, t) − d(c, a)`: with the
//! leaf's *radius* `R = max_a d(c, a)` kept beside it, `d(c, t) − R` bounds
//! every node of the leaf below, one bound per pivot instead of one per
//! node. `R` is small only if every node is cheap to reach from `c`, so
//! the pivots here sit *behind* the leaf: at its box's centre, moved back
//! by `D` along its nodes' mean heading, heading that way, for `D` of ¼,
//! ½, 1, 2 and 4 turning radii. The bound then holds for targets ahead of
//! the leaf (whose best paths from `c` pass near it), not for those
//! behind it.
//!
//! This grows RRT trees with the Euclidean selector (seeds 1–2, 3 000
//! iterations), splits each into leaves of 16 and 48 nodes the way the
//! index does, and asks 60 planner targets per tree. For each scorer
//! (the exact cost and the network) it scores every node, so the answer
//! `p*` is known, and counts, among the leaves whose cell bound is below
//! `p*` but whose nodes' bounds are all at least `p*` (opened in vain by
//! any exact search): the cell bound over the nodes' smallest bound
//! (median), and the share of them that a pivot bound would rule out
//! (`≥ p*`), with `d(c, t)` bounded by the six-word bound (the raised
//! node bound) or by the cheap one (the node bound before raising), for
//! one pivot (`D = 2ρ`), two (`ρ`, `2ρ`) and all five. `R` is the exact
//! Dubins time over `v_max`, less nothing: the example checks on every
//! opened leaf that no pivot bound exceeds the exact cost of a node of
//! the leaf (`invalid`, which must be 0).

mod common;

use l4kde::scene::SceneProblem;
use l4kde_core::nn::embedded;
use l4kde_core::prelude::*;
use l4kde_core::rng::Rng;
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::PreparedState;

const SEEDS: u64 = 2;
const ITERATIONS: u64 = 3_000;
const QUERIES: usize = 60;
const LEAF_SIZES: [usize; 2] = [16, 48];
/// Pivot distances behind the leaf, in turning radii.
const BACK: [f32; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
/// The pivot sets reported: indices into [`BACK`].
const SETS: [(&str, &[usize]); 3] = [
    ("2ρ", &[3]),
    ("ρ, 2ρ", &[2, 3]),
    ("all five", &[0, 1, 2, 3, 4]),
];

/// A leaf's nodes, box and pivots with their radii.
struct Leaf {
    ids: Vec<usize>,
    lo: [f32; 3],
    hi: [f32; 3],
    pivots: Vec<([f32; 3], f32)>,
}

fn leaves(sys: &DubinsCar, states: &[[f32; 3]], bucket: usize) -> Vec<Leaf> {
    let exact = ExactDubinsScorer::default();
    let rho = 1.0 / sys.params().turn_rate;
    common::kd_leaves(states, &sys.metric_weights(), bucket)
        .into_iter()
        .map(|ids| {
            let (lo, hi) = common::bounding_box(&ids, states);
            let (c, s) = ids.iter().fold((0.0f32, 0.0f32), |(c, s), &i| {
                (c + states[i][2].cos(), s + states[i][2].sin())
            });
            let heading = s.atan2(c);
            let pivots = BACK
                .iter()
                .map(|&k| {
                    let d = k * rho;
                    let pivot = [
                        0.5 * (lo[0] + hi[0]) - d * heading.cos(),
                        0.5 * (lo[1] + hi[1]) - d * heading.sin(),
                        heading,
                    ];
                    let radius = ids
                        .iter()
                        .map(|&i| {
                            let mut t = [0.0f32];
                            exact.clone().score_batch(sys, &[pivot], &states[i], &mut t);
                            t[0]
                        })
                        .fold(0.0f32, f32::max);
                    (pivot, radius)
                })
                .collect();
            Leaf {
                ids,
                lo,
                hi,
                pivots,
            }
        })
        .collect()
}

/// Sums over a scene's queries for one scorer and leaf size.
#[derive(Default)]
struct Counts {
    queries: usize,
    opened: usize,
    vain: usize,
    invalid: usize,
    cell_over_node: Vec<f32>,
    /// Per set, leaves in vain ruled out with the six-word and the cheap bound.
    ruled: [[usize; 2]; 3],
}

fn report(
    name: &str,
    label: &str,
    p: &Problem<'_, DubinsCar>,
    scorer: &mut impl TransitionScorer<DubinsCar>,
) {
    let sys = p.system();
    let mut exact = ExactDubinsScorer::default();
    let mut counts: Vec<Counts> = LEAF_SIZES.iter().map(|_| Counts::default()).collect();
    for seed in 1..=SEEDS {
        let (states, prepared) = common::euclidean_rrt_states(p, seed, ITERATIONS);
        let leaf_sets: Vec<Vec<Leaf>> = LEAF_SIZES
            .iter()
            .map(|&b| leaves(sys, &states, b))
            .collect();
        let mut rng = Rng::seed(seed ^ 0x5155_4552);
        let mut scores = vec![0.0f32; states.len()];
        let mut costs = vec![0.0f32; states.len()];
        let mut bounds = vec![0.0f32; states.len()];
        for _ in 0..QUERIES {
            let t = p.sample_target(0.0, &mut rng);
            common::pruning_bounds(sys, scorer, &states, &prepared, &t, &mut bounds);
            scorer.score_batch(sys, &states, &t, &mut scores);
            exact.score_batch(sys, &states, &t, &mut costs);
            let p_star = scores.iter().copied().fold(f32::INFINITY, f32::min);
            if !p_star.is_finite() {
                continue;
            }
            let pt = PreparedState::new(sys, &t);
            for (c, leaves) in counts.iter_mut().zip(&leaf_sets) {
                c.queries += 1;
                for leaf in leaves {
                    let cell = scorer.lower_bound_box(sys, &leaf.lo, &leaf.hi, &t);
                    if cell >= p_star {
                        continue;
                    }
                    c.opened += 1;
                    // Each pivot's bound with the six-word and the cheap bound.
                    let pivot_bounds: Vec<[f32; 2]> = leaf
                        .pivots
                        .iter()
                        .map(|(pivot, radius)| {
                            let pp = [sys.prepare(pivot)];
                            let mut raised = [0.0f32];
                            common::pruning_bounds(
                                sys,
                                &mut exact,
                                &[*pivot],
                                &pp,
                                &t,
                                &mut raised,
                            );
                            let mut cheap = [0.0f32];
                            exact.lower_bounds_prepared(
                                sys,
                                &[*pivot],
                                &pp,
                                &pt,
                                &mut cheap,
                                f32::INFINITY,
                            );
                            [raised[0] - radius, cheap[0] - radius]
                        })
                        .collect();
                    let least_cost = leaf
                        .ids
                        .iter()
                        .map(|&i| costs[i])
                        .fold(f32::INFINITY, f32::min);
                    if pivot_bounds.iter().any(|b| b[0].max(b[1]) > least_cost) {
                        c.invalid += 1;
                    }
                    let node_min = leaf
                        .ids
                        .iter()
                        .map(|&i| bounds[i])
                        .fold(f32::INFINITY, f32::min);
                    if node_min < p_star || node_min <= 0.0 {
                        continue;
                    }
                    c.vain += 1;
                    c.cell_over_node.push(cell / node_min);
                    for (k, (_, set)) in SETS.iter().enumerate() {
                        for (w, ruled) in c.ruled[k].iter_mut().enumerate() {
                            let best = set
                                .iter()
                                .map(|&j| pivot_bounds[j][w])
                                .fold(f32::MIN, f32::max);
                            if best >= p_star {
                                *ruled += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    for (c, bucket) in counts.into_iter().zip(LEAF_SIZES) {
        let q = c.queries.max(1) as f64;
        let share = |n: usize| n as f64 / c.vain.max(1) as f64;
        let mut row = format!(
            "| {name}, {label} | {bucket} | {:.1} | {:.1} | {:.2} |",
            c.opened as f64 / q,
            c.vain as f64 / q,
            common::median(c.cell_over_node.clone()),
        );
        for r in c.ruled {
            row += &format!(" {:.2} / {:.2} |", share(r[0]), share(r[1]));
        }
        row += &format!(" {} |", c.invalid);
        println!("{row}");
    }
}

fn main() {
    let sets: Vec<&str> = SETS.iter().map(|s| s.0).collect();
    println!(
        "| scene, scorer | leaf size | opened | in vain | cell / node | ruled out, {} | ruled out, {} | ruled out, {} | invalid |",
        sets[0], sets[1], sets[2]
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (file, turn_rate) in [
        ("dubins_pocket", 0.5),
        ("dubins_maze", 0.5),
        ("dubins_open_behind", 0.5),
        ("dubins_pocket", std::f64::consts::PI),
    ] {
        let (name, scene) = common::shipped_scene(file, Some(turn_rate));
        let Ok(SceneProblem::Dubins(p)) = scene.problem() else {
            continue;
        };
        report(&name, "exact", &p, &mut ExactDubinsScorer::default());
        let net = embedded::dubins().expect("the embedded car network");
        let mut learned = LearnedScorer::new::<DubinsCar>(net).expect("a car network");
        report(&name, "learned", &p, &mut learned);
    }
}
