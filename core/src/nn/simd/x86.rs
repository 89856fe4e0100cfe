//! The x86-64 SIMD kernels: one generic forward pass over the prepared
//! layout ([`plan`](super::plan)), instantiated for 256- and 512-bit
//! vectors and for the two activation formats, each behind a
//! `#[target_feature]` entry point that is only called after
//! [`cpu::supports`](super::cpu::supports) said yes.
//!
//! ## Safety contract
//!
//! The methods of [`Isa`] and the generic functions here are `unsafe fn`s
//! with two requirements: the CPU has the target features of the `Isa`
//! in use (every entry point checks [`cpu::supports`](super::cpu::supports)
//! first), and every pointer points to at least one vector (`LANES` words)
//! of initialised memory. The second holds by construction of
//! [`Prepared`]: every offset was allocated inside its fixed word array,
//! with whole vectors, and activation buffers are `ACT_WORDS`-word stack
//! arrays that no layer reads or writes past (see `plan`).

use super::cpu;
use super::plan::{Prepared, ACT_WORDS, CONSTS, K, ME, MO, RE, RO, SE, SO, W};
use super::Kernel;
use crate::nn::features::MAX_FEATURES;
#[cfg(doc)]
use crate::nn::kernel::quantize_input;
use crate::nn::mlp::FeatureVec;
use core::arch::x86_64::*;

/// Activations as `u16` pairs, multiply-added with `vpmaddwd`.
const PAIR: u8 = 0;
/// Activations as `u8` quads, multiply-added with `vpdpbusd`.
const VNNI: u8 = 1;
/// The `u8` quad layout with `vpdpbusd` emulated by two `vpmaddwd` (for
/// testing the VNNI layout on CPUs without VNNI).
const EMULATED: u8 = 2;

