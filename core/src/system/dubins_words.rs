//! A lower bound on the Dubins length from the six path words, without a
//! transcendental.
//!
//! Dubins (1957) showed that a shortest forward path of curvature at most
//! `1/ρ` between two poses is one of six *words*: `LSL`, `RSR`, `LSR`,
//! `RSL`, `RLR` and `LRL` (`L`/`R` an arc at full lock, `S` a straight
//! segment, any of them possibly of length 0), and the optimal `CCC` word
//! has a middle arc longer than `πρ`. In the frame of the chord, with the
//! distance `d = D/ρ` and the headings' angles `α`, `β` to the chord, each
//! word has closed-form segment lengths `t`, `p`, `q` (Shkel and Lumelsky,
//! "Classification of the Dubins set", 2001; the formulas below are those
//! of every standard implementation), and the Dubins length is `ρ` times
//! the smallest `t + p + q` over the words that exist. So a lower bound on
//! each word's `t + p + q`, minimised over every word that may exist, is a
//! lower bound on the Dubins length.
//!
//! [`words_lower_bound`] computes it from the chord `(dx, dy)` and
//! the headings' cosines and sines (no transcendental): `cos α`, `sin α`
//! and friends are products of those with the chord's direction, each
//! `p²` is a polynomial in them, and each arc angle `t` or `q` is the
//! argument of a product of complex numbers (a difference of angles is a
//! quotient), taken with one [`atan2_lanes`]. The arc angles of `CCC`
//! words also involve `acos`, taken as `atan2(√(1 − c²), c)`. Then:
//!
//! * an angle `x` computed as `x̂` within `e` lies in `[x̂ − e, x̂ + e]`, and
//!   its wrap into `[0, 2π)` is at least `x̂ − e` (shifted into `[0, 2π)`)
//!   unless that interval reaches across 0 or 2π, where the wrap can be
//!   near 0 and the bound is 0. `e` is
//!   [`ATAN2_APPROX_ERROR`] per arctangent, plus the float rounding of the
//!   complex product relative to its modulus, plus what the uncertainty of
//!   `p` adds where the angle depends on it;
//! * `p` is the square root of `p²` less a rounding margin (a word whose
//!   `p²` is below minus that margin, or whose `CCC` cosine is beyond ±1 by
//!   more than its margin, cannot exist and is left out; one within the
//!   margin is kept with its value clamped, which can only lower the
//!   minimum);
//! * the sum is taken less a relative 10⁻⁵ of itself and of `4π`.
//!
//! `core/tests/systems.rs` checks the bound against `dubins_paths`' exact
//! lengths on random pose pairs at every range and on near-degenerate ones
//! (coincident, aligned, just inside and outside the turning circles), and
//! that it is tight (close to the exact length on average).

use crate::lanes::Lanes;
use crate::math::{atan2_lanes, ATAN2_APPROX_ERROR};
use core::f32::consts::{PI, TAU};

/// Relative float rounding allowed per computed component (a few ulps).
const ROUND: f32 = 1e-6;

/// The lower bound of the wrap into `[0, 2π)` of an angle computed as `x`
/// (in `[−2π, 4π)`) within `e`: `x − e` shifted into `[0, 2π)`, or 0 where
/// `[x − e, x + e]` reaches across a multiple of 2π (module docs). (Out
/// of line without SIMD registers, where it runs on one lane: it keeps the
/// firmware small.)
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline(never))]
fn wrapped_lower<V: Lanes>(x: V, e: V) -> V {
    let c = V::splat;
    let x = V::select(x.lt(c(0.0)), x + c(TAU), x);
    let x = V::select(x.lt(c(0.0)), x + c(TAU), x);
    let x = V::select(x.ge(c(TAU)), x - c(TAU), x);
    let x = V::select(x.ge(c(TAU)), x - c(TAU), x);
    let straddles = V::select((x - e).lt(c(0.0)), c(1.0), c(0.0)).max(V::select(
        (x + e).ge(c(TAU)),
        c(1.0),
        c(0.0),
    ));
    V::select(straddles.gt(c(0.5)), c(0.0), (x - e).max(c(0.0)))
}

