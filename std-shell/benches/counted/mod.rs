//! The bench scorers' common wrapper: a scorer that counts the bounds a
//! search asks of it.

use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use std::cell::Cell;

type X = [f32; 3];

/// A scorer wrapper that counts the bounds a search evaluates (work that a
/// loaded machine's timings cannot blur).
pub struct Counted<Sc> {
    inner: Sc,
    /// Cell (box) bounds evaluated.
    pub boxes: Cell<u64>,
    /// Node (point) bounds evaluated.
    pub points: Cell<u64>,
}

impl<Sc> Counted<Sc> {
    /// `inner`, counting from zero.
    pub fn new(inner: Sc) -> Self {
        Counted {
            inner,
            boxes: Cell::new(0),
            points: Cell::new(0),
        }
    }
}

impl<Sc: TransitionScorer<DubinsCar>> TransitionScorer<DubinsCar> for Counted<Sc> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn scores_time(&self) -> bool {
        self.inner.scores_time()
    }
    fn score_batch(&mut self, s: &DubinsCar, from: &[X], to: &X, out: &mut [f32]) {
        self.inner.score_batch(s, from, to, out)
    }
    fn lower_bound(&self, s: &DubinsCar, from: &X, to: &X) -> f32 {
        self.points.set(self.points.get() + 1);
        self.inner.lower_bound(s, from, to)
    }
    fn lower_bound_box(&self, s: &DubinsCar, lo: &X, hi: &X, to: &X) -> f32 {
        self.boxes.set(self.boxes.get() + 1);
        self.inner.lower_bound_box(s, lo, hi, to)
    }
    fn batch_hint(&self) -> usize {
        self.inner.batch_hint()
    }
}
