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
    let k = Chord::new(dx, dy, ca, sa, cb, sb);
    let inf = V::splat(f32::INFINITY);
    let lsl = k.lsl(k.lsl_start());
    let rsr = k.rsr(k.rsr_start());
    let (lsr_start, exists) = k.lsr_start();
    let lsr = V::select(exists, k.lsr(lsr_start), inf);
    let (rsl_start, exists) = k.rsl_start();
    let rsl = V::select(exists, k.rsl(rsl_start), inf);
    let ab = k.heading_change();
    let cosine = k.rlr_cosine();
    let (exists, eacos) = k.ccc_exists(cosine);
    let rlr = V::select(exists, k.rlr(Chord::ccc_start(cosine, eacos), ab), inf);
    let cosine = k.lrl_cosine();
    let (exists, eacos) = k.ccc_exists(cosine);
    let lrl = V::select(exists, k.lrl(Chord::ccc_start(cosine, eacos), ab), inf);
    let best = lsl.min(rsr).min(lsr).min(rsl).min(rlr).min(lrl);
    finish(best)
}

/// [`words_lower_bound`] one pose at a time, the same bits, evaluating only
/// what can lower the minimum: a word that cannot exist is left out, and a
/// word is built piece by piece (its straight segment `p` or a `CCC` word's
/// middle arc, then its first arc, then its last) and dropped as soon as
/// the pieces so far are no smaller than the least word found so far, since
/// the rest only adds non-negative arc lengths. The words are taken in a
/// fixed order, the shorter of `LSL`'s and `RSR`'s straight first. On the
/// Cortex-M4F this took a learned selection (`tests/firmware`) from 310 k
/// to 274 k instructions, on the Cortex-M3 from 5.04 M to 4.33 M.
///
/// Why the bits are those of [`words_lower_bound_lanes`], whatever the
/// input (NaN and infinities included): every arc term is a
/// [`wrapped_lower`], which is `+0` or positive and never NaN, and every
/// `p` is the square root of a `max(…, 0)`, which turns NaN into `+0`; so a
/// `CSC` word is a non-negative number no smaller than its `p` (float
/// addition of non-negative terms never decreases), and a `CCC` word that
/// may exist (its cosine and margin finite) is a finite number no smaller
/// than its middle arc less acos's error. The minimum of non-negative,
/// non-NaN numbers without a `−0` has one bit pattern, whichever words are
/// left out because they cannot be below it and in whatever order the rest
/// are taken. The tests compare the two on millions of pairs, non-finite
/// ones included. For a target without SIMD registers, where the lanes form
/// runs on one lane anyway.
///
/// It also leaves out every word whose pieces so far reach `cap` (`+∞`:
/// none): the result is exact where the least word is below `cap` (none
/// of its pieces reaches `cap`), and otherwise at least the exact one. With
/// `cap` from [`words_cap`], a raised bound at most the search's limit is
/// therefore exact, and every other one stays above the limit
/// ([`crate::system::System::refine_time_lower_bounds`]): if the
/// least word `m` maps to at most the limit then `m < cap`, so it is not
/// left out; if it maps above, the result, at least `m`, maps above too
/// (the margins and the scaling are non-decreasing).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn words_lower_bound_below(
    dx: f32,
    dy: f32,
    ca: f32,
    sa: f32,
    cb: f32,
    sb: f32,
    cap: f32,
) -> f32 {
    // What a word's pieces must stay below to be built on.
    let bar = |best: f32| if best < cap { best } else { cap };
    let k = Chord::new(dx, dy, ca, sa, cb, sb);
    // LSL and RSR always exist: the one with the shorter straight first.
    let (lsl, rsr) = (k.lsl_start(), k.rsr_start());
    // A CSC word's first arc and straight, then its last arc only if the
    // first two are below the best so far.
    let lower = |best: f32, (head, tail): (f32, LastArc<f32>)| {
        if head < bar(best) {
            best.min(tail.add_to(head))
        } else {
            best
        }
    };
    let mut best = f32::INFINITY;
    if lsl.2 <= rsr.2 {
        best = lower(best, k.lsl_head(lsl));
        if rsr.2 < bar(best) {
            best = lower(best, k.rsr_head(rsr));
        }
    } else {
        best = lower(best, k.rsr_head(rsr));
        if lsl.2 < bar(best) {
            best = lower(best, k.lsl_head(lsl));
        }
    }
    let (lsr, exists) = k.lsr_start();
    if exists && lsr.3 < bar(best) {
        best = lower(best, k.lsr_head(lsr));
    }
    let (rsl, exists) = k.rsl_start();
    if exists && rsl.3 < bar(best) {
        best = lower(best, k.rsl_head(rsl));
    }
    // A CCC word's middle arc only where the word may exist, its first arc
    // only if the middle one is below the best, its last only if the first
    // two are (and α − β, which only the last arcs use, once).
    let mut ab = None;
    let mut ccc = |best: f32, cosine: f32, lrl: bool| {
        let (true, eacos) = k.ccc_exists(cosine) else {
            return best;
        };
        let start = Chord::ccc_start(cosine, eacos);
        if start.0 - start.1 >= bar(best) {
            return best;
        }
        let (head, tail) = if lrl {
            k.lrl_head(start)
        } else {
            k.rlr_head(start)
        };
        if head >= bar(best) {
            return best;
        }
        let (ab, eab) = *ab.get_or_insert_with(|| k.heading_change());
        best.min(tail.add_to(head, ab, eab))
    };
    best = ccc(best, k.rlr_cosine(), false);
    best = ccc(best, k.lrl_cosine(), true);
    finish(best)
}

