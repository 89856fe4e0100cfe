//! Benchmark results: the record of one planning run, and everything made
//! from a file of them – the paper's tables, its success-over-time figures,
//! the training pay-off figure, and OMPL's benchmark log format.
//!
//! A benchmark writes one [`RunRecord`] per line (JSON Lines) as runs
//! finish, so an interrupted benchmark loses nothing. Everything here reads
//! such a file and never needs the runs again.
//!
//! ## Conventions
//!
//! * **Time-to-solution** is the wall time to the *first* solution; unsolved
//!   runs are excluded from μ ± σ and counted in the success rate, as in the
//!   paper's tables.
//! * A **group** is one column block of a table: a scene with its system
//!   parameters (for the car, one turn rate Ω).
//! * The **standard** selector is `euclidean`; **with L4KDE** is `learned`.
//! * A run that could not be made (a planner or selector the shell does not
//!   support, AO-EST with the learned selector, a scene that does not load)
//!   is kept as a record with [`RunRecord::error`] set: it counts in no
//!   statistic, and its table cell reads `N/A`.
//! * When a file holds several records of one run ([`RunKey`]), as after a
//!   resumed benchmark retried a refused run, the last one counts
//!   ([`latest_by_key`]).

use crate::charts::{err, save_svg_png, Chart, PALETTE};
use anyhow::{bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One improvement of the best solution during a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Improvement {
    /// Wall time since the start of the run, s.
    pub time_s: f64,
    /// Iterations done at that moment.
    pub iterations: u64,
    /// The new best cost.
    pub cost: f64,
}

/// One planning run of a benchmark.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Scene name (file stem).
    pub scene: String,
    /// System name.
    pub system: String,
    /// Planner name.
    pub planner: String,
    /// Selector name.
    pub selector: String,
    /// Seed of the run.
    pub seed: u64,
    /// Time limit of the run, s.
    pub time_limit_s: f64,
    /// The system parameters that define the group (e.g. `turn_rate`).
    #[serde(default)]
    pub group_params: BTreeMap<String, f64>,
    /// Whether a solution was found.
    pub solved: bool,
    /// Wall time to the first solution, s.
    pub time_to_solution_s: Option<f64>,
    /// Best cost at the end of the run.
    pub cost: Option<f64>,
    /// Iterations done.
    pub iterations: u64,
    /// Nodes in the tree at the end.
    pub tree_nodes: u64,
    /// Wall time of the whole run, s.
    #[serde(default)]
    pub wall_s: f64,
    /// Wall time spent in node selection, s, when measured.
    #[serde(default)]
    pub selection_s: Option<f64>,
    /// Every improvement of the best cost.
    #[serde(default)]
    pub improvements: Vec<Improvement>,
    /// Why the run ended (`solved`, `stopped`, `tree_full`), as `l4kde plan` reports it.
    #[serde(default)]
    pub status: String,
    /// Iteration of the first solution.
    #[serde(default)]
    pub first_solution_iteration: Option<u64>,
    /// Digest of the final tree (16 hex digits): equal digests, equal trees.
    #[serde(default)]
    pub digest: Option<String>,
    /// Iteration budget of the run, if it had one.
    #[serde(default)]
    pub max_iterations: Option<u64>,
    /// Every system parameter of the run, resolved.
    #[serde(default)]
    pub params: serde_json::Map<String, serde_json::Value>,
    /// Every planner parameter of the run, resolved.
    #[serde(default)]
    pub planner_params: serde_json::Map<String, serde_json::Value>,
    /// Candidates the node selector scored per query, when recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scored_per_query: Option<f64>,
    /// Iterations and tree size at 0.25 s, 0.5 s, 1 s, … of the run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub progress: Vec<crate::report::Checkpoint>,
    /// Why the run could not be made; such a record is `N/A` in tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Digest (16 hex digits) of what made the run besides its [`RunKey`]:
    /// the bench's time limit, iteration budget, arena capacity and
    /// first-solution flag, and the scene file's bytes. Merging shards and
    /// resuming check it, so records of another bench are not mixed in.
    /// `None` in records written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings_digest: Option<String>,
    /// The learned selector's network (its weights file's checksum, 16
    /// hex digits, `run::network_id`); `None` for the other selectors and
    /// in records written before it existed. Resuming and merging check
    /// it against the network this build has for the system, so records
    /// of another network are not mixed in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<String>,
    /// The learned selector's excess weight
    /// (`LearnedScorer::set_excess_weight`); `None` as for
    /// [`RunRecord::network`], and checked with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excess_weight: Option<f64>,
}

/// What identifies a run of a benchmark: planner, selector, scene, the
/// group's parameter values and the seed. Parameter values are compared
/// to nine decimals, so a value that went through JSON still matches.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunKey {
    /// Planner.
    pub planner: String,
    /// Selector.
    pub selector: String,
    /// Scene.
    pub scene: String,
    /// `name=value` of every group parameter, sorted by name.
    pub params: Vec<String>,
    /// Seed.
    pub seed: u64,
}

