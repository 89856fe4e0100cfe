//! Measuring a selector against a reference on the planner's own queries.
//!
//! An approximate selector (for example an [`IndexedSelector`] in
//! approximate mode, [`IndexedSelector::approximate`]) is only worth
//! its speed if it picks what the exact one picks. The honest place to
//! measure that is the queries a planner really asks, on the trees it
//! really grows: [`Shadow`] is a [`NodeSelector`] that answers every query
//! with its *reference*, asks its *shadow* the same query on the same tree,
//! and counts how often the two agree. The run is the reference's run (the
//! shadow never steers it), so a shadowed run is bit-identical to an
//! unshadowed one with the reference.
//!
//! Where they disagree, a *judge* scorer (the exact Dubins time, or the
//! reference's own scorer for systems without a closed form) prices both
//! picks under the query's rule, and [`ShadowStats`] keeps how much worse
//! the shadow's pick is: the mean and the largest ratio of its value to the
//! reference pick's.
//!
//! [`IndexedSelector`]: super::indexed::IndexedSelector
//! [`IndexedSelector::approximate`]: super::indexed::IndexedSelector::approximate

use super::{
    Choice, NodeSelector, Query, Rule, SelectionStats, SelectorFull, TransitionScorer, TreeOf,
};
use crate::system::System;
use crate::tree::NodeId;

/// What a [`Shadow`] has measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadowStats {
    /// Queries both selectors answered.
    pub queries: u64,
    /// Queries on which both picked the same node.
    pub same_node: u64,
    /// Queries whose two picks the judge priced (all but SST's
    /// best-in-ball rule, whose value is not one number).
    pub priced: u64,
    /// Sum over priced queries of the shadow pick's value over the
    /// reference pick's (1 where they agree).
    pub ratio_sum: f64,
    /// The largest such ratio.
    pub ratio_max: f32,
    /// Priced queries on which the shadow's pick is worse by more than
    /// one part in 10⁴ (a different node of equal value is not worse).
    pub worse: u64,
}

impl ShadowStats {
    /// Fraction of queries on which the two picked the same node (1 when
    /// there were none).
    pub fn agreement(&self) -> f64 {
        if self.queries == 0 {
            1.0
        } else {
            self.same_node as f64 / self.queries as f64
        }
    }

    /// Mean value ratio of the shadow's pick to the reference's (1 when
    /// nothing was priced).
    pub fn mean_ratio(&self) -> f64 {
        if self.priced == 0 {
            1.0
        } else {
            self.ratio_sum / self.priced as f64
        }
    }
}

/// Answers with `reference`, measures `shadow` (see the module docs).
#[derive(Debug)]
pub struct Shadow<R, Sh, J> {
    /// The selector whose answers the planner uses.
    pub reference: R,
    /// The selector measured against it.
    pub shadow: Sh,
    /// Prices both picks where they differ.
    pub judge: J,
    /// What has been measured so far.
    pub stats: ShadowStats,
}

impl<R, Sh, J> Shadow<R, Sh, J> {
    /// A shadowing selector.
    pub fn new(reference: R, shadow: Sh, judge: J) -> Self {
        Shadow {
            reference,
            shadow,
            judge,
            stats: ShadowStats::default(),
        }
    }
}

/// The rule's value of node `id` for `query` under `judge`, or `None` for a
/// rule without a single value (best-in-ball) or a missing node.
fn value_of<S: System, J: TransitionScorer<S>>(
    judge: &mut J,
    system: &S,
    tree: &TreeOf<'_, S>,
    query: &Query<'_, S::State>,
    id: NodeId,
) -> Option<f32> {
    if matches!(query.rule, Rule::BestInBall { .. }) {
        return None;
    }
    let node = tree.get(id)?;
    let mut score = [0.0f32];
    judge.score_batch(
        system,
        core::slice::from_ref(&node.state),
        query.target,
        &mut score,
    );
    let mut choice = Choice::new(query);
    choice.offer(id, score[0], node.cost);
    Some(choice.prune_bound())
}

impl<S, R, Sh, J> NodeSelector<S> for Shadow<R, Sh, J>
where
    S: System,
    R: NodeSelector<S>,
    Sh: NodeSelector<S>,
    J: TransitionScorer<S>,
{
    fn name(&self) -> &'static str {
        self.reference.name()
    }

    fn scores_time(&self) -> bool {
        self.reference.scores_time()
    }

    /// The reference's work (the shadow's is its own, `shadow.stats()`).
    fn stats(&self) -> SelectionStats {
        self.reference.stats()
    }

    fn clear(&mut self) {
        self.reference.clear();
        self.shadow.clear();
    }

    fn inserted(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        id: NodeId,
    ) -> Result<(), SelectorFull> {
        self.reference.inserted(system, tree, id)?;
        self.shadow.inserted(system, tree, id)
    }

    fn removed(&mut self, system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        self.reference.removed(system, tree, id);
        self.shadow.removed(system, tree, id);
    }

    fn deactivated(&mut self, system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        self.reference.deactivated(system, tree, id);
        self.shadow.deactivated(system, tree, id);
    }

    fn reactivated(&mut self, system: &S, tree: &TreeOf<'_, S>, id: NodeId) {
        self.reference.reactivated(system, tree, id);
        self.shadow.reactivated(system, tree, id);
    }

    fn weigh_cost(&mut self, system: &S, tree: &TreeOf<'_, S>, weight: f32) {
        self.reference.weigh_cost(system, tree, weight);
        self.shadow.weigh_cost(system, tree, weight);
    }

    fn select(
        &mut self,
        system: &S,
        tree: &TreeOf<'_, S>,
        query: &Query<'_, S::State>,
    ) -> Option<NodeId> {
        let answer = self.reference.select(system, tree, query);
        let other = self.shadow.select(system, tree, query);
        let st = &mut self.stats;
        st.queries += 1;
        if answer == other {
            st.same_node += 1;
            if !matches!(query.rule, Rule::BestInBall { .. }) {
                st.priced += 1;
                st.ratio_sum += 1.0;
                st.ratio_max = st.ratio_max.max(1.0);
            }
            return answer;
        }
        if let (Some(a), Some(b)) = (answer, other) {
            let va = value_of(&mut self.judge, system, tree, query, a);
            let vb = value_of(&mut self.judge, system, tree, query, b);
            if let (Some(va), Some(vb)) = (va, vb) {
                let ratio = if va > 0.0 {
                    vb / va
                } else if vb > 0.0 {
                    f32::INFINITY
                } else {
                    1.0
                };
                if ratio.is_finite() {
                    st.priced += 1;
                    st.ratio_sum += f64::from(ratio);
                    st.ratio_max = st.ratio_max.max(ratio);
                    if ratio > 1.0 + 1e-4 {
                        st.worse += 1;
                    }
                }
            }
        }
        answer
    }
}
