//! SST and SST\* (Li, Littlefield & Bekris 2016): a sparse tree of locally
//! best nodes.
//!
//! ```text
//! loop:
//!   x_rand ← goal sample (p = goal_bias) or uniform state
//!   x_sel  ← among active nodes with d(node, x_rand) ≤ δ_BN the cheapest,
//!            else the nearest active node           ← L4KDE replaces d
//!   x_new  ← one random control for a random duration from x_sel
//!   s      ← the witness nearest to x_new
//!   if d(s, x_new) > δ_s: x_new becomes a new witness s (no representative)
//!   if s has a representative r with c(r) ≤ c(x_new): drop x_new
//!   add x_new, make it s's representative;
//!   r becomes inactive; walking up from r, delete every inactive leaf
//! ```
//!
//! Every node the tree keeps is therefore active (a witness's
//! representative) or has children, and the number of nodes is bounded by
//! the number of witnesses times the depth of the branches they support:
//! the tree stays sparse however long it runs. Deleted nodes go back to the
//! arena's free list. The one exception to "active or has children" is the
//! goal node of the best solution, which is never deleted while it is the
//! best (the report names it); when a better solution replaces it, it is
//! pruned like any other dominated leaf.
//!
//! Selection asks for active nodes only, and the selector is told of each
//! node marked inactive ([`NodeSelector::deactivated`]): an indexed one
//! leaves it out of its index, so its searches neither visit inactive
//! nodes nor read the flags of the rest.
//!
//! Both bugs of the reference implementations are avoided: pruning runs
//! (OMPL's loop has been dead since 2018 because its `inactive_` flag is
//! tested before anything sets it), and a sample is compared against the
//! representative of *its* witness and kept only if strictly cheaper
//! (Hauser's `doPruning` inverts the `None` test).
//!
//! After a first solution, nodes whose cost-to-come plus
//! [`System::goal_time_lower_bound`] is not below the best cost are neither
//! selected nor added (branch and bound).
//!
//! ## Radii
//!
//! `δ_BN` is measured by the selector (in its score units: metric distance
//! for the baseline, predicted cost for L4KDE); `δ_s` by the system's
//! baseline metric, which also answers the nearest-witness query. A `δ_s`
//! larger than one propagation can move makes SST stall — every child lands
//! in its parent's witness ball and is dominated — so
//! [`SstParams::for_problem`] picks both radii relative to
//! [`typical_step`], the median distance of one random motion, capped by
//! a quarter of [`typical_separation`], the median distance between two
//! random states: a selection ball that covers much of the space keeps
//! choosing the root (the cheapest node in almost every ball).
//!
//! ## SST\*
//!
//! [`SstStar`] runs SST in batches and keeps the tree and the witnesses:
//! after batch `j` both radii shrink by ξ and batch `j + 1` has
//! `(1 + ln j)·ξ^(−(d+1)·j)·N₀` iterations (`d` = state dimension;
//! ξ = 0.8, N₀ = 300 as Hauser). Smaller radii admit more witnesses, so the
//! tree densifies and the best cost converges to the optimum.
//!
//! ## Witness storage
//!
//! Witnesses live in a caller-provided slice of [`Witness`] slots, like the
//! tree's nodes; when it is full the run ends with [`Status::TreeFull`].
//! Every iteration asks for the witness nearest to the new state.
//! [`Sst::new`] answers by a linear scan — fine for a few hundred
//! witnesses, and it needs no further memory. [`Sst::indexed`] adds a
//! kd-tree over the witnesses ([`crate::index`], in storage the caller
//! provides: per witness one [`Link`](crate::index::Link) and a share of
//! the node pool and search queue, about 30 bytes with the default bucket
//! [`WITNESS_BUCKET`]), so the query costs `O(log n)`; both give identical
//! runs, because the index returns exactly the scan's witness.
//!
//! The δ_BN neighbourhood is the selector's business: with an
//! [`IndexedSelector`](crate::select::indexed::IndexedSelector) the
//! best-in-ball query is a bounded search over the tree's index too, again
//! with the scan's answer.
//!
//! ```
//! use l4kde_core::index::{IndexArrays, IndexStorage, Metric};
//! use l4kde_core::plan::sst::{Sst, SstParams, Witness, WITNESS_BUCKET};
//! use l4kde_core::system::dubins::DubinsCar;
//! const W: usize = 256;
//! const NODES: usize = IndexStorage::<[f32; 3]>::nodes_for(W, WITNESS_BUCKET);
//! let mut slots = [Witness::EMPTY; W];
//! let mut arrays = IndexArrays::<[f32; 3], W, NODES, { NODES + 32 }>::new();
//! let car = DubinsCar::default();
//! let sst = Sst::indexed(SstParams::default(), &mut slots, arrays.storage(), Metric::of(&car)).unwrap();
//! assert!(sst.witnesses().is_indexed());
//! ```

