//! Everything a benchmark leaves in its output folder besides the
//! records, made from `runs.jsonl` alone (so `l4kde bench --report-only`
//! remakes it at any time):
//!
//! | file | what |
//! |------|------|
//! | `table1.md`, `table1.csv` | the paper's Table 1: Dubins-car groups (one per Ω) |
//! | `table2.md`, `table2.csv` | Table 2: every other system (pendulum, trailer) |
//! | `figures/success_<group>.svg/png` | Figures 3 and 4: success over time, per group |
//! | `figures/payoff.svg/png`, `payoff.csv` | Figure 5: training loss, and the time L4KDE saved |
//! | `ompl/<group>.log` | OMPL benchmark logs (for `ompl_benchmark_statistics.py`) |
//! | `ratios.md` | each selector against the standard one, same run: time, iterations, cost per iteration |
//! | `throughput.md` | iterations per second early and late in runs past 8 s |
//! | `figures/cost_<group>.svg/png` | median best cost over time of the anytime planners |
//! | `report.md` | the tables, what is N/A and why, and what was skipped |
//!
//! A table or figure without data is skipped with a note in `report.md`.
//!
//! The records are taken in [`results::sort_canonical`] order, not file
//! order, so every file here is the same however the runs were spread
//! over threads or shards (apart from the times the runs measured).

use super::RUNS_FILE;
use crate::charts::save_svg_png;
use crate::results::{self, Cell, PayoffFigure, RunRecord};
use anyhow::Result;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the report needs besides the records.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// Title heading `report.md`.
    pub title: String,
    /// A training loss curve CSV (`wall_s,train_loss,val_loss`) for Figure 5.
    pub loss_curve: Option<PathBuf>,
    /// The planner of Figure 5 (the paper: AO-RRT).
    pub payoff_planner: String,
    /// The system of Figure 5 (the paper: the pendulum).
    pub payoff_system: String,
    /// Notes to add to `report.md` (e.g. that a merge is partial).
    pub notes: Vec<String>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            title: "Benchmark".to_string(),
            loss_curve: None,
            payoff_planner: "ao-rrt".to_string(),
            payoff_system: "pendulum".to_string(),
            notes: Vec::new(),
        }
    }
}

/// What [`write_report`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Records read (one per run, the last of each).
    pub records: usize,
    /// Files written, relative to the output folder.
    pub files: Vec<PathBuf>,
    /// What was skipped or is N/A, and why.
    pub notes: Vec<String>,
    /// The Markdown tables (Table 1 then Table 2, those that have data).
    pub tables: String,
}

/// Table legend, shared by both tables.
const LEGEND: &str = "Time to first solution in s, μ ± σ over the solved runs, \
(success % of all runs); the fastest mean of each column pair in bold. \
*standard*: Euclidean node selection; *with L4KDE*: the learned selector. \
N/A: the configuration could not be run (see the notes).";

/// The same-run comparison with the standard selector (`ratios.md`), the
/// anytime planners' throughput (`throughput.md`) and their median cost
/// over time (`figures/cost_<group>`), where the records have data for them
/// (see [`crate::analysis`]).
fn analyses(
    out: &Path,
    records: &[RunRecord],
    files: &mut Vec<PathBuf>,
    tables: &mut String,
) -> Result<()> {
    use crate::analysis;
    let rows = analysis::ratio_rows(records);
    if !rows.is_empty() {
        let md = format!(
            "### L4KDE against the standard selector, same run

Medians over seeds (an unsolved run counts at its time limit). Time and iteration ratios: standard over the selector's (> 1: the selector is faster); cost per iteration: the selector's wall time per iteration over the standard one's.

{}",
            analysis::ratio_table(&rows)
        );
        write(out, "ratios.md", &md, files)?;
        tables.push_str(&md);
        tables.push('\n');
    }
    let rows = analysis::throughput_rows(records);
    if !rows.is_empty() {
        let md = format!(
            "### Throughput of runs that went on past 8 s

Iterations per second in the first 0.5 s and from 2 s to 8 s, medians over seeds.

{}",
            analysis::throughput_table(&rows)
        );
        write(out, "throughput.md", &md, files)?;
        tables.push_str(&md);
        tables.push('\n');
    }
    for (g, runs) in analysis::cost_figure_groups(records) {
        let stem = format!("cost_{}", results::slug(&g));
        save_svg_png(
            &out.join("figures").join(&stem),
            (900, 600),
            &analysis::CostFigure {
                title: format!("Median best cost over time: {g}"),
                runs,
            },
        )?;
        for ext in ["svg", "png"] {
            files.push(Path::new("figures").join(format!("{stem}.{ext}")));
        }
    }
    Ok(())
}