/// The least length `cap` found (from `limit / k` up, in a few steps) such
/// that a six-word bound of at least `cap`, scaled by `k` as the raise
/// scales it, exceeds `limit`, so that any larger one does too (the margins
/// of [`finish`] and the product round monotonically); `+∞` (nothing is
/// left out) for a limit or scale that is not finite and positive.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
pub(crate) fn words_cap(limit: f32, k: f32) -> f32 {
    if !(limit.is_finite() && k.is_finite() && k > 0.0) {
        return f32::INFINITY;
    }
    let mut x = ((limit / k).max(0.0) + 4.0 * PI * 1e-5) / (1.0 - 1e-5);
    for _ in 0..16 {
        if !x.is_finite() {
            break;
        }
        if finish(x) * k > limit {
            return x;
        }
        x = x * (1.0 + 1e-6) + 1e-6;
    }
    f32::INFINITY
}

/// The minimum over the words, less the relative and absolute margins
/// (module docs), clamped to `[0, ∞)` with NaN as 0.
#[inline(always)]
fn finish<V: Lanes>(best: V) -> V {
    let c = V::splat;
    let best = best * c(1.0 - 1e-5) - c(4.0 * PI * 1e-5);
    let best = best.max(c(0.0));
    V::select(best.is_nan(), c(0.0), best)
}

/// The quantities every word shares, in the frame of the chord.
struct Chord<V> {
    /// The squared chord length `d²` (in units of `ρ²`).
    d2: V,
    /// The chord length `d`.
    d: V,
    /// `cos α`, `sin α`.
    c_a: V,
    s_a: V,
    /// `cos β`, `sin β`.
    c_b: V,
    s_b: V,
    /// `cos(α − β)`, `sin(α − β)`.
    c_ab: V,
    s_ab: V,
    /// Scale of the rounding of the words' components.
    scale: V,
    /// Rounding margin of the words' `p²`.
    margin: V,
}

/// The `(X, Y)` of a `CSC` word, its `p` and, for `LSR` and `RSL`, its `p`
/// less the margin (`p` itself for `LSL` and `RSR`, already taken less it).
type CscStart<V> = (V, V, V, V);

/// A `CCC` word's middle arc `mid` and its error `eacos`.
type CccStart<V> = (V, V);

/// The last arc of a `CSC` word: the complex number whose angle it is,
/// the rounding scale, and the error `p`'s uncertainty adds (`LSR`, `RSL`).
struct LastArc<V> {
    im: V,
    re: V,
    scale: V,
    extra: Option<V>,
}

impl<V: Lanes> LastArc<V> {
    /// `head` plus the arc's lower bound.
    #[inline(always)]
    fn add_to(self, head: V) -> V {
        let (q, eq) = angle(self.im, self.re, self.scale);
        let eq = match self.extra {
            Some(e) => eq + e,
            None => eq,
        };
        head + wrapped_lower(q, eq)
    }
}

