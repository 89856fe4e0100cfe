//! Node selection: the seam where L4KDE plugs into every planner.
//!
//! Each tree planner asks, once per iteration, "which node should I expand
//! toward this sample?". The planners differ only in how they combine a
//! *transition score* `d(node, sample)` with a node's cost-to-come; that
//! combination is a [`Rule`]:
//!
//! | planner      | rule                                               |
//! |--------------|----------------------------------------------------|
//! | RRT          | [`Rule::Nearest`]: `argmin d`                      |
//! | Anytime-RRT  | [`Rule::Weighted`]: `argmin a·d + b·c(node)`       |
//! | AO-RRT       | [`Rule::StateCost`]: `argmin d + w·max(c_node − c_sample, 0)` |
//! | SST          | [`Rule::BestInBall`]: lowest cost with `d ≤ δ_BN`, else nearest |
//!
//! A [`NodeSelector`] answers such a [`Query`]. What `d` *is* is the
//! selector's business: the Euclidean baseline uses the system's weighted
//! metric, L4KDE's learned selector a network's predicted obstacle-free
//! transition cost. Selectors score candidates through a
//! [`TransitionScorer`], which takes a whole *batch* of start states so that
//! a network can evaluate many candidates at once.
//!
//! The rule logic lives in one place, [`Choice`], which both the full scan
//! and the bounded best-first search feed: it also tells a search when no
//! remaining candidate can win ([`Choice::prune_bound`]).

pub mod bound;
pub mod euclidean;
pub mod exact;
pub mod indexed;
pub mod learned;
pub mod shadow;

use crate::system::{Prepared, PreparedState, System};
use crate::tree::{NodeId, Tree};

/// The methods every scorer of durations that reads prepared states shares,
/// for its `impl TransitionScorer<$system>` block:
/// [`TransitionScorer::scores_time`] and [`TransitionScorer::prepares`] are
/// `true`, and [`TransitionScorer::score_batch`] prepares each state and
/// the target, then calls [`TransitionScorer::score_prepared`]
/// ([`score_batch_prepared`]), so that a scan and a bounded search score
/// with the same bits. The learned, exact and bound scorers.
macro_rules! prepared_time_scorer {
    ($system:ty) => {
        fn scores_time(&self) -> bool {
            true
        }

        fn score_batch(
            &mut self,
            system: &$system,
            from: &[<$system as $crate::system::System>::State],
            to: &<$system as $crate::system::System>::State,
            out: &mut [f32],
        ) {
            $crate::select::score_batch_prepared(self, system, from, to, out);
        }

        fn prepares(&self) -> bool {
            true
        }
    };
}
pub(crate) use prepared_time_scorer;