/// Reads `OUT/runs.jsonl` and writes every table, figure and log.
pub fn write_report(out: &Path, options: &ReportOptions) -> Result<Report> {
    let path = out.join(RUNS_FILE);
    let read = results::load_records(&path)?;
    let mut files = Vec::new();
    let mut notes = Vec::new();
    notes.extend(read.torn_warning(&path.display().to_string()));
    notes.extend(options.notes.iter().cloned());
    let mut records = results::latest_by_key(read.records());
    results::sort_canonical(&mut records);
    let mut tables = String::new();

    let (dubins, others): (Vec<RunRecord>, Vec<RunRecord>) =
        records.iter().cloned().partition(|r| r.system == "dubins");
    let all_cells = results::cells(&records);
    for (stem, name, rs, what) in [
        ("table1", "Table 1", &dubins, "the Dubins car"),
        ("table2", "Table 2", &others, "the pendulum and the trailer"),
    ] {
        if rs.is_empty() {
            notes.push(format!("{name} skipped: no runs of {what}"));
            continue;
        }
        let cells = results::cells(rs);
        let md = format!(
            "### {name}: {what}\n\n{LEGEND}\n\n{}",
            results::markdown_table(&cells)
        );
        write(out, &format!("{stem}.md"), &md, &mut files)?;
        write(
            out,
            &format!("{stem}.csv"),
            &results::csv_table(&cells),
            &mut files,
        )?;
        tables.push_str(&md);
        tables.push('\n');
    }
    notes.extend(na_notes(&all_cells));

    for stem in results::write_success_figures(&records, &out.join("figures"))? {
        for ext in ["svg", "png"] {
            files.push(Path::new("figures").join(format!("{stem}.{ext}")));
        }
    }
    payoff(out, &records, options, &mut files, &mut notes)?;
    analyses(out, &records, &mut files, &mut tables)?;
    for f in results::write_ompl_logs(&records, &out.join("ompl"))? {
        files.push(f.strip_prefix(out).map_or(f.clone(), Path::to_path_buf));
    }

    let mut md = format!("# {}\n\n", options.title);
    let runs = records.iter().filter(|r| r.is_run()).count();
    let _ = writeln!(
        md,
        "{} runs ({} solved), {} N/A, from `{RUNS_FILE}`.\n",
        runs,
        records.iter().filter(|r| r.solved).count(),
        records.len() - runs
    );
    md.push_str(&tables);
    if !notes.is_empty() {
        md.push_str("\n## Notes\n\n");
        for n in &notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    md.push_str("\n## Files\n\n");
    for f in &files {
        let _ = writeln!(md, "- `{}`", f.display());
    }
    write(out, "report.md", &md, &mut files)?;
    Ok(Report {
        records: records.len(),
        files,
        notes,
        tables,
    })
}

fn write(out: &Path, name: &str, text: &str, files: &mut Vec<PathBuf>) -> Result<()> {
    let path = out.join(name);
    crate::atomic::write(&path, text)
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    files.push(PathBuf::from(name));
    Ok(())
}

/// One note per N/A configuration and reason (not one per group).
fn na_notes(cells: &[Cell]) -> Vec<String> {
    let mut seen: BTreeSet<(String, String)> = BTreeSet::new();
    let mut out = Vec::new();
    for c in cells {
        if let Some(reason) = &c.na {
            let config = format!("{}/{}", c.planner, c.selector);
            if seen.insert((config.clone(), reason.clone())) {
                out.push(format!("N/A {config} (first in {}): {reason}", c.group));
            }
        }
    }
    out
}

/// Figure 5 and `payoff.csv`: the time L4KDE saved, episode by episode,
/// for the chosen planner on the first group of the chosen system that has
/// both selectors; the figure also needs the loss curve.
fn payoff(
    out: &Path,
    records: &[RunRecord],
    options: &ReportOptions,
    files: &mut Vec<PathBuf>,
    notes: &mut Vec<String>,
) -> Result<()> {
    let (planner, system) = (&options.payoff_planner, &options.payoff_system);
    let of = |group: &str, selector: &str| -> Vec<&RunRecord> {
        records
            .iter()
            .filter(|r| r.is_run() && r.system == *system && r.planner == *planner)
            .filter(|r| r.group() == group && r.selector == selector)
            .collect()
    };
    let mut groups: Vec<String> = Vec::new();
    for g in records
        .iter()
        .filter(|r| r.system == *system)
        .map(RunRecord::group)
    {
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let found = groups.iter().find_map(|g| {
        let (s, l) = (of(g, "euclidean"), of(g, "learned"));
        (!s.is_empty() && !l.is_empty()).then(|| (g.clone(), results::cumulative_savings(&s, &l)))
    });
    let Some((group, savings)) = found.filter(|(_, s)| !s.is_empty()) else {
        notes.push(format!(
            "Figure 5 skipped: no {planner} runs on the {system} with both the euclidean and the learned selector"
        ));
        return Ok(());
    };
    let mut csv = String::from("episode,saved_s\n");
    for (k, y) in savings.iter().enumerate() {
        let _ = writeln!(csv, "{},{y}", k + 1);
    }
    write(out, "payoff.csv", &csv, files)?;
    let Some(path) = &options.loss_curve else {
        notes.push(format!(
            "Figure 5 skipped: no training loss curve given (--loss-curve); the time saved on {group} is in payoff.csv"
        ));
        return Ok(());
    };
    let loss = results::load_loss_curve(path)?;
    let training_s = loss.last().map_or(0.0, |r| r.0);
    let fig = PayoffFigure {
        loss,
        training_s,
        savings,
    };
    save_svg_png(&out.join("figures").join("payoff"), (1200, 450), &fig)?;
    files.push(Path::new("figures").join("payoff.svg"));
    files.push(Path::new("figures").join("payoff.png"));
    notes.push(match fig.break_even() {
        Some(k) => format!(
            "Figure 5 ({group}, {planner}): training took {training_s:.1} s; L4KDE has saved that much after {k} episodes"
        ),
        None => format!(
            "Figure 5 ({group}, {planner}): training took {training_s:.1} s; L4KDE has not saved that much within {} episodes",
            fig.savings.len()
        ),
    });
    Ok(())
}
