use core::cell::Cell;
use l4kde_core::demo::*;
use l4kde_core::index::IndexArrays;
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::ao_rrt::{AoRrt, AoRrtParams};
use l4kde_core::plan::sst::{Sst, SstParams};
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::EuclideanScorer;
use l4kde_core::select::indexed::IndexedSelector;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::{NodeSelector, Query, TransitionScorer};
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::{Prepared, PreparedState};
use l4kde_core::tree::Tree;
use l4kde_core::digest::tree_digest;

#[derive(Clone)]
struct Counting<'w> { inner: LearnedScorer<'w>, bounds: Cell<u64>, boxes: Cell<u64>, flushes: u64 }
impl<'w> TransitionScorer<DubinsCar> for Counting<'w> {
    fn name(&self) -> &'static str { "learned" }
    fn score_batch(&mut self, s: &DubinsCar, f: &[[f32;3]], t: &[f32;3], o: &mut [f32]) { self.flushes+=1; self.inner.score_batch(s,f,t,o) }
    fn prepares(&self) -> bool { true }
    fn score_prepared(&mut self, s: &DubinsCar, f: &[[f32;3]], p: &[Prepared], t: &PreparedState<[f32;3]>, o: &mut [f32]) { self.flushes+=1; self.inner.score_prepared(s,f,p,t,o) }
    fn lower_bound(&self, s: &DubinsCar, f: &[f32;3], t: &[f32;3]) -> f32 { self.bounds.set(self.bounds.get()+1); TransitionScorer::<DubinsCar>::lower_bound(&self.inner, s,f,t) }
    fn lower_bound_prepared(&self, s: &DubinsCar, f: &[f32;3], p: &Prepared, t: &PreparedState<[f32;3]>) -> f32 { self.bounds.set(self.bounds.get()+1); self.inner.lower_bound_prepared(s,f,p,t) }
    fn lower_bounds_prepared(&self, s: &DubinsCar, f: &[[f32;3]], p: &[Prepared], t: &PreparedState<[f32;3]>, o: &mut [f32]) { self.bounds.set(self.bounds.get()+f.len() as u64); self.inner.lower_bounds_prepared(s,f,p,t,o) }
    fn batch_hint(&self) -> usize { TransitionScorer::<DubinsCar>::batch_hint(&self.inner) }
    fn lower_bound_box(&self, s: &DubinsCar, lo: &[f32;3], hi: &[f32;3], t: &[f32;3]) -> f32 { self.boxes.set(self.boxes.get()+1); TransitionScorer::<DubinsCar>::lower_bound_box(&self.inner, s,lo,hi,t) }
}

