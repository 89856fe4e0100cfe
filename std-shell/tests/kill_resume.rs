//! A benchmark killed with SIGKILL part-way and resumed ends with the
//! same records as one that was never interrupted: every run exactly
//! once, and the same trees.
//!
//! The child is the built `l4kde bench --quick`, bounded by iterations
//! (`--max-iterations`, with `--time-limit 1e20`, i.e. no clock), so each
//! run's tree – its iteration count and digest – is the same however the
//! machine is loaded; times are not compared.

use l4kde::results::{cells, read_records, Cell, RunKey, RunRecord};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs in the bench below: 1 scene × 2 turn rates × 6 planners × 2
/// selectors × 2 seeds.
const RUNS: usize = 48;

fn bench(out: &Path, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_l4kde"));
    c.args([
        "bench",
        "--quick",
        "--no-progress",
        "--jobs",
        "2",
        "--seeds",
        "2",
    ])
    .args(["--time-limit", "1e20", "--max-iterations", "3000"])
    .arg("--out")
    .arg(out);
    if resume {
        c.arg("--resume");
    }
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

fn records(out: &Path) -> Vec<RunRecord> {
    let bytes = std::fs::read(out.join("runs.jsonl")).unwrap();
    let read = read_records(&bytes, "runs.jsonl").unwrap();
    assert!(read.torn.is_none(), "a finished bench leaves no torn line");
    read.records()
}

/// Each run's key with what must not depend on the machine.
fn by_key(rs: &[RunRecord]) -> BTreeMap<RunKey, (u64, Option<String>, bool, Option<String>)> {
    let map: BTreeMap<_, _> = rs
        .iter()
        .map(|r| {
            (
                r.key(),
                (r.iterations, r.digest.clone(), r.solved, r.error.clone()),
            )
        })
        .collect();
    assert_eq!(map.len(), rs.len(), "a run is recorded more than once");
    map
}

/// The table cells without their times.
fn untimed(rs: &[RunRecord]) -> Vec<Cell> {
    cells(rs)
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

fn lines(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

#[test]
fn a_killed_and_resumed_bench_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let out = bench(&whole, false).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference = records(&whole);
    assert_eq!(reference.len(), RUNS);

    // Kill it (SIGKILL) once a few records are in, well before the end.
    let killed = dir.path().join("killed");
    let path = killed.join("runs.jsonl");
    let mut child = bench(&killed, false).spawn().unwrap();
    let t = Instant::now();
    while lines(&path) < 3 && t.elapsed() < Duration::from_secs(120) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    let before = lines(&path);
    assert!(
        !status.success() && before < RUNS,
        "the bench was not interrupted ({before} records, {status})"
    );
    // A kill can also land inside a write: leave half a record at the end.
    let half = serde_json::to_string(&reference[0]).unwrap();
    let mut text = std::fs::read_to_string(&path).unwrap_or_default();
    text.push_str(&half[..half.len() / 2]);
    std::fs::write(&path, text).unwrap();

    let out = bench(&killed, true).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("dropped an incomplete last line"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("{RUNS} runs in the bench: ")),
        "{stdout}"
    );
    let resumed = records(&killed);
    assert_eq!(resumed.len(), RUNS, "every run exactly once");
    assert_eq!(
        by_key(&resumed),
        by_key(&reference),
        "the same iterations and trees"
    );
    assert_eq!(untimed(&resumed), untimed(&reference), "the same tables");

    // And resuming the finished bench changes nothing.
    let out = bench(&killed, true).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert_eq!(by_key(&records(&killed)), by_key(&reference));
    let md = |d: &Path| std::fs::read_to_string(d.join("table1.md")).unwrap();
    let (a, b) = (md(&whole), md(&killed));
    assert_eq!(a.lines().count(), b.lines().count(), "the same table shape");
    assert_eq!(
        a.matches("N/A").count(),
        b.matches("N/A").count(),
        "the same N/A cells"
    );
}
