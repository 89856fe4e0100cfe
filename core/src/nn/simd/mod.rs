//! The int8 forward pass on SIMD units: x86-64's, chosen once at run
//! time, and the Cortex-M4/M7 DSP extension, chosen at compile time.
//!
//! An [`Mlp`](super::Mlp) runs one of seven [`Kernel`]s, all giving the
//! same bits: the portable scalar reference ([`Kernel::Scalar`], what a
//! Cortex-M3 runs), the DSP kernel of the Cortex-M4/M7 ([`Kernel::Dsp`],
//! `arm` module), the SSE2 `pmaddwd` kernel ([`Kernel::Sse2`], the x86-64
//! baseline), and four kernels that need CPU features and a re-laid-out
//! copy of the weights inside the `Mlp`:
//!
//! | kernel | instructions | activations | vector |
//! |---|---|---|---|
//! | [`Kernel::Avx512Vnni`] | `vpdpbusd` (AVX-512 VNNI) | 4 × `u8` per word | 512 bit |
//! | [`Kernel::AvxVnni`] | `vpdpbusd` (AVX-VNNI, VEX) | 4 × `u8` per word | 256 bit |
//! | [`Kernel::Avx512`] | `vpmaddwd` (AVX-512BW) | 2 × `u16` per word | 512 bit |
//! | [`Kernel::Avx2`] | `vpmaddwd` (AVX2) | 2 × `u16` per word | 256 bit |
//!
//! On x86-64, building an `Mlp` detects the CPU's features once (`cpuid`
//! and `xgetbv`, no `std`: `cpu` module) and takes the first of
//! [`Kernel::PREFERENCE`] that the CPU runs and the network fits;
//! [`Mlp::with_kernel`](super::Mlp::with_kernel) asks for a given one and
//! refuses what the CPU cannot run.
//!
//! On `thumbv7em-*` targets (Cortex-M4, M7) an `Mlp` runs [`Kernel::Dsp`]:
//! `SXTB16` and `SMLAD` through `core::arch::asm!` (the `core::arch::arm`
//! DSP intrinsics are unstable). Stable Rust does not set
//! `cfg(target_feature = "dsp")` for these targets (`rustc --print cfg`
//! lists no Arm features), so the core's build script sets
//! `cfg(l4kde_dsp)` from the target name, as the `cortex-m` crate does. It
//! reads the weights in place, from activations stored in a swizzled
//! order that `SXTB16`'s halves match, and requantises with `SMMLA`; the
//! `Mlp` keeps each hidden channel's fused constants and, for a first
//! layer of at most 8 inputs, its rows padded to 8 weights (the `arm`
//! module has the layout and why the bits are the reference's). On other
//! targets only the scalar reference exists.
//!
//! ## Layout: lanes are output channels
//!
//! A vector holds `L` `i32` accumulators (`L` = 16 or 8), one per output
//! channel of a *block* of `L` consecutive channels. An activation word
//! (32 bits) holds two (`u16`) or four (`u8`) consecutive inputs of the
//! layer; it is broadcast to every lane and multiplied with one prepared
//! weight vector holding, in lane `j`, the weights of channel `j` for the
//! inputs in that word. So a layer is `in_words` broadcasts and
//! `in_words × blocks` multiply-adds per sample, with no horizontal sums,
//! and one sample already fills every lane: small batches run at full
//! width. Up to 8 (512-bit) or 4 (256-bit) samples share each weight
//! load.
//!
//! Activations are stored **unsigned**: `u = x − lo_in ∈ [0, 255]` where
//! `x` is the reference's `code − zero point` and `lo_in` its smallest
//! value (the previous layer's [`Bounds::lo`](super::kernel::Bounds), or
//! `−128 − z_x` for the input features, where `u = code + 128`). Then
//! `Σ w·x = Σ w·u + lo_in·Σw`, and the constant `lo_in·Σw` goes into the
//! accumulator's start. That is exactly the form `vpdpbusd` needs (it
//! multiplies *unsigned* bytes by signed bytes: oneDNN's `+128` shift with
//! `128·Σw` subtracted is the case `lo_in = −128 − z_x`), and `vpmaddwd`
//! takes the same `u` as non-negative `i16`.
//!
//! ## Vector requantisation
//!
//! The rule is [`requant_act`](super::kernel::requant_act):
//! `clamp((d·M0 + c) >> s, lo, hi)` in `i64`, per channel `M0`, `c`, `s`.
//! Written as `f(d)`, it is non-decreasing in `d` (`M0 ≥ 0`), and `d` only
//! takes values in a range `[d_min, d_max]` known from the weights and the
//! input bounds. Preparation finds, per channel, `d_lo` (the last `d` with
//! `f(d) ≤ lo`, or `d_min`) and `d_hi` (the first `d ≥ d_lo` with
//! `f(d) ≥ hi`, or `d_max`), so that
//!
//! ```text
//! clamp(f(d), lo, hi) − lo = a + ((e·M0 + ρ) >> s),    e = clamp(d − d_lo, 0, d_hi − d_lo)
//!     with a = ⌊(d_lo·M0 + c) / 2^s⌋ − lo ∈ [0, 255],  ρ = (d_lo·M0 + c) mod 2^s
//! ```
//!
//! for every reachable `d`. The clamp of `e` is two `i32` min/max; the
//! accumulator starts at `lo_in·Σw − d_lo` so it *is* `d − d_lo`; and
//! since `0 ≤ e < 2^22`, `M0 < 2^31` and `ρ < 2^s ≤ 2^62`, the product and
//! sum stay below `2^63` in **unsigned** 64-bit lanes, with a *logical*
//! shift: `vpmuludq`, `vpaddq`, `vpsrlvq`, all in AVX2. The identity
//! holds when `f(d_lo) ≥ lo` and `f(d_hi) ≤ hi`, which is always true for
//! multipliers below 1 (`s ≥ 31`: `f` steps by at most 1) and is checked
//! otherwise (`plan::VecChannel::new` has the case analysis); a network
//! with a channel outside this range, a total shift below 24, or more
//! prepared data than [`PREPARED_WORDS`] runs on the SSE2 kernel instead.
//!
//! The even and odd `i32` lanes are multiplied separately (`vpmuludq` reads
//! the low word of each 64-bit lane); the odd lane is shifted right by
//! `s − 16` (pairs) or `s − 8·field` (quads) instead of `s`, so its result
//! lands directly on its field of the output word and one masked OR
//! (`vpternlogq` on AVX-512) packs it. Fields never carry into each other
//! as every value is below 256. The stored word layout of one layer is the
//! input word layout of the next, which preparation accounts for when it
//! lays out the next layer's weights (`plan::Shape::position`).
//!
//! ## Why the bits are the reference's
//!
//! Every step is integer arithmetic without overflow: the accumulators are
//! exact (`|Σ w·u| < 2^22`, well inside `i32`; `vpdpbusd` and `vpmaddwd`
//! neither saturate nor round), and the requantisation identity above is
//! exact for every reachable `d`. The last layer's accumulator
//! (`bias + Σ w·x`, the value the golden vectors pin) is the same `i32`,
//! and the cost is computed from it by the same `f32` code on every path.
//! `tests/nn_kernels.rs` checks this on random networks, inputs and batch
//! sizes for every kernel the CPU runs (the VNNI layouts also with
//! `vpdpbusd` emulated, on CPUs without VNNI).

