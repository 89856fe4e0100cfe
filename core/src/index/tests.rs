//! Index tests: metric queries against brute force, random insert/remove
//! sequences with id reuse, structure invariants, rebuilds.

extern crate std;
use std::vec;
use std::vec::Vec;

use super::*;
use crate::rng::Rng;
use crate::system::dubins::DubinsCar;
use core::f32::consts::PI;

struct Store {
    links: Vec<Link>,
    nodes: Vec<KdNode<[f32; 3]>>,
    heap: Vec<HeapItem>,
}

impl Store {
    fn new(ids: usize, nodes: usize, heap: usize) -> Self {
        Store {
            links: vec![Link::EMPTY; ids],
            nodes: vec![KdNode::EMPTY; nodes],
            heap: vec![HeapItem::EMPTY; heap],
        }
    }
    fn index(&mut self, bucket: usize) -> KdIndex<'_, [f32; 3]> {
        let storage = IndexStorage {
            links: &mut self.links,
            nodes: &mut self.nodes,
            heap: &mut self.heap,
        };
        KdIndex::new(storage, Metric::of(&DubinsCar::default()), bucket).unwrap()
    }
}

fn random_point(rng: &mut Rng, clustered: bool) -> [f32; 3] {
    if clustered {
        // Points on a few short lines, many duplicates: hard for splits.
        let line = rng.below(4) as f32;
        let t = (rng.below(50) as f32) * 0.1;
        [line, t, if rng.chance(0.5) { PI - 1e-6 } else { -PI }]
    } else {
        [
            rng.range(0.0, 20.0),
            rng.range(0.0, 20.0),
            rng.range(-PI, PI),
        ]
    }
}

fn brute(points: &[Option<[f32; 3]>], metric: &Metric<[f32; 3]>, t: &[f32; 3]) -> Vec<(u32, f32)> {
    let mut v: Vec<(u32, f32)> = points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.map(|p| (i as u32, metric.distance(&p, t))))
        .collect();
    v.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap().then(a.0.cmp(&b.0)));
    v
}

struct Src<'a>(&'a [Option<[f32; 3]>]);
impl PointSource<[f32; 3]> for Src<'_> {
    fn point(&self, id: u32) -> Option<[f32; 3]> {
        self.0.get(id as usize).copied().flatten()
    }
}

/// Random inserts and removes (ids reused lowest-first, like the arena's
/// free list reuses slots), checked against brute force after every phase.
fn churn(seed: u64, clustered: bool, bucket: usize, node_pool: usize) {
    const IDS: usize = 600;
    let mut rng = Rng::seed(seed);
    let mut store = Store::new(IDS, node_pool, node_pool + 64);
    let mut index = store.index(bucket);
    let metric = *index.metric();
    let mut points: Vec<Option<[f32; 3]>> = vec![None; IDS];
    for round in 0..6 {
        // Grow.
        for _ in 0..250 {
            if let Some(id) = points.iter().position(|p| p.is_none()) {
                points[id] = Some(random_point(&mut rng, clustered));
                index.insert(&Src(&points), id as u32).unwrap();
            }
        }
        // Shrink: remove a random half of the live points.
        for id in 0..IDS {
            if points[id].is_some() && rng.chance(0.5) {
                assert!(index.remove(&Src(&points), id as u32));
                points[id] = None;
            }
        }
        assert!(!index.remove(&Src(&points), IDS as u32 + 5));
        index.check(&Src(&points));
        let live = points.iter().filter(|p| p.is_some()).count();
        assert_eq!(index.len(), live, "round {round}");
        for q in 0..40 {
            let t = if q % 4 == 0 {
                // Unwrapped target angles must work too.
                let mut t = random_point(&mut rng, clustered);
                t[2] += 2.0 * PI;
                t
            } else {
                random_point(&mut rng, clustered)
            };
            let all = brute(&points, &metric, &t);
            assert_eq!(
                index.nearest(&Src(&points), &t),
                all.first().copied(),
                "nearest"
            );
            let mut out = [(0u32, 0.0f32); 7];
            let k = index.k_nearest(&Src(&points), &t, &mut out);
            assert_eq!(&out[..k], &all[..k.min(all.len())], "k-nearest");
            assert_eq!(k, all.len().min(7));
            let r = rng.range(0.0, 4.0);
            let mut got = Vec::new();
            let n = index.within(&Src(&points), &t, r, |id, d| got.push((id, d)));
            assert_eq!(n, got.len());
            // Increasing distance while the queue has room; same set as brute force.
            if node_pool >= 100 {
                assert!(got.windows(2).all(|w| w[0].1 <= w[1].1));
            }
            got.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap().then(a.0.cmp(&b.0)));
            let want: Vec<_> = all.iter().copied().filter(|p| p.1 <= r).collect();
            assert_eq!(got, want, "radius {r}");
            // A filtered nearest.
            let even = index.nearest_where(&Src(&points), &t, |id| id % 2 == 0);
            assert_eq!(even, all.iter().copied().find(|p| p.0 % 2 == 0));
        }
    }
}

