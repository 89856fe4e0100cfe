//! Small numeric helpers shared by every module.
//!
//! Every transcendental in the core goes through [`libm`] so that the host
//! and a Cortex-M produce bit-identical results: `f32::sin` and friends are
//! not available in `no_std`, and platform intrinsics would differ between
//! targets. Nothing here fuses `a * b + c`.

use core::f32::consts::PI;

/// 2π as `f32`.
pub const TAU: f32 = 2.0 * PI;

/// Wraps an angle into `[-π, π)`.
///
/// ```
/// use l4kde_core::math::wrap_angle;
/// assert!((wrap_angle(3.5 * core::f32::consts::PI) + 0.5 * core::f32::consts::PI).abs() < 1e-5);
/// ```
#[inline]
pub fn wrap_angle(a: f32) -> f32 {
    if (-PI..PI).contains(&a) {
        return a;
    }
    let w = a - TAU * libm::floorf((a + PI) / TAU);
    // Rounding can land exactly on +π; fold it back into the half-open range.
    if w >= PI {
        w - TAU
    } else if w < -PI {
        w + TAU
    } else {
        w
    }
}

/// `floor` on lanes, exact: the value of `libm::floorf` for every input,
/// signed zeros included. Below 2²³ in magnitude, `(|x| + 2²³) − 2²³` is
/// `|x|` rounded to an integer (the sum's spacing is 1), off by at most
/// one from the floor, which the comparison corrects; at or above 2²³
/// (and for infinities) every `f32` is already an integer.
#[inline(always)]
pub(crate) fn floor_lanes<V: crate::lanes::Lanes>(x: V) -> V {
    let c = V::splat;
    const INTEGRAL: f32 = 8_388_608.0;
    let r = (x.abs() + c(INTEGRAL)) - c(INTEGRAL);
    let t = V::select(x.lt(c(0.0)), -r, r);
    let f = V::select(t.gt(x), t - c(1.0), t);
    let whole = x.abs().ge(c(INTEGRAL));
    V::select(whole, x, V::select(x.eq(c(0.0)), x, f))
}

/// [`wrap_angle`] on lanes (its same operations, branches as selects):
/// the same bits for every input.
#[inline(always)]
pub(crate) fn wrap_angle_lanes<V: crate::lanes::Lanes>(a: V) -> V {
    let c = V::splat;
    let tau = c(TAU);
    let w = a - tau * floor_lanes((a + c(PI)) / tau);
    let w = V::select(w.ge(c(PI)), w - tau, V::select(w.lt(c(-PI)), w + tau, w));
    V::select(a.ge(c(-PI)), V::select(a.lt(c(PI)), a, w), w)
}

/// The signed difference `a - b` of two angles, on the circle, in `[-π, π)`.
#[inline]
pub fn angle_diff(a: f32, b: f32) -> f32 {
    wrap_angle(a - b)
}

/// Sine through `libm`.
#[inline]
pub fn sin(x: f32) -> f32 {
    libm::sinf(x)
}

/// Cosine through `libm`.
#[inline]
pub fn cos(x: f32) -> f32 {
    libm::cosf(x)
}

/// The correctly rounded square root (IEEE 754 requires it, so every
/// target gives the same bits): `libm::sqrtf`, except on x86-64, where
/// `libm` issues `sqrtss` from inline assembly that the compiler cannot
/// see through; there the same instruction comes from the `_mm_sqrt_ss`
/// intrinsic, which loops over it can vectorise (`sqrtps`, also
/// correctly rounded). On a Cortex-M4F/M7 with its FPU (`cfg(l4kde_vfp)`,
/// set by the build script) it is the FPU's `VSQRT.F32`, correctly
/// rounded as well, instead of `libm`'s software loop (a few hundred
/// instructions, 8 % of a learned selection there).
#[inline(always)]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{_mm_cvtss_f32, _mm_set_ss, _mm_sqrt_ss};
        // SAFETY: SSE is part of the x86-64 baseline; the intrinsics only
        // move a value through a register.
        unsafe { _mm_cvtss_f32(_mm_sqrt_ss(_mm_set_ss(x))) }
    }
    #[cfg(all(target_arch = "arm", l4kde_vfp))]
    {
        let y: u32;
        // SAFETY: FPU register moves and one `VSQRT.F32` (every
        // `thumbv7em-*-eabihf` target has the FPU); no memory access.
        // Stable Rust offers no floating-point register operands on Arm
        // (`sreg` needs an unstable target feature), so the value goes
        // through `s0`, whose old contents are saved in `t` and restored.
        // The instruction may set the FPSCR's cumulative exception
        // flags, which nothing reads.
        unsafe {
            core::arch::asm!(
                "vmov {t}, s0",
                "vmov s0, {x}",
                "vsqrt.f32 s0, s0",
                "vmov {y}, s0",
                "vmov s0, {t}",
                x = in(reg) x.to_bits(),
                y = lateout(reg) y,
                t = out(reg) _,
                options(pure, nomem, nostack, preserves_flags),
            );
        }
        f32::from_bits(y)
    }
    #[cfg(not(any(target_arch = "x86_64", all(target_arch = "arm", l4kde_vfp))))]
    {
        libm::sqrtf(x)
    }
}

