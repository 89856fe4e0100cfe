//! The prepared weights of the x86-64 SIMD kernels (see the
//! [module docs](super) for the layout and why it is exact).
//!
//! Everything here is plain integer code, run once when an
//! [`Mlp`](crate::nn::Mlp) is built or re-targeted: it re-lays the weights
//! out by output lanes, and turns every hidden channel's requantisation
//! into the clamp-multiply-shift form of [`VecChannel`].

use super::Kernel;
use crate::nn::format::{i32s, LayerRecord, Weights, MAX_LAYERS, MAX_WIDTH};
use crate::nn::kernel::{Bounds, Channel};

/// The budget of prepared data inside an [`Mlp`](crate::nn::Mlp), in
/// 32-bit words (32 KiB). The paper's Dubins network (5 × 32 hidden) takes
/// about 3 600 words with `i16` pairs and 2 300 with `u8` quads; a network
/// that does not fit runs on the SSE2 kernel.
pub const PREPARED_WORDS: usize = 8192;

/// Words of one activation buffer: [`MAX_WIDTH`] channels as `u16` pairs.
pub(crate) const ACT_WORDS: usize = MAX_WIDTH / 2;

/// Per-block constant vectors, in this order, each `lanes` words.
pub(crate) const K: usize = 0;
/// The clamp's upper end `W` (the lower end is 0).
pub(crate) const W: usize = 1;
/// `M0` of the even lanes (in the low word of each 64-bit lane).
pub(crate) const ME: usize = 2;
/// `M0` of the odd lanes, moved to the low word of each 64-bit lane.
pub(crate) const MO: usize = 3;
/// `ρ` of the even lanes (64-bit).
pub(crate) const RE: usize = 4;
/// `ρ` of the odd lanes (64-bit).
pub(crate) const RO: usize = 5;
/// The even lanes' right shift, less the field offset (64-bit).
pub(crate) const SE: usize = 6;
/// The odd lanes' right shift, less the field offset (64-bit).
pub(crate) const SO: usize = 7;
/// Constant vectors per block.
pub(crate) const CONSTS: usize = 8;

/// The smallest total shift `s` of a channel the vector requantisation
/// takes: the odd lane of a `u8` quad's second pair is shifted right by
/// `s − 24` to land on its field.
const MIN_SHIFT: u32 = 24;

/// Vector width and activation format of a SIMD kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shape {
    /// `i32` lanes per vector: 16 (512-bit) or 8 (256-bit).
    pub lanes: usize,
    /// Four `u8` activations per word (`vpdpbusd`) instead of two `u16`
    /// (`vpmaddwd`).
    pub quad: bool,
}

impl Shape {
    /// The shape of a SIMD kernel; `None` for the scalar and SSE2 kernels.
    pub fn of(kernel: Kernel) -> Option<Shape> {
        let (lanes, quad) = match kernel {
            Kernel::Avx512 => (16, false),
            Kernel::Avx2 => (8, false),
            Kernel::Avx512Vnni => (16, true),
            Kernel::AvxVnni => (8, true),
            Kernel::Scalar | Kernel::Sse2 | Kernel::Dsp => return None,
        };
        Some(Shape { lanes, quad })
    }

    /// Activations per word.
    pub fn per_word(self) -> usize {
        if self.quad {
            4
        } else {
            2
        }
    }

    /// Bits of one activation field in a word.
    pub fn bits(self) -> usize {
        32 / self.per_word()
    }

    /// Blocks whose outputs share one stored vector.
    pub fn group(self) -> usize {
        self.per_word()
    }

    /// Blocks actually computed for a group of `nbg` real blocks, and
    /// whether the group is half (only the low word of each 64-bit lane is
    /// stored).
    pub fn run(self, nbg: usize) -> (usize, bool) {
        if nbg <= self.group() / 2 {
            (nbg, true)
        } else {
            (self.group(), false)
        }
    }

    /// Words a layer of `blocks` output blocks stores.
    pub fn out_words(self, blocks: usize) -> usize {
        let g = self.group();
        let full = blocks / g;
        let rest = match blocks % g {
            0 => 0,
            r if r <= g / 2 => self.lanes / 2,
            _ => self.lanes,
        };
        full * self.lanes + rest
    }

