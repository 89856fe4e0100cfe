//! Activation range equalisation: rescales the channels of a float network
//! so that one int8 quantisation per tensor fits every channel, without
//! changing the function the network computes.
//!
//! [`crate::quantise`] gives each activation tensor (the normalised input,
//! each hidden layer's output) *one* affine int8 quantisation, from the
//! tensor's range over the calibration set. A channel whose values span
//! a tenth of that range uses a tenth of the 256 codes, so its values are
//! rounded ten times more coarsely than they need be. ReLU is positively
//! homogeneous, `max(0, c·z) = c·max(0, z)` for `c > 0`, so multiplying
//! hidden channel `i`'s row of weights and its bias by `c_i` and dividing
//! column `i` of the next layer's weights by `c_i` computes the same
//! function (Nagel et al., "Data-free quantization through weight
//! equalization and bias correction", ICCV 2019, who equalise weight
//! ranges; here the *activation* ranges are equalised, since the weights
//! are already quantised per output channel). The input tensor is
//! equalised the same way through the input scales.
//!
//! With `r_i` the largest magnitude of channel `i` over the calibration set
//! and `R` the largest over the tensor, [`equalise`] takes
//! `c_i = (R / r_i)^α`, capped at [`MAX_GAIN`]: `α = 1` stretches every
//! channel to the full range, `α = 0` changes nothing. Stretching a
//! channel shrinks the next layer's weights on it, which per-channel
//! weight quantisation then rounds more coarsely, hence the exponent.

use crate::mlp::FloatMlp;

/// Largest factor a channel is scaled by.
pub const MAX_GAIN: f32 = 64.0;

/// The per-channel largest magnitude of every tensor of `float` (the
/// normalised input, then each hidden layer's output) over `calibration`
/// (raw feature vectors).
fn channel_ranges<I: AsRef<[f32]>>(float: &FloatMlp, calibration: &[I]) -> Vec<Vec<f32>> {
    let hidden = float.layers.len().saturating_sub(1);
    let mut ranges: Vec<Vec<f32>> = Vec::with_capacity(hidden + 1);
    ranges.push(vec![0.0; float.input_dim()]);
    for l in &float.layers[..hidden] {
        ranges.push(vec![0.0; l.outputs]);
    }
    for x in calibration {
        // The input and the hidden layers' outputs (not the logit).
        let acts = float.activations(x.as_ref());
        for (r, a) in ranges.iter_mut().zip(&acts) {
            for (r, v) in r.iter_mut().zip(a) {
                *r = r.max(v.abs());
            }
        }
    }
    ranges
}

/// The gains `(R / r_i)^α` of one tensor's ranges (1 for a channel that is
/// always 0, or when the tensor is).
fn gains(ranges: &[f32], alpha: f32) -> Vec<f32> {
    let big = ranges.iter().fold(0.0f32, |m, &r| m.max(r));
    ranges
        .iter()
        .map(|&r| {
            if r > 0.0 && big > 0.0 && r.is_finite() {
                (big / r).powf(alpha).clamp(1.0, MAX_GAIN)
            } else {
                1.0
            }
        })
        .collect()
}

/// `float` with its activation ranges equalised with exponent `alpha` on
/// `calibration` (see the module docs): the same function, up to float
/// rounding. Layers without a ReLU are left as they are (only a ReLU
/// commutes with the scaling), and so is the tensor they feed.
pub fn equalise<I: AsRef<[f32]>>(float: &FloatMlp, calibration: &[I], alpha: f32) -> FloatMlp {
    let mut out = float.clone();
    if alpha.is_nan() || alpha <= 0.0 || calibration.is_empty() {
        return out;
    }
    let ranges = channel_ranges(float, calibration);
    // The input: feature j is scaled by c_j through its input scale, and
    // the first layer's column j by 1 / c_j.
    let c = gains(&ranges[0], alpha);
    for (s, &g) in out.input_scale.iter_mut().zip(&c) {
        *s *= g;
    }
    if let Some(first) = out.layers.first_mut() {
        scale_columns(&mut first.weights, first.inputs, &c);
    }
    let hidden = out.layers.len().saturating_sub(1);
    for k in 0..hidden {
        if !out.layers[k].relu {
            continue;
        }
        let c = gains(&ranges[k + 1], alpha);
        let l = &mut out.layers[k];
        for (o, &g) in c.iter().enumerate().take(l.outputs) {
            for w in &mut l.weights[o * l.inputs..(o + 1) * l.inputs] {
                *w *= g;
            }
            l.bias[o] *= g;
        }
        let next = &mut out.layers[k + 1];
        scale_columns(&mut next.weights, next.inputs, &c);
    }
    out
}

/// Divides column `j` of the row-major `weights` (`inputs` wide) by `c[j]`.
fn scale_columns(weights: &mut [f32], inputs: usize, c: &[f32]) {
    for row in weights.chunks_mut(inputs.max(1)) {
        for (w, &g) in row.iter_mut().zip(c) {
            *w /= g;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mlp::DenseLayer;

    fn net() -> FloatMlp {
        // 2 inputs → 3 ReLU → 1, with channels of very different ranges.
        FloatMlp {
            system: "dubins".into(),
            features: "raw".into(),
            input_offset: vec![0.0, 1.0],
            input_scale: vec![1.0, 0.01],
            layers: vec![
                DenseLayer {
                    inputs: 2,
                    outputs: 3,
                    relu: true,
                    weights: vec![1.0, 0.5, 0.05, 0.1, -3.0, 2.0],
                    bias: vec![0.1, 0.001, 0.2],
                },
                DenseLayer {
                    inputs: 3,
                    outputs: 1,
                    relu: false,
                    weights: vec![0.7, -20.0, 0.3],
                    bias: vec![0.05],
                },
            ],
            cost_offset: 0.0,
            cost_scale: 10.0,
        }
    }

    fn samples() -> Vec<Vec<f32>> {
        (0..200)
            .map(|i| {
                let t = i as f32 / 199.0;
                vec![2.0 * t - 1.0, 50.0 * (13.0 * t).sin()]
            })
            .collect()
    }

    #[test]
    fn equalising_keeps_the_function_and_evens_the_ranges() {
        let (f, cal) = (net(), samples());
        let e = equalise(&f, &cal, 1.0);
        for x in &cal {
            let (a, b) = (f.logit(x), e.logit(x));
            assert!((a - b).abs() <= 1e-4 * (1.0 + a.abs()), "{a} vs {b}");
        }
        let spread = |r: &[f32]| {
            let lo = r
                .iter()
                .fold(f32::INFINITY, |m, &v| if v > 0.0 { m.min(v) } else { m });
            r.iter().fold(0.0f32, |m, &v| m.max(v)) / lo
        };
        let (before, after) = (channel_ranges(&f, &cal), channel_ranges(&e, &cal));
        assert!(spread(&before[1]) > 10.0, "{:?}", before[1]);
        assert!(spread(&after[1]) < 1.01, "{:?}", after[1]);
        assert!(spread(&after[0]) < 1.01, "{:?}", after[0]);
        // α = 0 changes nothing.
        assert_eq!(equalise(&f, &cal, 0.0), f);
    }
}
