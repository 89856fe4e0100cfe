//! Post-training int8 quantisation of a [`FloatMlp`] into a weights file,
//! and the int8-vs-f32 agreement report.
//!
//! The scheme is TFLite-Micro's (see `l4kde_core::nn::kernel`):
//!
//! * **weights**: symmetric per output channel, `s_w = max|W_o·| / 127`,
//!   `q = round(W / s_w)` in `[-127, 127]`;
//! * **biases**: `i32` in units of `s_in · s_w`;
//! * **activations**: one affine int8 quantisation per tensor (the
//!   normalised input and each hidden layer's output), from the min/max over
//!   the calibration set of the *float* network's activations, the range
//!   widened to contain 0 so that real 0 is exact (after a ReLU the zero point
//!   is therefore −128);
//! * **requantisation**: per channel `M = s_in·s_w/s_out` as a Q31
//!   multiplier `M0 ∈ [2^30, 2^31)` and a right shift, `M = M0 · 2^(−31−shift)`;
//! * **the last layer** is not requantised: core dequantises its `i32`
//!   accumulator with `s_in·s_w` and applies the sigmoid in `f32`.
//!
//! The calibration set must hold at least [`MIN_CALIBRATION`] representative
//! feature vectors; its seed and size are recorded in the file.

use crate::mlp::FloatMlp;
use l4kde_core::nn::features::{FeatureKind, MAX_FEATURES};
use l4kde_core::nn::format::{
    trailer, CalibrationInfo, CostMap, LayerList, LayerRecord, Quant, Requant, Weights,
    WeightsRecord, MAGIC, MAX_BIAS, MAX_LAYERS, MAX_WIDTH, VERSION,
};
use l4kde_core::nn::{FeatureVec, Mlp};
use std::fmt;

/// Fewest calibration samples [`quantise`] accepts.
pub const MIN_CALIBRATION: usize = 500;

/// Why a float network could not be quantised.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum QuantiseError {
    /// Fewer calibration samples than [`MIN_CALIBRATION`].
    TooFewSamples {
        /// Samples given.
        got: usize,
    },
    /// The float network's `features` is not a known feature kind.
    UnknownFeatures(String),
    /// The float network's shapes are inconsistent or too large for core.
    Shape(String),
    /// A weight, bias, normalisation constant or calibration value is not finite.
    NotFinite(String),
    /// A constant does not fit its integer field.
    Range(String),
}

impl fmt::Display for QuantiseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QuantiseError::TooFewSamples { got } => write!(
                f,
                "calibration needs at least {MIN_CALIBRATION} samples, got {got}"
            ),
            QuantiseError::UnknownFeatures(s) => write!(f, "unknown feature kind `{s}`"),
            QuantiseError::Shape(s) => write!(f, "cannot quantise: {s}"),
            QuantiseError::NotFinite(s) => write!(f, "cannot quantise: {s} is not finite"),
            QuantiseError::Range(s) => write!(f, "cannot quantise: {s} is out of range"),
        }
    }
}

impl std::error::Error for QuantiseError {}

/// The affine int8 quantisation covering `[lo, hi]` (widened to contain 0).
pub fn choose_quant(lo: f32, hi: f32) -> Quant {
    let (lo, hi) = (lo.min(0.0), hi.max(0.0));
    let range = hi - lo;
    let scale = if range > 0.0 && range.is_finite() {
        range / 255.0
    } else {
        1.0 / 255.0
    };
    let zero_point = (-128.0 - lo / scale).round().clamp(-128.0, 127.0) as i32;
    Quant { scale, zero_point }
}

/// Splits a real multiplier `m ≥ 0` into a Q31 `M0` and a right shift with
/// `m = M0 · 2^(−31−shift)`. Multipliers below `2^−32` become `(0, 0)`;
/// `None` when `m ≥ 2^30` or not finite.
pub fn quantize_multiplier(m: f64) -> Option<(i32, i8)> {
    if !m.is_finite() || m < 0.0 {
        return None;
    }
    if m == 0.0 {
        return Some((0, 0));
    }
    // m = q · 2^e with q in [0.5, 1): exact, powers of two only.
    let (mut q, mut e) = (m, 0i32);
    while q >= 1.0 {
        q /= 2.0;
        e += 1;
    }
    while q < 0.5 {
        q *= 2.0;
        e -= 1;
    }
    let mut m0 = (q * (1u64 << 31) as f64).round() as i64;
    if m0 == 1 << 31 {
        m0 /= 2;
        e += 1;
    }
    let shift = -e;
    if shift > 31 {
        return Some((0, 0));
    }
    if shift < -30 {
        return None;
    }
    Some((m0 as i32, shift as i8))
}

fn le_f32(v: impl IntoIterator<Item = f32>) -> Vec<u8> {
    v.into_iter().flat_map(f32::to_le_bytes).collect()
}

