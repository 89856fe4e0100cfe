//! The int8 network: validated weights plus the forward pass.
//!
//! ```text
//! features ─ quantize_input ─▶ int8 ─┬─ FC + requantize + ReLU clamp ─▶ int8 ─ … (hidden layers)
//!                                    └─ last FC: i32 accumulator ─ × s_x·s_w ─ sigmoid ─ cost map ─▶ cost
//! ```
//!
//! Activations live in fixed stack buffers of [`MAX_WIDTH`] `i16` (the int8
//! code minus the tensor's zero point, ready for the next layer's products):
//! a single [`Mlp::predict`] uses 2 × 256 bytes of stack, [`Mlp::predict_batch`]
//! four times that, because it runs four samples through each weight row
//! together (each weight is loaded and widened once for four samples). Nothing
//! allocates; the weights are read in place from the borrowed bytes (flash on
//! a microcontroller). Batched and single evaluation give identical bits.
//!
//! Building an [`Mlp`] prepares the hidden channels' requantisation
//! constants ([`Channel`], up to [`PREPARED_CHANNELS`] of them, 4 KiB inside
//! the `Mlp` on 64-bit hosts, none on the microcontrollers), so an evaluation reads them instead of decoding the bias,
//! multiplier and shift bytes and recombining them for every sample.
//!
//! On x86-64, building an `Mlp` also picks the fastest [`Kernel`] this CPU
//! runs and lays the weights out for it inside the `Mlp` (at most
//! [`PREPARED_WORDS`](super::simd::PREPARED_WORDS) words); see
//! [`simd`](super::simd). [`Mlp::kernel`] tells which one,
//! [`Mlp::with_kernel`] asks for another. Every kernel gives the same bits;
//! [`Mlp::accumulator`] (one sample, portable code) is the reference.

use super::features::{FeatureKind, MAX_FEATURES};
use super::format::{
    f32s, i32s, CostMap, LayerRecord, Requant, Weights, WeightsError, MAX_LAYERS, MAX_WIDTH,
};
use super::kernel::{
    dot, dot4, dot4_scalar, quantize_input, requant_act, sigmoid, Bounds, Channel,
};
#[cfg(target_arch = "x86_64")]
use super::simd::{plan::Prepared, x86};
use super::simd::{Kernel, KernelUnavailable};

/// One feature vector, padded to [`MAX_FEATURES`] (only the first
/// [`Mlp::input_dim`] entries are read).
pub type FeatureVec = [f32; MAX_FEATURES];

/// A validated int8 network, ready to evaluate.
#[derive(Clone, Debug)]
pub struct Mlp<'a> {
    weights: Weights<'a>,
    dim: usize,
    offset: [f32; MAX_FEATURES],
    factor: [f32; MAX_FEATURES],
    input_zp: i32,
    out_scale: f32,
    cost: CostMap,
    /// The hidden layers' requantisation constants, layer after layer, for
    /// as many channels as fit.
    prepared: [Channel; PREPARED_CHANNELS],
    /// Per layer, where its channels start in `prepared`, or `u16::MAX`
    /// when they did not fit (or it is the last layer).
    start: [u16; MAX_LAYERS],
    /// The kernel [`Mlp::predict_batch`] runs and its weight layout
    /// ([`Kernel::Sse2`] or [`Kernel::Scalar`] with no layout).
    #[cfg(target_arch = "x86_64")]
    simd: Prepared,
    /// The kernel [`Mlp::predict_batch`] runs on a Cortex-M4/M7:
    /// [`Kernel::Dsp`] unless [`Mlp::with_kernel`] asked for the scalar one.
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    kernel: Kernel,
    /// Bit `k`: hidden layer `k` takes the DSP forward pass's fused
    /// requantisation (`arm::fusable`).
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    fused: u8,
    /// The fused layers' prepared constants, layer after layer, for as
    /// many channels as fit ([`DSP_CHANNELS`]).
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    dsp: [super::simd::arm::Fused; DSP_CHANNELS],
    /// Per layer, where its channels start in `dsp`, or `u16::MAX`.
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    dsp_start: [u16; MAX_LAYERS],
    /// The first layer's rows padded to 8 weights, when it is that
    /// narrow (`arm::padded_fits`; the Dubins network's 5 inputs).
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    padded: Option<[u8; super::simd::arm::PADDED_BYTES]>,
    /// Whether groups of one or two samples take the short forward pass
    /// (every hidden layer fused, prepared and at most
    /// `arm::SHORT_WIDTH` wide; the Dubins network), instead of a group
    /// of four padded with copies.
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    short: bool,
}