    /// Where activation `i` of a layer's input sits: its word and its field
    /// in the word. `blocks` is the producing layer's block count, `None`
    /// for the input features (packed in order).
    pub fn position(self, blocks: Option<usize>, i: usize) -> (usize, usize) {
        let Some(blocks) = blocks else {
            return (i / self.per_word(), i % self.per_word());
        };
        let (l, g) = (self.lanes, self.group());
        let (b, lane) = (i / l, i % l);
        let (grp, bb) = (b / g, b % g);
        let (_, half) = self.run((blocks - grp * g).min(g));
        let (j, odd) = (lane / 2, lane % 2);
        let field = (bb % (g / 2)) * 2 + odd;
        let word = if half {
            j
        } else {
            2 * j + usize::from(bb >= g / 2)
        };
        (grp * l + word, field)
    }
}

/// Why a network cannot run on a SIMD kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Unfit {
    /// The prepared data would exceed [`PREPARED_WORDS`].
    Budget,
    /// A channel's constants are outside the vector requantisation's range
    /// (a total shift below 24, or a multiplier so large that the clamped
    /// domain's ends overshoot the output bounds).
    Constants,
    /// Not a SIMD kernel.
    NotSimd,
}

/// One hidden layer's place in the prepared words.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LayerPlan {
    /// Words of the layer's input buffer the multiply-adds read.
    pub in_words: usize,
    /// Output blocks of `lanes` channels.
    pub blocks: usize,
    /// Offset of the weight vectors: per group, `in_words × run` vectors.
    pub weights: usize,
    /// Offset of the constants: per computed block, [`CONSTS`] vectors.
    pub consts: usize,
    /// Offset of the per-group field addends (one vector per group).
    pub adds: usize,
}

/// The output layer's place in the prepared words.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LastPlan {
    /// Words of the layer's input buffer.
    pub in_words: usize,
    /// Offset of its weight vectors, in the input buffer's word layout.
    pub weights: usize,
    /// `bias + lo_in · Σw`: the accumulator is this plus `Σ w·u`.
    pub k: i32,
}

/// 64-byte aligned words.
#[derive(Clone)]
#[repr(C, align(64))]
pub(crate) struct Words(pub [u32; PREPARED_WORDS]);

/// A network re-laid out for one SIMD kernel.
#[derive(Clone)]
pub(crate) struct Prepared {
    /// The kernel the layout is for ([`Kernel::Sse2`] or [`Kernel::Scalar`]
    /// when there is none).
    pub kernel: Kernel,
    /// Its shape.
    pub shape: Shape,
    /// The hidden layers.
    pub hidden: [LayerPlan; MAX_LAYERS],
    /// How many of `hidden` are used.
    pub n_hidden: usize,
    /// The output layer.
    pub last: LastPlan,
    /// Words used.
    pub used: usize,
    /// The data.
    pub words: Words,
}

impl core::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Prepared")
            .field("kernel", &self.kernel)
            .field("hidden", &&self.hidden[..self.n_hidden])
            .field("last", &self.last)
            .field("words", &self.used)
            .finish()
    }
}

/// The vector requantisation constants of one channel (see the module
/// docs): with `acc = Σ w·u + k`,
///
/// ```text
/// u_out = a + (min(max(acc, 0), w) · m0 + ρ) >> s      (u64, logical shift)
/// ```
///
/// equals `clamp(requantize(b + d), lo, hi) − lo` for every reachable dot
/// product `d`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct VecChannel {
    /// The accumulator's start: `lo_in · Σw − d_lo`.
    pub k: i32,
    /// The clamp's upper end `d_hi − d_lo`.
    pub w: i32,
    /// The multiplier `M0` (0 for a constant channel).
    pub m0: u32,
    /// `(d_lo · M0 + c) mod 2^s`.
    pub rho: u64,
    /// The total shift `s`.
    pub s: u32,
    /// `⌊(d_lo · M0 + c) / 2^s⌋ − lo`, the output at `d_lo`, in `[0, 255]`.
    pub a: u32,
}

impl VecChannel {
    /// A channel whose output is `u` for every input.
    fn constant(u: i64) -> Self {
        VecChannel {
            k: 0,
            w: 0,
            m0: 0,
            rho: 0,
            s: 32,
            a: u.clamp(0, 255) as u32,
        }
    }