use super::common::{
    cut_leaf, goal_lower_bound, grow, plant, typical_separation, typical_separation_by,
    typical_step, typical_step_by, Run,
};
use super::{Monitor, Planner, Report, Status};
use crate::index::{IndexError, IndexStorage, KdIndex, Metric, PointSource};
use crate::problem::Problem;
use crate::rng::Rng;
use crate::select::{NodeSelector, Query, Rule, TreeOf};
use crate::system::{System, Vector};
use crate::tree::NodeId;

const NONE: u32 = u32::MAX;

/// Bucket size of the witness index of [`Sst::indexed`] and
/// [`SstStar::indexed`]: size its node pool with
/// `IndexStorage::nodes_for(witnesses, WITNESS_BUCKET)`.
pub const WITNESS_BUCKET: usize = 8;

/// One witness slot: a state and the node that represents it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Witness<X> {
    /// The witness's state.
    pub state: X,
    rep: u32,
}

impl<X: Vector> Witness<X> {
    /// An unused slot, to initialise storage with.
    pub const EMPTY: Self = Witness {
        state: X::ZERO,
        rep: NONE,
    };

    /// The representative node, if any.
    pub fn representative(&self) -> Option<NodeId> {
        (self.rep != NONE).then_some(NodeId(self.rep))
    }
}

/// The witnesses of an SST run over caller-provided storage, with the
/// nearest-witness query.
///
/// [`WitnessSet::new`] answers it by a linear scan;
/// [`WitnessSet::indexed`] keeps a [`KdIndex`] over the witnesses (in
/// caller-provided [`IndexStorage`], fixed capacity, no allocation) and
/// answers by a best-first search, which gives *the same* witness and
/// distance: both use the system's baseline metric and break ties toward
/// the lower index. Should the index refuse a witness or disagree with the
/// system's metric (a system with its own [`System::distance`] or other
/// weights than the index was built with), the set falls back to the scan
/// for good, so answers never change, only their speed.
#[derive(Debug)]
pub struct WitnessSet<'w, X> {
    slots: &'w mut [Witness<X>],
    len: usize,
    index: Option<KdIndex<'w, X>>,
}

/// The witnesses' states as the index's point source.
struct States<'a, X>(&'a [Witness<X>]);

impl<X: Copy> PointSource<X> for States<'_, X> {
    #[inline]
    fn point(&self, id: u32) -> Option<X> {
        self.0.get(id as usize).map(|w| w.state)
    }
}

impl<'w, X: Vector> WitnessSet<'w, X> {
    /// An empty set over `slots`, queried by linear scan.
    pub fn new(slots: &'w mut [Witness<X>]) -> Self {
        WitnessSet {
            slots,
            len: 0,
            index: None,
        }
    }

    /// An empty set over `slots`, queried through a kd-tree over `storage`
    /// under `metric` (normally [`Metric::of`] the planned system) with
    /// buckets of `bucket` witnesses. `storage.links` should cover
    /// `slots.len()`; [`IndexStorage::nodes_for`] sizes the node pool.
    pub fn indexed(
        slots: &'w mut [Witness<X>],
        storage: IndexStorage<'w, X>,
        metric: Metric<X>,
        bucket: usize,
    ) -> Result<Self, IndexError> {
        Ok(WitnessSet {
            slots,
            len: 0,
            index: Some(KdIndex::new(storage, metric, bucket)?),
        })
    }

    /// `true` while the nearest-witness query goes through the index.
    pub fn is_indexed(&self) -> bool {
        self.index.is_some()
    }

    /// Forgets every witness.
    pub fn clear(&mut self) {
        self.len = 0;
        if let Some(index) = &mut self.index {
            index.clear();
        }
    }

    /// Number of witnesses.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` without witnesses.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Maximum number of witnesses.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// The witnesses.
    pub fn as_slice(&self) -> &[Witness<X>] {
        self.slots.get(..self.len).unwrap_or(&[])
    }

