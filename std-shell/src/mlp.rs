//! The trained network in floating point, as training produces it and
//! quantisation consumes it.
//!
//! The architecture is the paper's: `input → 5 × (fully connected + ReLU) →
//! fully connected → sigmoid`. Inputs are normalised per feature as
//! `z = (x − input_offset) · input_scale` before the first layer; the
//! sigmoid's output `s` maps back to a cost as
//! `cost = cost_offset + cost_scale · s`.

use serde::{Deserialize, Serialize};

/// One fully connected layer: `y = W x + b`, `W` row-major `[outputs][inputs]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DenseLayer {
    /// Number of inputs.
    pub inputs: usize,
    /// Number of outputs.
    pub outputs: usize,
    /// Weights, row-major, `outputs × inputs`.
    pub weights: Vec<f32>,
    /// Biases, `outputs`.
    pub bias: Vec<f32>,
    /// ReLU after this layer (all but the last).
    pub relu: bool,
}

impl DenseLayer {
    /// `W a + b`, then the ReLU if the layer has one.
    pub fn forward(&self, a: &[f32]) -> Vec<f32> {
        (0..self.outputs)
            .map(|o| {
                let row = &self.weights[o * self.inputs..(o + 1) * self.inputs];
                let y = self.bias[o] + row.iter().zip(a).map(|(w, x)| w * x).sum::<f32>();
                if self.relu {
                    y.max(0.0)
                } else {
                    y
                }
            })
            .collect()
    }
}

/// A float MLP with its input normalisation and output scaling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FloatMlp {
    /// The system the network was trained for (`"dubins"`, ...).
    pub system: String,
    /// The input feature kind (`"raw"` or `"canonical"`), as core names it.
    pub features: String,
    /// Per-feature offset subtracted before scaling.
    pub input_offset: Vec<f32>,
    /// Per-feature scale applied after the offset.
    pub input_scale: Vec<f32>,
    /// The layers, first to last; the last has one output and no ReLU.
    pub layers: Vec<DenseLayer>,
    /// Cost at sigmoid output 0.
    pub cost_offset: f32,
    /// Cost per unit of sigmoid output.
    pub cost_scale: f32,
}

impl FloatMlp {
    /// The network's input width.
    pub fn input_dim(&self) -> usize {
        self.input_offset.len()
    }

    /// The normalised input `z = (x − input_offset) · input_scale` of one
    /// raw feature vector (extra trailing values are ignored).
    pub fn normalise(&self, features: &[f32]) -> Vec<f32> {
        features
            .iter()
            .zip(&self.input_offset)
            .zip(&self.input_scale)
            .map(|((x, o), s)| (x - o) * s)
            .collect()
    }

    /// Every tensor of the forward pass of one raw feature vector: the
    /// normalised input, then each layer's output (after its ReLU); the
    /// last is the one-element logit. Quantisation calibrates its ranges
    /// on these, so they are exactly what [`FloatMlp::logit`] computes.
    pub fn activations(&self, features: &[f32]) -> Vec<Vec<f32>> {
        let mut out = Vec::with_capacity(self.layers.len() + 1);
        out.push(self.normalise(features));
        for l in &self.layers {
            let next = out.last().map(|a| l.forward(a)).unwrap_or_default();
            out.push(next);
        }
        out
    }

    /// The pre-sigmoid output for one raw feature vector.
    pub fn logit(&self, features: &[f32]) -> f32 {
        let a = self
            .layers
            .iter()
            .fold(self.normalise(features), |a, l| l.forward(&a));
        a.first().copied().unwrap_or(f32::NAN)
    }

    /// The predicted cost for one raw feature vector.
    pub fn predict(&self, features: &[f32]) -> f32 {
        let s = 1.0 / (1.0 + (-self.logit(features)).exp());
        self.cost_offset + self.cost_scale * s
    }
}
