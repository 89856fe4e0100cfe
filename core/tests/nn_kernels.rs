//! Every int8 kernel gives the scalar reference's bits: the same `i32`
//! accumulators and the same `f32` costs, on random networks (widths up to
//! `MAX_WIDTH`, depths up to `MAX_LAYERS`, extreme zero points, biases,
//! multipliers and shifts, ReLU on and off), random inputs (including
//! ±1e6, infinities and NaN) and every batch size 1..=40, for each kernel
//! this CPU runs – and the VNNI kernels' layouts with `vpdpbusd` emulated,
//! so that they are exercised on CPUs without VNNI too.

use l4kde_core::nn::features::{FeatureKind, MAX_FEATURES};
use l4kde_core::nn::format::{
    trailer, CalibrationInfo, CostMap, LayerList, LayerRecord, Quant, Requant, WeightsRecord,
    MAGIC, MAX_LAYERS, MAX_WIDTH, VERSION,
};
use l4kde_core::nn::{FeatureVec, Kernel, KernelUnavailable, Mlp};
use l4kde_core::rng::Rng;

/// The byte arrays of one random network (the record borrows them).
struct Net {
    input_offset: Vec<u8>,
    input_scale: Vec<u8>,
    input_quant: Quant,
    layers: Vec<Layer>,
    cost: CostMap,
}

struct Layer {
    inputs: usize,
    outputs: usize,
    relu: bool,
    weights: Vec<u8>,
    weight_scale: Vec<u8>,
    bias: Vec<u8>,
    requant: Option<(Vec<u8>, Vec<u8>, Quant)>,
}

fn f32s(xs: impl IntoIterator<Item = f32>) -> Vec<u8> {
    xs.into_iter().flat_map(f32::to_le_bytes).collect()
}

fn i32s(xs: impl IntoIterator<Item = i32>) -> Vec<u8> {
    xs.into_iter().flat_map(i32::to_le_bytes).collect()
}

fn pick(rng: &mut Rng, lo: i32, hi: i32) -> i32 {
    let span = (i64::from(hi) - i64::from(lo) + 1).min(i64::from(u32::MAX)) as u32;
    (i64::from(lo) + i64::from(rng.below(span))) as i32
}

/// An integer in `[lo, hi]`, an end of it one time in four.
fn edge(rng: &mut Rng, lo: i32, hi: i32) -> i32 {
    match rng.below(8) {
        0 => lo,
        1 => hi,
        _ => pick(rng, lo, hi),
    }
}

fn width(rng: &mut Rng) -> usize {
    match rng.below(6) {
        0 => pick(rng, 1, MAX_WIDTH as i32) as usize,
        1 => [1, 7, 8, 9, 15, 16, 17, 24, 31, 33, 48, 63, 64, 65, 127, 128][rng.below(16) as usize],
        _ => [8, 16, 32, 32, 32, 64][rng.below(6) as usize],
    }
}

/// A random valid network: either every constant drawn from its whole
/// validated range, or like a quantised network (so that activations are
/// neither all zero nor all saturated), with extreme weights, multipliers
/// and zero multipliers here and there.
fn random_net(rng: &mut Rng) -> Net {
    let dim = pick(rng, 1, MAX_FEATURES as i32) as usize;
    let hidden = match rng.below(4) {
        0 => rng.below(MAX_LAYERS as u32) as usize,
        _ => 5,
    };
    // One network in four draws every constant from its whole range (and
    // mostly saturates); the others look quantised.
    let wild = rng.below(4) == 0;
    let mut layers = Vec::new();
    let mut prev = dim;
    for k in 0..=hidden {
        let last = k == hidden;
        let outputs = if last { 1 } else { width(rng) };
        let weights: Vec<u8> = match rng.below(12) {
            0 => vec![0x80; prev * outputs],
            1 => vec![0x7f; prev * outputs],
            _ => (0..prev * outputs).map(|_| rng.below(256) as u8).collect(),
        };
        let bias = (0..outputs).map(|_| {
            if wild {
                edge(rng, -(1 << 30), 1 << 30)
            } else {
                pick(rng, -20_000, 20_000)
            }
        });
        let bias = i32s(bias.collect::<Vec<_>>());
        let requant = (!last).then(|| {
            let m0: Vec<i32> = (0..outputs)
                .map(|_| match rng.below(16) {
                    0 => 0,
                    _ => edge(rng, 1 << 30, i32::MAX),
                })
                .collect();
            // Realistic: accumulators of ~√n·128·64 map onto ~±128.
            let typical = ((prev as f32).sqrt() * 64.0).log2() as i32;
            let shift: Vec<u8> = (0..outputs)
                .map(|_| {
                    let s = if wild {
                        edge(rng, -30, 31)
                    } else {
                        pick(rng, typical - 1, typical + 1).clamp(0, 31)
                    };
                    s as i8 as u8
                })
                .collect();
            let zp = if wild {
                edge(rng, -128, 127)
            } else {
                pick(rng, -128, -118)
            };
            (
                i32s(m0),
                shift,
                Quant {
                    scale: 0.05,
                    zero_point: zp,
                },
            )
        });
        layers.push(Layer {
            inputs: prev,
            outputs,
            relu: !last && rng.below(5) != 0,
            weights,
            weight_scale: f32s((0..outputs).map(|_| rng.range(0.001, 0.1))),
            bias,
            requant,
        });
        prev = outputs;
    }
    Net {
        input_offset: f32s((0..dim).map(|_| rng.range(-2.0, 2.0))),
        input_scale: f32s((0..dim).map(|_| rng.range(0.1, 2.0))),
        input_quant: Quant {
            scale: rng.range(0.02, 0.1),
            zero_point: edge(rng, -128, 127),
        },
        layers,
        cost: CostMap {
            offset: rng.range(-1.0, 1.0),
            scale: rng.range(0.5, 20.0),
        },
    }
}