/// The angle of `(re, im)` and its error bound: the arctangent's, plus the
/// rounding `scale · ROUND` of the components relative to the modulus
/// (capped at π, beyond which the angle says nothing). Out of line without
/// SIMD registers, like [`wrapped_lower`].
#[cfg_attr(target_arch = "x86_64", inline(always))]
#[cfg_attr(not(target_arch = "x86_64"), inline(never))]
fn angle<V: Lanes>(im: V, re: V, scale: V) -> (V, V) {
    let c = V::splat;
    let modulus = (re * re + im * im).sqrt();
    let e = c(ATAN2_APPROX_ERROR) + scale * c(4.0 * ROUND) / modulus;
    // A zero modulus gives an infinite (or NaN) error: no information.
    let e = V::select(e.lt(c(PI)), e, c(PI));
    (atan2_lanes(im, re), e)
}

/// A lower bound on the Dubins length, in units of `ρ`, of the shortest
/// forward path of curvature at most `1/ρ` from a pose at the origin with
/// heading cosine and sine `(ca, sa)` to the pose at `(dx, dy)` (already
/// divided by `ρ`) with `(cb, sb)`; see the module docs. The same bits as
/// each lane of the batched form the bounded search uses.
pub fn words_lower_bound(dx: f32, dy: f32, ca: f32, sa: f32, cb: f32, sb: f32) -> f32 {
    words_lower_bound_lanes(dx, dy, ca, sa, cb, sb)
}

