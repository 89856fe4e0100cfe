//! The cost of one int8 network evaluation on the host.
//!
//! ```text
//! cargo bench -p l4kde --bench nn
//! ```
//!
//! First, on the embedded Dubins network (5 canonical features, 5 × 32
//! hidden, 4 288 multiply-adds per candidate), for **every kernel this CPU
//! runs** (`Mlp::with_kernel`): nanoseconds per candidate of
//! `Mlp::predict_batch` at batches of 1, 4, 8 and 32, the multiply-adds
//! per nanosecond that makes, and the speed-up over the SSE2 kernel (the
//! path before the SIMD kernels) at the same batch, all in this process.
//! Times are **per-thread CPU time** (`CLOCK_THREAD_CPUTIME_ID`), the best
//! of 7 runs of at least 30 ms each, so other jobs on the machine inflate
//! them less than wall time.
//!
//! Beside it, the core's peak for each kind of instruction, measured here
//! with small assembly loops: the clock (a chain of dependent `add`s, one
//! per cycle), and the throughput of the inner-loop pattern of each
//! kernel on independent registers (`vpmaddwd` + `vpaddd`: 16 or 32
//! multiply-adds; `vpdpbusd`: 32 or 64), so peak = multiply-adds per
//! instruction × instructions per cycle × cycles per ns.
//!
//! Then, as before: for hidden widths 16, 32 and 64, per candidate over
//! batches of 32, `Mlp::predict_batch` (on the kernel the `Mlp` chose),
//! 32 single `Mlp::predict` calls and the whole `LearnedScorer::score_batch`
//! (features + network + lower-bound clamp, each candidate's cosine and
//! sine computed), and in brackets `score_prepared`, which reads them from
//! a cache as a planner's search does; the Euclidean scorer; and the
//! features alone (cosine and sine computed). For a load-independent figure count instructions:
//!
//! ```text
//! cargo bench -p l4kde --bench nn --no-run
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/deps/nn-<hash> --count sse2 32
//! callgrind_annotate --inclusive=yes cg.out | grep -E "predict_batch"
//! ```
//!
//! (`--count KERNEL BATCH`: 1 000 calls of `predict_batch` on the embedded
//! Dubins network, no timing. Valgrind does not run AVX-512, so only the
//! `sse2`, `scalar` and `avx2` kernels can be counted.)

use l4kde::mlp::{DenseLayer, FloatMlp};
use l4kde::quantise::quantise;
use l4kde_core::nn::features::{FeatureKind, Featurize, MAX_FEATURES};
use l4kde_core::nn::{FeatureVec, Kernel, Mlp};
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::EuclideanScorer;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::{PreparedState, System};
use std::hint::black_box;

mod timing;
use timing::time;

const BATCH: usize = 32;

fn random_mlp(widths: &[usize], rng: &mut Rng) -> FloatMlp {
    let dim = DubinsCar::feature_dim(FeatureKind::Canonical);
    let mut layers = Vec::new();
    let mut prev = dim;
    for (k, &w) in widths.iter().chain([&1]).enumerate() {
        let a = (6.0 / prev as f32).sqrt();
        layers.push(DenseLayer {
            inputs: prev,
            outputs: w,
            weights: (0..w * prev).map(|_| rng.range(-a, a)).collect(),
            bias: (0..w).map(|_| rng.range(-0.1, 0.1)).collect(),
            relu: k < widths.len(),
        });
        prev = w;
    }
    FloatMlp {
        system: "dubins".into(),
        features: "canonical".into(),
        input_offset: vec![0.0; dim],
        input_scale: vec![0.3; dim],
        layers,
        cost_offset: 0.0,
        cost_scale: 20.0,
    }
}

fn states(n: usize, rng: &mut Rng) -> Vec<[f32; 3]> {
    (0..n)
        .map(|_| {
            [
                rng.range(0.0, 10.0),
                rng.range(0.0, 10.0),
                rng.range(-std::f32::consts::PI, std::f32::consts::PI),
            ]
        })
        .collect()
}

fn network(widths: &[usize], rng: &mut Rng) -> Vec<u8> {
    let float = random_mlp(widths, rng);
    let car = DubinsCar::default();
    let cal: Vec<Vec<f32>> = (0..500)
        .map(|_| {
            let s = states(2, rng);
            let mut f = vec![0.0; 5];
            car.features(FeatureKind::Canonical, &s[0], &s[1], &mut f);
            f
        })
        .collect();
    quantise(&float, &cal, 1).expect("quantise")
}

