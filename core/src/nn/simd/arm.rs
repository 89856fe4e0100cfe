//! The Cortex-M4/M7 kernel ([`Kernel::Dsp`](super::Kernel::Dsp)): the DSP
//! extension's dual 16-bit multiply-accumulate, as CMSIS-NN's int8 fully
//! connected kernels use it.
//!
//! Per four weights of a row (one 32-bit load), `SXTB16` sign-extends
//! bytes 0 and 2 into the two 16-bit halves of one register and, rotated
//! by 8, bytes 1 and 3 into another; two `PKHBT`/`PKHTB` regroup them as
//! `(w0, w1)` and `(w2, w3)`, the order of the inputs in memory. Then each
//! of the four samples loads its inputs `(x0, x1)` and `(x2, x3)` as two
//! words and adds both pairs of products to its accumulator with two
//! `SMLAD`s: 5 instructions per four weights shared by the four samples,
//! 4 per sample, for 16 multiply-adds (CMSIS-NN reorders the weights
//! offline instead to skip the regrouping; here the weights are read in
//! place from flash, and the regrouping is shared by four samples). That
//! is [`dot4_dsp`], the [`dot4`](super::super::kernel::dot4) of this
//! target.
//!
//! The batched forward pass of an `Mlp` ([`hidden4`], [`hidden4_prepared`],
//! [`hidden4_padded`], [`last4`]) goes further: it stores the activations
//! in the order of [`pos`] (the middle two of every four swapped), so
//! that the halves of `SXTB16` meet their inputs as one `LDRD` reads them
//! and no regrouping is left (15 instructions per 16 multiply-adds), and
//! it requantises with `SMMLA` ([`requant_fused`]). Groups of one or two
//! samples take the same rows on one or two samples ([`hidden_short`],
//! [`last_short`]; 6 and 9 instructions per four weights) instead of a
//! group of four padded with copies, where the network fits them (the
//! Dubins network): a bounded search that scores one candidate at a time
//! pays for one. The golden vectors of all three embedded networks (in
//! groups of 1, 2, 5, 6 and 7) and the firmware's digests check it on
//! the board.
//!
//! **Exact.** `SMLAD` multiplies signed 16-bit halves into exact 32-bit
//! products and adds them and the accumulator modulo `2^32` (it only sets
//! the sticky `Q` flag on a signed overflow, which the result ignores), so
//! every accumulator is the wrapping sum of [`dot4_scalar`]
//! for any input, summed in another order; integer addition is associative
//! and commutative, so the bits are the same. `tests/nn_kernels.rs` and the
//! golden vectors check it on the board.

use super::super::format::{LayerRecord, Requant, MAX_WIDTH};
use super::super::kernel::{dot4_scalar, Bounds};
use super::super::mlp::Acts4;
use core::arch::asm;

