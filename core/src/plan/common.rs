//! Machinery the planners share: run bookkeeping, growing and cutting the
//! tree while keeping the selector informed, removing whole sets of nodes
//! in the fixed arena, and problem-relative scales for default parameters.
//!
//! ## Removing nodes in a fixed arena
//!
//! The arena ([`Tree`](crate::tree::Tree)) only removes leaves. A planner
//! that drops a whole set of nodes (AO-RRT's rebuild, Anytime-RRT's reset)
//! uses `remove_where`: one pass over the slots removes every leaf of the
//! set and then walks up, removing each ancestor in the set that has just
//! become a leaf. Each node is removed at most once, so the pass is linear
//! in the number of slots plus the removals. When the set is closed under
//! descendants (every child of a member is a member, as "cost-to-come above
//! a bound" is, since durations are positive) the whole set goes; a member
//! with a surviving child stays, so a predicate that is not closed is
//! harmless. Freed slots go to the arena's free list and are reused.
//!
//! ## Cost-to-go
//!
//! [`goal_lower_bound`] is the system's
//! [`System::goal_time_lower_bound`]: an admissible estimate of the time
//! left to the goal region. Adding it to a node's cost-to-come gives a
//! lower bound on the cost of any solution through the node, which is what
//! the bounded planners prune with.

use super::{Monitor, Progress, Report, Status};
use crate::problem::{ExtensionOf, Problem};
use crate::rng::Rng;
use crate::select::{NodeSelector, TreeOf};
use crate::system::System;
use crate::tree::{Node, NodeId};

/// Bookkeeping of one planning run: iterations, the best solution, the
/// improvements reported to the monitor.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Run {
    pub report: Report,
}

impl Run {
    pub fn new() -> Self {
        Run {
            report: Report {
                status: Status::Stopped,
                iterations: 0,
                solution: None,
                cost: None,
                first_solution_iteration: None,
            },
        }
    }

    /// The best solution's cost, `∞` without one.
    #[inline]
    pub fn best(&self) -> f32 {
        self.report.cost.unwrap_or(f32::INFINITY)
    }

    /// The progress shown to the monitor.
    pub fn progress(&self, nodes: usize) -> Progress {
        Progress {
            iterations: self.report.iterations,
            nodes,
            best_cost: self.report.cost,
        }
    }

    /// Asks the monitor; on `false` counts one more iteration.
    pub fn next_iteration<M: Monitor>(&mut self, monitor: &mut M, nodes: usize) -> bool {
        if monitor.should_stop(&self.progress(nodes)) {
            return false;
        }
        self.report.iterations += 1;
        true
    }

    /// Records a strictly better solution and tells the monitor.
    pub fn improve<M: Monitor>(&mut self, monitor: &mut M, id: NodeId, cost: f32, nodes: usize) {
        self.report.solution = Some(id);
        self.report.cost = Some(cost);
        if self.report.first_solution_iteration.is_none() {
            self.report.first_solution_iteration = Some(self.report.iterations);
        }
        monitor.improved(&self.progress(nodes));
    }

    /// The opening every planner shares: `planted` is the root (or the
    /// status that ends the run because the tree could not take it), and a
    /// start already inside the goal is a solution of cost 0 at once.
    /// `Err` carries the status to [`Run::end`] with.
    pub fn begin<S: System, M: Monitor>(
        &mut self,
        problem: &Problem<'_, S>,
        planted: Result<NodeId, Status>,
        nodes: usize,
        monitor: &mut M,
    ) -> Result<NodeId, Status> {
        let root = planted?;
        if problem.in_goal(problem.start()) {
            self.improve(monitor, root, 0.0, nodes);
            return Err(Status::Solved);
        }
        Ok(root)
    }

    /// The final report.
    pub fn end(mut self, status: Status) -> Report {
        self.report.status = status;
        self.report
    }
}

/// Clears `tree` and `selector` and adds the start as the root.
pub(crate) fn plant<S: System, Sel: NodeSelector<S>>(
    problem: &Problem<'_, S>,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
) -> Result<NodeId, Status> {
    tree.clear();
    selector.clear();
    let root = tree
        .add_root(*problem.start())
        .map_err(|_| Status::TreeFull)?;
    selector
        .inserted(problem.system(), tree, root)
        .map_err(|_| Status::TreeFull)?;
    Ok(root)
}