impl<V: Lanes> Chord<V> {
    #[inline(always)]
    fn new(dx: V, dy: V, ca: V, sa: V, cb: V, sb: V) -> Self {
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
        Chord {
            d2,
            d,
            c_a,
            s_a,
            c_b,
            s_b,
            c_ab,
            s_ab,
            scale: d + c(4.0),
            margin: c(16.0 * ROUND) * (d2 + c(8.0)),
        }
    }

    /// LSL: (X, Y) = (d + sα − sβ, cβ − cα).
    #[inline(always)]
    fn lsl_start(&self) -> CscStart<V> {
        let c = V::splat;
        let (d, d2, s_a, s_b, c_a, c_b) = (self.d, self.d2, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d + s_a - s_b, c_b - c_a);
        let p2 = c(2.0) + d2 - c(2.0) * self.c_ab + c(2.0) * d * (s_a - s_b);
        let p = (p2 - self.margin).max(c(0.0)).sqrt();
        (x, y, p, p)
    }

    /// LSL: t = A − α, q = β − A.
    #[inline(always)]
    fn lsl(&self, start: CscStart<V>) -> V {
        let (head, tail) = self.lsl_head(start);
        tail.add_to(head)
    }

    /// LSL's first arc and straight, and what its last arc needs.
    #[inline(always)]
    fn lsl_head(&self, (x, y, p, _): CscStart<V>) -> (V, LastArc<V>) {
        let (s_a, s_b, c_a, c_b) = (self.s_a, self.s_b, self.c_a, self.c_b);
        let (t, et) = angle(y * c_a - x * s_a, x * c_a + y * s_a, self.scale);
        let tail = LastArc {
            im: s_b * x - c_b * y,
            re: c_b * x + s_b * y,
            scale: self.scale,
            extra: None,
        };
        (wrapped_lower(t, et) + p, tail)
    }

    /// RSR: (X, Y) = (d − sα + sβ, cα − cβ).
    #[inline(always)]
    fn rsr_start(&self) -> CscStart<V> {
        let c = V::splat;
        let (d, d2, s_a, s_b, c_a, c_b) = (self.d, self.d2, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d - s_a + s_b, c_a - c_b);
        let p2 = c(2.0) + d2 - c(2.0) * self.c_ab + c(2.0) * d * (s_b - s_a);
        let p = (p2 - self.margin).max(c(0.0)).sqrt();
        (x, y, p, p)
    }

    /// RSR: t = α − A, q = A − β.
    #[inline(always)]
    fn rsr(&self, start: CscStart<V>) -> V {
        let (head, tail) = self.rsr_head(start);
        tail.add_to(head)
    }

    /// RSR's first arc and straight, and what its last arc needs.
    #[inline(always)]
    fn rsr_head(&self, (x, y, p, _): CscStart<V>) -> (V, LastArc<V>) {
        let (s_a, s_b, c_a, c_b) = (self.s_a, self.s_b, self.c_a, self.c_b);
        let (t, et) = angle(s_a * x - c_a * y, c_a * x + s_a * y, self.scale);
        let tail = LastArc {
            im: y * c_b - x * s_b,
            re: x * c_b + y * s_b,
            scale: self.scale,
            extra: None,
        };
        (wrapped_lower(t, et) + p, tail)
    }

    /// p's uncertainty turns the angle of (p ± 2i) by at most δp / 2,
    /// δp ≤ √margin.
    #[inline(always)]
    fn p_error(&self) -> V {
        self.margin.sqrt() * V::splat(0.5)
    }

    /// LSR: (X, Y) = (d + sα + sβ, −cα − cβ), and whether it may exist.
    #[inline(always)]
    fn lsr_start(&self) -> (CscStart<V>, V::Mask) {
        let c = V::splat;
        let (d, d2, s_a, s_b, c_a, c_b) = (self.d, self.d2, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d + s_a + s_b, -c_a - c_b);
        let p2 = c(-2.0) + d2 + c(2.0) * self.c_ab + c(2.0) * d * (s_a + s_b);
        let exists = p2.ge(-self.margin);
        let p = p2.max(c(0.0)).sqrt();
        let p_lo = (p2 - self.margin).max(c(0.0)).sqrt();
        ((x, y, p, p_lo), exists)
    }

    /// LSR: W = (X + iY)(p + 2i), t = arg W − α, q = arg W − β.
    #[inline(always)]
    fn lsr(&self, start: CscStart<V>) -> V {
        let (head, tail) = self.lsr_head(start);
        tail.add_to(head)
    }

