//! The best-first search over the kd-tree and the metric queries built on it.
//!
//! [`KdIndex::best_first`] keeps a queue of subtrees and points keyed by a
//! lower bound that a [`Visitor`] supplies, pops them in increasing order,
//! hands points to the visitor, and stops when the smallest key left exceeds
//! the visitor's [`Visitor::bound`]. The visitor may delay work (a scorer
//! batching its candidates); the search then asks it to
//! [`Visitor::flush`] before concluding, since a flush can tighten the
//! bound. With bounds that never exceed the true values, every point whose
//! true value is within the final bound is visited: the search is exact.
//! A visitor whose point bounds tighten once it has found something says
//! so ([`Visitor::bounds_final`]); the search then has the points of the
//! leaves it bounded before raised ([`Visitor::raise_bounds`]) when it
//! next reaches them, so that it never visits a point the raised bound
//! rules out (where it keeps the leaves' points as runs, on hosts).

use super::heap::{HeapItem, MinHeap};
use super::kd::{KdIndex, KdNode};
use super::PointSource;
use crate::system::Vector;

/// Item tag of a point entry in the queue (node entries carry no tag).
const POINT: u32 = 1 << 31;

/// Item tag of a run entry in the queue: the smallest unvisited point of
/// one opened leaf, kept in the run storage at the offset in the low bits
/// (see [`Runs`]). Node indices stay below it ([`MAX_POOL`]).
const RUN: u32 = 1 << 30;

/// The key of a run's header that marks it to be raised (see
/// [`Visitor::bounds_final`]); unmarked headers have key 0.
const TO_RAISE: f32 = 1.0;

/// Whether the search raises runs whose bounds were not final (see
/// [`Visitor::bounds_final`]). Not on a microcontroller (no operating
/// system): there the learned AO-RRT run of the firmware took 0.004 %
/// more instructions with it, the same tree, and the images 8–9 KB more
/// flash.
const RAISES_RUNS: bool = cfg!(not(target_os = "none"));

/// The least room beyond the node pool (queue slots) with which the search
/// keeps a batching visitor's points as runs: four full leaf chunks and
/// their headers.
const RUN_ROOM_MIN: usize = 4 * (LEAF_CHUNK + 1);

/// The largest node pool an index uses: node indices must not carry the
/// [`RUN`] or [`POINT`] tag.
pub(super) const MAX_POOL: usize = RUN as usize - 1;

/// Points of a leaf handed to [`Visitor::point_bounds`] at once: a whole
/// leaf of the learned and exact selectors' bucket
/// (`select::indexed::PREPARED_BUCKET`), gathered, bounded and kept in one
/// call (with chunks of 16 that bucket saved 6.6 % of a learned maze
/// run's instructions instead of 8.9 %). On a microcontroller (no
/// operating system) 16: a chunk's arrays live on the stack, and the
/// Cortex-M3 board's learned run, with 64 KiB of RAM, has no room for
/// twice as many.
#[cfg(not(target_os = "none"))]
pub(crate) const LEAF_CHUNK: usize = 32;
/// See the host's value.
#[cfg(target_os = "none")]
pub(crate) const LEAF_CHUNK: usize = 16;

/// What a best-first search asks of its user.
pub trait Visitor<X> {
    /// A value never above the bound of any point whose canonical
    /// coordinates lie in `[lo, hi]` (see [`super::Metric::box_distance`])
    /// and whose key ([`super::PointSource::key`]) is at least `key_lo`.
    fn box_bound(&mut self, lo: &X, hi: &X, key_lo: f32) -> f32;

    /// [`Visitor::box_bound`] of `N` cells (2 to 4: a node's children, or
    /// some of them replaced by their own children): the same values as
    /// `N` calls, which the default makes. The search calls it only for
    /// visitors that [`pair`](Visitor::pairs_boxes) their cells.
    fn box_bounds<const N: usize>(
        &mut self,
        lo: [&X; N],
        hi: [&X; N],
        key_lo: [f32; N],
    ) -> [f32; N] {
        core::array::from_fn(|k| self.box_bound(lo[k], hi[k], key_lo[k]))
    }

    /// Whether the search should bound a node's children with one
    /// [`Visitor::box_bounds`] call, and a child that is itself split
    /// through its two children in the same call (else one
    /// [`Visitor::box_bound`] per child, cheaper for cheap bounds). The
    /// default is `false`.
    fn pairs_boxes(&self) -> bool {
        false
    }

