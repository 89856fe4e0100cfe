//! How many index leaves an exact bounded search must open that hold no
//! node it needs: `cargo run --release -p l4kde --example leaf_waste`
//! (about 10 s).
//!
//! A best-first search opens every leaf whose cell bound is below the
//! query's answer `p*` (the best score), and bounds each of the leaf's
//! nodes; a node is needed only if its own bound is below `p*`. This
//! grows RRT trees with the Euclidean selector (seeds 1–3, 3 000
//! iterations), splits each tree's nodes into leaves of at most `B` nodes
//! the way the index does (at the median of the widest coordinate,
//! weighted by the system's metric), asks 100 planner targets per tree,
//! scores **every** node (so `p*` is the true answer) and prints, as means
//! over the queries, per scene, scorer and leaf size:
//!
//! * `opened`: leaves whose cell bound (the scorer's box bound over the
//!   leaf's bounding box) is below `p*`, which any exact search opens,
//!   whatever its order;
//! * `no node below p*`: those of them in which every node's bound (the
//!   one the search prunes with, raised by the scorer's refinement: the
//!   car's six-word bound) is at least `p*`;
//! * `node bounds`: the nodes of the opened leaves;
//! * `with 4 heading bins`: the nodes an ideal search would bound if each
//!   leaf also kept the boxes of four groups of its nodes by heading and
//!   bounded only the groups whose box bound is below `p*`;
//! * `needed`: nodes whose bound is below `p*` (scored by any exact search);
//! * for the leaves opened in vain (on every fourth query), medians of
//!   their cell bound and of the smallest bound of 3 000 poses drawn
//!   uniformly in their box, each over the smallest bound of their nodes,
//!   and the share of them whose box holds a drawn pose below `p*`: how
//!   much a cell bound as tight as the box allows would spare; and the
//!   median of their nodes' smallest *unraised* bound (the node bound
//!   before the scorer's refinement, which the cell bound relaxes) over
//!   the raised one.
//!
//! The leaves are this example's own split, not the index's (which splits
//! as nodes arrive), so the counts show the order of magnitude.

#[macro_use]
mod common;

use l4kde_core::prelude::*;
use l4kde_core::rng::Rng;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::{PreparedState, Vector};

const SEEDS: u64 = 3;
const ITERATIONS: u64 = 3_000;
const QUERIES: usize = 100;
const LEAF_SIZES: [usize; 4] = [8, 16, 32, 48];
const BINS: usize = 4;
/// The heading coordinate of the car's and the trailer's states.
const HEADING: usize = 2;

/// A leaf: its box, and its nodes in `BINS` groups by heading with their boxes.
struct Leaf<X> {
    ids: Vec<usize>,
    bounds: (X, X),
    bins: Vec<(Vec<usize>, (X, X))>,
}

fn leaves_of<X: Vector>(states: &[X], weights: &[f32], bucket: usize) -> Vec<Leaf<X>> {
    common::kd_leaves(states, weights, bucket)
        .into_iter()
        .map(|mut ids| {
            let bounds = common::bounding_box(&ids, states);
            ids.sort_by(|&a, &b| {
                states[a].as_ref()[HEADING].total_cmp(&states[b].as_ref()[HEADING])
            });
            let bins = ids
                .chunks(ids.len().div_ceil(BINS).max(1))
                .map(|c| (c.to_vec(), common::bounding_box(c, states)))
                .collect();
            Leaf { ids, bounds, bins }
        })
        .collect()
}

/// Sums over a run's queries.
#[derive(Default)]
struct Counts {
    queries: usize,
    opened: f64,
    empty: f64,
    bounded: f64,
    binned: f64,
    needed: f64,
    /// Per leaf opened in vain (sampled queries): its cell bound and the
    /// smallest bound of [`SAMPLES`] poses drawn in its box, both over its
    /// nodes' smallest bound, whether that pose bound is below `p*`, and
    /// the smallest unraised node bound over the raised one.
    vain: Vec<(f32, f32, bool, f32)>,
}

/// Poses drawn uniformly in the box of a leaf opened in vain.
const SAMPLES: usize = 3000;
/// Every how many queries the leaves opened in vain are sampled.
const SAMPLE_EVERY: usize = 4;

/// The smallest pruning bound to `t` of [`SAMPLES`] poses drawn uniformly
/// in the box `lo..hi`.
fn box_minimum<S: System>(
    sys: &S,
    scorer: &mut impl TransitionScorer<S>,
    (lo, hi): &(S::State, S::State),
    t: &S::State,
    rng: &mut Rng,
) -> f32 {
    let poses: Vec<S::State> = (0..SAMPLES)
        .map(|_| {
            let mut x = *lo;
            for (k, v) in x.as_mut().iter_mut().enumerate() {
                *v = rng.range(*v, hi.as_ref()[k]);
            }
            x
        })
        .collect();
    let prepared: Vec<_> = poses.iter().map(|x| sys.prepare(x)).collect();
    let mut b = vec![0.0f32; SAMPLES];
    common::pruning_bounds(sys, scorer, &poses, &prepared, t, &mut b);
    b.into_iter().fold(f32::INFINITY, f32::min)
}