/// Squared length of a 2-vector.
#[inline]
pub fn norm2_sq(v: [f32; 2]) -> f32 {
    v[0] * v[0] + v[1] * v[1]
}

/// Squared distance from point `p` to the segment `a`–`b`.
#[inline]
pub fn point_segment_dist_sq(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len_sq = norm2_sq(ab);
    let t = if len_sq > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    norm2_sq(d)
}

/// The largest error of [`atan2_approx`], in radians: twice the measured
/// maximum (2.4·10⁻⁵ over a dense grid of every quadrant at five scales
/// and every 2⁻²⁴ step of the first octant; the test
/// `atan2_approximation_error` checks the bound).
pub const ATAN2_APPROX_ERROR: f32 = 5e-5;

/// A fast four-quadrant arctangent of `y / x` in `[-π, π]`, within
/// [`ATAN2_APPROX_ERROR`] of the true angle (on the circle: at `y = -0`,
/// `x < 0` it answers `π` where `atan2` answers `-π`, the same direction).
/// `atan2(0, 0)` is 0, NaN input gives NaN.
///
/// Octant reduction (`|y| ≤ |x|` after a swap), one division and an odd
/// polynomial of degree 11 in the ratio: plain `f32` arithmetic, always
/// inlined, so every target computes the same bits. It is the inner
/// operation of the lower bounds that prune node selection (several per
/// tree node bounded); `libm::atan2f` is exact to an ulp but an out-of-line
/// call several times longer, and `micromath`'s approximation errs by up to
/// 0.003 rad and is not inlined across crates. The bounds subtract
/// [`ATAN2_APPROX_ERROR`] from the angles it gives, so they stay bounds.
#[inline(always)]
pub fn atan2_approx(y: f32, x: f32) -> f32 {
    atan2_lanes(y, x)
}

/// [`atan2_approx`] on [`Lanes`](crate::lanes::Lanes): the same bits per
/// lane for one `f32` or four. Every branch is a select.
#[inline(always)]
pub fn atan2_lanes<V: crate::lanes::Lanes>(y: V, x: V) -> V {
    use core::f32::consts::FRAC_PI_2;
    let c = V::splat;
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay.gt(ax);
    let mn = V::select(swap, ax, ay);
    let mx = V::select(swap, ay, ax);
    // 0/0 is NaN here, replaced at the end.
    let a = mn / mx;
    let s = a * a;
    let p = (((c(-0.011_721_2) * s + c(0.052_653_32)) * s - c(0.116_432_87)) * s + c(0.193_543_46))
        * s
        - c(0.332_623_48);
    let r = p * s * a + a;
    let r = V::select(swap, c(FRAC_PI_2) - r, r);
    let r = V::select(x.lt(c(0.0)), c(PI) - r, r);
    let r = V::select(y.lt(c(0.0)), -r, r);
    V::select(mx.eq(c(0.0)), c(0.0), r)
}

/// The largest absolute error of [`ln_1p_approx`] for `x ≥ 0` (measured
/// maximum 6.2·10⁻⁵ from 10⁻⁷ to 10⁷; see the tests).
pub const LN_1P_APPROX_ERROR: f32 = 1e-4;

/// A fast `ln(1 + x)` for `x ≥ 0`, within [`LN_1P_APPROX_ERROR`]
/// (absolute) of the true value: [`micromath`]'s logarithm (exponent
/// extraction and a degree-4 polynomial on `[1, 2)`), plain `f32`
/// arithmetic, the same bits on every target. Non-finite or negative `x`
/// gives what `micromath` gives (callers filter them).
#[inline]
pub fn ln_1p_approx(x: f32) -> f32 {
    micromath::F32(1.0 + x).ln().0
}

