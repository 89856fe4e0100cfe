//! The incremental bucketed kd-tree (see the [module docs](super)).
//!
//! Balance is kept the scapegoat way: when an insertion lands deeper than
//! `1.5·⌈log₂(points / bucket + 1)⌉ + 2`, the highest ancestor on its path
//! whose larger child holds more than 70 % of its points is rebuilt in
//! place (its points re-split at strided-sample medians). Trees grown by a
//! planner, whose frontier keeps pushing into the same leaves, otherwise
//! degenerate into long chains.

use super::heap::HeapItem;
use super::leaf_lists::{LeafListStorage, LeafLists};
use super::{IndexError, Metric, PointSource};
use crate::system::Vector;

/// End of a list (ids, free node pairs) or no parent.
const END: u32 = u32::MAX;
/// The id is not in the index.
const ABSENT: u32 = u32::MAX - 1;
/// `dim` of a leaf.
const LEAF: u8 = u8::MAX;
/// `dim` of a node on the free list.
const FREE: u8 = u8::MAX - 1;
/// Values sampled (with a stride) to pick a split's median.
const MEDIAN_SAMPLE: usize = 64;

/// Per-id storage of the index: the next id in the same leaf.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Link(pub(super) u32);

impl Link {
    /// An id that is not in the index, to initialise storage with.
    pub const EMPTY: Self = Link(ABSENT);
}

/// One node of the kd-tree: an inner node (split coordinate and value, two
/// children stored side by side) or a leaf (the head of its id list). Both
/// keep the bounding box of their points in canonical coordinates, how
/// many points they hold and their parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KdNode<X> {
    lo: X,
    hi: X,
    /// The smallest key ([`PointSource::key`]) of the subtree's points, or
    /// below it after removals; `+∞` when it has held none.
    key_lo: f32,
    /// The largest key, or above it after removals; `−∞` when none.
    key_hi: f32,
    split: f32,
    /// Inner node: index of the left child (the right one follows it).
    /// Leaf: first id of the list, or `END`.
    pub(super) child: u32,
    count: u32,
    /// The parent (`END` at the root); on the free list, the next free pair.
    parent: u32,
    dim: u8,
}

impl<X: Vector> KdNode<X> {
    /// An unused node, to initialise storage with.
    pub const EMPTY: Self = KdNode {
        lo: X::ZERO,
        hi: X::ZERO,
        key_lo: f32::INFINITY,
        key_hi: f32::NEG_INFINITY,
        split: 0.0,
        child: END,
        count: 0,
        parent: END,
        dim: FREE,
    };

    fn empty_leaf(parent: u32) -> Self {
        let mut lo = X::ZERO;
        let mut hi = X::ZERO;
        for v in lo.as_mut() {
            *v = f32::INFINITY;
        }
        for v in hi.as_mut() {
            *v = f32::NEG_INFINITY;
        }
        KdNode {
            lo,
            hi,
            key_lo: f32::INFINITY,
            key_hi: f32::NEG_INFINITY,
            split: 0.0,
            child: END,
            count: 0,
            parent,
            dim: LEAF,
        }
    }

    /// `true` for a leaf.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.dim == LEAF
    }

    /// `true` for an inner node.
    #[inline]
    pub fn is_inner(&self) -> bool {
        self.dim < FREE
    }

    /// Number of points in the subtree.
    #[inline]
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Lower corner of the subtree's bounding box (canonical coordinates).
    /// The box may be larger than the points' hull after removals, never smaller.
    #[inline]
    pub fn lo(&self) -> &X {
        &self.lo
    }

    /// Upper corner of the subtree's bounding box.
    #[inline]
    pub fn hi(&self) -> &X {
        &self.hi
    }

    /// A lower bound on the keys ([`PointSource::key`]) of the subtree's
    /// points: their minimum when they were inserted (removals leave it
    /// unchanged, so it may be lower than the minimum of the points left).
    #[inline]
    pub fn key_lo(&self) -> f32 {
        self.key_lo
    }

    #[inline]
    fn extend(&mut self, x: &X, key: f32) {
        // `min`/`max` ignore a NaN key: the bounds stay bounds of the others.
        self.key_lo = self.key_lo.min(key);
        self.key_hi = self.key_hi.max(key);
        for ((l, h), &v) in self
            .lo
            .as_mut()
            .iter_mut()
            .zip(self.hi.as_mut().iter_mut())
            .zip(x.as_ref())
        {
            *l = l.min(v);
            *h = h.max(v);
        }
    }
}

