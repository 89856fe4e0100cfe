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

use l4kde::scene::{Scene, SceneProblem};
use l4kde_core::nn::embedded;
use l4kde_core::plan::common::{
    typical_separation, typical_separation_by, typical_step, typical_step_by,
};
use l4kde_core::prelude::*;
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::pendulum::DoublePendulum;
use l4kde_core::system::trailer::Trailer;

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
        match scene.problem().expect("a shipped scene's problem") {
            SceneProblem::Dubins(p) => {
                report(
                    &format!("{name}, exact"),
                    &p,
                    &mut ExactDubinsScorer::default(),
                );
                let net = embedded::dubins().expect("the embedded car network");
                let mut learned = LearnedScorer::new::<DubinsCar>(net).expect("a car network");
                report(&format!("{name}, learned"), &p, &mut learned);
            }
            SceneProblem::Pendulum(p) => {
                let net = embedded::pendulum().expect("the embedded pendulum network");
                let mut learned =
                    LearnedScorer::new::<DoublePendulum>(net).expect("a pendulum network");
                report(&format!("{name}, learned"), &p, &mut learned);
            }
            SceneProblem::Trailer(p) => {
                let net = embedded::trailer().expect("the embedded trailer network");
                let mut learned = LearnedScorer::new::<Trailer>(net).expect("a trailer network");
                report(&format!("{name}, learned"), &p, &mut learned);
            }
            _ => {}
        }
    }
}
