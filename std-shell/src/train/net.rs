//! The network itself: dense layers, forward and backward passes with
//! ndarray matrix products, and the Adam optimiser.
//!
//! Shapes are row-major batches: a batch `X` is `n × inputs`, a layer's
//! weight matrix `W` is `inputs × outputs`, so a layer is `A = relu(X·W + b)`.
//! The last layer has one output, the *logit* `z`; the prediction is
//! `σ(z)`. With targets `t` in the sigmoid's range the loss of a batch of
//! `B` samples is `L = (1/B) Σ (σ(z) − t)²`, whose gradient w.r.t. the logit
//! is `2 (σ(z) − t) σ(z) (1 − σ(z)) / B`; back-propagation through a layer
//! is `∂W = Aᵀ·G`, `∂b = Σ_rows G`, `G_prev = (G·Wᵀ) ⊙ 1[A_prev > 0]`.
//!
//! Every product goes through [`general_mat_mul`] into buffers allocated
//! once per batch size ([`Workspace`]), so a training step allocates
//! nothing. A batch is split into a fixed number of *shards* whose gradients
//! are computed in parallel (`rayon::join`) and summed in a fixed order:
//! the result depends on the shard count, never on the thread count.
//!
//! # Quantisation-aware training
//!
//! A net whose [`Net::act_quant`] is not empty *fake-quantises* every hidden
//! layer's output in the forward pass: `y ↦ s·(clamp(round(y/s) + zp, lo,
//! 127) − zp)` with the int8 scale `s` and zero point `zp` the quantiser
//! ([`crate::quantise`]) would choose, `lo = zp` after a ReLU (the kernel's
//! fused clamp) and −128 otherwise. [`Net::fake_quantised`] rounds the
//! weights the way the quantiser does (symmetric per output channel,
//! `s_w = max|w|/127`). Gradients are straight-through: the backward pass
//! treats both roundings as the identity, so the gradient computed with
//! the rounded net is applied to the float weights.

use ndarray::linalg::general_mat_mul;
use ndarray::{s, Array1, Array2, ArrayView1, ArrayView2, Axis, Zip};

/// The logistic function.
#[inline]
pub fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + (-z).exp())
}

/// One fully connected layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Weights, `inputs × outputs`.
    pub w: Array2<f32>,
    /// Biases, `outputs`.
    pub b: Array1<f32>,
}

/// The affine int8 quantisation of one tensor, simulated in `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FakeQuant {
    /// Real value of one integer step (> 0).
    pub scale: f32,
    /// The integer that represents real 0, in [−128, 127].
    pub zero_point: i32,
}

impl FakeQuant {
    /// The quantisation covering `[lo, hi]` as the quantiser chooses it
    /// ([`crate::quantise::choose_quant`]).
    pub fn covering(lo: f32, hi: f32) -> FakeQuant {
        let q = crate::quantise::choose_quant(lo, hi);
        FakeQuant {
            scale: q.scale,
            zero_point: q.zero_point,
        }
    }

    /// `v` rounded to the nearest representable value and clamped to the
    /// int8 range, whose lower end is real 0 when `relu`.
    #[inline]
    pub fn apply(self, v: f32, relu: bool) -> f32 {
        let zp = self.zero_point as f32;
        let lo = if relu { zp } else { -128.0 };
        let q = ((v / self.scale).round() + zp).clamp(lo, 127.0);
        (q - zp) * self.scale
    }
}

/// A stack of dense layers, ReLU after all but the last.
#[derive(Clone, Debug, PartialEq)]
pub struct Net {
    /// First to last; the last has one output.
    pub layers: Vec<Dense>,
    /// Fake quantisation of each hidden layer's output (one per layer but
    /// the last), or empty for a plain float net (see the module docs).
    pub act_quant: Vec<FakeQuant>,
}