/// [`words_lower_bound`] on [`Lanes`]: a lower bound on the Dubins length, in units of `ρ`, of the shortest
/// forward path of curvature at most `1/ρ` from a pose at the origin with
/// heading cosine and sine `(ca, sa)` to the pose at `(dx, dy)` (already
/// divided by `ρ`) with `(cb, sb)`; see the module docs.
#[inline(always)]
pub(crate) fn words_lower_bound_lanes<V: Lanes>(dx: V, dy: V, ca: V, sa: V, cb: V, sb: V) -> V {
    let c = V::splat;
    let d2 = dx * dx + dy * dy;
    let d = d2.sqrt();
    let zero = d.eq(c(0.0));
    let (cphi, sphi) = (
        V::select(zero, c(1.0), dx / d),
        V::select(zero, c(0.0), dy / d),
    );
    // α = θa − φ, β = θb − φ.
    let (c_a, s_a) = (ca * cphi + sa * sphi, sa * cphi - ca * sphi);
    let (c_b, s_b) = (cb * cphi + sb * sphi, sb * cphi - cb * sphi);
    let c_ab = c_a * c_b + s_a * s_b;
    let s_ab = s_a * c_b - c_a * s_b;
    // Scale of the rounding of the quantities below.
    let scale = d + c(4.0);
    let margin = c(16.0 * ROUND) * (d2 + c(8.0));
    let inf = c(f32::INFINITY);

    // LSL: (X, Y) = (d + sα − sβ, cβ − cα); t = A − α, q = β − A.
    let (x, y) = (d + s_a - s_b, c_b - c_a);
    let p2 = c(2.0) + d2 - c(2.0) * c_ab + c(2.0) * d * (s_a - s_b);
    let p = (p2 - margin).max(c(0.0)).sqrt();
    let (t, et) = angle(y * c_a - x * s_a, x * c_a + y * s_a, scale);
    let (q, eq) = angle(s_b * x - c_b * y, c_b * x + s_b * y, scale);
    let lsl = wrapped_lower(t, et) + p + wrapped_lower(q, eq);

    // RSR: (X, Y) = (d − sα + sβ, cα − cβ); t = α − A, q = A − β.
    let (x, y) = (d - s_a + s_b, c_a - c_b);
    let p2 = c(2.0) + d2 - c(2.0) * c_ab + c(2.0) * d * (s_b - s_a);
    let p = (p2 - margin).max(c(0.0)).sqrt();
    let (t, et) = angle(s_a * x - c_a * y, c_a * x + s_a * y, scale);
    let (q, eq) = angle(y * c_b - x * s_b, x * c_b + y * s_b, scale);
    let rsr = wrapped_lower(t, et) + p + wrapped_lower(q, eq);

    // p's uncertainty turns the angle of (p ± 2i) by at most δp / 2,
    // δp ≤ √margin.
    let ep = margin.sqrt() * c(0.5);

    // LSR: W = (X + iY)(p + 2i), (X, Y) = (d + sα + sβ, −cα − cβ);
    // t = arg W − α, q = arg W − β.
    let (x, y) = (d + s_a + s_b, -c_a - c_b);
    let p2 = c(-2.0) + d2 + c(2.0) * c_ab + c(2.0) * d * (s_a + s_b);
    let exists = p2.ge(-margin);
    let p = p2.max(c(0.0)).sqrt();
    let p_lo = (p2 - margin).max(c(0.0)).sqrt();
    let (wr, wi) = (x * p - c(2.0) * y, y * p + c(2.0) * x);
    let ws = scale * (p + c(2.0));
    let (t, et) = angle(wi * c_a - wr * s_a, wr * c_a + wi * s_a, ws);
    let (q, eq) = angle(wi * c_b - wr * s_b, wr * c_b + wi * s_b, ws);
    let lsr = wrapped_lower(t, et + ep) + p_lo + wrapped_lower(q, eq + ep);
    let lsr = V::select(exists, lsr, inf);

    // RSL: W = (X + iY)(p − 2i), (X, Y) = (d − sα − sβ, cα + cβ);
    // t = α − arg W, q = β − arg W.
    let (x, y) = (d - s_a - s_b, c_a + c_b);
    let p2 = c(-2.0) + d2 + c(2.0) * c_ab - c(2.0) * d * (s_a + s_b);
    let exists = p2.ge(-margin);
    let p = p2.max(c(0.0)).sqrt();
    let p_lo = (p2 - margin).max(c(0.0)).sqrt();
    let (wr, wi) = (x * p + c(2.0) * y, y * p - c(2.0) * x);
    let ws = scale * (p + c(2.0));
    let (t, et) = angle(s_a * wr - c_a * wi, c_a * wr + s_a * wi, ws);
    let (q, eq) = angle(s_b * wr - c_b * wi, c_b * wr + s_b * wi, ws);
    let rsl = wrapped_lower(t, et + ep) + p_lo + wrapped_lower(q, eq + ep);
    let rsl = V::select(exists, rsl, inf);

    // α − β, for the CCC words.
    let (ab, eab) = angle(s_ab, c_ab, c(4.0));
    // The CCC cosine's margin, and acos's error there: its slope is
    // 1/√(1 − c²), so an error δ in c moves it by at most √(2δ) near ±1.
    let cm = margin * c(0.125);
    let eacos = c(ATAN2_APPROX_ERROR) + (c(2.0) * cm).sqrt() + c(ROUND);

    // RLR: cos = (6 − d² + 2cos(α−β) + 2d(sα − sβ)) / 8,
    // p = 2π − acos, t = α − A + p/2 with A = arg(cα − cβ... ), q = α − β − t + p.
    let k = (c(6.0) - d2 + c(2.0) * c_ab + c(2.0) * d * (s_a - s_b)) * c(0.125);
    let exists = k.abs().lt(c(1.0) + cm);
    let k = k.max(c(-1.0)).min(c(1.0));
    let mid = c(TAU) - atan2_lanes((c(1.0) - k * k).max(c(0.0)).sqrt(), k);
    let (x, y) = (d - s_a + s_b, c_a - c_b);
    let (t0, et0) = angle(s_a * x - c_a * y, c_a * x + s_a * y, scale);
    let t_raw = t0 + mid * c(0.5);
    let e_t = et0 + eacos * c(0.5);
    let t_lo = wrapped_lower(t_raw, e_t);
    let t_mid = wrapped_lower(t_raw, c(0.0));
    let q_raw = ab - t_mid + mid;
    let rlr = t_lo + (mid - eacos) + wrapped_lower(q_raw, eab + e_t + eacos);
    let rlr = V::select(exists, rlr, inf);

    // LRL: cos = (6 − d² + 2cos(α−β) + 2d(sβ − sα)) / 8,
    // t = −α − A + p/2 with A = atan2(cα − cβ, d + sα − sβ), q = β − α − t + p.
    let k = (c(6.0) - d2 + c(2.0) * c_ab + c(2.0) * d * (s_b - s_a)) * c(0.125);
    let exists = k.abs().lt(c(1.0) + cm);
    let k = k.max(c(-1.0)).min(c(1.0));
    let mid = c(TAU) - atan2_lanes((c(1.0) - k * k).max(c(0.0)).sqrt(), k);
    let (x, y) = (d + s_a - s_b, c_a - c_b);
    // −α − A = −arg(e^{iα}(X + iY)).
    let (t0, et0) = angle(-(s_a * x + c_a * y), c_a * x - s_a * y, scale);
    let t_raw = t0 + mid * c(0.5);
    let e_t = et0 + eacos * c(0.5);
    let t_lo = wrapped_lower(t_raw, e_t);
    let t_mid = wrapped_lower(t_raw, c(0.0));
    let q_raw = -ab - t_mid + mid;
    let lrl = t_lo + (mid - eacos) + wrapped_lower(q_raw, eab + e_t + eacos);
    let lrl = V::select(exists, lrl, inf);

    let best = lsl.min(rsr).min(lsr).min(rsl).min(rlr).min(lrl);
    let best = best * c(1.0 - 1e-5) - c(4.0 * PI * 1e-5);
    let best = best.max(c(0.0));
    V::select(best.is_nan(), c(0.0), best)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::rng::Rng;
    use crate::select::exact::dubins_length;

    fn bound(a: [f32; 3], b: [f32; 3], rho: f32) -> f32 {
        let (ca, sa) = (libm::cosf(a[2]), libm::sinf(a[2]));
        let (cb, sb) = (libm::cosf(b[2]), libm::sinf(b[2]));
        rho * words_lower_bound_lanes((b[0] - a[0]) / rho, (b[1] - a[1]) / rho, ca, sa, cb, sb)
    }

    #[test]
    fn below_the_exact_length_and_close_to_it() {
        let mut rng = Rng::seed(3);
        let (mut ratio_sum, mut cheap_sum) = (0.0f64, 0.0f64);
        let mut n = 0;
        for i in 0..400_000 {
            let rho = [0.3f32, 1.0, 2.0, 7.0][i % 4];
            let range = [0.01f32, 0.5, 2.0, 5.0, 20.0][(i / 4) % 5] * rho;
            let a = [
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(-PI, PI),
            ];
            let b = [
                a[0] + rng.range(-range, range),
                a[1] + rng.range(-range, range),
                rng.range(-PI, PI),
            ];
            let lb = bound(a, b, rho);
            let ex = dubins_length(&a, &b, rho);
            assert!(
                lb <= ex * (1.0 + 1e-6) + 1e-6,
                "{a:?} {b:?} rho {rho}: {lb} > {ex}"
            );
            if ex > 1e-3 {
                let pa = [libm::cosf(a[2]), libm::sinf(a[2]), 0.0, 0.0];
                let pb = [libm::cosf(b[2]), libm::sinf(b[2]), 0.0, 0.0];
                let cheap = crate::system::dubins::length_lower_bound(&a, &pa, &b, &pb, rho);
                ratio_sum += f64::from(lb / ex);
                cheap_sum += f64::from(cheap / ex);
                n += 1;
            }
        }
        let (mean, cheap) = (ratio_sum / n as f64, cheap_sum / n as f64);
        std::println!("mean bound / exact: six words {mean:.4}, cheap {cheap:.4}");
        assert!(mean > 0.99, "mean bound / exact {mean}");
        // Tighter than the cheap bound it raises.
        assert!(mean > cheap + 0.02, "six words {mean}, cheap {cheap}");
    }

    #[test]
    fn batches_give_the_bits_of_one_pose_at_a_time() {
        let mut rng = Rng::seed(9);
        let rho = 1.7;
        for n in 1..=21 {
            let poses: std::vec::Vec<[f32; 3]> = (0..n)
                .map(|_| {
                    [
                        rng.range(-6.0, 6.0),
                        rng.range(-6.0, 6.0),
                        rng.range(-PI, PI),
                    ]
                })
                .collect();
            let prep: std::vec::Vec<[f32; 4]> = poses
                .iter()
                .map(|p| [libm::cosf(p[2]), libm::sinf(p[2]), 0.0, 0.0])
                .collect();
            let to = [
                rng.range(-6.0, 6.0),
                rng.range(-6.0, 6.0),
                rng.range(-PI, PI),
            ];
            let pt = [libm::cosf(to[2]), libm::sinf(to[2]), 0.0, 0.0];
            // Start from bounds of 0, one NaN and one −∞ (kept as they are).
            let mut out = std::vec![0.0f32; n];
            out[0] = if n > 2 { f32::NAN } else { 0.0 };
            if n > 3 {
                out[1] = f32::NEG_INFINITY;
            }
            let start = out.clone();
            crate::system::dubins::raise_to_words_of(
                &poses,
                &prep,
                [to[0], to[1]],
                &pt,
                rho,
                0.5,
                &mut out,
                |x| [x[0], x[1]],
            );
            for k in 0..n {
                let l = words_lower_bound(
                    (to[0] - poses[k][0]) * (1.0 / rho),
                    (to[1] - poses[k][1]) * (1.0 / rho),
                    prep[k][0],
                    prep[k][1],
                    pt[0],
                    pt[1],
                );
                let want = if start[k].is_nan() || start[k] == f32::NEG_INFINITY {
                    start[k]
                } else {
                    Lanes::max(l * (rho * 0.5), start[k])
                };
                assert_eq!(out[k].to_bits(), want.to_bits(), "batch {n}, pose {k}");
            }
        }
    }

    #[test]
    fn near_degenerate_pairs_stay_below() {
        let mut rng = Rng::seed(5);
        let rho = 2.0;
        for _ in 0..200_000 {
            let th = rng.range(-PI, PI);
            let a = [1.0, -2.0, th];
            // Coincident, aligned ahead or behind, on or near the turning
            // circles, headings equal or opposite, each within rounding.
            let k = rng.below(6);
            let tiny = rng.range(-1e-4, 1e-4);
            let (c, s) = (libm::cosf(th), libm::sinf(th));
            let b = match k {
                0 => [a[0] + tiny, a[1] - tiny, th + tiny],
                1 => {
                    let r = rng.range(0.0, 10.0);
                    [a[0] + r * c, a[1] + r * s, th + tiny]
                }
                2 => {
                    let r = rng.range(0.0, 10.0);
                    [a[0] - r * c, a[1] - r * s, th + tiny]
                }
                3 => {
                    // On the left turning circle.
                    let phi = rng.range(-PI, PI);
                    let (cx, cy) = (a[0] - rho * s, a[1] + rho * c);
                    let r = rho * (1.0 + tiny);
                    [
                        cx + r * libm::cosf(phi),
                        cy + r * libm::sinf(phi),
                        rng.range(-PI, PI),
                    ]
                }
                4 => {
                    let r = rng.range(0.0, 10.0);
                    let phi = rng.range(-PI, PI);
                    [
                        a[0] + r * libm::cosf(phi),
                        a[1] + r * libm::sinf(phi),
                        th + PI + tiny,
                    ]
                }
                _ => {
                    let r = 4.0 * rho * (1.0 + tiny);
                    let phi = th + tiny;
                    [a[0] + r * libm::cosf(phi), a[1] + r * libm::sinf(phi), th]
                }
            };
            let b = [b[0], b[1], crate::math::wrap_angle(b[2])];
            let lb = bound(a, b, rho);
            let ex = dubins_length(&a, &b, rho);
            assert!(
                lb <= ex * (1.0 + 1e-6) + 1e-6,
                "case {k}: {a:?} {b:?}: {lb} > {ex}"
            );
        }
        assert_eq!(bound([0.0, 0.0, 0.3], [0.0, 0.0, 0.3], 1.0), 0.0);
    }
}