fn bench_network(label: &str, bytes: &[u8], rng: &mut Rng) {
    let mlp = Mlp::parse(bytes, "dubins").expect("parse");
    let car = DubinsCar::default();
    let from = states(BATCH, rng);
    let to = states(1, rng)[0];
    let mut feats = [[0.0f32; MAX_FEATURES]; BATCH];
    for (f, x) in feats.iter_mut().zip(&from) {
        car.features(mlp.features(), x, &to, f);
    }
    let mut out = [0.0f32; BATCH];
    let batch = time(|| mlp.predict_batch(black_box(&feats), black_box(&mut out)));
    let single = time(|| {
        for (o, f) in out.iter_mut().zip(black_box(&feats)) {
            *o = mlp.predict(f);
        }
        black_box(&out);
    });
    let mut scorer = LearnedScorer::new::<DubinsCar>(mlp.clone()).expect("scorer");
    let score = time(|| {
        scorer.score_batch(&car, black_box(&from), black_box(&to), &mut out);
        black_box(&out);
    });
    // As a planner's search scores: each node's cosine and sine read from
    // the index's cache (prepared once, when the node was inserted).
    let pf: Vec<_> = from.iter().map(|x| car.prepare(x)).collect();
    let pt = PreparedState::new(&car, &to);
    let prepared = time(|| {
        scorer.score_prepared(&car, black_box(&from), black_box(&pf), &pt, &mut out);
        black_box(&out);
    });
    let n = BATCH as f64;
    println!(
        "{label:<28} predict_batch {:7.1} ns/cand ({:<11})  predict {:7.1} ns/cand   LearnedScorer {:7.1} ns/cand ({:5.1} prepared)",
        batch / n,
        mlp.kernel().name(),
        single / n,
        score / n,
        prepared / n
    );
}

/// `--count KERNEL BATCH [CALLS]`: no timing; 1 000 (or `CALLS`) calls of `predict_batch` on
/// the embedded Dubins network (a random 5 × 32 one without the feature)
/// with the kernel named `KERNEL`, for `valgrind --tool=callgrind`.
fn count(kernel: &str, batch: usize, calls: usize) {
    let mut rng = Rng::seed(42);
    let bytes = dubins_bytes(&mut rng);
    let mlp = Mlp::parse(&bytes, "dubins").expect("parse");
    let k = Kernel::ALL
        .into_iter()
        .find(|k| k.name() == kernel)
        .unwrap_or_else(|| panic!("no kernel {kernel}"));
    let mlp = mlp.with_kernel(k).expect("kernel");
    let feats = dubins_features(&mlp, batch, &mut rng);
    let mut out = vec![0.0f32; batch];
    for _ in 0..calls {
        mlp.predict_batch(black_box(&feats), black_box(&mut out));
    }
    black_box(&out);
}

/// The embedded Dubins network's bytes (a random 5 × 32 network when the
/// `embedded-weights` feature is off).
fn dubins_bytes(rng: &mut Rng) -> Vec<u8> {
    #[cfg(feature = "embedded-weights")]
    {
        let _ = rng;
        l4kde_core::nn::embedded::DUBINS_WEIGHTS.to_vec()
    }
    #[cfg(not(feature = "embedded-weights"))]
    {
        network(&[32; 5], rng)
    }
}

/// `n` feature vectors of random Dubins transitions toward one goal.
fn dubins_features(mlp: &Mlp<'_>, n: usize, rng: &mut Rng) -> Vec<FeatureVec> {
    let car = DubinsCar::default();
    let to = states(1, rng)[0];
    states(n, rng)
        .iter()
        .map(|x| {
            let mut f = [0.0f32; MAX_FEATURES];
            car.features(mlp.features(), x, &to, &mut f);
            f
        })
        .collect()
}

/// Multiply-adds of one evaluation: `Σ inputs · outputs` over the layers.
fn macs(mlp: &Mlp<'_>) -> usize {
    mlp.layers()
        .iter()
        .map(|l| usize::from(l.inputs) * usize::from(l.outputs))
        .sum()
}