/// The records with one record per [`RunKey`], the last one of each,
/// in the order of their first appearance.
pub fn latest_by_key(records: Vec<RunRecord>) -> Vec<RunRecord> {
    let mut index: BTreeMap<RunKey, usize> = BTreeMap::new();
    let mut out: Vec<RunRecord> = Vec::with_capacity(records.len());
    for r in records {
        match index.get(&r.key()) {
            Some(&i) => out[i] = r,
            None => {
                index.insert(r.key(), out.len());
                out.push(r);
            }
        }
    }
    out
}

impl RunRecord {
    /// The group this run belongs to, e.g. `dubins_forest Ω=1.38`.
    pub fn group(&self) -> String {
        let mut g = self.scene.clone();
        for (k, v) in &self.group_params {
            let name = if k == "turn_rate" { "Ω" } else { k.as_str() };
            let _ = write!(g, " {name}={}", fmt_num(*v));
        }
        g
    }

    /// The (planner, selector) configuration.
    pub fn config(&self) -> String {
        format!("{}/{}", self.planner, self.selector)
    }

    /// The run's identity within a benchmark.
    pub fn key(&self) -> RunKey {
        RunKey {
            planner: self.planner.clone(),
            selector: self.selector.clone(),
            scene: self.scene.clone(),
            params: self
                .group_params
                .iter()
                .map(|(k, v)| format!("{k}={v:.9}"))
                .collect(),
            seed: self.seed,
        }
    }

    /// Whether the run was made (not `N/A`).
    pub fn is_run(&self) -> bool {
        self.error.is_none()
    }
}

/// Orders groups by scene, then by their parameter values as numbers
/// (so Ω = 2.26 comes before Ω = 10).
fn group_order(a: &RunRecord, b: &RunRecord) -> std::cmp::Ordering {
    a.scene.cmp(&b.scene).then_with(|| {
        let pa = a.group_params.iter();
        let pb = b.group_params.iter();
        for ((ka, va), (kb, vb)) in pa.zip(pb) {
            let o = ka.cmp(kb).then(va.total_cmp(vb));
            if o.is_ne() {
                return o;
            }
        }
        a.group_params.len().cmp(&b.group_params.len())
    })
}

/// Sorts records into the order of the tables: by group (scene, then
/// parameter values as numbers), planner (paper order), selector, seed.
/// Records of one run keep their order (the sort is stable). Reports are
/// made in this order, so they do not depend on the order in which
/// parallel runs, or the shards of a merged benchmark, finished.
pub fn sort_canonical(records: &mut [RunRecord]) {
    records.sort_by(canonical_order);
}

/// The order of [`sort_canonical`].
pub fn canonical_order(a: &RunRecord, b: &RunRecord) -> std::cmp::Ordering {
    group_order(a, b)
        .then_with(|| planner_rank(&a.planner).cmp(&planner_rank(&b.planner)))
        .then_with(|| a.planner.cmp(&b.planner))
        .then_with(|| selector_rank(&a.selector).cmp(&selector_rank(&b.selector)))
        .then_with(|| a.selector.cmp(&b.selector))
        .then_with(|| a.seed.cmp(&b.seed))
}

/// A parameter value as tables show it: two decimals at most, π by name.
fn fmt_num(v: f64) -> String {
    if (v - std::f64::consts::PI).abs() < 1e-9 {
        return "π".to_string();
    }
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// One line of a records file that holds a record.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordLine {
    /// 1-based line number.
    pub line: usize,
    /// The line's text, without its newline.
    pub text: String,
    /// The record it holds.
    pub record: RunRecord,
}

/// A records file as read by [`read_records`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordsRead {
    /// Every record, in file order.
    pub lines: Vec<RecordLine>,
    /// The incomplete last line that was dropped: its line number and its
    /// length in bytes.
    pub torn: Option<(usize, usize)>,
}

impl RecordsRead {
    /// The records, in file order.
    pub fn records(&self) -> Vec<RunRecord> {
        self.lines.iter().map(|l| l.record.clone()).collect()
    }

    /// A warning about the dropped last line, if one was dropped; `name`
    /// names the file.
    pub fn torn_warning(&self, name: &str) -> Option<String> {
        self.torn.map(|(line, bytes)| {
            format!(
                "{name}:{line}: dropped an incomplete last line ({bytes} bytes, left by a run that was killed while writing it); its run is made again on --resume"
            )
        })
    }
}

/// Most bytes a records file may have (a record is about 1 KiB, so this
/// is about a million runs).
pub const MAX_RECORDS_BYTES: u64 = 1 << 30;

/// Reads a JSON Lines file of records (see [`read_records`]).
pub fn load_records(path: &Path) -> Result<RecordsRead> {
    let len = std::fs::metadata(path)
        .with_context(|| format!("reading {}", path.display()))?
        .len();
    if len > MAX_RECORDS_BYTES {
        bail!(
            "{}: {len} bytes is more than a records file may have ({MAX_RECORDS_BYTES})",
            path.display()
        );
    }
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    read_records(&bytes, &path.display().to_string())
}

