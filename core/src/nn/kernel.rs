//! The int8 operators, in the TFLite-Micro / CMSIS-NN style, one function each.
//!
//! A fully connected layer with int8 input `x` (zero point `z_x`), int8
//! weights `w` (symmetric, per output channel, zero point 0) and int32 bias
//! `b` (scale `s_x·s_w`) computes, per output channel `o`,
//!
//! ```text
//! acc_o = b_o + Σ_i w_oi · (x_i − z_x)                       exact in i32
//! y_o   = requantize(acc_o, M0_o, shift_o) + z_y               ≈ acc_o · s_x·s_w,o / s_y + z_y
//! q_o   = clamp(y_o, relu ? z_y : −128, 127)                   ReLU fused as the lower bound
//! ```
//!
//! ## The rounding rule
//!
//! There is exactly one, so that host and Cortex-M agree bit for bit: the
//! *single-rounding* requantisation of TFLite (`TFLITE_SINGLE_ROUNDING`)
//! and CMSIS-NN (`CMSIS_NN_USE_SINGLE_ROUNDING`),
//!
//! ```text
//! requantize(acc, M0, shift) = ((acc · M0) >> (30 + shift) + 1) >> 1      in i64
//!                            = round(acc · M0 · 2^(−31−shift)), ties toward +∞
//! ```
//!
//! The product of two `i32` is exact in `i64`, the arithmetic shifts floor,
//! and the final `+1 >> 1` rounds the last bit, so `−1.5 → −1`, `1.5 → 2`,
//! `−1.25 → −1`, `−1.75 → −2`. `shift ∈ [−30, 31]` (a negative shift is a
//! multiplier ≥ 1), so the total shift `30 + shift` stays in `[0, 61]`; the
//! result saturates to `i32`. It is one 32×32→64 multiply and two shifts
//! (`smull` and a few shifts on a Cortex-M3) – cheaper than gemmlowp's
//! double rounding (`SaturatingRoundingDoublingHighMul` then
//! `RoundingDivideByPOT`), which it differs from only on exact ties of the
//! first rounding. Requantisation, not the multiply-adds, dominates small
//! layers, so its cost matters: the forward pass prepares each channel's
//! constants once ([`Channel`]: the bias and the rounding term folded into
//! one `i64` addend, the shift already offset), folds the zero point and
//! the ReLU into the layer's output bounds ([`Bounds`]), and per sample
//! does one multiply, one add, one shift and a clamp ([`requant_act`]),
//! bit for bit the rule above.
//!
//! ## The dot products
//!
//! [`dot`] and [`dot4`] sum int8 weights times `i16` inputs in wrapping
//! `i32`. Integer addition is exact and associative, so any order of
//! summation gives the same bits: on x86-64 [`dot4`] uses SSE2 `pmaddwd`
//! (eight weights a step), on a Cortex-M4/M7 the DSP extension's `SMLAD`
//! (four weights a step), elsewhere the portable [`dot4_scalar`], and the
//! host and a Cortex-M agree.
//!
//! The input features are quantised once with `f32` arithmetic
//! ([`quantize_input`]: `libm::roundf`, half away from zero, then clamped),
//! and the last layer's accumulator is not requantised but dequantised to
//! `f32` and passed through [`sigmoid`] (`libm::expf`), so the predicted cost
//! keeps full resolution for ranking candidates.

