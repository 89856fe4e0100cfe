//! Sublinear node selection: a best-first search over the spatial index in
//! increasing lower bound, which scores only the nodes that could still win.
//!
//! [`IndexedSelector`] keeps a [`KdIndex`] of the tree's nodes up to date
//! through the [`NodeSelector`] hooks (`inserted`, `removed`, `clear`) and
//! answers a [`Query`] like this:
//!
//! 1. visit index cells and then nodes in increasing order of a lower
//!    bound on the rule's value ([`Choice::value_bound`] of the scorer's
//!    bound, [`TransitionScorer::lower_bound_box`] on a cell and
//!    [`TransitionScorer::lower_bound_prepared`] on a node, and of the
//!    cell's smallest or the node's cost-to-come), skipping nodes the
//!    query's filters reject ([`Query::admits`]) and cells none of whose
//!    nodes pass the cost filter. Without cost in the rule, a leaf's node
//!    bounds are asked for with the search's current bound as their
//!    `limit` ([`TransitionScorer::lower_bounds_prepared`]): a node whose
//!    bound exceeds it is dropped whatever its exact value, so a scorer may
//!    answer with a cheaper bound above the limit (the car's chord, one
//!    pose at a time on the boards);
//! 2. collect visited nodes into batches and score them with
//!    [`TransitionScorer::score_prepared`], feeding every score to the
//!    shared rule logic, [`Choice`]. The first batch holds
//!    [`TransitionScorer::batch_hint`] candidates and each next one twice
//!    as many, up to [`BATCH`] (a scorer with a hint of 1 keeps 1): a query
//!    that needs few candidates stops after a small batch, one that needs
//!    many scores them in the large batches a network evaluates fastest.
//!    A scorer whose score is clamped to a tighter, costlier bound
//!    ([`TransitionScorer::refines`]; the car's six-word Dubins bound)
//!    first raises each batch's bounds to it
//!    ([`TransitionScorer::refine_bounds`]) and drops the candidates whose
//!    raised bound already exceeds [`Choice::prune_bound`], so that only
//!    the rest reach the network: the cheap bound orders and prunes the
//!    cells and most nodes, the tight one only the few about to be scored;
//! 3. stop as soon as the next lower bound exceeds [`Choice::prune_bound`].
//!
//! Under a rule that weighs cost (the anytime phases of AO-RRT and
//! Anytime-RRT) the candidates' values are close together and most of an
//! opened leaf is admitted, so once something has been scored a leaf's
//! nodes are raised to the tighter bound when it is opened, and the leaves
//! opened before that are raised together when the search first reaches
//! them afterwards ([`Visitor::bounds_final`]): a node the tighter bound
//! rules out is then never visited.
//!
//! The nodes' [`Prepared`] quantities are computed when they are inserted
//! (with [`IndexedSelector::with_prepared`]) and the target's once per
//! query, so that bounding and scoring a node evaluates no transcendental.
//! Planners whose rule adds the cost-to-come ([`NodeSelector::weigh_cost`])
//! make the index split on cost as on a coordinate, so that its cells are
//! bounded in cost too.
//!
//! **Exactness.** If the scorer's bounds never exceed its scores (clamp a
//! network's prediction to the bound), every node that could change the
//! answer is scored, and since [`Choice`] breaks ties toward the lower id
//! whatever the order, the answer is *exactly* the one of a full
//! [`scan`]. The stop test keeps a relative margin of 2⁻²⁰ on
//! the bound, which can only make the search score a few more nodes, so
//! that float rounding in a rule's combination cannot break this. With the
//! default bounds (0) the search degenerates into a full scan.
//!
//! If the index does not hold as many nodes as the tree (a planner that
//! forgot a hook), the selector falls back to a full scan and counts it in
//! [`IndexedSelector::fallbacks`].
//!
//! **Approximate modes** ([`IndexedSelector::approximate`], off by
//! default) trade exactness for a cost that no longer grows with how loose
//! the bounds are:
//!
//! * [`Approximation::LowestBounds`]`(k)` ends the search once `k`
//!   candidates are scored and answers with the best of them: the `k`
//!   admitted nodes of smallest lower bound (fewer when the bound proves
//!   the rest cannot win, and then the answer is exact);
//! * [`Approximation::NearestMetric`]`(k)` scores the `k` nodes nearest
//!   under the index's metric (the Euclidean baseline's), found by one
//!   k-nearest query, and answers with the best of them under the rule: a
//!   learned re-ranking of the Euclidean neighbours;
//! * [`Approximation::Within`]`(p)` stops the search once the next lower
//!   bound exceeds the best value found over `1 + p/100`: the answer's
//!   value under the rule is **guaranteed** to be at most `1 + p/100`
//!   times the exact answer's (float rounding aside, a relative 2⁻²⁰),
//!   since every node left unvisited has a value at least its bound. It
//!   is the usual ε-approximate nearest-neighbour search, for scorers
//!   whose own error is larger than `p` per cent anyway. SST's
//!   [`Rule::BestInBall`] keeps its exact search (a node skipped inside the
//!   ball could be the ball's cheapest), and so does a value that is not
//!   positive.
//!
//! How often any of them returns the exact answer depends on the scorer, the
//! system and the planner's queries: measure it on real runs with
//! [`super::shadow::Shadow`] (`l4kde plan --shadow …`) before relying on it.

use super::{
    scan, Choice, NodeSelector, Query, Rule, SelectionStats, SelectorFull, TransitionScorer,
    TreeOf, BATCH,
};
use crate::index::{IndexError, IndexStorage, KdIndex, Metric, Visitor};
use crate::system::{Prepared, PreparedState, System, Vector};
use crate::tree::NodeId;

mod leaf_data;
use leaf_data::LeafData;
pub use leaf_data::LeafDataStorage;

/// Bucket size of the selector's index (measured: see the selection benchmark).
pub const DEFAULT_BUCKET: usize = 8;

/// Bucket size of [`IndexedSelector::with_prepared`], for scorers that
/// prepare states (the learned and exact ones). Their cell bound costs
/// far more than a node's, which they bound a leaf at a time, so larger
/// leaves pay. Measured with callgrind on whole `l4kde plan` runs
/// (identical trees): against bucket 8, learned runs take 1–6 % fewer
/// instructions to a first solution (Dubins forest, open scene, maze,
/// pendulum, trailer) and 10 % fewer over 6 000 iterations of AO-RRT's
/// anytime phase, while a Euclidean AO-RRT run of 30 000 iterations takes
/// 1.9 % more, so the Euclidean selector keeps [`DEFAULT_BUCKET`].
///
/// Since the car's six-word bound a leaf costs about five cell bounds to
/// open, and 32 (bounded 32 at a time) beats 16: callgrind, the same
/// trees, 6 000 iterations at Ω = 0.5 unless given, learned RRT on the
/// maze 704.0 M → 641.1 M instructions (−8.9 %), the pocket −12.6 %, the
/// forest −7.1 %, the open scene −7.4 %, the maze at Ω = π −1.9 %; AO-RRT
/// on the open scene −9.0 %, SST on the forest −3.4 %, the exact cost on
/// the maze and the pocket −8.5 % and −12.3 %; the trailer (3 000 RRT
/// iterations) −4.0 %, its AO-RRT −2.8 %; the pendulum's SST −4.0 %, its
/// first RRT solutions (8 seeds) −2.8 %. Of the sizes tried (20, 24, 28,
/// 32, 48) 32 is the only one better than 16 on every one of these runs.
/// With the contiguous leaf lists (`KdIndex::keep_leaf_lists`), leaves of
/// 24 and 48 took 2.7 % more and 0.4 % less wall time than 32 on learned
/// RRT on the maze (8 seeds × 2, same process): 32 stays where the node
/// bound runs eight lanes or four; see [`WIDE_PREPARED_BUCKET`] for CPUs
/// with AVX-512.
pub const PREPARED_BUCKET: usize = 32;

/// Nodes per leaf of the learned and exact selectors' index on x86-64
/// CPUs whose node bound runs sixteen lanes (AVX-512, see
/// [`crate::lanes`]): there a node bound costs less against a cell bound,
/// and larger leaves pay. On a 2-core AMD EPYC Zen 5, the same trees,
/// 48 against 32 (`scripts/ab-wall.sh`, 20 seeds, first solutions, Ω =
/// 0.5 for the car): learned RRT −6.6 % wall time on the trailer's walls
/// and −8.7 % on the maze, AO-RRT −3.5 % on the open scene and −1.4 % on
/// the trailer, SST on the forest −0.3 %; 64 and 96 gave RRT about as
/// much but made the open scene's AO-RRT 2–4 % and the forest's SST
/// 5 % slower. The bucket does not change the answer (the search is
/// exact), so trees stay the same on every CPU.
pub const WIDE_PREPARED_BUCKET: usize = 48;

/// The bucket [`IndexedSelector::with_prepared`] uses on this CPU:
/// [`WIDE_PREPARED_BUCKET`] where the node bound runs sixteen lanes, else
/// [`PREPARED_BUCKET`]. Index buffers for such a selector are sized with
/// it.
pub fn prepared_bucket() -> usize {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::wider_lanes() {
        return WIDE_PREPARED_BUCKET;
    }
    PREPARED_BUCKET
}