/// The slices an index works in.
///
/// * `links`: one per point id; ids `≥ links.len()` cannot be inserted;
/// * `nodes`: the kd-tree's node pool (see [`IndexStorage::nodes_for`]);
///   when it runs out, leaves grow beyond the bucket size (slower, still exact);
/// * `heap`: the best-first search's queue (also the scratch stack of
///   rebuilds); it must be at least as long as the node pool, and every
///   entry beyond it lets the search queue one more point (points that find
///   no room are visited out of order, which costs scorer calls, never
///   exactness). `nodes.len() + 256` is ample.
#[derive(Debug)]
pub struct IndexStorage<'s, X> {
    /// One per point id.
    pub links: &'s mut [Link],
    /// The node pool.
    pub nodes: &'s mut [KdNode<X>],
    /// The search queue.
    pub heap: &'s mut [HeapItem],
}

impl<X> IndexStorage<'_, X> {
    /// A node pool for `points` points in buckets of `bucket`:
    /// `4·points / bucket + 2` nodes, i.e. leaves averaging half a bucket.
    /// Trees grown by planners use about 70 % of that (0.35 nodes per point
    /// at bucket 8); a pool that runs out only lets leaves grow past their
    /// bucket (slower queries, never wrong ones).
    pub const fn nodes_for(points: usize, bucket: usize) -> usize {
        let b = if bucket == 0 { 1 } else { bucket };
        4 * points / b + 2
    }
}

/// Index storage in fixed-size arrays, for a `static` on a microcontroller
/// (`IDS` point ids, `NODES` pool nodes, `HEAP` queue entries ≥ `NODES`).
///
/// ```
/// use l4kde_core::index::{IndexArrays, IndexStorage, KdIndex, Metric};
/// use l4kde_core::system::dubins::DubinsCar;
/// const IDS: usize = 800;
/// const NODES: usize = IndexStorage::<[f32; 3]>::nodes_for(IDS, 16);
/// let mut arrays = IndexArrays::<[f32; 3], IDS, NODES, { NODES + 32 }>::new();
/// let index = KdIndex::new(arrays.storage(), Metric::of(&DubinsCar::default()), 16).unwrap();
/// assert_eq!(index.id_capacity(), IDS);
/// ```
#[derive(Debug)]
pub struct IndexArrays<X, const IDS: usize, const NODES: usize, const HEAP: usize> {
    links: [Link; IDS],
    nodes: [KdNode<X>; NODES],
    heap: [HeapItem; HEAP],
}

impl<X: Vector, const IDS: usize, const NODES: usize, const HEAP: usize>
    IndexArrays<X, IDS, NODES, HEAP>
{
    /// Fresh arrays (usable in a `static` initialiser).
    pub const fn new() -> Self {
        IndexArrays {
            links: [Link::EMPTY; IDS],
            nodes: [KdNode::EMPTY; NODES],
            heap: [HeapItem::EMPTY; HEAP],
        }
    }

    /// The arrays as index storage.
    pub fn storage(&mut self) -> IndexStorage<'_, X> {
        IndexStorage {
            links: &mut self.links,
            nodes: &mut self.nodes,
            heap: &mut self.heap,
        }
    }
}

impl<X: Vector, const IDS: usize, const NODES: usize, const HEAP: usize> Default
    for IndexArrays<X, IDS, NODES, HEAP>
{
    fn default() -> Self {
        Self::new()
    }
}

/// The spatial index (see the [module docs](super)).
#[derive(Debug)]
pub struct KdIndex<'s, X> {
    pub(super) links: &'s mut [Link],
    pub(super) nodes: &'s mut [KdNode<X>],
    pub(super) heap: &'s mut [HeapItem],
    pub(super) metric: Metric<X>,
    /// Weight of the key in the choice of split coordinates (0: never
    /// split on it); see [`KdIndex::set_key_weight`].
    key_weight: f32,
    bucket: u32,
    /// Nodes handed out by bump allocation (children come in pairs).
    pub(super) used: u32,
    /// Nodes reachable from the root.
    pub(super) live_nodes: u32,
    /// First pair of the free list (linked through `parent`).
    free_pairs: u32,
    len: u32,
    /// One past the highest id ever inserted since the last clear.
    high: u32,
    /// Live points when the node pool last ran out (0: it has not).
    exhausted_at: u32,
    /// A rebuild is running (it must not start another one).
    rebuilding: bool,
    /// Rebuilds so far (node indices held across a rebuild are stale).
    rebuilds: u32,
    /// Contiguous copies of the leaf lists, if kept
    /// ([`KdIndex::keep_leaf_lists`]).
    pub(super) lists: Option<LeafLists<'s>>,
}