/// The vector operations the forward pass needs. All are exact integer
/// operations; see the module's safety contract.
trait Isa {
    /// One vector.
    type V: Copy;
    /// `i32` lanes per vector.
    const LANES: usize;
    /// Whether activations are `u8` quads (else `u16` pairs).
    const QUAD: bool;
    unsafe fn zero() -> Self::V;
    /// Loads `LANES` words (unaligned).
    unsafe fn load(p: *const u32) -> Self::V;
    /// Broadcasts one word.
    unsafe fn splat(p: *const u32) -> Self::V;
    /// `acc + Σ` of the products of the activation fields of `a` and the
    /// weight fields of `w`, per `i32` lane, wrapping.
    unsafe fn dot(acc: Self::V, a: Self::V, w: Self::V) -> Self::V;
    /// `min(max(v, 0), w)` per signed `i32` lane.
    unsafe fn clamp(v: Self::V, w: Self::V) -> Self::V;
    /// Each 64-bit lane shifted right by 32 (the odd `i32` lane moves down).
    unsafe fn odd(v: Self::V) -> Self::V;
    /// The low words of each 64-bit lane multiplied, unsigned, to 64 bits.
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn add64(a: Self::V, b: Self::V) -> Self::V;
    /// Logical right shift of each 64-bit lane by the lane of `s`.
    unsafe fn srlv(a: Self::V, s: Self::V) -> Self::V;
    /// `acc | (x & m)`.
    unsafe fn merge(acc: Self::V, x: Self::V, m: Self::V) -> Self::V;
    /// `lo | hi << 32` per 64-bit lane.
    unsafe fn high(lo: Self::V, hi: Self::V) -> Self::V;
    /// Adds per activation field (bytes or 16-bit words; never carries).
    unsafe fn add_fields(v: Self::V, a: Self::V) -> Self::V;
    unsafe fn set64(x: u64) -> Self::V;
    unsafe fn store(p: *mut u32, v: Self::V);
    /// Stores the low word of each 64-bit lane: `LANES / 2` words.
    unsafe fn store_half(p: *mut u32, v: Self::V);
    /// The wrapping sum of the `i32` lanes.
    unsafe fn hsum(v: Self::V) -> i32;
    /// Quantises all [`MAX_FEATURES`] features of `x` into `u = code + 128`
    /// fields packed in order at `dst` (8 words of pairs or 4 of quads),
    /// bit for bit [`quantize_input`] (`round_clamped`'s argument, lane by
    /// lane).
    unsafe fn quantize(inp: &Input<'_>, x: &FeatureVec, dst: *mut u32);
}

/// 512-bit vectors (AVX-512F/BW, and VNNI for [`VNNI`]).
struct Zmm<const F: u8>;

impl<const F: u8> Isa for Zmm<F> {
    type V = __m512i;
    const LANES: usize = 16;
    const QUAD: bool = F != PAIR;
    #[inline(always)]
    unsafe fn zero() -> __m512i {
        _mm512_setzero_si512()
    }
    #[inline(always)]
    unsafe fn load(p: *const u32) -> __m512i {
        _mm512_loadu_si512(p.cast())
    }
    #[inline(always)]
    unsafe fn splat(p: *const u32) -> __m512i {
        _mm512_set1_epi32(p.read() as i32)
    }
    #[inline(always)]
    unsafe fn dot(acc: __m512i, a: __m512i, w: __m512i) -> __m512i {
        match F {
            PAIR => _mm512_add_epi32(acc, _mm512_madd_epi16(a, w)),
            VNNI => _mm512_dpbusd_epi32(acc, a, w),
            _ => {
                // u8 × s8 quads as two u16 × s16 pair products: exact.
                let mask = _mm512_set1_epi16(0xff);
                let a_even = _mm512_and_si512(a, mask);
                let a_odd = _mm512_srli_epi16::<8>(a);
                let w_even = _mm512_srai_epi16::<8>(_mm512_slli_epi16::<8>(w));
                let w_odd = _mm512_srai_epi16::<8>(w);
                let s = _mm512_add_epi32(
                    _mm512_madd_epi16(a_even, w_even),
                    _mm512_madd_epi16(a_odd, w_odd),
                );
                _mm512_add_epi32(acc, s)
            }
        }
    }
    #[inline(always)]
    unsafe fn clamp(v: __m512i, w: __m512i) -> __m512i {
        _mm512_min_epi32(_mm512_max_epi32(v, _mm512_setzero_si512()), w)
    }
    #[inline(always)]
    unsafe fn odd(v: __m512i) -> __m512i {
        _mm512_srli_epi64::<32>(v)
    }
    #[inline(always)]
    unsafe fn mul(a: __m512i, b: __m512i) -> __m512i {
        _mm512_mul_epu32(a, b)
    }
    #[inline(always)]
    unsafe fn add64(a: __m512i, b: __m512i) -> __m512i {
        _mm512_add_epi64(a, b)
    }
    #[inline(always)]
    unsafe fn srlv(a: __m512i, s: __m512i) -> __m512i {
        _mm512_srlv_epi64(a, s)
    }
    #[inline(always)]
    unsafe fn merge(acc: __m512i, x: __m512i, m: __m512i) -> __m512i {
        // Truth table of a | (b & c) over (a, b, c) = (0xf0, 0xcc, 0xaa).
        _mm512_ternarylogic_epi64::<0xf8>(acc, x, m)
    }
    #[inline(always)]
    unsafe fn high(lo: __m512i, hi: __m512i) -> __m512i {
        _mm512_or_si512(lo, _mm512_slli_epi64::<32>(hi))
    }
    #[inline(always)]
    unsafe fn add_fields(v: __m512i, a: __m512i) -> __m512i {
        if Self::QUAD {
            _mm512_add_epi8(v, a)
        } else {
            _mm512_add_epi16(v, a)
        }
    }
    #[inline(always)]
    unsafe fn set64(x: u64) -> __m512i {
        _mm512_set1_epi64(x as i64)
    }
    #[inline(always)]
    unsafe fn store(p: *mut u32, v: __m512i) {
        _mm512_storeu_si512(p.cast(), v)
    }
    #[inline(always)]
    unsafe fn store_half(p: *mut u32, v: __m512i) {
        _mm256_storeu_si256(p.cast(), _mm512_cvtepi64_epi32(v))
    }
    #[inline(always)]
    unsafe fn hsum(v: __m512i) -> i32 {
        _mm512_reduce_add_epi32(v)
    }
    #[inline(always)]
    unsafe fn quantize(inp: &Input<'_>, x: &FeatureVec, dst: *mut u32) {
        let y = _mm512_mul_ps(
            _mm512_sub_ps(
                _mm512_loadu_ps(x.as_ptr()),
                _mm512_loadu_ps(inp.offset.as_ptr()),
            ),
            _mm512_loadu_ps(inp.factor.as_ptr()),
        );
        // `round_clamped`, lane by lane: NaN → 0, clamp to ±257, truncate,
        // then ±1 where the exact fraction reaches ±0.5.
        let ordered = _mm512_cmp_ps_mask::<_CMP_ORD_Q>(y, y);
        let c = _mm512_min_ps(
            _mm512_max_ps(y, _mm512_set1_ps(-257.0)),
            _mm512_set1_ps(257.0),
        );
        let c = _mm512_maskz_mov_ps(ordered, c);
        let t = _mm512_cvttps_epi32(c);
        let frac = _mm512_sub_ps(c, _mm512_cvtepi32_ps(t));
        let up = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(frac, _mm512_set1_ps(0.5));
        let down = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(frac, _mm512_set1_ps(-0.5));
        let one = _mm512_set1_epi32(1);
        let r = _mm512_mask_sub_epi32(_mm512_mask_add_epi32(t, up, t, one), down, t, one);
        let r = _mm512_min_epi32(
            _mm512_max_epi32(r, _mm512_set1_epi32(-256)),
            _mm512_set1_epi32(256),
        );
        let q = _mm512_add_epi32(r, _mm512_set1_epi32(inp.zp));
        let q = _mm512_min_epi32(
            _mm512_max_epi32(q, _mm512_set1_epi32(-128)),
            _mm512_set1_epi32(127),
        );
        let u = _mm512_add_epi32(q, _mm512_set1_epi32(128));
        if Self::QUAD {
            _mm_storeu_si128(dst.cast(), _mm512_cvtepi32_epi8(u));
        } else {
            _mm256_storeu_si256(dst.cast(), _mm512_cvtepi32_epi16(u));
        }
    }
}

/// 256-bit vectors (AVX2, and AVX-VNNI for [`VNNI`]).
struct Ymm<const F: u8>;

impl<const F: u8> Isa for Ymm<F> {
    type V = __m256i;
    const LANES: usize = 8;
    const QUAD: bool = F != PAIR;
    #[inline(always)]
    unsafe fn zero() -> __m256i {
        _mm256_setzero_si256()
    }
    #[inline(always)]
    unsafe fn load(p: *const u32) -> __m256i {
        _mm256_loadu_si256(p.cast())
    }
    #[inline(always)]
    unsafe fn splat(p: *const u32) -> __m256i {
        _mm256_set1_epi32(p.read() as i32)
    }
    #[inline(always)]
    unsafe fn dot(acc: __m256i, a: __m256i, w: __m256i) -> __m256i {
        match F {
            PAIR => _mm256_add_epi32(acc, _mm256_madd_epi16(a, w)),
            VNNI => _mm256_dpbusd_avx_epi32(acc, a, w),
            _ => {
                let mask = _mm256_set1_epi16(0xff);
                let a_even = _mm256_and_si256(a, mask);
                let a_odd = _mm256_srli_epi16::<8>(a);
                let w_even = _mm256_srai_epi16::<8>(_mm256_slli_epi16::<8>(w));
                let w_odd = _mm256_srai_epi16::<8>(w);
                let s = _mm256_add_epi32(
                    _mm256_madd_epi16(a_even, w_even),
                    _mm256_madd_epi16(a_odd, w_odd),
                );
                _mm256_add_epi32(acc, s)
            }
        }
    }
    #[inline(always)]
    unsafe fn clamp(v: __m256i, w: __m256i) -> __m256i {
        _mm256_min_epi32(_mm256_max_epi32(v, _mm256_setzero_si256()), w)
    }
    #[inline(always)]
    unsafe fn odd(v: __m256i) -> __m256i {
        _mm256_srli_epi64::<32>(v)
    }
    #[inline(always)]
    unsafe fn mul(a: __m256i, b: __m256i) -> __m256i {
        _mm256_mul_epu32(a, b)
    }
    #[inline(always)]
    unsafe fn add64(a: __m256i, b: __m256i) -> __m256i {
        _mm256_add_epi64(a, b)
    }
    #[inline(always)]
    unsafe fn srlv(a: __m256i, s: __m256i) -> __m256i {
        _mm256_srlv_epi64(a, s)
    }
    #[inline(always)]
    unsafe fn merge(acc: __m256i, x: __m256i, m: __m256i) -> __m256i {
        _mm256_or_si256(acc, _mm256_and_si256(x, m))
    }
    #[inline(always)]
    unsafe fn high(lo: __m256i, hi: __m256i) -> __m256i {
        _mm256_or_si256(lo, _mm256_slli_epi64::<32>(hi))
    }
    #[inline(always)]
    unsafe fn add_fields(v: __m256i, a: __m256i) -> __m256i {
        if Self::QUAD {
            _mm256_add_epi8(v, a)
        } else {
            _mm256_add_epi16(v, a)
        }
    }
    #[inline(always)]
    unsafe fn set64(x: u64) -> __m256i {
        _mm256_set1_epi64x(x as i64)
    }
    #[inline(always)]
    unsafe fn store(p: *mut u32, v: __m256i) {
        _mm256_storeu_si256(p.cast(), v)
    }
    #[inline(always)]
    unsafe fn store_half(p: *mut u32, v: __m256i) {
        let low = _mm256_permutevar8x32_epi32(v, _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6));
        _mm_storeu_si128(p.cast(), _mm256_castsi256_si128(low))
    }
    #[inline(always)]
    unsafe fn hsum(v: __m256i) -> i32 {
        let s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
        _mm_cvtsi128_si32(s)
    }
    #[inline(always)]
    unsafe fn quantize(inp: &Input<'_>, x: &FeatureVec, dst: *mut u32) {
        let (lo, hi) = (quantize8(inp, x, 0), quantize8(inp, x, 8));
        // Values are in [0, 255]: the unsigned saturating packs are exact;
        // the 64-bit permutes undo their per-128-bit-lane interleaving.
        let w = _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi32(lo, hi));
        if Self::QUAD {
            let b = _mm256_permute4x64_epi64::<0b10_00_10_00>(_mm256_packus_epi16(w, w));
            _mm_storeu_si128(dst.cast(), _mm256_castsi256_si128(b));
        } else {
            _mm256_storeu_si256(dst.cast(), w);
        }
    }
}