    /// The constants of the channel with weight row `row`, bias, `M0` and
    /// shift, whose inputs lie in `[in_lo, in_hi]` and whose outputs are
    /// clamped to `bounds`; `None` if they are outside the vector form's
    /// range (see [`Unfit::Constants`]).
    ///
    /// With `f(d) = (d·M0 + c) >> s` (the prepared rule of
    /// [`Channel`], monotone in `d` as `M0 ≥ 0`) and `d` in its reachable
    /// range `[d_min, d_max]`:
    /// * if `f` is constant, or `f(d_max) ≤ lo`, or `f(d_min) ≥ hi`, the
    ///   output is one value;
    /// * else `d_lo` is the last `d` with `f(d) ≤ lo` (or `d_min`), `d_hi`
    ///   the first `d ≥ d_lo` with `f(d) ≥ hi` (or `d_max`). If
    ///   `f(d_lo) ≥ lo` and `f(d_hi) ≤ hi` – always true when `s ≥ 31`, as
    ///   `f` then steps by at most 1 – then `clamp(f(d), lo, hi) =
    ///   f(clamp(d, d_lo, d_hi))` for every reachable `d`: below `d_lo`
    ///   both sides are `lo` (or `d` is not reachable), above `d_hi` both
    ///   are `hi`, and in between `f` stays in `[f(d_lo), f(d_hi)] ⊂ [lo, hi]`.
    pub fn new(
        row: &[u8],
        bias: i32,
        m0: i32,
        shift: i32,
        (in_lo, in_hi): (i64, i64),
        bounds: Bounds,
    ) -> Option<Self> {
        let ch = Channel::new(bias, m0, shift);
        let (mut sum, mut dmin, mut dmax) = (0i64, 0i64, 0i64);
        for &w in row {
            let w = i64::from(w as i8);
            let (p, q) = (w * in_lo, w * in_hi);
            sum += w;
            dmin += p.min(q);
            dmax += p.max(q);
        }
        // |d| < 2^22 and M0 < 2^31, |c| < 2^62: exact in i64.
        let f = |d: i64| (d * i64::from(ch.m0) + ch.c) >> ch.s;
        let (lo, hi) = (bounds.lo, bounds.hi);
        if ch.m0 == 0 || f(dmax) <= lo || f(dmin) >= hi {
            return Some(Self::constant(f(dmin).clamp(lo, hi) - lo));
        }
        if ch.s < MIN_SHIFT {
            return None;
        }
        let d_lo = if f(dmin) <= lo {
            last_at_most(f, dmin, dmax, lo)
        } else {
            dmin
        };
        let d_hi = if f(d_lo) >= hi {
            d_lo
        } else if f(dmax) >= hi {
            last_at_most(f, d_lo, dmax, hi - 1) + 1
        } else {
            dmax
        };
        if f(d_lo) < lo || f(d_hi) > hi {
            return None;
        }
        let base = d_lo * i64::from(ch.m0) + ch.c;
        let unit = 1i64 << ch.s;
        let a = base.div_euclid(unit) - lo;
        Some(VecChannel {
            k: i32::try_from(in_lo * sum - d_lo).ok()?,
            w: i32::try_from(d_hi - d_lo).ok()?,
            m0: ch.m0 as u32,
            rho: base.rem_euclid(unit) as u64,
            s: ch.s,
            a: u32::try_from(a).ok().filter(|&a| a <= 255)?,
        })
    }
}

/// The last `d` in `[a, b]` with `g(d) ≤ t`, for a non-decreasing `g` with
/// `g(a) ≤ t < g(b)`.
fn last_at_most(g: impl Fn(i64) -> i64, mut a: i64, mut b: i64, t: i64) -> i64 {
    while b - a > 1 {
        let mid = a + (b - a) / 2;
        if g(mid) <= t {
            a = mid;
        } else {
            b = mid;
        }
    }
    a
}

impl Prepared {
    /// No layout: the SSE2 kernel.
    pub fn empty() -> Self {
        Prepared {
            kernel: Kernel::Sse2,
            shape: Shape {
                lanes: 16,
                quad: false,
            },
            hidden: [LayerPlan::default(); MAX_LAYERS],
            n_hidden: 0,
            last: LastPlan::default(),
            used: 0,
            words: Words([0; PREPARED_WORDS]),
        }
    }