    /// LSR's first arc and straight, and what its last arc needs.
    #[inline(always)]
    fn lsr_head(&self, (x, y, p, p_lo): CscStart<V>) -> (V, LastArc<V>) {
        let c = V::splat;
        let (s_a, s_b, c_a, c_b) = (self.s_a, self.s_b, self.c_a, self.c_b);
        let ep = self.p_error();
        let (wr, wi) = (x * p - c(2.0) * y, y * p + c(2.0) * x);
        let ws = self.scale * (p + c(2.0));
        let (t, et) = angle(wi * c_a - wr * s_a, wr * c_a + wi * s_a, ws);
        let tail = LastArc {
            im: wi * c_b - wr * s_b,
            re: wr * c_b + wi * s_b,
            scale: ws,
            extra: Some(ep),
        };
        (wrapped_lower(t, et + ep) + p_lo, tail)
    }

    /// RSL: (X, Y) = (d − sα − sβ, cα + cβ), and whether it may exist.
    #[inline(always)]
    fn rsl_start(&self) -> (CscStart<V>, V::Mask) {
        let c = V::splat;
        let (d, d2, s_a, s_b, c_a, c_b) = (self.d, self.d2, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d - s_a - s_b, c_a + c_b);
        let p2 = c(-2.0) + d2 + c(2.0) * self.c_ab - c(2.0) * d * (s_a + s_b);
        let exists = p2.ge(-self.margin);
        let p = p2.max(c(0.0)).sqrt();
        let p_lo = (p2 - self.margin).max(c(0.0)).sqrt();
        ((x, y, p, p_lo), exists)
    }

    /// RSL: W = (X + iY)(p − 2i), t = α − arg W, q = β − arg W.
    #[inline(always)]
    fn rsl(&self, start: CscStart<V>) -> V {
        let (head, tail) = self.rsl_head(start);
        tail.add_to(head)
    }

    /// RSL's first arc and straight, and what its last arc needs.
    #[inline(always)]
    fn rsl_head(&self, (x, y, p, p_lo): CscStart<V>) -> (V, LastArc<V>) {
        let c = V::splat;
        let (s_a, s_b, c_a, c_b) = (self.s_a, self.s_b, self.c_a, self.c_b);
        let ep = self.p_error();
        let (wr, wi) = (x * p + c(2.0) * y, y * p - c(2.0) * x);
        let ws = self.scale * (p + c(2.0));
        let (t, et) = angle(s_a * wr - c_a * wi, c_a * wr + s_a * wi, ws);
        let tail = LastArc {
            im: s_b * wr - c_b * wi,
            re: c_b * wr + s_b * wi,
            scale: ws,
            extra: Some(ep),
        };
        (wrapped_lower(t, et + ep) + p_lo, tail)
    }

    /// α − β and its error, for the CCC words.
    #[inline(always)]
    fn heading_change(&self) -> (V, V) {
        angle(self.s_ab, self.c_ab, V::splat(4.0))
    }

    /// The CCC cosine's margin, and acos's error there: its slope is
    /// 1/√(1 − c²), so an error δ in c moves it by at most √(2δ) near ±1.
    #[inline(always)]
    fn acos_margins(&self) -> (V, V) {
        let c = V::splat;
        let cm = self.margin * c(0.125);
        let eacos = c(ATAN2_APPROX_ERROR) + (c(2.0) * cm).sqrt() + c(ROUND);
        (cm, eacos)
    }

    /// Whether a CCC word of cosine `k` may exist, with acos's error.
    #[inline(always)]
    fn ccc_exists(&self, k: V) -> (V::Mask, V) {
        let (cm, eacos) = self.acos_margins();
        (k.abs().lt(V::splat(1.0) + cm), eacos)
    }

    /// A CCC word's middle arc `2π − acos(k)` from its cosine `k`, with
    /// acos's error `eacos`.
    #[inline(always)]
    fn ccc_start(k: V, eacos: V) -> CccStart<V> {
        let c = V::splat;
        let k = k.max(c(-1.0)).min(c(1.0));
        let mid = c(TAU) - atan2_lanes((c(1.0) - k * k).max(c(0.0)).sqrt(), k);
        (mid, eacos)
    }