/// Features `k..k + 8` of `x` quantised to `u = code + 128` in `i32`
/// lanes (AVX), as `Zmm::quantize` does for 16, with compare masks as
/// lanes of −1.
#[inline(always)]
unsafe fn quantize8(inp: &Input<'_>, x: &FeatureVec, k: usize) -> __m256i {
    let y = _mm256_mul_ps(
        _mm256_sub_ps(
            _mm256_loadu_ps(x.as_ptr().add(k)),
            _mm256_loadu_ps(inp.offset.as_ptr().add(k)),
        ),
        _mm256_loadu_ps(inp.factor.as_ptr().add(k)),
    );
    // As in `Zmm::quantize`, with compare masks as lanes of −1.
    let ordered = _mm256_cmp_ps::<_CMP_ORD_Q>(y, y);
    let c = _mm256_min_ps(
        _mm256_max_ps(y, _mm256_set1_ps(-257.0)),
        _mm256_set1_ps(257.0),
    );
    let c = _mm256_and_ps(ordered, c);
    let t = _mm256_cvttps_epi32(c);
    let frac = _mm256_sub_ps(c, _mm256_cvtepi32_ps(t));
    let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(frac, _mm256_set1_ps(0.5)));
    let down = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(frac, _mm256_set1_ps(-0.5)));
    let r = _mm256_add_epi32(_mm256_sub_epi32(t, up), down);
    let r = _mm256_min_epi32(
        _mm256_max_epi32(r, _mm256_set1_epi32(-256)),
        _mm256_set1_epi32(256),
    );
    let q = _mm256_add_epi32(r, _mm256_set1_epi32(inp.zp));
    let q = _mm256_min_epi32(
        _mm256_max_epi32(q, _mm256_set1_epi32(-128)),
        _mm256_set1_epi32(127),
    );
    _mm256_add_epi32(q, _mm256_set1_epi32(128))
}

