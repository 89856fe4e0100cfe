//! Selection benchmark: time per node-selection query and the fraction of
//! tree nodes scored, for the Euclidean baseline (indexed and full scan),
//! the learned scorer of the embedded network and the exact Dubins scorer
//! (each by full scan and by bounded best-first search over the kd-tree),
//! on trees grown by real RRT runs.
//!
//! Run with `cargo bench -p l4kde --bench selection` (add `-- quick` for a
//! smaller run). Prints Markdown tables. Times are this thread's CPU time
//! (from Linux `schedstat`, wall time elsewhere), the best of three passes,
//! so that a loaded machine disturbs them less; the bound counts are exact
//! work measures.
//!
//! Scene: an obstacle-free 100 m × 100 m world, the default Dubins car
//! (Ω = 1.38, v_max = 1), start at the centre, a goal disc too small to be
//! hit, default propagation (0.1 s steps, 1–20 steps). RRT with the indexed
//! Euclidean selector runs until the arena of N nodes is full. Queries are
//! uniform random states of the world (as RRT's samples), seeded.
//!
//! The last column counts queries whose answer differs from the full scan
//! of the same scorer (it must be 0: the bounded search is exact). After
//! each size the ratio of the learned bounded search's time to the indexed
//! Euclidean one is printed.

use std::hint::black_box;
use std::time::Instant;

mod counted;
use counted::Counted;
use l4kde_core::index::{HeapItem, IndexStorage, KdNode, Link};
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::prelude::*;
use l4kde_core::select::euclidean::EuclideanSelector;
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::indexed::{IndexedSelector, DEFAULT_BUCKET};
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::{ScanSelector, TreeOf};

type X = [f32; 3];
type DubinsNode = Node<X, [f32; 2]>;

/// Storage for one index.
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

fn problem() -> Problem<'static, DubinsCar> {
    let world = World::new([0.0, 0.0], [100.0, 100.0], &[]).expect("world");
    let goal = PositionGoal::disc([99.0, 99.0], 1e-4);
    Problem::new(
        DubinsCar::default(),
        world,
        [50.0, 50.0, 0.0],
        goal,
        Propagation::default(),
    )
    .expect("problem")
}

/// One measured selector: anything that selects and counts what it scored.
trait Measured: NodeSelector<DubinsCar> {
    fn scored(&self) -> u64;
}

impl<Sc: TransitionScorer<DubinsCar>> Measured for ScanSelector<Sc> {
    fn scored(&self) -> u64 {
        self.scored
    }
}

impl<Sc: TransitionScorer<DubinsCar>> Measured for IndexedSelector<'_, X, Sc> {
    fn scored(&self) -> u64 {
        self.scored
    }
}

/// Box and point bounds evaluated per query by a bounded search with `scorer`.
fn bound_work<Sc: TransitionScorer<DubinsCar>>(
    p: &Problem<'_, DubinsCar>,
    tree: &TreeOf<'_, DubinsCar>,
    scorer: Sc,
    bucket: usize,
    targets: &[X],
) -> (f64, f64) {
    let mut st = Storage::new(tree.capacity(), bucket);
    let mut sel = IndexedSelector::with_bucket(p.system(), Counted::new(scorer), st.get(), bucket)
        .expect("storage");
    index_all(p, tree, &mut sel);
    for t in targets {
        sel.select(p.system(), tree, &Query::nearest(t));
    }
    let n = targets.len() as f64;
    (
        sel.scorer.boxes.get() as f64 / n,
        sel.scorer.points.get() as f64 / n,
    )
}

struct Result {
    us_per_query: f64,
    scored_per_query: f64,
    answers: Vec<Option<NodeId>>,
}

/// Time per query: the best of `REPEATS` passes over the targets (the
/// machine is shared; the minimum is the least disturbed pass).
const REPEATS: usize = 3;

/// This thread's time on a CPU in seconds (Linux `schedstat`), so that
/// other processes competing for the cores do not count; `None` elsewhere.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// A stopwatch over CPU time where available, else wall time.
struct Clock(Instant, Option<f64>);

impl Clock {
    fn start() -> Self {
        Clock(Instant::now(), cpu_seconds())
    }
    fn seconds(&self) -> f64 {
        match (self.1, cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => self.0.elapsed().as_secs_f64(),
        }
    }
}

fn measure<Sel: Measured>(
    p: &Problem<'_, DubinsCar>,
    tree: &TreeOf<'_, DubinsCar>,
    sel: &mut Sel,
    targets: &[X],
) -> Result {
    let n = targets.len() as f64;
    let mut best = f64::INFINITY;
    let mut answers = Vec::with_capacity(targets.len());
    let mut scored = 0;
    for _ in 0..REPEATS {
        answers.clear();
        let before = sel.scored();
        let clock = Clock::start();
        for t in targets {
            answers.push(black_box(sel.select(
                p.system(),
                tree,
                &Query::nearest(black_box(t)),
            )));
        }
        best = best.min(clock.seconds());
        scored = sel.scored() - before;
    }
    Result {
        us_per_query: best * 1e6 / n,
        scored_per_query: scored as f64 / n,
        answers,
    }
}