fn main() {
    println!("storage {} nodes {} tree_index {} witnesses {} witness_index {} counts {} cache {}",
        DemoStorage::BYTES, core::mem::size_of::<[DubinsNode; DEMO_CAPACITY]>(),
        core::mem::size_of::<IndexArrays<[f32; 3], DEMO_CAPACITY, DEMO_INDEX_POOL, DEMO_HEAP>>(),
        core::mem::size_of::<[l4kde_core::plan::sst::Witness<[f32;3]>; DEMO_WITNESSES]>(),
        core::mem::size_of::<IndexArrays<[f32; 3], DEMO_WITNESSES, DEMO_WITNESS_POOL, DEMO_HEAP>>(),
        core::mem::size_of::<[u32; DEMO_COUNTS]>(), core::mem::size_of::<[DubinsCandidate; DEMO_CACHE]>());
    println!("mlp {} learned scorer {}", core::mem::size_of::<l4kde_core::nn::mlp::Mlp>(), core::mem::size_of::<LearnedScorer>());
    let mut st = Box::new(DemoStorage::new());
    let problem = DemoScene::Forest.problem().unwrap();
    let car = problem.system();
    let mlp = l4kde_core::nn::embedded::dubins().unwrap();
    for l in mlp.layers() { let q = l.requant.as_ref(); println!("layer {}x{} relu {} zp {:?} shifts {:?}", l.outputs, l.inputs, l.relu, q.map(|q| q.output.zero_point), q.map(|q| q.shift.iter().map(|&s| s as i8).collect::<Vec<_>>())); }
    {
        let DemoStorage { nodes, tree_index, .. } = &mut *st;
        let mut tree = Tree::new(&mut nodes[..]);
        let mut eu = IndexedSelector::new(car, EuclideanScorer, tree_index.storage()).unwrap();
        Rrt::default().solve(&problem, &mut tree, &mut eu, &mut Rng::seed(7), &mut IterationLimit(20000));
        let mut prepared = vec![[0.0f32; 4]; DEMO_CAPACITY];
        let mut idx2 = Box::new(IndexArrays::<[f32; 3], DEMO_CAPACITY, DEMO_INDEX_POOL, DEMO_HEAP>::new());
        for batch in [1usize, 2, 4, 8] {
            for keep in [false, true] {
                let mut ls = LearnedScorer::new::<DubinsCar>(mlp.clone()).unwrap();
                ls.batch = batch;
                let sc = Counting { inner: ls, bounds: Cell::new(0), boxes: Cell::new(0), flushes: 0 };
                let mut sel = if keep { IndexedSelector::with_prepared(car, sc, idx2.storage(), &mut prepared[..]).unwrap() } else { IndexedSelector::new(car, sc, idx2.storage()).unwrap() };
                for (id, _) in tree.iter() { sel.inserted(car, &tree, id).unwrap(); }
                let mut rng = Rng::seed(99);
                for _ in 0..20 { let t = problem.sample_target(0.0, &mut rng); let _ = sel.select(car, &tree, &Query::nearest(&t)); }
                println!("batch {batch} keep {keep}: scored {:.1} bounds {:.1} boxes {:.1} flushes {:.1}", sel.scored as f64/20.0, sel.scorer.bounds.get() as f64/20.0, sel.scorer.boxes.get() as f64/20.0, sel.scorer.flushes as f64/20.0);
            }
        }
    }
    // learned runs
    for batch in [1usize, 4] {
    for seed in [7u64, 5, 8, 17, 3] {
        let DemoStorage { nodes, tree_index, .. } = &mut *st;
        let mut tree = Tree::new(&mut nodes[..]);
        let mut ls = LearnedScorer::new::<DubinsCar>(mlp.clone()).unwrap(); ls.batch = batch;
        let mut sel = IndexedSelector::new(car, ls, tree_index.storage()).unwrap();
        let r = Rrt::default().solve(&problem, &mut tree, &mut sel, &mut Rng::seed(seed), &mut IterationLimit(20000));
        println!("learned rrt batch {batch} seed {seed}: {:?} it {} nodes {} cost {:?} scored/q {:.1} digest {:016x}", r.status, r.iterations, tree.len(), r.cost, sel.scored as f64 / sel.queries as f64, tree_digest(&tree));
    }}
    for it in [800u64, 1500, 2000] {
        let DemoStorage { nodes, tree_index, .. } = &mut *st;
        let mut tree = Tree::new(&mut nodes[..]);
        let ls = LearnedScorer::new::<DubinsCar>(mlp.clone()).unwrap();
        let mut sel = IndexedSelector::new(car, ls, tree_index.storage()).unwrap();
        let r = AoRrt::new(AoRrtParams::default()).solve(&problem, &mut tree, &mut sel, &mut Rng::seed(7), &mut IterationLimit(it));
        println!("learned ao-rrt {it}: {:?} it {} nodes {} cost {:?} scored/q {:.1}", r.status, r.iterations, tree.len(), r.cost, sel.scored as f64 / sel.queries as f64);
    }
    for it in [800u64, 2000] {
        let DemoStorage { nodes, tree_index, witnesses, witness_index, .. } = &mut *st;
        let mut tree = Tree::new(&mut nodes[..]);
        let ls = LearnedScorer::new::<DubinsCar>(mlp.clone()).unwrap();
        let mut sel = IndexedSelector::new(car, ls, tree_index.storage()).unwrap();
        let params = SstParams::for_problem(&problem);
        let mut p = Sst::indexed(params, witnesses, witness_index.storage(), l4kde_core::index::Metric::of(car)).unwrap();
        let r = p.solve(&problem, &mut tree, &mut sel, &mut Rng::seed(7), &mut IterationLimit(it));
        println!("learned sst {it}: {:?} it {} nodes {} cost {:?} scored/q {:.1} params {:?}", r.status, r.iterations, tree.len(), r.cost, sel.scored as f64 / sel.queries as f64, params);
    }
}