/// The input quantisation of a network: what [`run`] needs beside the
/// layout.
pub(crate) struct Input<'q> {
    /// Per feature, the offset subtracted first.
    pub offset: &'q [f32; MAX_FEATURES],
    /// Per feature, `input_scale / s_x`.
    pub factor: &'q [f32; MAX_FEATURES],
    /// The input zero point.
    pub zp: i32,
}

type Act = [u32; ACT_WORDS];

/// One group of `NB` output blocks of one hidden layer for `T` samples:
/// the multiply-adds over the `in_words` input words, then the vector
/// requantisation of each block and the packing of the group's fields into
/// one stored vector (half a vector when `half`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn group<I: Isa, const T: usize, const NB: usize>(
    w: *const u32,
    c: *const u32,
    add: *const u32,
    in_words: usize,
    src: [*const u32; T],
    dst: [*mut u32; T],
    half: bool,
) {
    let l = I::LANES;
    let mut start = [[I::zero(); NB]; T];
    for bb in 0..NB {
        let k = I::load(c.add((bb * CONSTS + K) * l));
        for a in start.iter_mut() {
            a[bb] = k;
        }
    }
    let acc = multiply_add::<I, T, NB>(start, w, in_words, &src);
    let bits = if I::QUAD { 8 } else { 16 };
    let field = (1u64 << bits) - 1;
    // Blocks per word of a 64-bit lane: 1 for pairs, 2 for quads.
    let per_half = if I::QUAD { 2 } else { 1 };
    let adds = I::load(add);
    let mut consts = [[I::zero(); CONSTS]; NB];
    for (bb, cs) in consts.iter_mut().enumerate() {
        for (v, cv) in cs.iter_mut().enumerate() {
            *cv = I::load(c.add((bb * CONSTS + v) * l));
        }
    }
    for (a, &d) in acc.iter().zip(&dst) {
        let (mut lo, mut hi) = (I::zero(), I::zero());
        for (bb, cs) in consts.iter().enumerate() {
            let fb = bb % per_half;
            let e = I::clamp(a[bb], cs[W]);
            let even = I::srlv(I::add64(I::mul(e, cs[ME]), cs[RE]), cs[SE]);
            let odd = I::srlv(I::add64(I::mul(I::odd(e), cs[MO]), cs[RO]), cs[SO]);
            let m_odd = I::set64(field << ((2 * fb + 1) * bits));
            let part = if !half && bb >= per_half {
                &mut hi
            } else {
                &mut lo
            };
            *part = if fb == 0 {
                // The even field sits at bit 0 and has no bits above it.
                I::merge(even, odd, m_odd)
            } else {
                let m_even = I::set64(field << (2 * fb * bits));
                I::merge(I::merge(*part, even, m_even), odd, m_odd)
            };
        }
        let v = if half { lo } else { I::high(lo, hi) };
        let v = I::add_fields(v, adds);
        if half {
            I::store_half(d, v);
        } else {
            I::store(d, v);
        }
    }
}