/// How many hidden channels an [`Mlp`] on a Cortex-M4/M7 prepares the
/// fused requantisation constants of [`Kernel::Dsp`] for (16 bytes each,
/// 2.5 KiB: the paper's 160 hidden channels). A layer beyond the budget
/// runs the same forward pass with its constants decoded per row.
#[cfg(all(target_arch = "arm", l4kde_dsp))]
pub const DSP_CHANNELS: usize = 160;

/// How many hidden channels [`Mlp`] prepares requantisation constants for
/// when it is built (16 bytes each, so 4 KiB on 64-bit hosts): the paper's
/// 5 hidden layers of width 32 take 160. The channels of layers beyond this
/// budget are prepared per evaluation instead, with the same bits.
///
/// On 32-bit targets (the Cortex-M boards) the budget is 0: there an `Mlp`
/// is copied into several scorers and stack frames, and 4 KiB each would
/// not fit beside the tree in the LM3S6965's 64 KiB of RAM, so every
/// evaluation prepares its channels as it goes. The results are the same
/// bits either way. On a Cortex-M4/M7 the batched forward pass of
/// [`Kernel::Dsp`] reads its own table instead (`DSP_CHANNELS`, built for
/// that target only), so
/// only single evaluations ([`Mlp::predict`]) decode their constants.
#[cfg(target_pointer_width = "64")]
pub const PREPARED_CHANNELS: usize = 256;
/// See the 64-bit definition.
#[cfg(not(target_pointer_width = "64"))]
pub const PREPARED_CHANNELS: usize = 0;

type Act = [i16; MAX_WIDTH];

/// The activations of four samples, one row each, word-aligned: the
/// Cortex-M4/M7 kernel reads them two inputs at a time, two words at once
/// (`LDRD`, which needs the alignment).
#[repr(C, align(8))]
pub(crate) struct Acts4(pub(crate) [Act; 4]);

impl<'a> Mlp<'a> {
    /// Parses, validates and prepares a weights file for the system named `system`.
    pub fn parse(bytes: &'a [u8], system: &str) -> Result<Self, WeightsError> {
        Weights::parse(bytes, system).map(Self::new)
    }