    /// The lower bound of point `id`, or `None` to skip it (a filter).
    fn point_bound(&mut self, id: u32) -> Option<f32>;

    /// [`Visitor::point_bound`] of each of `ids` into `out` (the points of
    /// one leaf), for visitors that bound several points faster together.
    /// The default calls `point_bound` for each.
    fn point_bounds(&mut self, ids: &[u32], out: &mut [Option<f32>]) {
        for (o, &id) in out.iter_mut().zip(ids) {
            *o = self.point_bound(id);
        }
    }

    /// [`Visitor::point_bounds`] of points that sit at slots `slot..` of
    /// the index's leaf-list copies (see
    /// [`KdIndex::keep_leaf_lists`](super::KdIndex::keep_leaf_lists)), for
    /// visitors that keep their own data per slot: `filled` says whether
    /// the visitor filled these slots since the copy was made (then it
    /// may read them instead of its points); returns whether it has now
    /// filled them (the search marks the copy filled when every chunk of
    /// it is). The default calls [`Visitor::point_bounds`] and fills
    /// nothing.
    fn slab_point_bounds(
        &mut self,
        ids: &[u32],
        slot: usize,
        filled: bool,
        out: &mut [Option<f32>],
    ) -> bool {
        let _ = (slot, filled);
        self.point_bounds(ids, out);
        false
    }

    /// A hint that point `id` is about to be bounded: a visitor may start
    /// loading what it will read for it (the search calls it while it
    /// walks a leaf's list, for visitors that
    /// [batch](Visitor::batches_points) points); `filled`: the point's
    /// slot of the leaf's copy is filled (see
    /// [`Visitor::slab_point_bounds`]). The default does nothing.
    #[inline(always)]
    fn prefetch(&self, id: u32, filled: bool) {
        let _ = (id, filled);
    }

    /// Whether the search should hand leaves to [`Visitor::point_bounds`]
    /// (else it calls [`Visitor::point_bound`] point by point, which costs
    /// less for cheap bounds). The default is `false`.
    fn batches_points(&self) -> bool {
        false
    }

    /// Whether the bounds that [`Visitor::point_bounds`] (or
    /// [`Visitor::slab_point_bounds`]) gives now are final. A visitor
    /// whose bounds can later be raised to tighter ones (a search that
    /// raises them only once something has been scored) answers `false`
    /// until then: the search marks the run of a leaf bounded meanwhile,
    /// and before it visits a point of such a run while this answers
    /// `true`, it drops the run's points whose bound exceeds
    /// [`Visitor::bound`] and has the others raised at once by
    /// [`Visitor::raise_bounds`]. The default is `true` (nothing to raise).
    /// On a microcontroller (no operating system) the search raises
    /// nothing: bounds that are not final are visited as they are.
    fn bounds_final(&mut self) -> bool {
        true
    }

    /// Raises each `bounds[i]`, a bound this visitor gave point `ids[i]`
    /// while [`Visitor::bounds_final`] answered `false`, to a bound it
    /// would give now: never above the point's true value, so the search
    /// stays exact. The default leaves them as they are.
    fn raise_bounds(&mut self, ids: &[u32], bounds: &mut [f32]) {
        let _ = (ids, bounds);
    }

    /// Point `id`, reached in increasing order of its bound `bound`.
    fn visit(&mut self, id: u32, bound: f32);

    /// Entries whose bound exceeds this are not visited. It may shrink as
    /// points are visited, never grow.
    fn bound(&mut self) -> f32;

    /// Finish delayed work; `true` if anything was done (the search then
    /// re-checks [`Visitor::bound`] before stopping). The default does nothing.
    fn flush(&mut self) -> bool {
        false
    }
}

#[inline]
fn sane(b: f32) -> f32 {
    if b.is_nan() {
        f32::NEG_INFINITY
    } else {
        b
    }
}

/// The points of the leaves that a batching visitor bounded, one *run*
/// per leaf, in the part of the queue's slice that node entries
/// never need.
///
/// A run is a header entry (its `item`: how many points are left) and
/// that many `(bound, id)` entries, in no order but one: the smallest
/// bound is kept last. The queue holds one entry per run, keyed by that
/// smallest bound; popping it visits that point and queues the run again
/// at its next smallest bound. So a leaf costs the queue one entry instead
/// of one per point (most of a leaf's points are never popped: the search
/// stops first), and the queue stays short. Which of several equal bounds
/// comes first is the run's choice, as it was the heap's: a visitor's
/// answer does not depend on that order (ties between candidates go to
/// the lower id).
struct Runs<'r> {
    items: &'r mut [HeapItem],
    used: usize,
}