    /// Adds a witness without representative; `None` when full.
    pub fn push(&mut self, state: X) -> Option<usize> {
        let slot = self.slots.get_mut(self.len)?;
        *slot = Witness { state, rep: NONE };
        self.len += 1;
        let i = self.len - 1;
        if let Some(index) = &mut self.index {
            let src = States(self.slots.get(..self.len).unwrap_or(&[]));
            if index.insert(&src, i as u32).is_err() {
                self.index = None;
            }
        }
        Some(i)
    }

    /// The witness nearest to `x` in the system's baseline metric, with its
    /// distance (ties toward the lower index).
    pub fn nearest<S: System<State = X>>(&mut self, system: &S, x: &X) -> Option<(usize, f32)> {
        if let Some(index) = &mut self.index {
            if *index.metric() == Metric::of(system) && index.len() == self.len {
                let src = States(self.slots.get(..self.len).unwrap_or(&[]));
                return index.nearest(&src, x).map(|(i, d)| (i as usize, d));
            }
            self.index = None;
        }
        self.nearest_by_scan(system, x)
    }

    /// [`WitnessSet::nearest`] by linear scan (the reference the index
    /// agrees with).
    pub fn nearest_by_scan<S: System<State = X>>(&self, system: &S, x: &X) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        for (i, w) in self.as_slice().iter().enumerate() {
            let d = system.distance(&w.state, x);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best
    }

    /// The representative of witness `i`.
    pub fn representative(&self, i: usize) -> Option<NodeId> {
        self.as_slice().get(i).and_then(Witness::representative)
    }

    /// Makes `id` the representative of witness `i`.
    pub fn set_representative(&mut self, i: usize, id: NodeId) {
        if i < self.len {
            if let Some(w) = self.slots.get_mut(i) {
                w.rep = id.0;
            }
        }
    }
}

/// SST's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SstParams {
    /// Probability of sampling the goal region (default 0.05, as OMPL).
    pub goal_bias: f32,
    /// δ_BN, the best-near selection radius, in selector score units
    /// (default 0.25, Hauser's Dubins value; see [`SstParams::for_problem`]).
    pub selection_radius: f32,
    /// δ_s, the witness (pruning) radius in the baseline metric
    /// (default 0.2, Hauser's Dubins value).
    pub witness_radius: f32,
}

impl Default for SstParams {
    fn default() -> Self {
        SstParams {
            goal_bias: 0.05,
            selection_radius: 0.25,
            witness_radius: 0.2,
        }
    }
}

impl SstParams {
    /// Radii relative to the reachable step length `L` =
    /// [`typical_step`] (the *median* distance of one random motion) and
    /// to the size of the state space `D` = [`typical_separation`] (the
    /// median distance between two random states):
    /// `δ_BN = min(4·L, D/4)`, `δ_s = δ_BN / 2`.
    ///
    /// * `4·L`: for the default Dubins car (speed ≤ 1 m/s, controls held
    ///   0.1–2 s) `L ≈ 0.35`, giving 1.4 / 0.7: the witness radius stays
    ///   well below the longest step (2 m), so children can escape their
    ///   parent's witness, while the tree stays sparse. On the
    ///   obstacle-free convergence test these radii roughly halved SST\*'s
    ///   cost gap after 20 000 iterations compared with `L/2` / `L/4`.
    /// * `D/4`: a ball that covers much of the space contains the root for
    ///   most samples, and "the cheapest node in the ball" is then the root
    ///   itself, over and over. The double pendulum shows it: its angles
    ///   wrap, so the whole space is only `D ≈ 3.4` across in the metric,
    ///   while one random motion from rest moves `L ≈ 0.62`; with `4·L =
    ///   2.5` SST solved the pendulum scene in only 11–15 of 20 runs within
    ///   30 000 iterations, with `D/4 ≈ 0.86` in all 20. On the Dubins
    ///   (`D ≈ 12.3`) and trailer (`D ≈ 9.3`) scenes the cap is inactive.
    ///
    /// Falls back to the defaults when `L` is 0.
    pub fn for_problem<S: System>(problem: &Problem<'_, S>) -> Self {
        let l = typical_step(problem);
        if !(l > 0.0 && l.is_finite()) {
            return SstParams::default();
        }
        let d = typical_separation(problem);
        let mut selection = 4.0 * l;
        if d > 0.0 && d.is_finite() {
            selection = selection.min(0.25 * d);
        }
        SstParams {
            selection_radius: selection,
            witness_radius: 0.5 * selection,
            ..SstParams::default()
        }
    }