    /// RLR's cosine `(6 − d² + 2cos(α−β) + 2d(sα − sβ)) / 8`; its middle arc
    /// is `2π − acos`.
    #[inline(always)]
    fn rlr_cosine(&self) -> V {
        let c = V::splat;
        (c(6.0) - self.d2 + c(2.0) * self.c_ab + c(2.0) * self.d * (self.s_a - self.s_b)) * c(0.125)
    }

    /// RLR: t = α − A + p/2 with A = arg(cα − cβ... ), q = α − β − t + p.
    #[inline(always)]
    fn rlr(&self, start: CccStart<V>, (ab, eab): (V, V)) -> V {
        let (head, tail) = self.rlr_head(start);
        tail.add_to(head, ab, eab)
    }

    /// RLR's first and middle arcs, and what its last arc needs.
    #[inline(always)]
    fn rlr_head(&self, (mid, eacos): CccStart<V>) -> (V, CccLastArc<V>) {
        let (d, s_a, s_b, c_a, c_b) = (self.d, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d - s_a + s_b, c_a - c_b);
        let t0 = angle(s_a * x - c_a * y, c_a * x + s_a * y, self.scale);
        ccc_head(t0, mid, eacos, false)
    }

    /// LRL's cosine `(6 − d² + 2cos(α−β) + 2d(sβ − sα)) / 8`.
    #[inline(always)]
    fn lrl_cosine(&self) -> V {
        let c = V::splat;
        (c(6.0) - self.d2 + c(2.0) * self.c_ab + c(2.0) * self.d * (self.s_b - self.s_a)) * c(0.125)
    }

    /// LRL: t = −α − A + p/2 with A = atan2(cα − cβ, d + sα − sβ),
    /// q = β − α − t + p.
    #[inline(always)]
    fn lrl(&self, start: CccStart<V>, (ab, eab): (V, V)) -> V {
        let (head, tail) = self.lrl_head(start);
        tail.add_to(head, ab, eab)
    }

    /// LRL's first and middle arcs, and what its last arc needs.
    #[inline(always)]
    fn lrl_head(&self, (mid, eacos): CccStart<V>) -> (V, CccLastArc<V>) {
        let (d, s_a, s_b, c_a, c_b) = (self.d, self.s_a, self.s_b, self.c_a, self.c_b);
        let (x, y) = (d + s_a - s_b, c_a - c_b);
        // −α − A = −arg(e^{iα}(X + iY)).
        let t0 = angle(-(s_a * x + c_a * y), c_a * x - s_a * y, self.scale);
        ccc_head(t0, mid, eacos, true)
    }
}

/// A `CCC` word's first arc `t = t0 + mid/2` (lower bound and value) and
/// middle arc, from `t0` and its error, the middle arc `mid` and acos's
/// error: the head `t_lo + (mid − eacos)` and what the last arc needs.
#[inline(always)]
fn ccc_head<V: Lanes>((t0, et0): (V, V), mid: V, eacos: V, lrl: bool) -> (V, CccLastArc<V>) {
    let c = V::splat;
    let t_raw = t0 + mid * c(0.5);
    let e_t = et0 + eacos * c(0.5);
    let t_lo = wrapped_lower(t_raw, e_t);
    let t_mid = wrapped_lower(t_raw, c(0.0));
    let tail = CccLastArc {
        t_mid,
        mid,
        e: e_t + eacos,
        lrl,
    };
    (t_lo + (mid - eacos), tail)
}

/// The last arc of a `CCC` word: `q = ±(α − β) − t + mid` (`−` for `LRL`)
/// with `t` at its value `t_mid`, and the error of `t` and acos.
struct CccLastArc<V> {
    t_mid: V,
    mid: V,
    e: V,
    lrl: bool,
}

