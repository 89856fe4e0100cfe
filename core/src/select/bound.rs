//! The system's provable time lower bound as the score: an analytic
//! kinodynamic metric, no network.
//!
//! Every [`System`] has a lower bound on the obstacle-free time from one
//! state to another ([`System::time_lower_bound`], raised where the system
//! has a tighter one by [`System::refine_time_lower_bounds`]): for the
//! Dubins car the heading-aware bound raised to the six-word Dubins bound,
//! for the trailer the tractor's Dubins time or the trailer heading's turn,
//! for the pendulum the joints' rate and torque limits. The
//! [`BoundScorer`] scores a transition by exactly that bound. It is not
//! L4KDE (nothing is learned); it is the baseline a learned cost has to
//! beat besides the Euclidean metric: a kinodynamic metric in the sense of
//! "RRT with a Dubins metric", evaluated for the cost of the bound alone.
//!
//! **Search.** Since the score *is* the bound, a bounded best-first search
//! ([`IndexedSelector`](super::indexed::IndexedSelector)) visits nodes in
//! increasing score when the system does not raise its bound (the trailer,
//! the pendulum): the first node it scores wins and ends the search (one
//! node scored per RRT query). Where the system raises it
//! ([`System::refines_bounds`], the car's six-word bound) the search
//! orders by the cheap bound and the score is the raised one, so a scored
//! node can fall behind the next and a few are scored (about two per RRT
//! query). Batches are one candidate long and do not grow. The answer is
//! the full scan's, bit for bit (the selectors' equality tests).
//!
//! **Measured** (`std-shell/bench/results/table2/` and the README): on the
//! trailer this score picks better nodes than the trailer's network and
//! costs a fraction of it per query; on the car it is close to the exact
//! Dubins cost; on the pendulum its bound is loose.

use super::TransitionScorer;
use crate::system::{Prepared, PreparedState, System};

/// Scores a transition by the system's (refined) time lower bound (see the
/// module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BoundScorer;

impl<S: System> TransitionScorer<S> for BoundScorer {
    fn name(&self) -> &'static str {
        "bound"
    }

    super::prepared_time_scorer!(S);

    /// [`System::time_lower_bounds_prepared`] raised by
    /// [`System::refine_time_lower_bounds`], both exact (no limit).
    fn score_prepared(
        &mut self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        out: &mut [f32],
    ) {
        super::raised_time_bounds(system, from, prepared, to, out);
    }

    /// The score is the bound the caller computed, except that a NaN
    /// bound, passed as `−∞`, is NaN again (what the scan scores it; a
    /// bound is never `−∞` itself).
    fn score_prepared_bounded(
        &mut self,
        _system: &S,
        _from: &[S::State],
        _prepared: &[Prepared],
        _to: &PreparedState<S::State>,
        scores: &mut [f32],
    ) {
        for s in scores {
            if *s == f32::NEG_INFINITY {
                *s = f32::NAN;
            }
        }
    }

    super::system_time_bounds!();

    /// One: without a raised bound the first candidate scored has the
    /// lowest score of all that remain and ends the search; with one, each
    /// score may end it.
    fn batch_hint(&self) -> usize {
        1
    }

    fn batch_grows(&self) -> bool {
        false
    }
}