/// `round(acc · M0 · 2^(−31−shift))`, ties toward +∞, saturated to `i32`
/// (the module's rounding rule). `shift` is clamped to `[-30, 31]`.
///
/// This is the reference form, valid for every `i32` input; the forward pass
/// uses [`Channel`] and [`requant_act`], which compute the same bits with
/// the constants prepared once per channel.
#[inline]
pub fn requantize(acc: i32, m0: i32, shift: i32) -> i32 {
    let s = (31 + shift.clamp(-30, 31)) as u32;
    // ((p >> (s − 1)) + 1) >> 1 = (p + 2^(s−1)) >> s for floor shifts; the
    // sum stays below 2^62 + 2^61 in magnitude, inside i64.
    let p = i64::from(acc) * i64::from(m0) + (1i64 << (s - 1));
    (p >> s).clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

/// Adds the output zero point and clamps to int8; with `relu` the lower bound
/// is the zero point (real 0).
#[inline]
pub fn clamp_output(y: i32, zero_point: i32, relu: bool) -> i8 {
    let lo = if relu {
        zero_point.clamp(-128, 127)
    } else {
        -128
    };
    y.saturating_add(zero_point).clamp(lo, 127) as i8
}

/// One output channel's requantisation constants, prepared from its bias
/// `b`, multiplier `M0` and shift so that the per-sample work is one
/// `i64` multiply, one add, one shift and the output clamp:
///
/// ```text
/// requantize(b + d, M0, shift) = (d · M0 + c) >> s      s = 31 + shift ∈ [1, 62]
///                                                       c = b · M0 + 2^(s−1)
/// ```
///
/// **Why this is exact.** The two floor shifts of the rounding rule
/// collapse into one, `((p >> (s−1)) + 1) >> 1 = (p + 2^(s−1)) >> s`, and
/// `(b + d) · M0 = d · M0 + b · M0` holds in `i64` as long as nothing
/// overflows. For validated weights, `|b| ≤ 2^30` and `0 ≤ M0 < 2^31`, so
/// `|c| < 2^61 + 2^61 = 2^62`; a dot product `d` of at most
/// [`MAX_WIDTH`](super::format::MAX_WIDTH) = 128 products `w · x` with
/// `|w| ≤ 128`, `|x| ≤ 255` has `|d| < 2^22`, so `|d · M0| < 2^53` and the
/// sum stays below `2^63`. The `i32` sum `b + d` of the reference form
/// (`|b + d| < 2^31`) never wraps either, so both forms see the same
/// accumulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Channel {
    /// The bias times `M0` plus the rounding term `2^(s−1)`.
    pub c: i64,
    /// The multiplier `M0`.
    pub m0: i32,
    /// The total right shift `s = 31 + shift`, in `[1, 62]`.
    pub s: u32,
}

impl Channel {
    /// The constants for bias `bias`, multiplier `m0` and `shift` (clamped
    /// to `[-30, 31]`). Exact for `|bias| ≤ 2^30` and `m0 ∈ [0, 2^31)`,
    /// which validation guarantees (see the type's docs).
    #[inline]
    pub fn new(bias: i32, m0: i32, shift: i32) -> Self {
        let s = (31 + shift.clamp(-30, 31)) as u32;
        Channel {
            c: i64::from(bias) * i64::from(m0) + (1i64 << (s - 1)),
            m0,
            s,
        }
    }
}

/// The output clamp of a layer, with the zero point and the ReLU folded in:
/// the int8 code minus the zero point lies in `[lo, hi]`.
///
/// `clamp(y + z_y, relu ? z_y : −128, 127) − z_y = clamp(y, lo, hi)` with
/// `lo = relu ? 0 : −128 − z_y` and `hi = 127 − z_y`: both sides are
/// monotone in `y` and agree wherever `y + z_y` does not saturate, and where
/// it would, `y` is far outside `[lo, hi]` on the same side. So the
/// requantised value never needs its own `i32` saturation either.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bounds {
    /// The lowest code minus zero point, in `[−255, 0]`.
    pub lo: i64,
    /// The highest code minus zero point, in `[0, 255]`.
    pub hi: i64,
}

impl Bounds {
    /// The bounds for output zero point `zero_point` (clamped to int8).
    #[inline]
    pub fn new(zero_point: i32, relu: bool) -> Self {
        let zp = i64::from(zero_point.clamp(-128, 127));
        Bounds {
            lo: if relu { 0 } else { -128 - zp },
            hi: 127 - zp,
        }
    }
}