/// The weights file of `net`.
fn encode(net: &Net) -> Vec<u8> {
    let mut layers = LayerList::new();
    for l in &net.layers {
        let rec = LayerRecord {
            inputs: l.inputs as u16,
            outputs: l.outputs as u16,
            relu: l.relu,
            weights: &l.weights,
            weight_scale: &l.weight_scale,
            bias: &l.bias,
            requant: l.requant.as_ref().map(|(m, s, q)| Requant {
                multiplier: m,
                shift: s,
                output: *q,
            }),
        };
        assert!(layers.push(rec).is_ok());
    }
    let r = WeightsRecord {
        magic: MAGIC,
        version: VERSION,
        system: "dubins",
        features: FeatureKind::Canonical,
        input_offset: &net.input_offset,
        input_scale: &net.input_scale,
        input_quant: net.input_quant,
        layers,
        cost: net.cost,
        calibration: CalibrationInfo {
            seed: 0,
            samples: 0,
        },
    };
    let mut buf = vec![0u8; 400_000];
    let n = postcard::to_slice(&r, &mut buf).expect("encode").len();
    let sum = trailer(&buf[..n]);
    buf.truncate(n);
    buf.extend_from_slice(&sum);
    buf
}

fn random_inputs(rng: &mut Rng, n: usize) -> Vec<FeatureVec> {
    (0..n)
        .map(|_| {
            let mut x = [0.0f32; MAX_FEATURES];
            for v in &mut x {
                *v = match rng.below(40) {
                    0 => f32::NAN,
                    1 => 1e6,
                    2 => -1e6,
                    3 => f32::INFINITY,
                    4 => f32::NEG_INFINITY,
                    5..=9 => rng.range(-300.0, 300.0),
                    _ => rng.range(-4.0, 4.0),
                };
            }
            x
        })
        .collect()
}

/// `mlp`'s batched results equal the reference for every batch size
/// 1..=40 of `xs`; `acc` computes a kernel's accumulators.
fn check_batches(
    label: &str,
    mlp: &Mlp<'_>,
    xs: &[FeatureVec],
    want: &[i32],
    acc: impl Fn(&[FeatureVec], &mut [i32]),
) {
    for n in 1..=xs.len() {
        let mut got = vec![i32::MIN; n];
        acc(&xs[..n], &mut got);
        assert_eq!(&got[..], &want[..n], "{label}: accumulators at batch {n}");
    }
    let mut cost = vec![f32::NAN; xs.len()];
    mlp.predict_batch(xs, &mut cost);
    for (i, (c, x)) in cost.iter().zip(xs).enumerate() {
        assert_eq!(c.to_bits(), mlp.predict(x).to_bits(), "{label}: cost {i}");
    }
}