/// A selector that searches the spatial index with a scorer's lower bounds.
#[derive(Debug)]
pub struct IndexedSelector<'s, X, Sc> {
    /// The scorer.
    pub scorer: Sc,
    index: KdIndex<'s, X>,
    /// Per node id, the node's [`Prepared`] quantities, when the scorer
    /// [`prepares`](TransitionScorer::prepares) and the caller gave room
    /// for them ([`IndexedSelector::with_prepared`]); empty otherwise, and
    /// then a search prepares the states it bounds as it goes (the same
    /// bits, more work).
    prepared: &'s mut [Prepared],
    /// The nodes' bound inputs beside the index's leaf-list copies, if
    /// kept ([`IndexedSelector::keep_leaf_data`]).
    leaf_data: LeafData<'s, X>,
    /// Working arrays of a query, kept here so that a query does not
    /// initialise them.
    scratch: Scratch<X>,
    /// Candidates scored so far (for benchmarks).
    pub scored: u64,
    /// Queries answered so far.
    pub queries: u64,
    /// Queries answered by a full scan because the index was out of step
    /// with the tree.
    pub fallbacks: u64,
    /// Live tree nodes left out of the index because they were marked
    /// inactive ([`NodeSelector::deactivated`]): queries for active nodes
    /// only need not filter them, nor read their flags.
    dropped: u32,
    /// Exact or approximate search ([`IndexedSelector::approximate`]).
    approximation: Approximation,
}

/// How an [`IndexedSelector`] answers (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Approximation {
    /// The exact answer of a full scan (the default).
    #[default]
    Exact,
    /// The best of the (at most) `k` admitted nodes of smallest lower bound.
    LowestBounds(usize),
    /// The best of the `k` admitted nodes nearest under the index's metric
    /// (at most [`BATCH`]).
    NearestMetric(usize),
    /// A node whose value under the rule is within `p` per cent of the
    /// exact answer's (the search stops at `best / (1 + p/100)`).
    Within(u16),
}

impl Approximation {
    /// The factor [`Approximation::Within`] shrinks the search's stop
    /// bound by, `1 / (1 + p/100)`; 1 for the other modes.
    pub fn stop_factor(self) -> f32 {
        match self {
            Approximation::Within(p) => 1.0 / (1.0 + f32::from(p) / 100.0),
            _ => 1.0,
        }
    }
}

impl<'s, X: Vector, Sc> IndexedSelector<'s, X, Sc> {
    /// A selector around `scorer` with an index over `storage` (see
    /// [`IndexStorage`]) and buckets of [`DEFAULT_BUCKET`] nodes. The
    /// storage's `links` must cover the tree's capacity.
    pub fn new<S: System<State = X>>(
        system: &S,
        scorer: Sc,
        storage: IndexStorage<'s, X>,
    ) -> Result<Self, IndexError> {
        Self::with_bucket(system, scorer, storage, DEFAULT_BUCKET)
    }

    /// [`IndexedSelector::new`] with another bucket size.
    pub fn with_bucket<S: System<State = X>>(
        system: &S,
        scorer: Sc,
        storage: IndexStorage<'s, X>,
        bucket: usize,
    ) -> Result<Self, IndexError> {
        Ok(IndexedSelector {
            scorer,
            index: KdIndex::new(storage, Metric::of(system), bucket)?,
            prepared: &mut [],
            leaf_data: LeafData::none(),
            scratch: Scratch::new(),
            scored: 0,
            queries: 0,
            fallbacks: 0,
            dropped: 0,
            approximation: Approximation::Exact,
        })
    }

    /// [`IndexedSelector::new`] with buckets of [`prepared_bucket`] nodes
    /// that also keeps each node's [`Prepared`] quantities in `prepared`
    /// (one entry per node id, as many as the storage's `links`), computed
    /// once when the node is inserted, so that bounding and scoring a node
    /// evaluates no transcendental for it. Refuses a slice shorter than
    /// the links.
    pub fn with_prepared<S: System<State = X>>(
        system: &S,
        scorer: Sc,
        storage: IndexStorage<'s, X>,
        prepared: &'s mut [Prepared],
    ) -> Result<Self, IndexError> {
        Self::with_bucket(system, scorer, storage, prepared_bucket())?.keeping_prepared(prepared)
    }

    /// This selector, keeping the nodes' [`Prepared`] quantities in
    /// `prepared` from now on (see [`IndexedSelector::with_prepared`]; for
    /// a selector built with another bucket size). Refuses a slice shorter
    /// than the index's ids, and a selector that already indexes nodes
    /// (their entries would be missing).
    pub fn keeping_prepared(mut self, prepared: &'s mut [Prepared]) -> Result<Self, IndexError> {
        self.keep_prepared(prepared)?;
        Ok(self)
    }

    /// [`IndexedSelector::keeping_prepared`] in place (the selector is not
    /// moved: on a small core, a second copy of it on the stack may not
    /// fit).
    pub fn keep_prepared(&mut self, prepared: &'s mut [Prepared]) -> Result<(), IndexError> {
        if prepared.len() < self.index.id_capacity() || !self.index.is_empty() {
            return Err(IndexError::BadStorage);
        }
        self.prepared = prepared;
        Ok(())
    }

    /// Keeps the bound inputs of the nodes of the leaves that queries open
    /// (state, prepared quantities, cost) in `storage`, one entry per slot
    /// of the index's leaf-list slab, so that later queries read them as
    /// consecutive memory until a leaf changes (see [`LeafDataStorage`]);
    /// the same bounds, so the same answers. Useful with
    /// [`KdIndex::keep_leaf_lists`] and kept prepared quantities
    /// ([`IndexedSelector::with_prepared`]); refuses a selector that
    /// already indexes nodes (copies made before would read unfilled
    /// slots as filled).
    pub fn keep_leaf_data(&mut self, storage: LeafDataStorage<'s, X>) -> Result<(), IndexError>
    where
        X: Copy,
    {
        if !self.index.is_empty() {
            return Err(IndexError::BadStorage);
        }
        self.leaf_data = LeafData::new(storage);
        Ok(())
    }

    /// Answers exactly or approximately from now on (see the module
    /// docs). A `k` of 0 counts as 1; [`Approximation::NearestMetric`]
    /// takes at most [`BATCH`] neighbours.
    pub fn approximate(&mut self, approximation: Approximation) {
        self.approximation = match approximation {
            Approximation::Exact => Approximation::Exact,
            Approximation::LowestBounds(k) => Approximation::LowestBounds(k.max(1)),
            Approximation::NearestMetric(k) => Approximation::NearestMetric(k.clamp(1, BATCH)),
            Approximation::Within(p) => Approximation::Within(p),
        };
    }

    /// How the selector answers.
    pub fn approximation(&self) -> Approximation {
        self.approximation
    }

    /// The index (for its metric queries, e.g. SST's neighbourhoods).
    pub fn index(&self) -> &KdIndex<'s, X> {
        &self.index
    }

    /// The index, mutably (its queries need scratch space).
    pub fn index_mut(&mut self) -> &mut KdIndex<'s, X> {
        &mut self.index
    }
}

impl<S: System, Sc: TransitionScorer<S>> NodeSelector<S> for IndexedSelector<'_, S::State, Sc> {
    fn name(&self) -> &'static str {
        self.scorer.name()
    }

    fn scores_time(&self) -> bool {
        self.scorer.scores_time()
    }

    fn stats(&self) -> SelectionStats {
        SelectionStats {
            queries: self.queries,
            scored: self.scored,
        }
    }

    fn clear(&mut self) {
        self.index.clear();
        self.dropped = 0;
    }

    /// Fails when the id is beyond the index's `links` or the node's state
    /// is not finite (the planner then reports a full tree).
    fn inserted(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        id: NodeId,
    ) -> Result<(), SelectorFull> {
        self.index.insert(tree, id.0).map_err(|_| SelectorFull)?;
        if self.scorer.prepares() {
            if let (Some(slot), Some(node)) = (self.prepared.get_mut(id.index()), tree.get(id)) {
                *slot = system.prepare(&node.state);
            }
        }
        Ok(())
    }

    fn removed(&mut self, _system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        let indexed = self.index.remove(tree, id.0);
        if !indexed && tree.get(id).is_some_and(|n| !n.is_active()) {
            // One of the inactive nodes left out of the index.
            self.dropped = self.dropped.saturating_sub(1);
        }
    }

    /// Takes the node out of the index: the queries that can then be
    /// answered from the index alone ask for active nodes only, and the
    /// others are answered by a full scan (see [`NodeSelector::select`]).
    /// Searches for active nodes then read no flags while every node left
    /// in the index is active, and bound leaves from their kept copies.
    fn deactivated(&mut self, _system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        if tree.get(id).is_some_and(|n| !n.is_active()) && self.index.remove(tree, id.0) {
            self.dropped = self.dropped.saturating_add(1);
        }
    }

    /// Puts the node back into the index (its prepared quantities were
    /// kept).
    fn reactivated(&mut self, _system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        if self.dropped > 0
            && tree.get(id).is_some_and(|n| n.is_active())
            && !self.index.contains(id.0)
            && self.index.insert(tree, id.0).is_ok()
        {
            self.dropped -= 1;
        }
    }

    /// Splits the index on cost-to-come with this weight from now on
    /// ([`KdIndex::set_key_weight`]); when cost starts to count, the index
    /// is rebuilt so that its existing cells split on cost too.
    fn weigh_cost(&mut self, _system: &S, tree: &TreeOf<'_, S>, weight: f32) {
        let before = self.index.key_weight();
        self.index.set_key_weight(weight);
        if before == 0.0 && self.index.key_weight() > 0.0 && !self.index.is_empty() {
            self.index.rebuild(tree);
        }
    }

    fn select(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, S::State>,
    ) -> Option<NodeId> {
        self.queries += 1;
        if self.index.len() + self.dropped as usize != tree.len()
            || (self.dropped > 0 && !query.active_only)
        {
            self.fallbacks += 1;
            let (id, scored) = scan(&mut self.scorer, system, tree, query);
            self.scored += scored as u64;
            return id;
        }
        if let Approximation::NearestMetric(k) = self.approximation {
            let (choice, scored) = self.rerank_nearest(system, tree, query, k);
            self.scored += scored as u64;
            return choice.finish();
        }
        // The two properties of a query that the search's inner loops test
        // become constants of its code (four instances), and so does the
        // candidate limit of the approximate mode, which takes the general
        // instance (preparing and costed is correct for any scorer and
        // rule, only slower), so the exact searches do not test it.
        let costly = matches!(query.rule, Rule::Weighted { .. } | Rule::StateCost { .. })
            || query.cost_below < f32::INFINITY;
        let (choice, scored) = match (self.scorer.prepares(), costly) {
            _ if matches!(
                self.approximation,
                Approximation::LowestBounds(_) | Approximation::Within(_)
            ) =>
            {
                self.search::<S, true, true, true>(system, tree, query)
            }
            (false, false) => self.search::<S, false, false, false>(system, tree, query),
            (false, true) => self.search::<S, false, true, false>(system, tree, query),
            (true, false) => self.search::<S, true, false, false>(system, tree, query),
            (true, true) => self.search::<S, true, true, false>(system, tree, query),
        };
        self.scored += scored as u64;
        choice.finish()
    }
}

