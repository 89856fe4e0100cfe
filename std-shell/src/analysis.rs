//! The numbers behind the benchmark targets, from the records alone: how
//! L4KDE compares with the standard selector in the same run, and how the
//! anytime planners keep up their pace.
//!
//! * [`ratio_rows`]: per group, planner and non-standard selector, the
//!   medians over seeds of the time to the first solution, of the
//!   iterations to it and of the wall time per iteration, each beside the
//!   standard (Euclidean) selector's and as a ratio, plus the candidates the
//!   selector scored per query. A run that did not solve counts at its time
//!   limit (and its iterations at the end), so a selector that fails more
//!   often cannot look faster.
//! * [`throughput_rows`]: for runs that went on past 8 s, the iterations per
//!   second in the first 0.5 s and between 2 s and 8 s (from the runs'
//!   progress checkpoints), median over seeds: an anytime planner whose
//!   selection grows costly with the tree slows down in the second window.
//! * [`CostFigure`]: the median best cost over time of the anytime planners
//!   (AO-RRT, Anytime-RRT), one curve per selector.

use crate::charts::{err, Chart, PALETTE};
use crate::results::{display_planner, RunRecord, PLANNER_ORDER};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The standard selector every other one is compared with.
pub const STANDARD: &str = "euclidean";

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| !x.is_nan());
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

/// The time to the first solution, or the limit for an unsolved run.
fn time_or_limit(r: &RunRecord) -> f64 {
    r.time_to_solution_s
        .filter(|_| r.solved)
        .unwrap_or(r.time_limit_s)
}

/// Iterations to the first solution, or all of them for an unsolved run.
fn iterations_or_all(r: &RunRecord) -> f64 {
    r.first_solution_iteration
        .filter(|_| r.solved)
        .unwrap_or(r.iterations) as f64
}

/// Wall time per iteration in µs.
fn us_per_iteration(r: &RunRecord) -> f64 {
    if r.iterations == 0 {
        f64::NAN
    } else {
        r.wall_s * 1e6 / r.iterations as f64
    }
}

/// One selector against the standard one, in one group and planner.
#[derive(Clone, Debug, PartialEq)]
pub struct RatioRow {
    /// The group (scene and parameters).
    pub group: String,
    /// The planner.
    pub planner: String,
    /// The selector compared with [`STANDARD`].
    pub selector: String,
    /// Runs of the standard selector and of this one.
    pub runs: (usize, usize),
    /// Solved runs of each.
    pub solved: (usize, usize),
    /// Median time to the first solution (limit if unsolved), s, of each.
    pub time_s: (f64, f64),
    /// Median iterations to it, of each.
    pub iterations: (f64, f64),
    /// Median wall time per iteration, µs, of each.
    pub us_per_iteration: (f64, f64),
    /// This selector's median candidates scored per query, if recorded.
    pub scored_per_query: Option<f64>,
}

impl RatioRow {
    /// Standard time over this selector's (> 1: this one is faster).
    pub fn time_ratio(&self) -> f64 {
        self.time_s.0 / self.time_s.1
    }
    /// Standard iterations over this selector's.
    pub fn iteration_ratio(&self) -> f64 {
        self.iterations.0 / self.iterations.1
    }
    /// This selector's time per iteration over the standard one's.
    pub fn cost_per_iteration(&self) -> f64 {
        self.us_per_iteration.1 / self.us_per_iteration.0
    }
}

type ConfigRuns<'a> = BTreeMap<(String, usize, String, String), Vec<&'a RunRecord>>;

/// Runs grouped by (group, planner rank, planner, selector).
fn by_config(records: &[RunRecord]) -> ConfigRuns<'_> {
    let mut m: ConfigRuns<'_> = BTreeMap::new();
    for r in records.iter().filter(|r| r.is_run()) {
        let rank = PLANNER_ORDER
            .iter()
            .position(|p| *p == r.planner)
            .unwrap_or(PLANNER_ORDER.len());
        m.entry((r.group(), rank, r.planner.clone(), r.selector.clone()))
            .or_default()
            .push(r);
    }
    m
}