/// The bound methods of a [`TransitionScorer`] whose bounds are its
/// system's time lower bounds, for the `impl<S: System> TransitionScorer<S>`
/// block of such a scorer: [`TransitionScorer::lower_bound`] and its
/// prepared and batched forms are [`System::time_lower_bound`]'s,
/// [`TransitionScorer::refines`] and [`TransitionScorer::refine_bounds`]
/// are [`System::refines_bounds`] and [`System::refine_time_lower_bounds`],
/// and the cell bounds are [`System::time_lower_bound_box`]'s (never above
/// the bound of a state in the box, hence never above its score when the
/// score is clamped to the bound). The learned and the bound scorers.
macro_rules! system_time_bounds {
    () => {
        fn lower_bound(&self, system: &S, from: &S::State, to: &S::State) -> f32 {
            system.time_lower_bound(from, to)
        }

        fn lower_bound_prepared(
            &self,
            system: &S,
            from: &S::State,
            prepared: &$crate::system::Prepared,
            to: &$crate::system::PreparedState<S::State>,
        ) -> f32 {
            system.time_lower_bound_prepared(from, prepared, &to.state, &to.prepared)
        }

        fn lower_bounds_prepared(
            &self,
            system: &S,
            from: &[S::State],
            prepared: &[$crate::system::Prepared],
            to: &$crate::system::PreparedState<S::State>,
            out: &mut [f32],
            limit: f32,
        ) {
            system.time_lower_bounds_prepared(from, prepared, &to.state, &to.prepared, out, limit);
        }

        fn refines(&self, system: &S) -> bool {
            system.refines_bounds()
        }

        fn refine_bounds(
            &self,
            system: &S,
            from: &[S::State],
            prepared: &[$crate::system::Prepared],
            to: &$crate::system::PreparedState<S::State>,
            bounds: &mut [f32],
            limit: f32,
        ) {
            system.refine_time_lower_bounds(from, prepared, &to.state, &to.prepared, bounds, limit);
        }

        fn lower_bound_box(&self, system: &S, lo: &S::State, hi: &S::State, to: &S::State) -> f32 {
            system.time_lower_bound_box(lo, hi, to)
        }

        fn lower_bound_box_prepared(
            &self,
            system: &S,
            lo: &S::State,
            hi: &S::State,
            to: &$crate::system::PreparedState<S::State>,
        ) -> f32 {
            system.time_lower_bound_box_prepared(lo, hi, &to.state, &to.prepared)
        }

        fn lower_bound_boxes_prepared<const N: usize>(
            &self,
            system: &S,
            lo: [&S::State; N],
            hi: [&S::State; N],
            to: &$crate::system::PreparedState<S::State>,
        ) -> [f32; N] {
            system.time_lower_bound_boxes_prepared(lo, hi, &to.state, &to.prepared)
        }
    };
}
pub(crate) use system_time_bounds;

/// Each `out[i]`: the system's time lower bound from `from[i]` (prepared
/// `prepared[i]`) to `to`, raised where the system has a tighter one
/// ([`System::refine_time_lower_bounds`]), both exact (no limit): the
/// clamp of the learned and exact scores, and the bound selector's score.
#[inline]
pub(crate) fn raised_time_bounds<S: System>(
    system: &S,
    from: &[S::State],
    prepared: &[Prepared],
    to: &PreparedState<S::State>,
    out: &mut [f32],
) {
    let (t, pt) = (&to.state, &to.prepared);
    system.time_lower_bounds_prepared(from, prepared, t, pt, out, f32::INFINITY);
    system.refine_time_lower_bounds(from, prepared, t, pt, out, f32::INFINITY);
}

/// The tree type of a system.
pub type TreeOf<'s, S> = Tree<'s, <S as System>::State, <S as System>::Control>;

/// How a planner combines transition score and cost-to-come.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// The node with the lowest score.
    Nearest,
    /// The node with the lowest `distance · score + cost · c(node)`.
    Weighted {
        /// Weight of the transition score.
        distance: f32,
        /// Weight of the cost-to-come.
        cost: f32,
    },
    /// The node with the lowest `score + cost_weight · max(c(node) − c_target, 0)`
    /// (AO-RRT's state-cost metric).
    StateCost {
        /// Weight of the cost excess.
        cost_weight: f32,
    },
    /// Among nodes with `score ≤ radius` the one with the lowest cost-to-come;
    /// if there is none, the nearest node (SST's best-near selection).
    BestInBall {
        /// The selection radius δ_BN, in score units.
        radius: f32,
    },
}

impl Rule {
    /// Whether the rule's value depends on the nodes' cost-to-come (a
    /// positive cost weight): AO-RRT's and Anytime-RRT's rules once they
    /// have a solution, not before.
    pub fn weighs_cost(&self) -> bool {
        match *self {
            Rule::Weighted { cost, .. } => cost > 0.0,
            Rule::StateCost { cost_weight } => cost_weight > 0.0,
            Rule::Nearest | Rule::BestInBall { .. } => false,
        }
    }
}

/// One selection request.
#[derive(Clone, Copy, Debug)]
pub struct Query<'a, X> {
    /// The sample to expand toward.
    pub target: &'a X,
    /// The sample's cost coordinate (AO-RRT); 0 otherwise.
    pub target_cost: f32,
    /// How to combine score and cost.
    pub rule: Rule,
    /// Skip inactive nodes (SST).
    pub active_only: bool,
    /// Skip nodes whose cost-to-come is not below this bound (Anytime-RRT, AO-RRT).
    pub cost_below: f32,
}