fn le_i32(v: impl IntoIterator<Item = i32>) -> Vec<u8> {
    v.into_iter().flat_map(i32::to_le_bytes).collect()
}

fn check_shapes(float: &FloatMlp) -> Result<FeatureKind, QuantiseError> {
    let kind = FeatureKind::from_name(&float.features)
        .ok_or_else(|| QuantiseError::UnknownFeatures(float.features.clone()))?;
    let dim = float.input_dim();
    let shape = |s: String| Err(QuantiseError::Shape(s));
    if dim == 0 || dim > MAX_FEATURES || float.input_scale.len() != dim {
        return shape(format!(
            "{dim} input features with {} scales (1 to {MAX_FEATURES} supported)",
            float.input_scale.len()
        ));
    }
    if float.layers.is_empty() || float.layers.len() > MAX_LAYERS {
        return shape(format!(
            "{} layers (1 to {MAX_LAYERS} supported)",
            float.layers.len()
        ));
    }
    let mut prev = dim;
    for (k, l) in float.layers.iter().enumerate() {
        let last = k + 1 == float.layers.len();
        if l.inputs != prev
            || l.outputs == 0
            || l.outputs > MAX_WIDTH
            || l.weights.len() != l.inputs * l.outputs
            || l.bias.len() != l.outputs
        {
            return shape(format!(
                "layer {k}: {}×{} with {} weights and {} biases after {prev} outputs (widths up to {MAX_WIDTH})",
                l.outputs,
                l.inputs,
                l.weights.len(),
                l.bias.len()
            ));
        }
        if last && (l.outputs != 1 || l.relu) {
            return shape("the last layer must have one output and no ReLU".into());
        }
        if !l.weights.iter().chain(&l.bias).all(|v| v.is_finite()) {
            return Err(QuantiseError::NotFinite(format!("layer {k}'s parameters")));
        }
        prev = l.outputs;
    }
    let norm = float.input_offset.iter().chain(&float.input_scale);
    if !norm
        .chain([&float.cost_offset, &float.cost_scale])
        .all(|v| v.is_finite())
    {
        return Err(QuantiseError::NotFinite(
            "the input normalisation or cost map".into(),
        ));
    }
    Ok(kind)
}

