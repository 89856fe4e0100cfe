//! Anytime RRT (Ferguson & Stentz 2006).
//!
//! A sequence of RRT searches, each bounded by the previous solution:
//!
//! ```text
//! bound ← ∞; (a, b) ← (1, 0)
//! loop:
//!   x_rand ← goal sample (p = goal_bias) or uniform state
//!   skip x_rand if h(start, x_rand) + h(x_rand, goal) ≥ bound
//!   x_near ← argmin a·d(node, x_rand) + b·c(node)      ← L4KDE replaces d
//!            over nodes with c(node) < bound
//!   x_new  ← best of k controls toward x_rand, valid motions only
//!   skip x_new if c(x_new) + h(x_new, goal) ≥ bound   (prune on insertion)
//!   add x_new
//!   if x_new ∈ goal:                  (then c(x_new) < bound = (1 − ε)·best)
//!     best ← c(x_new); bound ← (1 − ε)·best
//!     a ← max(a − δ, a_min); b ← min(b + δ, 1)
//!     reset the tree and search again
//! ```
//!
//! `h(x, goal)` is [`System::goal_time_lower_bound`] and `h(a, b)` is
//! [`System::time_lower_bound`], both admissible, so pruning never discards
//! a node through which a solution better than the bound passes. Every node
//! in the tree satisfies `c + h < bound`, which is the paper's prune "in
//! node choice" as well: the selector's [`Query::cost_below`] filter adds a
//! cheap cost-only check on top.
//!
//! ## Keeping the best solution across resets
//!
//! The report names the best solution by its goal node, so a reset cannot
//! simply clear the arena. It keeps the root → goal path and removes
//! everything else (through the free list); the kept path nodes are marked
//! *inactive* and every query asks for active nodes only, so the new search
//! starts from the root alone, exactly as a fresh tree would. The previous
//! path is dropped at the next reset. The selector is told of every node
//! marked inactive or active again ([`NodeSelector::deactivated`],
//! [`NodeSelector::reactivated`]), so an indexed one leaves the kept path
//! out of its index and its searches read no flags.
//!
//! ## Deviation: the distance-weight floor
//!
//! Hauser's implementation clamps the distance weight to `[0, 1]`. At 0 the
//! rule `argmin b·c(node)` always returns the root, and the search
//! degenerates into expanding the start; [`AnytimeRrtParams::min_distance_weight`]
//! (default 0.1) keeps a little of the distance term. Set it to 0 for the
//! reference behaviour.
//!
//! If the arena fills up after a solution, the tree is reset and the search
//! goes on with the same bound; before any solution a full arena ends the
//! run with [`Status::TreeFull`].

use super::common::{goal_lower_bound, grow, plant, remove_where, Run};
use super::{Monitor, Planner, Report, Status};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::select::{NodeSelector, Query, Rule, TreeOf};
use crate::system::System;
use crate::tree::NodeId;

/// Anytime-RRT's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnytimeRrtParams {
    /// Probability of sampling the goal region (default 0.05, as OMPL).
    pub goal_bias: f32,
    /// `k` of the best-of-k control choice (default 10, as in Hauser &
    /// Zhou's experiments: directed extensions refine the cost much faster
    /// than single random controls).
    pub control_samples: u16,
    /// ε: a new solution must cost less than `(1 − ε)·best` (default 0.01).
    pub epsilon: f32,
    /// δ: after each solution the distance weight drops and the cost weight
    /// rises by δ (default 0.1, Hauser's value).
    pub weight_step: f32,
    /// The distance weight never drops below this (default 0.1; see the
    /// module docs).
    pub min_distance_weight: f32,
    /// Reject samples whose heuristic cost through them,
    /// `h(start, x) + h(x, goal)`, is not below the bound (default `true`,
    /// as Ferguson & Stentz).
    pub reject_samples: bool,
}

impl Default for AnytimeRrtParams {
    fn default() -> Self {
        AnytimeRrtParams {
            goal_bias: 0.05,
            control_samples: 10,
            epsilon: 0.01,
            weight_step: 0.1,
            min_distance_weight: 0.1,
            reject_samples: true,
        }
    }
}

/// Anytime RRT (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct AnytimeRrt {
    /// Parameters.
    pub params: AnytimeRrtParams,
}

impl AnytimeRrt {
    /// Anytime-RRT with the given parameters.
    pub fn new(params: AnytimeRrtParams) -> Self {
        AnytimeRrt { params }
    }
}

/// Resets the tree to the root plus the path to `goal`, which becomes
/// inactive (the root stays active); the previously kept path `old` is
/// dropped.
fn reset_keeping_path<S: System, Sel: NodeSelector<S>>(
    system: &S,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    root: NodeId,
    old: Option<NodeId>,
    goal: Option<NodeId>,
) {
    let mark =
        |tree: &mut TreeOf<'_, S>, selector: &mut Sel, from: Option<NodeId>, active: bool| {
            let mut next = from;
            while let Some(id) = next {
                let Some(n) = tree.get(id) else { break };
                next = n.parent();
                if id != root && n.is_active() != active {
                    let _ = tree.set_active(id, active);
                    if active {
                        selector.reactivated(system, tree, id);
                    } else {
                        selector.deactivated(system, tree, id);
                    }
                }
            }
        };
    if old != goal {
        mark(tree, selector, old, true);
    }
    mark(tree, selector, goal, false);
    remove_where(system, tree, selector, |id, n| id != root && n.is_active());
}

impl<S: System> Planner<S> for AnytimeRrt {
    fn name(&self) -> &'static str {
        "anytime-rrt"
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
        let root = match run.begin(problem, planted, tree.len(), monitor) {
            Ok(r) => r,
            Err(status) => return run.end(status),
        };
        let shrink = (1.0 - p.epsilon).clamp(0.0, 1.0);
        let step = p.weight_step.clamp(0.0, 1.0);
        let floor = p.min_distance_weight.clamp(0.0, 1.0);
        let (mut wd, mut wc) = (1.0f32, 0.0f32);
        let mut bound = f32::INFINITY;
        while run.next_iteration(monitor, tree.len()) {
            let target = problem.sample_target(p.goal_bias, rng);
            if p.reject_samples
                && bound.is_finite()
                && sys.time_lower_bound(problem.start(), &target)
                    + goal_lower_bound(problem, &target)
                    >= bound
            {
                continue;
            }
            let query = Query {
                target: &target,
                target_cost: 0.0,
                rule: Rule::Weighted {
                    distance: wd,
                    cost: wc,
                },
                active_only: true,
                cost_below: bound,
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
            if cost + goal_lower_bound(problem, &ext.state) >= bound {
                continue;
            }
            let id = match grow(sys, tree, selector, near, &ext) {
                Ok(id) => id,
                Err(status) => {
                    if run.report.solution.is_none() {
                        return run.end(status);
                    }
                    let kept = run.report.solution;
                    reset_keeping_path(sys, tree, selector, root, kept, kept);
                    continue;
                }
            };
            if problem.in_goal(&ext.state) && cost < bound {
                let old = run.report.solution;
                run.improve(monitor, id, cost, tree.len());
                bound = shrink * cost;
                wd = (wd - step).max(floor);
                wc = (wc + step).min(1.0);
                reset_keeping_path(sys, tree, selector, root, old, Some(id));
                selector.weigh_cost(sys, tree, wc);
            }
        }
        run.end(Status::Stopped)
    }
}