impl<'a, X> Query<'a, X> {
    /// Plain nearest-node query.
    pub fn nearest(target: &'a X) -> Self {
        Query {
            target,
            target_cost: 0.0,
            rule: Rule::Nearest,
            active_only: false,
            cost_below: f32::INFINITY,
        }
    }

    /// `true` when a node passes the query's filters.
    #[inline]
    pub fn admits(&self, active: bool, cost: f32) -> bool {
        (active || !self.active_only) && cost < self.cost_below
    }
}

/// Scores the cost of reaching a target from each of a batch of states.
///
/// ## Prepared states
///
/// A scorer that evaluates many pairs against one target may want
/// quantities of each state computed once rather than per pair (for the
/// car, the cosine and sine of its heading): [`System::prepare`]. If
/// [`TransitionScorer::prepares`] says so, the indexed selector keeps the
/// prepared quantities of every node beside it and prepares each query's
/// target once, and calls the `_prepared` methods. Those must return
/// *exactly* what the plain methods return for the same states (a scan
/// calls the plain ones; the two must agree bit for bit, which the
/// selectors' equality tests check); the defaults forward to the plain
/// methods, ignoring the prepared quantities.
pub trait TransitionScorer<S: System> {
    /// Short name (`"euclidean"`, `"learned"`, `"exact"`).
    fn name(&self) -> &'static str;

    /// Whether the scores are durations in seconds (a learned or exact
    /// transition cost) rather than baseline-metric distances: the units
    /// of the radii that rules such as [`Rule::BestInBall`] compare scores
    /// with. The default is `false`.
    fn scores_time(&self) -> bool {
        false
    }

    /// `out[i]` ← score of going from `from[i]` to `to`. `out.len() == from.len()`.
    fn score_batch(&mut self, system: &S, from: &[S::State], to: &S::State, out: &mut [f32]);

    /// A cheap value never above the score of `from → to`, used to prune a
    /// search. The default, 0, never prunes.
    fn lower_bound(&self, _system: &S, _from: &S::State, _to: &S::State) -> f32 {
        0.0
    }

    /// Whether the `_prepared` methods read the prepared quantities (see
    /// the trait docs). When `false` (the default), callers may pass
    /// anything for them, and the indexed selector does not compute them.
    fn prepares(&self) -> bool {
        false
    }

    /// [`TransitionScorer::score_batch`] with `prepared[i] =
    /// system.prepare(&from[i])` and a prepared target: the same bits.
    fn score_prepared(
        &mut self,
        system: &S,
        from: &[S::State],
        _prepared: &[Prepared],
        to: &PreparedState<S::State>,
        out: &mut [f32],
    ) {
        self.score_batch(system, from, &to.state, out)
    }

    /// Whether [`TransitionScorer::refine_bounds`] raises bounds (the
    /// default refines nothing).
    fn refines(&self, _system: &S) -> bool {
        false
    }

    /// Raises each `bounds[i]`, the [`TransitionScorer::lower_bounds_prepared`]
    /// of `from[i]`, to a tighter lower bound of its score that costs more
    /// (for example [`System::refine_time_lower_bounds`]): what a bounded
    /// search computes only for the candidates it is about to score, to
    /// skip those that cannot win. Only the raised bounds at most `limit`
    /// are needed: those get exactly their bits (the same for the same
    /// inputs), every other one some value `> limit` (`f32::INFINITY`:
    /// every bound exact). The default leaves the bounds as they are.
    fn refine_bounds(
        &self,
        _system: &S,
        _from: &[S::State],
        _prepared: &[Prepared],
        _to: &PreparedState<S::State>,
        _bounds: &mut [f32],
        _limit: f32,
    ) {
    }

