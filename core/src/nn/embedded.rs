//! The networks compiled into the crate (cargo feature `embedded-weights`,
//! on by default).
//!
//! The committed files in `weights/` are included with `include_bytes!`, so
//! a CLI or a firmware plans with the learned selector without any file at
//! run time; on a microcontroller the bytes stay in flash and
//! [`super::Mlp`] reads them in place.
//!
//! Every embedded file is checked **at compile time** (magic, version and
//! checksum, via the `const fn` [`check_envelope`]): a corrupt or truncated
//! committed file fails the build with a message naming it. The full
//! validation ([`Weights::parse`](super::format::Weights::parse)) runs in
//! [`dubins`], [`trailer`], [`pendulum`] and in this module's tests, so a file that is intact but
//! inconsistent fails the first test.
//!
//! The tools that *produce* these files (`l4kde::quantise`,
//! `l4kde::golden`) must not need them: build them with
//! `--no-default-features` when regenerating (see `weights/README.md`).

use super::format::{check_envelope, Envelope, WeightsError, MAGIC, VERSION};
use super::golden::{GOLDEN_MAGIC, GOLDEN_VERSION};
use super::mlp::Mlp;
use crate::system::dubins::DubinsCar;
use crate::system::pendulum::DoublePendulum;
use crate::system::trailer::Trailer;
use crate::system::System;

/// Fails compilation with a message naming the file unless its envelope is intact.
macro_rules! check_embedded {
    ($bytes:expr, $magic:expr, $version:expr, $file:literal) => {
        const _: () = match check_envelope($bytes, &$magic, $version) {
            Envelope::Intact => (),
            Envelope::Truncated => panic!(concat!(
                $file,
                " is truncated; regenerate it (see weights/README.md)"
            )),
            Envelope::BadMagic => panic!(concat!(
                $file,
                " has the wrong magic bytes; it is not the file core expects"
            )),
            Envelope::BadVersion => panic!(concat!(
                $file,
                " has a format version this build does not read; regenerate it (see weights/README.md)"
            )),
            Envelope::BadChecksum => panic!(concat!(
                $file,
                " is corrupt (checksum mismatch); regenerate it (see weights/README.md)"
            )),
        };
    };
}

const DUBINS_RAW: &[u8] = include_bytes!("../../../weights/dubins.l4w");
check_embedded!(DUBINS_RAW, MAGIC, VERSION, "weights/dubins.l4w");

const DUBINS_GOLDEN_RAW: &[u8] = include_bytes!("../../../weights/dubins.golden");
check_embedded!(
    DUBINS_GOLDEN_RAW,
    GOLDEN_MAGIC,
    GOLDEN_VERSION,
    "weights/dubins.golden"
);

/// The committed Dubins-car weights file (`weights/dubins.l4w`).
pub static DUBINS_WEIGHTS: &[u8] = DUBINS_RAW;

/// The golden vectors of [`DUBINS_WEIGHTS`] (`weights/dubins.golden`), for
/// [`golden::verify`](super::golden::verify).
pub static DUBINS_GOLDEN: &[u8] = DUBINS_GOLDEN_RAW;

/// The committed Dubins-car network, validated.
pub fn dubins() -> Result<Mlp<'static>, WeightsError> {
    Mlp::parse(DUBINS_WEIGHTS, DubinsCar::NAME)
}

const TRAILER_RAW: &[u8] = include_bytes!("../../../weights/trailer.l4w");
check_embedded!(TRAILER_RAW, MAGIC, VERSION, "weights/trailer.l4w");

const TRAILER_GOLDEN_RAW: &[u8] = include_bytes!("../../../weights/trailer.golden");
check_embedded!(
    TRAILER_GOLDEN_RAW,
    GOLDEN_MAGIC,
    GOLDEN_VERSION,
    "weights/trailer.golden"
);

/// The committed tractor–trailer weights file (`weights/trailer.l4w`).
pub static TRAILER_WEIGHTS: &[u8] = TRAILER_RAW;

/// The golden vectors of [`TRAILER_WEIGHTS`] (`weights/trailer.golden`), for
/// [`golden::verify`](super::golden::verify).
pub static TRAILER_GOLDEN: &[u8] = TRAILER_GOLDEN_RAW;

