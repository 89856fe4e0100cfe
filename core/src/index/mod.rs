//! A fixed-capacity spatial index over tree nodes, and the best-first search
//! that makes node selection sublinear.
//!
//! ## Why an index
//!
//! Every planner iteration asks which tree node to expand. A linear scan
//! scores every node; with a network as the scorer that is slower than the
//! Euclidean baseline however good the network is. The index makes both
//! sides cheap: the baseline's nearest-neighbour query touches a few dozen
//! nodes instead of all of them, and a learned or exact scorer only scores
//! the nodes whose *lower bound* could still beat the best score found.
//!
//! ## The structure: an incremental bucketed kd-tree
//!
//! [`KdIndex`] is a kd-tree whose leaves hold buckets of point ids (a linked
//! list threaded through a per-id array). Points are inserted one at a time;
//! a leaf that grows past its bucket size splits at the median of its points
//! along the coordinate of largest weighted spread. Every tree node keeps
//! the bounding box of its points and their number, so a search can bound a
//! whole subtree at once and skip empty ones. Removal unlinks the id from its
//! leaf (found by descending with the point's coordinates) and shrinks the
//! leaf's box; ids are reused freely, as the arena's free list reuses them.
//! When the node pool runs out the leaves simply grow; if many points were
//! removed since, the index rebuilds itself in place.
//!
//! Angular coordinates are indexed in canonical form (wrapped into
//! `[-π, π)`), so boxes never wrap; the distance from a target angle to an
//! angular interval is measured on the circle.
//!
//! The index stores no coordinates: it reads them through a
//! [`PointSource`] (the tree itself, or the coordinate slice of a
//! [`PointSet`]), so it costs a few bytes per point on top of the arena.
//!
//! ## Storage
//!
//! Like the arena, the index works in slices the caller provides
//! ([`IndexStorage`]): one [`Link`] per point id, a pool of [`KdNode`]s and
//! a [`HeapItem`] buffer for the best-first search.
//! [`IndexStorage::nodes_for`] sizes the pool for a capacity and bucket size.
//!
//! ## Searches
//!
//! [`KdIndex::best_first`] visits points in increasing order of a lower
//! bound supplied by a [`Visitor`], which evaluates the bound on a box (a
//! subtree) and on a point, and says how far the search must go. The
//! metric queries ([`KdIndex::nearest`], [`KdIndex::k_nearest`],
//! [`KdIndex::within`]) are visitors under the system's baseline metric
//! ([`Metric`]); node selection with any
//! [`TransitionScorer`](crate::select::TransitionScorer) is another
//! ([`crate::select::indexed`]).
//!
//! ```
//! use l4kde_core::index::{IndexStorage, KdIndex, Link, KdNode, HeapItem, Metric};
//! use l4kde_core::system::{dubins::DubinsCar, System};
//! let car = DubinsCar::default();
//! let points: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 3.1], [5.0, 5.0, 0.0], [0.0, 1.0, -3.1]];
//! let mut links = [Link::EMPTY; 4];
//! let mut nodes = [KdNode::<[f32; 3]>::EMPTY; 8];
//! let mut heap = [HeapItem::EMPTY; 16];
//! let storage = IndexStorage { links: &mut links, nodes: &mut nodes, heap: &mut heap };
//! let mut index = KdIndex::new(storage, Metric::of(&car), 2).unwrap();
//! for id in 0..4 {
//!     index.insert(&points[..], id).unwrap();
//! }
//! // Heading 3.1 and -3.1 are close on the circle.
//! let (id, d) = index.nearest(&points[..], &[0.9, 0.1, -3.1]).unwrap();
//! assert_eq!(id, 1);
//! assert!(d < 0.2);
//! ```

mod heap;
mod kd;
mod leaf_lists;
mod point_set;
mod search;

pub use heap::HeapItem;
pub use kd::{IndexArrays, IndexStorage, KdIndex, KdNode, Link};
pub use leaf_lists::{LeafList, LeafListStorage};
pub use point_set::PointSet;
pub use search::Visitor;
pub(crate) use search::LEAF_CHUNK;

use crate::math::wrap_angle;
use crate::system::{weighted_sq_distance, System, Vector};
use crate::tree::Tree;

/// Relative slack subtracted from box distances so that float rounding can
/// never make a box's bound exceed the distance of a point inside it.
pub(crate) const BOX_SLACK: f32 = 1.0 - 1.0 / 262_144.0;

/// Why the index refused an operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum IndexError {
    /// The id is beyond the index's per-id storage.
    Full,
    /// The point source has no point with this id.
    NoSuchPoint,
    /// The point has a NaN or infinite coordinate.
    NotFinite,
    /// The storage is unusable (no node, a heap smaller than the node
    /// pool, or a bucket size of 0).
    BadStorage,
}

