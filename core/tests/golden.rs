//! Every committed network reproduces its golden vectors bit for bit, and
//! behaves like a cost on a few transitions whose answer is known.
#![cfg(feature = "embedded-weights")]

use l4kde_core::nn::features::{Featurize, MAX_FEATURES};
use l4kde_core::nn::golden::{cases, parse, verify};
use l4kde_core::nn::{embedded, Mlp};
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::pendulum::DoublePendulum;
use l4kde_core::system::trailer::Trailer;
use l4kde_core::system::System;

fn dubins() -> Mlp<'static> {
    embedded::dubins().unwrap_or_else(|e| panic!("weights/dubins.l4w: {e}"))
}

fn trailer() -> Mlp<'static> {
    embedded::trailer().unwrap_or_else(|e| panic!("weights/trailer.l4w: {e}"))
}

/// `mlp` reproduces every vector of `golden` (named `file`) bit for bit,
/// one at a time and batched.
fn reproduces_golden(mlp: &Mlp<'_>, golden: &[u8], file: &str) {
    let n = verify(mlp, golden).unwrap_or_else(|e| panic!("{file}: {e}"));
    assert!(n >= 64, "{file}: only {n} cases");
    // The batched path gives the same bits as the recorded single-sample ones.
    let r = parse(golden).unwrap();
    let cs: Vec<_> = cases(&r).collect();
    let xs: Vec<_> = cs.iter().map(|c| c.features).collect();
    let mut out = vec![0.0f32; xs.len()];
    mlp.predict_batch(&xs, &mut out);
    for (i, (c, o)) in cs.iter().zip(&out).enumerate() {
        assert_eq!(o.to_bits(), c.cost_bits, "{file}: case {i}");
    }
}

#[test]
fn dubins_golden_vectors_are_reproduced_bit_for_bit() {
    reproduces_golden(&dubins(), embedded::DUBINS_GOLDEN, "weights/dubins.golden");
}

#[test]
fn trailer_golden_vectors_are_reproduced_bit_for_bit() {
    let mlp = trailer();
    assert_eq!(mlp.system(), Trailer::NAME);
    assert_eq!(mlp.input_dim(), Trailer::feature_dim(mlp.features()));
    reproduces_golden(&mlp, embedded::TRAILER_GOLDEN, "weights/trailer.golden");
}

#[test]
fn dubins_network_predicts_plausible_costs() {
    let mlp = dubins();
    let car = DubinsCar::default();
    let cost = |a: [f32; 3], b: [f32; 3]| {
        let mut x = [0.0; MAX_FEATURES];
        car.features(mlp.features(), &a, &b, &mut x);
        mlp.predict(&x)
    };
    // Straight ahead by 3 m takes 3 s; the network is within half a second.
    let ahead = cost([0.0, 0.0, 0.0], [3.0, 0.0, 0.0]);
    assert!((ahead - 3.0).abs() < 0.5, "{ahead}");
    // The same point behind the car, facing the same way, costs far more.
    let behind = cost([0.0, 0.0, 0.0], [-3.0, 0.0, 0.0]);
    assert!(behind > ahead + 2.0, "{behind} vs {ahead}");
    assert_eq!(mlp.input_dim(), DubinsCar::feature_dim(mlp.features()));
}

#[test]
fn trailer_network_predicts_plausible_costs() {
    let mlp = trailer();
    let rig = Trailer::default();
    let cost = |a: [f32; 4], b: [f32; 4]| {
        let mut x = [0.0; MAX_FEATURES];
        rig.features(mlp.features(), &a, &b, &mut x);
        mlp.predict(&x)
    };
    // Straight ahead by 3 m, hitch straight: 3 s at 1 m/s. The labels are
    // cost-to-come in planner trees (upper bounds), so only a loose band.
    let ahead = cost([0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]);
    assert!(ahead > 1.0 && ahead < 10.0, "{ahead}");
    // The same point behind the rig (forward only) costs far more.
    let behind = cost([0.0, 0.0, 0.0, 0.0], [-3.0, 0.0, 0.0, 0.0]);
    assert!(behind > ahead + 2.0, "{behind} vs {ahead}");
}