/// A standard normal sample by Box–Muller.
fn normal(rng: &mut impl rand::Rng) -> f32 {
    let u1: f64 = 1.0 - rng.gen::<f64>(); // (0, 1]
    let u2: f64 = rng.gen::<f64>();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

impl Net {
    /// `inputs → depth × hidden → 1`, He (Kaiming) normal initialisation
    /// `N(0, 2 / fan_in)`, zero biases.
    pub fn he(inputs: usize, hidden: usize, depth: usize, rng: &mut impl rand::Rng) -> Net {
        let mut dims = vec![inputs];
        dims.extend(std::iter::repeat_n(hidden, depth));
        dims.push(1);
        let layers = dims
            .windows(2)
            .map(|d| {
                let std = (2.0 / d[0] as f32).sqrt();
                Dense {
                    w: Array2::from_shape_simple_fn((d[0], d[1]), || std * normal(rng)),
                    b: Array1::zeros(d[1]),
                }
            })
            .collect();
        Net {
            layers,
            act_quant: Vec::new(),
        }
    }

    /// A copy whose weights are rounded as the int8 quantiser rounds them:
    /// per output channel (a column of `w`), `s_w = max|w| / 127` and
    /// `w ↦ s_w · clamp(round(w / s_w), −127, 127)`. Biases are kept (the
    /// quantiser stores them as `i32`, a negligible rounding).
    pub fn fake_quantised(&self, act_quant: Vec<FakeQuant>) -> Net {
        let mut out = self.clone();
        self.fake_quantise_into(&mut out, &act_quant);
        out
    }

    /// [`Net::fake_quantised`] into `out`, a net of the same shapes (a
    /// clone of this one), without allocating.
    pub fn fake_quantise_into(&self, out: &mut Net, act_quant: &[FakeQuant]) {
        out.act_quant.clear();
        out.act_quant.extend_from_slice(act_quant);
        for (l, o) in self.layers.iter().zip(&mut out.layers) {
            o.b.assign(&l.b);
            for (col, mut ocol) in l.w.columns().into_iter().zip(o.w.columns_mut()) {
                let max = col.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                let s = if max > 0.0 { max / 127.0 } else { 1.0 };
                Zip::from(&mut ocol)
                    .and(&col)
                    .for_each(|q, &v| *q = (v / s).round().clamp(-127.0, 127.0) * s);
            }
        }
    }

    /// The `(min, max)` of every hidden layer's output over the rows of `x`
    /// (a forward pass of this net, fake-quantised or not).
    pub fn activation_ranges(&self, x: ArrayView2<'_, f32>, ws: &mut Workspace) -> Vec<(f32, f32)> {
        let n = x.nrows();
        ws.ensure(self, n);
        self.forward(x, ws);
        let hidden = self.layers.len().saturating_sub(1);
        ws.acts[..hidden]
            .iter()
            .map(|a| {
                a.slice(s![..n, ..])
                    .iter()
                    .fold((0.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)))
            })
            .collect()
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.w.nrows())
    }

    /// Number of trainable parameters.
    pub fn parameters(&self) -> usize {
        self.layers.iter().map(|l| l.w.len() + l.b.len()).sum()
    }

    /// Logits of a batch (`n × inputs` → `n`), using `ws` as scratch.
    pub fn logits(&self, x: ArrayView2<'_, f32>, ws: &mut Workspace) -> Array1<f32> {
        let n = x.nrows();
        ws.ensure(self, n);
        self.forward(x, ws);
        ws.acts[self.layers.len() - 1].slice(s![..n, 0]).to_owned()
    }

    /// Forward pass into `ws.acts[..][..n]` (`ws` must hold `n` rows).
    fn forward(&self, x: ArrayView2<'_, f32>, ws: &mut Workspace) {
        let n = x.nrows();
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            let (before, after) = ws.acts.split_at_mut(l);
            let out = &mut after[0];
            let mut out = out.slice_mut(s![..n, ..]);
            let input = if l == 0 {
                x.view()
            } else {
                before[l - 1].slice(s![..n, ..])
            };
            general_mat_mul(1.0, &input, &layer.w, 0.0, &mut out);
            let relu = l != last;
            let k = layer.b.len();
            let bias = layer.b.as_slice().unwrap_or(&[]);
            let fq = self.act_quant.get(l).copied().filter(|_| relu);
            let act = |v: f32| {
                let v = if relu && v < 0.0 { 0.0 } else { v };
                match fq {
                    Some(q) => q.apply(v, relu),
                    None => v,
                }
            };
            match out.as_slice_mut() {
                // The row prefix of a row-major buffer is contiguous.
                Some(flat) if bias.len() == k => {
                    for row in flat.chunks_exact_mut(k) {
                        for (y, &b) in row.iter_mut().zip(bias) {
                            *y = act(*y + b);
                        }
                    }
                }
                _ => {
                    for mut row in out.rows_mut() {
                        Zip::from(&mut row)
                            .and(&layer.b)
                            .for_each(|y, &b| *y = act(*y + b));
                    }
                }
            }
        }
    }

    /// Accumulates into `grads` the gradient of `Σ (σ(z) − t)² / total` over
    /// this shard (`grads` is overwritten, not added to). Returns the shard's
    /// sum of squared errors.
    pub fn backward(
        &self,
        x: ArrayView2<'_, f32>,
        t: ArrayView1<'_, f32>,
        total: usize,
        ws: &mut Workspace,
        grads: &mut Grads,
    ) -> f64 {
        let n = x.nrows();
        ws.ensure(self, n);
        self.forward(x, ws);
        let last = self.layers.len() - 1;
        let inv = 1.0 / total as f32;
        let mut sse = 0.0f64;
        {
            let z = ws.acts[last].slice(s![..n, ..]);
            let mut g = ws.delta[last].slice_mut(s![..n, ..]);
            Zip::from(&mut g)
                .and(&z)
                .and(t.insert_axis(Axis(1)))
                .for_each(|g, &z, &t| {
                    let s = sigmoid(z);
                    let e = s - t;
                    sse += f64::from(e * e);
                    *g = 2.0 * e * s * (1.0 - s) * inv;
                });
        }
        for l in (0..=last).rev() {
            let (dl_before, dl_after) = ws.delta.split_at_mut(l);
            let g = dl_after[0].slice(s![..n, ..]);
            let input = if l == 0 {
                x.view()
            } else {
                ws.acts[l - 1].slice(s![..n, ..])
            };
            general_mat_mul(1.0, &input.t(), &g, 0.0, &mut grads.w[l]);
            column_sums(g, &mut grads.b[l]);
            if l > 0 {
                let mut gp = dl_before[l - 1].slice_mut(s![..n, ..]);
                general_mat_mul(1.0, &g, &self.layers[l].w.t(), 0.0, &mut gp);
                match (gp.as_slice_mut(), input.as_slice()) {
                    (Some(gs), Some(a)) => {
                        // A branch-free select, so the loop vectorises.
                        for (g, &a) in gs.iter_mut().zip(a) {
                            *g = if a > 0.0 { *g } else { 0.0 };
                        }
                    }
                    _ => Zip::from(&mut gp).and(&input).for_each(|g, &a| {
                        if a <= 0.0 {
                            *g = 0.0;
                        }
                    }),
                }
            }
        }
        sse
    }
}

