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
//! place from flash, and the regrouping is shared by four samples).
//!
//! **Exact.** `SMLAD` multiplies signed 16-bit halves into exact 32-bit
//! products and adds them and the accumulator modulo `2^32` (it only sets
//! the sticky `Q` flag on a signed overflow, which the result ignores), so
//! every accumulator is the wrapping sum of [`dot4_scalar`]
//! for any input, summed in another order; integer addition is associative
//! and commutative, so the bits are the same. `tests/nn_kernels.rs` and the
//! golden vectors check it on the board.

use super::super::format::MAX_WIDTH;
use super::super::kernel::dot4_scalar;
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
