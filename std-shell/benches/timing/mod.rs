//! What the timing benches share: their clock (per-thread CPU time, best
//! of several runs) and the line that says which kernels the CPU runs.

use std::time::Instant;

/// Prints the network kernels this CPU runs (the SIMD level the bounds'
/// lanes follow too).
pub fn print_cpu_kernels() {
    let supported: Vec<&str> = l4kde_core::nn::Kernel::ALL
        .iter()
        .filter(|k| k.is_supported())
        .map(|k| k.name())
        .collect();
    println!("kernels this CPU runs: {}", supported.join(", "));
}

/// Nanoseconds of CPU time this thread has used (wall time where that is
/// not available).
pub fn now_ns() -> u128 {
    #[cfg(target_os = "linux")]
    {
        #[repr(C)]
        struct Timespec {
            sec: i64,
            nsec: i64,
        }
        extern "C" {
            fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
        }
        const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
        let mut t = Timespec { sec: 0, nsec: 0 };
        // SAFETY: `clock_gettime` writes one `struct timespec` (two
        // 64-bit fields on 64-bit Linux) through a valid pointer.
        if unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return t.sec as u128 * 1_000_000_000 + t.nsec as u128;
        }
    }
    use std::sync::OnceLock;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_nanos()
}

/// Best-of-7 nanoseconds per call of `f`, each run at least 30 ms long.
pub fn time(mut f: impl FnMut()) -> f64 {
    let mut iters = 1u64;
    loop {
        let t = now_ns();
        for _ in 0..iters {
            f();
        }
        if now_ns() - t >= 30_000_000 {
            break;
        }
        iters *= 2;
    }
    (0..7)
        .map(|_| {
            let t = now_ns();
            for _ in 0..iters {
                f();
            }
            (now_ns() - t) as f64 / iters as f64
        })
        .fold(f64::INFINITY, f64::min)
}