    /// Prepares validated weights for evaluation.
    pub fn new(weights: Weights<'a>) -> Self {
        let r = weights.record();
        let dim = weights.input_dim();
        let mut offset = [0.0; MAX_FEATURES];
        let mut factor = [0.0; MAX_FEATURES];
        for ((o, f), (off, sc)) in offset
            .iter_mut()
            .zip(factor.iter_mut())
            .zip(f32s(r.input_offset).zip(f32s(r.input_scale)))
        {
            *o = off;
            *f = sc / r.input_quant.scale;
        }
        // The last layer's accumulator is in units of s_x·s_w.
        let mut s_x = r.input_quant.scale;
        let mut out_scale = 1.0;
        for l in &r.layers {
            match &l.requant {
                Some(q) => s_x = q.output.scale,
                None => out_scale = s_x * f32s(l.weight_scale).next().unwrap_or(1.0),
            }
        }
        let mut prepared = [Channel::default(); PREPARED_CHANNELS];
        let mut start = [u16::MAX; MAX_LAYERS];
        let mut used = 0;
        for (l, st) in r.layers.iter().zip(start.iter_mut()) {
            let Some(q) = &l.requant else { continue };
            let Some(slots) = prepared.get_mut(used..used + usize::from(l.outputs)) else {
                continue;
            };
            for (slot, ch) in slots.iter_mut().zip(channels(l, q)) {
                *slot = ch;
            }
            *st = used as u16;
            used += slots.len();
        }
        #[cfg(target_arch = "x86_64")]
        let simd = {
            let mut simd = Prepared::empty();
            for k in Kernel::PREFERENCE {
                if !k.is_supported() || k == Kernel::Sse2 || k == Kernel::Scalar {
                    continue;
                }
                if simd.prepare(&weights, k).is_ok() {
                    break;
                }
            }
            simd
        };
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        let (fused, dsp, dsp_start) = {
            use super::simd::arm::{fusable, Fused};
            let mut bits = 0u8;
            let mut dsp = [Fused::default(); DSP_CHANNELS];
            let mut st = [u16::MAX; MAX_LAYERS];
            let mut used = 0;
            for (k, l) in r.layers.iter().enumerate() {
                let Some(q) = l.requant.as_ref().filter(|q| fusable(q.shift)) else {
                    continue;
                };
                bits |= 1 << k;
                let Some(slots) = dsp.get_mut(used..used + usize::from(l.outputs)) else {
                    continue;
                };
                for (o, (slot, ((b, m0), &sh))) in slots
                    .iter_mut()
                    .zip(i32s(l.bias).zip(i32s(q.multiplier)).zip(q.shift))
                    .enumerate()
                {
                    *slot = Fused::new(o, b, m0, i32::from(sh as i8));
                }
                if let Some(s) = st.get_mut(k) {
                    *s = used as u16;
                }
                used += slots.len();
            }
            (bits, dsp, st)
        };
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        let padded = r.layers.first().and_then(|l| {
            let q = l.requant.as_ref()?;
            let bounds = Bounds::new(q.output.zero_point, l.relu);
            let fits = super::simd::arm::padded_fits(
                usize::from(l.inputs),
                usize::from(l.outputs),
                bounds,
            );
            (fits && fused & 1 != 0 && dsp_start[0] != u16::MAX)
                .then(|| super::simd::arm::pad_rows(l))
        });
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        let short = {
            use super::simd::arm::{short_fits, SHORT_WIDTH};
            let last = r.layers.len().saturating_sub(1);
            r.layers.iter().enumerate().all(|(k, l)| {
                let (ni, no) = (usize::from(l.inputs), usize::from(l.outputs));
                match &l.requant {
                    None => k == last && ni <= SHORT_WIDTH,
                    Some(q) => {
                        fused & (1 << k) != 0
                            && dsp_start.get(k).is_some_and(|&st| st != u16::MAX)
                            && short_fits(
                                k,
                                ni,
                                no,
                                Bounds::new(q.output.zero_point, l.relu),
                                padded.is_some(),
                            )
                    }
                }
            })
        };
        Mlp {
            #[cfg(target_arch = "x86_64")]
            simd,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            kernel: Kernel::Dsp,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            fused,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            dsp,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            dsp_start,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            padded,
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            short,
            prepared,
            start,
            dim,
            offset,
            factor,
            input_zp: r.input_quant.zero_point,
            out_scale,
            cost: r.cost,
            weights,
        }
    }