/// `true` when `x` is finite (neither NaN nor infinite).
#[inline]
pub fn finite(x: f32) -> bool {
    x.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_floor_and_wrap_are_libms_bit_for_bit() {
        let mut rng = crate::rng::Rng::seed(3);
        let specials = [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -2.5,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            16_777_217.0,
            1e-38,
            -1e-38,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            PI,
            -PI,
        ];
        let randoms = (0..200_000).map(|i| {
            let span = [1.0f32, 10.0, 1e4, 1e8][i % 4];
            rng.range(-span, span)
        });
        for x in specials.into_iter().chain(randoms) {
            assert_eq!(
                floor_lanes(x).to_bits(),
                libm::floorf(x).to_bits(),
                "floor {x}"
            );
            assert_eq!(
                wrap_angle_lanes(x).to_bits(),
                wrap_angle(x).to_bits(),
                "wrap {x}"
            );
        }
        assert!(floor_lanes(f32::NAN).is_nan() && wrap_angle_lanes(f32::NAN).is_nan());
    }

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap_angle(PI), -PI);
        assert_eq!(wrap_angle(-PI), -PI);
        assert!((wrap_angle(TAU + 0.25) - 0.25).abs() < 1e-6);
        assert!((wrap_angle(-TAU - 0.25) + 0.25).abs() < 1e-6);
        for i in -1000..1000 {
            let a = i as f32 * 0.0137;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
        }
    }

    #[test]
    fn atan2_approximation_error() {
        // Every quadrant, the axes, tiny and huge scales.
        let mut worst = 0.0f64;
        let n = 600;
        for i in 0..n {
            for j in 0..n {
                let x = -1.0 + 2.0 * (i as f32 + 0.5) / n as f32;
                let y = -1.0 + 2.0 * (j as f32 + 0.37) / n as f32;
                for s in [1.0f32, 1e-3, 1e3, 1e-30, 1e30] {
                    let (x, y) = (x * s, y * s);
                    let a = f64::from(atan2_approx(y, x));
                    let t = libm::atan2(f64::from(y), f64::from(x));
                    let mut e = (a - t).abs();
                    if e > core::f64::consts::PI {
                        e = 2.0 * core::f64::consts::PI - e;
                    }
                    worst = worst.max(e);
                }
            }
        }
        let mut k = 0u32;
        while k <= 1 << 24 {
            let a = k as f32 / (1u32 << 24) as f32;
            let e = (f64::from(atan2_approx(a, 1.0)) - libm::atan(f64::from(a))).abs();
            worst = worst.max(e);
            k += 7;
        }
        assert!(worst <= f64::from(ATAN2_APPROX_ERROR), "{worst}");
        assert!(worst > 1e-5, "the bound is not far too loose: {worst}");
        for (y, x, want) in [
            (0.0, 1.0, 0.0),
            (0.0, -1.0, PI),
            (1.0, 0.0, PI / 2.0),
            (-1.0, 0.0, -PI / 2.0),
            (0.0, 0.0, 0.0),
            (-0.0, 0.0, 0.0),
        ] {
            assert!((atan2_approx(y, x) - want).abs() <= ATAN2_APPROX_ERROR);
        }
        assert!(atan2_approx(-0.0, -1.0).abs() > PI - ATAN2_APPROX_ERROR);
        assert!(atan2_approx(f32::NAN, 1.0).is_nan());
    }

    #[test]
    fn ln_1p_approximation_error() {
        let mut worst = 0.0f64;
        let mut x = 0.0f32;
        while x < 1e7 {
            let e = (f64::from(ln_1p_approx(x)) - libm::log1p(f64::from(x))).abs();
            worst = worst.max(e);
            x = if x < 1e-7 { 1e-7 } else { x * 1.0003 };
        }
        assert!(worst <= f64::from(LN_1P_APPROX_ERROR), "{worst}");
        assert_eq!(ln_1p_approx(0.0), 0.0);
    }

    #[test]
    fn segment_distance() {
        assert_eq!(
            point_segment_dist_sq([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]),
            1.0
        );
        assert_eq!(
            point_segment_dist_sq([3.0, 0.0], [-1.0, 0.0], [1.0, 0.0]),
            4.0
        );
        assert_eq!(
            point_segment_dist_sq([3.0, 0.0], [1.0, 0.0], [1.0, 0.0]),
            4.0
        );
    }
}