/// Parses a records file: one JSON [`RunRecord`] per line, each line ended
/// by a newline; `name` names the file in errors (`NAME:LINE: not a
/// benchmark record: ...`). Blank lines are skipped.
///
/// A benchmark appends each record with its newline in one write, so a
/// process killed while writing leaves at worst a last line without its
/// newline. Such a line, whatever it holds, is dropped and reported in
/// [`RecordsRead::torn`]; a line that is not a record anywhere else (or
/// not UTF-8) is damage, and refuses the whole file with its line number.
///
/// ```
/// use l4kde::results::{read_records, RunRecord};
/// let line = serde_json::to_string(&RunRecord::default()).unwrap();
/// let text = format!("{line}\n{}", &line[..10]);
/// let read = read_records(text.as_bytes(), "runs.jsonl").unwrap();
/// assert_eq!((read.lines.len(), read.torn), (1, Some((2, 10))));
/// let damaged = format!("{}\n{line}\n", &line[..10]);
/// let e = read_records(damaged.as_bytes(), "runs.jsonl").unwrap_err();
/// assert!(format!("{e:#}").starts_with("runs.jsonl:1: not a benchmark record"));
/// ```
pub fn read_records(bytes: &[u8], name: &str) -> Result<RecordsRead> {
    let mut out = RecordsRead::default();
    let mut rest = bytes;
    let mut number = 0;
    while !rest.is_empty() {
        number += 1;
        let Some(end) = rest.iter().position(|&b| b == b'\n') else {
            // The last line has no newline: a torn write.
            if !rest.iter().all(u8::is_ascii_whitespace) {
                out.torn = Some((number, rest.len()));
            }
            break;
        };
        let raw = &rest[..end];
        rest = &rest[end + 1..];
        let text = std::str::from_utf8(raw)
            .map_err(|e| anyhow::anyhow!("{name}:{number}: not a benchmark record: {e}"))?;
        let text = text.strip_suffix('\r').unwrap_or(text);
        if text.trim().is_empty() {
            continue;
        }
        let record: RunRecord = serde_json::from_str(text)
            .with_context(|| format!("{name}:{number}: not a benchmark record"))?;
        out.lines.push(RecordLine {
            line: number,
            text: text.to_string(),
            record,
        });
    }
    Ok(out)
}

/// Parses JSON Lines text of records ([`read_records`]), dropping an
/// incomplete last line.
pub fn parse_records(text: &str, name: &str) -> Result<Vec<RunRecord>> {
    read_records(text.as_bytes(), name).map(|r| r.records())
}

/// Summary statistics of one cell: a configuration within a group.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// Group (scene + parameters).
    pub group: String,
    /// Planner.
    pub planner: String,
    /// Selector.
    pub selector: String,
    /// Runs.
    pub runs: usize,
    /// Solved runs.
    pub solved: usize,
    /// Mean time-to-solution over solved runs, s.
    pub mean_s: Option<f64>,
    /// Standard deviation of the time-to-solution over solved runs, s.
    pub std_s: Option<f64>,
    /// Median time-to-solution over solved runs, s.
    pub median_s: Option<f64>,
    /// Median iterations to first solution... here: median iterations of solved runs.
    pub median_iterations: Option<f64>,
    /// Mean best cost over solved runs.
    pub mean_cost: Option<f64>,
    /// Mean selection time per iteration, µs, when measured.
    pub selection_us_per_iteration: Option<f64>,
    /// Why the configuration has no run (`N/A` in tables), when it has none.
    pub na: Option<String>,
}

impl Cell {
    /// Success rate in percent.
    pub fn success_pct(&self) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            100.0 * self.solved as f64 / self.runs as f64
        }
    }
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn mean_std(v: &[f64]) -> (Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (Some(m), Some(var.sqrt()))
}

/// The paper's planner order.
pub const PLANNER_ORDER: [&str; 6] = ["rrt", "ao-rrt", "anytime-rrt", "sst", "sst-star", "ao-est"];

fn planner_rank(p: &str) -> usize {
    PLANNER_ORDER
        .iter()
        .position(|q| *q == p)
        .unwrap_or(PLANNER_ORDER.len())
}

fn selector_rank(s: &str) -> usize {
    match s {
        "euclidean" => 0,
        "learned" => 1,
        "exact" => 2,
        "bound" => 3,
        _ => 4,
    }
}

/// Every cell of the records, sorted by group (scene, then parameter values
/// as numbers), planner (paper order) and selector. Records that are not
/// runs ([`RunRecord::error`]) count in no statistic; a configuration with
/// no run at all is a cell with `runs == 0` and [`Cell::na`] set.
pub fn cells(records: &[RunRecord]) -> Vec<Cell> {
    let mut sorted: Vec<&RunRecord> = records.iter().collect();
    sorted.sort_by(|a, b| {
        group_order(a, b)
            .then_with(|| planner_rank(&a.planner).cmp(&planner_rank(&b.planner)))
            .then_with(|| a.planner.cmp(&b.planner))
            .then_with(|| selector_rank(&a.selector).cmp(&selector_rank(&b.selector)))
            .then_with(|| a.selector.cmp(&b.selector))
    });
    let same = |a: &RunRecord, b: &RunRecord| {
        group_order(a, b).is_eq() && a.planner == b.planner && a.selector == b.selector
    };
    sorted
        .chunk_by(|a, b| same(a, b))
        .map(|all| {
            let rs: Vec<&RunRecord> = all.iter().copied().filter(|r| r.is_run()).collect();
            let solved: Vec<&RunRecord> = rs.iter().copied().filter(|r| r.solved).collect();
            let mut times: Vec<f64> = solved.iter().filter_map(|r| r.time_to_solution_s).collect();
            let (mean_s, std_s) = mean_std(&times);
            let mut iters: Vec<f64> = solved.iter().map(|r| r.iterations as f64).collect();
            let costs: Vec<f64> = solved.iter().filter_map(|r| r.cost).collect();
            let sel: Vec<f64> = rs
                .iter()
                .filter_map(|r| {
                    r.selection_s
                        .filter(|_| r.iterations > 0)
                        .map(|s| 1e6 * s / r.iterations as f64)
                })
                .collect();
            let first = all[0];
            Cell {
                group: first.group(),
                planner: first.planner.clone(),
                selector: first.selector.clone(),
                runs: rs.len(),
                solved: solved.len(),
                median_s: median(&mut times),
                mean_s,
                std_s,
                median_iterations: median(&mut iters),
                mean_cost: mean_std(&costs).0,
                selection_us_per_iteration: mean_std(&sel).0,
                na: if rs.is_empty() {
                    all.iter().find_map(|r| r.error.clone())
                } else {
                    None
                },
            }
        })
        .collect()
}