impl core::fmt::Display for IndexError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            IndexError::Full => "the id does not fit the index's storage",
            IndexError::NoSuchPoint => "the point source has no point with this id",
            IndexError::NotFinite => "the point has a coordinate that is not finite",
            IndexError::BadStorage => {
                "index storage needs at least one node, a heap at least as long as the node pool, and a bucket size of at least 1"
            }
        })
    }
}

impl core::error::Error for IndexError {}

/// Where the index reads the coordinates of a point id.
pub trait PointSource<X> {
    /// The point with this id, or `None` when there is none.
    fn point(&self, id: u32) -> Option<X>;

    /// A scalar the index keeps a per-cell lower bound of
    /// ([`KdNode::key_lo`]), so that searches can bound a rule that adds
    /// it to a distance; for a tree, the node's cost-to-come. A point's key
    /// must not change while it is indexed. The default is 0.
    #[inline]
    fn key(&self, _id: u32) -> f32 {
        0.0
    }
}

impl<X: Vector, U: Vector> PointSource<X> for Tree<'_, X, U> {
    #[inline]
    fn point(&self, id: u32) -> Option<X> {
        self.slot(id as usize).map(|n| n.state)
    }

    /// The node's cost-to-come (it never changes while the node lives).
    #[inline]
    fn key(&self, id: u32) -> f32 {
        self.slot(id as usize).map_or(0.0, |n| n.cost)
    }
}

impl<X: Copy> PointSource<X> for [X] {
    #[inline]
    fn point(&self, id: u32) -> Option<X> {
        self.get(id as usize).copied()
    }
}

/// The baseline metric of a system: weighted Euclidean distance with
/// angular coordinates compared on the circle — the same formula as the
/// default [`System::distance`], so index queries agree with a scan that
/// calls it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metric<X> {
    /// Per-coordinate weights (≥ 0).
    pub weights: X,
    /// For each coordinate, whether it is an angle.
    pub angular: &'static [bool],
}

impl<X: Vector> Metric<X> {
    /// The metric of `system` (its [`System::metric_weights`] and [`System::angular`]).
    pub fn of<S: System<State = X>>(system: &S) -> Self {
        Metric {
            weights: system.metric_weights(),
            angular: system.angular(),
        }
    }

    #[inline]
    fn is_angle(&self, i: usize) -> bool {
        self.angular.get(i).copied().unwrap_or(false)
    }

    /// The point in the index's canonical coordinates (angles wrapped into `[-π, π)`).
    #[inline]
    pub fn canonical(&self, x: &X) -> X {
        let mut c = *x;
        for (i, v) in c.as_mut().iter_mut().enumerate() {
            if self.is_angle(i) {
                *v = wrap_angle(*v);
            }
        }
        c
    }

    /// The distance between two points (bit-identical to the default
    /// [`System::distance`]).
    #[inline]
    pub fn distance(&self, a: &X, b: &X) -> f32 {
        crate::math::sqrt(weighted_sq_distance(
            a.as_ref(),
            b.as_ref(),
            self.weights.as_ref(),
            self.angular,
        ))
    }

    /// A lower bound on the distance from `target` to any point whose
    /// canonical coordinates lie in the box `[lo, hi]`. Angular intervals
    /// are measured on the circle. Never above the exact distance of a point
    /// in the box, float rounding included (a relative slack of 2⁻¹⁸ is
    /// taken off); 0 for a box with a NaN bound.
    ///
    /// Always inlined: it is the Euclidean search's cell bound, and left to
    /// the compiler's choice it stayed a call in some builds of the shell
    /// (the same code took 3.6 % more instructions to select, callgrind).
    #[inline(always)]
    pub fn box_distance(&self, lo: &X, hi: &X, target: &X) -> f32 {
        let (lo, hi, t, w) = (
            lo.as_ref(),
            hi.as_ref(),
            target.as_ref(),
            self.weights.as_ref(),
        );
        let mut s = 0.0f32;
        for i in 0..t.len().min(lo.len()).min(hi.len()).min(w.len()) {
            let d = if self.is_angle(i) {
                let a = wrap_angle(t[i]);
                if a >= lo[i] && a <= hi[i] {
                    0.0
                } else {
                    circle_gap(a - lo[i]).min(circle_gap(a - hi[i]))
                }
            } else {
                (lo[i] - t[i]).max(t[i] - hi[i]).max(0.0)
            };
            let wd = w[i] * d;
            s += wd * wd;
        }
        let d = crate::math::sqrt(s) * BOX_SLACK;
        if d.is_nan() {
            0.0
        } else {
            d
        }
    }
}

/// `|wrap(d)|` for a difference of two canonical angles (`|d| < 2π`),
/// without `floor`; other inputs go through [`wrap_angle`]. Slightly
/// different rounding from `wrap_angle` is covered by the box slack.
#[inline]
fn circle_gap(d: f32) -> f32 {
    use core::f32::consts::PI;
    let a = d.abs();
    if a < PI {
        a
    } else if a < crate::math::TAU {
        crate::math::TAU - a
    } else {
        wrap_angle(d).abs()
    }
}

#[cfg(test)]
mod tests;