/// Per kernel and batch size: ns per candidate, multiply-adds per ns, and
/// the speed-up over the SSE2 kernel at the same batch size.
fn bench_kernels(peaks: &[(Kernel, f64)]) {
    let mut rng = Rng::seed(7);
    let bytes = dubins_bytes(&mut rng);
    let mlp = Mlp::parse(&bytes, "dubins").expect("parse");
    let work = macs(&mlp) as f64;
    println!(
        "embedded Dubins network: {} multiply-adds per candidate; Mlp::new chose `{}`",
        work,
        mlp.kernel()
    );
    let feats = dubins_features(&mlp, 32, &mut rng);
    let batches = [1usize, 4, 8, 32];
    let mut sse2 = [f64::NAN; 4];
    let kernels: Vec<Kernel> = [Kernel::Sse2]
        .into_iter()
        .chain(Kernel::ALL.into_iter().filter(|&k| k != Kernel::Sse2))
        .collect();
    println!(
        "{:<12} {:>28} {:>28} {:>28} {:>28}   peak MAC/ns",
        "kernel", "batch 1", "batch 4", "batch 8", "batch 32"
    );
    for k in kernels {
        let m = match mlp.with_kernel(k) {
            Ok(m) => m,
            Err(e) => {
                println!("{:<12} ({e})", k.name());
                continue;
            }
        };
        let mut row = format!("{:<12}", k.name());
        for (b, &n) in batches.iter().enumerate() {
            let mut out = vec![0.0f32; n];
            let xs = &feats[..n];
            let ns = time(|| m.predict_batch(black_box(xs), black_box(&mut out))) / n as f64;
            if k == Kernel::Sse2 {
                sse2[b] = ns;
            }
            let cell = format!("{ns:6.1} ns {:5.1} MAC/ns {:5.1}×", work / ns, sse2[b] / ns);
            row.push_str(&format!(" {cell:>28}"));
        }
        let peak = peaks
            .iter()
            .find(|(p, _)| *p == k)
            .map_or(String::from("-"), |(_, v)| format!("{v:.0}"));
        println!("{row}   {peak:>6}");
    }
    // Bit-identity in this process too: every kernel, every candidate.
    let want: Vec<i32> = feats.iter().map(|x| mlp.accumulator(x)).collect();
    for k in Kernel::ALL.into_iter().filter(|k| k.is_supported()) {
        if let Ok(m) = mlp.with_kernel(k) {
            let mut got = vec![0; feats.len()];
            m.accumulators(&feats, &mut got);
            assert_eq!(got, want, "{k} differs from the scalar reference");
        }
    }
    println!("(all kernels gave the scalar reference's accumulators on these inputs)");
}

/// Measured clock and instruction throughputs (x86-64 only).
#[cfg(target_arch = "x86_64")]
mod peak {
    use super::timing::now_ns;
    use l4kde_core::nn::Kernel;
    use std::arch::asm;

    /// Best of 5: cycles per ns from a chain of dependent `add`s (one
    /// cycle each), 8 per iteration.
    pub fn ghz() -> f64 {
        let iters: u64 = 20_000_000;
        (0..5)
            .map(|_| {
                let t = now_ns();
                // SAFETY: register-only arithmetic and a counted loop.
                unsafe {
                    asm!(
                        "2:",
                        "add {x}, 1", "add {x}, 1", "add {x}, 1", "add {x}, 1",
                        "add {x}, 1", "add {x}, 1", "add {x}, 1", "add {x}, 1",
                        "dec {n}",
                        "jnz 2b",
                        x = inout(reg) 0u64 => _,
                        n = inout(reg) iters => _,
                        options(nomem, nostack),
                    );
                }
                (8 * iters) as f64 / (now_ns() - t) as f64
            })
            .fold(0.0, f64::max)
    }

    /// Runs `f(iters)` and returns iterations per ns (best of 5).
    fn rate(f: impl Fn(u64)) -> f64 {
        let iters: u64 = 5_000_000;
        (0..5)
            .map(|_| {
                let t = now_ns();
                f(iters);
                iters as f64 / (now_ns() - t) as f64
            })
            .fold(0.0, f64::max)
    }

    /// Eight independent `vpmaddwd zmm` + `vpaddd zmm` pairs per iteration.
    #[target_feature(enable = "avx512f,avx512bw")]
    unsafe fn madd_zmm(n: u64) {
        asm!(
            "2:",
            "vpmaddwd zmm0, zmm16, zmm17", "vpaddd zmm8, zmm8, zmm0",
            "vpmaddwd zmm1, zmm16, zmm17", "vpaddd zmm9, zmm9, zmm1",
            "vpmaddwd zmm2, zmm16, zmm17", "vpaddd zmm10, zmm10, zmm2",
            "vpmaddwd zmm3, zmm16, zmm17", "vpaddd zmm11, zmm11, zmm3",
            "vpmaddwd zmm4, zmm16, zmm17", "vpaddd zmm12, zmm12, zmm4",
            "vpmaddwd zmm5, zmm16, zmm17", "vpaddd zmm13, zmm13, zmm5",
            "vpmaddwd zmm6, zmm16, zmm17", "vpaddd zmm14, zmm14, zmm6",
            "vpmaddwd zmm7, zmm16, zmm17", "vpaddd zmm15, zmm15, zmm7",
            "dec {n}",
            "jnz 2b",
            n = inout(reg) n => _,
            out("zmm0") _, out("zmm1") _, out("zmm2") _, out("zmm3") _,
            out("zmm4") _, out("zmm5") _, out("zmm6") _, out("zmm7") _,
            out("zmm8") _, out("zmm9") _, out("zmm10") _, out("zmm11") _,
            out("zmm12") _, out("zmm13") _, out("zmm14") _, out("zmm15") _,
            out("zmm16") _, out("zmm17") _,
            options(nomem, nostack),
        );
    }