    /// [`SstParams::for_problem`] for a selector whose scores are
    /// durations ([`NodeSelector::scores_time`]): the witness radius stays
    /// in the baseline metric, where witnesses live, and the selection
    /// radius, compared with the selector's scores, is the same rule in
    /// seconds, `δ_BN = min(4·L_t, D_t/4)`, with `L_t` and `D_t` the medians
    /// of [`System::time_lower_bound`] over the same random motions and
    /// pairs ([`typical_step_by`], [`typical_separation_by`]).
    ///
    /// The bound, not the selector's own scores, because it is one
    /// physical quantity for every time-valued selector (learned or exact)
    /// and a network need not resolve short hops: the car's network scores
    /// one random motion from the start at a median 12.2 s where the exact
    /// time is 0.35 s (Ω = 0.5; `cargo run --release -p l4kde --example
    /// typical_step`). Measured (20 seeds, learned selector): on the
    /// pendulum scene δ_BN goes from 0.86 to 0.20 s and SST's median time
    /// to a first solution from 0.024 to 0.011 s (nodes scored per query
    /// 50.5 → 18); on the car and trailer scenes it changes by 2–13 %,
    /// where learned SST's ball is nearly always empty (identical runs).
    ///
    /// Falls back to [`SstParams::for_problem`] when `L_t` or `D_t` is not
    /// a positive number.
    pub fn for_time_scores<S: System>(problem: &Problem<'_, S>) -> Self {
        let metric = SstParams::for_problem(problem);
        let sys = problem.system();
        let bound = |a: &S::State, b: &S::State| sys.time_lower_bound(a, b);
        let l = typical_step_by(problem, bound);
        let d = typical_separation_by(problem, bound);
        if !(l > 0.0 && l.is_finite() && d > 0.0 && d.is_finite()) {
            return metric;
        }
        SstParams {
            selection_radius: (4.0 * l).min(0.25 * d),
            ..metric
        }
    }

    /// [`SstParams::for_time_scores`] when `selector` scores durations,
    /// else [`SstParams::for_problem`].
    pub fn for_selector<S: System, Sel: NodeSelector<S>>(
        problem: &Problem<'_, S>,
        selector: &Sel,
    ) -> Self {
        if selector.scores_time() {
            SstParams::for_time_scores(problem)
        } else {
            SstParams::for_problem(problem)
        }
    }
}

/// SST\*'s parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SstStarParams {
    /// The first batch's SST parameters (its radii are δ_BN,0 and δ_s,0).
    pub sst: SstParams,
    /// ξ, the radius shrink factor per batch (default 0.8, as Hauser).
    pub shrink: f32,
    /// N₀, the first batch's iterations (default 300, as Hauser).
    pub initial_batch: u32,
}

impl Default for SstStarParams {
    fn default() -> Self {
        SstStarParams {
            sst: SstParams::default(),
            shrink: 0.8,
            initial_batch: 300,
        }
    }
}

impl SstStarParams {
    /// [`SstParams::for_problem`] for the first batch, default ξ and N₀.
    pub fn for_problem<S: System>(problem: &Problem<'_, S>) -> Self {
        SstStarParams {
            sst: SstParams::for_problem(problem),
            ..SstStarParams::default()
        }
    }

    /// [`SstParams::for_time_scores`] for the first batch, default ξ and N₀.
    pub fn for_time_scores<S: System>(problem: &Problem<'_, S>) -> Self {
        SstStarParams {
            sst: SstParams::for_time_scores(problem),
            ..SstStarParams::default()
        }
    }

    /// [`SstParams::for_selector`] for the first batch, default ξ and N₀.
    pub fn for_selector<S: System, Sel: NodeSelector<S>>(
        problem: &Problem<'_, S>,
        selector: &Sel,
    ) -> Self {
        SstStarParams {
            sst: SstParams::for_selector(problem, selector),
            ..SstStarParams::default()
        }
    }

    /// Iterations of batch `j`: `N₀` for `j = 0`, else
    /// `(1 + ln j)·ξ^(−(d+1)·j)·N₀` (saturating).
    pub fn batch_len(&self, j: u32, state_dim: usize) -> u64 {
        let n0 = self.initial_batch.max(1) as f32;
        if j == 0 {
            return n0 as u64;
        }
        let xi = self.shrink.clamp(1e-3, 1.0);
        let growth = libm::powf(xi, -((state_dim as f32 + 1.0) * j as f32));
        let n = (1.0 + libm::logf(j as f32)) * growth * n0;
        if n.is_finite() {
            n.max(1.0) as u64
        } else {
            u64::MAX
        }
    }
}