/// One row per leaf size for `scorer` on the trees of `p`.
fn report<S: System>(name: &str, p: &Problem<'_, S>, scorer: &mut impl TransitionScorer<S>) {
    let sys = p.system();
    let weights = sys.metric_weights();
    let mut counts: Vec<Counts> = LEAF_SIZES.iter().map(|_| Counts::default()).collect();
    for seed in 1..=SEEDS {
        let (states, prepared) = common::euclidean_rrt_states(p, seed, ITERATIONS);
        let leaf_sets: Vec<Vec<Leaf<S::State>>> = LEAF_SIZES
            .iter()
            .map(|&b| leaves_of(&states, weights.as_ref(), b))
            .collect();
        let mut qrng = Rng::seed(seed ^ 0x5155_4552);
        let mut scores = vec![0.0f32; states.len()];
        let mut bounds = vec![0.0f32; states.len()];
        let mut cheap = vec![0.0f32; states.len()];
        let mut srng = Rng::seed(seed ^ 0x424f_5853);
        for query in 0..QUERIES {
            let t = p.sample_target(0.0, &mut qrng);
            common::pruning_bounds(sys, scorer, &states, &prepared, &t, &mut bounds);
            let pt = PreparedState::new(sys, &t);
            for ((xs, ps), os) in states
                .chunks(16)
                .zip(prepared.chunks(16))
                .zip(cheap.chunks_mut(16))
            {
                scorer.lower_bounds_prepared(sys, xs, ps, &pt, os, f32::INFINITY);
            }
            scorer.score_batch(sys, &states, &t, &mut scores);
            let p_star = scores.iter().copied().fold(f32::INFINITY, f32::min);
            if !p_star.is_finite() {
                continue;
            }
            let needed = bounds.iter().filter(|&&b| b < p_star).count() as f64;
            for (c, leaves) in counts.iter_mut().zip(&leaf_sets) {
                c.queries += 1;
                c.needed += needed;
                for leaf in leaves {
                    let (lo, hi) = &leaf.bounds;
                    let cell = scorer.lower_bound_box(sys, lo, hi, &t);
                    if cell >= p_star {
                        continue;
                    }
                    c.opened += 1.0;
                    c.bounded += leaf.ids.len() as f64;
                    let node_min = leaf
                        .ids
                        .iter()
                        .map(|&i| bounds[i])
                        .fold(f32::INFINITY, f32::min);
                    if node_min >= p_star {
                        c.empty += 1.0;
                        if query % SAMPLE_EVERY == 0 && node_min > 0.0 {
                            let m = box_minimum(sys, scorer, &leaf.bounds, &t, &mut srng);
                            let cheap_min = leaf
                                .ids
                                .iter()
                                .map(|&i| cheap[i])
                                .fold(f32::INFINITY, f32::min);
                            c.vain.push((
                                cell / node_min,
                                m / node_min,
                                m < p_star,
                                cheap_min / node_min,
                            ));
                        }
                    }
                    for (ids, (lo, hi)) in &leaf.bins {
                        if scorer.lower_bound_box(sys, lo, hi, &t) < p_star {
                            c.binned += ids.len() as f64;
                        }
                    }
                }
            }
        }
    }
    for (c, bucket) in counts.into_iter().zip(LEAF_SIZES) {
        let q = c.queries.max(1) as f64;
        let with_pose = c.vain.iter().filter(|v| v.2).count() as f64 / c.vain.len().max(1) as f64;
        println!(
            "| {name} | {bucket} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} |",
            c.opened / q,
            c.empty / q,
            c.bounded / q,
            c.binned / q,
            c.needed / q,
            common::median(c.vain.iter().map(|v| v.0).collect()),
            common::median(c.vain.iter().map(|v| v.1).collect()),
            with_pose,
            common::median(c.vain.iter().map(|v| v.3).collect()),
        );
    }
}

report_visitor!(Report, report);

fn main() {
    println!(
        "| scene, scorer | leaf size | opened | no node below p* | node bounds \
         | with {BINS} heading bins | needed | in vain: cell / node | box / node | box below p* \
         | unraised node / node |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (file, turn_rate) in [
        ("dubins_pocket", Some(0.5)),
        ("dubins_maze", Some(0.5)),
        ("dubins_pocket", Some(std::f64::consts::PI)),
        ("trailer_walls", None),
    ] {
        let (name, scene) = common::shipped_scene(file, turn_rate);
        common::with_scorers(&name, &scene, &mut Report);
    }
}
