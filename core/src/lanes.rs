//! Arithmetic written once for one `f32` and for four at a time.
//!
//! The lower bounds that prune node selection run for every tree node a
//! search looks at. Written against [`Lanes`], a bound is one generic
//! function: instantiated with `f32` it is the scalar bound every caller
//! sees, instantiated with [`F32x4`] it bounds four nodes per instruction
//! (SSE2 on x86-64, the baseline of every such CPU). Both give the same
//! bits for every input, NaN and infinities included, because every
//! operation of the trait is defined by its exact IEEE result:
//!
//! * `+ − × ÷` and [`Lanes::sqrt`] are correctly rounded (IEEE 754), in
//!   scalar and vector instructions alike;
//! * [`Lanes::max`] and [`Lanes::min`] are defined as `if a > b { a } else { b }`
//!   and `if a < b { a } else { b }` — the second operand whenever a NaN is
//!   involved or the two compare equal — which is exactly what `maxps` and
//!   `minps` compute (not `f32::max`, which prefers the number to a NaN);
//! * comparisons give lane masks, [`Lanes::select`] picks per lane.
//!
//! No operation is fused (no `a·b + c` in one rounding), so the order of
//! evaluation written in the generic code is the order on every target. On
//! targets without the SSE2 implementation [`F32x4`] is four scalars, so a
//! Cortex-M computes the same bits as the host, only one lane at a time.
//!
//! On x86-64 CPUs with AVX2 (detected once with `cpuid`, see
//! [`crate::nn::simd`]) the Dubins node bound, the hottest of them, runs
//! eight lanes per instruction (`F32x8`, crate-internal), and on CPUs
//! with AVX-512 sixteen (`F32x16`, masks in opmask registers): the same
//! operations on wider registers, so the same bits again. On an AMD Zen 5
//! EPYC, whose 512-bit units are full width, sixteen lanes took 8.6 % off
//! the wall time of learned RRT on the parking pocket at Ω = 0.5 and 6.6 %
//! on the trailer's walls (`scripts/ab-wall.sh`, 20 seeds × 3, the same
//! trees), where the node bound was 27 % and 17 % of it (`perf`); a group
//! of more than sixteen poses there runs on two such registers at once
//! (`Twice`), two independent chains of instructions, which took another
//! 4–6 % off the car's learned runs. Its operations
//! are inlined into one `#[target_feature(enable = "avx2")]` function
//! each; the generic code they run in therefore avoids closures, which
//! would be compiled as separate functions without AVX and call every
//! intrinsic out of line. On a 128-bit FPU (AMD Zen 1, which splits each
//! 256-bit operation in two) this saves instructions, not time. Only on
//! x86-64 are those helpers `#[inline(always)]`: on a Cortex-M, where
//! [`F32x4`] is four scalars, forcing them inline grew the Cortex-M3
//! image by 14 KB, past its 256 KB of flash.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// The four arithmetic operators of a register type `$t(reg)`, each one
/// intrinsic (`$add`, `$sub`, `$mul`, `$div`) inlined into its caller.
#[cfg(target_arch = "x86_64")]
macro_rules! register_arithmetic {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        register_arithmetic!(@op $t, Add, add, $add);
        register_arithmetic!(@op $t, Sub, sub, $sub);
        register_arithmetic!(@op $t, Mul, mul, $mul);
        register_arithmetic!(@op $t, Div, div, $div);
    };
    (@op $t:ident, $tr:ident, $f:ident, $op:ident) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                // SAFETY: see the type's safety note: only reached on
                // CPUs with the intrinsic's target feature.
                $t(unsafe { $op(self.0, o.0) })
            }
        }
    };
}

/// [`Packed`] for a register type `$t(reg)` of `$n` lanes, loaded and
/// stored with the unaligned intrinsics `$load` and `$store`.
#[cfg(target_arch = "x86_64")]
macro_rules! register_packed {
    ($t:ident, $n:literal, $load:ident, $store:ident) => {
        // SAFETY: see the type's safety note (only reached on CPUs with
        // the intrinsics' target feature); loads and stores touch exactly
        // the `$n` elements of the arrays passed.
        impl Packed for $t {
            const WIDTH: usize = $n;
            type Array = [f32; $n];
            #[inline(always)]
            fn array(v: f32) -> [f32; $n] {
                [v; $n]
            }
            #[inline(always)]
            fn load(a: &[f32; $n]) -> Self {
                $t(unsafe { $load(a.as_ptr()) })
            }
            #[inline(always)]
            fn store(self) -> [f32; $n] {
                let mut a = [0.0f32; $n];
                unsafe { $store(a.as_mut_ptr(), self.0) };
                a
            }
        }
    };
}