    /// The validated weights.
    pub fn weights(&self) -> &Weights<'a> {
        &self.weights
    }

    /// The system the network was trained for.
    pub fn system(&self) -> &'a str {
        self.weights.record().system
    }

    /// The input feature map.
    pub fn features(&self) -> FeatureKind {
        self.weights.record().features
    }

    /// Number of input features.
    pub fn input_dim(&self) -> usize {
        self.dim
    }

    /// The weights file's checksum.
    pub fn checksum(&self) -> u64 {
        self.weights.checksum()
    }

    /// The layers, first to last.
    pub fn layers(&self) -> &[LayerRecord<'a>] {
        &self.weights.record().layers
    }

    /// Multiply-adds of one evaluation: `Σ inputs · outputs` over the layers.
    pub fn multiply_adds(&self) -> usize {
        self.layers()
            .iter()
            .map(|l| usize::from(l.inputs) * usize::from(l.outputs))
            .sum()
    }

    /// The last layer's `i32` accumulator for one feature vector: the exact
    /// integer result that golden vectors pin.
    pub fn accumulator(&self, x: &FeatureVec) -> i32 {
        let (mut a, mut b) = ([0i16; MAX_WIDTH], [0i16; MAX_WIDTH]);
        self.quantize(x, &mut a);
        let (mut cur, mut next) = (&mut a, &mut b);
        for (k, l) in self.layers().iter().enumerate() {
            let ni = usize::from(l.inputs);
            let rows = l.weights.chunks_exact(ni.max(1));
            let input = cur.get(..ni).unwrap_or(&[]);
            let Some(q) = &l.requant else {
                // The last layer: one output channel.
                let bias = i32s(l.bias).next().unwrap_or(0);
                let row = l.weights.get(..ni).unwrap_or(&[]);
                return bias.wrapping_add(dot(row, input));
            };
            let bounds = Bounds::new(q.output.zero_point, l.relu);
            match self.prepared_layer(k, l) {
                Some(chs) => hidden(rows, chs.iter().copied(), input, next, bounds),
                None => hidden(rows, channels(l, q), input, next, bounds),
            }
            core::mem::swap(&mut cur, &mut next);
        }
        0
    }

    /// The last-layer accumulators of four feature vectors at once; equal to
    /// four calls of [`Mlp::accumulator`]. (The SSE2 kernel on x86-64, the
    /// scalar one elsewhere.)
    pub fn accumulator4(&self, x: [&FeatureVec; 4]) -> [i32; 4] {
        self.accumulator4_by(x, dot4)
    }

    /// [`Mlp::accumulator4`] with the dot products of `dot4`.
    #[inline(always)]
    fn accumulator4_by(
        &self,
        x: [&FeatureVec; 4],
        dot4: impl Fn(&[u8], [&[i16]; 4]) -> [i32; 4],
    ) -> [i32; 4] {
        let mut a = Acts4([[0i16; MAX_WIDTH]; 4]);
        let mut b = Acts4([[0i16; MAX_WIDTH]; 4]);
        for (xa, xi) in a.0.iter_mut().zip(x) {
            self.quantize(xi, xa);
        }
        let (mut cur, mut next) = (&mut a.0, &mut b.0);
        for (k, l) in self.layers().iter().enumerate() {
            let ni = usize::from(l.inputs);
            let rows = l.weights.chunks_exact(ni.max(1));
            let inputs = [
                cur[0].get(..ni).unwrap_or(&[]),
                cur[1].get(..ni).unwrap_or(&[]),
                cur[2].get(..ni).unwrap_or(&[]),
                cur[3].get(..ni).unwrap_or(&[]),
            ];
            let Some(q) = &l.requant else {
                let bias = i32s(l.bias).next().unwrap_or(0);
                let row = l.weights.get(..ni).unwrap_or(&[]);
                return dot4(row, inputs).map(|d| bias.wrapping_add(d));
            };
            let bounds = Bounds::new(q.output.zero_point, l.relu);
            match self.prepared_layer(k, l) {
                Some(chs) => hidden4(rows, chs.iter().copied(), inputs, next, bounds, &dot4),
                None => hidden4(rows, channels(l, q), inputs, next, bounds, &dot4),
            }
            core::mem::swap(&mut cur, &mut next);
        }
        [0; 4]
    }

    /// [`Mlp::accumulator4`] on [`Kernel::Dsp`]: whole layers through
    /// `arm::hidden4` and `arm::last4`, on activations stored in the
    /// swizzled order of `arm::pos`. The same bits.
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    #[inline(always)]
    fn accumulator4_dsp(&self, x: [&FeatureVec; 4]) -> [i32; 4] {
        use super::simd::arm;
        let mut a = Acts4([[0i16; MAX_WIDTH]; 4]);
        let mut b = Acts4([[0i16; MAX_WIDTH]; 4]);
        for (xa, xi) in a.0.iter_mut().zip(x) {
            self.quantize_swizzled(xi, xa);
        }
        let (mut cur, mut next) = (&mut a, &mut b);
        for (k, l) in self.layers().iter().enumerate() {
            let Some(q) = &l.requant else {
                return arm::last4(l, cur);
            };
            let bounds = Bounds::new(q.output.zero_point, l.relu);
            let table = self.dsp_start.get(k).and_then(|&st| {
                self.dsp
                    .get(usize::from(st)..usize::from(st) + usize::from(l.outputs))
            });
            match (table, &self.padded) {
                (Some(chs), Some(rows)) if k == 0 => arm::hidden4_padded(l, rows, chs, cur, next),
                (Some(chs), _) if arm::prepared_fits(usize::from(l.inputs), bounds) => {
                    arm::hidden4_prepared(l, chs, cur, next)
                }
                _ => arm::hidden4(l, q, bounds, self.fused & (1 << k) != 0, cur, next),
            }
            core::mem::swap(&mut cur, &mut next);
        }
        [0; 4]
    }

    /// The quantised inputs of `x` less the input zero point, each at its
    /// swizzled position (`arm::pos`) in `out`, as the DSP forward passes
    /// read them.
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    #[inline(always)]
    fn quantize_swizzled(&self, x: &FeatureVec, out: &mut [i16]) {
        let zp = self.input_zp;
        for (i, ((&v, &off), &k)) in x
            .iter()
            .zip(&self.offset)
            .zip(&self.factor)
            .take(self.dim)
            .enumerate()
        {
            if let Some(o) = out.get_mut(super::simd::arm::pos(i)) {
                *o = i16::from(quantize_input(v, off, k, zp)) - zp as i16;
            }
        }
    }

    /// The last-layer accumulators of one or two samples (`n`; the rest of
    /// the result is 0) through the short forward pass
    /// (`arm::hidden_short`, `arm::last_short`): the bits of
    /// [`Mlp::accumulator4_dsp`] without the padding samples, for a
    /// network whose layers all fit it (`short`).
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    fn accumulator_short_dsp(&self, x: [&FeatureVec; 2], n: usize) -> [i32; 2] {
        use super::simd::arm::{self, ActsShort, SHORT_WIDTH};
        let mut a = ActsShort([[0i16; SHORT_WIDTH]; 2]);
        let mut b = ActsShort([[0i16; SHORT_WIDTH]; 2]);
        for (xa, xi) in a.0.iter_mut().zip(x).take(n) {
            self.quantize_swizzled(xi, xa);
        }
        let (mut cur, mut next) = (&mut a, &mut b);
        for (k, l) in self.layers().iter().enumerate() {
            if l.requant.is_none() {
                return arm::last_short(l, n, cur);
            }
            let Some(chs) = self.dsp_start.get(k).and_then(|&st| {
                self.dsp
                    .get(usize::from(st)..usize::from(st) + usize::from(l.outputs))
            }) else {
                return [0; 2];
            };
            let padded = if k == 0 { self.padded.as_ref() } else { None };
            arm::hidden_short(l, padded, chs, n, cur, next);
            core::mem::swap(&mut cur, &mut next);
        }
        [0; 2]
    }

    /// The pre-sigmoid output for a last-layer accumulator.
    #[inline]
    pub fn logit(&self, acc: i32) -> f32 {
        acc as f32 * self.out_scale
    }

    /// The predicted cost for a last-layer accumulator:
    /// `cost_offset + cost_scale · sigmoid(logit)`.
    #[inline]
    pub fn cost_of(&self, acc: i32) -> f32 {
        self.cost.offset + self.cost.scale * sigmoid(self.logit(acc))
    }

    /// The predicted cost of one feature vector.
    pub fn predict(&self, x: &FeatureVec) -> f32 {
        self.cost_of(self.accumulator(x))
    }

    /// `out[i]` ← the predicted cost of `inputs[i]`, for
    /// `i < min(inputs.len(), out.len())`, on [`Mlp::kernel`].
    /// Bit-identical to [`Mlp::predict`].
    pub fn predict_batch(&self, inputs: &[FeatureVec], out: &mut [f32]) {
        let n = inputs.len().min(out.len());
        let (inputs, out) = (&inputs[..n], &mut out[..n]);
        self.accumulate(inputs, |i, acc| {
            if let Some(o) = out.get_mut(i) {
                *o = self.cost_of(acc);
            }
        });
    }

    /// `out[i]` ← the last-layer accumulator of `inputs[i]` (what
    /// [`Mlp::accumulator`] returns), for `i < min(inputs.len(), out.len())`,
    /// on [`Mlp::kernel`].
    pub fn accumulators(&self, inputs: &[FeatureVec], out: &mut [i32]) {
        let n = inputs.len().min(out.len());
        let (inputs, out) = (&inputs[..n], &mut out[..n]);
        self.accumulate(inputs, |i, acc| {
            if let Some(o) = out.get_mut(i) {
                *o = acc;
            }
        });
    }

    /// The kernel [`Mlp::predict_batch`] and [`Mlp::accumulators`] run: on
    /// x86-64 the first of [`Kernel::PREFERENCE`] this CPU runs and the
    /// network fits, elsewhere [`Kernel::Scalar`].
    pub fn kernel(&self) -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            self.simd.kernel
        }
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        {
            self.kernel
        }
        #[cfg(not(any(target_arch = "x86_64", all(target_arch = "arm", l4kde_dsp))))]
        {
            Kernel::Scalar
        }
    }

    /// This network on `kernel`, with the weights laid out for it; refused
    /// if the CPU cannot run it ([`KernelUnavailable::Cpu`]) or the network
    /// does not fit it ([`KernelUnavailable::Network`]). The results are
    /// the same bits on every kernel.
    pub fn with_kernel(&self, kernel: Kernel) -> Result<Self, KernelUnavailable> {
        if !kernel.is_supported() {
            return Err(KernelUnavailable::Cpu(kernel));
        }
        #[cfg(target_arch = "x86_64")]
        {
            let mut m = self.clone();
            match kernel {
                Kernel::Scalar | Kernel::Sse2 => {
                    m.simd.n_hidden = 0;
                    m.simd.used = 0;
                    m.simd.kernel = kernel;
                }
                k => m
                    .simd
                    .prepare(&self.weights, k)
                    .map_err(|_| KernelUnavailable::Network(k))?,
            }
            Ok(m)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            #[allow(unused_mut)]
            let mut m = self.clone();
            #[cfg(all(target_arch = "arm", l4kde_dsp))]
            {
                m.kernel = kernel;
            }
            Ok(m)
        }
    }

    /// Runs the `u8`-quad layout of `kernel` ([`Kernel::Avx512Vnni`] or
    /// [`Kernel::AvxVnni`]) with `vpdpbusd` emulated by AVX-512BW or AVX2
    /// instructions, so that the VNNI kernels' layout and requantisation
    /// are tested on CPUs without VNNI. Same contract as
    /// [`Mlp::accumulators`]. For tests; not a fast path.
    #[doc(hidden)]
    pub fn emulated_accumulators(
        &self,
        kernel: Kernel,
        inputs: &[FeatureVec],
        out: &mut [i32],
    ) -> Result<(), KernelUnavailable> {
        #[cfg(target_arch = "x86_64")]
        {
            let mut simd = Prepared::empty();
            if !matches!(kernel, Kernel::Avx512Vnni | Kernel::AvxVnni) {
                return Err(KernelUnavailable::Network(kernel));
            }
            simd.prepare(&self.weights, kernel)
                .map_err(|_| KernelUnavailable::Network(kernel))?;
            let done = x86::accumulate_emulated(&simd, &self.input(), inputs, |i, acc| {
                if let Some(o) = out.get_mut(i) {
                    *o = acc;
                }
            });
            if done {
                Ok(())
            } else {
                Err(KernelUnavailable::Cpu(kernel))
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (inputs, out);
            Err(KernelUnavailable::Cpu(kernel))
        }
    }

    /// The input quantisation, for the SIMD kernels.
    #[cfg(target_arch = "x86_64")]
    fn input(&self) -> x86::Input<'_> {
        x86::Input {
            offset: &self.offset,
            factor: &self.factor,
            zp: self.input_zp,
        }
    }

    /// Calls `emit(i, acc)` with the last-layer accumulator of every
    /// `inputs[i]`, on [`Mlp::kernel`].
    #[inline]
    fn accumulate(&self, inputs: &[FeatureVec], mut emit: impl FnMut(usize, i32)) {
        #[cfg(target_arch = "x86_64")]
        {
            match self.simd.kernel {
                Kernel::Scalar => self.batch4(inputs, &mut emit, dot4_scalar),
                Kernel::Sse2 => self.batch4(inputs, &mut emit, dot4),
                _ => {
                    if !x86::accumulate(&self.simd, &self.input(), inputs, &mut emit) {
                        self.batch4(inputs, &mut emit, dot4);
                    }
                }
            }
        }
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        match self.kernel {
            // A remainder of fewer than four samples is padded to four:
            // one group on the DSP kernel costs less than a single
            // evaluation on the scalar one.
            Kernel::Dsp => self.batch4_dsp(inputs, &mut emit),
            _ => self.batch4(inputs, &mut emit, dot4_scalar),
        }
        #[cfg(not(any(target_arch = "x86_64", all(target_arch = "arm", l4kde_dsp))))]
        self.batch4(inputs, &mut emit, dot4_scalar);
    }

    /// Four samples at a time through the DSP forward pass
    /// ([`Mlp::accumulator4_dsp`]), and a remainder of one or two samples
    /// through the short pass where the network fits it
    /// ([`Mlp::accumulator_short_dsp`]), otherwise (and a remainder of
    /// three) as one more group padded with copies of its last one
    /// (their results are dropped).
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    #[inline(always)]
    fn batch4_dsp(&self, inputs: &[FeatureVec], emit: &mut impl FnMut(usize, i32)) {
        let mut i = 0;
        for x in inputs.chunks(4) {
            let Some(last) = x.last() else { break };
            if self.short && x.len() <= 2 {
                // One or two samples: the short pass, no padding.
                let accs = self.accumulator_short_dsp([x.first().unwrap_or(last), last], x.len());
                for acc in accs.into_iter().take(x.len()) {
                    emit(i, acc);
                    i += 1;
                }
                continue;
            }
            let at = |k: usize| x.get(k).unwrap_or(last);
            let accs = self.accumulator4_dsp([at(0), at(1), at(2), at(3)]);
            for acc in accs.into_iter().take(x.len()) {
                emit(i, acc);
                i += 1;
            }
        }
    }

    /// Four samples at a time through `dot4`, the rest one by one.
    #[inline(always)]
    fn batch4(
        &self,
        inputs: &[FeatureVec],
        emit: &mut impl FnMut(usize, i32),
        dot4: impl Fn(&[u8], [&[i16]; 4]) -> [i32; 4] + Copy,
    ) {
        let mut xs = inputs.chunks_exact(4);
        let mut i = 0;
        for x in &mut xs {
            if let [x0, x1, x2, x3] = x {
                for acc in self.accumulator4_by([x0, x1, x2, x3], dot4) {
                    emit(i, acc);
                    i += 1;
                }
            }
        }
        for x in xs.remainder() {
            emit(i, self.accumulator(x));
            i += 1;
        }
    }

    /// Layer `k`'s prepared requantisation constants, if they fit the budget.
    #[inline]
    fn prepared_layer(&self, k: usize, l: &LayerRecord<'_>) -> Option<&[Channel]> {
        let st = usize::from(*self.start.get(k)?);
        self.prepared.get(st..st + usize::from(l.outputs))
    }

    /// Quantises the features into zero-point-adjusted int8 codes.
    fn quantize(&self, x: &FeatureVec, out: &mut Act) {
        let zp = self.input_zp;
        for (((o, &v), &off), &k) in out
            .iter_mut()
            .zip(x)
            .zip(&self.offset)
            .zip(&self.factor)
            .take(self.dim)
        {
            *o = i16::from(quantize_input(v, off, k, zp)) - zp as i16;
        }
    }
}