    /// [`TransitionScorer::score_prepared`] of candidates whose
    /// [`TransitionScorer::lower_bounds_prepared`], raised by
    /// [`TransitionScorer::refine_bounds`], the caller already
    /// computed: on entry `scores[i]` holds that bound of `from[i]` (its
    /// bits, or `−∞` where it was NaN), on return the score. A scorer
    /// whose score is clamped to the bound reuses it instead of computing
    /// it again; the bits are [`TransitionScorer::score_prepared`]'s. The
    /// default ignores the bounds.
    fn score_prepared_bounded(
        &mut self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        scores: &mut [f32],
    ) {
        self.score_prepared(system, from, prepared, to, scores)
    }

    /// [`TransitionScorer::lower_bound`] with `prepared =
    /// system.prepare(from)` and a prepared target: the same bits.
    fn lower_bound_prepared(
        &self,
        system: &S,
        from: &S::State,
        _prepared: &Prepared,
        to: &PreparedState<S::State>,
    ) -> f32 {
        self.lower_bound(system, from, &to.state)
    }

    /// [`TransitionScorer::lower_bound_prepared`] of each `from[i]` into
    /// `out[i]` (below the shortest slice): the same bits, computed
    /// together where that is faster, except that a bound above `limit`
    /// may be any lower bound above `limit` (the contract of
    /// [`System::time_lower_bounds_prepared`]; `f32::INFINITY`: all
    /// exact). The default calls the single form.
    fn lower_bounds_prepared(
        &self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        out: &mut [f32],
        _limit: f32,
    ) {
        for ((o, x), p) in out.iter_mut().zip(from).zip(prepared) {
            *o = self.lower_bound_prepared(system, x, p, to);
        }
    }

    /// A value never above the score of `from → to` for *any* `from` whose
    /// canonical coordinates (angles wrapped into `[-π, π)`) lie in the box
    /// `lo ≤ from ≤ hi` (coordinate-wise; angular intervals do not wrap).
    /// The indexed selector uses it to skip whole index cells, so it must
    /// also never exceed [`TransitionScorer::lower_bound`] of a point in the
    /// box. The default, 0, never prunes (the search then scores every node,
    /// still exactly). Scorers of obstacle-free time usually return
    /// [`System::time_lower_bound_box`].
    fn lower_bound_box(&self, _system: &S, _lo: &S::State, _hi: &S::State, _to: &S::State) -> f32 {
        0.0
    }

    /// [`TransitionScorer::lower_bound_box`] with the target's [`Prepared`]
    /// quantities (for scorers that [`prepare`](TransitionScorer::prepares)
    /// states): the same bits. The default ignores them.
    fn lower_bound_box_prepared(
        &self,
        system: &S,
        lo: &S::State,
        hi: &S::State,
        to: &PreparedState<S::State>,
    ) -> f32 {
        self.lower_bound_box(system, lo, hi, &to.state)
    }

    /// [`TransitionScorer::lower_bound_box_prepared`] of `N` cells at once
    /// (an index node's children or grandchildren): the same bits as `N`
    /// calls, which the default makes.
    fn lower_bound_boxes_prepared<const N: usize>(
        &self,
        system: &S,
        lo: [&S::State; N],
        hi: [&S::State; N],
        to: &PreparedState<S::State>,
    ) -> [f32; N] {
        core::array::from_fn(|k| self.lower_bound_box_prepared(system, lo[k], hi[k], to))
    }

    /// How many candidates the bounded search should collect before calling
    /// [`TransitionScorer::score_batch`]. Larger batches amortise a
    /// network's per-call cost; smaller ones let the bound tighten sooner so
    /// that fewer candidates are scored. The answer never depends on it.
    /// Default: [`BATCH`].
    fn batch_hint(&self) -> usize {
        BATCH
    }

    /// Whether the bounded search doubles the batch after each one, from
    /// [`TransitionScorer::batch_hint`] up to [`BATCH`] (a scorer that runs
    /// faster per candidate in large batches), or keeps every batch at the
    /// hint (one whose cost per candidate does not fall beyond it: each
    /// candidate scored then had a bound below the best score so far).
    /// The answer never depends on it. Default: `true`.
    fn batch_grows(&self) -> bool {
        true
    }
}

