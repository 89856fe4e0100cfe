//! The fuzz targets of `l4kde::fuzz` on stable Rust, in every `cargo test`:
//! each target runs on its shipped seed corpus (`fuzz/corpus/<target>/`),
//! on every input that ever crashed it (`fuzz/regressions/<target>/`), and
//! on a bounded number of mutations of the corpus drawn from a fixed seed,
//! so a run is reproducible and CI spends about a second per target.
//!
//! A long campaign runs the same mutator longer:
//!
//! ```sh
//! L4KDE_FUZZ_ITERATIONS=1000000 L4KDE_FUZZ_SECONDS=0 \
//!   cargo test --release -p l4kde --test fuzz -- --nocapture
//! ```
//!
//! (`L4KDE_FUZZ_SECONDS=0` lifts the per-target time cap;
//! `L4KDE_FUZZ_SEED` picks another sequence.) With a nightly toolchain,
//! `fuzz/` runs the same targets under libFuzzer, guided by coverage.
//!
//! When a target panics, the input is written to
//! `target/fuzz-failures/<target>-<hash>` and the test fails, naming it:
//! move the file into `fuzz/regressions/<target>/` with the fix.

use l4kde::fuzz::{Target, TARGETS};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Mutations per target in an ordinary `cargo test`.
const DEFAULT_ITERATIONS: u64 = 3_000;
/// Wall-clock cap per target in an ordinary `cargo test`, s.
const DEFAULT_SECONDS: f64 = 4.0;

/// Tokens that readers of these formats treat specially.
const DICTIONARY: &[&[u8]] = &[
    b"nan",
    b"-nan",
    b"inf",
    b"-inf",
    b"+inf",
    b"1e39",
    b"-1e39",
    b"3.4028235e38",
    b"1e-45",
    b"-0.0",
    b"0",
    b"-1",
    b"1",
    b"2",
    b"65535",
    b"65536",
    b"4294967296",
    b"18446744073709551616",
    b"99999999999999999999999999",
    b"1e308",
    b"1e400",
    b"[]",
    b"[",
    b"]",
    b"{}",
    b"{",
    b"}",
    b"\"",
    b"'''",
    b"\"\"\"",
    b"=",
    b",",
    b":",
    b"\n",
    b"\r\n",
    b"#",
    b"null",
    b"true",
    b"false",
    b"[world]",
    b"[start]",
    b"[goal]",
    b"[params]",
    b"[propagation]",
    b"[planner]",
    b"[sweep]",
    b"system = \"trailer\"",
    b"system = \"double-pendulum\"",
    b"system = \"dubins\"",
    b"{ circle = { center = [0, 0], radius = 0 } },",
    b"{ rect = { min = [1, 1], max = [1, 1] } },",
    b"model = \"paper\"",
    b"tip_height = 1e30",
    b"heading = 0.0",
    b"heading_tolerance = 0",
    b"min_steps = 0",
    b"max_steps = 65535",
    b"step = 1e-30",
    b"\"error\":\"x\",",
    b"\"group_params\":{\"turn_rate\":1e300},",
    b"\"seed\":18446744073709551615,",
    b"cost",
    b"\xce\xa9",
    b"\xff",
    b"\0",
    b"L4KW",
    b"L4KG",
    b"\x01",
    b"\x80\x80\x80\x80\x0f",
];

/// xorshift64*: a fixed sequence from a seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// One to four stacked mutations of `input`, some borrowing from `corpus`.
fn mutate(rng: &mut Rng, input: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = v.len();
        match rng.below(10) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                v[i] = rng.next() as u8;
            }
            2 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                v.drain(i..i + n);
            }
            3 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                let copy = v[i..i + n].to_vec();
                let at = rng.below(len + 1);
                v.splice(at..at, copy);
            }
            4 | 5 => {
                let token = DICTIONARY[rng.below(DICTIONARY.len())];
                let at = rng.below(len + 1);
                v.splice(at..at, token.iter().copied());
            }
            6 if len > 0 => {
                // Replace a run of number-like bytes by a token.
                let i = rng.below(len);
                let mut j = i;
                while j < len && (v[j].is_ascii_digit() || b".-+eE".contains(&v[j])) {
                    j += 1;
                }
                let token = DICTIONARY[rng.below(DICTIONARY.len())];
                v.splice(i..j.max(i + 1).min(len), token.iter().copied());
            }
            7 if !corpus.is_empty() => {
                // Splice: a head of this input, a tail of another.
                let other = &corpus[rng.below(corpus.len())];
                let cut = rng.below(len + 1);
                let from = rng.below(other.len() + 1);
                v.truncate(cut);
                v.extend_from_slice(&other[from..]);
            }
            8 if len > 0 => {
                v.truncate(rng.below(len));
            }
            _ if len > 1 => {
                // Swap two bytes.
                let (i, j) = (rng.below(len), rng.below(len));
                v.swap(i, j);
            }
            _ => v.push(rng.next() as u8),
        }
    }
    v.truncate(1 << 16);
    v
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate lives in the workspace")
        .to_path_buf()
}

/// Every file of `dir`, sorted by name (an absent folder is empty).
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(String, Vec<u8>)> = entries
        .filter_map(Result::ok)
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).expect("a corpus file reads"),
            )
        })
        .collect();
    out.sort();
    out
}