impl<V: Lanes> CccLastArc<V> {
    /// `head` plus the arc's lower bound, given `α − β` and its error.
    #[inline(always)]
    fn add_to(self, head: V, ab: V, eab: V) -> V {
        let ab = if self.lrl { -ab } else { ab };
        let q_raw = ab - self.t_mid + self.mid;
        head + wrapped_lower(q_raw, eab + self.e)
    }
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
        // Up to 72 poses: on AVX-512 CPUs pairs of sixteen lanes, rests of
        // 17–31 on a padded pair, of 9–16 on sixteen lanes, of up to eight
        // on eight.
        for n in 1..=72 {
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
                f32::INFINITY,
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

    /// The pose pairs of [`near_degenerate_pairs_stay_below`] and random
    /// ones at every range, in units of ρ, with a few non-finite inputs.
    fn pairs(rng: &mut Rng, i: usize) -> [f32; 6] {
        let th = rng.range(-PI, PI);
        let (ca, sa) = (libm::cosf(th), libm::sinf(th));
        let tiny = rng.range(-1e-4, 1e-4);
        let r = [0.0f32, 1e-3, 0.3, 1.0, 2.0, 4.0, 8.0, 30.0, 300.0][i % 9] * rng.range(0.0, 1.2);
        let phi = rng.range(-PI, PI);
        let (dx, dy, thb) = match (i / 9) % 5 {
            0 => (r * libm::cosf(phi), r * libm::sinf(phi), rng.range(-PI, PI)),
            1 => (r * ca, r * sa, th + tiny),
            2 => (-r * ca, -r * sa, th + PI + tiny),
            3 => (
                -sa + (1.0 + tiny) * libm::cosf(phi),
                ca + (1.0 + tiny) * libm::sinf(phi),
                th,
            ),
            _ => (4.0 * (1.0 + tiny) * ca, 4.0 * (1.0 + tiny) * sa, th + tiny),
        };
        let (cb, sb) = (libm::cosf(thb), libm::sinf(thb));
        let mut v = [dx, dy, ca, sa, cb, sb];
        if i % 97 == 7 {
            let bad = [
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                3e7,
                -1e19,
                f32::MAX,
            ];
            v[(i / 97) % 6] = bad[(i / 582) % 6];
            if i.is_multiple_of(5) {
                v[(i / 7) % 6] = bad[(i / 11) % 6];
            }
        }
        v
    }

    #[test]
    fn skipping_words_gives_the_bits_of_all_six() {
        let mut rng = Rng::seed(21);
        for i in 0..2_000_000 {
            let [dx, dy, ca, sa, cb, sb] = pairs(&mut rng, i);
            let all = words_lower_bound_lanes::<f32>(dx, dy, ca, sa, cb, sb);
            let skipping = words_lower_bound_below(dx, dy, ca, sa, cb, sb, f32::INFINITY);
            assert_eq!(
                all.to_bits(),
                skipping.to_bits(),
                "pair {i}: {:?}: {all} against {skipping}",
                [dx, dy, ca, sa, cb, sb]
            );
        }
    }

    /// The contract of the capped form: with the cap of a limit, a raised
    /// bound at most the limit has the exact bits, every other one stays
    /// above the limit; and the cap does leave words out.
    #[test]
    fn a_capped_bound_is_exact_up_to_the_limit_and_above_it_otherwise() {
        let mut rng = Rng::seed(33);
        let (mut exact_kept, mut dropped, mut changed) = (0, 0, 0);
        for i in 0..1_000_000 {
            let [dx, dy, ca, sa, cb, sb] = pairs(&mut rng, i);
            let k = rng.range(0.1, 2.0);
            let exact = words_lower_bound_lanes::<f32>(dx, dy, ca, sa, cb, sb);
            let cur = if i % 3 == 0 {
                0.0
            } else {
                exact * k * rng.range(0.5, 1.1)
            };
            let raise = |l: f32| Lanes::max(l * k, cur);
            let limit = match i % 7 {
                0 => f32::INFINITY,
                1 => f32::NAN,
                2 => -1.0,
                _ => raise(exact) * rng.range(0.5, 1.5),
            };
            let cap = words_cap(limit, k);
            let capped = words_lower_bound_below(dx, dy, ca, sa, cb, sb, cap);
            let (want, got) = (raise(exact), raise(capped));
            if want <= limit || !limit.is_finite() {
                assert_eq!(
                    want.to_bits(),
                    got.to_bits(),
                    "pair {i}: limit {limit}, cap {cap}"
                );
                exact_kept += 1;
            } else {
                assert!(got > limit, "pair {i}: {got} not above {limit} ({want})");
                dropped += 1;
            }
            if capped.to_bits() != exact.to_bits() {
                changed += 1;
            }
        }
        assert!(
            exact_kept > 100_000 && dropped > 100_000,
            "{exact_kept} / {dropped}"
        );
        assert!(
            changed > 10_000,
            "the cap left out words in {changed} pairs only"
        );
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