#[test]
fn queries_match_brute_force_under_churn() {
    churn(1, false, 8, 400);
    churn(2, false, 3, 400);
}

#[test]
fn clustered_duplicates_and_wrapping_angles() {
    churn(3, true, 4, 400);
}

#[test]
fn a_tiny_node_pool_degrades_but_stays_exact() {
    // Leaves overflow their buckets and rebuilds kick in.
    churn(4, false, 4, 6);
    churn(5, true, 2, 3);
}

#[test]
fn refuses_what_it_cannot_hold() {
    let mut store = Store::new(4, 4, 8);
    let mut index = store.index(2);
    let pts = [[0.0f32; 3], [f32::NAN, 0.0, 0.0], [1.0; 3], [2.0; 3]];
    assert_eq!(index.insert(&pts[..], 9), Err(IndexError::Full));
    assert_eq!(index.insert(&pts[..], 1), Err(IndexError::NotFinite));
    assert_eq!(
        index.insert(&Src(&[None; 4]), 0),
        Err(IndexError::NoSuchPoint)
    );
    index.insert(&pts[..], 0).unwrap();
    index.insert(&pts[..], 0).unwrap(); // re-insert moves, does not duplicate
    assert_eq!(index.len(), 1);
    index.clear();
    assert!(index.is_empty() && index.nearest(&pts[..], &[0.0; 3]).is_none());
    let mut s2 = Store::new(4, 4, 2);
    let bad = IndexStorage {
        links: &mut s2.links,
        nodes: &mut s2.nodes[..0],
        heap: &mut s2.heap,
    };
    assert_eq!(
        KdIndex::new(bad, Metric::of(&DubinsCar::default()), 4).err(),
        Some(IndexError::BadStorage)
    );
}

#[test]
fn a_point_that_moved_in_its_source_is_still_removed() {
    let mut store = Store::new(64, 64, 128);
    let mut index = store.index(2);
    let mut pts = vec![[0.0f32; 3]; 64];
    let mut rng = Rng::seed(9);
    for i in 0..64 {
        pts[i] = random_point(&mut rng, false);
        index.insert(&pts[..], i as u32).unwrap();
    }
    pts[10] = [100.0, -50.0, 0.0];
    assert!(index.remove(&pts[..], 10));
    assert!(!index.contains(10));
    assert_eq!(index.len(), 63);
    let live: Vec<Option<[f32; 3]>> = pts
        .iter()
        .enumerate()
        .map(|(i, p)| (i != 10).then_some(*p))
        .collect();
    index.check(&Src(&live));
}

#[test]
fn box_distance_never_exceeds_a_contained_point() {
    let metric = Metric::of(&DubinsCar::default());
    let mut rng = Rng::seed(21);
    for _ in 0..20_000 {
        let a = random_point(&mut rng, false);
        let b = random_point(&mut rng, false);
        let mut lo = a;
        let mut hi = a;
        for i in 0..3 {
            lo[i] = lo[i].min(b[i]);
            hi[i] = hi[i].max(b[i]);
        }
        let p = [
            rng.range(lo[0], hi[0]),
            rng.range(lo[1], hi[1]),
            rng.range(lo[2], hi[2]),
        ];
        let mut t = random_point(&mut rng, false);
        if rng.chance(0.1) {
            t[2] = lo[2] - 1e-7; // right at an angular edge
        }
        assert!(metric.box_distance(&lo, &hi, &t) <= metric.distance(&p, &t));
        assert!(metric.box_distance(&lo, &hi, &a) <= metric.distance(&a, &a) + 1e-30);
    }
}

#[test]
fn point_set_ids_and_reuse() {
    let mut coords = vec![[0.0f32; 3]; 32];
    let mut store = Store::new(32, 32, 64);
    let storage = IndexStorage {
        links: &mut store.links,
        nodes: &mut store.nodes,
        heap: &mut store.heap,
    };
    let mut set =
        PointSet::new(&mut coords, storage, Metric::of(&DubinsCar::default()), 2).unwrap();
    let mut rng = Rng::seed(2);
    for i in 0..32 {
        assert_eq!(set.push(random_point(&mut rng, false)), Ok(i));
    }
    assert_eq!(set.push([0.0; 3]), Err(IndexError::Full));
    assert!(set.remove(5));
    assert!(set.get(5).is_none());
    set.insert(5, [1.0, 1.0, 0.0]).unwrap();
    assert_eq!(set.nearest(&[1.0, 1.0, 0.0]), Some((5, 0.0)));
    assert_eq!(set.len(), 32);
}