/// One hidden layer for one sample: `next[o]` ← the requantised, clamped
/// dot product of row `o` with `input`, for each channel constant `chs`.
#[inline(always)]
fn hidden<'r>(
    rows: impl Iterator<Item = &'r [u8]>,
    chs: impl Iterator<Item = Channel>,
    input: &[i16],
    next: &mut Act,
    bounds: Bounds,
) {
    for ((row, ch), y) in rows.zip(chs).zip(next.iter_mut()) {
        *y = requant_act(dot(row, input), &ch, bounds);
    }
}

/// [`hidden`] for four samples, each weight row read once for all four.
#[inline(always)]
fn hidden4<'r>(
    rows: impl Iterator<Item = &'r [u8]>,
    chs: impl Iterator<Item = Channel>,
    inputs: [&[i16]; 4],
    next: &mut [Act; 4],
    bounds: Bounds,
    dot4: impl Fn(&[u8], [&[i16]; 4]) -> [i32; 4],
) {
    let [n0, n1, n2, n3] = next;
    for (o, (row, ch)) in rows.zip(chs).take(MAX_WIDTH).enumerate() {
        let [d0, d1, d2, d3] = dot4(row, inputs);
        if let (Some(y0), Some(y1), Some(y2), Some(y3)) =
            (n0.get_mut(o), n1.get_mut(o), n2.get_mut(o), n3.get_mut(o))
        {
            *y0 = requant_act(d0, &ch, bounds);
            *y1 = requant_act(d1, &ch, bounds);
            *y2 = requant_act(d2, &ch, bounds);
            *y3 = requant_act(d3, &ch, bounds);
        }
    }
}