/// Requantises the dot product `dot` of one channel and clamps it to the
/// layer's `bounds`: the int8 code minus the zero point, bit for bit
/// `clamp_output(requantize(b + dot, M0, shift), z_y, relu) − z_y` for
/// `|dot| < 2^22` (every dot product of validated weights).
#[inline(always)]
pub fn requant_act(dot: i32, ch: &Channel, bounds: Bounds) -> i16 {
    #[cfg(target_pointer_width = "32")]
    if ch.s >= 32 {
        // On a 32-bit core, the cheapest exact form: `d·M0 + c` is one
        // `SMLAL` into a register pair, and for `s ≥ 32` the shift only
        // needs its high word, `⌊v / 2^s⌋ = ⌊⌊v / 2^32⌋ / 2^(s−32)⌋`
        // (nested floor divisions by powers of two), one `ASR`. The high
        // word of `|v| < 2^63` fits an `i32`, and so do the bounds.
        let v = i64::from(dot) * i64::from(ch.m0) + ch.c;
        let r = ((v >> 32) as i32) >> (ch.s - 32);
        return r.max(bounds.lo as i32).min(bounds.hi as i32) as i16;
    }
    let r = (i64::from(dot) * i64::from(ch.m0) + ch.c) >> ch.s;
    // `max` then `min` rather than `clamp`: no `lo ≤ hi` assertion (it holds
    // by construction) in the inner loop.
    r.max(bounds.lo).min(bounds.hi) as i16
}

/// Quantises one feature: `clamp(round((x − offset) · factor) + zp, −128, 127)`,
/// where `factor = input_scale / s_x` folds the normalisation and the
/// quantisation step. NaN maps to the zero point.
///
/// The rounding is [`round_clamped`]: bit for bit
/// `libm::roundf(y).clamp(-256.0, 256.0) as i32`, without the call.
#[inline]
pub fn quantize_input(x: f32, offset: f32, factor: f32, zero_point: i32) -> i8 {
    let r = round_clamped((x - offset) * factor);
    (r + zero_point).clamp(-128, 127) as i8
}

/// `y` rounded to the nearest integer, halves away from zero, clamped to
/// `[−256, 256]`; NaN gives 0. Equal to
/// `libm::roundf(y).clamp(-256.0, 256.0) as i32` for every `f32` (the
/// first form of [`quantize_input`]; a test compares them over all 2^32
/// bit patterns), but a few instructions instead of a call.
///
/// Why it is exact: after clamping to `[−257, 257]` (which does not change
/// the clamped result, and keeps NaN), `t = c as i32` truncates toward
/// zero, and `c − t` is the fractional part *exactly* – it is a multiple
/// of `c`'s unit in the last place and below 1 in magnitude, so it fits
/// in an `f32`. Rounding half away from zero then adds 1 when the fraction
/// is `≥ 0.5` and subtracts 1 when it is `≤ −0.5`. NaN: `as` gives 0 and
/// both comparisons are false. Only IEEE-exact operations are used, so
/// every target (soft-float Cortex-M3 included) gives the same result.
#[inline]
pub fn round_clamped(y: f32) -> i32 {
    let c = y.clamp(-257.0, 257.0);
    let t = c as i32;
    let frac = c - t as f32;
    let r = t + i32::from(frac >= 0.5) - i32::from(frac <= -0.5);
    r.clamp(-256, 256)
}

/// `Σ w_i · x_i` over an int8 weight row (stored as bytes) and the
/// zero-point-adjusted inputs `x_i ∈ [−255, 255]`, in `i32`, wrapping (never
/// reached for validated weights). Written as one contiguous reduction for
/// the vectoriser. Inputs outside `[−255, 255]` are not meaningful.
#[inline(always)]
pub fn dot(row: &[u8], x: &[i16]) -> i32 {
    // Equal-length slices and an index loop: LLVM turns this into
    // `pmaddwd` on x86-64 (i16 × i16 pairs summed into i32).
    let n = row.len().min(x.len());
    let (row, x) = (&row[..n], &x[..n]);
    let mut acc = 0i32;
    for i in 0..n {
        acc = acc.wrapping_add(i32::from(row[i] as i8) * i32::from(x[i]));
    }
    acc
}