#[test]
fn frontier_growth_stays_shallow_and_rebuild_frees_nodes() {
    // Points along a line, inserted in order: a planner's frontier pushing
    // into the same leaf, which degenerates an incremental kd-tree into a chain.
    const N: usize = 5000;
    let nodes = IndexStorage::<[f32; 3]>::nodes_for(N, 4);
    let mut store = Store::new(N, nodes, nodes + 64);
    let mut index = store.index(4);
    let mut pts = vec![[0.0f32; 3]; N];
    for i in 0..N {
        pts[i] = [i as f32 * 0.01, (i % 7) as f32 * 1e-3, 0.0];
        index.insert(&pts[..], i as u32).unwrap();
    }
    index.check(&pts[..]);
    let limit = 3 * (usize::BITS - (N / 4 + 1).leading_zeros()) as usize / 2 + 3;
    assert!(index.depth() <= limit, "depth {} > {limit}", index.depth());
    let metric = *index.metric();
    let all: Vec<Option<[f32; 3]>> = pts.iter().map(|p| Some(*p)).collect();
    let mut rng = Rng::seed(4);
    for _ in 0..200 {
        let t = [
            rng.range(-1.0, 51.0),
            rng.range(-1.0, 1.0),
            rng.range(-PI, PI),
        ];
        assert_eq!(
            index.nearest(&pts[..], &t),
            brute(&all, &metric, &t).first().copied()
        );
    }
    // Remove 90 %, rebuild: far fewer nodes, same answers.
    let before = index.nodes_used();
    let mut live = all.clone();
    for (i, slot) in live.iter_mut().enumerate() {
        if i % 10 != 0 {
            assert!(index.remove(&pts[..], i as u32));
            *slot = None;
        }
    }
    index.rebuild(&Src(&live));
    index.check(&Src(&live));
    assert!(
        index.nodes_used() * 5 < before,
        "{} vs {before}",
        index.nodes_used()
    );
    for _ in 0..200 {
        let t = [
            rng.range(-1.0, 51.0),
            rng.range(-1.0, 1.0),
            rng.range(-PI, PI),
        ];
        assert_eq!(
            index.nearest(&Src(&live), &t),
            brute(&live, &metric, &t).first().copied()
        );
    }
}

#[test]
fn frontier_churn_with_a_small_pool() {
    // A drifting frontier (rebalances), a pool a quarter of the recommended
    // size (exhaustion, full rebuilds) and removals, checked throughout.
    const N: usize = 3000;
    let pool = IndexStorage::<[f32; 3]>::nodes_for(N, 4) / 4;
    let mut store = Store::new(N, pool, pool + 16);
    let mut index = store.index(4);
    let metric = *index.metric();
    let mut pts: Vec<Option<[f32; 3]>> = vec![None; N];
    let mut rng = Rng::seed(77);
    let mut front = 0.0f32;
    for step in 0..20_000 {
        if rng.chance(0.4) {
            let id = rng.below(N as u32);
            let had = pts[id as usize].is_some();
            assert_eq!(index.remove(&Src(&pts), id), had);
            pts[id as usize] = None;
        } else if let Some(id) = pts.iter().position(|p| p.is_none()) {
            front += 0.003;
            pts[id] = Some([
                front + rng.range(0.0, 0.5),
                rng.range(0.0, 2.0),
                rng.range(-PI, PI),
            ]);
            index.insert(&Src(&pts), id as u32).unwrap();
        }
        if step % 500 == 0 {
            index.check(&Src(&pts));
            let t = [front * rng.unit(), rng.range(0.0, 2.0), rng.range(-PI, PI)];
            assert_eq!(
                index.nearest(&Src(&pts), &t),
                brute(&pts, &metric, &t).first().copied()
            );
        }
    }
    index.check(&Src(&pts));
}

/// k nearest through a visitor that bounds a leaf's points at once, so
/// the search keeps them as runs; records the order of its visits.
struct BatchedKnn<'a> {
    src: Src<'a>,
    metric: Metric<[f32; 3]>,
    target: [f32; 3],
    k: usize,
    best: Vec<(u32, f32)>,
    visits: Vec<f32>,
}