/// The multiply-adds of [`group`]: `acc` plus, per sample and block, the
/// products of the sample's `in_words` input words with the block's
/// weight vectors (laid out block after block for each input word).
///
/// The accumulators go in and out by value: written as an array updated
/// in place, LLVM kept them in registers but also stored all `T × NB` of
/// them to the stack on every input word (the loads through the raw input
/// and weight pointers kept it from proving the stores dead), which on a
/// Zen 1 core cost as much as the multiply-adds.
#[inline(always)]
unsafe fn multiply_add<I: Isa, const T: usize, const NB: usize>(
    acc: [[I::V; NB]; T],
    w: *const u32,
    in_words: usize,
    src: &[*const u32; T],
) -> [[I::V; NB]; T] {
    let l = I::LANES;
    let mut acc = acc;
    let mut wp = w;
    for kw in 0..in_words {
        let mut x = [I::zero(); T];
        for t in 0..T {
            x[t] = I::splat(src[t].add(kw));
        }
        let mut next = acc;
        for bb in 0..NB {
            let wv = I::load(wp.add(bb * l));
            for t in 0..T {
                next[t][bb] = I::dot(acc[t][bb], x[t], wv);
            }
        }
        acc = next;
        wp = wp.add(NB * l);
    }
    acc
}

/// All layers for `T` samples whose inputs are quantised in `cur`; the
/// last layers' accumulators.
#[inline(always)]
unsafe fn forward<I: Isa, const T: usize>(
    p: &Prepared,
    cur: &mut [Act; T],
    nxt: &mut [Act; T],
) -> [i32; T] {
    let base = p.words.0.as_ptr();
    let l = I::LANES;
    let g = if I::QUAD { 4 } else { 2 };
    let (mut a, mut b) = (cur, nxt);
    for lp in p.hidden.iter().take(p.n_hidden) {
        let mut src = [core::ptr::null::<u32>(); T];
        for (s, at) in src.iter_mut().zip(a.iter()) {
            *s = at.as_ptr();
        }
        let (mut w, mut c, mut add) =
            (base.add(lp.weights), base.add(lp.consts), base.add(lp.adds));
        let mut out = 0;
        let mut b0 = 0;
        while b0 < lp.blocks {
            let (run, half) = p.shape.run((lp.blocks - b0).min(g));
            let mut dst = [core::ptr::null_mut::<u32>(); T];
            for (d, bt) in dst.iter_mut().zip(b.iter_mut()) {
                *d = bt.as_mut_ptr().add(out);
            }
            match run {
                1 => group::<I, T, 1>(w, c, add, lp.in_words, src, dst, half),
                2 => group::<I, T, 2>(w, c, add, lp.in_words, src, dst, half),
                _ if I::QUAD => group::<I, T, 4>(w, c, add, lp.in_words, src, dst, half),
                _ => {}
            }
            w = w.add(lp.in_words * run * l);
            c = c.add(run * CONSTS * l);
            add = add.add(l);
            out += if half { l / 2 } else { l };
            b0 += g;
        }
        core::mem::swap(&mut a, &mut b);
    }
    let wl = base.add(p.last.weights);
    let vectors = p.last.in_words.div_ceil(l);
    let mut out = [0i32; T];
    for (o, at) in out.iter_mut().zip(a.iter()) {
        let mut acc = I::zero();
        for v in 0..vectors {
            acc = I::dot(acc, I::load(at.as_ptr().add(v * l)), I::load(wl.add(v * l)));
        }
        *o = I::hsum(acc).wrapping_add(p.last.k);
    }
    out
}