impl<'s, X: Vector, Sc> IndexedSelector<'s, X, Sc> {
    /// [`Approximation::NearestMetric`]: the `k` admitted nodes nearest
    /// under the index's metric, scored in one batch.
    fn rerank_nearest<S: System<State = X>>(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, X>,
        k: usize,
    ) -> (Choice, usize)
    where
        Sc: TransitionScorer<S>,
    {
        let k = k.clamp(1, BATCH);
        let mut near = [(0u32, 0.0f32); BATCH];
        let n = self
            .index
            .k_nearest_where(tree, query.target, &mut near[..k], |id| {
                tree.slot(id as usize)
                    .is_some_and(|node| query.admits(node.is_active(), node.cost))
            });
        let prep = self.scorer.prepares();
        let target = query_target(system, query.target, prep);
        let b = &mut self.scratch;
        let mut m = 0;
        for &(id, _) in &near[..n] {
            let Some(node) = tree.slot(id as usize) else {
                continue;
            };
            b.states[m] = node.state;
            b.prepared[m] = match (prep, self.prepared.get(id as usize)) {
                (false, _) => [0.0; 4],
                (true, Some(p)) => *p,
                (true, None) => system.prepare(&node.state),
            };
            b.ids[m] = NodeId(id);
            b.costs[m] = node.cost;
            m += 1;
        }
        let mut choice = Choice::new(query);
        self.scorer.score_prepared(
            system,
            &b.states[..m],
            &b.prepared[..m],
            &target,
            &mut b.scores[..m],
        );
        for i in 0..m {
            choice.offer(b.ids[i], b.scores[i], b.costs[i]);
        }
        (choice, m)
    }

    /// One bounded search; `PREP`: the scorer prepares states, `COST`: the
    /// rule or the filter involves cost-to-come, `LIMIT`: an approximate
    /// search, which ends after [`Approximation::LowestBounds`]'s
    /// candidates or at [`Approximation::Within`]'s shrunken bound.
    fn search<S: System<State = X>, const PREP: bool, const COST: bool, const LIMIT: bool>(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, X>,
    ) -> (Choice, usize)
    where
        Sc: TransitionScorer<S>,
    {
        let max_scored = match self.approximation {
            Approximation::LowestBounds(k) if LIMIT => k,
            _ => usize::MAX,
        };
        // SST's ball stays exact under every approximation.
        let stop_factor = if LIMIT && !matches!(query.rule, Rule::BestInBall { .. }) {
            self.approximation.stop_factor()
        } else {
            1.0
        };
        let limit = self.scorer.batch_hint().clamp(1, BATCH).min(max_scored);
        let grow = limit > 1 && self.scorer.batch_grows();
        let target = query_target(system, query.target, PREP);
        let mut v = Search::<'_, '_, '_, S, Sc, PREP, COST, LIMIT> {
            scorer: &mut self.scorer,
            system,
            tree,
            query,
            target,
            cache: if PREP { &*self.prepared } else { &[] },
            choice: Choice::new(query),
            n: 0,
            limit,
            grow,
            scored: 0,
            max_scored,
            stop_factor,
            leaf_data: &mut self.leaf_data,
            // Inactive nodes left in the index are filtered out by
            // their flags; those left out of it need nothing.
            filter_active: PREP && query.active_only && tree.inactive_len() > self.dropped as usize,
            scratch: &mut self.scratch,
        };
        self.index.best_first(&mut v);
        (v.choice, v.scored)
    }
}

/// The query's target with its [`Prepared`] quantities when the scorer
/// reads them (`prepare`), else with zeros.
#[inline]
fn query_target<S: System>(
    system: &S,
    target: &S::State,
    prepare: bool,
) -> PreparedState<S::State> {
    if prepare {
        PreparedState::new(system, target)
    } else {
        PreparedState {
            state: *target,
            prepared: [0.0; 4],
        }
    }
}

/// The bound under `scorer` of each of `from`, raised exactly to its
/// tighter one ([`TransitionScorer::refine_bounds`]): the cheap bound
/// (NaN as `−∞`), then the raise with no limit.
#[inline]
fn exact_raised_bounds<S: System, Sc: TransitionScorer<S>>(
    scorer: &Sc,
    system: &S,
    from: &[S::State],
    prepared: &[Prepared],
    to: &PreparedState<S::State>,
    out: &mut [f32],
) {
    scorer.lower_bounds_prepared(system, from, prepared, to, out, f32::INFINITY);
    for b in out.iter_mut() {
        if b.is_nan() {
            *b = f32::NEG_INFINITY;
        }
    }
    scorer.refine_bounds(system, from, prepared, to, out, f32::INFINITY);
}

/// Nodes of a leaf bounded together: as many as the search hands over at
/// once (up to a whole leaf of [`PREPARED_BUCKET`] on a host).
const LEAF_BATCH: usize = crate::index::LEAF_CHUNK;

/// The working arrays of a query: the candidates collected for the next
/// [`TransitionScorer::score_prepared`], and the states of a leaf's nodes
/// gathered for one [`TransitionScorer::lower_bounds_prepared`].
#[derive(Debug)]
struct Scratch<X> {
    states: [X; BATCH],
    prepared: [Prepared; BATCH],
    ids: [NodeId; BATCH],
    costs: [f32; BATCH],
    scores: [f32; BATCH],
    leaf_states: [X; LEAF_BATCH],
    leaf_prepared: [Prepared; LEAF_BATCH],
    leaf_costs: [f32; LEAF_BATCH],
    leaf_bounds: [f32; LEAF_BATCH],
    /// Where each gathered node sits in the leaf's chunk.
    leaf_slot: [u8; LEAF_BATCH],
}

impl<X: Vector> Scratch<X> {
    fn new() -> Self {
        Scratch {
            states: [X::ZERO; BATCH],
            prepared: [[0.0; 4]; BATCH],
            ids: [NodeId(0); BATCH],
            costs: [0.0; BATCH],
            scores: [0.0; BATCH],
            leaf_states: [X::ZERO; LEAF_BATCH],
            leaf_prepared: [[0.0; 4]; LEAF_BATCH],
            leaf_costs: [0.0; LEAF_BATCH],
            leaf_bounds: [0.0; LEAF_BATCH],
            leaf_slot: [0; LEAF_BATCH],
        }
    }
}

/// The best-first visitor of one query (`PREP`, `COST`: see
/// [`IndexedSelector::search`]).
struct Search<'a, 't, 'd, S: System, Sc, const PREP: bool, const COST: bool, const LIMIT: bool> {
    scorer: &'a mut Sc,
    system: &'a S,
    tree: &'a TreeOf<'t, S>,
    query: &'a Query<'a, S::State>,
    target: PreparedState<S::State>,
    /// The nodes' prepared quantities, if kept (else prepared on the fly).
    cache: &'a [Prepared],
    choice: Choice,
    n: usize,
    /// Candidates to collect before the next flush.
    limit: usize,
    /// Whether `limit` doubles after each flush (scorers that batch).
    grow: bool,
    scored: usize,
    /// The candidate limit: once this many are scored, the search ends.
    max_scored: usize,
    /// [`Approximation::stop_factor`] for the query's rule (1: exact).
    stop_factor: f32,
    /// The nodes' bound inputs per leaf-list slot (see [`LeafDataStorage`]).
    leaf_data: &'a mut LeafData<'d, S::State>,
    /// Whether the query's active-only filter can drop a node (the index
    /// holds inactive nodes: the tree marked some without telling the
    /// selector, [`NodeSelector::deactivated`]): only then is each node's
    /// flag read.
    filter_active: bool,
    scratch: &'a mut Scratch<S::State>,
}