impl search::Visitor<[f32; 3]> for BatchedKnn<'_> {
    fn box_bound(&mut self, lo: &[f32; 3], hi: &[f32; 3], _key_lo: f32) -> f32 {
        self.metric.box_distance(lo, hi, &self.target)
    }

    fn point_bound(&mut self, id: u32) -> Option<f32> {
        let p = self.src.point(id)?;
        Some(self.metric.distance(&p, &self.target))
    }

    fn batches_points(&self) -> bool {
        true
    }

    fn visit(&mut self, id: u32, d: f32) {
        self.visits.push(d);
        self.best.push((id, d));
        self.best
            .sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap().then(a.0.cmp(&b.0)));
        self.best.truncate(self.k);
    }

    fn bound(&mut self) -> f32 {
        if self.best.len() == self.k {
            self.best[self.k - 1].1
        } else {
            f32::INFINITY
        }
    }
}

impl<'a> BatchedKnn<'a> {
    /// A visitor for the `k` nearest of `points` to `target`, before the
    /// search.
    fn new(
        points: &'a [Option<[f32; 3]>],
        metric: Metric<[f32; 3]>,
        target: [f32; 3],
        k: usize,
    ) -> Self {
        BatchedKnn {
            src: Src(points),
            metric,
            target,
            k,
            best: Vec::new(),
            visits: Vec::new(),
        }
    }
}

/// The `k` nearest points to `target` through [`BatchedKnn`]: the
/// visitor after the search.
fn batched_knn<'a>(
    index: &mut KdIndex<'_, [f32; 3]>,
    points: &'a [Option<[f32; 3]>],
    metric: Metric<[f32; 3]>,
    target: [f32; 3],
    k: usize,
) -> BatchedKnn<'a> {
    let mut v = BatchedKnn::new(points, metric, target, k);
    index.best_first(&mut v);
    v
}

/// Runs of leaf points: the k nearest equal brute force, with a queue
/// that has room for every run (then points come in increasing bound, as
/// single entries did), with none (every run is visited when its leaf is
/// opened), and with leaves of duplicates longer than one chunk; and so
/// they do through [`LazyKnn`], whose runs bounded loosely are raised
/// before their points are visited.
#[test]
fn leaf_runs_stay_exact_with_and_without_room() {
    const IDS: usize = 400;
    let mut raised = 0;
    // (seed, clustered, node pool, queue slots beyond the pool): a pool
    // of 40 runs out, so leaves hold far more than one chunk and every
    // node is live; then 0–20 extra slots are too few for runs (single
    // entries, as for the firmware's queue), 70 hold runs but not all
    // of them (the rest is visited at once).
    for (seed, clustered, pool, extra) in [
        (1, false, 160, 512),
        (2, true, 160, 512),
        (3, false, 40, 0),
        (4, true, 40, 0),
        (5, false, 40, 20),
        (6, true, 160, 9),
        (7, true, 40, 70),
        (8, false, 12, 70),
    ] {
        let mut rng = Rng::seed(seed);
        let mut store = Store::new(IDS, pool, pool + extra);
        let mut index = store.index(16);
        let metric = *index.metric();
        let mut points: Vec<Option<[f32; 3]>> = vec![None; IDS];
        for id in 0..IDS {
            points[id] = Some(random_point(&mut rng, clustered));
            index.insert(&Src(&points), id as u32).unwrap();
        }
        for q in 0..30 {
            let target = random_point(&mut rng, clustered);
            let k = 1 + q % 9;
            let v = batched_knn(&mut index, &points, metric, target, k);
            let all = brute(&points, &metric, &target);
            assert_eq!(v.best, all[..k], "seed {seed}, query {q}");
            let lazy = lazy_knn(&mut index, &points, metric, target, k);
            assert_eq!(lazy.inner.best, all[..k], "seed {seed}, query {q}, raised");
            raised += lazy.raised;
            // With room for every run, every point visited once the
            // visitor holds `k` points comes with its raised bound;
            // without, points are visited as they are bounded (single
            // entries, or the runs' overflow).
            if extra >= 512 {
                assert!(
                    lazy.loose_visits <= k,
                    "seed {seed}, query {q}: {} loose visits",
                    lazy.loose_visits
                );
                assert!(
                    v.visits.windows(2).all(|w| w[0] <= w[1]),
                    "seed {seed}, query {q}: visits out of order"
                );
            }
        }
    }
    assert!(raised > 0, "no run was raised");
}