/// Runs the samples of `xs` from index `first` on in tiles of `T`,
/// through `emit`; returns the index of the first sample left over (fewer
/// than `T`).
#[inline(always)]
unsafe fn tiles<I: Isa, const T: usize>(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    first: usize,
    emit: &mut impl FnMut(usize, i32),
) -> usize {
    let mut cur = [[0u32; ACT_WORDS]; T];
    let mut nxt = [[0u32; ACT_WORDS]; T];
    let mut i = first;
    for tile in xs.get(first..).unwrap_or(&[]).chunks_exact(T) {
        for (x, c) in tile.iter().zip(cur.iter_mut()) {
            I::quantize(inp, x, c.as_mut_ptr());
        }
        for acc in forward::<I, T>(p, &mut cur, &mut nxt) {
            emit(i, acc);
            i += 1;
        }
    }
    i
}

/// The accumulators of every sample of `xs`, through `emit(index, acc)`:
/// tiles of 4 samples (each weight vector loaded once for all four), then
/// single samples. (A tile of 2 before the singles saved 1–2 % of the
/// instructions of batches of 6 and 7, and nothing in a planner's run.) Tiles of 8 were slower on both vector widths: on an
/// AMD EPYC with AVX-512 VNNI the embedded Dubins network took 108–143 ns
/// per candidate in batches of 32 with tiles of 8 and 63–69 ns with tiles
/// of 4 (`cargo bench -p l4kde --bench nn`, four alternating runs each;
/// the AVX-512BW kernel 191 against 115–132 ns). Register pressure is the
/// likely cause (8 samples' accumulators beside the requantisation
/// constants exceed the 32 vector registers); that machine has no
/// hardware counters to confirm it.
#[inline(always)]
unsafe fn run<I: Isa>(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    emit: &mut impl FnMut(usize, i32),
) {
    let i = tiles::<I, 4>(p, inp, xs, 0, emit);
    tiles::<I, 1>(p, inp, xs, i, emit);
}