    /// Six independent `vpmaddwd ymm` + `vpaddd ymm` pairs per iteration.
    #[target_feature(enable = "avx2")]
    unsafe fn madd_ymm(n: u64) {
        asm!(
            "2:",
            "vpmaddwd ymm0, ymm12, ymm13", "vpaddd ymm6, ymm6, ymm0",
            "vpmaddwd ymm1, ymm12, ymm13", "vpaddd ymm7, ymm7, ymm1",
            "vpmaddwd ymm2, ymm12, ymm13", "vpaddd ymm8, ymm8, ymm2",
            "vpmaddwd ymm3, ymm12, ymm13", "vpaddd ymm9, ymm9, ymm3",
            "vpmaddwd ymm4, ymm12, ymm13", "vpaddd ymm10, ymm10, ymm4",
            "vpmaddwd ymm5, ymm12, ymm13", "vpaddd ymm11, ymm11, ymm5",
            "dec {n}",
            "jnz 2b",
            n = inout(reg) n => _,
            out("ymm0") _, out("ymm1") _, out("ymm2") _, out("ymm3") _,
            out("ymm4") _, out("ymm5") _, out("ymm6") _, out("ymm7") _,
            out("ymm8") _, out("ymm9") _, out("ymm10") _, out("ymm11") _,
            out("ymm12") _, out("ymm13") _,
            options(nomem, nostack),
        );
    }

    /// Twelve independent `vpdpbusd zmm` per iteration.
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    unsafe fn dpbusd_zmm(n: u64) {
        asm!(
            "2:",
            "vpdpbusd zmm0, zmm16, zmm17", "vpdpbusd zmm1, zmm16, zmm17",
            "vpdpbusd zmm2, zmm16, zmm17", "vpdpbusd zmm3, zmm16, zmm17",
            "vpdpbusd zmm4, zmm16, zmm17", "vpdpbusd zmm5, zmm16, zmm17",
            "vpdpbusd zmm6, zmm16, zmm17", "vpdpbusd zmm7, zmm16, zmm17",
            "vpdpbusd zmm8, zmm16, zmm17", "vpdpbusd zmm9, zmm16, zmm17",
            "vpdpbusd zmm10, zmm16, zmm17", "vpdpbusd zmm11, zmm16, zmm17",
            "dec {n}",
            "jnz 2b",
            n = inout(reg) n => _,
            out("zmm0") _, out("zmm1") _, out("zmm2") _, out("zmm3") _,
            out("zmm4") _, out("zmm5") _, out("zmm6") _, out("zmm7") _,
            out("zmm8") _, out("zmm9") _, out("zmm10") _, out("zmm11") _,
            out("zmm16") _, out("zmm17") _,
            options(nomem, nostack),
        );
    }

    /// Twelve independent VEX `vpdpbusd ymm` per iteration.
    #[target_feature(enable = "avx2,avxvnni")]
    unsafe fn dpbusd_ymm(n: u64) {
        asm!(
            "2:",
            "{{vex}} vpdpbusd ymm0, ymm12, ymm13", "{{vex}} vpdpbusd ymm1, ymm12, ymm13",
            "{{vex}} vpdpbusd ymm2, ymm12, ymm13", "{{vex}} vpdpbusd ymm3, ymm12, ymm13",
            "{{vex}} vpdpbusd ymm4, ymm12, ymm13", "{{vex}} vpdpbusd ymm5, ymm12, ymm13",
            "{{vex}} vpdpbusd ymm6, ymm12, ymm13", "{{vex}} vpdpbusd ymm7, ymm12, ymm13",
            "{{vex}} vpdpbusd ymm8, ymm12, ymm13", "{{vex}} vpdpbusd ymm9, ymm12, ymm13",
            "{{vex}} vpdpbusd ymm10, ymm12, ymm13", "{{vex}} vpdpbusd ymm11, ymm12, ymm13",
            "dec {n}",
            "jnz 2b",
            n = inout(reg) n => _,
            out("ymm0") _, out("ymm1") _, out("ymm2") _, out("ymm3") _,
            out("ymm4") _, out("ymm5") _, out("ymm6") _, out("ymm7") _,
            out("ymm8") _, out("ymm9") _, out("ymm10") _, out("ymm11") _,
            out("ymm12") _, out("ymm13") _,
            options(nomem, nostack),
        );
    }