/// k nearest through a batching visitor whose point bounds are half the
/// distance (loose, still lower bounds) until it holds `k` points, and
/// the distance itself from then on: the search must have the runs of
/// leaves bounded before that raised ([`search::Visitor::raise_bounds`])
/// before it visits their points.
struct LazyKnn<'a> {
    inner: BatchedKnn<'a>,
    /// Points visited with a bound that is not the distance.
    loose_visits: usize,
    /// Bounds raised.
    raised: usize,
}

impl search::Visitor<[f32; 3]> for LazyKnn<'_> {
    fn box_bound(&mut self, lo: &[f32; 3], hi: &[f32; 3], key_lo: f32) -> f32 {
        self.inner.box_bound(lo, hi, key_lo)
    }

    fn point_bound(&mut self, id: u32) -> Option<f32> {
        let d = self.inner.point_bound(id)?;
        Some(if self.bounds_final() { d } else { 0.5 * d })
    }

    fn batches_points(&self) -> bool {
        true
    }

    fn bounds_final(&mut self) -> bool {
        self.inner.best.len() == self.inner.k
    }

    fn raise_bounds(&mut self, ids: &[u32], bounds: &mut [f32]) {
        for (&id, b) in ids.iter().zip(bounds) {
            let d = self.inner.point_bound(id).unwrap();
            assert_eq!(*b, 0.5 * d, "raised twice, or not bounded before");
            *b = d;
            self.raised += 1;
        }
    }

    fn visit(&mut self, id: u32, bound: f32) {
        let d = self.inner.point_bound(id).unwrap();
        if bound != d {
            assert_eq!(bound, 0.5 * d);
            self.loose_visits += 1;
        }
        self.inner.visit(id, d);
    }

    fn bound(&mut self) -> f32 {
        self.inner.bound()
    }
}

/// The `k` nearest points to `target` through [`LazyKnn`]: the visitor
/// after the search.
fn lazy_knn<'a>(
    index: &mut KdIndex<'_, [f32; 3]>,
    points: &'a [Option<[f32; 3]>],
    metric: Metric<[f32; 3]>,
    target: [f32; 3],
    k: usize,
) -> LazyKnn<'a> {
    let mut v = LazyKnn {
        inner: BatchedKnn::new(points, metric, target, k),
        loose_visits: 0,
        raised: 0,
    };
    index.best_first(&mut v);
    v
}

/// Contiguous copies of the leaf lists: after inserts, removes (ids
/// reused lowest-first), moves, splits, rebuilds (a pool that runs out,
/// and explicit ones) and clears, every valid copy is its leaf's list,
/// and a batching search that reads them finds what brute force finds,
/// with a slab that holds them all and with one that keeps starting over.
#[test]
fn leaf_list_copies_follow_every_change() {
    const IDS: usize = 300;
    for (seed, clustered, pool, slab) in [
        (1, false, 200, 2 * IDS),
        (2, true, 200, 2 * IDS),
        (3, false, 30, 2 * IDS),
        (4, false, 200, 40),
        (5, true, 30, 17),
    ] {
        let mut rng = Rng::seed(seed);
        let mut store = Store::new(IDS, pool, pool + 600);
        let mut entries = vec![LeafList::EMPTY; pool];
        let mut ids = vec![0u32; slab];
        let mut index = store.index(8);
        index.keep_leaf_lists(LeafListStorage {
            entries: &mut entries,
            ids: &mut ids,
        });
        let metric = *index.metric();
        let mut points: Vec<Option<[f32; 3]>> = vec![None; IDS];
        for round in 0..40 {
            for _ in 0..rng.below(30) {
                let id = rng.below(IDS as u32) as usize;
                if points[id].is_some() && rng.chance(0.5) {
                    assert!(index.remove(&Src(&points), id as u32));
                    points[id] = None;
                } else if let Some(free) = points.iter().position(|p| p.is_none()) {
                    // A fresh point in the lowest free id, or a live one moved.
                    let id = if rng.chance(0.7) { free } else { id };
                    points[id] = Some(random_point(&mut rng, clustered));
                    index.insert(&Src(&points), id as u32).unwrap();
                }
            }
            match round % 13 {
                5 => index.rebuild(&Src(&points)),
                12 => {
                    index.clear();
                    points.iter_mut().for_each(|p| *p = None);
                }
                _ => {}
            }
            index.check(&Src(&points));
            index.check_lists();
            for q in 0..4 {
                let target = random_point(&mut rng, clustered);
                let k = 1 + q % 5;
                let v = batched_knn(&mut index, &points, metric, target, k);
                let all = brute(&points, &metric, &target);
                assert_eq!(
                    v.best,
                    all[..k.min(all.len())],
                    "seed {seed}, round {round}"
                );
            }
        }
    }
}