/// # Safety
/// The CPU supports AVX-512F and AVX-512BW.
#[target_feature(enable = "avx512f,avx512bw")]
unsafe fn run_avx512<const F: u8>(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    emit: &mut impl FnMut(usize, i32),
) {
    run::<Zmm<F>>(p, inp, xs, emit)
}

/// # Safety
/// The CPU supports AVX-512F, AVX-512BW and AVX-512 VNNI.
#[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
unsafe fn run_avx512vnni(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    emit: &mut impl FnMut(usize, i32),
) {
    run::<Zmm<VNNI>>(p, inp, xs, emit)
}

/// # Safety
/// The CPU supports AVX2.
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<const F: u8>(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    emit: &mut impl FnMut(usize, i32),
) {
    run::<Ymm<F>>(p, inp, xs, emit)
}

/// # Safety
/// The CPU supports AVX2 and AVX-VNNI.
#[target_feature(enable = "avx2,avxvnni")]
unsafe fn run_avxvnni(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    emit: &mut impl FnMut(usize, i32),
) {
    run::<Ymm<VNNI>>(p, inp, xs, emit)
}

/// Runs the prepared SIMD kernel `p.kernel` on `xs`, calling
/// `emit(i, acc)` with the last layer's accumulator of each sample.
/// Returns `false` (and emits nothing) if `p` holds no SIMD layout or this
/// CPU cannot run its kernel.
pub(crate) fn accumulate(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    mut emit: impl FnMut(usize, i32),
) -> bool {
    if !cpu::supports(p.kernel) {
        return false;
    }
    let e = &mut emit;
    match p.kernel {
        // SAFETY (all four): `cpu::supports` confirmed the kernel's target
        // features just above, and `p` is a layout built for this kernel
        // (`Prepared::prepare` sets `kernel` only on success), so every
        // offset the forward pass reads is inside `p.words`.
        Kernel::Avx512 => unsafe { run_avx512::<PAIR>(p, inp, xs, e) },
        Kernel::Avx512Vnni => unsafe { run_avx512vnni(p, inp, xs, e) },
        Kernel::Avx2 => unsafe { run_avx2::<PAIR>(p, inp, xs, e) },
        Kernel::AvxVnni => unsafe { run_avxvnni(p, inp, xs, e) },
        Kernel::Scalar | Kernel::Sse2 | Kernel::Dsp => return false,
    }
    true
}

/// Runs the `u8`-quad layout of a VNNI kernel (`p.kernel` is
/// [`Kernel::Avx512Vnni`] or [`Kernel::AvxVnni`]) with `vpdpbusd`
/// emulated by AVX-512BW or AVX2 instructions, for testing that layout on
/// CPUs without VNNI. Returns `false` if `p` is not such a layout or the
/// CPU lacks AVX-512BW (for the 512-bit layout) or AVX2.
pub(crate) fn accumulate_emulated(
    p: &Prepared,
    inp: &Input<'_>,
    xs: &[FeatureVec],
    mut emit: impl FnMut(usize, i32),
) -> bool {
    let e = &mut emit;
    match p.kernel {
        Kernel::Avx512Vnni if cpu::supports(Kernel::Avx512) => {
            // SAFETY: AVX-512F/BW confirmed just above; `p` is a layout for
            // the 512-bit quad format, which `Zmm<EMULATED>` reads.
            unsafe { run_avx512::<EMULATED>(p, inp, xs, e) }
        }
        Kernel::AvxVnni if cpu::supports(Kernel::Avx2) => {
            // SAFETY: AVX2 confirmed just above; `p` is a layout for the
            // 256-bit quad format, which `Ymm<EMULATED>` reads.
            unsafe { run_avx2::<EMULATED>(p, inp, xs, e) }
        }
        _ => return false,
    }
    true
}
