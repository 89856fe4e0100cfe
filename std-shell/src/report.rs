//! The result of one planning run, as `l4kde plan --json` writes it and as
//! other commands (benchmarks) collect it.
//!
//! [`PlanResult`] is a plain serde struct: it round-trips through JSON, so
//! a test or a plotting script reads back exactly what the planner did.
//! Its [`path`](PlanResult::path) is self-contained: `path[0]` is the start
//! (no control, duration 0) and every later entry is the state reached by
//! holding `control` for `duration` seconds from the previous entry's
//! state, integrated with the system's `step` at
//! [`propagation.step`](PlanResult::propagation), so anyone can replay it.

use l4kde_core::problem::Propagation;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::fmt::Write as _;

/// One waypoint of a solution path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathEntry {
    /// The state reached.
    pub state: Vec<f32>,
    /// The control held from the previous entry (`None` at the start).
    pub control: Option<Vec<f32>>,
    /// How long the control was held, in s (0 at the start).
    pub duration: f32,
}

/// A better solution found during the run (one for RRT, several for
/// anytime planners).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Improvement {
    /// Wall-clock seconds since the run started.
    pub time_s: f64,
    /// Iteration at which it was found (`iterations` in JSON).
    #[serde(rename = "iterations", alias = "iteration")]
    pub iteration: u64,
    /// Its cost (duration, s).
    pub cost: f32,
}

/// How far a run had got at one instant: the planner's iterations and tree
/// size at the first check of the clock after `time_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Wall-clock seconds since the run started.
    pub time_s: f64,
    /// Iterations so far.
    pub iterations: u64,
    /// Live tree nodes.
    pub nodes: usize,
}

/// What the node selector did over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SelectionReport {
    /// Selection queries answered.
    pub queries: u64,
    /// Candidate nodes scored (a network evaluation each with the learned
    /// selector, an exact Dubins length with the exact one).
    pub scored: u64,
    /// `scored / queries`.
    pub scored_per_query: f64,
    /// With `--shadow-candidates`: how an approximate copy of the selector
    /// compared on the run's queries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agreement: Option<AgreementReport>,
    /// The learned selector's excess weight
    /// (`LearnedScorer::set_excess_weight`); absent for the other selectors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excess_weight: Option<f32>,
    /// The learned selector's network: its weights file's checksum
    /// (FNV-1a 64, 16 hex digits, [`crate::run::network_id`]); absent for
    /// the other selectors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<String>,
}

/// How an approximate copy of the selector compared with the run's own on
/// every query of the run (`l4kde_core::select::shadow`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgreementReport {
    /// The copy's mode (`bounds:K`, `nearest:K`, see `run::parse_approximation`).
    pub mode: String,
    /// Queries compared.
    pub queries: u64,
    /// Queries on which it picked the exact selector's node.
    pub same_node: u64,
    /// `same_node / queries`.
    pub agreement: f64,
    /// Mean over queries of its pick's value over the exact pick's, as the
    /// judge prices them (1 where they agree); `None` when no query was
    /// priced (SST's best-in-ball queries are not: their value is not one
    /// number).
    pub mean_value_ratio: Option<f64>,
    /// The largest such ratio.
    pub max_value_ratio: Option<f64>,
    /// Priced queries on which its pick is worse by more than 10⁻⁴.
    pub worse: u64,
    /// The judge's name (`exact` where the system has an exact cost, else
    /// the selector's own scorer).
    pub judge: String,
}

/// The limits the run was given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Wall-clock budget in s, if any.
    pub time_limit_s: Option<f64>,
    /// Iteration budget, if any.
    pub max_iterations: Option<u64>,
    /// `true` when the run was to end at its first solution.
    #[serde(default)]
    pub first_solution: bool,
    /// Arena capacity in nodes.
    pub capacity: usize,
}

/// Everything about one planning run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanResult {
    /// The scene file, as named on the command line.
    pub scene: String,
    /// The system (`dubins`, ...).
    pub system: String,
    /// The planner (`rrt`, ...).
    pub planner: String,
    /// The node selector (`euclidean`, ...).
    pub selector: String,
    /// The seed of the run's random generator.
    pub seed: u64,
    /// Why the run ended: `solved`, `stopped` (a limit was reached) or `tree_full`.
    pub status: String,
    /// `true` when a solution was found.
    pub solved: bool,
    /// Wall-clock seconds to the first solution; `None` when unsolved.
    pub time_to_solution_s: Option<f64>,
    /// Iteration of the first solution; `None` when unsolved.
    pub first_solution_iteration: Option<u64>,
    /// Cost (duration in s) of the best solution; `None` when unsolved.
    pub cost: Option<f32>,
    /// Iterations (samples drawn).
    pub iterations: u64,
    /// Live nodes in the final tree.
    pub tree_nodes: usize,
    /// `l4kde_core::digest::tree_digest` of the final tree, 16 hex digits.
    pub digest: String,
    /// Wall-clock seconds of the whole run.
    pub elapsed_s: f64,
    /// Iterations per wall-clock second.
    pub iterations_per_s: f64,
    /// Every system parameter, resolved (defaults filled in).
    pub params: Map<String, Value>,
    /// Every planner parameter, resolved.
    pub planner_params: Map<String, Value>,
    /// The propagation settings used.
    pub propagation: Propagation,
    /// The run's limits.
    pub limits: Limits,
    /// Every improvement of the best solution, in order.
    pub improvements: Vec<Improvement>,
    /// Iterations and tree size at 0.25 s, 0.5 s, 1 s, 2 s, … of the run
    /// (the planner's throughput over time).
    #[serde(default)]
    pub progress: Vec<Checkpoint>,
    /// The node selector's work.
    #[serde(default)]
    pub selection: SelectionReport,
    /// The solution path, start first; empty when unsolved.
    pub path: Vec<PathEntry>,
}

/// Formats a digest the way reports show it.
pub fn digest_hex(digest: u64) -> String {
    format!("{digest:016x}")
}

impl PlanResult {
    /// A short human summary (several lines).
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scene {}: {} with {} ({} selector), seed {}",
            self.scene, self.system, self.planner, self.selector, self.seed
        );
        match (self.solved, self.time_to_solution_s, self.cost) {
            (true, Some(t), Some(c)) => {
                let _ = writeln!(
                    s,
                    "solved: yes, in {t:.3} s (iteration {}), cost {c:.2} s over {} controls",
                    self.first_solution_iteration.unwrap_or(0),
                    self.path.len().saturating_sub(1)
                );
            }
            _ => {
                let _ = writeln!(s, "solved: no ({})", self.status);
            }
        }
        let _ = writeln!(
            s,
            "iterations {}, tree nodes {}, {:.3} s, {:.0} iterations/s",
            self.iterations, self.tree_nodes, self.elapsed_s, self.iterations_per_s
        );
        let _ = write!(s, "digest {}", self.digest);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digests_are_sixteen_hex_digits() {
        assert_eq!(digest_hex(0xab), "00000000000000ab");
        assert_eq!(digest_hex(u64::MAX).len(), 16);
    }
}