/// The paper's table layout as Markdown: rows are planners, and for every
/// group a "standard" and a "with L4KDE" column with `μ ± σ (success %)`;
/// the lowest mean time of each group is bold. Configurations absent from
/// the records (AO-EST has no L4KDE variant) show `N/A`.
pub fn markdown_table(cells: &[Cell]) -> String {
    let mut groups: Vec<&str> = cells.iter().map(|c| c.group.as_str()).collect();
    groups.dedup();
    let mut planners: Vec<&str> = cells.iter().map(|c| c.planner.as_str()).collect();
    planners.sort_by_key(|p| (planner_rank(p), p.to_string()));
    planners.dedup();
    let selectors = ["euclidean", "learned"];
    let find = |g: &str, p: &str, s: &str| {
        cells
            .iter()
            .find(|c| c.group == g && c.planner == p && c.selector == s)
    };
    let mut out = String::new();
    out.push_str("| planner |");
    for g in &groups {
        let _ = write!(out, " {g} standard | {g} with L4KDE |");
    }
    out.push_str("\n|---|");
    for _ in &groups {
        out.push_str("---|---|");
    }
    out.push('\n');
    for p in &planners {
        let _ = write!(out, "| {} |", display_planner(p));
        for g in &groups {
            let best = cells
                .iter()
                .filter(|c| c.group == *g && selectors.contains(&c.selector.as_str()))
                .filter_map(|c| c.mean_s)
                .fold(f64::INFINITY, f64::min);
            for s in selectors {
                match find(g, p, s).filter(|c| c.na.is_none()) {
                    None => out.push_str(" N/A |"),
                    Some(c) => {
                        let txt = match (c.mean_s, c.std_s) {
                            (Some(m), Some(sd)) => format!("{m:.3} ± {sd:.3}"),
                            _ => "–".to_string(),
                        };
                        let txt = if c.mean_s == Some(best) {
                            format!("**{txt}**")
                        } else {
                            txt
                        };
                        let _ = write!(out, " {txt} ({:.0}%) |", c.success_pct());
                    }
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The paper's name of a planner (`ao-rrt` → `AO-RRT`).
pub fn display_planner(p: &str) -> &str {
    match p {
        "rrt" => "RRT",
        "ao-rrt" => "AO-RRT",
        "anytime-rrt" => "Anytime-RRT",
        "sst" => "SST",
        "sst-star" => "SST*",
        "ao-est" => "AO-EST",
        other => other,
    }
}

/// The cells as CSV (one row per group × planner × selector).
pub fn csv_table(cells: &[Cell]) -> String {
    let mut out = String::from(
        "group,planner,selector,runs,solved,success_pct,mean_s,std_s,median_s,median_iterations,mean_cost,selection_us_per_iteration,na\n",
    );
    let o = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    for c in cells {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{:.1},{},{},{},{},{},{},{}",
            csv_quote(&c.group),
            c.planner,
            c.selector,
            c.runs,
            c.solved,
            c.success_pct(),
            o(c.mean_s),
            o(c.std_s),
            o(c.median_s),
            o(c.median_iterations),
            o(c.mean_cost),
            o(c.selection_us_per_iteration),
            c.na.as_deref().map_or(String::new(), csv_quote)
        );
    }
    out
}

/// A CSV field in double quotes, inner quotes doubled.
fn csv_quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// Success percentage over time of one configuration: the share of runs
/// solved by each time in `times`.
pub fn success_curve(runs: &[&RunRecord], times: &[f64]) -> Vec<f64> {
    times
        .iter()
        .map(|&t| {
            let solved = runs
                .iter()
                .filter(|r| r.solved && r.time_to_solution_s.is_some_and(|s| s <= t))
                .count();
            if runs.is_empty() {
                0.0
            } else {
                100.0 * solved as f64 / runs.len() as f64
            }
        })
        .collect()
}

/// The paper's Figures 3 and 4 for one group: success % over time, one
/// curve per planner × selector (solid = with L4KDE, dashed = standard).
pub struct SuccessFigure<'a> {
    /// Title.
    pub title: String,
    /// The runs of the group.
    pub runs: Vec<&'a RunRecord>,
}

impl Chart for SuccessFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        // The time axis ends a little after the last solution, not at the
        // time limit: the curves are flat from there on, and runs that
        // solve in milliseconds would otherwise be squeezed against the
        // axis of a 10 s limit.
        let limit = self.runs.iter().map(|r| r.time_limit_s).fold(0.0, f64::max);
        let last_solution = self
            .runs
            .iter()
            .filter_map(|r| r.time_to_solution_s)
            .fold(0.0, f64::max);
        let t_max = if last_solution > 0.0 && limit > 0.0 {
            (1.1 * last_solution).min(limit)
        } else {
            limit
        }
        .max(1e-3);
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_max, 0.0..101.0)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("success (%)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        let mut configs: BTreeMap<(usize, String, usize, String), Vec<&RunRecord>> =
            BTreeMap::new();
        for r in &self.runs {
            configs
                .entry((
                    planner_rank(&r.planner),
                    r.planner.clone(),
                    selector_rank(&r.selector),
                    r.selector.clone(),
                ))
                .or_default()
                .push(r);
        }
        let times: Vec<f64> = (0..=200).map(|i| t_max * i as f64 / 200.0).collect();
        for ((rank, planner, _, selector), runs) in &configs {
            let color = PALETTE[rank % PALETTE.len()];
            let ys = success_curve(runs, &times);
            let pts: Vec<(f64, f64)> = times.iter().copied().zip(ys).collect();
            let label = format!(
                "{} {}",
                display_planner(planner),
                if selector == "learned" {
                    "L4KDE"
                } else {
                    selector
                }
            );
            let style = ShapeStyle::from(&color).stroke_width(2);
            if selector == "learned" {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(
                            vec![(x, y), (x + 20, y)],
                            ShapeStyle::from(&color).stroke_width(2),
                        )
                    });
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                    .map_err(err)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], color));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// Writes a success-over-time figure per group into `dir` (`success_<group>.svg/png`).
pub fn write_success_figures(records: &[RunRecord], dir: &Path) -> Result<Vec<String>> {
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.is_run()) {
        groups.entry(r.group()).or_default().push(r);
    }
    let mut written = Vec::new();
    for (g, runs) in groups {
        let stem = format!("success_{}", slug(&g));
        save_svg_png(
            &dir.join(&stem),
            (900, 600),
            &SuccessFigure {
                title: format!("Success over time: {g}"),
                runs,
            },
        )?;
        written.push(stem);
    }
    Ok(written)
}