#[test]
fn every_kernel_matches_the_scalar_reference_on_random_networks() {
    let mut rng = Rng::seed(2024);
    let mut ran = [0usize; Kernel::ALL.len()];
    let mut emulated = 0;
    let mut unfit = 0;
    let mut distinct = 0;
    for round in 0..120 {
        let net = random_net(&mut rng);
        let bytes = encode(&net);
        let mlp = Mlp::parse(&bytes, "dubins").expect("valid random network");
        let xs = random_inputs(&mut rng, 40);
        let want: Vec<i32> = xs.iter().map(|x| mlp.accumulator(x)).collect();
        let mut seen = want.clone();
        seen.sort_unstable();
        seen.dedup();
        distinct += usize::from(seen.len() > 4);
        for (k, count) in Kernel::ALL.iter().zip(ran.iter_mut()) {
            let label = format!("round {round}, {k}");
            match mlp.with_kernel(*k) {
                Ok(m) => {
                    assert_eq!(m.kernel(), *k);
                    check_batches(&label, &m, &xs, &want, |x, o| m.accumulators(x, o));
                    *count += 1;
                }
                Err(KernelUnavailable::Cpu(_)) => assert!(!k.is_supported()),
                Err(KernelUnavailable::Network(_)) => unfit += 1,
                Err(e) => panic!("{label}: {e}"),
            }
        }
        for k in [Kernel::Avx512Vnni, Kernel::AvxVnni] {
            let label = format!("round {round}, emulated {k}");
            let run = |x: &[FeatureVec], o: &mut [i32]| mlp.emulated_accumulators(k, x, o);
            let mut probe = [0i32; 1];
            if run(&xs[..1], &mut probe).is_ok() {
                check_batches(&label, &mlp, &xs, &want, |x, o| {
                    run(x, o).expect("ran before");
                });
                emulated += 1;
            }
        }
    }
    eprintln!("runs per kernel {ran:?}, emulated VNNI layouts {emulated}, unfit {unfit}, varied {distinct}");
    // The scalar reference and (on x86-64) SSE2 run every network; the
    // SIMD kernels the CPU has run most of them; most networks are not
    // degenerate (all outputs alike).
    assert_eq!(ran[0], 120);
    for (k, n) in Kernel::ALL.iter().zip(ran) {
        if k.is_supported() {
            assert!(n >= 80, "{k} ran only {n} of 120 networks");
        }
    }
    // Each VNNI layout is emulated where its register width runs: the
    // 512-bit one with AVX-512F/BW, the 256-bit one with AVX2.
    let emulable = [Kernel::Avx512, Kernel::Avx2]
        .iter()
        .filter(|k| k.is_supported())
        .count();
    assert!(
        emulated >= 80 * emulable,
        "emulated VNNI layouts ran {emulated} times ({emulable} emulable)"
    );
    assert!(
        distinct >= 50,
        "only {distinct} networks with varied outputs"
    );
}

#[test]
fn kernels_refuse_what_the_cpu_cannot_run() {
    let mut rng = Rng::seed(7);
    let net = random_net(&mut rng);
    let bytes = encode(&net);
    let mlp = Mlp::parse(&bytes, "dubins").expect("valid");
    assert!(Kernel::Scalar.is_supported());
    for k in Kernel::ALL {
        match mlp.with_kernel(k) {
            Err(KernelUnavailable::Cpu(c)) => {
                assert_eq!(c, k);
                assert!(!k.is_supported());
            }
            Ok(m) => assert_eq!(m.kernel(), k),
            Err(_) => assert!(k.is_supported()),
        }
        assert!(!k.name().is_empty());
    }
    // The kernel chosen at build time is one the CPU runs.
    assert!(mlp.kernel().is_supported());
}

#[cfg(feature = "embedded-weights")]
#[test]
fn the_dubins_network_runs_on_the_best_kernel_and_matches_its_golden_vectors() {
    use l4kde_core::nn::embedded;
    use l4kde_core::nn::golden::{cases, parse};
    let mlp = embedded::dubins().expect("embedded");
    let r = parse(embedded::DUBINS_GOLDEN).expect("golden");
    let cs: Vec<_> = cases(&r).collect();
    let xs: Vec<FeatureVec> = cs.iter().map(|c| c.features).collect();
    let best = Kernel::PREFERENCE
        .into_iter()
        .find(|k| k.is_supported())
        .expect("scalar");
    assert_eq!(mlp.kernel(), best, "the Dubins network fits every kernel");
    for k in Kernel::ALL.into_iter().filter(|k| k.is_supported()) {
        let m = mlp.with_kernel(k).expect("fits");
        let mut acc = vec![0; xs.len()];
        let mut cost = vec![0.0f32; xs.len()];
        m.accumulators(&xs, &mut acc);
        m.predict_batch(&xs, &mut cost);
        for (i, c) in cs.iter().enumerate() {
            assert_eq!(acc[i], c.accumulator, "{k}: case {i}");
            assert_eq!(cost[i].to_bits(), c.cost_bits, "{k}: case {i}");
        }
    }
}
