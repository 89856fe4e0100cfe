//! Tells the int8 kernel whether the target has the Cortex-M DSP extension.
//!
//! `cfg(target_feature = "dsp")` would say so, but stable Rust does not
//! set it: the Arm target features are unstable, and `rustc --print cfg
//! --target thumbv7em-none-eabihf` lists none. So this script derives it
//! from the target name, as the `cortex-m` crate does for `armv7em`: every
//! `thumbv7em-*` target (Cortex-M4, M7) has the DSP extension, and
//! `thumbv7m-*` (Cortex-M3) has not. It sets `cfg(l4kde_dsp)`, which
//! selects [`Kernel::Dsp`](src/nn/simd/mod.rs). For `thumbv7em-*-eabihf`
//! (an FPU) it also sets `cfg(l4kde_vfp)`, which takes the square root
//! from `VSQRT.F32` ([`math::sqrt`](src/math.rs)).

use std::env;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(l4kde_dsp)");
    println!("cargo::rustc-check-cfg=cfg(l4kde_vfp)");
    println!("cargo::rerun-if-changed=build.rs");
    let target = env::var("TARGET").unwrap_or_default();
    if target.starts_with("thumbv7em-") {
        println!("cargo::rustc-cfg=l4kde_dsp");
    }
    // The hard-float Cortex-M4F/M7 targets have an FPU with `VSQRT.F32`.
    if target.starts_with("thumbv7em-") && target.ends_with("eabihf") {
        println!("cargo::rustc-cfg=l4kde_vfp");
    }
}