/// [`dot`] of one row with four input vectors at once: each weight is
/// loaded and widened once for four samples. On x86-64 it runs eight
/// weights per step through SSE2 `pmaddwd`, on a Cortex-M4/M7 four
/// through the DSP extension's `SMLAD` ([`Kernel::Dsp`](super::Kernel::Dsp)),
/// elsewhere it is [`dot4_scalar`]; all give the same bits for every
/// input (see [`dot4_scalar`]).
#[inline(always)]
pub fn dot4(row: &[u8], x: [&[i16]; 4]) -> [i32; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        x86::dot4_sse2(row, x)
    }
    #[cfg(all(target_arch = "arm", l4kde_dsp))]
    {
        super::simd::arm::dot4_dsp(row, x)
    }
    #[cfg(not(any(target_arch = "x86_64", all(target_arch = "arm", l4kde_dsp))))]
    {
        dot4_scalar(row, x)
    }
}

/// The portable [`dot4`]: one loop with four `i32` accumulators. (Measured
/// with callgrind on x86-64, it executes fewer instructions than four
/// separate [`dot`]s or a widened `i16` row reused four times.)
///
/// Every order of summation gives these bits: the products of an int8
/// weight and an `i16` input are exact in `i32`, and wrapping addition is
/// associative and commutative, so a vectorised kernel that sums pairs of
/// products first (as `pmaddwd` does) agrees bit for bit.
#[inline(always)]
pub fn dot4_scalar(row: &[u8], x: [&[i16]; 4]) -> [i32; 4] {
    let n = common_len(row, x);
    let (row, x0, x1, x2, x3) = (&row[..n], &x[0][..n], &x[1][..n], &x[2][..n], &x[3][..n]);
    let mut acc = [0i32; 4];
    for i in 0..n {
        let w = i32::from(row[i] as i8);
        acc[0] = acc[0].wrapping_add(w * i32::from(x0[i]));
        acc[1] = acc[1].wrapping_add(w * i32::from(x1[i]));
        acc[2] = acc[2].wrapping_add(w * i32::from(x2[i]));
        acc[3] = acc[3].wrapping_add(w * i32::from(x3[i]));
    }
    acc
}

/// The length the four-sample kernels use: the shortest of the five slices.
#[inline(always)]
fn common_len(row: &[u8], x: [&[i16]; 4]) -> usize {
    x.iter().fold(row.len(), |n, v| n.min(v.len()))
}