impl<'s, X: Vector> KdIndex<'s, X> {
    /// An empty index over `storage` under `metric`, with leaves of up to
    /// `bucket` points. The usable node pool is `min(nodes.len(),
    /// heap.len())`.
    pub fn new(
        storage: IndexStorage<'s, X>,
        metric: Metric<X>,
        bucket: usize,
    ) -> Result<Self, IndexError> {
        let IndexStorage { links, nodes, heap } = storage;
        let pool = nodes.len().min(heap.len()).min(super::search::MAX_POOL);
        if pool == 0 || bucket == 0 {
            return Err(IndexError::BadStorage);
        }
        let ids = links.len().min(ABSENT as usize);
        let mut index = KdIndex {
            links: &mut links[..ids],
            nodes: &mut nodes[..pool],
            heap,
            metric,
            key_weight: 0.0,
            bucket: bucket.min(u32::MAX as usize / 16) as u32,
            used: 1,
            live_nodes: 1,
            free_pairs: END,
            len: 0,
            high: 0,
            exhausted_at: 0,
            rebuilding: false,
            rebuilds: 0,
            lists: None,
        };
        index.links.fill(Link::EMPTY);
        index.clear();
        Ok(index)
    }

    /// Forgets every point; the storage is kept.
    pub fn clear(&mut self) {
        let high = self.high as usize;
        if let Some(l) = self.links.get_mut(..high) {
            l.fill(Link::EMPTY);
        }
        self.nodes[0] = KdNode::empty_leaf(END);
        self.used = 1;
        self.live_nodes = 1;
        self.free_pairs = END;
        self.exhausted_at = 0;
        self.len = 0;
        self.high = 0;
        self.all_lists_change();
    }

    /// Keeps contiguous copies of the leaf lists in `storage` from now on,
    /// which searches that bound every point of the leaves they open read
    /// instead of walking the lists (see [`LeafListStorage`]); the same
    /// points in the same order, so the same answers. Entries beyond
    /// `storage.entries` (one per node of the index's node storage) and
    /// lists longer than `storage.ids` are walked as before.
    pub fn keep_leaf_lists(&mut self, storage: LeafListStorage<'s>) {
        self.lists = Some(LeafLists::new(storage));
    }

    /// Forgets every leaf list's copy (the lists are rebuilt or cleared).
    #[inline]
    fn all_lists_change(&mut self) {
        if let Some(l) = self.lists.as_mut() {
            l.clear();
        }
    }

    /// Forgets the copy of leaf `n`'s list, which is about to change.
    #[inline]
    fn list_changes(&mut self, n: usize) {
        if let Some(l) = self.lists.as_mut() {
            l.invalidate(n);
        }
    }

    /// The metric the index was built with.
    pub fn metric(&self) -> &Metric<X> {
        &self.metric
    }

    /// Lets leaves split on the points' keys ([`PointSource::key`]) as on
    /// one more coordinate, whose spread counts `weight` times (0, the
    /// default, never splits on keys; NaN and negative weights count as 0).
    /// For a tree indexed with its nodes' cost-to-come as keys, this makes
    /// the index one over the *state-cost space*, where rules that add a
    /// cost term to a distance (AO-RRT's metric, Anytime-RRT's weighted
    /// choice) find cells homogeneous in cost, whose bounds
    /// ([`KdNode::key_lo`]) then prune. Only later splits are affected;
    /// searches are exact whatever the splits.
    pub fn set_key_weight(&mut self, weight: f32) {
        self.key_weight = if weight > 0.0 { weight } else { 0.0 };
    }

    /// The key weight ([`KdIndex::set_key_weight`]).
    pub fn key_weight(&self) -> f32 {
        self.key_weight
    }

    /// Number of points.
    #[inline]
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// `true` without points.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The largest id + 1 the index can hold.
    #[inline]
    pub fn id_capacity(&self) -> usize {
        self.links.len()
    }