fn env_number(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

/// FNV-1a of the input, to name a failure file.
fn hash(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Runs `target` on `data`; on a panic saves the input and says where.
fn run_one(name: &str, target: Target, data: &[u8]) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| target(data))) {
        Ok(()) => Ok(()),
        Err(p) => {
            let message = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let dir = workspace().join("target").join("fuzz-failures");
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("{name}-{:016x}", hash(data)));
            let _ = std::fs::write(&file, data);
            Err(format!(
                "target `{name}` panicked ({message}) on {} bytes, saved as {}: {:?}",
                data.len(),
                file.display(),
                String::from_utf8_lossy(&data[..data.len().min(400)])
            ))
        }
    }
}

/// Runs one target: corpus, regressions, then seeded mutations.
fn campaign(name: &str) {
    let target = TARGETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .expect("a known target");
    let root = workspace().join("fuzz");
    let corpus: Vec<Vec<u8>> = files(&root.join("corpus").join(name))
        .into_iter()
        .map(|(_, d)| d)
        .collect();
    assert!(
        !corpus.is_empty(),
        "fuzz/corpus/{name}/ has no seed: the shipped corpus is missing"
    );
    let regressions = files(&root.join("regressions").join(name));
    for (file, data) in &regressions {
        run_one(name, target, data).unwrap_or_else(|e| panic!("regression {file}: {e}"));
    }
    for data in &corpus {
        run_one(name, target, data).unwrap_or_else(|e| panic!("{e}"));
    }
    let iterations = env_number("L4KDE_FUZZ_ITERATIONS").map_or(DEFAULT_ITERATIONS, |n| n as u64);
    let seconds = env_number("L4KDE_FUZZ_SECONDS").unwrap_or(DEFAULT_SECONDS);
    let cap = (seconds > 0.0).then(|| Duration::from_secs_f64(seconds));
    let seed = env_number("L4KDE_FUZZ_SEED").map_or(0x4c34_4b44_4520_4655, |s| s as u64);
    let mut rng = Rng(seed ^ hash(name.as_bytes()) | 1);
    // Mutants that differ from their parent join the pool, so that stacked
    // mutations go deeper than one step from a seed (a bounded pool).
    let mut pool = corpus.clone();
    let start = Instant::now();
    let mut done = 0u64;
    while done < iterations && cap.is_none_or(|c| start.elapsed() < c) {
        let parent = pool[rng.below(pool.len())].clone();
        let child = mutate(&mut rng, &parent, &corpus);
        run_one(name, target, &child).unwrap_or_else(|e| panic!("{e}"));
        if pool.len() < 256 && rng.below(8) == 0 {
            pool.push(child);
        }
        done += 1;
    }
    eprintln!(
        "fuzz {name}: {} seeds, {} regressions, {done} mutated inputs in {:.2} s, no panic",
        corpus.len(),
        regressions.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(
        done >= iterations.min(200),
        "fuzz {name}: only {done} inputs ran within the time cap"
    );
}

#[test]
fn every_target_has_a_test_and_a_cargo_fuzz_target() {
    let names: Vec<&str> = TARGETS.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names,
        [
            "scene",
            "bench_file",
            "weights",
            "golden",
            "dataset",
            "records"
        ]
    );
    for n in names {
        let f = workspace()
            .join("fuzz")
            .join("fuzz_targets")
            .join(format!("{n}.rs"));
        let text = std::fs::read_to_string(&f).unwrap_or_else(|_| panic!("{f:?} is missing"));
        assert!(text.contains(&format!("l4kde::fuzz::{n}(")), "{f:?}");
    }
}

/// The seeds are valid files: each is accepted by its reader (so the
/// mutations start from inputs that reach the deep checks).
#[test]
fn the_seed_corpus_is_valid() {
    let root = workspace().join("fuzz").join("corpus");
    for (file, data) in files(&root.join("scene")) {
        let text = String::from_utf8(data).unwrap();
        l4kde::scene::Scene::parse(&text, &file).unwrap_or_else(|e| panic!("{e}"));
    }
    for (file, data) in files(&root.join("weights")) {
        let system = file.trim_end_matches(".l4w");
        l4kde_core::nn::Mlp::parse(&data, system).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
    for (file, data) in files(&root.join("golden")) {
        l4kde_core::nn::golden::parse(&data).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
    for (file, data) in files(&root.join("dataset")) {
        let t = l4kde::dataset::parse(&file, std::str::from_utf8(&data).unwrap()).unwrap();
        assert!(t.rows() > 0, "{file}");
    }
    for (file, data) in files(&root.join("records")) {
        let r = l4kde::results::read_records(&data, &file).unwrap();
        assert!(!r.lines.is_empty(), "{file}");
    }
}

#[test]
fn fuzz_scene() {
    campaign("scene");
}

#[test]
fn fuzz_bench_file() {
    campaign("bench_file");
}

#[test]
fn fuzz_weights() {
    campaign("weights");
}

#[test]
fn fuzz_golden() {
    campaign("golden");
}

#[test]
fn fuzz_dataset() {
    campaign("dataset");
}

#[test]
fn fuzz_records() {
    campaign("records");
}