/// Every (group, planner, selector ≠ standard) that has runs of both.
pub fn ratio_rows(records: &[RunRecord]) -> Vec<RatioRow> {
    let configs = by_config(records);
    let mut rows = Vec::new();
    for ((group, rank, planner, selector), runs) in &configs {
        if selector == STANDARD {
            continue;
        }
        let key = (group.clone(), *rank, planner.clone(), STANDARD.to_string());
        let Some(std_runs) = configs.get(&key) else {
            continue;
        };
        let med = |rs: &[&RunRecord], f: fn(&RunRecord) -> f64| {
            median(rs.iter().map(|r| f(r)).collect()).unwrap_or(f64::NAN)
        };
        let scored = median(runs.iter().filter_map(|r| r.scored_per_query).collect());
        rows.push(RatioRow {
            group: group.clone(),
            planner: planner.clone(),
            selector: selector.clone(),
            runs: (std_runs.len(), runs.len()),
            solved: (
                std_runs.iter().filter(|r| r.solved).count(),
                runs.iter().filter(|r| r.solved).count(),
            ),
            time_s: (med(std_runs, time_or_limit), med(runs, time_or_limit)),
            iterations: (
                med(std_runs, iterations_or_all),
                med(runs, iterations_or_all),
            ),
            us_per_iteration: (med(std_runs, us_per_iteration), med(runs, us_per_iteration)),
            scored_per_query: scored,
        });
    }
    rows
}

fn selector_label(s: &str) -> &str {
    if s == "learned" {
        "L4KDE"
    } else {
        s
    }
}

/// [`ratio_rows`] as a Markdown table.
pub fn ratio_table(rows: &[RatioRow]) -> String {
    let mut md = String::from(
        "| group | planner | selector | success (std / sel) | median time to first solution, s (std / sel) | time ratio | iterations ratio | µs per iteration (std / sel) | cost per iteration | scored per query |\n|---|---|---|---|---|---:|---:|---|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {}/{} / {}/{} | {:.4} / {:.4} | {:.2}× | {:.2}× | {:.2} / {:.2} | {:.1}× | {} |",
            r.group,
            display_planner(&r.planner),
            selector_label(&r.selector),
            r.solved.0,
            r.runs.0,
            r.solved.1,
            r.runs.1,
            r.time_s.0,
            r.time_s.1,
            r.time_ratio(),
            r.iteration_ratio(),
            r.us_per_iteration.0,
            r.us_per_iteration.1,
            r.cost_per_iteration(),
            r.scored_per_query
                .map_or_else(|| "–".to_string(), |s| format!("{s:.1}")),
        );
    }
    md
}

/// Iterations per second of one configuration in two windows of its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ThroughputRow {
    /// The group.
    pub group: String,
    /// The planner.
    pub planner: String,
    /// The selector.
    pub selector: String,
    /// Runs that reached 8 s.
    pub runs: usize,
    /// Median iterations per second in the first 0.5 s.
    pub early: f64,
    /// Median iterations per second from 2 s to 8 s.
    pub late: f64,
}

impl ThroughputRow {
    /// `late / early`.
    pub fn ratio(&self) -> f64 {
        self.late / self.early
    }
}

/// The first checkpoint at or after `t` seconds.
fn checkpoint(r: &RunRecord, t: f64) -> Option<(f64, f64)> {
    r.progress
        .iter()
        .find(|c| c.time_s >= t)
        .map(|c| (c.time_s, c.iterations as f64))
}

