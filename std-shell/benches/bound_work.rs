//! How much bounding and scoring one learned selection costs in real
//! planner runs: `cargo bench -p l4kde --bench bound_work`.
//!
//! Grows RRT trees with the learned selector on the hard Dubins scenes at
//! Ω = 0.5 (seed 2, 3 000 iterations) and counts, per query, the index
//! cells and the nodes whose lower bound the bounded search evaluated and
//! the nodes it scored with the network. Counts, not times: they do not
//! depend on the machine or its load. A node bounded but not scored is
//! one the node bound ruled out; a cell bounded is work a tighter cell
//! bound could save; a node scored is one whose bound is below the best
//! score, which only a tighter node bound (or a different rule) removes.

mod counted;
use counted::Counted;
use l4kde::scene::{Scene, SceneProblem};
use l4kde_core::index::{HeapItem, IndexStorage, KdNode, Link};
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::prelude::*;
use l4kde_core::select::indexed::IndexedSelector;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::NodeSelector;
use l4kde_core::system::dubins::DubinsCar;

type X = [f32; 3];

const CAPACITY: usize = 20_000;
const ITERATIONS: u64 = 3_000;

fn main() {
    println!("| scene | Ω | tree nodes | cells bounded / query | nodes bounded / query | nodes scored / query | bounded nodes ruled out |");
    println!("|---|---|---:|---:|---:|---:|---:|");
    for scene in [
        "dubins_open_behind",
        "dubins_pocket",
        "dubins_maze",
        "dubins_forest",
    ] {
        let omega = 0.5;
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(format!("{scene}.toml"));
        let scene_file = Scene::load_with(&path, &[("turn_rate".into(), omega)]).expect("scene");
        let SceneProblem::Dubins(p) = scene_file.problem().expect("problem") else {
            panic!("{scene} is a Dubins scene");
        };
        let kd = IndexStorage::<X>::nodes_for(CAPACITY, 8);
        let mut links = vec![Link::EMPTY; CAPACITY];
        let mut kd_nodes = vec![KdNode::EMPTY; kd];
        let mut heap = vec![HeapItem::EMPTY; kd + 4096];
        let network = l4kde_core::nn::embedded::dubins().expect("embedded network");
        // The counting wrapper does not prepare states, so the search
        // bounds nodes one at a time; the answers are the same bits.
        let scorer =
            Counted::new(LearnedScorer::new::<DubinsCar>(network).expect("a Dubins network"));
        let storage = IndexStorage {
            links: &mut links,
            nodes: &mut kd_nodes,
            heap: &mut heap,
        };
        let mut sel = IndexedSelector::new(p.system(), scorer, storage).expect("storage");
        let mut slots = vec![Node::<X, [f32; 2]>::EMPTY; CAPACITY];
        let mut tree = Tree::new(&mut slots);
        Rrt::default().solve(
            &p,
            &mut tree,
            &mut sel,
            &mut Rng::seed(2),
            &mut IterationLimit(ITERATIONS),
        );
        let st = sel.stats();
        let q = st.queries.max(1) as f64;
        let (cells, nodes) = (
            sel.scorer.boxes.get() as f64,
            sel.scorer.points.get() as f64,
        );
        println!(
            "| {scene} | {omega} | {} | {:.1} | {:.1} | {:.1} | {:.0} % |",
            tree.len(),
            cells / q,
            nodes / q,
            st.scored as f64 / q,
            100.0 * (1.0 - st.scored as f64 / nodes.max(1.0)),
        );
    }
}