/// Quantises `float` to int8 with activation ranges calibrated on
/// `calibration` (raw feature vectors, at least [`MIN_CALIBRATION`], drawn
/// with `seed`), and returns the weights file's bytes.
pub fn quantise<I: AsRef<[f32]>>(
    float: &FloatMlp,
    calibration: &[I],
    seed: u64,
) -> Result<Vec<u8>, QuantiseError> {
    let kind = check_shapes(float)?;
    if calibration.len() < MIN_CALIBRATION {
        return Err(QuantiseError::TooFewSamples {
            got: calibration.len(),
        });
    }
    let dim = float.input_dim();
    // Float activations of every tensor but the logit over the calibration
    // set: [tensor][sample][channel].
    let mut acts: Vec<Vec<Vec<f32>>> =
        vec![Vec::with_capacity(calibration.len()); float.layers.len()];
    for (i, x) in calibration.iter().enumerate() {
        let x = x.as_ref();
        if x.len() < dim || !x[..dim].iter().all(|v| v.is_finite()) {
            return Err(QuantiseError::NotFinite(format!("calibration sample {i}")));
        }
        for (t, a) in acts.iter_mut().zip(float.activations(&x[..dim])) {
            t.push(a);
        }
    }
    let range = |t: &Vec<Vec<f32>>| {
        t.iter()
            .flatten()
            .fold((0.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    };
    let quants: Vec<Quant> = acts
        .iter()
        .map(|t| {
            let (lo, hi) = range(t);
            choose_quant(lo, hi)
        })
        .collect();

    // Owned byte arrays, borrowed by the record below.
    struct Bytes {
        weights: Vec<u8>,
        wscale: Vec<u8>,
        bias: Vec<u8>,
        mult: Vec<u8>,
        shift: Vec<u8>,
    }
    let mut owned = Vec::new();
    for (k, l) in float.layers.iter().enumerate() {
        let s_in = quants[k].scale;
        let last = k + 1 == float.layers.len();
        let mut b = Bytes {
            weights: Vec::with_capacity(l.weights.len()),
            wscale: Vec::new(),
            bias: Vec::new(),
            mult: Vec::new(),
            shift: Vec::new(),
        };
        let (mut ws, mut bs, mut ms) = (Vec::new(), Vec::new(), Vec::new());
        for o in 0..l.outputs {
            let row = &l.weights[o * l.inputs..(o + 1) * l.inputs];
            let max = row.iter().fold(0.0f32, |m, w| m.max(w.abs()));
            let s_w = if max > 0.0 { max / 127.0 } else { 1.0 };
            b.weights.extend(
                row.iter()
                    .map(|w| (w / s_w).round().clamp(-127.0, 127.0) as i8 as u8),
            );
            let qb = (f64::from(l.bias[o]) / (f64::from(s_in) * f64::from(s_w))).round();
            if qb.abs() > f64::from(MAX_BIAS) {
                return Err(QuantiseError::Range(format!(
                    "layer {k} channel {o}'s bias"
                )));
            }
            ws.push(s_w);
            bs.push(qb as i32);
            if !last {
                let m = f64::from(s_in) * f64::from(s_w) / f64::from(quants[k + 1].scale);
                let (m0, sh) = quantize_multiplier(m).ok_or_else(|| {
                    QuantiseError::Range(format!("layer {k} channel {o}'s multiplier {m}"))
                })?;
                ms.push(m0);
                b.shift.push(sh as u8);
            }
        }
        b.wscale = le_f32(ws);
        b.bias = le_i32(bs);
        b.mult = le_i32(ms);
        owned.push(b);
    }
    let input_offset = le_f32(float.input_offset.iter().copied());
    let input_scale = le_f32(float.input_scale.iter().copied());
    let mut layers = LayerList::new();
    for (k, (l, b)) in float.layers.iter().zip(&owned).enumerate() {
        let requant = (k + 1 < float.layers.len()).then(|| Requant {
            multiplier: &b.mult,
            shift: &b.shift,
            output: quants[k + 1],
        });
        let rec = LayerRecord {
            inputs: l.inputs as u16,
            outputs: l.outputs as u16,
            relu: l.relu,
            weights: &b.weights,
            weight_scale: &b.wscale,
            bias: &b.bias,
            requant,
        };
        if layers.push(rec).is_err() {
            return Err(QuantiseError::Shape("too many layers".into()));
        }
    }
    let record = WeightsRecord {
        magic: MAGIC,
        version: VERSION,
        system: &float.system,
        features: kind,
        input_offset: &input_offset,
        input_scale: &input_scale,
        input_quant: quants[0],
        layers,
        cost: CostMap {
            offset: float.cost_offset,
            scale: float.cost_scale,
        },
        calibration: CalibrationInfo {
            seed,
            samples: calibration.len() as u32,
        },
    };
    let mut bytes = postcard::to_allocvec(&record)
        .map_err(|e| QuantiseError::Shape(format!("encoding failed: {e}")))?;
    let t = trailer(&bytes);
    bytes.extend_from_slice(&t);
    // Whatever core would refuse is a quantiser bug: check here.
    Weights::parse(&bytes, &float.system)
        .map_err(|e| QuantiseError::Range(format!("the produced file: {e}")))?;
    Ok(bytes)
}

/// Pads a feature slice to core's fixed-size vector.
pub fn feature_vec(x: &[f32]) -> FeatureVec {
    let mut v = [0.0; MAX_FEATURES];
    for (o, x) in v.iter_mut().zip(x) {
        *o = *x;
    }
    v
}

/// How closely the int8 network follows the float one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Inputs compared.
    pub samples: usize,
    /// Largest `|cost_int8 − cost_f32|`.
    pub max_abs_error: f32,
    /// Mean `|cost_int8 − cost_f32|`.
    pub mean_abs_error: f32,
    /// Spearman rank correlation of the two predictions.
    pub spearman: f64,
}

/// Compares the int8 network with its float original on `inputs` (held-out
/// raw feature vectors).
pub fn agreement<I: AsRef<[f32]>>(float: &FloatMlp, mlp: &Mlp<'_>, inputs: &[I]) -> Agreement {
    let mut f = Vec::with_capacity(inputs.len());
    let mut q = Vec::with_capacity(inputs.len());
    for x in inputs {
        let x = x.as_ref();
        f.push(f64::from(float.predict(x)));
        q.push(f64::from(mlp.predict(&feature_vec(x))));
    }
    let errs = f.iter().zip(&q).map(|(a, b)| (a - b).abs());
    let (max, sum) = errs.fold((0.0f64, 0.0f64), |(m, s), e| (m.max(e), s + e));
    Agreement {
        samples: inputs.len(),
        max_abs_error: max as f32,
        mean_abs_error: (sum / inputs.len().max(1) as f64) as f32,
        spearman: spearman(&f, &q),
    }
}

/// Ranks (1-based), ties sharing their mean rank.
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation (Pearson correlation of the tie-averaged
/// ranks); 0 when either side is constant or the lengths differ.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() || a.len() < 2 {
        return 0.0;
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa == 0.0 || sbb == 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mlp::DenseLayer;
    use l4kde_core::nn::WeightsError;
    use l4kde_core::rng::Rng;

    /// A random He-initialised network `dim → widths… → 1`.
    pub(crate) fn random_mlp(dim: usize, widths: &[usize], rng: &mut Rng) -> FloatMlp {
        let mut layers = Vec::new();
        let mut prev = dim;
        for (k, &w) in widths.iter().chain([&1]).enumerate() {
            let s = (2.0 / prev as f32).sqrt();
            layers.push(DenseLayer {
                inputs: prev,
                outputs: w,
                weights: (0..w * prev).map(|_| rng.range(-1.7, 1.7) * s).collect(),
                bias: (0..w).map(|_| rng.range(-0.1, 0.1)).collect(),
                relu: k < widths.len(),
            });
            prev = w;
        }
        FloatMlp {
            system: "dubins".into(),
            features: "canonical".into(),
            input_offset: vec![0.5; dim],
            input_scale: vec![0.8; dim],
            layers,
            cost_offset: 0.0,
            cost_scale: 20.0,
        }
    }

    fn inputs(n: usize, dim: usize, rng: &mut Rng) -> Vec<Vec<f32>> {
        (0..n)
            .map(|_| (0..dim).map(|_| rng.range(-3.0, 3.0)).collect())
            .collect()
    }

    #[test]
    fn multipliers_round_trip() {
        for &m in &[0.75f64, 0.1875, 3.0, 1e-3, 0.5, 0.999_999_999_9, 1.0] {
            let (m0, sh) = quantize_multiplier(m).unwrap();
            let back = f64::from(m0) * 2f64.powi(-31 - i32::from(sh));
            assert!((back - m).abs() <= m * 1e-9, "{m} → {m0}, {sh} → {back}");
            assert!(m0 >= 1 << 30);
        }
        assert_eq!(quantize_multiplier(0.75), Some((1_610_612_736, 0)));
        assert_eq!(quantize_multiplier(0.0), Some((0, 0)));
        assert_eq!(quantize_multiplier(1e-12), Some((0, 0)));
        assert_eq!(quantize_multiplier(f64::NAN), None);
        assert_eq!(quantize_multiplier(2f64.powi(31)), None);
        let q = choose_quant(0.0, 2.55);
        assert_eq!((q.scale, q.zero_point), (0.01, -128));
        // [-1, 1]: scale 2/255, zero point round(−128 + 127.5) = −1 (half away from zero).
        let q = choose_quant(-1.0, 1.0);
        assert_eq!(q.zero_point, -1);
        // A range that excludes 0 is widened to contain it.
        assert_eq!(choose_quant(1.0, 2.55).zero_point, -128);
    }

    #[test]
    fn spearman_of_monotone_and_reversed() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((spearman(&a, &[10.0, 20.0, 30.0, 40.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&a, &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(ranks(&[5.0, 1.0, 5.0]), vec![2.5, 1.0, 2.5]);
    }

    #[test]
    fn int8_follows_float_on_held_out_inputs() {
        let mut rng = Rng::seed(21);
        let float = random_mlp(5, &[32; 5], &mut rng);
        let cal = inputs(600, 5, &mut rng);
        let bytes = quantise(&float, &cal, 21).unwrap();
        let mlp = Mlp::parse(&bytes, "dubins").unwrap();
        assert_eq!(mlp.weights().record().calibration.samples, 600);
        let held = inputs(1000, 5, &mut rng);
        let a = agreement(&float, &mlp, &held);
        assert!(a.spearman >= 0.99, "{a:?}");
        assert!(a.max_abs_error < 0.05 * float.cost_scale, "{a:?}");
    }

    #[test]
    fn refuses_bad_networks() {
        let mut rng = Rng::seed(3);
        let float = random_mlp(5, &[8, 8], &mut rng);
        let cal = inputs(600, 5, &mut rng);
        assert_eq!(
            quantise(&float, &cal[..100], 1),
            Err(QuantiseError::TooFewSamples { got: 100 })
        );
        let mut bad = float.clone();
        bad.features = "polar".into();
        assert!(matches!(
            quantise(&bad, &cal, 1),
            Err(QuantiseError::UnknownFeatures(_))
        ));
        let mut bad = float.clone();
        bad.layers[1].weights[3] = f32::NAN;
        assert!(matches!(
            quantise(&bad, &cal, 1),
            Err(QuantiseError::NotFinite(_))
        ));
        let mut bad = float.clone();
        bad.layers[1].inputs = 7;
        assert!(matches!(
            quantise(&bad, &cal, 1),
            Err(QuantiseError::Shape(_))
        ));
        // The file names its system: parsing it for another system fails.
        let bytes = quantise(&float, &cal, 1).unwrap();
        assert_eq!(
            Mlp::parse(&bytes, "pendulum").unwrap_err(),
            WeightsError::WrongSystem
        );
    }
}