/// Every configuration with runs that went on past 8 s.
pub fn throughput_rows(records: &[RunRecord]) -> Vec<ThroughputRow> {
    let mut rows = Vec::new();
    for ((group, _, planner, selector), runs) in by_config(records) {
        let mut early = Vec::new();
        let mut late = Vec::new();
        for r in runs {
            let (Some(a), Some(b), Some(c)) =
                (checkpoint(r, 0.5), checkpoint(r, 2.0), checkpoint(r, 8.0))
            else {
                continue;
            };
            if a.0 > 0.0 && c.0 > b.0 {
                early.push(a.1 / a.0);
                late.push((c.1 - b.1) / (c.0 - b.0));
            }
        }
        if let (Some(e), Some(l)) = (median(early.clone()), median(late)) {
            rows.push(ThroughputRow {
                group,
                planner,
                selector,
                runs: early.len(),
                early: e,
                late: l,
            });
        }
    }
    rows
}

/// [`throughput_rows`] as a Markdown table.
pub fn throughput_table(rows: &[ThroughputRow]) -> String {
    let mut md = String::from(
        "| group | planner | selector | runs | iterations/s, first 0.5 s | iterations/s, 2–8 s | late / early |\n|---|---|---|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.0} | {:.0} | {:.2} |",
            r.group,
            display_planner(&r.planner),
            selector_label(&r.selector),
            r.runs,
            r.early,
            r.late,
            r.ratio()
        );
    }
    md
}

/// The best cost of a run at time `t` (`+∞` before its first solution).
fn best_cost_at(r: &RunRecord, t: f64) -> f64 {
    r.improvements
        .iter()
        .take_while(|i| i.time_s <= t)
        .map(|i| i.cost)
        .fold(f64::INFINITY, f64::min)
}

/// The median best cost over time of the anytime planners of one group,
/// one curve per planner × selector (solid: L4KDE, dashed: the others).
/// A curve starts where more than half of its runs have solved.
pub struct CostFigure<'a> {
    /// Title.
    pub title: String,
    /// The group's runs of AO-RRT and Anytime-RRT.
    pub runs: Vec<&'a RunRecord>,
}

/// The planners whose cost improves over a run.
pub const ANYTIME: [&str; 2] = ["ao-rrt", "anytime-rrt"];

/// One line of a [`CostFigure`]: a planner × selector and its
/// `(time, median best cost)` points.
struct CostCurve {
    planner: String,
    selector: String,
    points: Vec<(f64, f64)>,
}

impl CostFigure<'_> {
    /// The curves, one per planner × selector.
    fn curves(&self, times: &[f64]) -> Vec<CostCurve> {
        let mut configs: BTreeMap<(String, String), Vec<&RunRecord>> = BTreeMap::new();
        for r in &self.runs {
            configs
                .entry((r.planner.clone(), r.selector.clone()))
                .or_default()
                .push(r);
        }
        configs
            .into_iter()
            .map(|((p, s), runs)| {
                let pts = times
                    .iter()
                    .filter_map(|&t| {
                        let m = median(runs.iter().map(|r| best_cost_at(r, t)).collect())?;
                        m.is_finite().then_some((t, m))
                    })
                    .collect();
                CostCurve {
                    planner: p,
                    selector: s,
                    points: pts,
                }
            })
            .collect()
    }
}