fn pendulum() -> Mlp<'static> {
    embedded::pendulum().unwrap_or_else(|e| panic!("weights/pendulum.l4w: {e}"))
}

#[test]
fn pendulum_golden_vectors_are_reproduced_bit_for_bit() {
    reproduces_golden(
        &pendulum(),
        embedded::PENDULUM_GOLDEN,
        "weights/pendulum.golden",
    );
}

/// The torque-conditioned pendulum network: committed beside the compiled-in
/// one and loaded with `--weights` (see `weights/README.md`).
const PENDULUM_TORQUES: &[u8] = include_bytes!("../../weights/pendulum_torques.l4w");
const PENDULUM_TORQUES_GOLDEN: &[u8] = include_bytes!("../../weights/pendulum_torques.golden");

fn pendulum_torques() -> Mlp<'static> {
    Mlp::parse(PENDULUM_TORQUES, DoublePendulum::NAME)
        .unwrap_or_else(|e| panic!("weights/pendulum_torques.l4w: {e}"))
}

#[test]
fn torque_conditioned_pendulum_network_reproduces_its_golden_vectors() {
    let mlp = pendulum_torques();
    assert_eq!(mlp.input_dim(), DoublePendulum::feature_dim(mlp.features()));
    reproduces_golden(
        &mlp,
        PENDULUM_TORQUES_GOLDEN,
        "weights/pendulum_torques.golden",
    );
}

#[test]
fn torque_conditioned_pendulum_network_prices_a_weaker_arm_higher() {
    use l4kde_core::system::pendulum::{PendulumModel, PendulumParams};
    let mlp = pendulum_torques();
    let cost = |torque1_max: f32, torque2_max: f32, a: [f32; 4], b: [f32; 4]| {
        let arm = DoublePendulum::new(PendulumParams {
            model: PendulumModel::Paper,
            torque1_max,
            torque2_max,
            ..PendulumParams::default()
        })
        .unwrap();
        let mut x = [0.0; MAX_FEATURES];
        arm.features(mlp.features(), &a, &b, &mut x);
        mlp.predict(&x)
    };
    // Swinging up from rest, and spinning both links up: the weakest arm of
    // the training grid takes longer than the strongest, and the scene's
    // arm lies between them.
    for b in [[1.5, 0.0, 1.0, 0.0], [0.3, 4.0, 0.3, 4.0]] {
        let rest = [0.0; 4];
        let (weak, scene, strong) = (
            cost(6.0, 3.0, rest, b),
            cost(10.0, 5.0, rest, b),
            cost(14.0, 7.0, rest, b),
        );
        assert!(
            weak > scene && scene > strong,
            "{b:?}: {weak} {scene} {strong}"
        );
    }
}

#[test]
fn pendulum_network_predicts_plausible_costs() {
    use l4kde_core::system::pendulum::{PendulumModel, PendulumParams};
    let mlp = pendulum();
    let arm = DoublePendulum::new(PendulumParams {
        model: PendulumModel::Paper,
        ..PendulumParams::default()
    })
    .unwrap();
    assert_eq!(mlp.input_dim(), DoublePendulum::feature_dim(mlp.features()));
    let cost = |a: [f32; 4], b: [f32; 4]| {
        let mut x = [0.0; MAX_FEATURES];
        arm.features(mlp.features(), &a, &b, &mut x);
        mlp.predict(&x)
    };
    // A small change of the rates is cheaper than swinging up from rest.
    let near = cost([0.0, 0.0, 0.0, 0.0], [0.05, 0.5, 0.05, 0.5]);
    let far = cost([0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 3.0, 0.0]);
    assert!(near.is_finite() && far.is_finite());
    assert!(near >= 0.0 && far > near, "{near} vs {far}");
}
