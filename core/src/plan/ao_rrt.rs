//! AO-RRT (Hauser & Zhou 2016): RRT in the state-cost space.
//!
//! Planning for *feasibility* in the space of pairs `(x, c)` — a state and
//! the cost spent to reach it — is asymptotically optimal: a tree that
//! keeps covering the part of that space below the best cost keeps finding
//! cheaper ways to the goal.
//!
//! ```text
//! c_max ← ∞; w ← 0
//! loop:
//!   x_rand ← goal sample (p = goal_bias) or uniform state
//!   c_rand ← U[0, c_max)                (0 while c_max = ∞)
//!   x_near ← argmin d(node, x_rand) + w·max(c(node) − c_rand, 0)
//!            over nodes with c(node) < c_max          ← L4KDE replaces d
//!   x_new  ← best of k controls toward x_rand, valid motions only
//!   keep x_new only if c(x_new) + h(x_new, goal) < c_max
//!   if x_new ∈ goal and c(x_new) < best:
//!     best ← c(x_new); c_max ← best; w ← cost weight
//!     if more than 20 % of the nodes can no longer lead to a solution
//!     below best: remove them (the tree keeps growing, no restart)
//! ```
//!
//! `h` is [`System::goal_time_lower_bound`]; unlike the Python reference,
//! whose pruning heuristics are never installed (a string comparison that
//! is always false), the cost-to-come + cost-to-go prune is applied on
//! insertion and in the rebuild. With the default `h = 0` both reduce to
//! the paper's "end cost ≤ c_max" and "cost > best".
//!
//! ## The cost weight
//!
//! Before the first solution `w = 0` (plain RRT on the state). Afterwards
//! `w` is [`AoRrtParams::cost_weight`] (default 1). With
//! [`AoRrtParams::adaptive_cost_weight`] it is instead
//! `w = d(start, goal) / best`, where `d(start, goal)` is the baseline
//! distance from the start to the goal region's sampled centre: the ratio
//! converts cost units into metric units so that a cost excess of the whole
//! best solution weighs like the start–goal distance. (This page's source
//! notes describe the option as `best / d`; the dimensionally consistent
//! form is used here.)
//!
//! ## Rebuilding in the fixed arena
//!
//! The rebuild is `common::remove_where` with the predicate
//! `c + h > best`: nodes go through the free list, the selector is told of
//! each removal, and the best solution's path is never touched (its nodes
//! have `c + h ≤ best`). A full arena also triggers the rebuild; only if it
//! frees nothing does the run end with [`Status::TreeFull`].

use super::common::{goal_lower_bound, grow, plant, remove_where, Run};
use super::{Monitor, Planner, Report, Status};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::select::{NodeSelector, Query, Rule, TreeOf};
use crate::system::System;
use crate::tree::NodeId;

/// AO-RRT's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AoRrtParams {
    /// Probability of sampling the goal region (default 0.05, as OMPL).
    pub goal_bias: f32,
    /// `k` of the best-of-k control choice (default 10, as in Hauser &
    /// Zhou's experiments: directed extensions refine the cost much faster
    /// than single random controls).
    pub control_samples: u16,
    /// Weight `w` of the cost excess after the first solution (default 1).
    pub cost_weight: f32,
    /// Use `w = d(start, goal) / best` instead of `cost_weight` (default `false`).
    pub adaptive_cost_weight: bool,
    /// Rebuild when more than this fraction of the nodes is useless
    /// (default 0.2, as Hauser & Zhou).
    pub rebuild_fraction: f32,
}

impl Default for AoRrtParams {
    fn default() -> Self {
        AoRrtParams {
            goal_bias: 0.05,
            control_samples: 10,
            cost_weight: 1.0,
            adaptive_cost_weight: false,
            rebuild_fraction: 0.2,
        }
    }
}

/// AO-RRT (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct AoRrt {
    /// Parameters.
    pub params: AoRrtParams,
}

impl AoRrt {
    /// AO-RRT with the given parameters.
    pub fn new(params: AoRrtParams) -> Self {
        AoRrt { params }
    }
}

/// Nodes of `tree` that cannot lead to a solution cheaper than `best`.
pub(crate) fn count_hopeless<S: System>(
    problem: &Problem<'_, S>,
    tree: &TreeOf<'_, S>,
    best: f32,
    keep: NodeId,
) -> usize {
    tree.iter()
        .filter(|(id, n)| *id != keep && n.cost + goal_lower_bound(problem, &n.state) > best)
        .count()
}

/// Removes the nodes that cannot lead to a solution cheaper than `best`.
pub(crate) fn rebuild<S: System, Sel: NodeSelector<S>>(
    problem: &Problem<'_, S>,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    best: f32,
    keep: NodeId,
) -> usize {
    remove_where(problem.system(), tree, selector, |id, n| {
        id != keep && n.cost + goal_lower_bound(problem, &n.state) > best
    })
}

impl<S: System> Planner<S> for AoRrt {
    fn name(&self) -> &'static str {
        "ao-rrt"
    }

    fn solve<Sel: NodeSelector<S>, M: Monitor>(
        &mut self,
        problem: &Problem<'_, S>,
        tree: &mut TreeOf<'_, S>,
        selector: &mut Sel,
        rng: &mut Rng,
        monitor: &mut M,
    ) -> Report {
        let p = self.params;
        let sys = problem.system();
        let mut run = Run::new();
        let planted = plant(problem, tree, selector);
        if let Err(status) = run.begin(problem, planted, tree.len(), monitor) {
            return run.end(status);
        }
        let mut c_max = f32::INFINITY;
        let mut w = 0.0f32;
        // For the adaptive weight: the baseline distance start → goal centre.
        let goal_dist = {
            let mut g = Rng::seed(0x0a0_4447);
            let x = sys.sample_goal(problem.goal(), problem.world(), &mut g);
            sys.distance(problem.start(), &x)
        };
        while run.next_iteration(monitor, tree.len()) {
            let target = problem.sample_target(p.goal_bias, rng);
            let target_cost = if c_max.is_finite() {
                rng.range(0.0, c_max)
            } else {
                0.0
            };
            let query = Query {
                target: &target,
                target_cost,
                rule: Rule::StateCost { cost_weight: w },
                active_only: false,
                cost_below: c_max,
            };
            let Some(near) = selector.select(sys, tree, &query) else {
                continue;
            };
            let Some(from) = tree.get(near).map(|n| (n.state, n.cost)) else {
                continue;
            };
            let Some(ext) = problem.extend_toward(&from.0, &target, p.control_samples, rng) else {
                continue;
            };
            let cost = from.1 + ext.duration;
            if cost + goal_lower_bound(problem, &ext.state) >= c_max {
                continue;
            }
            let id = match grow(sys, tree, selector, near, &ext) {
                Ok(id) => id,
                Err(status) => {
                    let freed = match run.report.solution {
                        Some(keep) => rebuild(problem, tree, selector, c_max, keep),
                        None => 0,
                    };
                    if freed == 0 {
                        return run.end(status);
                    }
                    continue;
                }
            };
            if problem.in_goal(&ext.state) && cost < run.best() {
                run.improve(monitor, id, cost, tree.len());
                c_max = cost;
                w = if p.adaptive_cost_weight && cost > 0.0 {
                    goal_dist / cost
                } else {
                    p.cost_weight
                };
                selector.weigh_cost(sys, tree, w);
                let hopeless = count_hopeless(problem, tree, cost, id);
                if hopeless as f32 > p.rebuild_fraction * tree.len() as f32 {
                    rebuild(problem, tree, selector, cost, id);
                }
            }
        }
        run.end(Status::Stopped)
    }
}
