//! Writes golden vectors for a network: recorded inputs with the exact
//! last-layer accumulator and cost bits core computes for them.
//!
//! The file format is documented in `l4kde_core::nn::golden`; the host test
//! `core/tests/golden.rs` and the QEMU firmware replay it with
//! `l4kde_core::nn::golden::verify`, so any change to the kernel's integer
//! arithmetic, the input quantisation or the `f32` tail on any target shows
//! up as a named mismatching case.

use l4kde_core::nn::format::trailer;
use l4kde_core::nn::golden::{case_len, encode_case, GoldenRecord, GOLDEN_MAGIC, GOLDEN_VERSION};
use l4kde_core::nn::{FeatureVec, Mlp};

/// Cases a committed golden file holds.
pub const CASES: usize = 64;

/// Inputs that exercise the clamps: all-zero, and every feature far beyond
/// the calibrated range in both directions (input saturation), plus NaN
/// (which core maps to the zero point).
pub fn edge_inputs(dim: usize) -> Vec<FeatureVec> {
    let fill = |v: f32| {
        let mut x = [0.0; l4kde_core::nn::features::MAX_FEATURES];
        x[..dim].fill(v);
        x
    };
    vec![fill(0.0), fill(1e6), fill(-1e6), fill(f32::NAN)]
}

/// The golden file's bytes for `mlp` on `inputs`.
pub fn golden_bytes(mlp: &Mlp<'_>, inputs: &[FeatureVec]) -> Vec<u8> {
    let dim = mlp.input_dim();
    let mut cases = vec![0u8; inputs.len() * case_len(dim)];
    for (x, c) in inputs.iter().zip(cases.chunks_exact_mut(case_len(dim))) {
        encode_case(mlp, x, c);
    }
    let record = GoldenRecord {
        magic: GOLDEN_MAGIC,
        version: GOLDEN_VERSION,
        system: mlp.system(),
        weights_checksum: mlp.checksum(),
        input_dim: dim as u8,
        cases: &cases,
    };
    let mut bytes = postcard::to_allocvec(&record).unwrap_or_default();
    let t = trailer(&bytes);
    bytes.extend_from_slice(&t);
    bytes
}

/// Writes the golden file for `mlp` on `inputs` to `path` (whole or not
/// at all, see [`crate::atomic`]).
pub fn write(path: &std::path::Path, mlp: &Mlp<'_>, inputs: &[FeatureVec]) -> std::io::Result<()> {
    crate::atomic::write(path, golden_bytes(mlp, inputs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantise::{feature_vec, quantise};
    use l4kde_core::nn::golden::{parse, verify, GoldenMismatch};
    use l4kde_core::rng::Rng;

    #[test]
    fn written_vectors_verify_and_pin_the_network() {
        let mut rng = Rng::seed(8);
        let float = crate::quantise::tests::random_mlp(5, &[16; 5], &mut rng);
        let cal: Vec<Vec<f32>> = (0..500)
            .map(|_| (0..5).map(|_| rng.range(-2.0, 2.0)).collect())
            .collect();
        let bytes = quantise(&float, &cal, 8).unwrap();
        let mlp = Mlp::parse(&bytes, "dubins").unwrap();
        let mut inputs: Vec<FeatureVec> = cal[..60].iter().map(|x| feature_vec(x)).collect();
        inputs.extend(edge_inputs(5));
        let g = golden_bytes(&mlp, &inputs);
        assert_eq!(verify(&mlp, &g), Ok(64));
        assert_eq!(parse(&g).unwrap().cases.len(), 64 * case_len(5));
        // Another network is refused by checksum.
        let other = quantise(
            &crate::quantise::tests::random_mlp(5, &[16; 5], &mut rng),
            &cal,
            9,
        )
        .unwrap();
        let other = Mlp::parse(&other, "dubins").unwrap();
        assert!(matches!(
            verify(&other, &g),
            Err(GoldenMismatch::WrongNetwork { .. })
        ));
    }
}