/// A file-name-safe version of a group name (`dubins Ω=π` → `dubins_w_pi`).
pub fn slug(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            'Ω' => out.push('w'),
            'π' => out.push_str("pi"),
            '.' => out.push('p'),
            c if c.is_ascii_alphanumeric() || c == '-' => out.push(c),
            _ => out.push('_'),
        }
    }
    out
}

/// The training pay-off of the paper's Figure 5: cumulative time saved by
/// L4KDE over `k` planning episodes, `y_k = Σ_{i≤k} (t_standard,i − t_L4KDE,i)`,
/// pairing runs by seed; an unsolved run counts as its time limit. Records
/// that are not runs are left out.
pub fn cumulative_savings(standard: &[&RunRecord], learned: &[&RunRecord]) -> Vec<f64> {
    let by_seed = |rs: &[&RunRecord]| -> BTreeMap<u64, f64> {
        rs.iter()
            .filter(|r| r.is_run())
            .map(|r| {
                (
                    r.seed,
                    r.time_to_solution_s
                        .filter(|_| r.solved)
                        .unwrap_or(r.time_limit_s),
                )
            })
            .collect()
    };
    let (s, l) = (by_seed(standard), by_seed(learned));
    let mut y = 0.0;
    s.iter()
        .filter_map(|(seed, ts)| l.get(seed).map(|tl| ts - tl))
        .map(|d| {
            y += d;
            y
        })
        .collect()
}

/// A training loss curve: `(wall_s, train_loss, val_loss)` rows.
pub fn load_loss_curve(path: &Path) -> Result<Vec<(f64, f64, f64)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(w), Some(t), Some(v)) = (col("wall_s"), col("train_loss"), col("val_loss")) else {
        bail!(
            "{}:1: expected columns wall_s, train_loss, val_loss",
            path.display()
        );
    };
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |k: usize| -> Result<f64> {
            f.get(k)
                .and_then(|s| s.trim().parse().ok())
                .with_context(|| {
                    format!(
                        "{}:{}: not a number in column {}",
                        path.display(),
                        i + 2,
                        k + 1
                    )
                })
        };
        out.push((num(w)?, num(t)?, num(v)?));
    }
    Ok(out)
}

/// Figure 5: loss over wall time (left) beside the cumulative time saved
/// minus the training time (right).
pub struct PayoffFigure {
    /// `(wall_s, train_loss, val_loss)`.
    pub loss: Vec<(f64, f64, f64)>,
    /// Training time, s (the sunk cost).
    pub training_s: f64,
    /// `y_k` for k = 1..n.
    pub savings: Vec<f64>,
}