impl<S: System, Sc: TransitionScorer<S>, const PREP: bool, const COST: bool, const LIMIT: bool>
    Search<'_, '_, '_, S, Sc, PREP, COST, LIMIT>
{
    /// The rule's value bound of a cell at the scorer's cell bound `score`
    /// and the cell's smallest cost-to-come; `+∞` for a cell whose nodes
    /// all fail the query's cost filter.
    #[inline]
    fn cell_value(&self, score: f32, cost_lo: f32) -> f32 {
        if cost_lo >= self.query.cost_below {
            f32::INFINITY
        } else {
            self.choice.value_bound(score, cost_lo)
        }
    }

    /// Whether a leaf's node bounds are raised to the scorer's tighter
    /// bound when the leaf is opened once something has been scored: under
    /// a rule that weighs cost, in an exact search, with a scorer that
    /// refines (see [`Search::bound_leaf`]).
    #[inline]
    fn raises_at_leaf(&self) -> bool {
        COST && !LIMIT && self.query.rule.weighs_cost() && self.scorer.refines(self.system)
    }

    /// The prepared quantities of node `id` with state `x`: kept, computed,
    /// or (for a scorer that does not read them) zeros.
    #[inline]
    fn prepared_of(&self, id: u32, x: &S::State) -> Prepared {
        if !PREP {
            return [0.0; 4];
        }
        match self.cache.get(id as usize) {
            Some(p) => *p,
            None => self.system.prepare(x),
        }
    }

    /// The bounds of one leaf's points `ids` (see [`Visitor::point_bounds`]):
    /// their states, prepared quantities and costs read from the leaf
    /// data's slots `slab..` (filled), or from the tree, which alone has
    /// the active flags: under an active-only filter that can drop nodes
    /// the tree is read whatever `slab` says.
    fn bound_leaf(&mut self, ids: &[u32], slab: Option<usize>, out: &mut [Option<f32>]) {
        let slab = slab.filter(|_| !self.filter_active);
        let refine = self.raises_at_leaf();
        let limit = if refine { self.bound() } else { f32::INFINITY };
        // Without cost in the rule a node's key is its bound, and the
        // search drops the nodes whose key exceeds the current bound
        // (`bound()`, which never grows within a query): so a bound above
        // it may be a cheaper, looser one, still above it. With cost the
        // bounds are exact.
        let bound_limit = if COST { f32::INFINITY } else { self.bound() };
        let scratch = &mut *self.scratch;
        // Whether the bounds are raised below (then they are gathered).
        let raise = refine && limit < f32::INFINITY;
        for (c, (chunk, outs)) in ids
            .chunks(LEAF_BATCH)
            .zip(out.chunks_mut(LEAF_BATCH))
            .enumerate()
        {
            let mut k = 0;
            let slots = slab.and_then(|at| self.leaf_data.slots(at + c * LEAF_BATCH, chunk.len()));
            // Filled slots that all pass the filters and need no raise are
            // bounded where they lie.
            let direct = slots
                .as_ref()
                .filter(|d| !raise && d.costs.iter().all(|&c| c < self.query.cost_below));
            if let Some(d) = direct {
                let n = d.costs.len();
                self.scorer.lower_bounds_prepared(
                    self.system,
                    d.states,
                    d.prepared,
                    &self.target,
                    &mut scratch.leaf_bounds[..n],
                    bound_limit,
                );
                for ((o, &b), &cost) in outs.iter_mut().zip(&scratch.leaf_bounds[..n]).zip(d.costs)
                {
                    *o = Some(if COST {
                        self.choice.value_bound(b, cost)
                    } else {
                        b
                    });
                }
                continue;
            }
            let query = self.query;
            let mut keep = |i: usize, state, prepared, cost, active| {
                if query.admits(active, cost) {
                    scratch.leaf_states[k] = state;
                    scratch.leaf_prepared[k] = prepared;
                    scratch.leaf_costs[k] = cost;
                    scratch.leaf_slot[k] = i as u8;
                    k += 1;
                }
            };
            outs.fill(None);
            // Two loops, each as tight as it can be.
            if let Some(d) = &slots {
                // No filter on the flag here (see above): every node active.
                for (i, ((&x, &p), &cost)) in
                    d.states.iter().zip(d.prepared).zip(d.costs).enumerate()
                {
                    keep(i, x, p, cost, true);
                }
            } else {
                for (i, &id) in chunk.iter().enumerate() {
                    let Some(node) = self.tree.slot(id as usize) else {
                        continue;
                    };
                    let prepared = match self.cache.get(id as usize) {
                        Some(p) => *p,
                        None => self.system.prepare(&node.state),
                    };
                    keep(i, node.state, prepared, node.cost, node.is_active());
                }
            }
            self.scorer.lower_bounds_prepared(
                self.system,
                &scratch.leaf_states[..k],
                &scratch.leaf_prepared[..k],
                &self.target,
                &mut scratch.leaf_bounds[..k],
                bound_limit,
            );
            if raise {
                // The rule weighs cost and something has been scored: the
                // nodes that the current bound keeps are raised to the
                // scorer's tighter bound now, the others keep the cheap
                // one, which already rules them out. Under such rules the
                // node bounds admit most of an opened leaf, and a bound
                // raised only at the flush lets the search visit (and the
                // flush bound again) many nodes that the raised bound
                // would have kept out; before anything is scored, or
                // without cost in the rule, raising at the flush is
                // cheaper (the first-solution searches: 3–6 % more wall
                // time when raised here).
                let mut m = 0;
                for j in 0..k {
                    let b = scratch.leaf_bounds[j];
                    let v = self.choice.value_bound(b, scratch.leaf_costs[j]);
                    if v <= limit || v.is_nan() {
                        scratch.leaf_states[m] = scratch.leaf_states[j];
                        scratch.leaf_prepared[m] = scratch.leaf_prepared[j];
                        scratch.leaf_costs[m] = scratch.leaf_costs[j];
                        scratch.leaf_slot[m] = scratch.leaf_slot[j];
                        scratch.leaf_bounds[m] = if b.is_nan() { f32::NEG_INFINITY } else { b };
                        m += 1;
                    } else if let Some(o) = outs.get_mut(usize::from(scratch.leaf_slot[j])) {
                        *o = Some(v);
                    }
                }
                k = m;
                self.scorer.refine_bounds(
                    self.system,
                    &scratch.leaf_states[..k],
                    &scratch.leaf_prepared[..k],
                    &self.target,
                    &mut scratch.leaf_bounds[..k],
                    f32::INFINITY,
                );
            }
            for j in 0..k {
                if let Some(o) = outs.get_mut(usize::from(scratch.leaf_slot[j])) {
                    let b = scratch.leaf_bounds[j];
                    *o = Some(if COST {
                        self.choice.value_bound(b, scratch.leaf_costs[j])
                    } else {
                        b
                    });
                }
            }
        }
    }
}

