//! Sharded benchmarks and datasets through the built binary and the
//! scripts: the shards of a bench partition its runs, merge into the
//! tables of an unsharded run, resume one by one, and every wrong merge is
//! refused with the file and the line; a sharded dataset concatenates to
//! the unsharded file and trains the same network.
//!
//! Every bench here is bounded by iterations (`--max-iterations`, with
//! `--time-limit inf`), so a run's tree – its iteration count and digest –
//! is the same however the machine is loaded; times are masked out of
//! every comparison.
//!
//! The GNU parallel test needs `parallel` on PATH (Debian: `apt-get
//! install parallel`; `.ci/run` installs it). Without it the test prints
//! why and passes on a developer's machine, but fails when the environment
//! variable `CI` is set, so CI cannot skip it silently.

use l4kde::results::{cells, read_records, Cell, RunKey, RunRecord};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_l4kde");

/// The small bench: the quick bench's scene and turn rates, two planners,
/// both selectors, three seeds: 2 × 2 × 2 × 3 = 24 runs.
const SMALL: &[&str] = &[
    "--quick",
    "--planners",
    "rrt,sst",
    "--seeds",
    "3",
    "--time-limit",
    "inf",
    "--max-iterations",
    "3000",
];
const SMALL_RUNS: usize = 24;

/// The quick bench of the CI test (every planner, both selectors, two
/// turn rates, three seeds: 72 runs), its half-second time limit replaced
/// by an iteration budget.
const QUICK: &[&str] = &["--quick", "--time-limit", "inf", "--max-iterations", "3000"];

/// `bench` with the value of `option` replaced by `value`.
fn with<'a>(bench: &[&'a str], option: &str, value: &'a str) -> Vec<&'a str> {
    let mut args = bench.to_vec();
    let at = args.iter().position(|a| *a == option).unwrap() + 1;
    args[at] = value;
    args
}

