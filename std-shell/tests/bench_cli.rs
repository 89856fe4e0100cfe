//! `l4kde bench` end to end: a tiny bench file through the built binary
//! writes its records and tables; a resumed bench reruns only what is
//! missing; bad bench files are refused with file, line and field.
//!
//! Every run here is bounded by `--max-iterations` (in the bench file),
//! never by time, so the trees – and their digests – are the same on any
//! machine however loaded.

use l4kde::results::{parse_records, RunKey, RunRecord};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_l4kde"))
        .args(args)
        .output()
        .expect("the l4kde binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = cli(args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?}\n{stdout}\n{stderr}");
    stdout
}

fn refused(args: &[&str]) -> String {
    let out = cli(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A bench file on the shipped forest scene, iteration-bounded.
fn bench_file(dir: &Path, planners: &str, selectors: &str) -> PathBuf {
    let text = format!(
        "title = \"tiny\"\nscenes = [{:?}]\nplanners = [{planners}]\nselectors = [{selectors}]\nseeds = 3\nmax_iterations = 3000\n[sweep]\nturn_rate = [1.38, 2.26]\n",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/dubins_forest.toml")
            .display()
            .to_string()
    );
    let path = dir.join("tiny.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn records(out: &Path) -> Vec<RunRecord> {
    let text = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    parse_records(&text, "runs.jsonl").unwrap()
}

fn digests(rs: &[RunRecord]) -> BTreeMap<RunKey, Option<String>> {
    rs.iter().map(|r| (r.key(), r.digest.clone())).collect()
}

#[test]
fn a_tiny_bench_writes_records_tables_figures_and_logs() {
    let dir = tempfile::tempdir().unwrap();
    let file = bench_file(
        dir.path(),
        "\"rrt\", \"ao-est\"",
        "\"euclidean\", \"learned\"",
    );
    let out = dir.path().join("out");
    let stdout = ok(&[
        "bench",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(
        stdout.contains("24 runs in the bench: 0 already done, 24 made now"),
        "{stdout}"
    );

    let rs = records(&out);
    assert_eq!(rs.len(), 24, "one line per run");
    assert_eq!(digests(&rs).len(), 24, "every run once");
    for r in &rs {
        assert_eq!(r.scene, "dubins_forest");
        assert_eq!(r.system, "dubins");
        assert_eq!(r.max_iterations, Some(3000));
        assert!(r.group_params.contains_key("turn_rate"));
    }
    let standard: Vec<&RunRecord> = rs
        .iter()
        .filter(|r| r.planner == "rrt" && r.selector == "euclidean")
        .collect();
    assert_eq!(standard.len(), 6);
    for r in &standard {
        assert!(r.error.is_none(), "{r:?}");
        let w = r.params["turn_rate"].as_f64().unwrap();
        assert!(
            (w - r.group_params["turn_rate"]).abs() < 1e-6,
            "Ω applied: {w}"
        );
        assert!(r.digest.as_ref().is_some_and(|d| d.len() == 16));
        assert!(r.iterations <= 3000 && r.iterations > 0);
        assert_eq!(r.solved, r.time_to_solution_s.is_some());
        assert_eq!(r.solved, !r.improvements.is_empty());
    }
    // AO-EST selects by density: with L4KDE it is N/A, never a crash.
    for r in rs
        .iter()
        .filter(|r| r.planner == "ao-est" && r.selector == "learned")
    {
        assert!(r.error.is_some() && !r.solved, "{r:?}");
    }

    let md = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(md.contains("| planner | dubins_forest Ω=1.38 standard | dubins_forest Ω=1.38 with L4KDE | dubins_forest Ω=2.26 standard |"), "{md}");
    assert!(md.contains("| RRT |") && md.contains("| AO-EST |"), "{md}");
    let ao_est = md.lines().find(|l| l.starts_with("| AO-EST |")).unwrap();
    assert!(ao_est.ends_with("N/A |"), "{ao_est}");
    assert!(stdout.contains(&md), "the tables are printed too");
    let csv = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    assert!(csv.starts_with("group,planner,selector,runs,solved,success_pct,"));
    assert_eq!(
        csv.lines().count(),
        1 + 2 * 2 * 2,
        "a row per group × planner × selector"
    );
    assert!(
        !out.join("table2.md").exists(),
        "no pendulum or trailer runs"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.starts_with("# tiny\n"), "{report}");
    assert!(report.contains("Table 2 skipped") && report.contains("Figure 5 skipped"));
    for stem in [
        "success_dubins_forest_w_1p38",
        "success_dubins_forest_w_2p26",
    ] {
        for ext in ["svg", "png"] {
            let f = out.join("figures").join(format!("{stem}.{ext}"));
            assert!(std::fs::metadata(&f).unwrap().len() > 1000, "{f:?}");
        }
    }
    let log = std::fs::read_to_string(out.join("ompl").join("dubins_forest_w_1p38.log")).unwrap();
    assert!(log.contains("Experiment dubins_forest_w_1p38\n"), "{log}");
    assert!(log.contains("control_rrt_euclidean\n"), "{log}");

    // The tables come back from the records alone.
    std::fs::remove_file(out.join("table1.md")).unwrap();
    let again = ok(&["bench", "--report-only", "--out", out.to_str().unwrap()]);
    assert_eq!(std::fs::read_to_string(out.join("table1.md")).unwrap(), md);
    assert!(again.contains("| RRT |"), "{again}");
}

#[test]
fn a_resumed_bench_reruns_only_the_missing_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = bench_file(dir.path(), "\"rrt\"", "\"euclidean\"");
    let out = dir.path().join("out");
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "bench".to_string(),
            file.display().to_string(),
            "--out".into(),
            out.display().to_string(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |extra: &[&'static str]| {
        let a = args(extra);
        ok(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    run(&["--jobs", "2"]);
    let path = out.join("runs.jsonl");
    let full = std::fs::read_to_string(&path).unwrap();
    let first = records(&out);
    assert_eq!(first.len(), 6);

    // Kill it after two records and part of a third.
    let cut: usize = full.lines().take(2).map(|l| l.len() + 1).sum::<usize>() + 20;
    std::fs::write(&path, &full[..cut]).unwrap();
    let stdout = run(&["--resume", "--jobs", "1"]);
    assert!(
        stdout.contains("6 runs in the bench: 2 already done, 4 made now"),
        "{stdout}"
    );
    assert!(
        stdout.contains("dropped an incomplete last line"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.starts_with(&full[..cut - 20]),
        "kept records are untouched"
    );
    let resumed = records(&out);
    assert_eq!(resumed.len(), 6);
    assert_eq!(
        digests(&resumed),
        digests(&first),
        "the same trees, whatever the order"
    );

    let stdout = run(&["--resume"]);
    assert!(stdout.contains("6 already done, 0 made now"), "{stdout}");
    assert_eq!(records(&out).len(), 6);

    // Without --resume the old records are kept aside, not lost.
    run(&[]);
    assert_eq!(records(&out).len(), 6);
    assert_eq!(
        std::fs::read_to_string(out.join("runs.jsonl.previous")).unwrap(),
        text
    );
}

/// Every key of the records file at `out`, checked to appear once.
fn keys_once(out: &Path) -> BTreeMap<RunKey, RunRecord> {
    let rs = records(out);
    let n = rs.len();
    let keys: BTreeMap<RunKey, RunRecord> = rs.into_iter().map(|r| (r.key(), r)).collect();
    assert_eq!(keys.len(), n, "a run is recorded twice");
    keys
}

/// The finding: resuming a finished bench appended its N/A records (AO-EST
/// with the learned selector) again, once per resume.
#[test]
fn resuming_never_records_a_run_twice() {
    let dir = tempfile::tempdir().unwrap();
    let file = bench_file(dir.path(), "\"ao-est\"", "\"euclidean\", \"learned\"");
    let out = dir.path().join("out");
    let o = out.display().to_string();
    let f = file.display().to_string();
    ok(&["bench", &f, "--out", &o, "--jobs", "2"]);
    let first = keys_once(&out);
    assert_eq!(first.len(), 12);
    assert_eq!(first.values().filter(|r| r.error.is_some()).count(), 6);
    for _ in 0..2 {
        let stdout = ok(&["bench", &f, "--out", &o, "--resume"]);
        // The N/A runs are tried again, in place of their old records.
        assert!(
            stdout.contains("12 runs in the bench: 6 already done, 6 made now (6 N/A)"),
            "{stdout}"
        );
        let again = keys_once(&out);
        assert_eq!(again.len(), 12);
        assert_eq!(
            digests(&again.into_values().collect::<Vec<_>>()),
            digests(&first.clone().into_values().collect::<Vec<_>>())
        );
    }
    // Duplicates left by an older version are compacted on resume.
    let path = out.join("runs.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{text}{text}")).unwrap();
    let stdout = ok(&["bench", &f, "--out", &o, "--resume"]);
    assert!(
        stdout.contains("older records of runs recorded again later were dropped"),
        "{stdout}"
    );
    assert_eq!(keys_once(&out).len(), 12);
}

/// The finding: a records file whose last line was torn was refused as a
/// whole. A torn last line is dropped (and its run made again); damage
/// anywhere else is refused with its line, and the file is left alone.
#[test]
fn a_torn_last_line_is_dropped_and_damage_elsewhere_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let file = bench_file(dir.path(), "\"rrt\"", "\"euclidean\"");
    let out = dir.path().join("out");
    let o = out.display().to_string();
    let f = file.display().to_string();
    ok(&["bench", &f, "--out", &o, "--jobs", "2"]);
    let path = out.join("runs.jsonl");
    let full = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    assert_eq!(lines.len(), 6);

    // Torn inside the last record: the report still reads the rest...
    let torn = format!("{}\n{}", lines[..5].join("\n"), &lines[5][..40]);
    std::fs::write(&path, &torn).unwrap();
    let stdout = ok(&["bench", "--report-only", "--out", &o]);
    assert!(
        stdout.contains("runs.jsonl:6: dropped an incomplete last line (40 bytes"),
        "{stdout}"
    );
    // ...and a resume makes that run again.
    let stdout = ok(&["bench", &f, "--out", &o, "--resume"]);
    assert!(
        stdout.contains("6 runs in the bench: 5 already done, 1 made now"),
        "{stdout}"
    );
    assert!(
        stdout.contains("runs.jsonl:6: dropped an incomplete last line"),
        "{stdout}"
    );
    assert_eq!(keys_once(&out).len(), 6);
    assert!(std::fs::read_to_string(&path).unwrap().ends_with('\n'));

    // A damaged line in the middle is named, and nothing is changed.
    let damaged = format!(
        "{}\n{}\n{}\n",
        lines[..2].join("\n"),
        &lines[2][..40],
        lines[3..].join("\n")
    );
    std::fs::write(&path, &damaged).unwrap();
    for args in [
        vec!["bench", &f, "--out", &o, "--resume"],
        vec!["bench", "--report-only", "--out", &o],
    ] {
        let e = refused(&args);
        assert!(e.contains("runs.jsonl:3: not a benchmark record"), "{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), damaged);
}

#[test]
fn bad_bench_files_name_the_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let file = bench_file(dir.path(), "\"rrt\"", "\"euclidean\"");
    let good = std::fs::read_to_string(&file).unwrap();
    let out = dir.path().join("out");
    let f = file.display().to_string();
    // (text replaced, replacement, what the error says after `FILE:`)
    let cases = [
        ("seeds = 3", "seeds = 3\nrepeats = 2", "6: field `repeats`: unknown field"),
        ("[\"rrt\"]", "[\"rrt\", \"prm\"]", "3: field `planners[1]`: unknown planner `prm`"),
        ("= 3000", "= -1", "6: field `max_iterations`: invalid value"),
        ("[1.38, 2.26]", "[]", "8: field `sweep.turn_rate`: must list at least one value"),
        (
            "turn_rate",
            "wheel_base",
            "8: field `sweep.wheel_base`: no scene of the bench has the system parameter `wheel_base`",
        ),
    ];
    for (from, to, expected) in cases {
        std::fs::write(&file, good.replace(from, to)).unwrap();
        let e = refused(&["bench", &f, "--out", out.to_str().unwrap()]);
        assert!(e.contains(&format!("{f}:{expected}")), "{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    assert!(!out.join("runs.jsonl").exists(), "nothing ran");

    let e = refused(&[
        "bench",
        "--quick",
        "--planners",
        "rrt,magic",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("--planners: unknown planner `magic`"), "{e}");
    let e = refused(&[
        "bench",
        "--report-only",
        "--out",
        dir.path().join("none").to_str().unwrap(),
    ]);
    assert!(e.contains("runs.jsonl"), "{e}");
    let e = refused(&["bench", dir.path().join("missing.toml").to_str().unwrap()]);
    assert!(e.contains("cannot read the bench file"), "{e}");
}

#[test]
fn the_report_alone_makes_table_2_and_figure_5() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut lines = String::new();
    for (system, scene) in [
        ("pendulum", "pendulum_obstacles"),
        ("trailer", "trailer_walls"),
    ] {
        for planner in ["ao-rrt", "ao-est"] {
            for selector in ["euclidean", "learned"] {
                for seed in 1..=4u64 {
                    // L4KDE saves exactly 2 s an episode.
                    let t = if selector == "learned" { 1.0 } else { 3.0 } + 0.25 * seed as f64;
                    let na = planner == "ao-est" && selector == "learned";
                    let r = RunRecord {
                        scene: scene.into(),
                        system: system.into(),
                        planner: planner.into(),
                        selector: selector.into(),
                        seed,
                        time_limit_s: 20.0,
                        solved: !na,
                        time_to_solution_s: (!na).then_some(t),
                        status: if na { "n/a" } else { "solved" }.into(),
                        error: na.then(|| "refused".to_string()),
                        ..RunRecord::default()
                    };
                    lines += &(serde_json::to_string(&r).unwrap() + "\n");
                }
            }
        }
    }
    std::fs::write(out.join("runs.jsonl"), lines).unwrap();
    let loss = dir.path().join("loss.csv");
    std::fs::write(
        &loss,
        "epoch,wall_s,train_loss,val_loss\n0,0,1,1.1\n1,5,0.5,0.6\n",
    )
    .unwrap();
    let stdout = ok(&[
        "bench",
        "--report-only",
        "--out",
        out.to_str().unwrap(),
        "--loss-curve",
        loss.to_str().unwrap(),
    ]);

    let md = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(
        md.contains("| planner | pendulum_obstacles standard | pendulum_obstacles with L4KDE | trailer_walls standard |"),
        "{md}"
    );
    assert!(
        md.contains("| AO-RRT | 3.625 ± 0.323 (100%) | **1.625 ± 0.323** (100%) |"),
        "{md}"
    );
    assert!(
        md.contains("| AO-EST | 3.625 ± 0.323 (100%) | N/A |"),
        "{md}"
    );
    assert!(!out.join("table1.md").exists());
    assert_eq!(
        std::fs::read_to_string(out.join("payoff.csv")).unwrap(),
        "episode,saved_s\n1,2\n2,4\n3,6\n4,8\n"
    );
    for ext in ["svg", "png"] {
        let f = out.join("figures").join(format!("payoff.{ext}"));
        assert!(std::fs::metadata(&f).unwrap().len() > 1000, "{f:?}");
    }
    assert!(
        stdout.contains("training took 5.0 s; L4KDE has saved that much after 3 episodes"),
        "{stdout}"
    );
}

#[test]
fn a_value_the_scene_refuses_is_na_and_the_rest_still_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let stdout = ok(&[
        "bench",
        "--scenes",
        "dubins_forest",
        "--planners",
        "rrt",
        "--selectors",
        "euclidean",
        "--turn-rates=-1,1.38",
        "--seeds",
        "1",
        "--max-iterations",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout.contains("2 runs in the bench: 0 already done, 2 made now (1 N/A)"),
        "{stdout}"
    );
    let rs = records(&out);
    let bad = rs
        .iter()
        .find(|r| r.group_params["turn_rate"] < 0.0)
        .unwrap();
    let e = bad.error.as_deref().unwrap();
    assert!(
        e.contains("field `params.turn_rate`: must be a positive number"),
        "{e}"
    );
    let good = rs
        .iter()
        .find(|r| r.group_params["turn_rate"] > 0.0)
        .unwrap();
    assert!(good.error.is_none() && good.iterations > 0, "{good:?}");
    let md = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(md.contains("| RRT | N/A | N/A | "), "{md}");
}