    /// Prints the measured peaks and returns peak multiply-adds per ns per
    /// kernel.
    pub fn report() -> Vec<(Kernel, f64)> {
        let ghz = ghz();
        println!("clock: {ghz:.2} cycles/ns (dependent `add` chain)");
        let mut peaks = Vec::new();
        let mut line = |k: Kernel, what: &str, per_iter: f64, macs: f64, f: &dyn Fn(u64)| {
            let ipc = rate(f) * per_iter / ghz;
            let peak = macs * ipc * ghz;
            println!(
                "  {what:<34} {ipc:4.2}/cycle × {macs:>2} MACs × {ghz:.2} GHz = {peak:5.1} MAC/ns"
            );
            peaks.push((k, peak));
        };
        if Kernel::Avx512.is_supported() {
            // SAFETY: AVX-512F/BW checked on this line's condition.
            line(
                Kernel::Avx512,
                "vpmaddwd+vpaddd zmm (pair)",
                8.0,
                32.0,
                &|n| unsafe { madd_zmm(n) },
            );
        }
        if Kernel::Avx2.is_supported() {
            // SAFETY: AVX2 checked on this line's condition.
            line(
                Kernel::Avx2,
                "vpmaddwd+vpaddd ymm (pair)",
                6.0,
                16.0,
                &|n| unsafe { madd_ymm(n) },
            );
        }
        if Kernel::Avx512Vnni.is_supported() {
            // SAFETY: AVX-512 VNNI checked on this line's condition.
            line(
                Kernel::Avx512Vnni,
                "vpdpbusd zmm",
                12.0,
                64.0,
                &|n| unsafe { dpbusd_zmm(n) },
            );
        }
        if Kernel::AvxVnni.is_supported() {
            // SAFETY: AVX-VNNI checked on this line's condition.
            line(
                Kernel::AvxVnni,
                "vpdpbusd ymm (VEX)",
                12.0,
                32.0,
                &|n| unsafe { dpbusd_ymm(n) },
            );
        }
        peaks
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--count") {
        let kernel = args.get(i + 1).map_or("sse2", String::as_str);
        let batch = args.get(i + 2).and_then(|b| b.parse().ok()).unwrap_or(32);
        let calls = args.get(i + 3).and_then(|c| c.parse().ok()).unwrap_or(1000);
        count(kernel, batch, calls);
        return;
    }
    timing::print_cpu_kernels();
    #[cfg(target_arch = "x86_64")]
    let peaks = peak::report();
    #[cfg(not(target_arch = "x86_64"))]
    let peaks = Vec::new();
    bench_kernels(&peaks);
    println!();
    let mut rng = Rng::seed(42);
    println!("int8 MLP, canonical Dubins features (5 inputs), batches of {BATCH}, default kernel");
    for w in [16, 32, 64] {
        let bytes = network(&[w; 5], &mut rng);
        bench_network(&format!("5 × {w} hidden"), &bytes, &mut rng);
    }
    let one = network(&[32], &mut rng);
    bench_network("1 × 32 hidden", &one, &mut rng);
    #[cfg(feature = "embedded-weights")]
    bench_network(
        "embedded dubins.l4w",
        l4kde_core::nn::embedded::DUBINS_WEIGHTS,
        &mut rng,
    );
    let car = DubinsCar::default();
    let from = states(BATCH, &mut rng);
    let to = states(1, &mut rng)[0];
    let mut out = [0.0f32; BATCH];
    let mut e = EuclideanScorer;
    let eu = time(|| {
        TransitionScorer::<DubinsCar>::score_batch(&mut e, &car, black_box(&from), &to, &mut out);
        black_box(&out);
    });
    println!(
        "{:<28} {:7.1} ns/cand",
        "EuclideanScorer",
        eu / BATCH as f64
    );
    let mut feats: Vec<FeatureVec> = vec![[0.0; MAX_FEATURES]; BATCH];
    let fe = time(|| {
        for (f, x) in feats.iter_mut().zip(black_box(&from)) {
            car.features(FeatureKind::Canonical, x, &to, f);
        }
        black_box(&feats);
    });
    println!(
        "{:<28} {:7.1} ns/cand",
        "canonical features only",
        fe / BATCH as f64
    );
}