    /// Lays `weights` out for `kernel` (a SIMD kernel), with `input_zp` the
    /// input tensor's zero point. On error the layout is cleared, and the
    /// kernel is [`Kernel::Sse2`].
    pub fn prepare(&mut self, weights: &Weights<'_>, kernel: Kernel) -> Result<(), Unfit> {
        let r = self.build(weights, kernel);
        if r.is_err() {
            self.kernel = Kernel::Sse2;
            self.n_hidden = 0;
            self.used = 0;
        }
        r
    }

    fn build(&mut self, weights: &Weights<'_>, kernel: Kernel) -> Result<(), Unfit> {
        let shape = Shape::of(kernel).ok_or(Unfit::NotSimd)?;
        let rec = weights.record();
        self.kernel = kernel;
        self.shape = shape;
        self.used = 0;
        self.n_hidden = 0;
        let zp = i64::from(rec.input_quant.zero_point);
        // Inputs are u = code + 128, so x = code − zp = u + (−128 − zp).
        let mut range = (-128 - zp, 127 - zp);
        let mut source = None;
        for l in &rec.layers {
            let Some(q) = &l.requant else {
                self.last = self.last_layer(l, range, source)?;
                self.kernel = kernel;
                return Ok(());
            };
            let bounds = Bounds::new(q.output.zero_point, l.relu);
            let plan = self.hidden_layer(l, range, source, bounds)?;
            let slot = self.hidden.get_mut(self.n_hidden).ok_or(Unfit::Budget)?;
            *slot = plan;
            self.n_hidden += 1;
            range = (bounds.lo, bounds.hi);
            source = Some(plan.blocks);
        }
        Err(Unfit::Constants)
    }

    /// Reserves `n` zeroed words.
    fn alloc(&mut self, n: usize) -> Result<usize, Unfit> {
        let at = self.used;
        let end = at.checked_add(n).ok_or(Unfit::Budget)?;
        self.words.0.get_mut(at..end).ok_or(Unfit::Budget)?.fill(0);
        self.used = end;
        Ok(at)
    }

    fn in_words(&self, inputs: usize, source: Option<usize>) -> usize {
        match source {
            None => inputs.div_ceil(self.shape.per_word()),
            Some(blocks) => self.shape.out_words(blocks),
        }
    }

    /// Writes weight `w` of input `i` into word `at` of a vector at field
    /// `field`.
    fn put(&mut self, at: usize, field: usize, w: u8) {
        let bits = self.shape.bits();
        let v = if self.shape.quad {
            u32::from(w)
        } else {
            u32::from(w as i8 as i16 as u16)
        };
        if let Some(word) = self.words.0.get_mut(at) {
            *word |= v << (field * bits);
        }
    }