/// SST over caller-provided witness storage.
#[derive(Debug)]
pub struct Sst<'w, X> {
    /// Parameters.
    pub params: SstParams,
    witnesses: WitnessSet<'w, X>,
}

impl<'w, X: Vector> Sst<'w, X> {
    /// SST with the given parameters and witness storage, finding the
    /// nearest witness by linear scan.
    pub fn new(params: SstParams, witnesses: &'w mut [Witness<X>]) -> Self {
        Sst {
            params,
            witnesses: WitnessSet::new(witnesses),
        }
    }

    /// SST whose nearest-witness query goes through a kd-tree over `index`
    /// (see [`WitnessSet::indexed`]): the same runs as [`Sst::new`], in
    /// time logarithmic rather than linear in the number of witnesses.
    pub fn indexed(
        params: SstParams,
        witnesses: &'w mut [Witness<X>],
        index: IndexStorage<'w, X>,
        metric: Metric<X>,
    ) -> Result<Self, IndexError> {
        Ok(Sst {
            params,
            witnesses: WitnessSet::indexed(witnesses, index, metric, WITNESS_BUCKET)?,
        })
    }

    /// The witnesses of the last run.
    pub fn witnesses(&self) -> &WitnessSet<'w, X> {
        &self.witnesses
    }
}

/// SST\* over caller-provided witness storage.
#[derive(Debug)]
pub struct SstStar<'w, X> {
    /// Parameters.
    pub params: SstStarParams,
    witnesses: WitnessSet<'w, X>,
    batches: u32,
}

impl<'w, X: Vector> SstStar<'w, X> {
    /// SST\* with the given parameters and witness storage, finding the
    /// nearest witness by linear scan.
    pub fn new(params: SstStarParams, witnesses: &'w mut [Witness<X>]) -> Self {
        SstStar {
            params,
            witnesses: WitnessSet::new(witnesses),
            batches: 0,
        }
    }

    /// SST\* with an indexed nearest-witness query (see [`Sst::indexed`]).
    pub fn indexed(
        params: SstStarParams,
        witnesses: &'w mut [Witness<X>],
        index: IndexStorage<'w, X>,
        metric: Metric<X>,
    ) -> Result<Self, IndexError> {
        Ok(SstStar {
            params,
            witnesses: WitnessSet::indexed(witnesses, index, metric, WITNESS_BUCKET)?,
            batches: 0,
        })
    }

    /// The witnesses of the last run.
    pub fn witnesses(&self) -> &WitnessSet<'w, X> {
        &self.witnesses
    }

    /// Batches started in the last run (1 during the first batch).
    pub fn batches(&self) -> u32 {
        self.batches
    }
}

/// The state of one SST run, shared by SST and SST\*.
struct Engine<'a, 'w, X> {
    witnesses: &'a mut WitnessSet<'w, X>,
    run: Run,
}

/// What one iteration did.
enum Step {
    Continue,
    Full,
}

impl<X: Vector> Engine<'_, '_, X> {
    /// Deletes inactive leaves from `id` upward, sparing the best solution.
    fn prune_up<S: System<State = X>, Sel: NodeSelector<S>>(
        &self,
        system: &S,
        tree: &mut TreeOf<'_, S>,
        selector: &mut Sel,
        mut id: NodeId,
    ) {
        loop {
            let Some(n) = tree.get(id) else { return };
            if n.is_active()
                || n.children() != 0
                || n.parent().is_none()
                || Some(id) == self.run.report.solution
            {
                return;
            }
            match cut_leaf(system, tree, selector, id) {
                Some(Some(parent)) => id = parent,
                _ => return,
            }
        }
    }

