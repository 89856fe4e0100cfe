//! Kinodynamic RRT (LaValle & Kuffner 2001).
//!
//! ```text
//! loop:
//!   x_rand ← goal sample (p = goal_bias) or uniform state
//!   x_near ← selector(tree, x_rand)                 ← L4KDE plugs in here
//!   (u, T) ← best of k random controls toward x_rand
//!   x_new  ← propagate(x_near, u, T), rejected if any step is invalid
//!   add x_new; stop if x_new is in the goal
//! ```

use super::{Monitor, Planner, Progress, Report, Status};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::select::{NodeSelector, Query, TreeOf};
use crate::system::System;

/// RRT's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RrtParams {
    /// Probability of sampling the goal region (default 0.05, as OMPL).
    pub goal_bias: f32,
    /// `k` of the best-of-k control choice (default 1: one random control).
    pub control_samples: u16,
}

impl Default for RrtParams {
    fn default() -> Self {
        RrtParams {
            goal_bias: 0.05,
            control_samples: 1,
        }
    }
}

/// Kinodynamic RRT.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rrt {
    /// Parameters.
    pub params: RrtParams,
}

impl Rrt {
    /// RRT with the given parameters.
    pub fn new(params: RrtParams) -> Self {
        Rrt { params }
    }
}

impl<S: System> Planner<S> for Rrt {
    fn name(&self) -> &'static str {
        "rrt"
    }

    fn solve<Sel: NodeSelector<S>, M: Monitor>(
        &mut self,
        problem: &Problem<'_, S>,
        tree: &mut TreeOf<'_, S>,
        selector: &mut Sel,
        rng: &mut Rng,
        monitor: &mut M,
    ) -> Report {
        let sys = problem.system();
        let mut report = Report {
            status: Status::TreeFull,
            iterations: 0,
            solution: None,
            cost: None,
            first_solution_iteration: None,
        };
        tree.clear();
        selector.clear();
        let Ok(root) = tree.add_root(*problem.start()) else {
            return report;
        };
        if selector.inserted(sys, tree, root).is_err() {
            return report;
        }
        if problem.in_goal(problem.start()) {
            report.status = Status::Solved;
            report.solution = Some(root);
            report.cost = Some(0.0);
            report.first_solution_iteration = Some(0);
            // Reported like every other solution (as the other planners'
            // shared opening does): a monitor that records improvements
            // must not see a solved run without one.
            monitor.improved(&Progress {
                iterations: 0,
                nodes: tree.len(),
                best_cost: Some(0.0),
            });
            return report;
        }
        loop {
            let progress = Progress {
                iterations: report.iterations,
                nodes: tree.len(),
                best_cost: None,
            };
            if monitor.should_stop(&progress) {
                report.status = Status::Stopped;
                return report;
            }
            report.iterations += 1;
            let target = problem.sample_target(self.params.goal_bias, rng);
            let Some(near) = selector.select(sys, tree, &Query::nearest(&target)) else {
                continue;
            };
            let Some(from) = tree.get(near).map(|n| n.state) else {
                continue;
            };
            let Some(ext) = problem.extend_toward(&from, &target, self.params.control_samples, rng)
            else {
                continue;
            };
            let Ok(id) = tree.add_child(near, ext.state, ext.control, ext.duration) else {
                report.status = Status::TreeFull;
                return report;
            };
            if selector.inserted(sys, tree, id).is_err() {
                report.status = Status::TreeFull;
                return report;
            }
            if problem.in_goal(&ext.state) {
                let cost = tree.get(id).map(|n| n.cost);
                report.status = Status::Solved;
                report.solution = Some(id);
                report.cost = cost;
                report.first_solution_iteration = Some(report.iterations);
                monitor.improved(&Progress {
                    iterations: report.iterations,
                    nodes: tree.len(),
                    best_cost: cost,
                });
                return report;
            }
        }
    }
}