/// [`Packed`] for [`Twice`] of a register type `$t` of `$n` lanes: one
/// array of `2·$n` (`$w`), elements `0..$n` in the first register and
/// `$n..$w` in the second.
#[cfg(target_arch = "x86_64")]
macro_rules! twice_packed {
    ($t:ident, $n:literal, $w:literal, $load:ident, $store:ident) => {
        // SAFETY: as for `register_packed!`; each load and store touches
        // `$n` elements from 0 or from `$n` of the `$w` passed.
        impl Packed for Twice<$t> {
            const WIDTH: usize = $w;
            type Array = [f32; $w];
            #[inline(always)]
            fn array(v: f32) -> [f32; $w] {
                [v; $w]
            }
            #[inline(always)]
            fn load(a: &[f32; $w]) -> Self {
                let p = a.as_ptr();
                unsafe { Twice($t($load(p)), $t($load(p.add($n)))) }
            }
            #[inline(always)]
            fn store(self) -> [f32; $w] {
                let mut a = [0.0f32; $w];
                let p = a.as_mut_ptr();
                unsafe {
                    $store(p, (self.0).0);
                    $store(p.add($n), (self.1).0);
                }
                a
            }
        }
    };
}

/// The [`Lanes`] methods that the AVX and AVX-512 types share in form:
/// `splat`, `sqrt`, `max`, `min` (one intrinsic each) and the five
/// comparisons through the predicate-taking `$cmp` (`vcmpps`, into a
/// vector mask or an opmask). The ordered, signalling predicates are
/// those of `cmpltps` and friends; which exception they raise does not
/// change the mask. `vmaxps dst, a, b` gives `a > b ? a : b`, as `maxps`
/// (and `vminps` likewise), in every encoding.
#[cfg(target_arch = "x86_64")]
macro_rules! register_lanes_common {
    ($t:ident, $mask:ty, $set1:ident, $sqrt:ident, $max:ident, $min:ident, $cmp:ident) => {
        #[inline(always)]
        fn splat(v: f32) -> Self {
            $t(unsafe { $set1(v) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            $t(unsafe { $sqrt(self.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            $t(unsafe { $max(self.0, o.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            $t(unsafe { $min(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> $mask {
            unsafe { $cmp::<_CMP_GT_OS>(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> $mask {
            unsafe { $cmp::<_CMP_LT_OS>(self.0, o.0) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> $mask {
            unsafe { $cmp::<_CMP_GE_OS>(self.0, o.0) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> $mask {
            unsafe { $cmp::<_CMP_EQ_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn is_nan(self) -> $mask {
            unsafe { $cmp::<_CMP_UNORD_Q>(self.0, self.0) }
        }
    };
}

/// One `f32` or a fixed group of them, with the operations of the module
/// docs.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A per-lane condition.
    type Mask: Copy;

    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// `|x|` (clears the sign bit).
    fn abs(self) -> Self;
    /// The correctly rounded square root.
    fn sqrt(self) -> Self;
    /// `if self > o { self } else { o }`, per lane.
    fn max(self, o: Self) -> Self;
    /// `if self < o { self } else { o }`, per lane.
    fn min(self, o: Self) -> Self;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// `self` is NaN.
    fn is_nan(self) -> Self::Mask;
    /// `if m { a } else { b }`, per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether any lane of `m` is set: lets a caller skip work whose
    /// result every lane would discard (the bits do not change).
    fn any(m: Self::Mask) -> bool;
}

impl Lanes for f32 {
    type Mask = bool;

    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::from_bits(self.to_bits() & 0x7fff_ffff)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::math::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
}

pub use imp::F32x4;

#[cfg(target_arch = "x86_64")]
pub(crate) use wide::F32x8;

#[cfg(target_arch = "x86_64")]
pub(crate) use wide16::F32x16;

/// Lanes that load from and store to the front of an array of at least
/// [`Packed::WIDTH`] elements ([`Packed::Array`]), so that one loop over
/// chunks of [`Packed::WIDTH`] elements serves every width.
pub(crate) trait Packed: Lanes {
    /// Number of lanes.
    const WIDTH: usize;
    /// The array the lanes load from and store to: 8 elements for four
    /// and eight lanes, 16 for sixteen.
    type Array: Copy + AsRef<[f32]> + AsMut<[f32]>;
    /// An array with every element `v`.
    fn array(v: f32) -> Self::Array;
    /// The first [`Packed::WIDTH`] elements of `a`.
    fn load(a: &Self::Array) -> Self;
    /// The lanes, in the first [`Packed::WIDTH`] elements (the rest 0).
    fn store(self) -> Self::Array;
}

impl Packed for F32x4 {
    const WIDTH: usize = 4;
    type Array = [f32; 8];
    #[inline(always)]
    fn array(v: f32) -> [f32; 8] {
        [v; 8]
    }
    #[inline(always)]
    fn load(a: &[f32; 8]) -> Self {
        F32x4::from_array([a[0], a[1], a[2], a[3]])
    }
    #[inline(always)]
    fn store(self) -> [f32; 8] {
        let a = self.to_array();
        [a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0, 0.0]
    }
}

/// Two registers of lanes side by side: every operation is applied to both
/// halves, so each lane gets exactly the bits `V` gives it, and the halves
/// form two independent chains of instructions that an out-of-order core
/// interleaves. A bound is a long chain of dependent operations (square
/// roots, divisions, polynomials); one AVX-512 register alone leaves the
/// core's vector units waiting on its latencies. On the Zen 5 EPYC
/// (`cargo bench -p l4kde --bench node_bounds`,
/// `std-shell/bench/results/node_bounds/zen5.txt`) the car's node bound
/// takes 9.9–10.3 ns per pose on batches of 32 against 14.0–15.2 on
/// `F32x16` alone, 10.6–11.0 against 12.6–13.0 on leaves of 48 (a pair
/// and one register). Four chains (`Twice<Twice<F32x16>>`) were no faster
/// for that bound and slower for the six-word one (registers spill), and
/// `Twice<F32x8>` for a group of 16 slower than one `F32x16`. On CPUs
/// with AVX2 but no AVX-512, `Twice<F32x8>` runs the groups of 16
/// (`run_lanes_wide` in `system/dubins.rs`, which says what it measured).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Twice<V>(V, V);

#[cfg(target_arch = "x86_64")]
macro_rules! twice_op {
    ($tr:ident, $f:ident) => {
        impl<V: Lanes> $tr for Twice<V> {
            type Output = Twice<V>;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Twice(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
twice_op!(Add, add);
#[cfg(target_arch = "x86_64")]
twice_op!(Sub, sub);
#[cfg(target_arch = "x86_64")]
twice_op!(Mul, mul);
#[cfg(target_arch = "x86_64")]
twice_op!(Div, div);

#[cfg(target_arch = "x86_64")]
impl<V: Lanes> Neg for Twice<V> {
    type Output = Twice<V>;
    #[inline(always)]
    fn neg(self) -> Self {
        Twice(-self.0, -self.1)
    }
}

#[cfg(target_arch = "x86_64")]
impl<V: Lanes> Lanes for Twice<V> {
    type Mask = (V::Mask, V::Mask);
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Twice(V::splat(v), V::splat(v))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Twice(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Twice(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Twice(self.0.max(o.0), self.1.max(o.1))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Twice(self.0.min(o.0), self.1.min(o.1))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        (self.0.gt(o.0), self.1.gt(o.1))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        (self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        (self.0.ge(o.0), self.1.ge(o.1))
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self::Mask {
        (self.0.eq(o.0), self.1.eq(o.1))
    }
    #[inline(always)]
    fn is_nan(self) -> Self::Mask {
        (self.0.is_nan(), self.1.is_nan())
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Twice(V::select(m.0, a.0, b.0), V::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        V::any(m.0) || V::any(m.1)
    }
}

/// Whether this CPU runs [`F32x8`] (AVX2, detected once with `cpuid`).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn wide_lanes() -> bool {
    crate::nn::simd::cpu::supports(crate::nn::simd::Kernel::Avx2)
}

/// Eight lanes in one AVX register.
///
/// # Safety
///
/// The operations are safe functions around AVX intrinsics, inlined into
/// their caller. They may only run on a CPU with AVX, which the crate
/// ensures by using the type only inside `#[target_feature(enable =
/// "avx2")]` functions that it calls after [`wide_lanes`] said yes. The
/// results are those of the SSE and scalar forms bit for bit: the same
/// IEEE operations per lane (`vmaxps`, `vminps` pick like `maxps`, `minps`;
/// selects take whole-lane masks).
#[cfg(target_arch = "x86_64")]
mod wide {
    use super::{Lanes, Packed, Twice};
    use core::arch::x86_64::{
        __m256, _mm256_add_ps, _mm256_and_ps, _mm256_blendv_ps, _mm256_castsi256_ps, _mm256_cmp_ps,
        _mm256_div_ps, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_movemask_ps,
        _mm256_mul_ps, _mm256_set1_epi32, _mm256_set1_ps, _mm256_sqrt_ps, _mm256_storeu_ps,
        _mm256_sub_ps, _mm256_xor_ps, _CMP_EQ_OQ, _CMP_GE_OS, _CMP_GT_OS, _CMP_LT_OS, _CMP_UNORD_Q,
    };
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Eight `f32` lanes in an AVX register (see the module's safety note).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F32x8(__m256);

    // SAFETY (every block below): only reached on CPUs with AVX (see the
    // type's docs).
    register_packed!(F32x8, 8, _mm256_loadu_ps, _mm256_storeu_ps);

    twice_packed!(F32x8, 8, 16, _mm256_loadu_ps, _mm256_storeu_ps);

    register_arithmetic!(
        F32x8,
        _mm256_add_ps,
        _mm256_sub_ps,
        _mm256_mul_ps,
        _mm256_div_ps
    );

    impl Neg for F32x8 {
        type Output = F32x8;
        #[inline(always)]
        fn neg(self) -> F32x8 {
            let sign = unsafe { _mm256_castsi256_ps(_mm256_set1_epi32(i32::MIN)) };
            F32x8(unsafe { _mm256_xor_ps(self.0, sign) })
        }
    }

    impl Lanes for F32x8 {
        type Mask = __m256;

        register_lanes_common!(
            F32x8,
            __m256,
            _mm256_set1_ps,
            _mm256_sqrt_ps,
            _mm256_max_ps,
            _mm256_min_ps,
            _mm256_cmp_ps
        );
        #[inline(always)]
        fn abs(self) -> Self {
            let mag = unsafe { _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)) };
            F32x8(unsafe { _mm256_and_ps(self.0, mag) })
        }
        /// One `vblendvps`, which takes each lane by its mask's sign bit:
        /// every mask comes from a comparison (all bits of a lane set or
        /// clear), so this is the SSE form's and/andnot/or bit for bit,
        /// in one instruction instead of three.
        #[inline(always)]
        fn select(m: __m256, a: Self, b: Self) -> Self {
            F32x8(unsafe { _mm256_blendv_ps(b.0, a.0, m) })
        }
        #[inline(always)]
        fn any(m: __m256) -> bool {
            unsafe { _mm256_movemask_ps(m) != 0 }
        }
    }
}

/// Whether this CPU runs [`F32x16`] (AVX-512F and AVX-512BW, detected
/// once with `cpuid`, as for the network's 512-bit kernels).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn wider_lanes() -> bool {
    crate::nn::simd::cpu::supports(crate::nn::simd::Kernel::Avx512)
}

/// Sixteen lanes in one AVX-512 register.
///
/// # Safety
///
/// As for [`F32x8`]: safe functions around AVX-512F intrinsics, inlined
/// into their caller, used only inside `#[target_feature(enable =
/// "avx512f")]` functions that the crate calls after [`wider_lanes`] said
/// yes. The results are those of the SSE and scalar forms bit for bit:
/// the same IEEE operations per lane (`vmaxps`, `vminps` pick like
/// `maxps`, `minps` in every encoding); masks are opmask bits, set by the
/// same ordered predicates, and a select takes each lane by its bit.
#[cfg(target_arch = "x86_64")]
mod wide16 {
    use super::{Lanes, Packed, Twice};
    use core::arch::x86_64::{
        __m512, __mmask16, _mm512_add_ps, _mm512_and_si512, _mm512_castps_si512,
        _mm512_castsi512_ps, _mm512_cmp_ps_mask, _mm512_div_ps, _mm512_loadu_ps,
        _mm512_mask_blend_ps, _mm512_max_ps, _mm512_min_ps, _mm512_mul_ps, _mm512_set1_epi32,
        _mm512_set1_ps, _mm512_sqrt_ps, _mm512_storeu_ps, _mm512_sub_ps, _mm512_xor_si512,
        _CMP_EQ_OQ, _CMP_GE_OS, _CMP_GT_OS, _CMP_LT_OS, _CMP_UNORD_Q,
    };
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Sixteen `f32` lanes in an AVX-512 register (see the module's safety note).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F32x16(__m512);

    // SAFETY (every block below): only reached on CPUs with AVX-512F (see
    // the type's docs).
    register_packed!(F32x16, 16, _mm512_loadu_ps, _mm512_storeu_ps);

    twice_packed!(F32x16, 16, 32, _mm512_loadu_ps, _mm512_storeu_ps);

    register_arithmetic!(
        F32x16,
        _mm512_add_ps,
        _mm512_sub_ps,
        _mm512_mul_ps,
        _mm512_div_ps
    );

    impl Neg for F32x16 {
        type Output = F32x16;
        #[inline(always)]
        fn neg(self) -> F32x16 {
            let bits = unsafe {
                _mm512_xor_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(i32::MIN))
            };
            F32x16(unsafe { _mm512_castsi512_ps(bits) })
        }
    }

    impl Lanes for F32x16 {
        type Mask = __mmask16;

        register_lanes_common!(
            F32x16,
            __mmask16,
            _mm512_set1_ps,
            _mm512_sqrt_ps,
            _mm512_max_ps,
            _mm512_min_ps,
            _mm512_cmp_ps_mask
        );
        /// The sign bit cleared with an integer `and` (AVX-512F; the float
        /// `and` needs AVX-512DQ).
        #[inline(always)]
        fn abs(self) -> Self {
            let bits = unsafe {
                _mm512_and_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(0x7fff_ffff))
            };
            F32x16(unsafe { _mm512_castsi512_ps(bits) })
        }
        /// `vblendmps`: lane `i` from `a` where bit `i` of `m` is set,
        /// else from `b`.
        #[inline(always)]
        fn select(m: __mmask16, a: Self, b: Self) -> Self {
            F32x16(unsafe { _mm512_mask_blend_ps(m, b.0, a.0) })
        }
        #[inline(always)]
        fn any(m: __mmask16) -> bool {
            m != 0
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::Lanes;
    use core::arch::x86_64::{
        __m128, _mm_add_ps, _mm_and_ps, _mm_andnot_ps, _mm_castsi128_ps, _mm_cmpeq_ps,
        _mm_cmpge_ps, _mm_cmpgt_ps, _mm_cmplt_ps, _mm_cmpunord_ps, _mm_div_ps, _mm_loadu_ps,
        _mm_max_ps, _mm_min_ps, _mm_movemask_ps, _mm_mul_ps, _mm_or_ps, _mm_set1_epi32,
        _mm_set1_ps, _mm_sqrt_ps, _mm_storeu_ps, _mm_sub_ps, _mm_xor_ps,
    };
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Four `f32` lanes in an SSE2 register.
    #[derive(Clone, Copy, Debug)]
    pub struct F32x4(__m128);

    // SAFETY (every block below): SSE and SSE2 are part of the x86-64
    // baseline, so these intrinsics are always available; the loads and
    // stores read and write exactly the four `f32` of the arrays passed.
    impl F32x4 {
        /// The lanes of an array.
        #[inline(always)]
        pub fn from_array(a: [f32; 4]) -> Self {
            F32x4(unsafe { _mm_loadu_ps(a.as_ptr()) })
        }
        /// The lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            let mut a = [0.0f32; 4];
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), self.0) };
            a
        }
    }

    register_arithmetic!(F32x4, _mm_add_ps, _mm_sub_ps, _mm_mul_ps, _mm_div_ps);

    impl Neg for F32x4 {
        type Output = F32x4;
        #[inline(always)]
        fn neg(self) -> F32x4 {
            let sign = unsafe { _mm_castsi128_ps(_mm_set1_epi32(i32::MIN)) };
            F32x4(unsafe { _mm_xor_ps(self.0, sign) })
        }
    }

    impl Lanes for F32x4 {
        type Mask = __m128;

        #[inline(always)]
        fn splat(v: f32) -> Self {
            F32x4(unsafe { _mm_set1_ps(v) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            let mag = unsafe { _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff)) };
            F32x4(unsafe { _mm_and_ps(self.0, mag) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F32x4(unsafe { _mm_sqrt_ps(self.0) })
        }
        /// `maxps dst, src` gives `dst > src ? dst : src`.
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            F32x4(unsafe { _mm_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            F32x4(unsafe { _mm_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m128 {
            unsafe { _mm_cmpgt_ps(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m128 {
            unsafe { _mm_cmplt_ps(self.0, o.0) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> __m128 {
            unsafe { _mm_cmpge_ps(self.0, o.0) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> __m128 {
            unsafe { _mm_cmpeq_ps(self.0, o.0) }
        }
        #[inline(always)]
        fn is_nan(self) -> __m128 {
            unsafe { _mm_cmpunord_ps(self.0, self.0) }
        }
        #[inline(always)]
        fn select(m: __m128, a: Self, b: Self) -> Self {
            F32x4(unsafe { _mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0)) })
        }
        #[inline(always)]
        fn any(m: __m128) -> bool {
            unsafe { _mm_movemask_ps(m) != 0 }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    use super::Lanes;
    use core::ops::{Add, Div, Mul, Neg, Sub};

    /// Four `f32` lanes, computed one at a time with the scalar operations.
    #[derive(Clone, Copy, Debug)]
    pub struct F32x4([f32; 4]);

    impl F32x4 {
        /// The lanes of an array.
        #[inline(always)]
        pub fn from_array(a: [f32; 4]) -> Self {
            F32x4(a)
        }
        /// The lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f32; 4] {
            self.0
        }
        #[inline(always)]
        fn map2(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
            let mut r = [0.0; 4];
            for (r, (a, b)) in r.iter_mut().zip(self.0.iter().zip(o.0.iter())) {
                *r = f(*a, *b);
            }
            F32x4(r)
        }
        #[inline(always)]
        fn test(self, o: Self, f: impl Fn(f32, f32) -> bool) -> [bool; 4] {
            let mut r = [false; 4];
            for (r, (a, b)) in r.iter_mut().zip(self.0.iter().zip(o.0.iter())) {
                *r = f(*a, *b);
            }
            r
        }
    }

    macro_rules! binop {
        ($tr:ident, $f:ident) => {
            impl $tr for F32x4 {
                type Output = F32x4;
                #[inline(always)]
                fn $f(self, o: F32x4) -> F32x4 {
                    self.map2(o, |a, b| $tr::$f(a, b))
                }
            }
        };
    }
    binop!(Add, add);
    binop!(Sub, sub);
    binop!(Mul, mul);
    binop!(Div, div);

    impl Neg for F32x4 {
        type Output = F32x4;
        #[inline(always)]
        fn neg(self) -> F32x4 {
            F32x4(self.0.map(|a| -a))
        }
    }

    impl Lanes for F32x4 {
        type Mask = [bool; 4];

        #[inline(always)]
        fn splat(v: f32) -> Self {
            F32x4([v; 4])
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F32x4(self.0.map(Lanes::abs))
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F32x4(self.0.map(Lanes::sqrt))
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            self.map2(o, Lanes::max)
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            self.map2(o, Lanes::min)
        }
        #[inline(always)]
        fn gt(self, o: Self) -> [bool; 4] {
            self.test(o, |a, b| a > b)
        }
        #[inline(always)]
        fn lt(self, o: Self) -> [bool; 4] {
            self.test(o, |a, b| a < b)
        }
        #[inline(always)]
        fn ge(self, o: Self) -> [bool; 4] {
            self.test(o, |a, b| a >= b)
        }
        #[inline(always)]
        fn eq(self, o: Self) -> [bool; 4] {
            self.test(o, |a, b| a == b)
        }
        #[inline(always)]
        fn is_nan(self) -> [bool; 4] {
            self.0.map(f32::is_nan)
        }
        #[inline(always)]
        fn select(m: [bool; 4], a: Self, b: Self) -> Self {
            let mut r = [0.0; 4];
            for (i, r) in r.iter_mut().enumerate() {
                *r = if m[i] { a.0[i] } else { b.0[i] };
            }
            F32x4(r)
        }
        #[inline(always)]
        fn any(m: [bool; 4]) -> bool {
            m.iter().any(|&b| b)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Awkward values: zeros of both signs, infinities, NaN, subnormals.
    const SPECIAL: [f32; 12] = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        1e-40,
        -3.4e38,
        2.0,
        1e30,
    ];

    /// A scalar operation on two lanes' values.
    type Scalar2 = fn(f32, f32) -> f32;

    #[test]
    fn four_lanes_equal_four_scalars_bit_for_bit() {
        let mut rng = crate::rng::Rng::seed(21);
        for round in 0..20_000 {
            let mut a = [0.0f32; 4];
            let mut b = [0.0f32; 4];
            for k in 0..4 {
                a[k] = if round % 3 == 0 {
                    SPECIAL[rng.below(12) as usize]
                } else {
                    rng.range(-10.0, 10.0)
                };
                b[k] = if round % 5 == 0 {
                    SPECIAL[rng.below(12) as usize]
                } else {
                    rng.range(-10.0, 10.0)
                };
            }
            let (va, vb) = (F32x4::from_array(a), F32x4::from_array(b));
            let any = (0..4).any(|k| a[k] < b[k]);
            assert_eq!(F32x4::any(va.lt(vb)), any, "any of {a:?} < {b:?}");
            let ops: [(F32x4, Scalar2); 9] = [
                (va + vb, |x, y| x + y),
                (va - vb, |x, y| x - y),
                (va * vb, |x, y| x * y),
                (va / vb, |x, y| x / y),
                (va.max(vb), Lanes::max),
                (va.min(vb), Lanes::min),
                (va.abs().sqrt(), |x, _| Lanes::sqrt(Lanes::abs(x))),
                (-va, |x, _| -x),
                (
                    F32x4::select(va.gt(vb), va, F32x4::select(va.is_nan(), vb, va * vb)),
                    |x, y| {
                        if x > y {
                            x
                        } else if x.is_nan() {
                            y
                        } else {
                            x * y
                        }
                    },
                ),
            ];
            for (i, (v, f)) in ops.iter().enumerate() {
                let got = v.to_array();
                for k in 0..4 {
                    let want = f(a[k], b[k]);
                    assert_eq!(
                        got[k].to_bits(),
                        want.to_bits(),
                        "op {i}: {} {}",
                        a[k],
                        b[k]
                    );
                }
            }
            let masks = [
                (
                    va.lt(vb),
                    [a[0] < b[0], a[1] < b[1], a[2] < b[2], a[3] < b[3]],
                ),
                (
                    va.ge(vb),
                    [a[0] >= b[0], a[1] >= b[1], a[2] >= b[2], a[3] >= b[3]],
                ),
                (
                    va.eq(vb),
                    [a[0] == b[0], a[1] == b[1], a[2] == b[2], a[3] == b[3]],
                ),
            ];
            for (m, want) in masks {
                let got = F32x4::select(m, F32x4::splat(1.0), F32x4::splat(0.0)).to_array();
                for k in 0..4 {
                    assert_eq!(got[k] == 1.0, want[k]);
                }
            }
        }
    }

    #[test]
    fn max_and_min_are_the_documented_selects() {
        assert_eq!(Lanes::max(f32::NAN, 1.0), 1.0);
        assert!(Lanes::max(1.0, f32::NAN).is_nan());
        assert_eq!(Lanes::min(f32::NAN, 1.0), 1.0);
        assert!(Lanes::min(1.0, f32::NAN).is_nan());
        assert_eq!(Lanes::max(-0.0f32, 0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(Lanes::max(0.0f32, -0.0).to_bits(), (-0.0f32).to_bits());
    }
    /// A test that every operation of `$t` (`$n` lanes) on random or
    /// special pairs equals the scalar one per lane, run inside a
    /// `$feature` function (the only place the type may run) on CPUs where
    /// `$detect()` says it can.
    #[cfg(target_arch = "x86_64")]
    macro_rules! lanes_equal_scalars {
        ($name:ident, $t:ident, $n:literal, $feature:literal, $detect:ident, $seed:literal) => {
            #[test]
            fn $name() {
                /// Each operation's lanes, then the masks as 1/0 lanes.
                #[target_feature(enable = $feature)]
                unsafe fn ops(a: &[f32; $n], b: &[f32; $n]) -> [[f32; $n]; 13] {
                    let (va, vb) = ($t::load(a), $t::load(b));
                    let (one, zero) = ($t::splat(1.0), $t::splat(0.0));
                    let mask = |m| $t::select(m, one, zero).store();
                    [
                        (va + vb).store(),
                        (va - vb).store(),
                        (va * vb).store(),
                        (va / vb).store(),
                        va.max(vb).store(),
                        va.min(vb).store(),
                        va.abs().sqrt().store(),
                        (-va).store(),
                        mask(va.lt(vb)),
                        mask(va.gt(vb)),
                        mask(va.ge(vb)),
                        mask(va.eq(vb)),
                        mask(va.is_nan()),
                    ]
                }
                #[target_feature(enable = $feature)]
                unsafe fn any_lt(a: &[f32; $n], b: &[f32; $n]) -> bool {
                    $t::any($t::load(a).lt($t::load(b)))
                }
                if !$detect() {
                    // Nothing to compare on a CPU without the feature: the
                    // type never runs there.
                    return;
                }
                let scalar: [fn(f32, f32) -> f32; 13] = [
                    |x, y| x + y,
                    |x, y| x - y,
                    |x, y| x * y,
                    |x, y| x / y,
                    Lanes::max,
                    Lanes::min,
                    |x, _| Lanes::sqrt(Lanes::abs(x)),
                    |x, _| -x,
                    |x, y| f32::from(u8::from(x < y)),
                    |x, y| f32::from(u8::from(x > y)),
                    |x, y| f32::from(u8::from(x >= y)),
                    |x, y| f32::from(u8::from(x == y)),
                    |x, _| f32::from(u8::from(x.is_nan())),
                ];
                let mut rng = crate::rng::Rng::seed($seed);
                for round in 0..20_000 {
                    let mut a = [0.0f32; $n];
                    let mut b = [0.0f32; $n];
                    for k in 0..$n {
                        a[k] = if round % 3 == 0 {
                            SPECIAL[rng.below(12) as usize]
                        } else {
                            rng.range(-10.0, 10.0)
                        };
                        b[k] = if round % 5 == 0 {
                            SPECIAL[rng.below(12) as usize]
                        } else {
                            rng.range(-10.0, 10.0)
                        };
                    }
                    // SAFETY: the CPU has the feature (checked above).
                    let got = unsafe { ops(&a, &b) };
                    for (i, (lanes, f)) in got.iter().zip(scalar).enumerate() {
                        for k in 0..$n {
                            assert_eq!(
                                lanes[k].to_bits(),
                                f(a[k], b[k]).to_bits(),
                                "op {i}: {} {}",
                                a[k],
                                b[k]
                            );
                        }
                    }
                    // SAFETY: as above.
                    let got_any = unsafe { any_lt(&a, &b) };
                    assert_eq!(got_any, (0..$n).any(|k| a[k] < b[k]));
                }
            }
        };
    }

    #[cfg(target_arch = "x86_64")]
    lanes_equal_scalars!(
        eight_lanes_equal_eight_scalars_bit_for_bit,
        F32x8,
        8,
        "avx2",
        wide_lanes,
        22
    );
    /// Two registers of sixteen lanes, for `lanes_equal_scalars!`.
    #[cfg(target_arch = "x86_64")]
    type F32x16Pair = Twice<F32x16>;
    #[cfg(target_arch = "x86_64")]
    lanes_equal_scalars!(
        two_registers_of_sixteen_lanes_equal_32_scalars_bit_for_bit,
        F32x16Pair,
        32,
        "avx512f",
        wider_lanes,
        24
    );
    #[cfg(target_arch = "x86_64")]
    lanes_equal_scalars!(
        sixteen_lanes_equal_sixteen_scalars_bit_for_bit,
        F32x16,
        16,
        "avx512f",
        wider_lanes,
        23
    );
}