impl PayoffFigure {
    /// First episode count after which the saved time exceeds the training time.
    pub fn break_even(&self) -> Option<usize> {
        self.savings
            .iter()
            .position(|y| *y >= self.training_s)
            .map(|i| i + 1)
    }
}

impl Chart for PayoffFigure {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (left, right) = area.split_horizontally(area.dim_in_pixel().0 / 2);
        let t_max = self.loss.iter().map(|r| r.0).fold(1e-3, f64::max);
        let l_max = self.loss.iter().map(|r| r.1.max(r.2)).fold(1e-9, f64::max);
        let mut c = ChartBuilder::on(&left)
            .caption("Training loss", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 0.0..l_max * 1.05)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc("wall time (s)")
            .y_desc("MSE")
            .draw()
            .map_err(err)?;
        c.draw_series(LineSeries::new(
            self.loss.iter().map(|r| (r.0, r.1)),
            PALETTE[0].stroke_width(2),
        ))
        .map_err(err)?
        .label("train")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[0]));
        c.draw_series(LineSeries::new(
            self.loss.iter().map(|r| (r.0, r.2)),
            PALETTE[1].stroke_width(2),
        ))
        .map_err(err)?
        .label("validation")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[1]));
        c.configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .draw()
            .map_err(err)?;

        let n = self.savings.len().max(1) as f64;
        let ys: Vec<f64> = self.savings.iter().map(|y| y - self.training_s).collect();
        let lo = ys.iter().copied().fold(-self.training_s, f64::min).min(0.0);
        let hi = ys.iter().copied().fold(0.0, f64::max).max(1e-3);
        let mut c = ChartBuilder::on(&right)
            .caption("Time saved minus training time", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, lo * 1.05..hi * 1.05)
            .map_err(err)?;
        c.configure_mesh()
            .x_desc("planning episodes k")
            .y_desc("s")
            .draw()
            .map_err(err)?;
        c.draw_series(LineSeries::new(vec![(0.0, 0.0), (n, 0.0)], BLACK.mix(0.5)))
            .map_err(err)?;
        c.draw_series(LineSeries::new(
            std::iter::once((0.0, -self.training_s))
                .chain(ys.iter().enumerate().map(|(i, y)| ((i + 1) as f64, *y))),
            PALETTE[2].stroke_width(2),
        ))
        .map_err(err)?;
        Ok(())
    }
}