/// `out[j] = Σ_i g[i, j]`, row by row over contiguous memory when possible.
fn column_sums(g: ArrayView2<'_, f32>, out: &mut Array1<f32>) {
    out.fill(0.0);
    let k = g.ncols();
    match (g.as_slice(), out.as_slice_mut()) {
        (Some(flat), Some(o)) if k > 0 => {
            for row in flat.chunks_exact(k) {
                for (o, &v) in o.iter_mut().zip(row) {
                    *o += v;
                }
            }
        }
        _ => out.assign(&g.sum_axis(Axis(0))),
    }
}

/// Scratch buffers of one shard: activations and deltas for `rows` samples.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    rows: usize,
    acts: Vec<Array2<f32>>,
    delta: Vec<Array2<f32>>,
}

impl Workspace {
    /// (Re)allocates when the net or the row count outgrows the buffers.
    fn ensure(&mut self, net: &Net, rows: usize) {
        let fits = self.rows >= rows
            && self.acts.len() == net.layers.len()
            && self
                .acts
                .iter()
                .zip(&net.layers)
                .all(|(a, l)| a.ncols() == l.w.ncols());
        if fits {
            return;
        }
        self.rows = rows;
        self.acts = net
            .layers
            .iter()
            .map(|l| Array2::zeros((rows, l.w.ncols())))
            .collect();
        self.delta = self.acts.clone();
    }
}

/// Gradients, shaped like the net's parameters.
#[derive(Clone, Debug)]
pub struct Grads {
    /// Weight gradients.
    pub w: Vec<Array2<f32>>,
    /// Bias gradients.
    pub b: Vec<Array1<f32>>,
}

impl Grads {
    /// Zero gradients for `net`.
    pub fn zeros(net: &Net) -> Grads {
        Grads {
            w: net
                .layers
                .iter()
                .map(|l| Array2::zeros(l.w.raw_dim()))
                .collect(),
            b: net
                .layers
                .iter()
                .map(|l| Array1::zeros(l.b.raw_dim()))
                .collect(),
        }
    }

    /// `self += other`.
    pub fn add(&mut self, other: &Grads) {
        for (a, b) in self.w.iter_mut().zip(&other.w) {
            *a += b;
        }
        for (a, b) in self.b.iter_mut().zip(&other.b) {
            *a += b;
        }
    }
}

/// Adam (Kingma & Ba) with bias correction.
#[derive(Clone, Debug)]
pub struct Adam {
    m: Grads,
    v: Grads,
    t: i32,
    /// First-moment decay (0.9).
    pub beta1: f32,
    /// Second-moment decay (0.999).
    pub beta2: f32,
    /// Denominator guard (1e-8).
    pub eps: f32,
}

