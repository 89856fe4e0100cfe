//! SST's radii in each selector's units: `cargo run --release -p l4kde
//! --example typical_step`.
//!
//! [`SstParams::for_problem`](l4kde_core::plan::sst::SstParams::for_problem)
//! derives the selection radius δ_BN = min(4·L, D/4) from the median
//! baseline-metric length `L` of one random motion from the start and the
//! median metric distance `D` between two random states
//! ([`typical_step`], [`typical_separation`]), and SST uses it
//! in the selector's score units (seconds for the learned and the exact
//! selectors). This prints `L`, `D` and δ_BN measured three ways on the
//! same motions and pairs: by the metric, by the selector's own score, and
//! by [`System::time_lower_bound`] (what
//! [`SstParams::for_time_scores`](l4kde_core::plan::sst::SstParams::for_time_scores)
//! uses), for the shipped scenes and networks.

#[macro_use]
mod common;

use l4kde_core::plan::common::{
    typical_separation, typical_separation_by, typical_step, typical_step_by,
};
use l4kde_core::prelude::*;
use l4kde_core::select::TransitionScorer;

/// `L`, `D` and δ_BN by the metric and by the selector's score, on the
/// planners' motions and pairs.
fn report<S: System>(name: &str, p: &Problem<'_, S>, scorer: &mut impl TransitionScorer<S>) {
    let sys = p.system();
    let mut score = |a: &S::State, b: &S::State| {
        let mut out = [0.0f32];
        scorer.score_batch(sys, core::slice::from_ref(a), b, &mut out);
        out[0]
    };
    let (l, d) = (typical_step(p), typical_separation(p));
    let ls = typical_step_by(p, &mut score);
    let ds = typical_separation_by(p, &mut score);
    let bound = |a: &S::State, b: &S::State| sys.time_lower_bound(a, b);
    let (lb, db) = (typical_step_by(p, bound), typical_separation_by(p, bound));
    println!(
        "| {name} | {l:.3} | {d:.3} | {:.3} | {ls:.3} | {ds:.3} | {:.3} | {lb:.3} | {db:.3} | {:.3} |",
        (4.0 * l).min(d / 4.0),
        (4.0 * ls).min(ds / 4.0),
        (4.0 * lb).min(db / 4.0)
    );
}

report_visitor!(Report, report);

fn main() {
    println!(
        "| scene, selector | metric L | metric D | δ_BN | score L | score D | δ_BN by score \
         | bound L | bound D | δ_BN by bound |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let scenes: [(&str, Option<f64>); 4] = [
        ("pendulum_obstacles", None),
        ("trailer_walls", None),
        ("dubins_forest", Some(0.5)),
        ("dubins_forest", Some(std::f64::consts::PI)),
    ];
    for (file, turn_rate) in scenes {
        let (name, scene) = common::shipped_scene(file, turn_rate);
        common::with_scorers(&name, &scene, &mut Report);
    }
}