/// Counts of a selector's work, for reports and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SelectionStats {
    /// Queries answered.
    pub queries: u64,
    /// Candidates scored ([`TransitionScorer::score_batch`] entries).
    pub scored: u64,
}

/// Chooses the node to expand. Planners notify the selector of every node
/// they add or remove, so that a selector may keep an index.
pub trait NodeSelector<S: System> {
    /// Short name for reports.
    fn name(&self) -> &'static str;

    /// The work done so far; zeros for a selector that does not count.
    fn stats(&self) -> SelectionStats {
        SelectionStats::default()
    }

    /// Whether the selector's scores, and so the radii its rules take, are
    /// durations in seconds ([`TransitionScorer::scores_time`]) rather than
    /// baseline-metric distances. The default is `false`.
    fn scores_time(&self) -> bool {
        false
    }

    /// Forgets every node (the planner is about to clear the tree).
    fn clear(&mut self) {}

    /// A node was added to `tree`.
    fn inserted(
        &mut self,
        _system: &S,
        _tree: &TreeOf<'_, S>,
        _id: NodeId,
    ) -> Result<(), SelectorFull> {
        Ok(())
    }

    /// A node is about to be removed from `tree`.
    fn removed(&mut self, _system: &S, _tree: &TreeOf<'_, S>, _id: NodeId) {}

    /// Node `id` of `tree` was just marked inactive, and stays in the tree
    /// (SST's dominated nodes with children, Anytime-RRT's kept path). A
    /// selector may stop looking at it for queries that ask for active
    /// nodes only ([`Query::active_only`]), as long as it still answers
    /// every other query over the whole tree. The default does nothing.
    fn deactivated(&mut self, _system: &S, _tree: &TreeOf<'_, S>, _id: NodeId) {}

    /// Node `id` of `tree` was just marked active again (the undoing of
    /// [`NodeSelector::deactivated`]). A planner that tells a selector of
    /// a deactivation must tell it of the reactivation too: a selector may
    /// otherwise never look at that node again. The default does nothing.
    fn reactivated(&mut self, _system: &S, _tree: &TreeOf<'_, S>, _id: NodeId) {}

    /// The planner's rule now adds the nodes' cost-to-come to the score
    /// with about this weight (AO-RRT after its first solution,
    /// Anytime-RRT as its cost weight grows); 0 when it no longer does. A
    /// selector with an index may then index the cost like a coordinate
    /// (the state-cost space), so that its bounds prune by cost too. The
    /// answers never depend on it. The default does nothing.
    fn weigh_cost(&mut self, _system: &S, _tree: &TreeOf<'_, S>, _weight: f32) {}

    /// The node the query asks for, or `None` when no node passes the filters.
    fn select(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, S::State>,
    ) -> Option<NodeId>;
}

/// The selector's own storage (an index) is full.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SelectorFull;

impl core::fmt::Display for SelectorFull {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("the selector's index is full")
    }
}

impl core::error::Error for SelectorFull {}

/// The running winner of a query under its rule. Ties break toward the
/// lower node id, so every search order gives the same answer.
#[derive(Clone, Copy, Debug)]
pub struct Choice {
    rule: Rule,
    target_cost: f32,
    /// Best `(combined value, id)` (for `BestInBall`: the nearest).
    best: Option<(f32, NodeId)>,
    /// `BestInBall`: lowest `(cost, id)` inside the ball.
    ball: Option<(f32, NodeId)>,
}

#[inline]
fn better(a: (f32, NodeId), b: Option<(f32, NodeId)>) -> bool {
    match b {
        None => true,
        Some(b) => a.0 < b.0 || (a.0 == b.0 && a.1 < b.1),
    }
}

impl Choice {
    /// An empty choice for a query.
    pub fn new<X>(query: &Query<'_, X>) -> Self {
        Choice {
            rule: query.rule,
            target_cost: query.target_cost,
            best: None,
            ball: None,
        }
    }

    /// Offers a candidate with its transition score and cost-to-come.
    #[inline]
    pub fn offer(&mut self, id: NodeId, score: f32, cost: f32) {
        let score = if score.is_nan() { f32::INFINITY } else { score };
        let value = match self.rule {
            Rule::Nearest | Rule::BestInBall { .. } => score,
            Rule::Weighted { distance, cost: w } => distance * score + w * cost,
            Rule::StateCost { cost_weight } => {
                score + cost_weight * (cost - self.target_cost).max(0.0)
            }
        };
        if better((value, id), self.best) {
            self.best = Some((value, id));
        }
        if let Rule::BestInBall { radius } = self.rule {
            if score <= radius && better((cost, id), self.ball) {
                self.ball = Some((cost, id));
            }
        }
    }

    /// A lower bound on the rule's value (the quantity [`Choice::offer`]
    /// minimises) of every candidate whose score is at least `score_lb`
    /// and whose cost-to-come is at least `cost_lb`: the rule's formula at
    /// those bounds, since every rule grows with both (its weights are not
    /// negative), and IEEE rounding keeps that order. For
    /// [`Rule::BestInBall`], whose answer depends on the ball, it is the
    /// score bound itself (see [`Choice::prune_bound`]).
    #[inline]
    pub fn value_bound(&self, score_lb: f32, cost_lb: f32) -> f32 {
        match self.rule {
            Rule::Nearest | Rule::BestInBall { .. } => score_lb,
            Rule::Weighted { distance, cost } => distance * score_lb + cost * cost_lb,
            Rule::StateCost { cost_weight } => {
                score_lb + cost_weight * (cost_lb - self.target_cost).max(0.0)
            }
        }
    }

    /// A search visiting candidates in increasing [`Choice::value_bound`]
    /// may stop once that bound exceeds `prune_bound()`: no such candidate
    /// can change the answer. For [`Rule::BestInBall`] the bound is on the
    /// score: the radius once the ball holds a node (a node outside it
    /// cannot win then), else the larger of the radius and the best score.
    pub fn prune_bound(&self) -> f32 {
        let best = self.best.map_or(f32::INFINITY, |b| b.0);
        match self.rule {
            Rule::Nearest | Rule::StateCost { .. } | Rule::Weighted { .. } => best,
            Rule::BestInBall { radius } => {
                if self.ball.is_some() {
                    radius
                } else {
                    best.max(radius)
                }
            }
        }
    }

    /// The winner.
    pub fn finish(&self) -> Option<NodeId> {
        self.ball.or(self.best).map(|b| b.1)
    }
}

/// Candidates scored per batch by the scanning selectors.
pub const BATCH: usize = 32;

/// [`TransitionScorer::score_batch`] for a scorer that
/// [`prepares`](TransitionScorer::prepares) states: prepares the target and
/// each state (16 at a time), then calls
/// [`TransitionScorer::score_prepared`], so that a scan and a bounded
/// search score with the same bits.
pub fn score_batch_prepared<S: System, Sc: TransitionScorer<S> + ?Sized>(
    scorer: &mut Sc,
    system: &S,
    from: &[S::State],
    to: &S::State,
    out: &mut [f32],
) {
    const CHUNK: usize = 16;
    let target = PreparedState::new(system, to);
    let mut prepared = [[0.0; 4]; CHUNK];
    for (xs, os) in from.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
        for (p, x) in prepared.iter_mut().zip(xs) {
            *p = system.prepare(x);
        }
        scorer.score_prepared(system, xs, &prepared[..xs.len()], &target, os);
    }
}

/// Scores every admitted node of the tree, in batches of [`BATCH`].
pub fn scan<S: System, Sc: TransitionScorer<S>>(
    scorer: &mut Sc,
    system: &S,
    tree: &TreeOf<'_, S>,
    query: &Query<'_, S::State>,
) -> (Option<NodeId>, usize) {
    let mut choice = Choice::new(query);
    let mut states = [S::State::default(); BATCH];
    let mut ids = [NodeId(0); BATCH];
    let mut costs = [0.0f32; BATCH];
    let mut scores = [0.0f32; BATCH];
    let mut n = 0;
    let mut scored = 0;
    let mut flush =
        |n: usize, states: &[S::State], ids: &[NodeId], costs: &[f32], choice: &mut Choice| {
            scorer.score_batch(system, &states[..n], query.target, &mut scores[..n]);
            for i in 0..n {
                choice.offer(ids[i], scores[i], costs[i]);
            }
        };
    for (id, node) in tree.iter() {
        if !query.admits(node.is_active(), node.cost) {
            continue;
        }
        states[n] = node.state;
        ids[n] = id;
        costs[n] = node.cost;
        n += 1;
        if n == BATCH {
            flush(n, &states, &ids, &costs, &mut choice);
            scored += n;
            n = 0;
        }
    }
    if n > 0 {
        flush(n, &states, &ids, &costs, &mut choice);
        scored += n;
    }
    (choice.finish(), scored)
}

/// A selector that scans every node with a scorer (no index).
#[derive(Clone, Debug, Default)]
pub struct ScanSelector<Sc> {
    /// The scorer.
    pub scorer: Sc,
    /// Candidates scored so far (for benchmarks).
    pub scored: u64,
    /// Queries answered so far.
    pub queries: u64,
}

impl<Sc> ScanSelector<Sc> {
    /// A scanning selector around `scorer`.
    pub fn new(scorer: Sc) -> Self {
        ScanSelector {
            scorer,
            scored: 0,
            queries: 0,
        }
    }
}

impl<S: System, Sc: TransitionScorer<S>> NodeSelector<S> for ScanSelector<Sc> {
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

    fn select(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, S::State>,
    ) -> Option<NodeId> {
        let (id, scored) = scan(&mut self.scorer, system, tree, query);
        self.scored += scored as u64;
        self.queries += 1;
        id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(rule: Rule) -> Query<'static, [f32; 1]> {
        Query {
            target: &[0.0],
            target_cost: 1.0,
            rule,
            active_only: false,
            cost_below: f32::INFINITY,
        }
    }

    #[test]
    fn only_a_positive_cost_weight_weighs_cost() {
        assert!(!Rule::Nearest.weighs_cost());
        assert!(!Rule::BestInBall { radius: 1.0 }.weighs_cost());
        assert!(!Rule::StateCost { cost_weight: 0.0 }.weighs_cost());
        assert!(Rule::StateCost { cost_weight: 0.5 }.weighs_cost());
        let weighted = |cost| Rule::Weighted {
            distance: 1.0,
            cost,
        };
        assert!(!weighted(0.0).weighs_cost());
        assert!(!weighted(f32::NAN).weighs_cost());
        assert!(weighted(0.1).weighs_cost());
    }

    #[test]
    fn rules_combine_as_documented() {
        // (id, score, cost)
        let cands = [(0, 3.0, 0.0), (1, 1.0, 5.0), (2, 2.0, 1.0), (3, 1.0, 5.0)];
        let run = |rule| {
            let mut c = Choice::new(&q(rule));
            for &(i, s, k) in &cands {
                c.offer(NodeId(i), s, k);
            }
            c.finish().unwrap().0
        };
        assert_eq!(
            run(Rule::Nearest),
            1,
            "tie between 1 and 3 goes to the lower id"
        );
        assert_eq!(
            run(Rule::Weighted {
                distance: 1.0,
                cost: 1.0
            }),
            0
        );
        assert_eq!(run(Rule::StateCost { cost_weight: 1.0 }), 2);
        assert_eq!(run(Rule::BestInBall { radius: 2.5 }), 2);
        assert_eq!(
            run(Rule::BestInBall { radius: 0.5 }),
            1,
            "empty ball falls back to nearest"
        );
    }

    #[test]
    fn filters() {
        let mut query = q(Rule::Nearest);
        query.active_only = true;
        query.cost_below = 2.0;
        assert!(query.admits(true, 1.0));
        assert!(!query.admits(false, 1.0));
        assert!(!query.admits(true, 2.0));
    }
}