impl Adam {
    /// A fresh optimiser state for `net`.
    pub fn new(net: &Net) -> Adam {
        Adam {
            m: Grads::zeros(net),
            v: Grads::zeros(net),
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// One update of `net` with gradients `g` and step size `lr`.
    pub fn step(&mut self, net: &mut Net, g: &Grads, lr: f32) {
        self.t += 1;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let a = lr * c2.sqrt() / c1;
        let upd = |p: &mut f32, m: &mut f32, v: &mut f32, g: f32| {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= a * *m / (v.sqrt() + eps);
        };
        for (l, layer) in net.layers.iter_mut().enumerate() {
            Zip::from(&mut layer.w)
                .and(&mut self.m.w[l])
                .and(&mut self.v.w[l])
                .and(&g.w[l])
                .for_each(|p, m, v, &g| upd(p, m, v, g));
            Zip::from(&mut layer.b)
                .and(&mut self.m.b[l])
                .and(&mut self.v.b[l])
                .and(&g.b[l])
                .for_each(|p, m, v, &g| upd(p, m, v, g));
        }
    }
}

/// One shard's buffers.
#[derive(Clone, Debug)]
pub struct Shard {
    ws: Workspace,
    grads: Grads,
}

/// A data-parallel trainer step: the batch split into `shards.len()` fixed
/// parts, gradients computed in parallel and summed in order.
#[derive(Clone, Debug)]
pub struct Stepper {
    shards: Vec<Shard>,
    total: Grads,
}

impl Stepper {
    /// Buffers for `shards` (≥ 1) parts.
    pub fn new(net: &Net, shards: usize) -> Stepper {
        let shard = Shard {
            ws: Workspace::default(),
            grads: Grads::zeros(net),
        };
        Stepper {
            shards: vec![shard; shards.max(1)],
            total: Grads::zeros(net),
        }
    }

    /// Gradient of the batch `(x, t)`; returns its sum of squared errors.
    pub fn gradient(&mut self, net: &Net, x: ArrayView2<'_, f32>, t: ArrayView1<'_, f32>) -> f64 {
        let n = x.nrows();
        let k = self.shards.len();
        let per = n.div_ceil(k);
        let sse = run_shards(net, x, t, n, per, &mut self.shards);
        // Sum in shard order: deterministic whatever the thread count.
        let (first, rest) = self.shards.split_at(1);
        self.total.clone_from(&first[0].grads);
        for s in rest {
            self.total.add(&s.grads);
        }
        sse
    }

    /// The last computed gradient.
    pub fn grads(&self) -> &Grads {
        &self.total
    }
}

/// Computes each shard's gradient, recursively halving the shard list over
/// `rayon::join`. Empty shards get zero gradients.
fn run_shards(
    net: &Net,
    x: ArrayView2<'_, f32>,
    t: ArrayView1<'_, f32>,
    total: usize,
    per: usize,
    shards: &mut [Shard],
) -> f64 {
    match shards.len() {
        0 => 0.0,
        1 => {
            let s = &mut shards[0];
            let n = x.nrows().min(per);
            if n == 0 {
                for g in &mut s.grads.w {
                    g.fill(0.0);
                }
                for g in &mut s.grads.b {
                    g.fill(0.0);
                }
                return 0.0;
            }
            net.backward(
                x.slice(s![..n, ..]),
                t.slice(s![..n]),
                total,
                &mut s.ws,
                &mut s.grads,
            )
        }
        k => {
            let half = k / 2;
            let split = (half * per).min(x.nrows());
            let (xa, xb) = x.split_at(Axis(0), split);
            let (ta, tb) = t.split_at(Axis(0), split);
            let (sa, sb) = shards.split_at_mut(half);
            let (a, b) = rayon::join(
                || run_shards(net, xa, ta, total, per, sa),
                || run_shards(net, xb, tb, total, per, sb),
            );
            a + b
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn backward_matches_finite_differences() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let net = Net::he(3, 4, 2, &mut rng);
        let x = Array2::from_shape_fn((5, 3), |(i, j)| (i as f32 * 0.3 - j as f32 * 0.7).sin());
        let t = Array1::from_shape_fn(5, |i| 0.1 + 0.15 * i as f32);
        let loss = |net: &Net| {
            let mut ws = Workspace::default();
            let z = net.logits(x.view(), &mut ws);
            z.iter()
                .zip(&t)
                .map(|(&z, &t)| f64::from((sigmoid(z) - t).powi(2)))
                .sum::<f64>()
                / 5.0
        };
        let mut ws = Workspace::default();
        let mut g = Grads::zeros(&net);
        net.backward(x.view(), t.view(), 5, &mut ws, &mut g);
        for l in 0..net.layers.len() {
            for ((i, j), &an) in g.w[l].indexed_iter() {
                let h = 1e-2f32;
                let mut p = net.clone();
                p.layers[l].w[(i, j)] += h;
                let mut m = net.clone();
                m.layers[l].w[(i, j)] -= h;
                let num = (loss(&p) - loss(&m)) / f64::from(2.0 * h);
                assert!(
                    (num - f64::from(an)).abs() < 2e-3 + 0.05 * num.abs(),
                    "layer {l} w[{i},{j}]: numeric {num} analytic {an}"
                );
            }
        }
    }

    #[test]
    fn fake_quantisation_rounds_as_the_int8_kernel_does() {
        let q = FakeQuant::covering(-1.0, 1.55);
        assert_eq!((q.scale, q.zero_point), (2.55 / 255.0, -28));
        // Real 0 is exact; a ReLU's output never goes below it.
        assert_eq!(q.apply(0.0, false), 0.0);
        assert_eq!(q.apply(-0.5, true), 0.0);
        assert!((q.apply(-0.5, false) + 0.5).abs() <= q.scale / 2.0);
        // Clamped to the int8 range at both ends.
        assert!((q.apply(9.0, false) - 155.0 * q.scale).abs() < 1e-6);
        assert!((q.apply(-9.0, false) + 100.0 * q.scale).abs() < 1e-6);
        // Every output is an integer number of steps.
        for k in -200..200 {
            let v = q.apply(k as f32 * 0.0137, false) / q.scale;
            assert!((v - v.round()).abs() < 1e-3, "{v}");
        }
    }

    #[test]
    fn fake_quantised_weights_are_per_channel_int8() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let net = Net::he(3, 6, 2, &mut rng);
        let q = net.fake_quantised(Vec::new());
        assert_ne!(q, net);
        for (l, ql) in net.layers.iter().zip(&q.layers) {
            assert_eq!(l.b, ql.b);
            for (col, qcol) in l.w.columns().into_iter().zip(ql.w.columns()) {
                let max = col.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                let s = max / 127.0;
                for (&w, &qw) in col.iter().zip(qcol) {
                    assert!((w - qw).abs() <= s / 2.0 + 1e-7, "{w} vs {qw}");
                    let k = qw / s;
                    assert!((k - k.round()).abs() < 1e-3 && k.abs() <= 127.001);
                }
            }
        }
        // Quantising twice changes nothing more.
        let qq = q.fake_quantised(Vec::new());
        for (a, b) in q.layers.iter().zip(&qq.layers) {
            for (x, y) in a.w.iter().zip(&b.w) {
                assert!((x - y).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn fake_quantised_activations_change_the_forward_pass_only_by_rounding() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(6);
        let net = Net::he(2, 8, 2, &mut rng);
        let x = Array2::from_shape_fn((50, 2), |(i, j)| ((i * 3 + j) as f32 * 0.21).sin());
        let mut ws = Workspace::default();
        let ranges: Vec<FakeQuant> = net
            .activation_ranges(x.view(), &mut ws)
            .into_iter()
            .map(|(lo, hi)| FakeQuant::covering(lo, hi))
            .collect();
        assert_eq!(ranges.len(), 2);
        let q = net.fake_quantised(ranges);
        let a = net.logits(x.view(), &mut ws);
        let b = q.logits(x.view(), &mut ws);
        let worst = a
            .iter()
            .zip(&b)
            .fold(0.0f32, |m, (u, v)| m.max((u - v).abs()));
        assert!(worst > 0.0 && worst < 0.1, "{worst}");
    }

    #[test]
    fn sharded_gradients_equal_the_whole_batch() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(4);
        let net = Net::he(2, 8, 3, &mut rng);
        let x = Array2::from_shape_fn((37, 2), |(i, j)| ((i * 7 + j) as f32 * 0.37).cos());
        let t = Array1::from_shape_fn(37, |i| (i as f32 * 0.05).min(0.9));
        let mut one = Stepper::new(&net, 1);
        let mut three = Stepper::new(&net, 3);
        let a = one.gradient(&net, x.view(), t.view());
        let b = three.gradient(&net, x.view(), t.view());
        assert!((a - b).abs() < 1e-9);
        for (ga, gb) in one.grads().w.iter().zip(&three.grads().w) {
            for (u, v) in ga.iter().zip(gb) {
                assert!((u - v).abs() < 1e-5, "{u} vs {v}");
            }
        }
    }
}