/// The requantisation constants of a hidden layer's channels, in order,
/// decoded from the weights.
#[inline(always)]
fn channels<'l>(l: &'l LayerRecord<'_>, q: &'l Requant<'_>) -> impl Iterator<Item = Channel> + 'l {
    i32s(l.bias)
        .zip(i32s(q.multiplier))
        .zip(q.shift.iter())
        .map(|((b, m0), &sh)| Channel::new(b, m0, i32::from(sh as i8)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::format::tests::tiny;

    #[test]
    fn tiny_network_by_hand() {
        // Features (x0, x1), identity normalisation and input quantisation.
        // Layer 0: W = [[1, 2], [−1, 4]], M = 0.5, zp_out = −128, ReLU.
        // Layer 1: w = [1, 1], weight scale 1, input scale 1 → logit = acc.
        let mut buf = [0u8; 512];
        let n = tiny(&mut buf, |_| {});
        let mlp = Mlp::parse(&buf[..n], "dubins").unwrap();
        let mut x = [0.0; MAX_FEATURES];
        x[0] = 3.0;
        x[1] = 5.0;
        // h0 = 0.5 · (3 + 10) = 6.5 → 7; h1 = 0.5 · (−3 + 20) = 8.5 → 9; out = 16.
        assert_eq!(mlp.accumulator(&x), 16);
        x[0] = 10.0;
        x[1] = -3.0;
        // h0 = 0.5 · 4 = 2; h1 = 0.5 · (−22) → ReLU 0; out = 2.
        assert_eq!(mlp.accumulator(&x), 2);
        let cost = mlp.predict(&x);
        assert_eq!(cost, 10.0 * sigmoid(2.0));
        // Saturation: 200 clamps to 127 at the input.
        x[0] = 200.0;
        x[1] = 0.0;
        // h0 = 0.5 · 127 = 63.5 → 64; h1 → ReLU 0.
        assert_eq!(mlp.accumulator(&x), 64);
    }

    #[test]
    fn prepared_and_per_call_constants_agree() {
        // Layers beyond the budget decode their constants per evaluation;
        // forcing every layer down that path must not change a bit.
        let mut buf = [0u8; 512];
        let n = tiny(&mut buf, |_| {});
        let small = Mlp::parse(&buf[..n], "dubins").unwrap();
        #[cfg(feature = "embedded-weights")]
        let nets = [small, crate::nn::embedded::dubins().unwrap()];
        #[cfg(not(feature = "embedded-weights"))]
        let nets = [small];
        let mut rng = crate::rng::Rng::seed(9);
        for mlp in nets {
            assert!(mlp.start.iter().any(|&s| s != u16::MAX));
            let mut slow = mlp.clone();
            slow.start = [u16::MAX; MAX_LAYERS];
            for _ in 0..200 {
                let mut xs = [[0.0f32; MAX_FEATURES]; 4];
                for v in xs.iter_mut().flatten() {
                    *v = rng.range(-20.0, 20.0);
                }
                let four = [&xs[0], &xs[1], &xs[2], &xs[3]];
                assert_eq!(mlp.accumulator4(four), slow.accumulator4(four));
                assert_eq!(mlp.accumulator(&xs[0]), slow.accumulator(&xs[0]));
                assert_eq!(mlp.accumulator(&xs[1]), mlp.accumulator4(four)[1]);
            }
        }
    }

    #[test]
    fn batch_equals_single() {
        let mut buf = [0u8; 512];
        let n = tiny(&mut buf, |_| {});
        let mlp = Mlp::parse(&buf[..n], "dubins").unwrap();
        let mut rng = crate::rng::Rng::seed(5);
        let mut xs = [[0.0f32; MAX_FEATURES]; 11];
        for x in &mut xs {
            x[0] = rng.range(-40.0, 40.0);
            x[1] = rng.range(-40.0, 40.0);
        }
        let mut out = [0.0f32; 11];
        mlp.predict_batch(&xs, &mut out);
        for (x, o) in xs.iter().zip(&out) {
            assert_eq!(o.to_bits(), mlp.predict(x).to_bits());
        }
        // A short output slice only fills what fits.
        let mut short = [f32::NAN; 2];
        mlp.predict_batch(&xs, &mut short);
        assert_eq!(short[1].to_bits(), out[1].to_bits());
    }
}