/// The SSE2 kernel (SSE2 is part of the x86-64 baseline, so no runtime
/// detection is needed).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use core::arch::x86_64::{
        __m128i, _mm_add_epi32, _mm_cvtsi128_si32, _mm_loadl_epi64, _mm_loadu_si128,
        _mm_madd_epi16, _mm_setzero_si128, _mm_shuffle_epi32, _mm_srai_epi16, _mm_unpacklo_epi8,
    };

    /// [`super::dot4`] on x86-64: eight weights are sign-extended to `i16`
    /// once (`unpacklo` with themselves, then an arithmetic shift by 8) and
    /// `pmaddwd`-ed with each sample's eight inputs, which sums adjacent
    /// products into four `i32` lanes. A weight is at most 128 in
    /// magnitude, so a pair sum never reaches `2^31`: every lane is the
    /// exact wrapping sum, and the horizontal sum and the scalar tail
    /// (`n mod 8` inputs) complete it in any order with the same bits.
    #[inline(always)]
    pub(super) fn dot4_sse2(row: &[u8], x: [&[i16]; 4]) -> [i32; 4] {
        let n = super::common_len(row, x);
        let body = n - n % 8;
        let mut out = [0i32; 4];
        // SAFETY: SSE2 is always available on x86-64. Every load reads the
        // 8 bytes of `row` or 8 `i16` of an input starting at `i`, with
        // `i + 8 ≤ body ≤ n ≤` that slice's length; unaligned loads are
        // used throughout.
        unsafe {
            let mut acc = [_mm_setzero_si128(); 4];
            let mut i = 0;
            while i < body {
                let w8 = _mm_loadl_epi64(row.as_ptr().add(i).cast::<__m128i>());
                let w16 = _mm_srai_epi16(_mm_unpacklo_epi8(w8, w8), 8);
                for (a, xk) in acc.iter_mut().zip(x) {
                    let xv = _mm_loadu_si128(xk.as_ptr().add(i).cast::<__m128i>());
                    *a = _mm_add_epi32(*a, _mm_madd_epi16(w16, xv));
                }
                i += 8;
            }
            for (o, a) in out.iter_mut().zip(acc) {
                let s = _mm_add_epi32(a, _mm_shuffle_epi32(a, 0b01_00_11_10));
                let s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0b10_11_00_01));
                *o = _mm_cvtsi128_si32(s);
            }
        }
        let tail = super::dot4_scalar(
            row.get(body..n).unwrap_or(&[]),
            [
                x[0].get(body..n).unwrap_or(&[]),
                x[1].get(body..n).unwrap_or(&[]),
                x[2].get(body..n).unwrap_or(&[]),
                x[3].get(body..n).unwrap_or(&[]),
            ],
        );
        [
            out[0].wrapping_add(tail[0]),
            out[1].wrapping_add(tail[1]),
            out[2].wrapping_add(tail[2]),
            out[3].wrapping_add(tail[3]),
        ]
    }
}