/// A fresh folder under the target's temporary folder.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("bench_shards")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `l4kde ARGS EXTRA`; ARGS starting with an option are a bench's
/// (as the scripts take them), so `bench` goes in front, and a bench draws
/// no progress bar.
fn l4kde(args: &[&str], extra: &[&str]) -> Output {
    let mut c = Command::new(BIN);
    let bench = match args.first() {
        Some(a) if a.starts_with('-') => {
            c.arg("bench");
            true
        }
        Some(&a) => a == "bench",
        None => false,
    };
    c.args(args).args(extra);
    if bench {
        c.arg("--no-progress");
    }
    c.output().expect("the l4kde binary runs")
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn ok(args: &[&str], extra: &[&str]) -> String {
    let out = l4kde(args, extra);
    assert!(out.status.success(), "{args:?} {extra:?}\n{}", text(&out));
    text(&out)
}

fn refused(args: &[&str], extra: &[&str]) -> String {
    let out = l4kde(args, extra);
    assert!(!out.status.success(), "{args:?} {extra:?} was accepted");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn records(dir: &Path) -> Vec<RunRecord> {
    let bytes = std::fs::read(dir.join("runs.jsonl")).unwrap();
    let read = read_records(&bytes, "runs.jsonl").unwrap();
    assert!(read.torn.is_none());
    read.records()
}

/// What must not depend on the machine, by run.
type Facts = (u64, Option<String>, bool, Option<String>, u64, Option<u64>);

fn by_key(rs: &[RunRecord]) -> BTreeMap<RunKey, Facts> {
    let map: BTreeMap<_, _> = rs
        .iter()
        .map(|r| {
            (
                r.key(),
                (
                    r.iterations,
                    r.digest.clone(),
                    r.solved,
                    r.error.clone(),
                    r.tree_nodes,
                    r.cost.map(f64::to_bits),
                ),
            )
        })
        .collect();
    assert_eq!(map.len(), rs.len(), "a run is recorded more than once");
    map
}

fn untimed(rs: &[RunRecord]) -> Vec<Cell> {
    let mut rs = rs.to_vec();
    l4kde::results::sort_canonical(&mut rs);
    cells(&rs)
        .into_iter()
        .map(|c| Cell {
            mean_s: None,
            std_s: None,
            median_s: None,
            selection_us_per_iteration: None,
            ..c
        })
        .collect()
}

/// Text with every decimal number (every time, and the costs, which the
/// records compare exactly) replaced by `#`, and bold (the fastest mean)
/// removed; whole numbers – runs, successes, iterations, tree sizes,
/// seeds – stay.
fn masked(text: &str) -> String {
    let text = text.replace("**", "");
    let mut out = String::with_capacity(text.len());
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        if number.contains('.') {
            out.push('#');
        } else {
            out.push_str(number);
        }
        number.clear();
    };
    for c in text.chars() {
        if c.is_ascii_digit() || (c == '.' && !number.is_empty()) {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
}

/// Every file under `dir`, relative to it, without the shards' folders.
fn files(dir: &Path) -> BTreeSet<String> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeSet<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().display().to_string();
            // The shards' folders and logs, and the records a merge
            // made again (resumed shards) moved aside.
            if rel.starts_with("shard-")
                || rel.starts_with("slurm-")
                || rel == "parallel.log"
                || rel == "runs.jsonl.previous"
            {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(rel);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

/// Checks that `merged` holds what the unsharded run `whole` holds: the
/// same runs with the same trees, the same table cells, the same files,
/// and the same tables, report and OMPL logs but for their times.
fn assert_same_results(whole: &Path, merged: &Path) {
    let (a, b) = (records(whole), records(merged));
    assert_eq!(by_key(&a), by_key(&b), "the same runs and trees");
    assert_eq!(untimed(&a), untimed(&b), "the same table cells");
    let fs = files(whole);
    assert_eq!(fs, files(merged), "the same files");
    let mut compared = 0;
    for f in &fs {
        if f.ends_with(".md") || f.ends_with(".csv") || f.ends_with(".log") {
            let read = |d: &Path| std::fs::read_to_string(d.join(f)).unwrap();
            assert_eq!(masked(&read(whole)), masked(&read(merged)), "{f}");
            compared += 1;
        }
    }
    assert!(compared >= 4, "tables, report and logs compared: {fs:?}");
}

/// The unsharded reference run of a bench, made once per test binary.
fn reference(name: &'static str, bench: &'static [&'static str]) -> PathBuf {
    static SMALL_REF: OnceLock<PathBuf> = OnceLock::new();
    static QUICK_REF: OnceLock<PathBuf> = OnceLock::new();
    let cell = if name == "small" {
        &SMALL_REF
    } else {
        &QUICK_REF
    };
    cell.get_or_init(|| {
        let out = scratch(&format!("reference-{name}"));
        ok(bench, &["--out", s(&out), "--jobs", "2"]);
        out
    })
    .clone()
}

/// Runs the `n` shards of `bench` one after the other into `dir/shard-K`.
fn run_shards(dir: &Path, bench: &[&str], n: usize) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let out = dir.join(format!("shard-{k}"));
            let spec = format!("{k}/{n}");
            let stdout = ok(bench, &["--shard", &spec, "--out", s(&out), "--jobs", "1"]);
            assert!(stdout.contains(&format!("shard {spec}: ")), "{stdout}");
            assert!(!out.join("table1.md").exists(), "a shard writes no tables");
            out
        })
        .collect()
}

fn merge(bench: &[&str], out: &Path, shards: &[PathBuf], extra: &[&str]) -> Output {
    let mut args: Vec<&str> = bench.to_vec();
    args.extend(["--report-only", "--out", s(out), "--merge"]);
    args.extend(shards.iter().map(|p| s(p)));
    l4kde(&args, extra)
}

#[test]
fn shards_partition_the_bench_and_merge_into_the_unsharded_tables() {
    let whole = reference("small", SMALL);
    let all = by_key(&records(&whole));
    assert_eq!(all.len(), SMALL_RUNS);
    // Fewer shards than seeds, more than seeds, and more than runs.
    for n in [2, 5, 30] {
        let dir = scratch(&format!("partition-{n}"));
        let shards = run_shards(&dir, SMALL, n);
        let mut union = BTreeMap::new();
        let mut sizes = Vec::new();
        for d in &shards {
            let part = by_key(&records(d));
            sizes.push(part.len());
            for (k, v) in part {
                assert!(union.insert(k, v).is_none(), "a run in two shards");
            }
        }
        assert_eq!(union, all, "{n} shards: every run once, with its tree");
        // Balanced in count too: every configuration spreads its 3 seeds.
        if n == 2 {
            assert!(sizes.iter().all(|&k| (10..=14).contains(&k)), "{sizes:?}");
            for d in &shards {
                let rs = records(d);
                for planner in ["rrt", "sst"] {
                    for selector in ["euclidean", "learned"] {
                        let k = rs
                            .iter()
                            .filter(|r| r.planner == planner && r.selector == selector)
                            .count();
                        assert!((2..=4).contains(&k), "{planner}/{selector}: {k} of 6");
                    }
                }
            }
        }
        if n == 30 {
            assert!(sizes.contains(&0), "more shards than runs: some are empty");
        }
        let merged = dir.join("merged");
        let out = merge(SMALL, &merged, &shards, &[]);
        assert!(out.status.success(), "{}", text(&out));
        assert!(
            text(&out).contains(&format!(
                "merged {SMALL_RUNS} of the bench's {SMALL_RUNS} runs"
            )),
            "{}",
            text(&out)
        );
        assert_same_results(&whole, &merged);
        // The merged folder is an ordinary one: its report remakes the same.
        let md = std::fs::read_to_string(merged.join("table1.md")).unwrap();
        ok(SMALL, &["--report-only", "--out", s(&merged)]);
        assert_eq!(
            std::fs::read_to_string(merged.join("table1.md")).unwrap(),
            md
        );
    }
}

#[test]
fn a_shard_resumes_alone_and_refuses_another_shards_folder() {
    let whole = reference("small", SMALL);
    let dir = scratch("resume");
    let shards = run_shards(&dir, SMALL, 3);
    let path = shards[1].join("runs.jsonl");
    let full = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    let n = lines.len();
    assert!(n >= 6, "{n}");
    // A shard killed after n − 2 runs, mid-write: its records end torn.
    let cut = format!("{}\n{}", lines[..n - 2].join("\n"), &lines[n - 2][..30]);
    std::fs::write(&path, cut).unwrap();
    let stdout = ok(
        SMALL,
        &["--shard", "2/3", "--out", s(&shards[1]), "--resume"],
    );
    assert!(
        stdout.contains(&format!("{} already done, 2 made now", n - 2)),
        "{stdout}"
    );
    assert!(
        stdout.contains("dropped an incomplete last line"),
        "{stdout}"
    );
    let merged = dir.join("merged");
    let out = merge(SMALL, &merged, &shards, &[]);
    assert!(out.status.success(), "{}", text(&out));
    assert_same_results(&whole, &merged);

    // Resumed as another shard, or with other limits: refused, unchanged.
    let before = std::fs::read_to_string(&path).unwrap();
    let e = refused(
        SMALL,
        &["--shard", "3/3", "--out", s(&shards[1]), "--resume"],
    );
    assert!(e.contains("runs.jsonl:1: cannot resume: "), "{e}");
    assert!(
        e.contains("belongs to shard 2/3, not to 3/3: resume a shard's folder with the --shard it was started with"),
        "{e}"
    );
    let e = refused(
        &with(SMALL, "--max-iterations", "2000"),
        &["--shard", "2/3", "--out", s(&shards[1]), "--resume"],
    );
    assert!(
        e.contains("runs.jsonl:1: cannot resume: the record of ")
            && e.contains("was made with other run settings than this bench's"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
}

#[test]
fn wrong_merges_are_refused_with_the_file_and_the_line() {
    let dir = scratch("refusals");
    let shards = run_shards(&dir, SMALL, 3);
    let out = dir.join("merged");
    let shard1 = shards[0].join("runs.jsonl");
    let name = |p: &Path| p.join("runs.jsonl").display().to_string();

    // A shard missing: refused, or merged with a note when allowed.
    let e = text(&merge(SMALL, &out, &shards[..2], &[]));
    assert!(
        e.contains("runs of bench/quick.toml are in none of the merged folders")
            && e.contains("--resume")
            && e.contains("--allow-partial"),
        "{e}"
    );
    assert!(!out.join("runs.jsonl").exists());
    let partial = merge(SMALL, &out, &shards[..2], &["--allow-partial"]);
    assert!(partial.status.success(), "{}", text(&partial));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("partial merge: "), "{report}");

    // Another bench: other seeds, other limits.
    let e = refused(
        &with(SMALL, "--seeds", "2"),
        &["--report-only", "--out", s(&out), "--merge", s(&shards[0])],
    );
    assert!(
        e.contains(&name(&shards[0])) && e.contains(" is not a run of bench/quick.toml"),
        "{e}"
    );
    let line_of_seed_3 = records(&shards[0])
        .iter()
        .position(|r| r.seed == 3)
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!("runs.jsonl:{line_of_seed_3}: the record of ")),
        "{e}"
    );
    let e = refused(
        &with(SMALL, "--max-iterations", "2999"),
        &["--report-only", "--out", s(&out), "--merge", s(&shards[0])],
    );
    assert!(
        e.contains(&format!("{}:1: the record of ", name(&shards[0])))
            && e.contains("was made with other run settings than bench/quick.toml"),
        "{e}"
    );

    // A run twice: in two folders, or one folder twice.
    let copy = dir.join("copy");
    std::fs::create_dir_all(&copy).unwrap();
    let first = std::fs::read_to_string(&shard1).unwrap();
    let line2 = first.lines().nth(1).unwrap();
    std::fs::write(copy.join("runs.jsonl"), format!("{line2}\n")).unwrap();
    let e = text(&merge(
        SMALL,
        &out,
        &[shards.clone(), vec![copy.clone()]].concat(),
        &[],
    ));
    assert!(
        e.contains(&format!("{}:1: ", name(&copy)))
            && e.contains(&format!(
                "is recorded twice: also at {}:2",
                name(&shards[0])
            )),
        "{e}"
    );
    let e = text(&merge(
        SMALL,
        &out,
        &[shards[0].clone(), shards[0].clone()],
        &[],
    ));
    assert!(e.contains("are the same folder"), "{e}");

    // A record without a settings digest, a damaged line, no records file.
    let mut r: serde_json::Value = serde_json::from_str(line2).unwrap();
    r.as_object_mut().unwrap().remove("settings_digest");
    std::fs::write(copy.join("runs.jsonl"), format!("{r}\n")).unwrap();
    let e = text(&merge(SMALL, &out, std::slice::from_ref(&copy), &[]));
    assert!(
        e.contains(&format!("{}:1: ", name(&copy))) && e.contains("has no settings digest"),
        "{e}"
    );
    std::fs::write(
        copy.join("runs.jsonl"),
        format!("{line2}\n{{\"scene\":\n{line2}\n"),
    )
    .unwrap();
    let e = text(&merge(SMALL, &out, std::slice::from_ref(&copy), &[]));
    assert!(
        e.contains(&format!("{}:2: not a benchmark record", name(&copy))),
        "{e}"
    );
    let e = text(&merge(SMALL, &out, std::slice::from_ref(&dir), &[]));
    assert!(e.contains("has no runs.jsonl"), "{e}");
    let e = text(&merge(SMALL, &out, &[dir.join("nowhere")], &[]));
    assert!(e.contains("cannot open the shard folder"), "{e}");

    // The output folder cannot be an input; a merge needs the bench.
    let e = text(&merge(SMALL, &shards[0], &shards, &[]));
    assert!(e.contains("is also a folder to merge"), "{e}");
    let e = refused(
        &[
            "bench",
            "--report-only",
            "--out",
            s(&out),
            "--merge",
            s(&shards[0]),
        ],
        &[],
    );
    assert!(e.contains("--merge needs the bench the shards ran"), "{e}");
    assert_eq!(std::fs::read_to_string(&shard1).unwrap(), first);
}

/// `text` with the first learned record's fields changed by `edit`;
/// returns the new text and the record's line (from 1).
fn edit_first_learned(
    text: &str,
    edit: impl Fn(&mut serde_json::Map<String, serde_json::Value>),
) -> (String, usize) {
    let mut at = None;
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        let mut r: serde_json::Value = serde_json::from_str(line).unwrap();
        if at.is_none() && r["selector"] == "learned" {
            edit(r.as_object_mut().unwrap());
            at = Some(i + 1);
            out.push_str(&format!("{r}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    (out, at.expect("a learned record"))
}

#[test]
fn learned_records_of_another_network_or_weight_are_refused_on_resume_and_merge() {
    let dir = scratch("selector-identity");
    let shards = run_shards(&dir, SMALL, 2);
    let path = shards[0].join("runs.jsonl");
    let made = std::fs::read_to_string(&path).unwrap();
    // Every learned record names its network and weight; no other does.
    for r in records(&shards[0]) {
        let learned = r.selector == "learned";
        assert_eq!(r.network.is_some(), learned, "{r:?}");
        assert_eq!(r.excess_weight, learned.then_some(1.0), "{r:?}");
    }
    let resume = ["--shard", "1/2", "--out", s(&shards[0]), "--resume"];

    // Another network, or another excess weight: refused, file unchanged.
    for (field, value) in [
        ("network", serde_json::json!("0123456789abcdef")),
        ("excess_weight", serde_json::json!(0.25)),
    ] {
        let (edited, line) = edit_first_learned(&made, |r| {
            r.insert(field.to_string(), value.clone());
        });
        std::fs::write(&path, &edited).unwrap();
        let e = refused(SMALL, &resume);
        assert!(
            e.contains(&format!("runs.jsonl:{line}: cannot resume: the record of "))
                && e.contains("was made with another learned selector (")
                && e.contains("than this build's (network "),
            "{field}: {e}"
        );
        assert_eq!(std::fs::read_to_string(&path).unwrap(), edited);

        // Merged with the other shard as made: refused too, naming both.
        let first_line = records(&shards[1])
            .iter()
            .position(|r| r.selector == "learned")
            .map(|i| i + 1);
        let e = text(&merge(
            SMALL,
            &dir.join("merged"),
            &[shards[1].clone(), shards[0].clone()],
            &[],
        ));
        if let Some(first) = first_line {
            assert!(
                e.contains(&format!("runs.jsonl:{line}: the record of "))
                    && e.contains(&format!(
                        "than the record at {}:{first}",
                        shards[1].join("runs.jsonl").display()
                    ))
                    && e.contains("the shards were made by different builds"),
                "{field}: {e}"
            );
        }
    }

    // Records without the fields (older ones) resume, with a warning.
    let (older, _) = edit_first_learned(&made, |r| {
        r.remove("network");
        r.remove("excess_weight");
    });
    std::fs::write(&path, &older).unwrap();
    let merged = merge(SMALL, &dir.join("merged"), &shards, &[]);
    assert!(merged.status.success(), "{}", text(&merged));
    assert!(
        text(&merged).contains("1 merged learned records carry no network and excess weight"),
        "{}",
        text(&merged)
    );
    let out = ok(SMALL, &resume);
    assert!(
        out.contains("1 learned records carry no network and excess weight"),
        "{out}"
    );
    // As made: resumes without a word about them, and merges.
    std::fs::write(&path, &made).unwrap();
    let out = ok(SMALL, &resume);
    assert!(!out.contains("carry no network"), "{out}");
    let merged = merge(SMALL, &dir.join("merged"), &shards, &[]);
    assert!(merged.status.success(), "{}", text(&merged));
    assert!(
        !text(&merged).contains("carry no network"),
        "{}",
        text(&merged)
    );
}

#[test]
fn bad_shard_specs_are_refused_with_the_reason() {
    let out = scratch("bad-specs");
    for (spec, why) in [
        ("0/3", "1-based and must be in 1..=3 (got 0/3)"),
        ("4/3", "must be in 1..=3 (got 4/3)"),
        ("1/0", "N of K/N must be at least 1 (got 1/0)"),
        ("two/3", "expected K/N with whole numbers K and N"),
        ("3", "expected K/N"),
    ] {
        for cmd in [
            vec!["bench", "--quick", "--out", s(&out)],
            vec!["dataset", "--samples", "10", "--out", "never.csv"],
        ] {
            let e = refused(&cmd, &["--shard", spec]);
            assert!(
                e.contains("--shard <K/N>") && e.contains(why),
                "{spec}: {e}"
            );
        }
    }
    assert!(!out.join("runs.jsonl").exists());
    let e = refused(
        &[
            "bench",
            "--quick",
            "--shard",
            "1/2",
            "--report-only",
            "--out",
            s(&out),
        ],
        &[],
    );
    assert!(e.contains("cannot be used with"), "{e}");
    let e = refused(&["bench", "--quick", "--out", s(&out), "--merge", "a"], &[]);
    assert!(e.contains("--report-only"), "{e}");
}

#[test]
fn dataset_shards_concatenate_to_the_unsharded_file_and_train_the_same_network() {
    let dir = scratch("dataset");
    let samples = 2 * l4kde::dataset::CHUNK + 1234;
    let n = samples.to_string();
    let data = |out: &Path, extra: &[&str]| {
        ok(
            &["dataset", "--samples", &n, "--seed", "4", "--out", s(out)],
            extra,
        )
    };
    let whole = dir.join("whole.csv");
    data(&whole, &[]);
    let whole_text = std::fs::read_to_string(&whole).unwrap();
    let (header, rows) = whole_text.split_once('\n').unwrap();
    // Three shards: each cuts a chunk of 4096 pairs.
    let mut joined = String::new();
    let mut parts = Vec::new();
    for k in 1..=3 {
        let part = dir.join(format!("part-{k}.csv"));
        let stdout = data(&part, &["--shard", &format!("{k}/3")]);
        let t = std::fs::read_to_string(&part).unwrap();
        let (h, r) = t.split_once('\n').unwrap();
        assert_eq!(h, header);
        let want = samples * k / 3 - samples * (k - 1) / 3;
        assert_eq!(r.lines().count(), want, "shard {k}/3");
        assert!(stdout.contains(&format!("wrote {want} pairs")), "{stdout}");
        joined.push_str(r);
        parts.push(part);
    }
    assert_eq!(joined, rows, "the shards in order are the unsharded rows");

    // `train --data` takes them all, and trains the same network.
    let train = |data: &str, out: &Path| {
        ok(
            &[
                "train",
                "--data",
                data,
                "--out",
                s(out),
                "--hidden",
                "8",
                "--depth",
                "2",
                "--epochs",
                "2",
            ],
            &[],
        )
    };
    let (w1, w3) = (dir.join("whole.l4w"), dir.join("parts.l4w"));
    let summary = train(s(&whole), &w1);
    assert!(
        summary.contains(&format!("\"samples\": {samples}")),
        "{summary}"
    );
    let list: Vec<&str> = parts.iter().map(|p| s(p)).collect();
    train(&list.join(","), &w3);
    assert_eq!(
        std::fs::read(&w1).unwrap(),
        std::fs::read(&w3).unwrap(),
        "the same weights"
    );

    // What cannot be sharded is refused with the reason.
    let e = refused(
        &[
            "dataset",
            "--system",
            "trailer",
            "--samples",
            "100",
            "--out",
            s(&dir.join("t.csv")),
        ],
        &["--shard", "1/2"],
    );
    assert!(e.contains("only the `dubins` set can be sharded"), "{e}");
    let e = refused(
        &["dataset", "--samples", "3", "--out", s(&dir.join("d.csv"))],
        &["--shard", "1/4"],
    );
    assert!(e.contains("more shards than the 3 samples"), "{e}");
}

/// A stand-in for Slurm's `sbatch`: runs the job at once, every task of an
/// array in turn, from a copy of the script (as Slurm runs its spooled
/// copy), and holds back a job whose `afterok` dependency failed. It logs
/// every call to `$SBATCH_LOG`.
const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
set -u
echo "sbatch $*" >>"$SBATCH_LOG"
array="" dependency="" exports=""
while [[ $# -gt 0 && $1 == --* ]]; do
  case $1 in
    --array=*) array=${1#--array=} ;;
    --dependency=*) dependency=${1#--dependency=} ;;
    --export=*) exports=${1#--export=} ;;
  esac
  shift
done
script=$1
shift
id=$(( $(wc -l <"$SBATCH_LOG") + 100 ))
spool=$(mktemp -d)
cp "$script" "$spool/slurm_script"
status=0
if [[ $dependency == afterok:* ]] && [[ -e "$SBATCH_LOG.failed.${dependency#afterok:}" ]]; then
  echo "$id"
  exit 0
fi
env_args=()
IFS=, read -ra ex <<<"$exports"
for e in "${ex[@]}"; do [[ $e == *=* ]] && env_args+=("$e"); done
if [[ -n $array ]]; then
  IFS=, read -ra parts <<<"$array"
  for p in "${parts[@]}"; do
    lo=${p%-*} hi=${p#*-}
    for ((k = lo; k <= hi; k++)); do
      env "${env_args[@]}" SLURM_JOB_ID="$id" SLURM_ARRAY_TASK_ID="$k" SLURM_CPUS_PER_TASK=1 \
        bash "$spool/slurm_script" "$@" >>"$SBATCH_LOG.out" 2>&1 || status=1
    done
  done
else
  env "${env_args[@]}" SLURM_JOB_ID="$id" bash "$spool/slurm_script" "$@" >>"$SBATCH_LOG.out" 2>&1 || status=1
fi
[[ $status -eq 0 ]] || touch "$SBATCH_LOG.failed.$id"
echo "$id"
"#;

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scripts")
        .join(name)
}

#[test]
fn the_slurm_script_submits_an_array_and_a_merge_behind_it() {
    let whole = reference("small", SMALL);
    let dir = scratch("slurm");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    let mode = std::os::unix::fs::PermissionsExt::from_mode(0o755);
    std::fs::set_permissions(&sbatch, mode).unwrap();
    let log = dir.join("sbatch.log");
    let out = dir.join("out");
    let submit = |shards: Option<&str>| {
        let mut c = Command::new("bash");
        c.arg(script("bench-slurm.sh"))
            .args(["4", s(&out)])
            .args(SMALL)
            .env("L4KDE", BIN)
            .env("SBATCH_LOG", &log)
            .env("SBATCH_ARGS", "--partition=test --time=0:10:00")
            .env(
                "PATH",
                format!("{}:{}", bin.display(), std::env::var("PATH").unwrap()),
            );
        if let Some(k) = shards {
            c.env("SHARDS", k);
        }
        c.output().unwrap()
    };
    let o = submit(None);
    let calls = std::fs::read_to_string(&log).unwrap_or_default();
    let jobs = std::fs::read_to_string(dir.join("sbatch.log.out")).unwrap_or_default();
    assert!(o.status.success(), "{}\n{calls}\n{jobs}", text(&o));
    assert!(
        text(&o)
            .contains("submitted the shards as job array 101 (tasks 1-4) and the merge as job 102"),
        "{}",
        text(&o)
    );
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(calls.len(), 2, "{calls:?}");
    assert!(
        calls[0]
            .starts_with("sbatch --parsable --partition=test --time=0:10:00 --array=1-4 --output="),
        "{}",
        calls[0]
    );
    assert!(
        calls[1].contains("--dependency=afterok:101 --export=ALL,L4KDE_SLURM_MERGE=1"),
        "{}",
        calls[1]
    );
    for k in 1..=4 {
        assert!(
            out.join(format!("shard-{k}/runs.jsonl")).is_file(),
            "{jobs}"
        );
    }
    assert_same_results(&whole, &out);

    // A failed task: its records cut short; resubmitted alone, it resumes,
    // and the merge behind it remakes the tables.
    let path = out.join("shard-3/runs.jsonl");
    let full = std::fs::read_to_string(&path).unwrap();
    let kept: Vec<&str> = full.lines().take(2).collect();
    std::fs::write(&path, kept.join("\n") + "\n").unwrap();
    std::fs::remove_file(out.join("table1.md")).unwrap();
    let o = submit(Some("3"));
    assert!(o.status.success(), "{}", text(&o));
    let jobs = std::fs::read_to_string(dir.join("sbatch.log.out")).unwrap();
    assert!(
        jobs.contains("shard 3/4: ") && jobs.contains(": 2 already done, "),
        "{jobs}"
    );
    assert_same_results(&whole, &out);
}

/// The CI test: the quick bench in three shards through GNU parallel (the
/// README's one-liner, `scripts/bench-parallel.sh`), merged, equals the
/// unsharded run.
#[test]
fn the_quick_bench_in_three_shards_through_gnu_parallel_equals_the_unsharded_run() {
    let found = Command::new("parallel").arg("--version").output();
    if !found.is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "GNU parallel is not installed, and CI must run this test (Debian: apt-get install --no-install-recommends parallel)"
        );
        eprintln!(
            "skipped: GNU parallel is not installed (Debian: apt-get install --no-install-recommends parallel); CI runs this test"
        );
        return;
    }
    let whole = reference("quick", QUICK);
    assert_eq!(records(&whole).len(), 72);
    let out = scratch("parallel");
    let o = Command::new("bash")
        .arg(script("bench-parallel.sh"))
        .args(["3", s(&out)])
        .args(QUICK)
        .env("L4KDE", BIN)
        .env("PARALLEL", "-j 2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for k in 1..=3 {
        assert!(stdout.contains(&format!("{k}\tshard {k}/3: ")), "{stdout}");
    }
    assert!(
        stdout.contains("merged 72 of the bench's 72 runs"),
        "{stdout}"
    );
    assert_same_results(&whole, &out);
    // Run again, it resumes: every shard finds all its runs done.
    let o = Command::new("bash")
        .arg(script("bench-parallel.sh"))
        .args(["3", s(&out)])
        .args(QUICK)
        .env("L4KDE", BIN)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.matches(" made now (").count(), 3, "{stdout}");
    assert_same_results(&whole, &out);
}