/// Adds `ext` as a child of `parent` and tells the selector.
pub(crate) fn grow<S: System, Sel: NodeSelector<S>>(
    system: &S,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    parent: NodeId,
    ext: &ExtensionOf<S>,
) -> Result<NodeId, Status> {
    let id = tree
        .add_child(parent, ext.state, ext.control, ext.duration)
        .map_err(|_| Status::TreeFull)?;
    if selector.inserted(system, tree, id).is_err() {
        // Keep tree and index consistent: the index never saw the node.
        let _ = tree.remove_leaf(id);
        return Err(Status::TreeFull);
    }
    Ok(id)
}

/// Removes the leaf `id` (telling the selector first); returns its parent.
/// `None` when `id` is not a live leaf.
pub(crate) fn cut_leaf<S: System, Sel: NodeSelector<S>>(
    system: &S,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    id: NodeId,
) -> Option<Option<NodeId>> {
    let n = tree.get(id)?;
    if n.children() != 0 {
        return None;
    }
    selector.removed(system, tree, id);
    tree.remove_leaf(id).ok()
}

/// Removes every node for which `doomed` holds and whose descendants are
/// all doomed too (see the module docs). The root is never removed.
/// Returns the number of nodes removed.
pub(crate) fn remove_where<S: System, Sel: NodeSelector<S>>(
    system: &S,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    doomed: impl Fn(NodeId, &Node<S::State, S::Control>) -> bool,
) -> usize {
    let mut removed = 0;
    for index in 0..tree.slot_bound() {
        let mut id = NodeId(index as u32);
        while let Some(n) = tree.get(id) {
            if n.children() != 0 || n.parent().is_none() || !doomed(id, n) {
                break;
            }
            match cut_leaf(system, tree, selector, id) {
                Some(Some(parent)) => {
                    removed += 1;
                    id = parent;
                }
                _ => break,
            }
        }
    }
    removed
}

/// The system's admissible time-to-goal estimate from `x`.
#[inline]
pub fn goal_lower_bound<S: System>(problem: &Problem<'_, S>, x: &S::State) -> f32 {
    let h = problem.system().goal_time_lower_bound(problem.goal(), x);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        0.0
    }
}

/// Number of motions [`typical_step`] samples.
const STEP_SAMPLES: usize = 63;

/// The median baseline-metric distance that one random control and
/// duration moves the system from its start, ignoring obstacles: the
/// "reachable step length" that SST's radii are chosen relative to.
///
/// It is estimated from a fixed number of motions drawn with a fixed seed,
/// so it is deterministic and does not consume the caller's generator.
/// Returns 0 when no motion leaves the start.
pub fn typical_step<S: System>(problem: &Problem<'_, S>) -> f32 {
    let sys = problem.system();
    typical_step_by(problem, |a, b| sys.distance(a, b))
}

/// [`typical_step`] under another measure of `start → end of the motion`
/// (a selector's score, for example), on the same motions.
pub fn typical_step_by<S: System>(
    problem: &Problem<'_, S>,
    mut measure: impl FnMut(&S::State, &S::State) -> f32,
) -> f32 {
    let sys = problem.system();
    let dt = problem.propagation().step;
    let mut rng = Rng::seed(0x5157_5445_5053);
    let mut d = [0.0f32; STEP_SAMPLES];
    for slot in d.iter_mut() {
        let u = sys.sample_control(&mut rng);
        let steps = problem.sample_steps(&mut rng);
        let mut x = *problem.start();
        for _ in 0..steps {
            x = sys.step(&x, &u, dt);
            sys.normalize(&mut x);
        }
        *slot = measure(problem.start(), &x);
    }
    finite_median(d)
}

/// The median baseline-metric distance between two states drawn
/// uniformly from the state space ([`System::sample_state`]): the size of
/// the space as the planners' metric sees it, which SST's radii must stay
/// small against.
///
/// Estimated from a fixed number of pairs drawn with a fixed seed, so it
/// is deterministic and does not consume the caller's generator. Returns
/// 0 when no distance is finite.
pub fn typical_separation<S: System>(problem: &Problem<'_, S>) -> f32 {
    let sys = problem.system();
    typical_separation_by(problem, |a, b| sys.distance(a, b))
}

