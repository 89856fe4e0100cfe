//! SST's selection radius: the metric rule for a metric selector, the same
//! rule on the time lower bound for a selector that scores seconds.

use l4kde_core::nn::embedded;
use l4kde_core::plan::common::{
    typical_separation, typical_separation_by, typical_step, typical_step_by,
};
use l4kde_core::plan::sst::{SstParams, SstStarParams};
use l4kde_core::prelude::*;
use l4kde_core::select::euclidean::{EuclideanScan, EuclideanScorer};
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::{NodeSelector, ScanSelector};
use l4kde_core::system::pendulum::{DoublePendulum, PendulumGoal};

#[test]
fn a_time_valued_selector_gets_its_selection_radius_in_seconds() {
    let arm = DoublePendulum::default();
    let world = World::new([-2.5, -2.5], [2.5, 2.5], &[]).unwrap();
    let problem = Problem::new(
        arm,
        world,
        [0.0; 4],
        PendulumGoal { tip_height: 1.5 },
        DoublePendulum::default_propagation(),
    )
    .unwrap();

    // The metric rule, as documented.
    let metric = SstParams::for_problem(&problem);
    let (l, d) = (typical_step(&problem), typical_separation(&problem));
    assert_eq!(metric.selection_radius, (4.0 * l).min(0.25 * d));
    assert_eq!(metric.witness_radius, 0.5 * metric.selection_radius);

    // The same rule on the time lower bound; the witnesses stay metric.
    let time = SstParams::for_time_scores(&problem);
    let bound = |a: &[f32; 4], b: &[f32; 4]| arm.time_lower_bound(a, b);
    let (lt, dt) = (
        typical_step_by(&problem, bound),
        typical_separation_by(&problem, bound),
    );
    assert!(lt > 0.0 && dt > 0.0);
    assert_eq!(time.selection_radius, (4.0 * lt).min(0.25 * dt));
    assert_eq!(time.witness_radius, metric.witness_radius);
    assert_eq!(time.goal_bias, metric.goal_bias);
    // On the pendulum the metric radius read as seconds is far larger.
    assert!(time.selection_radius < 0.5 * metric.selection_radius);

    // The selector decides which one a planner gets.
    let euclidean = EuclideanScan::new(EuclideanScorer);
    let network = embedded::pendulum().unwrap();
    let learned = ScanSelector::new(LearnedScorer::new::<DoublePendulum>(network).unwrap());
    assert!(!NodeSelector::<DoublePendulum>::scores_time(&euclidean));
    assert!(NodeSelector::<DoublePendulum>::scores_time(&learned));
    assert_eq!(SstParams::for_selector(&problem, &euclidean), metric);
    assert_eq!(SstParams::for_selector(&problem, &learned), time);
    assert_eq!(SstStarParams::for_selector(&problem, &learned).sst, time);
    assert_eq!(
        SstStarParams::for_selector(&problem, &euclidean),
        SstStarParams::for_problem(&problem)
    );
}