/// A run being filled ([`Runs::begin`]): where its header sits and where
/// its next point goes.
struct OpenRun {
    start: usize,
    end: usize,
}

impl Runs<'_> {
    /// Starts a run (its header slot is reserved by [`Runs::finish`]).
    #[inline]
    fn begin(&self) -> OpenRun {
        OpenRun {
            start: self.used,
            end: self.used + 1,
        }
    }

    /// Appends as many of `entries` (bound, id) to the open run as the
    /// storage has room for, in order, and returns how many.
    #[inline]
    fn extend(&mut self, run: &mut OpenRun, entries: &[HeapItem]) -> usize {
        let room = self.items.len().saturating_sub(run.end);
        let n = entries.len().min(room);
        match (self.items.get_mut(run.end..run.end + n), entries.get(..n)) {
            (Some(slots), Some(stored)) => {
                slots.copy_from_slice(stored);
                run.end += n;
                n
            }
            _ => 0,
        }
    }

    /// Closes the run: its offset and smallest bound, or `None` if it
    /// holds no point (nothing is kept). `to_raise`: its bounds are not
    /// final (see [`Visitor::bounds_final`]); the header's key marks it.
    #[inline]
    fn finish(&mut self, run: OpenRun, to_raise: bool) -> Option<(u32, f32)> {
        let points = self.items.get_mut(run.start + 1..run.end)?;
        let n = points.len() as u32;
        let key = min_last(points)?;
        let mark = if to_raise { TO_RAISE } else { 0.0 };
        *self.items.get_mut(run.start)? = HeapItem::new(mark, n);
        self.used = run.end;
        Some((run.start as u32, key))
    }

    /// Whether the run at `offset` is marked to be raised.
    #[inline]
    fn to_raise(&self, offset: u32) -> bool {
        self.items
            .get(offset as usize)
            .is_some_and(|h| h.key() == TO_RAISE)
    }

    /// Raises the run at `offset` (see [`Visitor::bounds_final`]): drops
    /// its points whose bound exceeds `bound`, has the visitor raise the
    /// others, drops again those whose raised bound exceeds `bound`, and
    /// clears the mark. Returns the run's new smallest bound, `None` if no
    /// point is left.
    fn raise<X, V: Visitor<X>>(&mut self, offset: u32, bound: f32, visitor: &mut V) -> Option<f32> {
        let start = offset as usize;
        let n = self.items.get(start)?.item() as usize;
        let points = self.items.get_mut(start + 1..start + 1 + n)?;
        // Up to a chunk of the points within `bound` at a time, raised
        // and written back over the points already read.
        let mut kept = 0;
        let mut at = 0;
        while at < n {
            let mut ids = [0u32; LEAF_CHUNK];
            let mut keys = [0.0f32; LEAF_CHUNK];
            let mut k = 0;
            while at < n && k < LEAF_CHUNK {
                let p = points[at];
                if p.key() <= bound {
                    ids[k] = p.item();
                    keys[k] = p.key();
                    k += 1;
                }
                at += 1;
            }
            visitor.raise_bounds(&ids[..k], &mut keys[..k]);
            for (&id, &key) in ids[..k].iter().zip(&keys[..k]) {
                let key = sane(key);
                if key <= bound {
                    points[kept] = HeapItem::new(key, id);
                    kept += 1;
                }
            }
        }
        *self.items.get_mut(start)? = HeapItem::new(0.0, kept as u32);
        min_last(self.items.get_mut(start + 1..start + 1 + kept)?)
    }

    /// Removes the smallest point of the run at `offset` (its id and
    /// bound) and returns it with the run's next smallest bound, if any
    /// point is left.
    #[inline]
    fn take(&mut self, offset: u32) -> Option<(HeapItem, Option<f32>)> {
        let start = offset as usize;
        let header = *self.items.get(start)?;
        let n = header.item() as usize;
        let points = self.items.get_mut(start + 1..start + 1 + n)?;
        let (last, rest) = points.split_last_mut()?;
        let last = *last;
        let next = min_last(rest);
        // The mark (see `finish`) stays.
        *self.items.get_mut(start)? = HeapItem::new(header.key(), (n - 1) as u32);
        Some((last, next))
    }
}