    /// One SST iteration with radii `(δ_BN, δ_s)`.
    #[allow(clippy::too_many_arguments)]
    fn iterate<S: System<State = X>, Sel: NodeSelector<S>, M: Monitor>(
        &mut self,
        problem: &Problem<'_, S>,
        tree: &mut TreeOf<'_, S>,
        selector: &mut Sel,
        rng: &mut Rng,
        monitor: &mut M,
        goal_bias: f32,
        radii: (f32, f32),
    ) -> Step {
        let sys = problem.system();
        let best = self.run.best();
        let target = problem.sample_target(goal_bias, rng);
        let query = Query {
            target: &target,
            target_cost: 0.0,
            rule: Rule::BestInBall { radius: radii.0 },
            active_only: true,
            cost_below: best,
        };
        let Some(near) = selector.select(sys, tree, &query) else {
            return Step::Continue;
        };
        let Some((from, from_cost)) = tree.get(near).map(|n| (n.state, n.cost)) else {
            return Step::Continue;
        };
        let Some(ext) = problem.extend_random(&from, rng) else {
            return Step::Continue;
        };
        let cost = from_cost + ext.duration;
        if cost + goal_lower_bound(problem, &ext.state) >= best {
            return Step::Continue;
        }
        // Witness test: is x_new the best node near its witness?
        let w = match self.witnesses.nearest(sys, &ext.state) {
            Some((i, d)) if d <= radii.1 => i,
            _ => match self.witnesses.push(ext.state) {
                Some(i) => i,
                None => return Step::Full,
            },
        };
        let peer = self.witnesses.representative(w);
        if let Some(peer) = peer {
            if tree.get(peer).is_some_and(|r| r.cost <= cost) {
                return Step::Continue;
            }
        }
        let Ok(id) = grow(sys, tree, selector, near, &ext) else {
            return Step::Full;
        };
        self.witnesses.set_representative(w, id);
        if let Some(peer) = peer {
            if tree.set_active(peer, false).is_ok() {
                selector.deactivated(sys, tree, peer);
            }
            self.prune_up(sys, tree, selector, peer);
        }
        if problem.in_goal(&ext.state) && cost < best {
            let old = self.run.report.solution;
            self.run.improve(monitor, id, cost, tree.len());
            if let Some(old) = old {
                self.prune_up(sys, tree, selector, old);
            }
        }
        Step::Continue
    }
}

/// Starts a run: plants the tree and makes the root its own witness.
fn start<S: System, Sel: NodeSelector<S>>(
    problem: &Problem<'_, S>,
    tree: &mut TreeOf<'_, S>,
    selector: &mut Sel,
    witnesses: &mut WitnessSet<'_, S::State>,
) -> Result<NodeId, Status> {
    witnesses.clear();
    let root = plant(problem, tree, selector)?;
    let w = witnesses.push(*problem.start()).ok_or(Status::TreeFull)?;
    witnesses.set_representative(w, root);
    Ok(root)
}

impl<S: System> Planner<S> for Sst<'_, S::State> {
    fn name(&self) -> &'static str {
        "sst"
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
        let mut engine = Engine {
            witnesses: &mut self.witnesses,
            run: Run::new(),
        };
        let planted = start(problem, tree, selector, engine.witnesses);
        if let Err(status) = engine.run.begin(problem, planted, tree.len(), monitor) {
            return engine.run.end(status);
        }
        let radii = (p.selection_radius, p.witness_radius);
        while engine.run.next_iteration(monitor, tree.len()) {
            if let Step::Full =
                engine.iterate(problem, tree, selector, rng, monitor, p.goal_bias, radii)
            {
                return engine.run.end(Status::TreeFull);
            }
        }
        engine.run.end(Status::Stopped)
    }
}

impl<S: System> Planner<S> for SstStar<'_, S::State> {
    fn name(&self) -> &'static str {
        "sst-star"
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
        let mut engine = Engine {
            witnesses: &mut self.witnesses,
            run: Run::new(),
        };
        self.batches = 1;
        let planted = start(problem, tree, selector, engine.witnesses);
        if let Err(status) = engine.run.begin(problem, planted, tree.len(), monitor) {
            return engine.run.end(status);
        }
        let dim = S::State::DIM;
        let xi = p.shrink.clamp(1e-3, 1.0);
        let mut radii = (p.sst.selection_radius, p.sst.witness_radius);
        let mut j = 0u32;
        let mut batch_end = p.batch_len(0, dim);
        while engine.run.next_iteration(monitor, tree.len()) {
            if engine.run.report.iterations > batch_end {
                j = j.saturating_add(1);
                self.batches = j.saturating_add(1);
                radii = (radii.0 * xi, radii.1 * xi);
                batch_end = batch_end.saturating_add(p.batch_len(j, dim));
            }
            if let Step::Full = engine.iterate(
                problem,
                tree,
                selector,
                rng,
                monitor,
                p.sst.goal_bias,
                radii,
            ) {
                return engine.run.end(Status::TreeFull);
            }
        }
        engine.run.end(Status::Stopped)
    }
}