fn index_all<Sel: NodeSelector<DubinsCar>>(
    p: &Problem<'_, DubinsCar>,
    tree: &TreeOf<'_, DubinsCar>,
    sel: &mut Sel,
) {
    sel.clear();
    for (id, _) in tree.iter() {
        sel.inserted(p.system(), tree, id).expect("index has room");
    }
}

fn targets(p: &Problem<'_, DubinsCar>, n: usize, seed: u64) -> Vec<X> {
    let mut rng = Rng::seed(seed);
    (0..n).map(|_| p.sample_target(0.0, &mut rng)).collect()
}

fn mismatches(a: &[Option<NodeId>], b: &[Option<NodeId>]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let sizes: &[usize] = if quick {
        &[1_000, 10_000]
    } else {
        &[1_000, 10_000, 100_000]
    };
    let p = problem();
    println!("## Node selection (Dubins car, obstacle-free 100 m × 100 m, RRT-grown trees)\n");
    println!("| nodes | selector | queries | µs / query | nodes scored / query | fraction scored | box + point bounds / query | answers ≠ scan |");
    println!("|---:|---|---:|---:|---:|---:|---:|---:|");
    let mut sweep_tree = None;
    for &n in sizes {
        let mut slots = vec![DubinsNode::EMPTY; n];
        let mut tree = Tree::new(&mut slots);
        let mut st = Storage::new(n, DEFAULT_BUCKET);
        let t0 = Instant::now();
        {
            let mut grow =
                EuclideanSelector::new(p.system(), EuclideanScorer, st.get()).expect("storage");
            let r = Rrt::default().solve(
                &p,
                &mut tree,
                &mut grow,
                &mut Rng::seed(1),
                &mut IterationLimit(u64::MAX),
            );
            assert_eq!(tree.len(), n, "{r:?}");
        }
        let grow_s = t0.elapsed().as_secs_f64();
        let fast_q = if quick { 5_000 } else { 20_000 };
        let scan_q = (20_000_000 / n).clamp(20, fast_q);
        let exact_scan_q = (2_000_000 / n).clamp(20, fast_q);
        let fast_t = targets(&p, fast_q, 7);

        let mut st = Storage::new(n, DEFAULT_BUCKET);
        let mut e_idx =
            EuclideanSelector::new(p.system(), EuclideanScorer, st.get()).expect("storage");
        index_all(&p, &tree, &mut e_idx);
        let mut e_scan = ScanSelector::new(EuclideanScorer);
        let mut st2 = Storage::new(n, DEFAULT_BUCKET);
        let mut x_idx = IndexedSelector::new(p.system(), ExactDubinsScorer::default(), st2.get())
            .expect("storage");
        index_all(&p, &tree, &mut x_idx);
        let mut x_scan = ScanSelector::new(ExactDubinsScorer::default());
        let learned = LearnedScorer::new::<DubinsCar>(
            l4kde_core::nn::embedded::dubins().expect("embedded network"),
        )
        .expect("a Dubins network");
        let learned_scan_q = (200_000 / n).clamp(5, fast_q);
        let learned_q = fast_q / 4;
        let mut st3 = Storage::new(n, DEFAULT_BUCKET);
        let mut l_idx =
            IndexedSelector::new(p.system(), learned.clone(), st3.get()).expect("storage");
        index_all(&p, &tree, &mut l_idx);
        let mut l_scan = ScanSelector::new(learned.clone());

        // Warm-up, then rows. Scans run on a prefix of the same targets.
        measure(&p, &tree, &mut e_idx, &fast_t[..fast_q.min(1000)]);
        let ei = measure(&p, &tree, &mut e_idx, &fast_t);
        let es = measure(&p, &tree, &mut e_scan, &fast_t[..scan_q]);
        let xi = measure(&p, &tree, &mut x_idx, &fast_t);
        let xs = measure(&p, &tree, &mut x_scan, &fast_t[..exact_scan_q]);
        let li = measure(&p, &tree, &mut l_idx, &fast_t[..learned_q]);
        let ls = measure(&p, &tree, &mut l_scan, &fast_t[..learned_scan_q]);
        let (lb, lp) = bound_work(&p, &tree, learned.clone(), DEFAULT_BUCKET, &fast_t[..2000]);
        let (eb, ep) = bound_work(&p, &tree, EuclideanScorer, DEFAULT_BUCKET, &fast_t[..2000]);
        let (xb, xp) = bound_work(
            &p,
            &tree,
            ExactDubinsScorer::default(),
            DEFAULT_BUCKET,
            &fast_t[..2000],
        );
        let work_e = format!("{eb:.1} + {ep:.1}");
        let work_x = format!("{xb:.1} + {xp:.1}");
        let work_l = format!("{lb:.1} + {lp:.1}");
        let rows: [(&str, usize, &Result, &str, usize); 6] = [
            (
                "euclidean, indexed",
                fast_q,
                &ei,
                &work_e,
                mismatches(&ei.answers[..scan_q], &es.answers),
            ),
            ("euclidean, full scan", scan_q, &es, "–", 0),
            ("learned, full scan", learned_scan_q, &ls, "–", 0),
            (
                "learned, bounded search",
                learned_q,
                &li,
                &work_l,
                mismatches(&li.answers[..learned_scan_q], &ls.answers),
            ),
            ("exact Dubins, full scan", exact_scan_q, &xs, "–", 0),
            (
                "exact Dubins, bounded search",
                fast_q,
                &xi,
                &work_x,
                mismatches(&xi.answers[..exact_scan_q], &xs.answers),
            ),
        ];
        for (name, q, r, work, bad) in rows {
            println!(
                "| {n} | {name} | {q} | {:.3} | {:.1} | {:.3} % | {work} | {bad} |",
                r.us_per_query,
                r.scored_per_query,
                100.0 * r.scored_per_query / n as f64
            );
        }
        eprintln!(
            "(at {n} nodes: learned bounded / euclidean indexed = {:.1}×; learned scores {:.2} % of the nodes)",
            li.us_per_query / ei.us_per_query,
            100.0 * li.scored_per_query / n as f64
        );
        eprintln!("(grew {n} nodes in {grow_s:.2} s)");
        if n == 10_000 {
            // Batch size of the learned bounded search: scored nodes vs time.
            for batch in [1usize, 4, 8, 32] {
                let mut sc = learned.clone();
                sc.batch = batch;
                let mut st = Storage::new(n, DEFAULT_BUCKET);
                let mut sel = IndexedSelector::new(p.system(), sc, st.get()).expect("storage");
                index_all(&p, &tree, &mut sel);
                let r = measure(&p, &tree, &mut sel, &fast_t[..learned_q]);
                eprintln!(
                    "(learned bounded search at {n} nodes, batch {batch}: {:.2} µs / query, {:.1} scored / query)",
                    r.us_per_query, r.scored_per_query
                );
            }
        }
        let idx = e_idx.index();
        let bytes = idx.id_capacity() * std::mem::size_of::<Link>()
            + idx.nodes_used() * std::mem::size_of::<KdNode<X>>()
            + idx.nodes_used() * std::mem::size_of::<HeapItem>();
        eprintln!(
            "(index at {n} nodes: {} kd nodes in use, {:.1} B per point used; allocated {:.1} B per point incl. heap margin)",
            idx.nodes_used(),
            bytes as f64 / n as f64,
            (st.links.len() * 4 + st.nodes.len() * std::mem::size_of::<KdNode<X>>() + st.heap.len() * 8) as f64 / n as f64
        );
        if n == *sizes.last().unwrap_or(&0) {
            sweep_tree = Some((slots, n));
        }
    }

    // Bucket sweep on the largest tree: how the leaf size trades time for memory.
    if let Some((mut slots, n)) = sweep_tree {
        let tree = {
            // Re-grow deterministically into the kept slots.
            let mut tree = Tree::new(&mut slots);
            let mut st = Storage::new(n, DEFAULT_BUCKET);
            let mut grow =
                EuclideanSelector::new(p.system(), EuclideanScorer, st.get()).expect("storage");
            Rrt::default().solve(
                &p,
                &mut tree,
                &mut grow,
                &mut Rng::seed(1),
                &mut IterationLimit(u64::MAX),
            );
            tree
        };
        let t = targets(&p, if quick { 5_000 } else { 20_000 }, 9);
        println!("\n## Bucket size at {n} nodes\n");
        println!("| bucket | kd nodes | depth | B / point | euclidean µs / query | bounds / query | exact bounded µs / query | bounds / query | scored |");
        println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for bucket in [2usize, 4, 8, 16, 32] {
            let mut st = Storage::new(n, bucket);
            let mut e = IndexedSelector::with_bucket(p.system(), EuclideanScorer, st.get(), bucket)
                .expect("storage");
            index_all(&p, &tree, &mut e);
            measure(&p, &tree, &mut e, &t[..1000]);
            let er = measure(&p, &tree, &mut e, &t);
            let used = e.index().nodes_used();
            let depth = e.index().depth();
            let (eb, ep) = bound_work(&p, &tree, EuclideanScorer, bucket, &t[..2000]);
            let (xb, xp) = bound_work(&p, &tree, ExactDubinsScorer::default(), bucket, &t[..2000]);
            let mut st2 = Storage::new(n, bucket);
            let mut x = IndexedSelector::with_bucket(
                p.system(),
                ExactDubinsScorer::default(),
                st2.get(),
                bucket,
            )
            .expect("storage");
            index_all(&p, &tree, &mut x);
            let xr = measure(&p, &tree, &mut x, &t);
            let bpp = (4 * n + used * (std::mem::size_of::<KdNode<X>>() + 8)) as f64 / n as f64;
            println!(
                "| {bucket} | {used} | {depth} | {bpp:.1} | {:.3} | {:.0} | {:.3} | {:.0} | {:.1} |",
                er.us_per_query,
                eb + ep,
                xr.us_per_query,
                xb + xp,
                xr.scored_per_query
            );
        }
    }
}