impl<S: System, Sc: TransitionScorer<S>, const PREP: bool, const COST: bool, const LIMIT: bool>
    Visitor<S::State> for Search<'_, '_, '_, S, Sc, PREP, COST, LIMIT>
{
    /// The rule's value bound ([`Choice::value_bound`]) at the scorer's
    /// cell bound and the cell's smallest cost-to-come; `+∞` for a cell
    /// whose nodes all fail the query's cost filter.
    #[inline]
    fn box_bound(&mut self, lo: &S::State, hi: &S::State, cost_lo: f32) -> f32 {
        if COST && cost_lo >= self.query.cost_below {
            return f32::INFINITY;
        }
        let score = if PREP {
            self.scorer
                .lower_bound_box_prepared(self.system, lo, hi, &self.target)
        } else {
            self.scorer
                .lower_bound_box(self.system, lo, hi, self.query.target)
        };
        if COST {
            // The cost filter was checked above: `cell_value` without it.
            self.choice.value_bound(score, cost_lo)
        } else {
            score
        }
    }

    /// [`Visitor::box_bound`] of `N` cells, the scorer's cell bounds of
    /// all in one call when it prepares states (the same values).
    #[inline]
    fn box_bounds<const N: usize>(
        &mut self,
        lo: [&S::State; N],
        hi: [&S::State; N],
        cost_lo: [f32; N],
    ) -> [f32; N] {
        if !PREP {
            return core::array::from_fn(|k| self.box_bound(lo[k], hi[k], cost_lo[k]));
        }
        let scores = self
            .scorer
            .lower_bound_boxes_prepared(self.system, lo, hi, &self.target);
        if !COST {
            return scores;
        }
        core::array::from_fn(|k| self.cell_value(scores[k], cost_lo[k]))
    }

    /// Scorers that prepare states bound a leaf's nodes together; the
    /// others (the Euclidean baseline) one at a time.
    fn batches_points(&self) -> bool {
        PREP
    }

    /// Starts loading node `id` and its prepared quantities, unless its
    /// leaf's slots are filled and will be read instead (not under an
    /// active-only filter that can drop nodes: see
    /// [`Visitor::slab_point_bounds`]).
    #[inline(always)]
    fn prefetch(&self, id: u32, filled: bool) {
        if !filled || self.filter_active {
            self.tree.prefetch(id as usize);
            crate::tree::prefetch_slice(self.cache, id as usize);
        }
    }

    /// Scorers that prepare states bound a node's children (or
    /// grandchildren) together on x86-64, where the car's cell bound runs
    /// them in the lanes of one register; on other targets they would be
    /// one call each anyway.
    fn pairs_boxes(&self) -> bool {
        PREP && cfg!(target_arch = "x86_64")
    }

    /// [`Visitor::point_bound`] of a leaf's points, with one call of
    /// [`TransitionScorer::lower_bounds_prepared`] for those that pass the
    /// query's filters; under a rule that weighs cost, once something has
    /// been scored, those the current bound keeps are raised at once with
    /// [`TransitionScorer::refine_bounds`] (still lower bounds: the search
    /// stays exact).
    fn point_bounds(&mut self, ids: &[u32], out: &mut [Option<f32>]) {
        self.bound_leaf(ids, None, out);
    }

    /// [`Visitor::point_bounds`], reading the nodes' bound inputs from
    /// the selector's leaf data ([`LeafDataStorage`]) at `slot..` when
    /// kept, after writing them there from the tree unless `filled`.
    fn slab_point_bounds(
        &mut self,
        ids: &[u32],
        slot: usize,
        filled: bool,
        out: &mut [Option<f32>],
    ) -> bool {
        // Under an active-only filter that can drop nodes (inactive nodes
        // in the index; the planners tell the selector, which leaves them
        // out) each node's tree slot is read for its flag anyway, and
        // reading the slots too costs less than filling them (the forest's
        // learned SST, when its inactive nodes stayed in the index: 1–3 %
        // more wall time with them).
        if self.filter_active || !self.leaf_data.covers(slot, ids.len()) {
            self.bound_leaf(ids, None, out);
            return false;
        }
        if !filled {
            for (i, &id) in ids.iter().enumerate() {
                let Some(node) = self.tree.slot(id as usize) else {
                    // Not a node (the index is out of step): not filled.
                    self.bound_leaf(ids, None, out);
                    return false;
                };
                let prepared = self.prepared_of(id, &node.state);
                self.leaf_data
                    .write(slot + i, node.state, prepared, node.cost);
            }
        }
        self.bound_leaf(ids, Some(slot), out);
        true
    }

    /// Under a rule that weighs cost, a leaf's node bounds are raised at
    /// once only when something has been scored ([`Search::bound_leaf`]):
    /// before that they are not final, and the search has a leaf bounded
    /// then raised by [`Visitor::raise_bounds`] when it first pops one of
    /// its nodes afterwards, so that the nodes the raised bound rules out
    /// are never visited.
    #[inline]
    fn bounds_final(&mut self) -> bool {
        !self.raises_at_leaf() || self.bound() < f32::INFINITY
    }

    /// The rule's value bounds of nodes `ids`, raised to the scorer's
    /// tighter bound ([`TransitionScorer::refine_bounds`]): what
    /// [`Search::bound_leaf`] gives them once something has been scored.
    /// A node that is no longer in the tree keeps its bound.
    fn raise_bounds(&mut self, ids: &[u32], bounds: &mut [f32]) {
        for (chunk, outs) in ids.chunks(LEAF_BATCH).zip(bounds.chunks_mut(LEAF_BATCH)) {
            for &id in chunk {
                self.tree.prefetch(id as usize);
            }
            let mut k = 0;
            for (i, &id) in chunk.iter().enumerate() {
                let Some(node) = self.tree.slot(id as usize) else {
                    continue;
                };
                let prepared = self.prepared_of(id, &node.state);
                let scratch = &mut *self.scratch;
                scratch.leaf_states[k] = node.state;
                scratch.leaf_prepared[k] = prepared;
                scratch.leaf_costs[k] = node.cost;
                scratch.leaf_slot[k] = i as u8;
                k += 1;
            }
            let scratch = &mut *self.scratch;
            exact_raised_bounds(
                &*self.scorer,
                self.system,
                &scratch.leaf_states[..k],
                &scratch.leaf_prepared[..k],
                &self.target,
                &mut scratch.leaf_bounds[..k],
            );
            for j in 0..k {
                if let Some(o) = outs.get_mut(usize::from(scratch.leaf_slot[j])) {
                    *o = self
                        .choice
                        .value_bound(scratch.leaf_bounds[j], scratch.leaf_costs[j]);
                }
            }
        }
    }

    /// The rule's value bound at the scorer's bound and the node's cost.
    #[inline]
    fn point_bound(&mut self, id: u32) -> Option<f32> {
        let node = self.tree.slot(id as usize)?;
        if !self.query.admits(node.is_active(), node.cost) {
            return None;
        }
        let prepared = self.prepared_of(id, &node.state);
        let score =
            self.scorer
                .lower_bound_prepared(self.system, &node.state, &prepared, &self.target);
        Some(if COST {
            self.choice.value_bound(score, node.cost)
        } else {
            score
        })
    }

    /// Collects the node for the next flush. When the scorer prepares
    /// states and the rule does not involve cost, `bound` is exactly the
    /// scorer's bound of the node (from [`Visitor::point_bounds`], NaN as
    /// `−∞`), and is kept in the score's slot for
    /// [`TransitionScorer::score_prepared_bounded`].
    #[inline]
    fn visit(&mut self, id: u32, bound: f32) {
        let Some(node) = self.tree.slot(id as usize) else {
            return;
        };
        let n = self.n.min(BATCH - 1);
        let prepared = self.prepared_of(id, &node.state);
        let b = &mut *self.scratch;
        b.states[n] = node.state;
        b.prepared[n] = prepared;
        b.ids[n] = NodeId(id);
        b.costs[n] = node.cost;
        b.scores[n] = bound;
        self.n = n + 1;
        if self.n >= self.limit {
            self.flush();
        }
    }

    #[inline]
    fn bound(&mut self) -> f32 {
        if LIMIT && self.scored >= self.max_scored {
            // Approximate mode, limit reached: nothing more is visited.
            return f32::NEG_INFINITY;
        }
        let b = self.choice.prune_bound();
        let b = b + b.abs() * (1.0 / 1_048_576.0);
        if LIMIT && b > 0.0 {
            // Approximate within a factor (1 for the other modes).
            b * self.stop_factor
        } else {
            b
        }
    }

    fn flush(&mut self) -> bool {
        let mut n = self.n;
        if n == 0 {
            return false;
        }
        // A scorer with a tighter, costlier bound: raise the candidates'
        // bounds and drop those that cannot beat the best value found,
        // then score the rest with the raised bounds given.
        let refine = PREP && !LIMIT && self.scorer.refines(self.system);
        let limit = if refine { self.bound() } else { f32::INFINITY };
        let b = &mut *self.scratch;
        if refine {
            if COST {
                // `limit` bounds the rule's value, not the bound: every
                // raised bound exact.
                exact_raised_bounds(
                    &*self.scorer,
                    self.system,
                    &b.states[..n],
                    &b.prepared[..n],
                    &self.target,
                    &mut b.scores[..n],
                );
            } else {
                // The slots are compared with `limit` as they are, so a
                // raised bound above it need not be exact.
                self.scorer.refine_bounds(
                    self.system,
                    &b.states[..n],
                    &b.prepared[..n],
                    &self.target,
                    &mut b.scores[..n],
                    limit,
                );
            }
            let mut m = 0;
            for i in 0..n {
                let v = if COST {
                    self.choice.value_bound(b.scores[i], b.costs[i])
                } else {
                    b.scores[i]
                };
                // `v > limit` (not NaN): no score from here can win.
                if v <= limit || v.is_nan() {
                    b.states[m] = b.states[i];
                    b.prepared[m] = b.prepared[i];
                    b.ids[m] = b.ids[i];
                    b.costs[m] = b.costs[i];
                    b.scores[m] = b.scores[i];
                    m += 1;
                }
            }
            n = m;
        }
        // The slots hold each candidate's bound: the node bound from the
        // search (no cost in the rule) or the raised one. A batch that the
        // raised bounds emptied costs the scorer nothing.
        if n > 0 {
            if refine || (PREP && !COST) {
                self.scorer.score_prepared_bounded(
                    self.system,
                    &b.states[..n],
                    &b.prepared[..n],
                    &self.target,
                    &mut b.scores[..n],
                );
            } else {
                self.scorer.score_prepared(
                    self.system,
                    &b.states[..n],
                    &b.prepared[..n],
                    &self.target,
                    &mut b.scores[..n],
                );
            }
        }
        for i in 0..n {
            self.choice.offer(b.ids[i], b.scores[i], b.costs[i]);
        }
        self.scored += n;
        self.n = 0;
        if self.grow {
            self.limit = (2 * self.limit).min(BATCH);
        }
        if LIMIT {
            self.limit = self
                .limit
                .min(self.max_scored.saturating_sub(self.scored))
                .max(1);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    //! The equality property: on trees grown by real RRT runs and then
    //! churned by random removals and insertions, the bounded search returns
    //! exactly what a full scan returns, for every rule, with and without
    //! filters, for the Euclidean, the exact Dubins and a learned-like scorer.

    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::digest::tree_digest;
    use crate::index::Metric;
    use crate::index::{HeapItem, KdNode, LeafList, LeafListStorage, Link};
    use crate::plan::rrt::Rrt;
    use crate::plan::{IterationLimit, Planner, Status};
    use crate::problem::{Problem, Propagation};
    use crate::rng::Rng;
    use crate::select::euclidean::{EuclideanScan, EuclideanScorer, EuclideanSelector};
    use crate::select::exact::{dubins_time, ExactDubinsScorer};
    use crate::select::{Rule, ScanSelector};
    use crate::system::dubins::DubinsCar;
    use crate::system::PositionGoal;
    use crate::tree::{Node, Tree};
    use crate::world::{Obstacle, World};
    use core::f32::consts::PI;

    type X = [f32; 3];
    type DubinsNode = Node<X, [f32; 2]>;

    /// Stand-in for the learned scorer: the exact time times a deterministic
    /// pseudo-random factor in [1, 1.5], so scores are noisy but never below
    /// the bound, scored in batches of 8.
    #[derive(Clone, Copy, Debug, Default)]
    struct LearnedLike;

    fn factor(a: &X, b: &X) -> f32 {
        let mut h = 0x9e37_79b9u32;
        for v in a.iter().chain(b) {
            h = (h ^ v.to_bits()).wrapping_mul(0x0100_0193);
            h ^= h >> 15;
        }
        1.0 + 0.5 * ((h >> 8) as f32 / 16_777_216.0)
    }

    impl TransitionScorer<DubinsCar> for LearnedLike {
        fn name(&self) -> &'static str {
            "learned-like"
        }
        fn score_batch(&mut self, car: &DubinsCar, from: &[X], to: &X, out: &mut [f32]) {
            for (o, x) in out.iter_mut().zip(from) {
                let lb = car.time_lower_bound(x, to);
                *o = (dubins_time(car, x, to) * factor(x, to)).max(lb);
            }
        }
        fn lower_bound(&self, car: &DubinsCar, from: &X, to: &X) -> f32 {
            car.time_lower_bound(from, to)
        }
        fn lower_bound_box(&self, car: &DubinsCar, lo: &X, hi: &X, to: &X) -> f32 {
            car.time_lower_bound_box(lo, hi, to)
        }
        fn batch_hint(&self) -> usize {
            8
        }
    }

    struct Storage {
        links: Vec<Link>,
        nodes: Vec<KdNode<X>>,
        heap: Vec<HeapItem>,
    }

    impl Storage {
        fn new(cap: usize, bucket: usize) -> Self {
            let nodes = IndexStorage::<X>::nodes_for(cap, bucket);
            Storage {
                links: vec![Link::EMPTY; cap],
                nodes: vec![KdNode::EMPTY; nodes],
                heap: vec![HeapItem::EMPTY; nodes + 256],
            }
        }
        fn get(&mut self) -> IndexStorage<'_, X> {
            IndexStorage {
                links: &mut self.links,
                nodes: &mut self.nodes,
                heap: &mut self.heap,
            }
        }
    }

    /// Storage for the index's contiguous leaf lists.
    struct Lists {
        entries: Vec<LeafList>,
        ids: Vec<u32>,
    }

    impl Lists {
        /// Entries for an index of `cap` points in leaves of `bucket`, and
        /// a slab of `slots` ids.
        fn new(cap: usize, bucket: usize, slots: usize) -> Self {
            Lists {
                entries: vec![LeafList::EMPTY; IndexStorage::<X>::nodes_for(cap, bucket)],
                ids: vec![0; slots],
            }
        }
        fn get(&mut self) -> LeafListStorage<'_> {
            LeafListStorage {
                entries: &mut self.entries,
                ids: &mut self.ids,
            }
        }
    }

    /// Storage for the selector's node data beside the leaf lists' slab.
    struct Data {
        states: Vec<X>,
        prepared: Vec<Prepared>,
        costs: Vec<f32>,
    }

    impl Data {
        /// Data for a slab of `slots` ids.
        fn new(slots: usize) -> Self {
            Data {
                states: vec![[0.0; 3]; slots],
                prepared: vec![[0.0; 4]; slots],
                costs: vec![0.0; slots],
            }
        }
        fn get(&mut self) -> LeafDataStorage<'_, X> {
            LeafDataStorage {
                states: &mut self.states,
                prepared: &mut self.prepared,
                costs: &mut self.costs,
            }
        }
    }

    static OBSTACLES: [Obstacle; 3] = [
        Obstacle::Circle {
            center: [7.0, 7.0],
            radius: 2.0,
        },
        Obstacle::Rect {
            min: [12.0, 2.0],
            max: [13.0, 14.0],
        },
        Obstacle::Circle {
            center: [15.0, 16.0],
            radius: 1.5,
        },
    ];

    fn problem() -> Problem<'static, DubinsCar> {
        let world = World::new([0.0, 0.0], [20.0, 20.0], &OBSTACLES).unwrap();
        // A goal too small to be hit, so runs end when the arena is full.
        let goal = PositionGoal::disc([19.0, 19.0], 1e-3);
        Problem::new(
            DubinsCar::default(),
            world,
            [2.0, 2.0, 0.3],
            goal,
            Propagation::default(),
        )
        .unwrap()
    }

    #[test]
    fn the_indexed_baseline_grows_the_same_tree_as_the_scan() {
        let p = problem();
        for seed in [1, 2] {
            let mut slots_a = vec![DubinsNode::EMPTY; 1200];
            let mut tree_a = Tree::new(&mut slots_a);
            let mut st = Storage::new(1200, DEFAULT_BUCKET);
            let mut indexed =
                EuclideanSelector::new(p.system(), EuclideanScorer, st.get()).unwrap();
            let ra = Rrt::default().solve(
                &p,
                &mut tree_a,
                &mut indexed,
                &mut Rng::seed(seed),
                &mut IterationLimit(50_000),
            );
            let mut slots_b = vec![DubinsNode::EMPTY; 1200];
            let mut tree_b = Tree::new(&mut slots_b);
            let rb = Rrt::default().solve(
                &p,
                &mut tree_b,
                &mut EuclideanScan::default(),
                &mut Rng::seed(seed),
                &mut IterationLimit(50_000),
            );
            assert_eq!(ra, rb);
            assert_eq!(ra.status, Status::TreeFull);
            assert_eq!(tree_digest(&tree_a), tree_digest(&tree_b));
            assert_eq!(indexed.fallbacks, 0);
            assert!(
                indexed.scored < indexed.queries * 20,
                "{} / {}",
                indexed.scored,
                indexed.queries
            );
        }
    }

    type Case = (X, f32, Rule, bool, f32);

    fn queries(rng: &mut Rng, p: &Problem<'_, DubinsCar>, max_cost: f32) -> Vec<Case> {
        let mut v = Vec::new();
        for i in 0..48 {
            let mut target = p.sample_target(0.1, rng);
            if i % 5 == 0 {
                target[2] += 2.0 * PI; // unwrapped angles are fine too
            }
            let rule = match i % 4 {
                0 => Rule::Nearest,
                1 => Rule::Weighted {
                    distance: rng.range(0.2, 1.0),
                    cost: rng.range(0.0, 1.0),
                },
                2 => Rule::StateCost {
                    cost_weight: rng.range(0.0, 2.0),
                },
                _ => Rule::BestInBall {
                    radius: rng.range(0.0, 3.0),
                },
            };
            let filtered = (i / 4) % 2 == 1;
            let cost_below = if filtered && rng.chance(0.7) {
                rng.range(0.0, max_cost)
            } else {
                f32::INFINITY
            };
            v.push((target, rng.range(0.0, max_cost), rule, filtered, cost_below));
        }
        v
    }

    /// The query of a test case.
    fn query_of(c: &Case) -> Query<'_, X> {
        let (target, target_cost, rule, active_only, cost_below) = c;
        Query {
            target,
            target_cost: *target_cost,
            rule: *rule,
            active_only: *active_only,
            cost_below: *cost_below,
        }
    }

    fn check_equal<Sc: TransitionScorer<DubinsCar> + Clone>(
        p: &Problem<'_, DubinsCar>,
        tree: &TreeOf<'_, DubinsCar>,
        scorer: Sc,
        rng: &mut Rng,
    ) -> (u64, u64) {
        let cap = tree.capacity();
        let mut st = Storage::new(cap, DEFAULT_BUCKET);
        let mut lists = Lists::new(cap, DEFAULT_BUCKET, 2 * cap);
        let mut data = Data::new(2 * cap);
        // Every other check keeps the nodes' prepared quantities beside
        // them; the others prepare as they go. Both must equal the scan.
        let mut prepared = vec![[0.0f32; 4]; cap];
        let keep = rng.chance(0.5);
        let mut sel = if keep {
            IndexedSelector::with_prepared(p.system(), scorer.clone(), st.get(), &mut prepared)
                .unwrap()
        } else {
            IndexedSelector::new(p.system(), scorer.clone(), st.get()).unwrap()
        };
        // Half the checks read contiguous copies of the leaf lists, half
        // of those the nodes' data beside them (filled by the first query
        // that opens a leaf, read by the later ones, whatever their
        // filters).
        if rng.chance(0.5) {
            sel.index_mut().keep_leaf_lists(lists.get());
            if rng.chance(0.5) {
                sel.keep_leaf_data(data.get()).unwrap();
            }
        }
        for (id, _) in tree.iter() {
            sel.inserted(p.system(), tree, id).unwrap();
        }
        let max_cost = tree.iter().map(|(_, n)| n.cost).fold(0.0, f32::max);
        let mut scan_scorer = scorer;
        let mut scanned = 0u64;
        for case in queries(rng, p, max_cost) {
            let q = query_of(&case);
            let (want, n) = scan(&mut scan_scorer, p.system(), tree, &q);
            scanned += n as u64;
            let got = sel.select(p.system(), tree, &q);
            assert_eq!(got, want, "{} {:?}", sel.name(), q);
        }
        assert_eq!(sel.fallbacks, 0);
        (sel.scored, scanned)
    }

    fn all_scorers(p: &Problem<'_, DubinsCar>, tree: &TreeOf<'_, DubinsCar>, rng: &mut Rng) {
        let (e, es) = check_equal(p, tree, EuclideanScorer, rng);
        let (x, xs) = check_equal(p, tree, ExactDubinsScorer::default(), rng);
        let (l, ls) = check_equal(p, tree, LearnedLike, rng);
        let (b, bs) = check_equal(p, tree, crate::select::bound::BoundScorer, rng);
        // The bounded search must actually be bounded (a loose sanity check).
        assert!(
            e * 4 < es && x * 2 < xs && l * 2 < ls && b * 4 < bs,
            "{e}/{es} {x}/{xs} {l}/{ls} {b}/{bs}"
        );
        #[cfg(feature = "embedded-weights")]
        {
            // The embedded network, for a few batch sizes: same answers.
            let mlp = crate::nn::embedded::dubins().unwrap();
            let mut learned = crate::select::learned::LearnedScorer::new::<DubinsCar>(mlp).unwrap();
            for batch in [1, 4, 32] {
                learned.batch = batch;
                let (n, ns) = check_equal(p, tree, learned.clone(), rng);
                assert!(n * 2 < ns, "learned, batch {batch}: {n}/{ns}");
            }
            // Excess weights below and above 1 keep every score at or
            // above its bound: the search stays the scan.
            for w in [0.0, 0.1, 2.5] {
                learned.batch = 2;
                learned.set_excess_weight(w).unwrap();
                let (n, ns) = check_equal(p, tree, learned.clone(), rng);
                assert!(n * 2 < ns, "learned, excess weight {w}: {n}/{ns}");
            }
        }
    }

    #[test]
    fn bounded_search_equals_full_scan_on_rrt_trees_under_churn() {
        let p = problem();
        for seed in [3u64, 4] {
            let mut rng = Rng::seed(seed);
            let mut slots = vec![DubinsNode::EMPTY; 1500];
            let mut tree = full_tree(seed, &mut slots);
            // Some inactive nodes for the active-only filter.
            let ids: Vec<NodeId> = tree.iter().map(|(id, _)| id).collect();
            for &id in &ids {
                if rng.chance(0.3) {
                    tree.set_active(id, false).unwrap();
                }
            }
            all_scorers(&p, &tree, &mut rng);

            // Churn: drop random leaves, then grow new nodes into the freed ids
            // (`check_equal` indexes the churned tree afresh).
            for _ in 0..600 {
                let ids: Vec<NodeId> = tree
                    .iter()
                    .filter(|(_, n)| n.children() == 0 && n.parent().is_some())
                    .map(|(id, _)| id)
                    .collect();
                let id = ids[rng.below(ids.len() as u32) as usize];
                tree.remove_leaf(id).unwrap();
            }
            for _ in 0..400 {
                let ids: Vec<NodeId> = tree.iter().map(|(id, _)| id).collect();
                let parent = ids[rng.below(ids.len() as u32) as usize];
                let from = tree.get(parent).unwrap().state;
                if let Some(e) = p.extend_random(&from, &mut rng) {
                    tree.add_child(parent, e.state, e.control, e.duration)
                        .unwrap();
                }
            }
            all_scorers(&p, &tree, &mut rng);
        }
    }

    /// An exact selector over buckets of 4 with leaf lists and leaf data,
    /// kept in step with `tree` through the hooks, and the tree's root
    /// (planted and inserted).
    fn hooked_selector<'s>(
        p: &Problem<'_, DubinsCar>,
        tree: &mut Tree<'_, X, [f32; 2]>,
        st: &'s mut Storage,
        lists: &'s mut Lists,
        data: &'s mut Data,
    ) -> (IndexedSelector<'s, X, ExactDubinsScorer>, NodeId) {
        let mut sel =
            IndexedSelector::with_bucket(p.system(), ExactDubinsScorer::default(), st.get(), 4)
                .unwrap();
        sel.index_mut().keep_leaf_lists(lists.get());
        sel.keep_leaf_data(data.get()).unwrap();
        let root = tree.add_root(*p.start()).unwrap();
        sel.inserted(p.system(), tree, root).unwrap();
        (sel, root)
    }

    /// A random extension of `near` added to `tree` and inserted into
    /// `sel`; `None` if the extension failed.
    fn grow_child(
        p: &Problem<'_, DubinsCar>,
        tree: &mut Tree<'_, X, [f32; 2]>,
        sel: &mut IndexedSelector<'_, X, ExactDubinsScorer>,
        near: NodeId,
        rng: &mut Rng,
    ) -> Option<NodeId> {
        let from = tree.get(near)?.state;
        let e = p.extend_random(&from, rng)?;
        let id = tree
            .add_child(near, e.state, e.control, e.duration)
            .unwrap();
        sel.inserted(p.system(), tree, id).unwrap();
        Some(id)
    }

    #[test]
    fn hooks_keep_the_index_in_step_through_removals_and_id_reuse() {
        let p = problem();
        let mut rng = Rng::seed(8);
        let mut slots = vec![DubinsNode::EMPTY; 900];
        let mut tree = Tree::new(&mut slots);
        let mut st = Storage::new(900, 4);
        // Contiguous leaf lists in a slab far too short for all of them, so
        // that it starts over again and again, with the nodes' data beside
        // them (a slot filled by one query is read by the next only if its
        // leaf has not changed: a stale slot would give a wrong answer).
        let mut lists = Lists::new(900, 4, 64);
        let mut data = Data::new(64);
        let (mut sel, _) = hooked_selector(&p, &mut tree, &mut st, &mut lists, &mut data);
        let mut scorer = ExactDubinsScorer::default();
        let mut freed = vec![false; 900];
        let mut reused = 0;
        for step in 0..6000 {
            if rng.chance(0.35) && tree.len() > 1 {
                // Remove a random leaf, notifying the selector first.
                let leaves: Vec<NodeId> = tree
                    .iter()
                    .filter(|(_, n)| n.children() == 0 && n.parent().is_some())
                    .map(|(id, _)| id)
                    .collect();
                let id = leaves[rng.below(leaves.len() as u32) as usize];
                sel.removed(p.system(), &tree, id);
                tree.remove_leaf(id).unwrap();
                freed[id.index()] = true;
            } else if !tree.is_full() {
                let target = p.sample_target(0.0, &mut rng);
                let q = Query::nearest(&target);
                let near = sel.select(p.system(), &tree, &q).unwrap();
                assert_eq!(
                    Some(near),
                    scan(&mut scorer, p.system(), &tree, &q).0,
                    "step {step}"
                );
                if let Some(id) = grow_child(&p, &mut tree, &mut sel, near, &mut rng) {
                    if freed[id.index()] {
                        reused += 1;
                    }
                }
            }
            assert_eq!(sel.index().len(), tree.len());
        }
        assert_eq!(sel.fallbacks, 0);
        assert!(reused > 500, "ids were reused: {reused}");
    }

    #[test]
    fn inactive_nodes_left_out_of_the_index_keep_answers_exact() {
        let p = problem();
        let mut rng = Rng::seed(21);
        let mut slots = vec![DubinsNode::EMPTY; 900];
        let mut tree = Tree::new(&mut slots);
        let mut st = Storage::new(900, 4);
        let mut lists = Lists::new(900, 4, 256);
        let mut data = Data::new(256);
        let (mut sel, root) = hooked_selector(&p, &mut tree, &mut st, &mut lists, &mut data);
        let mut scorer = ExactDubinsScorer::default();
        let pick =
            |tree: &Tree<'_, X, [f32; 2]>, rng: &mut Rng, f: &dyn Fn(&DubinsNode) -> bool| {
                let ids: Vec<NodeId> = tree
                    .iter()
                    .filter(|(id, n)| *id != root && f(n))
                    .map(|(id, _)| id)
                    .collect();
                (!ids.is_empty()).then(|| ids[rng.below(ids.len() as u32) as usize])
            };
        let (mut whole_tree_queries, mut dropped_seen) = (0u64, 0u32);
        for step in 0..5000 {
            let r = rng.unit();
            if r < 0.12 {
                // Marked inactive, the selector told.
                if let Some(id) = pick(&tree, &mut rng, &|n| n.is_active()) {
                    tree.set_active(id, false).unwrap();
                    sel.deactivated(p.system(), &tree, id);
                }
            } else if r < 0.16 {
                if let Some(id) = pick(&tree, &mut rng, &|n| !n.is_active()) {
                    tree.set_active(id, true).unwrap();
                    sel.reactivated(p.system(), &tree, id);
                }
            } else if r < 0.36 {
                // A leaf removed, active or not.
                if let Some(id) = pick(&tree, &mut rng, &|n| n.children() == 0) {
                    sel.removed(p.system(), &tree, id);
                    tree.remove_leaf(id).unwrap();
                }
            } else if !tree.is_full() {
                let target = p.sample_target(0.0, &mut rng);
                let mut q = Query::nearest(&target);
                if rng.chance(0.2) {
                    // Over the whole tree: inactive nodes count too.
                    if sel.dropped > 0 {
                        whole_tree_queries += 1;
                    }
                    let got = sel.select(p.system(), &tree, &q);
                    assert_eq!(
                        got,
                        scan(&mut scorer, p.system(), &tree, &q).0,
                        "step {step}"
                    );
                }
                q.active_only = true;
                let Some(near) = sel.select(p.system(), &tree, &q) else {
                    continue;
                };
                assert_eq!(
                    Some(near),
                    scan(&mut scorer, p.system(), &tree, &q).0,
                    "step {step}"
                );
                grow_child(&p, &mut tree, &mut sel, near, &mut rng);
            }
            // Every inactive node is out of the index, every active one in.
            assert_eq!(sel.dropped as usize, tree.inactive_len(), "step {step}");
            assert_eq!(sel.index().len(), tree.len() - tree.inactive_len());
            dropped_seen = dropped_seen.max(sel.dropped);
        }
        assert!(dropped_seen > 20, "inactive nodes: {dropped_seen}");
        assert!(whole_tree_queries > 100, "{whole_tree_queries}");
        // Only the queries over the whole tree fell back to a scan.
        assert_eq!(sel.fallbacks, whole_tree_queries);
    }

    /// An RRT tree of 1 500 nodes (full arena) for the approximate modes.
    fn full_tree(seed: u64, slots: &mut [DubinsNode]) -> Tree<'_, X, [f32; 2]> {
        let p = problem();
        let mut tree = Tree::new(slots);
        let r = Rrt::default().solve(
            &p,
            &mut tree,
            &mut ScanSelector::new(EuclideanScorer),
            &mut Rng::seed(seed),
            &mut IterationLimit(20_000),
        );
        assert_eq!(r.status, Status::TreeFull);
        tree
    }

    /// The query set over a grown tree: [`queries`] up to its largest cost.
    fn queries_over(
        p: &Problem<'_, DubinsCar>,
        tree: &TreeOf<'_, DubinsCar>,
        seed: u64,
    ) -> Vec<Case> {
        let max_cost = tree.iter().map(|(_, n)| n.cost).fold(0.0, f32::max);
        queries(&mut Rng::seed(seed), p, max_cost)
    }

    /// A learned-like selector in `mode` holding every node of `tree`.
    fn filled<'s>(
        st: &'s mut Storage,
        p: &Problem<'_, DubinsCar>,
        tree: &TreeOf<'_, DubinsCar>,
        mode: Approximation,
    ) -> IndexedSelector<'s, X, LearnedLike> {
        let mut sel = IndexedSelector::new(p.system(), LearnedLike, st.get()).unwrap();
        sel.approximate(mode);
        for (id, _) in tree.iter() {
            sel.inserted(p.system(), tree, id).unwrap();
        }
        sel
    }

    /// The rule's value of node `id` (not for best-in-ball).
    fn value(
        p: &Problem<'_, DubinsCar>,
        tree: &TreeOf<'_, DubinsCar>,
        q: &Query<'_, X>,
        id: NodeId,
    ) -> f32 {
        let node = tree.get(id).unwrap();
        let mut out = [0.0];
        LearnedLike.score_batch(p.system(), &[node.state], q.target, &mut out);
        let mut c = Choice::new(q);
        c.offer(id, out[0], node.cost);
        c.prune_bound()
    }

    #[test]
    fn lowest_bounds_mode_scores_at_most_k_improves_with_k_and_is_exact_for_large_k() {
        let p = problem();
        let mut slots = vec![DubinsNode::EMPTY; 1500];
        let tree = full_tree(5, &mut slots);
        let cases = queries_over(&p, &tree, 6);
        let ks = [1usize, 2, 5, 8, 13, 40, 5000];
        let mut answers = vec![Vec::new(); ks.len()];
        let mut approximate_differs = 0;
        for (slot, &k) in answers.iter_mut().zip(&ks) {
            let mut st = Storage::new(1500, DEFAULT_BUCKET);
            let mut sel = filled(&mut st, &p, &tree, Approximation::LowestBounds(k));
            assert_eq!(sel.approximation(), Approximation::LowestBounds(k));
            for case in &cases {
                let q = query_of(case);
                let before = sel.scored;
                let got = sel.select(p.system(), &tree, &q);
                assert!(
                    sel.scored - before <= k as u64,
                    "k {k}: {}",
                    sel.scored - before
                );
                let want = scan(&mut LearnedLike, p.system(), &tree, &q).0;
                if k >= 1500 {
                    assert_eq!(got, want, "k {k} {q:?}");
                } else if got != want {
                    approximate_differs += 1;
                }
                slot.push(got);
            }
        }
        // Small limits do change answers (the mode is not vacuous) ...
        assert!(approximate_differs > 0);
        // ... and a larger limit never picks a worse node (its candidates
        // are the lowest bounds in the same order, a longer prefix).
        for (i, case) in cases.iter().enumerate() {
            let q = query_of(case);
            if matches!(q.rule, Rule::BestInBall { .. }) {
                continue;
            }
            let values: Vec<Option<f32>> = answers
                .iter()
                .map(|a| a[i].map(|id| value(&p, &tree, &q, id)))
                .collect();
            for w in values.windows(2) {
                if let (Some(a), Some(b)) = (w[0], w[1]) {
                    assert!(b <= a * (1.0 + 1e-5), "query {i}: {values:?}");
                }
            }
        }
    }

    #[test]
    fn within_mode_is_within_its_factor_scores_fewer_and_is_exact_at_zero() {
        let p = problem();
        let mut slots = vec![DubinsNode::EMPTY; 1500];
        let tree = full_tree(11, &mut slots);
        let cases = queries_over(&p, &tree, 12);
        let mut scored = Vec::new();
        let mut differs = 0;
        for pct in [0u16, 10, 50] {
            let mut st = Storage::new(1500, DEFAULT_BUCKET);
            let mut sel = filled(&mut st, &p, &tree, Approximation::Within(pct));
            assert_eq!(sel.approximation(), Approximation::Within(pct));
            for case in &cases {
                let q = query_of(case);
                let got = sel.select(p.system(), &tree, &q);
                let want = scan(&mut LearnedLike, p.system(), &tree, &q).0;
                if pct == 0 || matches!(q.rule, Rule::BestInBall { .. }) {
                    // No slack, or a rule the mode leaves exact.
                    assert_eq!(got, want, "{pct} % {q:?}");
                    continue;
                }
                let (Some(g), Some(w)) = (got, want) else {
                    assert_eq!(got, want, "{pct} % {q:?}");
                    continue;
                };
                let (vg, vw) = (value(&p, &tree, &q, g), value(&p, &tree, &q, w));
                let factor = 1.0 + f32::from(pct) / 100.0;
                assert!(vg <= vw * factor * (1.0 + 1e-5), "{pct} %: {vg} vs {vw}");
                differs += usize::from(g != w);
            }
            scored.push(sel.scored);
        }
        // The slack is used: answers change and fewer nodes are scored.
        assert!(differs > 0);
        assert!(scored[1] < scored[0] && scored[2] < scored[1], "{scored:?}");
        assert!((Approximation::Within(25).stop_factor() - 0.8).abs() < 1e-6);
        assert_eq!(Approximation::LowestBounds(3).stop_factor(), 1.0);
    }

    #[test]
    fn nearest_metric_mode_is_the_best_of_the_k_metric_nearest() {
        let p = problem();
        let mut slots = vec![DubinsNode::EMPTY; 1500];
        let tree = full_tree(7, &mut slots);
        let metric = Metric::of(p.system());
        let mut rng = Rng::seed(9);
        let max_cost = tree.iter().map(|(_, n)| n.cost).fold(0.0, f32::max);
        for k in [1usize, 8, 32, 1000] {
            let mut st = Storage::new(1500, DEFAULT_BUCKET);
            let mut sel = IndexedSelector::new(p.system(), LearnedLike, st.get()).unwrap();
            sel.approximate(Approximation::NearestMetric(k));
            let k = k.min(BATCH);
            assert_eq!(sel.approximation(), Approximation::NearestMetric(k));
            for (id, _) in tree.iter() {
                sel.inserted(p.system(), &tree, id).unwrap();
            }
            for case in queries(&mut rng, &p, max_cost) {
                let q = query_of(&case);
                let target = case.0;
                // Reference: sort the admitted nodes by (distance, id), keep
                // k, and let the rule choose among them.
                let mut near: Vec<(f32, NodeId)> = tree
                    .iter()
                    .filter(|(_, n)| q.admits(n.is_active(), n.cost))
                    .map(|(id, n)| (metric.distance(&n.state, &target), id))
                    .collect();
                near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                near.truncate(k);
                let mut choice = Choice::new(&q);
                for &(_, id) in &near {
                    let node = tree.get(id).unwrap();
                    let mut out = [0.0];
                    LearnedLike.score_batch(p.system(), &[node.state], &target, &mut out);
                    choice.offer(id, out[0], node.cost);
                }
                assert_eq!(
                    sel.select(p.system(), &tree, &q),
                    choice.finish(),
                    "k {k} {q:?}"
                );
            }
        }
    }

    #[test]
    fn a_shadowed_run_is_the_reference_run_and_measures_the_shadow() {
        use crate::select::shadow::Shadow;
        let p = problem();
        let run = |shadow: Option<Approximation>| {
            let mut slots = vec![DubinsNode::EMPTY; 1200];
            let mut tree = Tree::new(&mut slots);
            let (mut a, mut b) = (
                Storage::new(1200, DEFAULT_BUCKET),
                Storage::new(1200, DEFAULT_BUCKET),
            );
            let scorer = ExactDubinsScorer::default();
            let reference = IndexedSelector::new(p.system(), scorer, a.get()).unwrap();
            let mut limit = Rng::seed(1);
            let mut clock = IterationLimit(3_000);
            match shadow {
                None => {
                    let mut sel = reference;
                    let r = Rrt::default().solve(&p, &mut tree, &mut sel, &mut limit, &mut clock);
                    (r, tree_digest(&tree), None, sel.queries)
                }
                Some(mode) => {
                    let mut copy = IndexedSelector::new(p.system(), scorer, b.get()).unwrap();
                    copy.approximate(mode);
                    let mut sel = Shadow::new(reference, copy, scorer);
                    let r = Rrt::default().solve(&p, &mut tree, &mut sel, &mut limit, &mut clock);
                    (
                        r,
                        tree_digest(&tree),
                        Some(sel.stats),
                        sel.reference.queries,
                    )
                }
            }
        };
        let (r0, d0, _, q0) = run(None);
        let (r1, d1, same, q1) = run(Some(Approximation::Exact));
        let (r2, d2, rough, q2) = run(Some(Approximation::LowestBounds(1)));
        assert_eq!((r0, d0, q0), (r1, d1, q1));
        assert_eq!((r0, d0, q0), (r2, d2, q2));
        let (same, rough) = (same.unwrap(), rough.unwrap());
        assert_eq!(same.queries, q0);
        assert_eq!((same.same_node, same.worse, same.ratio_max), (q0, 0, 1.0));
        assert_eq!(rough.queries, q0);
        // The judge is the reference's own scorer, so the shadow can only
        // lose, and with one candidate it does, sometimes.
        assert!(rough.same_node < q0 && rough.worse > 0, "{rough:?}");
        assert!(
            rough.mean_ratio() > 1.0 && rough.ratio_max > 1.0,
            "{rough:?}"
        );
        assert!(rough.agreement() > 0.0 && rough.agreement() < 1.0);
    }
}