/// Moves the entry with the smallest key to the end of `points` (the first
/// of equal keys) and returns that key; `None` for no points.
#[inline]
fn min_last(points: &mut [HeapItem]) -> Option<f32> {
    let mut best = 0;
    let mut key = points.first()?.key();
    for (i, p) in points.iter().enumerate().skip(1) {
        if p.key() < key {
            key = p.key();
            best = i;
        }
    }
    let last = points.len() - 1;
    points.swap(best, last);
    Some(key)
}

/// The visitor's bounds of the first `N` of `cells` (index nodes, with
/// their indices) in one [`Visitor::box_bounds`] call, then `+∞`.
#[inline(always)]
fn bounds_of<X: Vector, V: Visitor<X>, const N: usize>(
    visitor: &mut V,
    cells: &[(usize, &KdNode<X>); 4],
) -> [f32; 4] {
    let node = |i: usize| cells[i.min(3)].1;
    let b: [f32; N] = visitor.box_bounds(
        core::array::from_fn(|i| node(i).lo()),
        core::array::from_fn(|i| node(i).hi()),
        core::array::from_fn(|i| node(i).key_lo()),
    );
    core::array::from_fn(|i| b.get(i).copied().unwrap_or(f32::INFINITY))
}

impl<X: Vector> KdIndex<'_, X> {
    /// Visits the indexed points in increasing order of the visitor's lower
    /// bound until the next bound exceeds [`Visitor::bound`] (see the module
    /// docs). NaN bounds count as −∞ (always visited).
    ///
    /// Returns the number of points visited.
    pub fn best_first<V: Visitor<X>>(&mut self, visitor: &mut V) -> usize {
        if self.is_empty() {
            return 0;
        }
        let nodes = &self.nodes[..self.used as usize];
        let links = &*self.links;
        // On a microcontroller (no operating system) the copies are
        // compiled out: its RAM has no room for them, and its image none
        // for their code.
        let mut lists = if visitor.batches_points() && cfg!(not(target_os = "none")) {
            self.lists.as_mut()
        } else {
            None
        };
        // Node entries never exceed the reachable nodes; points get the
        // rest: as single entries for a visitor that bounds points one by
        // one, as runs (one queue entry per opened leaf) for one that
        // bounds a leaf at once. The queue then never holds more
        // entries than reachable nodes: each is a node or the run of an
        // opened leaf, and each node is queued or opened once. Runs are
        // used only where the room holds a few leaves: the slots of a run
        // are not reused within a query, those of single entries are, so
        // with a queue little longer than the node pool (the firmware's)
        // single entries visit fewer points out of order.
        let point_room = self.heap.len().saturating_sub(self.live_nodes as usize);
        let batches = visitor.batches_points();
        let pairs = visitor.pairs_boxes();
        let use_runs = batches && point_room >= RUN_ROOM_MIN;
        let (queue, run_items) = if use_runs {
            let split = (self.live_nodes as usize).min(self.heap.len());
            self.heap.split_at_mut(split)
        } else {
            (&mut self.heap[..], &mut [][..])
        };
        let mut heap = MinHeap::new(queue);
        let mut runs = Runs {
            items: run_items,
            used: 0,
        };

        let mut queued_points = 0usize;
        let mut visited = 0usize;
        let root = &nodes[0];
        // The entry to process next without a trip through the heap: the
        // nearer child of the node just expanded, when nothing queued is nearer.
        let mut next = Some(HeapItem::new(
            sane(visitor.box_bound(root.lo(), root.hi(), root.key_lo())),
            0,
        ));
        loop {
            let b = visitor.bound();
            let bound = if b.is_nan() { f32::INFINITY } else { b };
            let entry = match next.take() {
                Some(e) if e.key() <= bound => e,
                _ => match heap.peek() {
                    Some(top) if top.key() <= bound => {
                        heap.pop();
                        top
                    }
                    _ => {
                        if visitor.flush() {
                            continue;
                        }
                        break;
                    }
                },
            };
            let item = entry.item();
            if item & POINT != 0 {
                queued_points -= 1;
                visitor.visit(item & !POINT, entry.key());
                visited += 1;
                continue;
            }
            if use_runs && item & RUN != 0 {
                let offset = item & !RUN;
                // A run marked to be raised is raised once and goes back
                // in the queue at its new smallest bound; any other gives
                // up its smallest point.
                let (point, rest) =
                    if RAISES_RUNS && runs.to_raise(offset) && visitor.bounds_final() {
                        (None, runs.raise(offset, bound, visitor))
                    } else {
                        match runs.take(offset) {
                            Some((point, rest)) => (Some(point), rest),
                            None => continue,
                        }
                    };
                if let Some(key) = rest {
                    // Next without a trip through the queue when nothing
                    // queued is smaller (or, which cannot happen, the
                    // queue is full).
                    if heap.peek().is_none_or(|t| key <= t.key()) || heap.push(key, item).is_err() {
                        next = Some(HeapItem::new(key, item));
                    }
                }
                if let Some(point) = point {
                    visitor.visit(point.item(), point.key());
                    visited += 1;
                }
                continue;
            }
            let Some(node) = nodes.get(item as usize) else {
                continue;
            };
            if node.is_leaf() && !batches {
                let mut id = node.child;
                while let Some(&link) = links.get(id as usize) {
                    let next_id = link.0;
                    if let Some(lb) = visitor.point_bound(id) {
                        let lb = sane(lb);
                        if lb <= bound {
                            if queued_points < point_room && heap.push(lb, id | POINT).is_ok() {
                                queued_points += 1;
                            } else {
                                visitor.visit(id, lb);
                                visited += 1;
                            }
                        }
                    }
                    id = next_id;
                }
            } else if node.is_leaf() {
                // The leaf's points, bounded LEAF_CHUNK at a time, kept as
                // one run.
                let mut ids = [0u32; LEAF_CHUNK];
                let mut bounds = [None; LEAF_CHUNK];
                let mut run = runs.begin();
                // The leaf's contiguous copy if kept, else its list.
                let copy = lists
                    .as_mut()
                    .and_then(|l| l.list(item as usize, node.child, links));
                let mut id = node.child;
                let mut at = 0usize;
                // Whether every chunk of the copy left the visitor's slots filled.
                let mut filled_all = true;
                // Asked before the leaf's points are bounded: a visit
                // among them (no room in the run storage) can flush.
                let to_raise = RAISES_RUNS && use_runs && !visitor.bounds_final();
                loop {
                    let mut k = 0;
                    if let Some(copy) = copy {
                        let rest = copy.ids.get(at..).unwrap_or(&[]);
                        for (slot, &pid) in ids.iter_mut().zip(rest) {
                            visitor.prefetch(pid, copy.filled);
                            *slot = pid;
                            k += 1;
                        }
                    } else {
                        while let (Some(&link), true) = (links.get(id as usize), k < LEAF_CHUNK) {
                            visitor.prefetch(id, false);
                            ids[k] = id;
                            k += 1;
                            id = link.0;
                        }
                    }
                    if k == 0 {
                        break;
                    }
                    if let Some(copy) = copy {
                        filled_all &= visitor.slab_point_bounds(
                            &ids[..k],
                            copy.start + at,
                            copy.filled,
                            &mut bounds[..k],
                        );
                        at += k;
                    } else {
                        visitor.point_bounds(&ids[..k], &mut bounds[..k]);
                    }
                    let mut kept = [HeapItem::EMPTY; LEAF_CHUNK];
                    let mut m = 0;
                    for (&pid, lb) in ids[..k].iter().zip(&bounds[..k]) {
                        let Some(lb) = *lb else { continue };
                        let lb = sane(lb);
                        if lb <= bound {
                            kept[m] = HeapItem::new(lb, pid);
                            m += 1;
                        }
                    }
                    if use_runs {
                        // What the run storage has no room for is visited now.
                        let stored = runs.extend(&mut run, &kept[..m]);
                        for p in kept[..m].iter().skip(stored) {
                            visitor.visit(p.item(), p.key());
                            visited += 1;
                        }
                    } else {
                        for p in &kept[..m] {
                            if queued_points < point_room
                                && heap.push(p.key(), p.item() | POINT).is_ok()
                            {
                                queued_points += 1;
                            } else {
                                visitor.visit(p.item(), p.key());
                                visited += 1;
                            }
                        }
                    }
                }
                if filled_all && copy.is_some_and(|c| !c.filled) {
                    if let Some(l) = lists.as_mut() {
                        l.set_filled(item as usize);
                    }
                }
                if let Some((offset, key)) = runs.finish(run, to_raise) {
                    // The queue holds at most one entry per reachable
                    // node (see above): this push fits.
                    let entry = HeapItem::new(key, offset | RUN);
                    if heap.peek().is_none_or(|t| key <= t.key()) {
                        next = Some(entry);
                    } else {
                        let _ = heap.push(key, offset | RUN);
                    }
                }
            } else if node.is_inner() {
                let c = node.child as usize;
                let live = |k: usize| nodes.get(k).filter(|n| n.count() > 0);
                match (live(c), live(c + 1)) {
                    // Both children bounded together, and a child that is
                    // split into two live cells replaced by them (its
                    // grandchildren lie within it, so their bounds stand
                    // for it, no lower): up to four cells in one call,
                    // which costs about what two do, and a level of the
                    // queue skipped.
                    (Some(a), Some(b)) if pairs => {
                        let mut cells = [(c, a); 4];
                        let mut m = 0;
                        for (k, child) in [(c, a), (c + 1, b)] {
                            let g = child.child as usize;
                            match (child.is_inner(), live(g), live(g + 1)) {
                                (true, Some(g0), Some(g1)) => {
                                    cells[m] = (g, g0);
                                    cells[m + 1] = (g + 1, g1);
                                    m += 2;
                                }
                                _ => {
                                    cells[m] = (k, child);
                                    m += 1;
                                }
                            }
                        }
                        let lbs = match m {
                            2 => bounds_of::<X, V, 2>(visitor, &cells),
                            3 => bounds_of::<X, V, 3>(visitor, &cells),
                            _ => bounds_of::<X, V, 4>(visitor, &cells),
                        };
                        let mut kids = [None; 4];
                        for ((slot, &(k, _)), lb) in kids.iter_mut().zip(&cells[..m]).zip(lbs) {
                            let lb = sane(lb);
                            if lb <= bound {
                                *slot = Some(HeapItem::new(lb, k as u32));
                            }
                        }
                        // The nearest cell next (the first of equal ones),
                        // the others queued. Node pushes cannot fail: the
                        // heap is at least as long as the pool.
                        let mut near: Option<(usize, HeapItem)> = None;
                        for (i, kid) in kids.iter().enumerate() {
                            if let Some(k) = kid {
                                if near.is_none_or(|(_, n)| k.key() < n.key()) {
                                    near = Some((i, *k));
                                }
                            }
                        }
                        for (i, kid) in kids.iter().enumerate() {
                            if let (Some(k), false) = (kid, near.is_some_and(|(j, _)| j == i)) {
                                let _ = heap.push(k.key(), k.item());
                            }
                        }
                        if let Some((_, n)) = near {
                            if heap.peek().is_none_or(|t| n.key() <= t.key()) {
                                next = Some(n);
                            } else {
                                let _ = heap.push(n.key(), n.item());
                            }
                        }
                    }
                    _ => {
                        let mut kids = [None, None];
                        for (slot, k) in kids.iter_mut().zip([c, c + 1]) {
                            if let Some(child) = live(k) {
                                let lb =
                                    sane(visitor.box_bound(child.lo(), child.hi(), child.key_lo()));
                                if lb <= bound {
                                    *slot = Some(HeapItem::new(lb, k as u32));
                                }
                            }
                        }
                        let (near, far) = match kids {
                            [Some(a), Some(b)] if b.key() < a.key() => (Some(b), Some(a)),
                            [a, b] => (a.or(b), a.and(b)),
                        };
                        // Node pushes cannot fail: the heap is at least as
                        // long as the pool.
                        if let Some(f) = far {
                            let _ = heap.push(f.key(), f.item());
                        }
                        if let Some(n) = near {
                            if heap.peek().is_none_or(|t| n.key() <= t.key()) {
                                next = Some(n);
                            } else {
                                let _ = heap.push(n.key(), n.item());
                            }
                        }
                    }
                }
            }
        }
        visited
    }

    /// The nearest point to `target` under the index's metric, with its
    /// distance. Ties go to the lower id, as in a scan.
    pub fn nearest<P: PointSource<X> + ?Sized>(
        &mut self,
        src: &P,
        target: &X,
    ) -> Option<(u32, f32)> {
        self.nearest_where(src, target, |_| true)
    }

    /// The nearest point among those `keep` accepts.
    pub fn nearest_where<P: PointSource<X> + ?Sized, F: FnMut(u32) -> bool>(
        &mut self,
        src: &P,
        target: &X,
        keep: F,
    ) -> Option<(u32, f32)> {
        let mut out = [(0u32, 0.0f32)];
        let n = self.k_nearest_where(src, target, &mut out, keep);
        (n == 1).then_some(out[0])
    }

    /// The `out.len()` nearest points, sorted by `(distance, id)`, written to
    /// `out`; returns how many were found (fewer when the index holds fewer).
    pub fn k_nearest<P: PointSource<X> + ?Sized>(
        &mut self,
        src: &P,
        target: &X,
        out: &mut [(u32, f32)],
    ) -> usize {
        self.k_nearest_where(src, target, out, |_| true)
    }

    /// [`KdIndex::k_nearest`] among the points `keep` accepts.
    pub fn k_nearest_where<P: PointSource<X> + ?Sized, F: FnMut(u32) -> bool>(
        &mut self,
        src: &P,
        target: &X,
        out: &mut [(u32, f32)],
        keep: F,
    ) -> usize {
        if out.is_empty() {
            return 0;
        }
        let metric = self.metric;
        let mut v = Knn {
            src,
            metric,
            target: *target,
            out,
            n: 0,
            keep,
        };
        self.best_first(&mut v);
        v.n
    }

    /// Calls `f(id, distance)` for every point within `radius` of `target`
    /// (distance ≤ radius), in increasing distance as long as the search
    /// queue has room for the points found (a heap longer than the node pool
    /// by the number of points in the ball), in an unspecified but
    /// deterministic order beyond. Returns how many.
    pub fn within<P: PointSource<X> + ?Sized, F: FnMut(u32, f32)>(
        &mut self,
        src: &P,
        target: &X,
        radius: f32,
        f: F,
    ) -> usize {
        let metric = self.metric;
        let mut v = Ball {
            src,
            metric,
            target: *target,
            radius,
            f,
        };
        self.best_first(&mut v)
    }
}

