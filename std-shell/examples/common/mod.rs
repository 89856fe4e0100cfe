//! What the examples share: loading a shipped scene and the scorers to
//! compare on it.

use l4kde::scene::{Scene, SceneProblem};
use l4kde_core::nn::embedded;
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::prelude::*;
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::EuclideanScan;
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::pendulum::DoublePendulum;
use l4kde_core::system::trailer::Trailer;
use l4kde_core::system::{Prepared, PreparedState, Vector};
use l4kde_core::tree::{Node, Tree};

/// The shipped scene `std-shell/scenes/{file}.toml`, with its turn rate
/// set to `turn_rate` if given, and a name for tables
/// (`"{file} Ω = {turn_rate}"`).
pub fn shipped_scene(file: &str, turn_rate: Option<f64>) -> (String, Scene) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{file}.toml"));
    let sets: Vec<(String, f64)> = turn_rate
        .map(|o| vec![("turn_rate".to_string(), o)])
        .unwrap_or_default();
    let scene = Scene::load_with(&path, &sets).expect("a shipped scene");
    let name = match turn_rate {
        Some(o) => format!("{file} Ω = {o:.2}"),
        None => file.to_string(),
    };
    (name, scene)
}

/// What an example does with one scorer on one scene's problem.
#[allow(dead_code)] // not every example visits every scorer
pub trait ScorerVisitor {
    /// Called once per scorer of the scene (see [`with_scorers`]).
    fn visit<S: System>(
        &mut self,
        name: &str,
        problem: &Problem<'_, S>,
        scorer: &mut impl TransitionScorer<S>,
    );
}

/// Calls `v` with the scorers worth comparing on `scene`: the exact
/// Dubins cost and the embedded network for the car, the embedded network
/// for the trailer and the pendulum; each named `"{name}, exact"` or
/// `"{name}, learned"`.
#[allow(dead_code)] // not every example visits every scorer
pub fn with_scorers(name: &str, scene: &Scene, v: &mut impl ScorerVisitor) {
    match scene.problem().expect("a shipped scene's problem") {
        SceneProblem::Dubins(p) => {
            v.visit(
                &format!("{name}, exact"),
                &p,
                &mut ExactDubinsScorer::default(),
            );
            let net = embedded::dubins().expect("the embedded car network");
            let mut learned = LearnedScorer::new::<DubinsCar>(net).expect("a car network");
            v.visit(&format!("{name}, learned"), &p, &mut learned);
        }
        SceneProblem::Trailer(p) => {
            let net = embedded::trailer().expect("the embedded trailer network");
            let mut learned = LearnedScorer::new::<Trailer>(net).expect("a trailer network");
            v.visit(&format!("{name}, learned"), &p, &mut learned);
        }
        SceneProblem::Pendulum(p) => {
            let net = embedded::pendulum().expect("the embedded pendulum network");
            let mut learned =
                LearnedScorer::new::<DoublePendulum>(net).expect("a pendulum network");
            v.visit(&format!("{name}, learned"), &p, &mut learned);
        }
        _ => {}
    }
}

/// The states of the RRT tree that the Euclidean selector grows on `p`
/// (seed `seed`, `iterations` iterations), with their prepared quantities.
#[allow(dead_code)] // not every example grows trees
pub fn euclidean_rrt_states<S: System>(
    p: &Problem<'_, S>,
    seed: u64,
    iterations: u64,
) -> (Vec<S::State>, Vec<Prepared>) {
    let mut slots = vec![Node::EMPTY; iterations as usize + 2];
    let mut tree = Tree::new(&mut slots);
    let mut rng = Rng::seed(seed);
    Rrt::default().solve(
        p,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut rng,
        &mut IterationLimit(iterations),
    );
    let states: Vec<S::State> = tree.iter().map(|(_, n)| n.state).collect();
    let prepared = states.iter().map(|x| p.system().prepare(x)).collect();
    (states, prepared)
}

/// `out[i]` ← the bound a bounded search prunes `states[i]` with for
/// `target`: the scorer's node bound, raised by its refinement where it
/// has one (the car's six-word bound).
#[allow(dead_code)] // not every example bounds nodes
pub fn pruning_bounds<S: System>(
    sys: &S,
    scorer: &mut impl TransitionScorer<S>,
    states: &[S::State],
    prepared: &[Prepared],
    target: &S::State,
    out: &mut [f32],
) {
    let t = PreparedState::new(sys, target);
    for ((xs, ps), os) in states
        .chunks(16)
        .zip(prepared.chunks(16))
        .zip(out.chunks_mut(16))
    {
        scorer.lower_bounds_prepared(sys, xs, ps, &t, os, f32::INFINITY);
        if scorer.refines(sys) {
            scorer.refine_bounds(sys, xs, ps, &t, os, f32::INFINITY);
        }
    }
}

/// A [`ScorerVisitor`] named `$visitor` whose `visit` is
/// `$report(name, problem, scorer)`.
#[allow(unused_macros)] // not every example reports this way
macro_rules! report_visitor {
    ($visitor:ident, $report:ident) => {
        /// Calls the example's report for every scorer.
        struct $visitor;

        impl common::ScorerVisitor for $visitor {
            fn visit<S: System>(
                &mut self,
                name: &str,
                problem: &Problem<'_, S>,
                scorer: &mut impl TransitionScorer<S>,
            ) {
                $report(name, problem, scorer);
            }
        }
    };
}

/// The nodes `0..states.len()` split into leaves of at most `bucket`
/// nodes the way the index splits (at the median of the widest
/// coordinate, its spread weighted by `weights`), as lists of indices.
#[allow(dead_code)] // not every example splits trees
pub fn kd_leaves<X: Vector>(states: &[X], weights: &[f32], bucket: usize) -> Vec<Vec<usize>> {
    fn split<X: Vector>(
        ids: &mut [usize],
        states: &[X],
        weights: &[f32],
        bucket: usize,
        out: &mut Vec<Vec<usize>>,
    ) {
        if ids.len() <= bucket.max(1) {
            out.push(ids.to_vec());
            return;
        }
        let coord = |i: usize, k: usize| states[i].as_ref()[k];
        let spread = |k: usize| {
            let (lo, hi) = ids
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &i| {
                    (lo.min(coord(i, k)), hi.max(coord(i, k)))
                });
            (hi - lo) * weights[k]
        };
        let k = (0..weights.len())
            .max_by(|&a, &b| spread(a).total_cmp(&spread(b)))
            .unwrap_or(0);
        ids.sort_by(|&a, &b| coord(a, k).total_cmp(&coord(b, k)));
        let (a, b) = ids.split_at_mut(ids.len() / 2);
        split(a, states, weights, bucket, out);
        split(b, states, weights, bucket, out);
    }
    let mut ids: Vec<usize> = (0..states.len()).collect();
    let mut out = Vec::new();
    if !ids.is_empty() {
        split(&mut ids, states, weights, bucket, &mut out);
    }
    out
}

/// The bounding box `(lo, hi)` of the states `ids` (not empty).
#[allow(dead_code)] // not every example splits trees
pub fn bounding_box<X: Vector>(ids: &[usize], states: &[X]) -> (X, X) {
    let (mut lo, mut hi) = (states[ids[0]], states[ids[0]]);
    for &i in ids {
        for (k, &v) in states[i].as_ref().iter().enumerate() {
            lo.as_mut()[k] = lo.as_ref()[k].min(v);
            hi.as_mut()[k] = hi.as_ref()[k].max(v);
        }
    }
    (lo, hi)
}

/// The median of `v` (the upper one of an even count; NaN for none).
#[allow(dead_code)] // not every example takes medians
pub fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
}