/// The logistic function `1 / (1 + e^−x)` through `libm`.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-x))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HALF: i32 = 1 << 30; // M0 of the real multiplier 0.5 at shift 0

    #[test]
    fn requantize_rounds_to_nearest_ties_up() {
        // Ties go toward +∞: ±3 · 0.5 = ±1.5 → 2, −1; ±1 · 0.5 = ±0.5 → 1, 0.
        assert_eq!(requantize(3, HALF, 0), 2);
        assert_eq!(requantize(-3, HALF, 0), -1);
        assert_eq!(requantize(1, HALF, 0), 1);
        assert_eq!(requantize(-1, HALF, 0), 0);
        // Non-ties round to nearest: ±5 · 0.25 = ±1.25 → ±1; ±7 · 0.25 = ±1.75 → ±2.
        assert_eq!(requantize(5, HALF, 1), 1);
        assert_eq!(requantize(-5, HALF, 1), -1);
        assert_eq!(requantize(7, HALF, 1), 2);
        assert_eq!(requantize(-7, HALF, 1), -2);
        assert_eq!(requantize(0, i32::MAX, 0), 0);
    }

    #[test]
    fn requantize_applies_multiplier_and_shift() {
        // 0.75 = 0.75 · 2^0: M0 = 0.75 · 2^31 = 1 610 612 736; 100 · 0.75 = 75.
        let m = 1_610_612_736;
        assert_eq!(requantize(100, m, 0), 75);
        // 0.1875 = 0.75 · 2^−2: 100 · 0.1875 = 18.75 → 19; −18.75 → −19.
        assert_eq!(requantize(100, m, 2), 19);
        assert_eq!(requantize(-100, m, 2), -19);
        // 3.0 = 0.75 · 2^2 (shift −2): 100 → 300.
        assert_eq!(requantize(100, m, -2), 300);
        // 1 000 000 · 1 500 000 000 / 2^31 = 698 491.93… → 698 492.
        assert_eq!(requantize(1_000_000, 1_500_000_000, 0), 698_492);
        assert_eq!(requantize(-1_000_000, 1_500_000_000, 0), -698_492);
        // The largest shift: i32::MAX · (2^31 − 1) / 2^62 = 0.99… → 1.
        assert_eq!(requantize(i32::MAX, i32::MAX, 31), 1);
        assert_eq!(requantize(i32::MIN, i32::MAX, 31), -1);
        // Zero multiplier (a dead channel).
        assert_eq!(requantize(12345, 0, 5), 0);
        // Out-of-range shifts are clamped to [−30, 31].
        assert_eq!(requantize(100, m, 99), requantize(100, m, 31));
    }

    #[test]
    fn requantize_saturates() {
        // Multiplier ≈ 2^30 (shift −30): far beyond i32.
        assert_eq!(requantize(i32::MAX, i32::MAX, -30), i32::MAX);
        assert_eq!(requantize(i32::MIN, i32::MAX, -30), i32::MIN);
        assert_eq!(requantize(i32::MIN, i32::MIN, -30), i32::MAX);
    }

    #[test]
    fn prepared_requantisation_equals_the_reference_bit_for_bit() {
        // Random validated constants and dot products, plus the extremes of
        // every range the exactness argument of `Channel` relies on.
        let mut rng = crate::rng::Rng::seed(11);
        let dmax = 128 * 128 * 255;
        let edge = |k: u32, lo: i32, hi: i32, rng: &mut crate::rng::Rng| match k {
            0 => lo,
            1 => hi,
            _ => lo.wrapping_add(rng.below((hi as i64 - lo as i64 + 1) as u32) as i32),
        };
        for _ in 0..200_000 {
            let bias = edge(rng.below(8), -(1 << 30), 1 << 30, &mut rng);
            let m0 = match rng.below(10) {
                0 => 0,
                _ => edge(rng.below(8), 1 << 30, i32::MAX, &mut rng),
            };
            let shift = edge(rng.below(6), -30, 31, &mut rng);
            let zp = edge(rng.below(6), -128, 127, &mut rng);
            // Small dot products too, where the output is not saturated.
            let d = match rng.below(3) {
                0 => edge(rng.below(8), -dmax, dmax, &mut rng),
                _ => edge(2, -4096, 4096, &mut rng),
            };
            let relu = rng.below(2) == 0;
            let ch = Channel::new(bias, m0, shift);
            // The rounding rule literally: two floor shifts, then saturation.
            let p = i64::from(bias + d) * i64::from(m0);
            let two = ((p >> (30 + shift)) + 1) >> 1;
            let two = two.clamp(i32::MIN.into(), i32::MAX.into()) as i32;
            assert_eq!(requantize(bias + d, m0, shift), two);
            let want =
                i16::from(clamp_output(requantize(bias + d, m0, shift), zp, relu)) - zp as i16;
            assert_eq!(
                requant_act(d, &ch, Bounds::new(zp, relu)),
                want,
                "b={bias} M0={m0} shift={shift} zp={zp} relu={relu} d={d}"
            );
        }
    }

    #[test]
    fn output_clamp_adds_zero_point_and_fuses_relu() {
        assert_eq!(clamp_output(10, -128, false), -118);
        assert_eq!(clamp_output(300, 0, false), 127, "saturates high");
        assert_eq!(clamp_output(-300, 0, false), -128, "saturates low");
        // ReLU: real values below 0 (y < 0) clamp to the zero point.
        assert_eq!(clamp_output(-5, 3, true), 3);
        assert_eq!(clamp_output(-5, 3, false), -2);
        assert_eq!(clamp_output(5, 3, true), 8);
        assert_eq!(clamp_output(i32::MAX, 5, true), 127);
    }

    #[test]
    fn input_quantisation_rounds_and_clamps() {
        // (1.3 − 0.1) · 10 = 12 → 12 + 5.
        assert_eq!(quantize_input(1.3, 0.1, 10.0, 5), 17);
        // 0.25 · 2 = 0.5 → 1 (half away from zero); −0.5 → −1.
        assert_eq!(quantize_input(0.25, 0.0, 2.0, 0), 1);
        assert_eq!(quantize_input(-0.25, 0.0, 2.0, 0), -1);
        assert_eq!(quantize_input(1e9, 0.0, 1.0, 0), 127);
        assert_eq!(quantize_input(-1e9, 0.0, 1.0, -10), -128);
        assert_eq!(quantize_input(f32::NAN, 0.0, 1.0, 7), 7);
        assert_eq!(quantize_input(f32::INFINITY, 0.0, 1.0, 7), 127);
    }

    #[test]
    fn dot_products_use_signed_weights() {
        // Bytes 0xff, 0x80 are −1, −128.
        let row = [2u8, 0xff, 0x80, 127];
        let x = [3i16, 4, 1, -2];
        // 6 − 4 − 128 − 254 = −380.
        assert_eq!(dot(&row, &x), -380);
        let y = [1i16, 1, 1, 1];
        let z = [0i16; 4];
        let w = [-255i16, 255, -255, 255];
        assert_eq!(
            dot4(&row, [&x, &y, &z, &w]),
            [-380, 2 - 1 - 128 + 127, 0, -510 - 255 + 32640 + 32385]
        );
    }

    #[test]
    fn dot4_equals_the_scalar_kernel_on_random_inputs() {
        // Every length up to 40 (body and tail of the vector kernel), full
        // ranges of weights and inputs, including `i16` inputs beyond the
        // meaningful [−255, 255], and unequal slice lengths.
        let mut rng = crate::rng::Rng::seed(3);
        let mut row = [0u8; 48];
        let mut xs = [[0i16; 48]; 4];
        for n in 0..=40 {
            for round in 0..50 {
                for w in row.iter_mut() {
                    *w = rng.below(256) as u8;
                }
                for v in xs.iter_mut().flatten() {
                    *v = if round % 5 == 0 {
                        (rng.below(65536) as i32 - 32768) as i16
                    } else {
                        rng.below(511) as i16 - 255
                    };
                }
                let extra = (round % 3) as usize;
                let x = [&xs[0][..n], &xs[1][..n + extra], &xs[2][..n], &xs[3][..n]];
                let want = dot4_scalar(&row[..n + extra], x);
                assert_eq!(dot4(&row[..n + extra], x), want, "n={n}");
                for (k, xk) in x.iter().enumerate() {
                    assert_eq!(want[k], dot(&row[..n], &xk[..n]), "n={n}");
                }
            }
        }
    }

    /// The first form of the input rounding, which `round_clamped` replaces.
    fn round_clamped_libm(y: f32) -> i32 {
        libm::roundf(y).clamp(-256.0, 256.0) as i32
    }

    #[test]
    fn fast_rounding_equals_libm_roundf() {
        // Every half-integer and its neighbours in the clamped range, the
        // specials, and a stride through all bit patterns (the exhaustive
        // check is `every_f32_rounds_like_libm_roundf`).
        let mut ys = [0.0f32; 3 * 1201];
        for (k, y) in (-600..=600).zip(ys.chunks_exact_mut(3)) {
            let h = k as f32 * 0.5;
            y[0] = h;
            y[1] = f32::from_bits(h.to_bits() + 1);
            y[2] = f32::from_bits(h.to_bits().wrapping_sub(1));
        }
        let specials = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            f32::MIN_POSITIVE,
        ];
        for &y in ys.iter().chain(&specials) {
            assert_eq!(round_clamped(y), round_clamped_libm(y), "{y:e}");
        }
        for bits in (0..u32::MAX).step_by(4093) {
            let y = f32::from_bits(bits);
            assert_eq!(round_clamped(y), round_clamped_libm(y), "{bits:#x}");
        }
    }

    #[test]
    #[ignore = "all 2^32 f32 values: run with --release -- --ignored"]
    fn every_f32_rounds_like_libm_roundf() {
        for bits in 0..=u32::MAX {
            let y = f32::from_bits(bits);
            assert_eq!(round_clamped(y), round_clamped_libm(y), "{bits:#x}");
        }
    }

    #[test]
    fn sigmoid_values() {
        assert_eq!(sigmoid(0.0), 0.5);
        assert!((sigmoid(2.0) - 0.880_797).abs() < 1e-6);
        assert_eq!(sigmoid(-200.0), 0.0);
        assert_eq!(sigmoid(200.0), 1.0);
    }
}