/// The committed tractor–trailer network, validated. It was trained over
/// turn rates Ω ∈ [0.5, π] on lattice-search labels (the durations of
/// feasible obstacle-free motions found by a uniform-cost search over
/// extreme controls): upper bounds on the optimal cost, 1.03× the exact
/// cost on average where that is known (see `weights/README.md`).
pub fn trailer() -> Result<Mlp<'static>, WeightsError> {
    Mlp::parse(TRAILER_WEIGHTS, Trailer::NAME)
}

/// The excess weight to score [`trailer`]'s predictions with
/// ([`LearnedScorer::set_excess_weight`](crate::select::learned::LearnedScorer::set_excess_weight)):
/// the tractor's bound plus a tenth of what the network predicts above it.
///
/// Chosen by planning on `trailer_walls`, seeds 101–300 (Table 2 reports
/// seeds 1–100), among 1, 0.3, 0.2, 0.1 and 0.05: with 0.1 the median
/// time to a first solution against the Euclidean selector's went from
/// 0.69× to 0.92× (RRT), 1.50× to 1.83× (AO-RRT), 1.48× to 1.88×
/// (Anytime-RRT), 1.26× to 1.30× (SST\*), and from 1.46× to 1.41× (SST),
/// with 30.0 → 5.7 nodes scored per RRT query (`weights/README.md`).
pub const TRAILER_EXCESS_WEIGHT: f32 = 0.1;

const PENDULUM_RAW: &[u8] = include_bytes!("../../../weights/pendulum.l4w");
check_embedded!(PENDULUM_RAW, MAGIC, VERSION, "weights/pendulum.l4w");

const PENDULUM_GOLDEN_RAW: &[u8] = include_bytes!("../../../weights/pendulum.golden");
check_embedded!(
    PENDULUM_GOLDEN_RAW,
    GOLDEN_MAGIC,
    GOLDEN_VERSION,
    "weights/pendulum.golden"
);

/// The committed double-pendulum weights file (`weights/pendulum.l4w`).
///
/// It was trained for one parameter set, that of
/// `std-shell/scenes/pendulum_obstacles.toml` (the paper's decoupled model,
/// torque bounds 10 and 5 N·m, `velocity_max = 8` rad/s, unit links and
/// masses), on lattice-search labels (upper bounds on the minimum time; see
/// `weights/README.md`). `weights/pendulum_torques.l4w`, conditioned on
/// the two torque bounds, is committed beside it and is not compiled in.
pub static PENDULUM_WEIGHTS: &[u8] = PENDULUM_RAW;

/// The golden vectors of [`PENDULUM_WEIGHTS`] (`weights/pendulum.golden`),
/// for [`golden::verify`](super::golden::verify).
pub static PENDULUM_GOLDEN: &[u8] = PENDULUM_GOLDEN_RAW;

/// The committed double-pendulum network, validated.
pub fn pendulum() -> Result<Mlp<'static>, WeightsError> {
    Mlp::parse(PENDULUM_WEIGHTS, DoublePendulum::NAME)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::features::Featurize;

    #[test]
    fn every_embedded_network_parses_and_fits_its_system() {
        let mlp = dubins().unwrap_or_else(|e| panic!("weights/dubins.l4w: {e}"));
        assert_eq!(mlp.system(), "dubins");
        assert_eq!(mlp.input_dim(), DubinsCar::feature_dim(mlp.features()));
        let n = crate::nn::golden::verify(&mlp, DUBINS_GOLDEN)
            .unwrap_or_else(|e| panic!("weights/dubins.golden: {e}"));
        assert!(n >= 64, "only {n} golden cases");

        let mlp = trailer().unwrap_or_else(|e| panic!("weights/trailer.l4w: {e}"));
        assert_eq!(mlp.system(), "trailer");
        assert_eq!(mlp.input_dim(), Trailer::feature_dim(mlp.features()));
        let n = crate::nn::golden::verify(&mlp, TRAILER_GOLDEN)
            .unwrap_or_else(|e| panic!("weights/trailer.golden: {e}"));
        assert!(n >= 64, "only {n} golden cases");
    }

    #[test]
    fn the_pendulum_network_parses_and_fits_its_system() {
        let mlp = pendulum().unwrap_or_else(|e| panic!("weights/pendulum.l4w: {e}"));
        assert_eq!(mlp.system(), "pendulum");
        assert_eq!(mlp.input_dim(), DoublePendulum::feature_dim(mlp.features()));
        let n = crate::nn::golden::verify(&mlp, PENDULUM_GOLDEN)
            .unwrap_or_else(|e| panic!("weights/pendulum.golden: {e}"));
        assert!(n >= 64, "only {n} golden cases");
    }
}