/// [`typical_separation`] under another measure of `a → b`, on the same pairs.
pub fn typical_separation_by<S: System>(
    problem: &Problem<'_, S>,
    mut measure: impl FnMut(&S::State, &S::State) -> f32,
) -> f32 {
    let sys = problem.system();
    let mut rng = Rng::seed(0x5345_5041);
    let mut d = [0.0f32; STEP_SAMPLES];
    for slot in d.iter_mut() {
        let a = sys.sample_state(problem.world(), &mut rng);
        let b = sys.sample_state(problem.world(), &mut rng);
        *slot = measure(&a, &b);
    }
    finite_median(d)
}

/// The median of the samples, a non-finite one counting as 0.
fn finite_median(mut d: [f32; STEP_SAMPLES]) -> f32 {
    for v in d.iter_mut() {
        if !v.is_finite() {
            *v = 0.0;
        }
    }
    d.sort_unstable_by(f32::total_cmp);
    d[STEP_SAMPLES / 2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::select::euclidean::EuclideanScan;
    use crate::system::dubins::DubinsCar;
    use crate::tree::Tree;
    extern crate std;
    use std::vec;

    type N = Node<[f32; 3], [f32; 2]>;

    #[test]
    fn remove_where_drops_closed_sets_and_spares_the_rest() {
        let car = DubinsCar::default();
        let mut slots = vec![N::EMPTY; 16];
        let mut t = Tree::new(&mut slots);
        let mut sel = EuclideanScan::default();
        let r = t.add_root([0.0; 3]).unwrap();
        let a = t.add_child(r, [1.0; 3], [1.0, 0.0], 1.0).unwrap();
        let b = t.add_child(a, [2.0; 3], [1.0, 0.0], 1.0).unwrap();
        let c = t.add_child(r, [3.0; 3], [1.0, 0.0], 5.0).unwrap();
        // Free slot `b` so that its reuse puts a child below its parent's index.
        t.remove_leaf(b).unwrap();
        let d = t.add_child(c, [4.0; 3], [1.0, 0.0], 1.0).unwrap();
        assert_eq!(d, b, "slot reused");
        assert!(d.0 < c.0, "a child at a lower slot than its parent");
        let e = t.add_child(a, [5.0; 3], [1.0, 0.0], 9.0).unwrap();
        // Cost above 4: c (5), d (6), e (10); the set is closed under descendants.
        let gone = remove_where(&car, &mut t, &mut sel, |_, n| n.cost > 4.0);
        assert_eq!(gone, 3);
        assert!(t.get(c).is_none() && t.get(d).is_none() && t.get(e).is_none());
        assert_eq!(t.len(), 2);
        assert_eq!(t.get(a).unwrap().children(), 0);
        // A member with a surviving child stays; the root is never removed.
        let f = t.add_child(a, [6.0; 3], [1.0, 0.0], 1.0).unwrap();
        let gone = remove_where(&car, &mut t, &mut sel, |id, _| id != f);
        assert_eq!(gone, 0);
        assert_eq!(t.len(), 3);
    }

    #[test]
    fn run_reports_improvements_once_each() {
        struct Count(u32);
        impl Monitor for Count {
            fn should_stop(&mut self, _: &Progress) -> bool {
                false
            }
            fn improved(&mut self, _: &Progress) {
                self.0 += 1;
            }
        }
        let mut run = Run::new();
        let mut m = Count(0);
        assert!(run.next_iteration(&mut m, 1));
        run.improve(&mut m, NodeId(3), 5.0, 4);
        assert!(run.next_iteration(&mut m, 1));
        run.improve(&mut m, NodeId(4), 4.0, 4);
        let r = run.end(Status::Stopped);
        assert_eq!(m.0, 2);
        assert_eq!((r.cost, r.solution), (Some(4.0), Some(NodeId(4))));
        assert_eq!(r.first_solution_iteration, Some(1));
        assert_eq!(r.iterations, 2);
    }
}