impl Chart for CostFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let t_max = self
            .runs
            .iter()
            .map(|r| r.time_limit_s.min(r.wall_s.max(1e-3)))
            .fold(1e-3, f64::max);
        let times: Vec<f64> = (1..=300).map(|i| t_max * i as f64 / 300.0).collect();
        let curves = self.curves(&times);
        let (lo, hi) = curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1))
            .fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
        let (lo, hi) = if lo.is_finite() {
            (0.95 * lo, 1.05 * hi.max(lo + 1e-9))
        } else {
            (0.0, 1.0)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("median best cost (s)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for CostCurve {
            planner,
            selector,
            points: pts,
        } in curves
        {
            if pts.is_empty() {
                continue;
            }
            let rank = PLANNER_ORDER
                .iter()
                .position(|p| *p == planner)
                .unwrap_or(0)
                + if selector == "exact" { 3 } else { 0 };
            let color = PALETTE[rank % PALETTE.len()];
            let label = format!(
                "{} {}",
                display_planner(&planner),
                selector_label(&selector)
            );
            let style = ShapeStyle::from(&color).stroke_width(2);
            if selector == "learned" {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                    .map_err(err)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], style));
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// The groups that have runs of an anytime planner past their first
/// solution (any run with two improvements or more), with those runs.
pub fn cost_figure_groups(records: &[RunRecord]) -> BTreeMap<String, Vec<&RunRecord>> {
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.is_run() && ANYTIME.contains(&r.planner.as_str()))
    {
        groups.entry(r.group()).or_default().push(r);
    }
    groups.retain(|_, rs| rs.iter().any(|r| r.improvements.len() > 1));
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Checkpoint;
    use crate::results::Improvement;

    fn run(selector: &str, seed: u64, t: f64, iterations: u64, wall: f64) -> RunRecord {
        RunRecord {
            scene: "s".into(),
            system: "dubins".into(),
            planner: "rrt".into(),
            selector: selector.into(),
            seed,
            time_limit_s: 10.0,
            solved: true,
            time_to_solution_s: Some(t),
            first_solution_iteration: Some(iterations),
            iterations,
            wall_s: wall,
            scored_per_query: Some(3.0),
            ..RunRecord::default()
        }
    }

    #[test]
    fn ratios_pair_each_selector_with_the_standard_one() {
        let mut rs = vec![
            run("euclidean", 1, 1.0, 1000, 1.0),
            run("euclidean", 2, 3.0, 3000, 3.0),
            run("learned", 1, 0.5, 100, 0.5),
            run("learned", 2, 1.5, 300, 1.5),
        ];
        // An unsolved run counts at the limit.
        rs.push(RunRecord {
            solved: false,
            time_to_solution_s: None,
            ..run("learned", 3, 0.0, 5000, 10.0)
        });
        let rows = ratio_rows(&rs);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!((r.runs, r.solved), ((2, 3), (2, 2)));
        assert_eq!(r.time_s, (2.0, 1.5));
        assert_eq!(r.iterations, (2000.0, 300.0));
        assert!((r.time_ratio() - 4.0 / 3.0).abs() < 1e-12);
        // µs per iteration: 1000 both for the standard, 5000 for learned.
        assert_eq!(r.us_per_iteration, (1000.0, 5000.0));
        assert!(ratio_table(&rows).contains("| L4KDE |"));
    }

    #[test]
    fn throughput_uses_the_checkpoints() {
        let cp = |t: f64, i: u64| Checkpoint {
            time_s: t,
            iterations: i,
            nodes: 0,
        };
        let mut r = run("euclidean", 1, 0.1, 10, 9.0);
        r.progress = vec![
            cp(0.25, 100),
            cp(0.5, 200),
            cp(1.0, 300),
            cp(2.0, 400),
            cp(4.0, 500),
            cp(8.0, 700),
        ];
        let rows = throughput_rows(&[r.clone()]);
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].early, 400.0);
        assert_eq!(rows[0].late, 50.0);
        // A run that stopped before 8 s has no row.
        r.progress.pop();
        assert!(throughput_rows(&[r]).is_empty());
    }

    #[test]
    fn best_cost_over_time_and_figure_groups() {
        let mut r = run("learned", 1, 1.0, 10, 9.0);
        r.planner = "ao-rrt".into();
        r.improvements = vec![
            Improvement {
                time_s: 1.0,
                iterations: 10,
                cost: 5.0,
            },
            Improvement {
                time_s: 3.0,
                iterations: 30,
                cost: 4.0,
            },
        ];
        assert_eq!(best_cost_at(&r, 0.5), f64::INFINITY);
        assert_eq!(best_cost_at(&r, 2.0), 5.0);
        assert_eq!(best_cost_at(&r, 3.0), 4.0);
        let rs = [r];
        let g = cost_figure_groups(&rs);
        assert_eq!(g.len(), 1);
        let fig = CostFigure {
            title: "t".into(),
            runs: g.values().next().unwrap().clone(),
        };
        let c = fig.curves(&[0.5, 2.0, 4.0]);
        assert_eq!(c[0].points, vec![(2.0, 5.0), (4.0, 4.0)]);
    }
}
