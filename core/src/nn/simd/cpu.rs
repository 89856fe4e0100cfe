//! CPU feature detection without `std`: `cpuid` and `xgetbv`, as
//! `std_detect` does, cached after the first call.
//!
//! A feature counts only if the CPU reports it **and** the operating system
//! saves the registers it needs: `OSXSAVE` (CPUID.1:ECX bit 27) must be set
//! before `xgetbv` may run, XCR0 bits 1–2 (SSE and AVX state) must be set
//! for any 256-bit kernel, and bits 5–7 (opmask, upper halves of ZMM0–15,
//! ZMM16–31) for any 512-bit one.

use super::Kernel;
use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
use core::sync::atomic::{AtomicU32, Ordering};

const AVX2: u32 = 1 << 0;
const AVXVNNI: u32 = 1 << 1;
const AVX512F: u32 = 1 << 2;
const AVX512BW: u32 = 1 << 3;
const AVX512VNNI: u32 = 1 << 4;
/// Set once the other bits hold the detected features.
const DETECTED: u32 = 1 << 31;

static FEATURES: AtomicU32 = AtomicU32::new(0);

/// The detected feature bits (detecting them on the first call). Two
/// threads racing on the first call store the same value.
fn features() -> u32 {
    let f = FEATURES.load(Ordering::Relaxed);
    if f & DETECTED != 0 {
        return f;
    }
    let f = detect() | DETECTED;
    FEATURES.store(f, Ordering::Relaxed);
    f
}

fn bit(x: u32, n: u32) -> bool {
    (x >> n) & 1 == 1
}

/// Reads CPUID and XCR0.
fn detect() -> u32 {
    let max_leaf = __cpuid(0).eax;
    let l1 = __cpuid(1);
    let osxsave = bit(l1.ecx, 27);
    let avx = bit(l1.ecx, 28);
    if !osxsave || !avx || max_leaf < 7 {
        return 0;
    }
    // SAFETY: `xgetbv` is available when CPUID reports OSXSAVE (checked
    // above): the OS has enabled XSAVE and XGETBV with ECX = 0 reads XCR0.
    let xcr0 = unsafe { _xgetbv(0) };
    let ymm_state = xcr0 & 0b110 == 0b110;
    let zmm_state = ymm_state && xcr0 & 0b1110_0000 == 0b1110_0000;
    let l7 = __cpuid_count(7, 0);
    let l7_1 = __cpuid_count(7, 1);
    let mut f = 0;
    if ymm_state && bit(l7.ebx, 5) {
        f |= AVX2;
        if bit(l7_1.eax, 4) {
            f |= AVXVNNI;
        }
    }
    if zmm_state && bit(l7.ebx, 16) {
        f |= AVX512F;
        if bit(l7.ebx, 30) {
            f |= AVX512BW;
        }
        if bit(l7.ecx, 11) {
            f |= AVX512VNNI;
        }
    }
    f
}

/// Whether this CPU can run `kernel`.
pub(crate) fn supports(kernel: Kernel) -> bool {
    let need = match kernel {
        Kernel::Scalar | Kernel::Sse2 => return true,
        Kernel::Dsp => return false,
        Kernel::Avx2 => AVX2,
        Kernel::AvxVnni => AVX2 | AVXVNNI,
        Kernel::Avx512 => AVX512F | AVX512BW,
        Kernel::Avx512Vnni => AVX512F | AVX512BW | AVX512VNNI,
    };
    features() & need == need
}