/// Writes the records in OMPL's benchmark log format, one experiment per
/// group, so `ompl_benchmark_statistics.py` (and so Planner Arena) can read
/// them. Returns the files written.
pub fn write_ompl_logs(records: &[RunRecord], dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.is_run()) {
        groups.entry(r.group()).or_default().push(r);
    }
    let mut written = Vec::new();
    for (g, runs) in groups {
        let mut configs: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
        for r in &runs {
            configs
                .entry(format!(
                    "control_{}_{}",
                    r.planner.replace('-', "_"),
                    r.selector
                ))
                .or_default()
                .push(r);
        }
        let limit = runs.iter().map(|r| r.time_limit_s).fold(0.0, f64::max);
        let total: f64 = runs.iter().map(|r| r.wall_s).sum();
        let max_runs = configs.values().map(Vec::len).max().unwrap_or(0);
        let mut s = String::new();
        let _ = writeln!(s, "l4kde version {}", env!("CARGO_PKG_VERSION"));
        let _ = writeln!(s, "Experiment {}", slug(&g));
        let params: Vec<(&String, &f64)> = runs
            .first()
            .map(|r| r.group_params.iter().collect())
            .unwrap_or_default();
        let _ = writeln!(s, "{} experiment properties", params.len());
        for (k, v) in &params {
            let _ = writeln!(s, "{k} REAL = {v}");
        }
        let _ = writeln!(s, "Running on l4kde");
        let _ = writeln!(s, "Starting at 1970-01-01T00:00:00");
        let _ = writeln!(
            s,
            "<<<|\nscene {}\n|>>>",
            runs.first().map_or("", |r| r.scene.as_str())
        );
        let _ = writeln!(s, "<<<|\n|>>>");
        let _ = writeln!(s, "0 is the random seed");
        let _ = writeln!(s, "{limit} seconds per run");
        let _ = writeln!(s, "0 MB per run");
        let _ = writeln!(s, "{max_runs} runs per planner");
        let _ = writeln!(s, "{total} seconds spent to collect the data");
        let _ = writeln!(s, "0 enum types");
        let _ = writeln!(s, "{} planners", configs.len());
        for (name, rs) in &configs {
            let _ = writeln!(s, "{name}");
            let _ = writeln!(s, "0 common properties");
            let props = [
                "time REAL",
                "solved BOOLEAN",
                "solution length REAL",
                "graph states INTEGER",
                "iterations INTEGER",
                "seed INTEGER",
                "time to first solution REAL",
            ];
            let _ = writeln!(s, "{} properties for each run", props.len());
            for p in props {
                let _ = writeln!(s, "{p}");
            }
            let _ = writeln!(s, "{} runs", rs.len());
            for r in rs {
                let o = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
                let _ = writeln!(
                    s,
                    "{}; {}; {}; {}; {}; {}; {}; ",
                    r.wall_s,
                    u8::from(r.solved),
                    o(r.cost),
                    r.tree_nodes,
                    r.iterations,
                    r.seed,
                    o(r.time_to_solution_s)
                );
            }
            let _ = writeln!(s, "3 progress properties for each run");
            let _ = writeln!(s, "time REAL\nbest cost REAL\niterations INTEGER");
            let _ = writeln!(s, "{} runs", rs.len());
            for r in rs {
                for imp in &r.improvements {
                    let _ = write!(s, "{},{},{},;", imp.time_s, imp.cost, imp.iterations);
                }
                s.push('\n');
            }
            s.push_str(".\n");
        }
        let path = dir.join(format!("{}.log", slug(&g)));
        crate::atomic::write(&path, s).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(planner: &str, selector: &str, seed: u64, t: Option<f64>) -> RunRecord {
        RunRecord {
            scene: "s".into(),
            system: "dubins".into(),
            planner: planner.into(),
            selector: selector.into(),
            seed,
            time_limit_s: 10.0,
            group_params: [("turn_rate".to_string(), 0.5)].into_iter().collect(),
            solved: t.is_some(),
            time_to_solution_s: t,
            cost: t.map(|_| 20.0),
            iterations: 100,
            tree_nodes: 50,
            wall_s: t.unwrap_or(10.0),
            selection_s: Some(0.001),
            ..RunRecord::default()
        }
    }

    fn refused(planner: &str, selector: &str, seed: u64) -> RunRecord {
        RunRecord {
            error: Some("not supported".into()),
            ..rec(planner, selector, seed, None)
        }
    }

    #[test]
    fn refused_runs_are_na_and_count_nowhere() {
        let rs = vec![
            rec("ao-est", "euclidean", 1, Some(2.0)),
            refused("ao-est", "learned", 1),
            refused("rrt", "euclidean", 1),
            rec("rrt", "euclidean", 2, Some(4.0)),
        ];
        let cs = cells(&rs);
        let na = cs.iter().find(|c| c.selector == "learned").unwrap();
        assert_eq!((na.runs, na.na.as_deref()), (0, Some("not supported")));
        let rrt = cs.iter().find(|c| c.planner == "rrt").unwrap();
        assert_eq!((rrt.runs, rrt.solved, rrt.na.as_deref()), (1, 1, None));
        let md = markdown_table(&cs);
        assert!(
            md.contains("| AO-EST | **2.000 ± 0.000** (100%) | N/A |"),
            "{md}"
        );
        assert!(md.contains("| RRT | 4.000 ± 0.000 (100%) | N/A |"), "{md}");
        assert!(csv_table(&cs).contains(",\"not supported\"\n"));
        let l = rec("ao-est", "learned", 1, Some(1.0));
        assert_eq!(cumulative_savings(&[&rs[0]], &[&rs[1]]), Vec::<f64>::new());
        assert_eq!(cumulative_savings(&[&rs[0]], &[&l]), vec![1.0]);
    }

    #[test]
    fn groups_sort_by_value_and_the_last_record_of_a_run_counts() {
        let at = |w: f64, t: f64| RunRecord {
            group_params: [("turn_rate".to_string(), w)].into_iter().collect(),
            ..rec("rrt", "euclidean", 1, Some(t))
        };
        let cs = cells(&[at(10.0, 1.0), at(2.26, 1.0), at(0.5, 1.0)]);
        let groups: Vec<&str> = cs.iter().map(|c| c.group.as_str()).collect();
        assert_eq!(groups, ["s Ω=0.5", "s Ω=2.26", "s Ω=10"]);
        let pi = at(std::f64::consts::PI, 1.0).group();
        assert_eq!((pi.as_str(), slug(&pi).as_str()), ("s Ω=π", "s_w_pi"));
        let again = RunRecord {
            group_params: [("turn_rate".to_string(), 0.1 + 0.2)].into_iter().collect(),
            ..refused("rrt", "euclidean", 1)
        };
        let first = at(0.3, 1.0);
        assert_eq!(
            first.key(),
            again.key(),
            "parameter values match to nine decimals"
        );
        let kept = latest_by_key(vec![first, at(0.5, 2.0), again.clone()]);
        assert_eq!(kept.len(), 2);
        assert_eq!(kept[0], again);
    }

    #[test]
    fn cells_and_tables() {
        let rs = vec![
            rec("rrt", "euclidean", 1, Some(1.0)),
            rec("rrt", "euclidean", 2, Some(3.0)),
            rec("rrt", "euclidean", 3, None),
            rec("rrt", "learned", 1, Some(0.5)),
            rec("ao-est", "euclidean", 1, Some(2.0)),
        ];
        let cs = cells(&rs);
        let c = cs
            .iter()
            .find(|c| c.planner == "rrt" && c.selector == "euclidean")
            .unwrap();
        assert_eq!((c.runs, c.solved), (3, 2));
        assert_eq!(c.mean_s, Some(2.0));
        assert!((c.std_s.unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(c.median_s, Some(2.0));
        assert!((c.selection_us_per_iteration.unwrap() - 10.0).abs() < 1e-9);
        let md = markdown_table(&cs);
        assert!(
            md.contains("| RRT | 2.000 ± 1.414 (67%) | **0.500 ± 0.000** (100%) |"),
            "{md}"
        );
        assert!(
            md.contains("| AO-EST | 2.000 ± 0.000 (100%) | N/A |"),
            "{md}"
        );
        assert!(md.find("RRT").unwrap() < md.find("AO-EST").unwrap());
        let csv = csv_table(&cs);
        assert_eq!(csv.lines().count(), 4);
    }

    #[test]
    fn curves_and_savings() {
        let a = rec("rrt", "euclidean", 1, Some(2.0));
        let b = rec("rrt", "euclidean", 2, None);
        let curve = success_curve(&[&a, &b], &[1.0, 2.0, 10.0]);
        assert_eq!(curve, vec![0.0, 50.0, 50.0]);
        let l1 = rec("rrt", "learned", 1, Some(0.5));
        let l2 = rec("rrt", "learned", 2, Some(4.0));
        // seed 1 saves 1.5 s, seed 2 saves 10 − 4 = 6 s (unsolved counts as the limit).
        assert_eq!(cumulative_savings(&[&a, &b], &[&l1, &l2]), vec![1.5, 7.5]);
        let fig = PayoffFigure {
            loss: vec![],
            training_s: 5.0,
            savings: vec![1.5, 7.5],
        };
        assert_eq!(fig.break_even(), Some(2));
    }

    #[test]
    fn ompl_log_has_the_documented_shape() {
        let dir = std::env::temp_dir().join(format!("l4kde-ompl-{}", std::process::id()));
        let rs = vec![
            rec("rrt", "euclidean", 1, Some(1.0)),
            rec("rrt", "learned", 1, None),
        ];
        let files = write_ompl_logs(&rs, &dir).unwrap();
        let text = std::fs::read_to_string(&files[0]).unwrap();
        assert!(text.contains(
            "2 planners\ncontrol_rrt_euclidean\n0 common properties\n7 properties for each run\n"
        ));
        assert!(
            text.contains("1 runs\n1; 1; 20; 50; 100; 1; 1; \n"),
            "{text}"
        );
        assert_eq!(text.matches("\n.\n").count(), 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn figures_are_written_as_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("l4kde-fig-{}", std::process::id()));
        let rs = vec![
            rec("rrt", "euclidean", 1, Some(1.0)),
            rec("rrt", "learned", 1, Some(0.2)),
        ];
        let stems = write_success_figures(&rs, &dir).unwrap();
        assert_eq!(stems, vec!["success_s_w_0p5".to_string()]);
        for ext in ["svg", "png"] {
            let len = std::fs::metadata(dir.join(&stems[0]).with_extension(ext))
                .unwrap()
                .len();
            assert!(len > 1000, "{ext}: {len} bytes");
        }
        let fig = PayoffFigure {
            loss: vec![(0.0, 1.0, 1.1), (1.0, 0.5, 0.6)],
            training_s: 1.0,
            savings: vec![0.5, 2.0],
        };
        save_svg_png(&dir.join("payoff"), (1000, 400), &fig).unwrap();
        assert!(dir.join("payoff.png").exists());
        if std::env::var_os("L4KDE_KEEP_FIGURES").is_none() {
            std::fs::remove_dir_all(&dir).ok();
        }
    }

    #[test]
    fn bad_record_lines_are_named() {
        let path = std::env::temp_dir().join(format!("l4kde-bad-{}.jsonl", std::process::id()));
        std::fs::write(&path, "{}\n").unwrap();
        let e = format!("{:#}", load_records(&path).unwrap_err());
        assert!(e.contains(":1: not a benchmark record"), "{e}");
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn only_a_last_line_without_its_newline_is_dropped() {
        let r = serde_json::to_string(&rec("rrt", "euclidean", 1, Some(0.1))).unwrap();
        let whole = format!("{r}\n\n{r}\n");
        let read = read_records(whole.as_bytes(), "f").unwrap();
        assert_eq!(read.lines.len(), 2);
        assert_eq!((read.lines[1].line, read.torn), (3, None));
        assert_eq!(read.lines[1].text, r);
        // Torn anywhere inside the line, even inside a multi-byte character.
        let with_omega = format!("{r}\n{}", r.replace("\"rrt\"", "\"rrtΩ\""));
        let cut = with_omega.find('Ω').unwrap() + 1;
        for end in [r.len() + 2, cut, with_omega.len()] {
            let read = read_records(&with_omega.as_bytes()[..end], "f").unwrap();
            assert_eq!(read.lines.len(), 1, "cut at {end}");
            assert_eq!(read.torn, Some((2, end - r.len() - 1)));
            assert!(read.torn_warning("f").unwrap().starts_with("f:2: dropped"));
        }
        // Damage before the last line, or a broken line with its newline.
        let e = read_records(format!("{}\n{r}\n", &r[..9]).as_bytes(), "f").unwrap_err();
        assert!(
            format!("{e:#}").starts_with("f:1: not a benchmark record"),
            "{e:#}"
        );
        let e = read_records(format!("{r}\n{}\n", &r[..9]).as_bytes(), "f").unwrap_err();
        assert!(
            format!("{e:#}").starts_with("f:2: not a benchmark record"),
            "{e:#}"
        );
        let e = read_records(b"\xff\xfe\n", "f").unwrap_err();
        assert!(
            format!("{e:#}").starts_with("f:1: not a benchmark record"),
            "{e:#}"
        );
    }
}