/// `SXTB16`: bytes 0 and 2 of `w`, sign-extended, as the low and high
/// halves.
#[inline(always)]
fn sxtb16(w: u32) -> u32 {
    let r: u32;
    // SAFETY: a register-to-register DSP instruction (present on every
    // target this module is compiled for, `cfg(l4kde_dsp)`); it touches
    // no memory and no flags.
    unsafe {
        asm!("sxtb16 {r}, {w}", r = lateout(reg) r, w = in(reg) w,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// `SXTB16` of `w` rotated right by 8: bytes 1 and 3, sign-extended.
#[inline(always)]
fn sxtb16_ror8(w: u32) -> u32 {
    let r: u32;
    // SAFETY: as in `sxtb16`.
    unsafe {
        asm!("sxtb16 {r}, {w}, ror #8", r = lateout(reg) r, w = in(reg) w,
             options(pure, nomem, nostack, preserves_flags));
    }
    r
}

/// `SMLAD`: `acc + a.lo · b.lo + a.hi · b.hi` (signed 16-bit halves,
/// wrapping 32-bit sum).
#[inline(always)]
fn smlad(a: u32, b: u32, acc: i32) -> i32 {
    let r: i32;
    // SAFETY: a register-to-register DSP instruction; no memory access.
    // It may set the sticky Q flag (never on the sums of validated
    // weights), so the flags are not declared preserved.
    unsafe {
        asm!("smlad {r}, {a}, {b}, {c}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
             c = in(reg) acc, options(pure, nomem, nostack));
    }
    r
}

/// Two consecutive `i16` inputs as one word, the first in the low half.
#[inline(always)]
fn pair(x: &[i16]) -> u32 {
    match x {
        [a, b, ..] => u32::from(*a as u16) | (u32::from(*b as u16) << 16),
        [a] => u32::from(*a as u16),
        [] => 0,
    }
}

/// How far apart (in `i16`) the four input vectors of a layer lie in the
/// forward pass's activation buffers: one [`MAX_WIDTH`] row each.
const STRIDE: usize = MAX_WIDTH;

/// [`dot4`](super::super::kernel::dot4) on the DSP extension: four
/// weights a step (module docs), the `n mod 4` last ones by the scalar
/// kernel. The same bits as [`dot4_scalar`] for every input.
///
/// When the four inputs are rows of one word-aligned activation buffer,
/// [`STRIDE`] apart (as the forward pass lays them out), the loop is
/// written in assembly: the compiler's version of it spills accumulators,
/// as it keeps a pointer per input. Otherwise the same steps run in Rust.
#[inline(always)]
pub(crate) fn dot4_dsp(row: &[u8], x: [&[i16]; 4]) -> [i32; 4] {
    let n = x.iter().fold(row.len(), |n, v| n.min(v.len()));
    let base = x[0].as_ptr();
    let strided = (base as usize).is_multiple_of(4)
        && x.iter()
            .enumerate()
            .all(|(k, v)| v.as_ptr() == base.wrapping_add(k * STRIDE));
    if strided && n.is_multiple_of(4) && n > 0 {
        // SAFETY: `row` holds `n` bytes and each `x[k]`, which starts at
        // `base + k·STRIDE`, holds `n` inputs; `base` is word-aligned and
        // so is every input word `LDRD` reads (at even multiples of 2
        // `i16` past `base + k·STRIDE`, `STRIDE` even); `n` is a positive
        // multiple of 4.
        unsafe { dot4_strided(row.as_ptr(), base, n) }
    } else {
        dot4_general(row, x, n)
    }
}

/// [`dot4_dsp`] of other inputs (a length that is not a multiple of 4,
/// inputs not laid out as the forward pass lays them out): the same steps
/// in Rust, then the `n mod 4` last weights by the scalar kernel. Out of
/// line, so that the hot path stays small enough to inline.
#[cold]
#[inline(never)]
fn dot4_general(row: &[u8], x: [&[i16]; 4], n: usize) -> [i32; 4] {
    let body = n - n % 4;
    let acc = dot4_rust(row, x, body);
    let tail = dot4_scalar(
        row.get(body..n).unwrap_or(&[]),
        x.map(|v| v.get(body..n).unwrap_or(&[])),
    );
    [
        acc[0].wrapping_add(tail[0]),
        acc[1].wrapping_add(tail[1]),
        acc[2].wrapping_add(tail[2]),
        acc[3].wrapping_add(tail[3]),
    ]
}

/// The first `body` (a multiple of 4) weights of [`dot4_dsp`] in Rust
#[inline(always)]
fn dot4_rust(row: &[u8], x: [&[i16]; 4], body: usize) -> [i32; 4] {
    let [x0, x1, x2, x3] = x.map(|v| v.get(..body).unwrap_or(&[]));
    let mut acc = [0i32; 4];
    for ((((w, a), b), c), d) in row
        .get(..body)
        .unwrap_or(&[])
        .chunks_exact(4)
        .zip(x0.chunks_exact(4))
        .zip(x1.chunks_exact(4))
        .zip(x2.chunks_exact(4))
        .zip(x3.chunks_exact(4))
    {
        let w = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        let (s02, s13) = (sxtb16(w), sxtb16_ror8(w));
        // PKHBT and PKHTB: (w0, w1) and (w2, w3).
        let w01 = (s02 & 0xffff) | (s13 << 16);
        let w23 = (s13 & 0xffff_0000) | (s02 >> 16);
        for (acc, xs) in acc.iter_mut().zip([a, b, c, d]) {
            *acc = smlad(w23, pair(&xs[2..]), smlad(w01, pair(xs), *acc));
        }
    }
    acc
}

/// The assembly loop of [`dot4_dsp`]: 17 instructions per four weights
/// of four samples (16 multiply-adds) plus 3 of loop control.
///
/// # Safety
///
/// `row` must be readable for `body` bytes, `x` word-aligned and readable
/// for `3·STRIDE + body` `i16`, and `body` a positive multiple of 4.
#[inline(always)]
unsafe fn dot4_strided(row: *const u8, x: *const i16, body: usize) -> [i32; 4] {
    let (mut a0, mut a1, mut a2, mut a3) = (0i32, 0i32, 0i32, 0i32);
    // SAFETY: the caller's contract: the loop reads the `body` bytes of
    // `row` (one unaligned word a step, which ARMv7-M allows for `LDR`)
    // and, per step `j`, the two aligned words at byte `8j` of each input
    // row `k`, at `x + k·STRIDE` (`LDRD` offsets `2·k·STRIDE` ≤ 768 bytes).
    unsafe {
        asm!(
            "2:",
            "ldr {w}, [{row}], #4",
            "sxtb16 {s}, {w}",
            "sxtb16 {t}, {w}, ror #8",
            "pkhbt {w}, {s}, {t}, lsl #16",
            "pkhtb {t}, {t}, {s}, asr #16",
            "ldrd {s}, {u}, [{x}]",
            "smlad {a0}, {w}, {s}, {a0}",
            "smlad {a0}, {t}, {u}, {a0}",
            "ldrd {s}, {u}, [{x}, #{o1}]",
            "smlad {a1}, {w}, {s}, {a1}",
            "smlad {a1}, {t}, {u}, {a1}",
            "ldrd {s}, {u}, [{x}, #{o2}]",
            "smlad {a2}, {w}, {s}, {a2}",
            "smlad {a2}, {t}, {u}, {a2}",
            "ldrd {s}, {u}, [{x}, #{o3}]",
            "smlad {a3}, {w}, {s}, {a3}",
            "smlad {a3}, {t}, {u}, {a3}",
            "add {x}, {x}, #8",
            "cmp {row}, {end}",
            "bne 2b",
            row = inout(reg) row => _,
            end = in(reg) row.wrapping_add(body),
            x = inout(reg) x => _,
            w = out(reg) _,
            s = out(reg) _,
            t = out(reg) _,
            u = out(reg) _,
            a0 = inout(reg) a0,
            a1 = inout(reg) a1,
            a2 = inout(reg) a2,
            a3 = inout(reg) a3,
            o1 = const 2 * STRIDE,
            o2 = const 4 * STRIDE,
            o3 = const 6 * STRIDE,
            options(nostack, readonly),
        );
    }
    [a0, a1, a2, a3]
}

// ---------------------------------------------------------------------------
// The forward pass of `Kernel::Dsp`: whole layers, swizzled activations and
// the requantisation fused into `SMMLA`.
// ---------------------------------------------------------------------------

/// Where activation `i` of a layer sits in the Dsp forward pass's buffers:
/// within each group of four, the middle two are swapped (`x0 x2 x1 x3`).
///
/// `SXTB16` of a weight word `w0 w1 w2 w3` gives the halves `(w0, w2)` and,
/// rotated by 8, `(w1, w3)`; with the inputs stored in this order the two
/// words that one `LDRD` reads are `(x0, x2)` and `(x1, x3)`, so each pair
/// of weights meets its pair of inputs without regrouping (no `PKHBT` or
/// `PKHTB`, and no prepared copy of the weights: the row is read in place).
/// Each layer writes its outputs at these positions, so the next one reads
/// them ready.
#[inline(always)]
pub(crate) const fn pos(i: usize) -> usize {
    (i & !3) | ((i & 1) << 1) | ((i >> 1) & 1)
}

/// Whether a hidden layer's channels all take the fused requantisation of
/// [`requant_fused`]: every total shift `s = 31 + shift` is at least 33,
/// i.e. `shift ∈ [2, 31]`.
pub(crate) fn fusable(shifts: &[u8]) -> bool {
    shifts.iter().all(|&s| (2..=31).contains(&(s as i8)))
}

/// One step of the row kernel: four weights of the row at `[row, #w]`,
/// the inputs of the four samples at `[x, #x0]`, `[x, #x1]`, … (the
/// samples' buffers [`STRIDE`] apart).
macro_rules! step {
    ($w:literal, $x0:literal, $x1:literal, $x2:literal, $x3:literal) => {
        concat!(
            "ldr {w}, [{row}, #",
            $w,
            "]\n",
            "sxtb16 {t}, {w}, ror #8\n",
            "sxtb16 {w}, {w}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x1,
            "]\n",
            "smlad {a1}, {w}, {s}, {a1}\n",
            "smlad {a1}, {t}, {u}, {a1}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x2,
            "]\n",
            "smlad {a2}, {w}, {s}, {a2}\n",
            "smlad {a2}, {t}, {u}, {a2}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x3,
            "]\n",
            "smlad {a3}, {w}, {s}, {a3}\n",
            "smlad {a3}, {t}, {u}, {a3}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x0,
            "]\n",
            "smlad {a0}, {w}, {s}, {a0}\n",
            "smlad {a0}, {t}, {u}, {a0}\n",
        )
    };
}

/// The first step of a pass: as [`step!`] at offset 0, with both pointers
/// advanced by the pass's length (`row` by `$dw` bytes, `x` by `$dx`) on
/// their first load, so that the loop needs no separate additions; the
/// later steps of the pass address from the advanced pointers.
macro_rules! first_step {
    ($dw:literal, $dx:literal) => {
        concat!(
            "ldr {w}, [{row}], #",
            $dw,
            "\n",
            "sxtb16 {t}, {w}, ror #8\n",
            "sxtb16 {w}, {w}\n",
            "ldrd {s}, {u}, [{x}, #256]\n",
            "smlad {a1}, {w}, {s}, {a1}\n",
            "smlad {a1}, {t}, {u}, {a1}\n",
            "ldrd {s}, {u}, [{x}, #512]\n",
            "smlad {a2}, {w}, {s}, {a2}\n",
            "smlad {a2}, {t}, {u}, {a2}\n",
            "ldrd {s}, {u}, [{x}, #768]\n",
            "smlad {a3}, {w}, {s}, {a3}\n",
            "smlad {a3}, {t}, {u}, {a3}\n",
            "ldrd {s}, {u}, [{x}], #",
            $dx,
            "\n",
            "smlad {a0}, {w}, {s}, {a0}\n",
            "smlad {a0}, {t}, {u}, {a0}\n",
        )
    };
}

/// The dot products of one weight row of `n` int8 weights with four
/// samples' swizzled inputs ([`pos`]), each accumulator starting at `init`:
/// `init + Σ_i w_i · x_k[pos(i)]`, wrapping, for `k = 0..4`.
///
/// Steps of 4 weights (15 instructions for 16 multiply-adds, plus 2 of
/// loop control), then the `n mod 4` last weights in Rust. (The layers
/// the embedded networks run here take [`hidden4_prepared`] and
/// [`hidden4_padded`] instead; this is the general case.) Exact for the reasons in the
/// module docs: `SMLAD`'s products are exact and its sums wrap, in any
/// order.
///
/// # Safety
///
/// `row` must be readable for `n` bytes (any alignment), `x` 8-byte
/// aligned and readable for `3·STRIDE + pos(n − 1) + 1` `i16` when
/// `n > 0` (every position below `n` rounded up to 4 of every sample).
#[inline(always)]
unsafe fn row4(row: *const u8, x: *const i16, n: usize, init: i32) -> [i32; 4] {
    let (mut a0, mut a1, mut a2, mut a3) = (init, init, init, init);
    let body = n & !3;
    // SAFETY: the caller's contract. The step loop reads the first
    // `body` bytes of the row, one unaligned word at a time (`LDR` allows
    // it on ARMv7-M), and per step the 8-byte aligned words of the
    // samples' inputs `x + k·STRIDE + [4j, 4j + 4)` (`LDRD` offsets up to
    // 768 bytes, inside the instruction's ±1020).
    unsafe {
        let steps_end = row.add(body);
        if body > 0 {
            asm!(
                "2:",
                first_step!("4", "8"),
                "cmp {row}, {end}",
                "bne 2b",
                row = inout(reg) row => _,
                x = inout(reg) x => _,
                end = in(reg) steps_end,
                w = out(reg) _,
                t = out(reg) _,
                s = out(reg) _,
                u = out(reg) _,
                a0 = inout(reg) a0,
                a1 = inout(reg) a1,
                a2 = inout(reg) a2,
                a3 = inout(reg) a3,
                options(nostack, readonly),
            );
        }
        for i in body..n {
            let w = i32::from(*row.add(i) as i8);
            let p = x.add(pos(i));
            a0 = a0.wrapping_add(w * i32::from(*p));
            a1 = a1.wrapping_add(w * i32::from(*p.add(STRIDE)));
            a2 = a2.wrapping_add(w * i32::from(*p.add(2 * STRIDE)));
            a3 = a3.wrapping_add(w * i32::from(*p.add(3 * STRIDE)));
        }
    }
    [a0, a1, a2, a3]
}

/// The requantisation rule for a channel with total shift `s = k + 32 ≥ 33`,
/// from the accumulator `acc = b + d` (bias included):
///
/// ```text
/// ⌊(acc·M0 + 2^(s−1)) / 2^s⌋ = (⌊acc·M0 / 2^32⌋ + 2^(k−1)) >> k
///                           = SMMLA(acc, M0, 2^(k−1)) >> k
/// ```
///
/// `2^(s−1) = 2^(k−1) · 2^32` is a whole multiple of `2^32`, so it passes
/// through the first floor division unchanged, and nested floor divisions
/// by powers of two compose. `SMMLA` computes `⌊(acc·M0 + r·2^32) / 2^32⌋`
/// from the exact 64-bit product: with `|acc| < 2^31`, `M0 < 2^31` and
/// `k ≤ 30` the sum is below `2^30 + 2^29` in magnitude, so nothing
/// wraps, and the result (below `2^30`) needs no `i32` saturation. Two
/// instructions instead of the reference's 64-bit multiply-add and shift.
#[inline(always)]
fn requant_fused(acc: i32, m0: i32, r: i32, k: i32) -> i32 {
    let y: i32;
    // SAFETY: register-only DSP and shift instructions; no memory, no flags.
    unsafe {
        asm!(
            "smmla {y}, {a}, {m}, {r}",
            "asr {y}, {y}, {k}",
            y = lateout(reg) y,
            a = in(reg) acc,
            m = in(reg) m0,
            r = in(reg) r,
            k = in(reg) k,
            options(pure, nomem, nostack, preserves_flags),
        );
    }
    y
}

/// `clamp(y, 0, 255)` in one `USAT`.
#[inline(always)]
fn usat8(y: i32) -> i32 {
    let r: i32;
    // SAFETY: a register-only saturation; it may set the sticky Q flag
    // (ignored), so the flags are not declared preserved.
    unsafe {
        asm!("usat {r}, #8, {y}", r = lateout(reg) r, y = in(reg) y,
             options(pure, nomem, nostack));
    }
    r
}

/// Reads the `i32` at `bytes[4·i..]`, little-endian (`0` past the end).
#[inline(always)]
fn le_i32(bytes: &[u8], i: usize) -> i32 {
    match bytes.get(4 * i..4 * i + 4) {
        Some(&[a, b, c, d]) => i32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

/// The number of output channels a layer can compute: its stated outputs,
/// limited to what its weights, biases and requantisation constants hold
/// and to [`MAX_WIDTH`] (validated weights always hold them all).
#[inline(always)]
fn channels_held(l: &LayerRecord<'_>, ni: usize, q: Option<&Requant<'_>>) -> usize {
    let mut no = usize::from(l.outputs).min(MAX_WIDTH).min(l.bias.len() / 4);
    if let Some(rows) = l.weights.len().checked_div(ni) {
        no = no.min(rows);
    }
    if let Some(q) = q {
        no = no.min(q.multiplier.len() / 4).min(q.shift.len());
    }
    no
}

/// One hidden layer of [`Kernel::Dsp`](super::Kernel::Dsp)'s forward pass
/// for four samples: from the swizzled inputs `cur` ([`pos`]) to the
/// swizzled, requantised outputs `next`, each value the reference's
/// `code − zero point`. `fused` (a layer that [`fusable`] accepts) takes
/// [`requant_fused`] with the bias as the accumulator's start; otherwise
/// each channel's [`Channel`](super::super::kernel::Channel) and
/// [`requant_act`](super::super::kernel::requant_act). The bits are the
/// reference's either way.
#[inline(always)]
pub(crate) fn hidden4(
    l: &LayerRecord<'_>,
    q: &Requant<'_>,
    bounds: Bounds,
    fused: bool,
    cur: &Acts4,
    next: &mut Acts4,
) {
    let ni = usize::from(l.inputs).min(MAX_WIDTH);
    let no = channels_held(l, ni, Some(q));
    let (lo, hi) = (bounds.lo as i32, bounds.hi as i32);
    let x = cur.0.as_ptr().cast::<i16>();
    let out = next.0.as_mut_ptr().cast::<i16>();
    let w = l.weights.as_ptr();
    match (fused, lo == 0 && hi == 255) {
        (true, true) => {
            for o in 0..no {
                let (b, m0, sh) = (le_i32(l.bias, o), le_i32(q.multiplier, o), shift(q, o));
                // SAFETY: `no ≤` the rows the weights hold, so row `o`'s
                // `ni` bytes are inside them; `cur` is four 8-byte aligned
                // rows of `MAX_WIDTH ≥ ni` inputs `STRIDE` apart (`Acts4`),
                // and `pos` keeps every position below `ni` rounded up to 4
                // `≤ MAX_WIDTH`.
                let acc = unsafe { row4(w.add(o * ni), x, ni, b) };
                let (r, k) = (1i32 << ((sh - 2) & 31), sh - 1);
                // SAFETY: `pos(o) < MAX_WIDTH` for `o < no ≤ MAX_WIDTH`,
                // inside each of the four rows of `next`.
                unsafe {
                    let p = out.add(pos(o));
                    *p = usat8(requant_fused(acc[0], m0, r, k)) as i16;
                    *p.add(STRIDE) = usat8(requant_fused(acc[1], m0, r, k)) as i16;
                    *p.add(2 * STRIDE) = usat8(requant_fused(acc[2], m0, r, k)) as i16;
                    *p.add(3 * STRIDE) = usat8(requant_fused(acc[3], m0, r, k)) as i16;
                }
            }
        }
        (true, false) => {
            for o in 0..no {
                let (b, m0, sh) = (le_i32(l.bias, o), le_i32(q.multiplier, o), shift(q, o));
                // SAFETY: as in the first arm.
                let acc = unsafe { row4(w.add(o * ni), x, ni, b) };
                let (r, k) = (1i32 << ((sh - 2) & 31), sh - 1);
                let y = |a: i32| requant_fused(a, m0, r, k).max(lo).min(hi) as i16;
                // SAFETY: as in the first arm.
                unsafe {
                    let p = out.add(pos(o));
                    *p = y(acc[0]);
                    *p.add(STRIDE) = y(acc[1]);
                    *p.add(2 * STRIDE) = y(acc[2]);
                    *p.add(3 * STRIDE) = y(acc[3]);
                }
            }
        }
        (false, _) => {
            for o in 0..no {
                let ch = super::super::kernel::Channel::new(
                    le_i32(l.bias, o),
                    le_i32(q.multiplier, o),
                    shift(q, o),
                );
                // SAFETY: as in the first arm.
                let acc = unsafe { row4(w.add(o * ni), x, ni, 0) };
                let y = |d: i32| super::super::kernel::requant_act(d, &ch, bounds);
                // SAFETY: as in the first arm.
                unsafe {
                    let p = out.add(pos(o));
                    *p = y(acc[0]);
                    *p.add(STRIDE) = y(acc[1]);
                    *p.add(2 * STRIDE) = y(acc[2]);
                    *p.add(3 * STRIDE) = y(acc[3]);
                }
            }
        }
    }
}

/// Channel `o`'s shift, sign-extended.
#[inline(always)]
fn shift(q: &Requant<'_>, o: usize) -> i32 {
    q.shift.get(o).map_or(0, |&s| i32::from(s as i8))
}

/// The last layer's accumulators (`bias + Σ w·x`, channel 0) of four
/// samples from their swizzled inputs.
#[inline(always)]
pub(crate) fn last4(l: &LayerRecord<'_>, cur: &Acts4) -> [i32; 4] {
    let ni = usize::from(l.inputs).min(MAX_WIDTH);
    if channels_held(l, ni, None) == 0 {
        return [0; 4];
    }
    // SAFETY: the layer holds at least one row of `ni` weights; `cur` as
    // in `hidden4`.
    unsafe {
        row4(
            l.weights.as_ptr(),
            cur.0.as_ptr().cast::<i16>(),
            ni,
            le_i32(l.bias, 0),
        )
    }
}

/// One hidden channel's constants for [`requant_fused`], prepared when the
/// [`Mlp`](super::super::Mlp) is built: the bias (the accumulator's start),
/// `M0`, the rounding term `2^(k−1)`, and the shift `k = s − 32` with the
/// channel's output position in the higher bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C, align(16))]
pub(crate) struct Fused {
    /// The bias.
    pub b: i32,
    /// The multiplier `M0`.
    pub m0: i32,
    /// `2^(k−1)`.
    pub r: i32,
    /// `k = s − 32 ∈ [1, 30]` in bits 0–7 (all that a register-shifted
    /// `ASR` reads), and the byte offset `2·pos(o)` of channel `o`'s
    /// output in a sample's buffer from bit 8.
    pub kpos: i32,
}

impl Fused {
    /// The constants of channel `o` with bias `b`, multiplier `m0` and
    /// `shift ∈ [2, 31]` (a layer that [`fusable`] accepts).
    pub(crate) fn new(o: usize, b: i32, m0: i32, shift: i32) -> Self {
        Fused {
            b,
            m0,
            r: 1 << ((shift - 2) & 31),
            kpos: ((shift - 1) & 0xff) | ((2 * pos(o.min(MAX_WIDTH - 1))) << 8) as i32,
        }
    }
}

/// Whether [`hidden4_prepared`] runs a layer of `ni` inputs with output
/// bounds `bounds`: one pass of 32 weights per row, and the clamp of a
/// ReLU layer with zero point −128 (`[0, 255]`, one `USAT`).
pub(crate) fn prepared_fits(ni: usize, bounds: Bounds) -> bool {
    ni == 32 && usat_bounds(bounds)
}

/// Whether a layer's output clamp is `[0, 255]` (a ReLU layer with zero
/// point −128), which one `USAT` applies.
pub(crate) fn usat_bounds(bounds: Bounds) -> bool {
    bounds.lo == 0 && bounds.hi == 255
}

/// Bytes of the padded copy of a narrow first layer that
/// [`hidden4_padded`] reads: up to 32 rows of 8.
pub(crate) const PADDED_BYTES: usize = 256;

/// Whether [`hidden4_padded`] runs a first layer of `ni` inputs and `no`
/// outputs with output bounds `bounds` (its rows padded to 8 weights).
pub(crate) fn padded_fits(ni: usize, no: usize, bounds: Bounds) -> bool {
    (1..=8).contains(&ni) && no * 8 <= PADDED_BYTES && usat_bounds(bounds)
}

/// The rows of `l` (at most 8 inputs, [`padded_fits`]) padded with zero
/// weights to 8 bytes each, for [`hidden4_padded`].
pub(crate) fn pad_rows(l: &LayerRecord<'_>) -> [u8; PADDED_BYTES] {
    let mut out = [0u8; PADDED_BYTES];
    let ni = usize::from(l.inputs);
    if (1..=8).contains(&ni) {
        for (dst, src) in out.chunks_exact_mut(8).zip(l.weights.chunks_exact(ni)) {
            dst[..ni].copy_from_slice(src);
        }
    }
    out
}

/// The row loop of [`hidden4_prepared`] and [`hidden4_padded`] in
/// assembly: per row, the accumulators start at the bias (the first
/// step's `SMLAD`s add it), the steps run (the first advancing the row by
/// `$dw` bytes, then `$step`s addressing back from it), and the four
/// sums are requantised ([`requant_fused`], `USAT`) and stored at the
/// position the row's [`Fused`] holds.
macro_rules! fused_rows {
    ($row:expr, $x:expr, $ch:expr, $no:expr, $out:expr, $dw:literal $(, $step:expr)*) => {
        asm!(
            "2:",
            "ldr {a0}, [{ch}], #16",
            concat!("ldr {w}, [{row}], #", $dw),
            "sxtb16 {t}, {w}, ror #8",
            "sxtb16 {w}, {w}",
            "ldrd {s}, {u}, [{x}, #256]",
            "smlad {a1}, {w}, {s}, {a0}",
            "smlad {a1}, {t}, {u}, {a1}",
            "ldrd {s}, {u}, [{x}, #512]",
            "smlad {a2}, {w}, {s}, {a0}",
            "smlad {a2}, {t}, {u}, {a2}",
            "ldrd {s}, {u}, [{x}, #768]",
            "smlad {a3}, {w}, {s}, {a0}",
            "smlad {a3}, {t}, {u}, {a3}",
            "ldrd {s}, {u}, [{x}]",
            "smlad {a0}, {w}, {s}, {a0}",
            "smlad {a0}, {t}, {u}, {a0}",
            $($step,)*
            "ldrd {w}, {t}, [{ch}, #-12]",
            "ldr {s}, [{ch}, #-4]",
            "smmla {a0}, {a0}, {w}, {t}",
            "smmla {a1}, {a1}, {w}, {t}",
            "smmla {a2}, {a2}, {w}, {t}",
            "smmla {a3}, {a3}, {w}, {t}",
            "asr {a0}, {a0}, {s}",
            "asr {a1}, {a1}, {s}",
            "asr {a2}, {a2}, {s}",
            "asr {a3}, {a3}, {s}",
            "usat {a0}, #8, {a0}",
            "usat {a1}, #8, {a1}",
            "usat {a2}, #8, {a2}",
            "usat {a3}, #8, {a3}",
            "add {w}, {out}, {s}, lsr #8",
            "strh {a0}, [{w}]",
            "strh {a1}, [{w}, #256]",
            "strh {a2}, [{w}, #512]",
            "strh {a3}, [{w}, #768]",
            "cmp {ch}, {end}",
            "bne 2b",
            row = inout(reg) $row => _,
            x = in(reg) $x,
            ch = inout(reg) $ch => _,
            end = in(reg) $ch.add($no),
            out = in(reg) $out,
            w = out(reg) _,
            t = out(reg) _,
            s = out(reg) _,
            u = out(reg) _,
            a0 = out(reg) _,
            a1 = out(reg) _,
            a2 = out(reg) _,
            a3 = out(reg) _,
            options(nostack),
        )
    };
}

/// [`hidden4`] of a fused layer that [`prepared_fits`] accepts, from its
/// prepared constants `chs` (one per channel, in order), as one assembly
/// loop over the rows ([`fused_rows!`]): 8 steps of [`row4`] a row, 138
/// instructions for 128 multiply-adds, nothing spilled. The bits are
/// [`hidden4`]'s.
#[inline(always)]
pub(crate) fn hidden4_prepared(l: &LayerRecord<'_>, chs: &[Fused], cur: &Acts4, next: &mut Acts4) {
    let no = channels_held(l, 32, None).min(chs.len());
    if usize::from(l.inputs) != 32 || no == 0 {
        return;
    }
    let ch = chs.as_ptr();
    // SAFETY: the loop runs rows `0..no`: row `o` is the weights' bytes
    // `[32·o, 32·o + 32)` (`no ≤` the rows they hold), read as unaligned
    // words; `x` is `Acts4`, four 8-byte aligned rows of `MAX_WIDTH ≥ 32`
    // inputs of which it reads the first 32 (`LDRD` offsets up to 824);
    // `ch` walks `chs[..no]` (16-byte aligned `Fused`, read by field
    // offsets) and stops at its end; each output goes to byte offset
    // `2·pos(o) < 2·MAX_WIDTH` of the four rows of `next`.
    unsafe {
        fused_rows!(
            l.weights.as_ptr(),
            cur.0.as_ptr().cast::<i16>(),
            ch,
            no,
            next.0.as_mut_ptr().cast::<i16>(),
            "32",
            step!("-28", "8", "264", "520", "776"),
            step!("-24", "16", "272", "528", "784"),
            step!("-20", "24", "280", "536", "792"),
            step!("-16", "32", "288", "544", "800"),
            step!("-12", "40", "296", "552", "808"),
            step!("-8", "48", "304", "560", "816"),
            step!("-4", "56", "312", "568", "824")
        );
    }
}

/// [`hidden4`] of a fused first layer that [`padded_fits`] accepts, from
/// its rows padded to 8 weights (`rows`, [`pad_rows`]) and its prepared
/// constants `chs`: two steps of [`row4`] a row in [`fused_rows!`]. The
/// padding weights are 0, so whatever the input buffer holds at the
/// positions beyond `ni` adds nothing: the bits are [`hidden4`]'s.
#[inline(always)]
pub(crate) fn hidden4_padded(
    l: &LayerRecord<'_>,
    rows: &[u8; PADDED_BYTES],
    chs: &[Fused],
    cur: &Acts4,
    next: &mut Acts4,
) {
    let no = usize::from(l.outputs).min(chs.len()).min(PADDED_BYTES / 8);
    if no == 0 {
        return;
    }
    let ch = chs.as_ptr();
    // SAFETY: the loop runs rows `0..no` of `rows` (8 bytes each, `no ≤
    // PADDED_BYTES / 8`); `x` is `Acts4`, of which it reads the first 8
    // inputs of each of the four rows (`LDRD` offsets up to 776), all
    // initialised `i16`; `ch` and the outputs as in `hidden4_prepared`.
    unsafe {
        fused_rows!(
            rows.as_ptr(),
            cur.0.as_ptr().cast::<i16>(),
            ch,
            no,
            next.0.as_mut_ptr().cast::<i16>(),
            "8",
            step!("-4", "8", "264", "520", "776")
        );
    }
}

// ---------------------------------------------------------------------------
// Short groups: one or two samples through the same fused rows.
// ---------------------------------------------------------------------------

/// Widest layer the short-group forward pass ([`hidden_short`],
/// [`last_short`]) runs: its activations are [`SHORT_WIDTH`] inputs a
/// sample, [`SHORT_STRIDE`] bytes apart, which keeps its buffers small
/// enough to clear for free.
pub(crate) const SHORT_WIDTH: usize = 32;

/// Bytes between the two samples' activations in [`ActsShort`]: the
/// offset `#64` of the second sample in `fused_rows2!` and `step2!`.
const SHORT_STRIDE: usize = 2 * SHORT_WIDTH;
const _: () = assert!(SHORT_STRIDE == 64 && core::mem::size_of::<ActsShort>() == 2 * SHORT_STRIDE);

/// The swizzled activations ([`pos`]) of up to two samples, one row of
/// [`SHORT_WIDTH`] each, 8-byte aligned for `LDRD`.
#[repr(C, align(8))]
pub(crate) struct ActsShort(pub(crate) [[i16; SHORT_WIDTH]; 2]);

/// One step of the two-sample row kernel: four weights at `[row, #w]`,
/// the two samples' inputs at `[x, #x0]` and `[x, #x1]` (9 instructions
/// for 8 multiply-adds).
macro_rules! step2 {
    ($w:literal, $x0:literal, $x1:literal) => {
        concat!(
            "ldr {w}, [{row}, #",
            $w,
            "]\n",
            "sxtb16 {t}, {w}, ror #8\n",
            "sxtb16 {w}, {w}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x1,
            "]\n",
            "smlad {a1}, {w}, {s}, {a1}\n",
            "smlad {a1}, {t}, {u}, {a1}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x0,
            "]\n",
            "smlad {a0}, {w}, {s}, {a0}\n",
            "smlad {a0}, {t}, {u}, {a0}\n",
        )
    };
}

/// One step of the one-sample row kernel: four weights at `[row, #w]`,
/// the inputs at `[x, #x0]` (6 instructions for 4 multiply-adds).
macro_rules! step1 {
    ($w:literal, $x0:literal) => {
        concat!(
            "ldr {w}, [{row}, #",
            $w,
            "]\n",
            "sxtb16 {t}, {w}, ror #8\n",
            "sxtb16 {w}, {w}\n",
            "ldrd {s}, {u}, [{x}, #",
            $x0,
            "]\n",
            "smlad {a0}, {w}, {s}, {a0}\n",
            "smlad {a0}, {t}, {u}, {a0}\n",
        )
    };
}

/// `fused_rows!` for two samples [`SHORT_STRIDE`] bytes apart.
macro_rules! fused_rows2 {
    ($row:expr, $x:expr, $ch:expr, $no:expr, $out:expr, $dw:literal $(, $step:expr)*) => {
        asm!(
            "2:",
            "ldr {a0}, [{ch}], #16",
            concat!("ldr {w}, [{row}], #", $dw),
            "sxtb16 {t}, {w}, ror #8",
            "sxtb16 {w}, {w}",
            "ldrd {s}, {u}, [{x}, #64]",
            "smlad {a1}, {w}, {s}, {a0}",
            "smlad {a1}, {t}, {u}, {a1}",
            "ldrd {s}, {u}, [{x}]",
            "smlad {a0}, {w}, {s}, {a0}",
            "smlad {a0}, {t}, {u}, {a0}",
            $($step,)*
            "ldrd {w}, {t}, [{ch}, #-12]",
            "ldr {s}, [{ch}, #-4]",
            "smmla {a0}, {a0}, {w}, {t}",
            "smmla {a1}, {a1}, {w}, {t}",
            "asr {a0}, {a0}, {s}",
            "asr {a1}, {a1}, {s}",
            "usat {a0}, #8, {a0}",
            "usat {a1}, #8, {a1}",
            "add {w}, {out}, {s}, lsr #8",
            "strh {a0}, [{w}]",
            "strh {a1}, [{w}, #64]",
            "cmp {ch}, {end}",
            "bne 2b",
            row = inout(reg) $row => _,
            x = in(reg) $x,
            ch = inout(reg) $ch => _,
            end = in(reg) $ch.add($no),
            out = in(reg) $out,
            w = out(reg) _,
            t = out(reg) _,
            s = out(reg) _,
            u = out(reg) _,
            a0 = out(reg) _,
            a1 = out(reg) _,
            options(nostack),
        )
    };
}

/// `fused_rows!` for one sample.
macro_rules! fused_rows1 {
    ($row:expr, $x:expr, $ch:expr, $no:expr, $out:expr, $dw:literal $(, $step:expr)*) => {
        asm!(
            "2:",
            "ldr {a0}, [{ch}], #16",
            concat!("ldr {w}, [{row}], #", $dw),
            "sxtb16 {t}, {w}, ror #8",
            "sxtb16 {w}, {w}",
            "ldrd {s}, {u}, [{x}]",
            "smlad {a0}, {w}, {s}, {a0}",
            "smlad {a0}, {t}, {u}, {a0}",
            $($step,)*
            "ldrd {w}, {t}, [{ch}, #-12]",
            "ldr {s}, [{ch}, #-4]",
            "smmla {a0}, {a0}, {w}, {t}",
            "asr {a0}, {a0}, {s}",
            "usat {a0}, #8, {a0}",
            "add {w}, {out}, {s}, lsr #8",
            "strh {a0}, [{w}]",
            "cmp {ch}, {end}",
            "bne 2b",
            row = inout(reg) $row => _,
            x = in(reg) $x,
            ch = inout(reg) $ch => _,
            end = in(reg) $ch.add($no),
            out = in(reg) $out,
            w = out(reg) _,
            t = out(reg) _,
            s = out(reg) _,
            u = out(reg) _,
            a0 = out(reg) _,
            options(nostack),
        )
    };
}

/// Whether the short-group forward pass runs hidden layer `k` of `ni`
/// inputs and `no` outputs with output bounds `bounds`, fused and
/// prepared: the first layer padded ([`padded_fits`], `padded`), later
/// ones one pass of 32 weights a row ([`prepared_fits`]), and every
/// output inside a short row.
pub(crate) fn short_fits(k: usize, ni: usize, no: usize, bounds: Bounds, padded: bool) -> bool {
    let rows = if k == 0 {
        padded && padded_fits(ni, no, bounds)
    } else {
        prepared_fits(ni, bounds)
    };
    rows && no <= SHORT_WIDTH
}

/// [`hidden4_prepared`] (`padded`: `None`) or [`hidden4_padded`] (the
/// first layer's padded rows) for the first `n` (1 or 2) samples of
/// short rows: the same rows, steps and requantisation on one or two
/// samples instead of four, so the same bits. The caller has checked the
/// layer with [`short_fits`].
#[inline(always)]
pub(crate) fn hidden_short(
    l: &LayerRecord<'_>,
    padded: Option<&[u8; PADDED_BYTES]>,
    chs: &[Fused],
    n: usize,
    cur: &ActsShort,
    next: &mut ActsShort,
) {
    let no = usize::from(l.outputs).min(chs.len()).min(SHORT_WIDTH);
    if no == 0 {
        return;
    }
    let ch = chs.as_ptr();
    let x = cur.0.as_ptr().cast::<i16>();
    let out = next.0.as_mut_ptr().cast::<i16>();
    // SAFETY: as in `hidden4_prepared` and `hidden4_padded`, for one or two
    // rows of `SHORT_WIDTH` inputs `SHORT_STRIDE` bytes apart: the loops
    // read the first 32 (prepared) or 8 (padded) inputs of each row
    // (`LDRD` offsets up to 120), all initialised; each output goes to
    // byte offset `2·pos(o) < 2·SHORT_WIDTH` of the rows (`no ≤
    // SHORT_WIDTH`, which `Fused::kpos` holds for `o < no`); `ch` walks
    // `chs[..no]`; the rows are those of the layer's weights (`prepared`:
    // `no ≤` their rows of 32 bytes, `short_fits` having checked 32
    // inputs) or of `padded` (8 bytes each, `no ≤ PADDED_BYTES / 8`).
    unsafe {
        match (padded, n) {
            (Some(rows), 2) => fused_rows2!(
                rows.as_ptr(),
                x,
                ch,
                no.min(PADDED_BYTES / 8),
                out,
                "8",
                step2!("-4", "8", "72")
            ),
            (Some(rows), _) => fused_rows1!(
                rows.as_ptr(),
                x,
                ch,
                no.min(PADDED_BYTES / 8),
                out,
                "8",
                step1!("-4", "8")
            ),
            (None, 2) => {
                let no = no.min(channels_held(l, 32, None));
                if usize::from(l.inputs) != 32 || no == 0 {
                    return;
                }
                fused_rows2!(
                    l.weights.as_ptr(),
                    x,
                    ch,
                    no,
                    out,
                    "32",
                    step2!("-28", "8", "72"),
                    step2!("-24", "16", "80"),
                    step2!("-20", "24", "88"),
                    step2!("-16", "32", "96"),
                    step2!("-12", "40", "104"),
                    step2!("-8", "48", "112"),
                    step2!("-4", "56", "120")
                )
            }
            (None, _) => {
                let no = no.min(channels_held(l, 32, None));
                if usize::from(l.inputs) != 32 || no == 0 {
                    return;
                }
                fused_rows1!(
                    l.weights.as_ptr(),
                    x,
                    ch,
                    no,
                    out,
                    "32",
                    step1!("-28", "8"),
                    step1!("-24", "16"),
                    step1!("-20", "24"),
                    step1!("-16", "32"),
                    step1!("-12", "40"),
                    step1!("-8", "48"),
                    step1!("-4", "56")
                )
            }
        }
    }
}

/// The last layer's accumulators (`bias + Σ w·x`, channel 0) of the first
/// `n` (1 or 2) samples of short rows: per four weights, `SXTB16` of the
/// weight word meets the swizzled inputs as two words (as in the rows
/// above), in Rust; the same exact, wrapping sums as [`last4`].
#[inline(always)]
pub(crate) fn last_short(l: &LayerRecord<'_>, n: usize, cur: &ActsShort) -> [i32; 2] {
    let ni = usize::from(l.inputs).min(SHORT_WIDTH);
    if channels_held(l, ni, None) == 0 {
        return [0; 2];
    }
    let bias = le_i32(l.bias, 0);
    let row = l.weights.get(..ni).unwrap_or(&[]);
    let mut acc = [bias; 2];
    for (a, xs) in acc.iter_mut().zip(&cur.0).take(n) {
        let body = ni & !3;
        for (w, x) in row
            .get(..body)
            .unwrap_or(&[])
            .chunks_exact(4)
            .zip(xs.chunks_exact(4))
        {
            let w = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
            // `x` holds (x0, x2, x1, x3): the halves of SXTB16 (w0, w2)
            // and, rotated, (w1, w3) meet the words (x0, x2) and (x1, x3).
            *a = smlad(sxtb16_ror8(w), pair(&x[2..]), smlad(sxtb16(w), pair(x), *a));
        }
        for (i, &w) in row.iter().enumerate().skip(body) {
            let v = xs.get(pos(i)).copied().unwrap_or(0);
            *a = a.wrapping_add(i32::from(w as i8) * i32::from(v));
        }
    }
    acc
}