/// k nearest under the metric.
struct Knn<'a, P: ?Sized, X, F> {
    src: &'a P,
    metric: super::Metric<X>,
    target: X,
    out: &'a mut [(u32, f32)],
    n: usize,
    keep: F,
}

impl<P: PointSource<X> + ?Sized, X: Vector, F: FnMut(u32) -> bool> Visitor<X> for Knn<'_, P, X, F> {
    fn box_bound(&mut self, lo: &X, hi: &X, _key_lo: f32) -> f32 {
        self.metric.box_distance(lo, hi, &self.target)
    }

    fn point_bound(&mut self, id: u32) -> Option<f32> {
        if !(self.keep)(id) {
            return None;
        }
        let p = self.src.point(id)?;
        Some(self.metric.distance(&p, &self.target))
    }

    fn visit(&mut self, id: u32, d: f32) {
        let k = self.out.len();
        let key = (d, id);
        let less = |a: (f32, u32), b: (u32, f32)| a.0 < b.1 || (a.0 == b.1 && a.1 < b.0);
        if self.n == k {
            match self.out.last() {
                Some(&last) if less(key, last) => self.n -= 1,
                _ => return,
            }
        }
        // Insertion into the sorted prefix.
        let mut i = self.n;
        while i > 0 && less(key, self.out[i - 1]) {
            self.out[i] = self.out[i - 1];
            i -= 1;
        }
        self.out[i] = (id, d);
        self.n += 1;
    }

    fn bound(&mut self) -> f32 {
        if self.n == self.out.len() {
            self.out.last().map_or(f32::INFINITY, |l| l.1)
        } else {
            f32::INFINITY
        }
    }
}

/// Every point within a radius.
struct Ball<'a, P: ?Sized, X, F> {
    src: &'a P,
    metric: super::Metric<X>,
    target: X,
    radius: f32,
    f: F,
}

impl<P: PointSource<X> + ?Sized, X: Vector, F: FnMut(u32, f32)> Visitor<X> for Ball<'_, P, X, F> {
    fn box_bound(&mut self, lo: &X, hi: &X, _key_lo: f32) -> f32 {
        self.metric.box_distance(lo, hi, &self.target)
    }

    fn point_bound(&mut self, id: u32) -> Option<f32> {
        let p = self.src.point(id)?;
        let d = self.metric.distance(&p, &self.target);
        // Points beyond the radius (or at NaN distance) are not reported.
        (d <= self.radius).then_some(d)
    }

    fn visit(&mut self, id: u32, d: f32) {
        (self.f)(id, d);
    }

    fn bound(&mut self) -> f32 {
        self.radius
    }
}