#[cfg(all(target_arch = "arm", l4kde_dsp))]
pub(crate) mod arm;
#[cfg(target_arch = "x86_64")]
pub(crate) mod cpu;
#[cfg(target_arch = "x86_64")]
pub(crate) mod plan;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

#[cfg(target_arch = "x86_64")]
pub use plan::PREPARED_WORDS;

/// One implementation of the int8 forward pass. All give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Kernel {
    /// The portable reference: four samples per weight row in plain Rust
    /// (`kernel::dot4_scalar`); what the Cortex-M firmware runs.
    Scalar,
    /// The Cortex-M4/M7 DSP extension: `SXTB16` and the dual 16-bit
    /// multiply-accumulate `SMLAD`, four samples per weight row (the
    /// `arm` module); chosen at compile time on `thumbv7em-*` targets.
    Dsp,
    /// SSE2 `pmaddwd`, four samples per weight row (x86-64 baseline).
    Sse2,
    /// AVX2 `vpmaddwd`, 8 output channels per vector.
    Avx2,
    /// AVX-VNNI `vpdpbusd` on 256-bit vectors, 8 channels per vector.
    AvxVnni,
    /// AVX-512BW `vpmaddwd`, 16 output channels per vector.
    Avx512,
    /// AVX-512 VNNI `vpdpbusd`, 16 output channels per vector.
    Avx512Vnni,
}

impl Kernel {
    /// Every kernel, in declaration order.
    pub const ALL: [Kernel; 7] = [
        Kernel::Scalar,
        Kernel::Dsp,
        Kernel::Sse2,
        Kernel::Avx2,
        Kernel::AvxVnni,
        Kernel::Avx512,
        Kernel::Avx512Vnni,
    ];

    /// The order in which [`Mlp::new`](super::Mlp::new) tries kernels.
    /// AVX-512BW before AVX2 by measurement (the bench `nn`); the VNNI
    /// kernels first, as `vpdpbusd` does twice the multiply-adds of
    /// `vpmaddwd` per instruction. [`Kernel::Dsp`] is the only one a
    /// Cortex-M4/M7 runs besides the scalar reference.
    pub const PREFERENCE: [Kernel; 7] = [
        Kernel::Avx512Vnni,
        Kernel::AvxVnni,
        Kernel::Avx512,
        Kernel::Avx2,
        Kernel::Sse2,
        Kernel::Dsp,
        Kernel::Scalar,
    ];

    /// A short name (`"avx512-vnni"`, `"avx2"`, …).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Dsp => "arm-dsp",
            Kernel::Sse2 => "sse2",
            Kernel::Avx2 => "avx2",
            Kernel::AvxVnni => "avx-vnni",
            Kernel::Avx512 => "avx512bw",
            Kernel::Avx512Vnni => "avx512-vnni",
        }
    }

    /// Whether this CPU (and target) can run the kernel.
    pub fn is_supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            cpu::supports(self)
        }
        #[cfg(all(target_arch = "arm", l4kde_dsp))]
        {
            matches!(self, Kernel::Scalar | Kernel::Dsp)
        }
        #[cfg(not(any(target_arch = "x86_64", all(target_arch = "arm", l4kde_dsp))))]
        {
            self == Kernel::Scalar
        }
    }
}

impl core::fmt::Display for Kernel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why [`Mlp::with_kernel`](super::Mlp::with_kernel) refused a kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum KernelUnavailable {
    /// This CPU or target cannot run the kernel.
    Cpu(Kernel),
    /// The network does not fit the kernel: more prepared data than
    /// `PREPARED_WORDS`, or requantisation constants outside the vector
    /// form's range (see the [module docs](self)).
    Network(Kernel),
}

impl core::fmt::Display for KernelUnavailable {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            KernelUnavailable::Cpu(k) => write!(f, "this CPU cannot run the {k} kernel"),
            KernelUnavailable::Network(k) => {
                write!(f, "the network does not fit the {k} kernel")
            }
        }
    }
}

impl core::error::Error for KernelUnavailable {}