    /// Nodes of the pool in use (reachable from the root).
    #[inline]
    pub fn nodes_used(&self) -> usize {
        self.live_nodes as usize
    }

    /// The depth of the deepest leaf (0 for a lone root).
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        for n in 0..self.used as usize {
            if self.nodes[n].is_leaf() {
                let mut d = 0;
                let mut p = self.nodes[n].parent;
                while p != END {
                    d += 1;
                    p = self.nodes[p as usize].parent;
                }
                deepest = deepest.max(d);
            }
        }
        deepest
    }

    /// `true` when `id` is in the index.
    #[inline]
    pub fn contains(&self, id: u32) -> bool {
        self.links.get(id as usize).is_some_and(|l| l.0 != ABSENT)
    }

    /// The kd-tree's node pool up to the highest node ever used (node 0 is
    /// the root; free nodes are neither leaves nor inner nodes).
    pub fn nodes(&self) -> &[KdNode<X>] {
        &self.nodes[..self.used as usize]
    }

    /// Adds the point `src.point(id)` under `id`. An id already present is
    /// moved (removed first). Fails if the id is beyond the storage, the
    /// source has no such point, or a coordinate is not finite.
    pub fn insert<P: PointSource<X> + ?Sized>(
        &mut self,
        src: &P,
        id: u32,
    ) -> Result<(), IndexError> {
        if id as usize >= self.links.len() {
            return Err(IndexError::Full);
        }
        let x = src.point(id).ok_or(IndexError::NoSuchPoint)?;
        if !x.as_ref().iter().all(|v| v.is_finite()) {
            return Err(IndexError::NotFinite);
        }
        if self.contains(id) {
            self.remove(src, id);
        }
        let x = self.metric.canonical(&x);
        let key = src.key(id);
        let mut n = 0usize;
        let mut depth = 0u32;
        loop {
            let node = &mut self.nodes[n];
            node.extend(&x, key);
            node.count += 1;
            if !node.is_inner() {
                break;
            }
            n = child_for(node, &x, key);
            depth += 1;
        }
        self.list_changes(n);
        let leaf = &mut self.nodes[n];
        self.links[id as usize] = Link(leaf.child);
        leaf.child = id;
        self.high = self.high.max(id + 1);
        self.len += 1;
        let rebuilds = self.rebuilds;
        if self.nodes[n].count > self.bucket && self.split(src, n) {
            depth += 1;
        }
        let leaves = self.len / self.bucket + 1;
        let limit = 3 * (32 - leaves.leading_zeros()) / 2 + 2;
        // After a rebuild (the pool ran out) `n` may no longer be a node.
        if depth > limit && rebuilds == self.rebuilds {
            self.rebalance(src, n);
        }
        Ok(())
    }

    /// Rebuilds the highest ancestor of node `n` whose larger child holds
    /// more than 70 % of its points.
    fn rebalance<P: PointSource<X> + ?Sized>(&mut self, src: &P, n: usize) {
        debug_assert!(self.nodes[n].dim != FREE, "rebalance from a freed node");
        let mut child = n;
        let mut p = self.nodes[n].parent;
        let mut scapegoat = None;
        while p != END {
            let up = &self.nodes[p as usize];
            if 10 * u64::from(self.nodes[child].count) > 7 * u64::from(up.count) {
                scapegoat = Some(p as usize);
            }
            child = p as usize;
            p = up.parent;
        }
        if let Some(s) = scapegoat {
            self.rebuild_at(src, s);
        }
    }

    /// A free pair of nodes, if any.
    fn alloc_pair(&mut self) -> Option<usize> {
        if self.free_pairs != END {
            let c = self.free_pairs as usize;
            self.free_pairs = self.nodes[c].parent;
            return Some(c);
        }
        if self.used as usize + 2 <= self.nodes.len() {
            self.used += 2;
            return Some(self.used as usize - 2);
        }
        None
    }

    /// Splits leaf `n` at the median of its widest weighted coordinate;
    /// `false` if it could not (no node pair left, or all points coincide).
    fn split<P: PointSource<X> + ?Sized>(&mut self, src: &P, n: usize) -> bool {
        let leaf = self.nodes[n];
        // The widest coordinate, spread weighted by the metric.
        let w = self.metric.weights;
        let mut dim = None;
        let mut widest = 0.0f32;
        for (i, ((l, h), wi)) in leaf
            .lo
            .as_ref()
            .iter()
            .zip(leaf.hi.as_ref())
            .zip(w.as_ref())
            .enumerate()
        {
            let spread = (h - l) * wi.abs().max(f32::MIN_POSITIVE);
            if spread > widest {
                widest = spread;
                dim = Some(i);
            }
        }
        if self.key_weight > 0.0 {
            let spread = (leaf.key_hi - leaf.key_lo) * self.key_weight;
            if spread > widest {
                dim = Some(X::DIM);
            }
        }
        let Some(dim) = dim else {
            return false; // all points coincide: nothing to split
        };
        let Some(value) = self.split_value(src, &leaf, dim) else {
            return false;
        };
        let Some(c) = self.alloc_pair() else {
            self.exhausted(src);
            return false;
        };
        self.live_nodes += 2;
        for k in [n, c, c + 1] {
            self.list_changes(k);
        }
        self.nodes[c] = KdNode::empty_leaf(n as u32);
        self.nodes[c + 1] = KdNode::empty_leaf(n as u32);
        let mut id = leaf.child;
        while id != END {
            let next = self.links[id as usize].0;
            let side = match src.point(id) {
                Some(p) => {
                    let p = self.metric.canonical(&p);
                    let key = src.key(id);
                    let right = goes_right(coordinate(&p, key, dim), value);
                    let s = c + usize::from(right);
                    self.nodes[s].extend(&p, key);
                    s
                }
                // A point the source lost: keep it linked (searches skip it).
                None => c + 1,
            };
            let child = &mut self.nodes[side];
            self.links[id as usize] = Link(child.child);
            child.child = id;
            child.count += 1;
            id = next;
        }
        let node = &mut self.nodes[n];
        node.dim = dim as u8;
        node.split = value;
        node.child = c as u32;
        true
    }

    /// A split value along `dim` that leaves points on both sides: the
    /// median of up to 64 values sampled with an even stride over the
    /// leaf's list, moved above the minimum if it equals it.
    fn split_value<P: PointSource<X> + ?Sized>(
        &self,
        src: &P,
        leaf: &KdNode<X>,
        dim: usize,
    ) -> Option<f32> {
        let mut sample = [0.0f32; MEDIAN_SAMPLE];
        let stride = (leaf.count as usize / MEDIAN_SAMPLE).max(1);
        let mut k = 0;
        let mut id = leaf.child;
        let mut i = 0usize;
        while id != END && k < MEDIAN_SAMPLE {
            if i.is_multiple_of(stride) {
                if let Some(p) = src.point(id) {
                    sample[k] = coordinate(&self.metric.canonical(&p), src.key(id), dim);
                    k += 1;
                }
            }
            i += 1;
            id = self.links[id as usize].0;
        }
        let s = &mut sample[..k];
        // Insertion sort: k ≤ 64.
        for i in 1..s.len() {
            let v = s[i];
            let mut j = i;
            while j > 0 && s[j - 1] > v {
                s[j] = s[j - 1];
                j -= 1;
            }
            s[j] = v;
        }
        let min = *s.first()?;
        let median = s[s.len() / 2];
        let (lo, hi) = if dim == X::DIM {
            (leaf.key_lo, leaf.key_hi)
        } else {
            (leaf.lo.as_ref()[dim], leaf.hi.as_ref()[dim])
        };
        if median > lo {
            return Some(median);
        }
        // Many values equal the minimum: split just above it, if anything is.
        if let Some(&v) = s.iter().find(|&&v| v > min) {
            return Some(v);
        }
        // The sample is constant; the box says other values exist.
        (hi > lo).then_some(hi)
    }

    /// The node pool is full: rebuild if at least half of the points seen
    /// when it first ran out have been removed since.
    fn exhausted<P: PointSource<X> + ?Sized>(&mut self, src: &P) {
        if self.rebuilding {
            return;
        }
        if self.exhausted_at == 0 {
            self.exhausted_at = self.len.max(1);
        } else if 2 * self.len < self.exhausted_at {
            self.exhausted_at = 0;
            self.rebuild_at(src, 0);
        }
    }

    /// Rebuilds the whole kd-tree from the points it holds, which restores
    /// balance and frees nodes after many removals.
    pub fn rebuild<P: PointSource<X> + ?Sized>(&mut self, src: &P) {
        self.rebuild_at(src, 0);
        self.exhausted_at = 0;
    }

    /// Rebuilds the subtree at `v`: gathers its points into one list, frees
    /// its descendants, and splits again top-down. The search queue serves
    /// as the scratch stack (it is at least as long as the node pool).
    fn rebuild_at<P: PointSource<X> + ?Sized>(&mut self, src: &P, v: usize) {
        self.rebuilding = true;
        self.rebuilds = self.rebuilds.wrapping_add(1);
        self.all_lists_change();
        let mut head = END;
        let mut count = 0u32;
        let mut fresh = KdNode::<X>::empty_leaf(self.nodes[v].parent);
        let mut top = 0usize;
        self.heap[0] = HeapItem::new(0.0, v as u32);
        top += 1;
        while top > 0 {
            top -= 1;
            let n = self.heap[top].item() as usize;
            let node = self.nodes[n];
            if node.is_leaf() {
                let mut id = node.child;
                while id != END {
                    let next = self.links[id as usize].0;
                    if let Some(p) = src.point(id) {
                        fresh.extend(&self.metric.canonical(&p), src.key(id));
                    }
                    self.links[id as usize] = Link(head);
                    head = id;
                    count += 1;
                    id = next;
                }
            } else if node.is_inner() {
                let c = node.child as usize;
                // Both children fit: the stack holds fewer entries than nodes.
                if top + 2 <= self.heap.len() {
                    self.heap[top] = HeapItem::new(0.0, c as u32);
                    self.heap[top + 1] = HeapItem::new(0.0, c as u32 + 1);
                    top += 2;
                }
            }
            if n != v {
                self.nodes[n].dim = FREE;
                self.live_nodes -= 1;
                // The left node of each pair carries the pair onto the free list.
                let parent = node.parent as usize;
                if self
                    .nodes
                    .get(parent)
                    .is_some_and(|p| p.child as usize == n)
                {
                    self.nodes[n].parent = self.free_pairs;
                    self.free_pairs = n as u32;
                }
            }
        }
        fresh.child = head;
        fresh.count = count;
        self.nodes[v] = fresh;
        // Split top-down; the stack holds nodes still to examine.
        self.heap[0] = HeapItem::new(0.0, v as u32);
        top = 1;
        while top > 0 {
            top -= 1;
            let n = self.heap[top].item() as usize;
            if self.nodes[n].count > self.bucket && self.split(src, n) {
                let c = self.nodes[n].child;
                if top + 2 <= self.heap.len() {
                    self.heap[top] = HeapItem::new(0.0, c);
                    self.heap[top + 1] = HeapItem::new(0.0, c + 1);
                    top += 2;
                }
            }
        }
        self.rebuilding = false;
    }

    /// Removes `id`; `true` if it was in the index. Call it while
    /// `src.point(id)` still returns the point's coordinates (then the
    /// leaf is found by descent); otherwise every leaf is searched.
    pub fn remove<P: PointSource<X> + ?Sized>(&mut self, src: &P, id: u32) -> bool {
        if !self.contains(id) {
            return false;
        }
        let by_descent = src.point(id).and_then(|p| {
            let x = self.metric.canonical(&p);
            let key = src.key(id);
            let mut n = 0usize;
            while self.nodes[n].is_inner() {
                n = child_for(&self.nodes[n], &x, key);
            }
            self.unlink(n, id).then_some(n)
        });
        let leaf = match by_descent {
            Some(n) => n,
            None => {
                // The point moved or vanished from the source: find its leaf.
                let mut hit = None;
                for n in 0..self.used as usize {
                    if self.nodes[n].is_leaf() && self.unlink(n, id) {
                        hit = Some(n);
                        break;
                    }
                }
                let Some(n) = hit else {
                    return false;
                };
                n
            }
        };
        self.list_changes(leaf);
        let mut n = leaf as u32;
        while n != END {
            let node = &mut self.nodes[n as usize];
            node.count = node.count.saturating_sub(1);
            n = node.parent;
        }
        self.refit_leaf(src, leaf);
        self.links[id as usize] = Link::EMPTY;
        self.len -= 1;
        true
    }

    /// Unlinks `id` from leaf `n`'s list; `true` if it was there.
    fn unlink(&mut self, n: usize, id: u32) -> bool {
        let head = self.nodes[n].child;
        if head == id {
            self.nodes[n].child = self.links[id as usize].0;
            return true;
        }
        let mut prev = head;
        while prev != END {
            let next = self.links[prev as usize].0;
            if next == id {
                self.links[prev as usize] = self.links[id as usize];
                return true;
            }
            prev = next;
        }
        false
    }

    /// Recomputes a leaf's box from its points.
    fn refit_leaf<P: PointSource<X> + ?Sized>(&mut self, src: &P, n: usize) {
        let mut node = self.nodes[n];
        let fresh = KdNode::<X>::empty_leaf(END);
        node.lo = fresh.lo;
        node.hi = fresh.hi;
        node.key_lo = fresh.key_lo;
        node.key_hi = fresh.key_hi;
        let mut id = node.child;
        while id != END {
            if let Some(p) = src.point(id) {
                node.extend(&self.metric.canonical(&p), src.key(id));
            }
            id = self.links[id as usize].0;
        }
        self.nodes[n] = node;
    }

    /// Checks (for tests) that every reachable leaf's contiguous copy, if
    /// one is kept and valid, is its list; makes the missing copies.
    #[cfg(test)]
    pub(crate) fn check_lists(&mut self) {
        extern crate std;
        let Some(lists) = self.lists.as_mut() else {
            return;
        };
        let mut stack = std::vec![0usize];
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            if node.is_leaf() {
                let mut chain = std::vec::Vec::new();
                let mut id = node.child;
                while let Some(&l) = self.links.get(id as usize) {
                    chain.push(id);
                    id = l.0;
                }
                if let Some(copy) = lists.list(n, node.child, self.links) {
                    assert_eq!(copy.ids, &chain[..], "leaf {n}");
                }
            } else if node.is_inner() {
                stack.push(node.child as usize);
                stack.push(node.child as usize + 1);
            }
        }
    }

    /// Checks the structure (for tests): counts, parents, lists and boxes agree.
    #[cfg(test)]
    pub(crate) fn check<P: PointSource<X> + ?Sized>(&self, src: &P) {
        extern crate std;
        let mut total = 0;
        let mut reachable = 0;
        let mut stack = std::vec![0usize];
        while let Some(n) = stack.pop() {
            reachable += 1;
            let node = &self.nodes[n];
            if node.is_leaf() {
                let mut k = 0;
                let mut id = node.child;
                while id != END {
                    k += 1;
                    assert!(self.contains(id));
                    let p = self.metric.canonical(&src.point(id).unwrap());
                    for ((v, l), h) in p
                        .as_ref()
                        .iter()
                        .zip(node.lo.as_ref())
                        .zip(node.hi.as_ref())
                    {
                        assert!(l <= v && v <= h, "point outside its leaf box");
                    }
                    let key = src.key(id);
                    assert!(
                        key.is_nan() || node.key_lo <= key,
                        "key below its leaf's bound"
                    );
                    id = self.links[id as usize].0;
                }
                assert_eq!(k, node.count);
                total += k;
            } else {
                assert!(node.is_inner(), "a free node is reachable");
                let c = node.child as usize;
                assert_eq!(self.nodes[c].parent as usize, n);
                assert_eq!(self.nodes[c + 1].parent as usize, n);
                assert_eq!(node.count, self.nodes[c].count + self.nodes[c + 1].count);
                for k in [c, c + 1] {
                    assert!(node.key_lo <= self.nodes[k].key_lo || self.nodes[k].count == 0);
                }
                stack.push(c);
                stack.push(c + 1);
            }
        }
        assert_eq!(total, self.len);
        assert_eq!(reachable, self.live_nodes);
    }
}

/// `true` when a coordinate belongs right of a split (`v ≥ split`; NaN,
/// which the index never stores, goes right too).
#[inline]
fn goes_right(v: f32, split: f32) -> bool {
    v >= split || v.is_nan()
}

/// Coordinate `dim` of a point with key `key`: `dim == X::DIM` is the key.
#[inline]
fn coordinate<X: Vector>(x: &X, key: f32, dim: usize) -> f32 {
    x.as_ref().get(dim).copied().unwrap_or(key)
}

/// Which child of inner node `node` the point `x` with key `key` belongs to.
#[inline]
fn child_for<X: Vector>(node: &KdNode<X>, x: &X, key: f32) -> usize {
    let v = coordinate(x, key, node.dim as usize);
    node.child as usize + usize::from(goes_right(v, node.split))
}