    fn hidden_layer(
        &mut self,
        l: &LayerRecord<'_>,
        range: (i64, i64),
        source: Option<usize>,
        bounds: Bounds,
    ) -> Result<LayerPlan, Unfit> {
        let sh = self.shape;
        let (ni, no) = (usize::from(l.inputs), usize::from(l.outputs));
        let (lanes, g) = (sh.lanes, sh.group());
        let blocks = no.div_ceil(lanes);
        let in_words = self.in_words(ni, source);
        let groups = blocks.div_ceil(g);
        let runs = (0..groups).map(|grp| sh.run((blocks - grp * g).min(g)).0);
        let run_blocks: usize = runs.clone().sum();
        let weights = self.alloc(in_words * run_blocks * lanes)?;
        let consts = self.alloc(run_blocks * CONSTS * lanes)?;
        let adds = self.alloc(groups * lanes)?;
        let Some(q) = &l.requant else {
            return Err(Unfit::Constants);
        };
        let rows = l.weights.chunks_exact(ni.max(1));
        let params = i32s(l.bias).zip(i32s(q.multiplier)).zip(q.shift.iter());
        let (mut wbase, mut cbase) = (weights, consts);
        let mut chans = rows.zip(params).enumerate();
        for (grp, run) in runs.enumerate() {
            let (_, half) = sh.run((blocks - grp * g).min(g));
            for bb in 0..run {
                for lane in 0..lanes {
                    let vc = match chans.next() {
                        Some((o, (row, ((b, m0), &s)))) if o == (grp * g + bb) * lanes + lane => {
                            for (i, &w) in row.iter().enumerate() {
                                let (kw, field) = sh.position(source, i);
                                self.put(wbase + (kw * run + bb) * lanes + lane, field, w);
                            }
                            VecChannel::new(row, b, m0, i32::from(s as i8), range, bounds)
                                .ok_or(Unfit::Constants)?
                        }
                        // Padding lanes and blocks: a constant 0 the next
                        // layer never reads (its weights there are 0).
                        _ => VecChannel::constant(0),
                    };
                    self.put_channel(cbase + bb * CONSTS * lanes, lane, bb, vc);
                    let (word, field) = sh.position(Some(blocks), (grp * g + bb) * lanes + lane);
                    // The addends are added before a half group's words
                    // are compressed: word j sits at 2j there.
                    let in_group = (word - grp * lanes) * if half { 2 } else { 1 };
                    if let Some(w) = self.words.0.get_mut(adds + grp * lanes + in_group) {
                        *w |= vc.a << (field * sh.bits());
                    }
                }
            }
            wbase += in_words * run * lanes;
            cbase += run * CONSTS * lanes;
        }
        Ok(LayerPlan {
            in_words,
            blocks,
            weights,
            consts,
            adds,
        })
    }

    /// Stores a channel's constants in lane `lane` of block `bb`'s constant
    /// vectors at `at`.
    fn put_channel(&mut self, at: usize, lane: usize, bb: usize, vc: VecChannel) {
        let sh = self.shape;
        let lanes = sh.lanes;
        let (j, odd) = (lane / 2, lane % 2);
        // The field of this lane inside the low word of its 64-bit lane.
        let field = (bb % (sh.group() / 2)) * 2 + odd;
        let offset = (field * sh.bits()) as u32;
        let shift = if vc.m0 == 0 { 32 } else { vc.s - offset };
        let w = &mut self.words.0;
        let mut set = |v: usize, word: usize, x: u32| {
            if let Some(slot) = w.get_mut(at + v * lanes + word) {
                *slot = x;
            }
        };
        set(K, lane, vc.k as u32);
        set(W, lane, vc.w as u32);
        let (m, r, s) = if odd == 0 { (ME, RE, SE) } else { (MO, RO, SO) };
        set(m, 2 * j, vc.m0);
        set(r, 2 * j, vc.rho as u32);
        set(r, 2 * j + 1, (vc.rho >> 32) as u32);
        set(s, 2 * j, shift);
    }

    fn last_layer(
        &mut self,
        l: &LayerRecord<'_>,
        range: (i64, i64),
        source: Option<usize>,
    ) -> Result<LastPlan, Unfit> {
        let ni = usize::from(l.inputs);
        let in_words = self.in_words(ni, source);
        let weights = self.alloc(in_words.div_ceil(self.shape.lanes) * self.shape.lanes)?;
        let row = l.weights.get(..ni).unwrap_or(&[]);
        let mut sum = 0i64;
        for (i, &w) in row.iter().enumerate() {
            let (word, field) = self.shape.position(source, i);
            self.put(weights + word, field, w);
            sum += i64::from(w as i8);
        }
        let bias = i64::from(i32s(l.bias).next().unwrap_or(0));
        Ok(LastPlan {
            in_words,
            weights,
            k: i32::try_from(bias + range.0 * sum).map_err(|_| Unfit::Constants)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(feature = "embedded-weights")]
    #[test]
    fn the_dubins_network_fits_every_simd_layout() {
        let mlp = crate::nn::embedded::dubins().unwrap();
        for k in [
            Kernel::Avx512,
            Kernel::Avx2,
            Kernel::Avx512Vnni,
            Kernel::AvxVnni,
        ] {
            let mut p = Prepared::empty();
            assert_eq!(p.prepare(mlp.weights(), k), Ok(()), "{k}");
            assert!(p.used <= PREPARED_WORDS);
            extern crate std;
            std::eprintln!("{k}: {} words", p.used);
        }
    }
}
