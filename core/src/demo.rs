//! Compiled-in demo runs that the host and the firmware share.
//!
//! A demo run is a scene that lives in `static` data, a planner, a selector,
//! a seed and an iteration budget. [`run_demo`] plans it in storage the
//! caller provides and returns a [`DemoResult`] whose `Display` form is
//! one line, for example
//!
//! ```text
//! forest rrt euclidean seed=7 solved=1 iterations=1460 nodes=611 cost=37.4 digest=0123456789abcdef
//! ```
//!
//! The QEMU firmware (`tests/firmware`) prints these lines for every run in
//! [`DEMO_RUNS`], and the host example `demo_digest` prints them for the same
//! runs. Both call the very same function, so any difference between the two
//! outputs is a difference in how the targets compute, which is exactly what
//! the comparison is there to catch.
//!
//! ## Sizes
//!
//! Everything a run needs lives in one [`DemoStorage`], which the firmware
//! keeps in a `static` and the host on the heap: a tree of
//! [`DEMO_CAPACITY`] nodes (40 bytes each), SST's witnesses with their
//! kd-tree, AO-EST's density table and extension cache, and the kd-tree
//! of the indexed learned selector. [`DemoStorage::BYTES`] is its size
//! (about 47 KB), which leaves room for the stack in the 64 KiB of RAM of
//! an LM3S6965 (Cortex-M3). The index node pools are far smaller than
//! [`IndexStorage::nodes_for`](crate::index::IndexStorage::nodes_for)
//! would pick: a kd-tree whose pool runs out lets its leaves grow, which
//! costs search time but never changes an answer.
//!
//! ## The runs
//!
//! [`DEMO_RUNS`] plans the forest with every planner (RRT, Anytime-RRT,
//! AO-RRT, SST, SST\*, AO-EST) and the Euclidean selector, and with RRT
//! and the learned selector of the embedded network, searched through the
//! kd-tree. [`golden_check`] verifies the embedded networks' golden
//! vectors; its lines are printed with the runs.
//!
//! ## Extending
//!
//! A new planner or selector becomes a new [`DemoPlanner`] or
//! [`DemoSelector`] variant plus one match arm in [`run_demo`]; a new scene
//! a [`DemoScene`] variant. Every run still goes through [`run_with`], the one
//! place that seeds the generator, plans and digests the tree.
//!
//! ```
//! use l4kde_core::demo::{run_rrt_demo, DemoStorage, DEMO_CAPACITY};
//!
//! let mut storage = Box::new(DemoStorage::new());
//! let result = run_rrt_demo(&mut storage, 5, 5_000).unwrap();
//! assert!(result.report.solved());
//! assert!(result.nodes <= DEMO_CAPACITY);
//! ```

use crate::digest::tree_digest;
use crate::index::{IndexArrays, IndexStorage, Metric};
use crate::nn::features::MAX_FEATURES;
use crate::nn::format::WeightsError;
use crate::nn::golden::{self, GoldenMismatch};
use crate::nn::mlp::Mlp;
use crate::plan::anytime_rrt::{AnytimeRrt, AnytimeRrtParams};
use crate::plan::ao_est::{AoEst, AoEstParams, EstCandidate, NoSelector};
use crate::plan::ao_rrt::{AoRrt, AoRrtParams};
use crate::plan::rrt::Rrt;
use crate::plan::sst::{Sst, SstParams, SstStar, SstStarParams, Witness};
use crate::plan::{IterationLimit, Planner, Report};
use crate::problem::{Problem, ProblemError, Propagation};
use crate::rng::Rng;
use crate::select::euclidean::{EuclideanScan, EuclideanScorer};
use crate::select::indexed::IndexedSelector;
use crate::select::learned::LearnedScorer;
use crate::select::NodeSelector;
use crate::system::dubins::{DubinsCar, DubinsParams, ParamError};
use crate::system::{PositionGoal, Prepared, System};
use crate::tree::{Node, Tree};
use crate::world::{Obstacle, World, WorldError};
use core::fmt;

/// A tree slot of the Dubins car (40 bytes).
pub type DubinsNode = Node<<DubinsCar as System>::State, <DubinsCar as System>::Control>;

/// Tree capacity of the demo runs.
pub const DEMO_CAPACITY: usize = 800;
/// SST's witness slots.
pub const DEMO_WITNESSES: usize = 200;
/// Node pool of the witness kd-tree.
pub const DEMO_WITNESS_POOL: usize = 24;
/// Node pool of the tree's kd-tree (indexed learned selector).
pub const DEMO_INDEX_POOL: usize = 64;
/// Search queue of either kd-tree.
pub const DEMO_HEAP: usize = 64;
/// AO-EST's density count table.
pub const DEMO_COUNTS: usize = 512;
/// AO-EST's extension cache.
pub const DEMO_CACHE: usize = 32;

/// A Dubins car's AO-EST cache slot.
pub type DubinsCandidate = EstCandidate<[f32; 3], [f32; 2]>;

/// Everything the demo runs plan in (see the module docs): the tree, its
/// kd-tree, and the part that only some runs need ([`DemoParts`]).
#[derive(Debug)]
pub struct DemoStorage {
    /// The tree's slots.
    pub nodes: [DubinsNode; DEMO_CAPACITY],
    /// The tree's kd-tree (every selector searches it).
    pub tree_index: IndexArrays<[f32; 3], DEMO_CAPACITY, DEMO_INDEX_POOL, DEMO_HEAP>,
    /// What the current run's planner or selector needs besides.
    pub parts: DemoParts,
}

/// The storage that only some demo runs need, one kind at a time: SST's
/// witnesses, AO-EST's tables, or the learned selector's prepared
/// quantities of every node. They share their memory, which is what lets
/// the prepared cache (16 B per node) fit the LM3S6965 beside the tree.
///
/// `repr(u32)` with [`DemoParts::Empty`] first: a zeroed `DemoParts` is
/// `Empty` (the firmware keeps its storage in zeroed `.bss`).
#[derive(Debug)]
#[repr(u32)]
#[allow(clippy::large_enum_variant)]
pub enum DemoParts {
    /// Nothing yet.
    Empty = 0,
    /// SST's and SST\*'s witnesses with their kd-tree.
    Sst {
        /// The witness slots.
        witnesses: [Witness<[f32; 3]>; DEMO_WITNESSES],
        /// Their kd-tree.
        index: IndexArrays<[f32; 3], DEMO_WITNESSES, DEMO_WITNESS_POOL, DEMO_HEAP>,
    },
    /// AO-EST's density table and extension cache.
    Est {
        /// The density counts.
        counts: [u32; DEMO_COUNTS],
        /// The extension cache.
        cache: [DubinsCandidate; DEMO_CACHE],
    },
    /// The learned selector's [`Prepared`] quantities, one per node id
    /// ([`IndexedSelector::with_prepared`]).
    Prepared([Prepared; DEMO_CAPACITY]),
}

/// SST's witness slots and their kd-tree storage.
type SstParts<'a> = (&'a mut [Witness<[f32; 3]>], IndexStorage<'a, [f32; 3]>);

impl DemoParts {
    /// The witness storage, set up (emptied) unless it already is. (In a
    /// frame of its own: the new value is built on the stack first, and
    /// that frame is gone before planning starts.)
    #[inline(never)]
    fn sst(&mut self) -> Option<SstParts<'_>> {
        if !matches!(self, DemoParts::Sst { .. }) {
            *self = DemoParts::Sst {
                witnesses: [Witness::EMPTY; DEMO_WITNESSES],
                index: IndexArrays::new(),
            };
        }
        match self {
            DemoParts::Sst { witnesses, index } => Some((&mut witnesses[..], index.storage())),
            _ => None,
        }
    }

    /// AO-EST's tables, set up unless they already are.
    #[inline(never)]
    fn est(&mut self) -> Option<(&mut [u32], &mut [DubinsCandidate])> {
        if !matches!(self, DemoParts::Est { .. }) {
            *self = DemoParts::Est {
                counts: [0; DEMO_COUNTS],
                cache: [DubinsCandidate::EMPTY; DEMO_CACHE],
            };
        }
        match self {
            DemoParts::Est { counts, cache } => Some((&mut counts[..], &mut cache[..])),
            _ => None,
        }
    }

    /// The prepared-quantities cache, set up unless it already is (its
    /// contents need no reset: a selector writes a node's entry when it
    /// indexes the node).
    #[inline(never)]
    fn prepared(&mut self) -> Option<&mut [Prepared]> {
        // Assigned from a constant, which is all zeros but the tag: a
        // `memset` of `self`, not 12.8 KB built on the stack and copied.
        const ZEROED: DemoParts = DemoParts::Prepared([[0.0; 4]; DEMO_CAPACITY]);
        if !matches!(self, DemoParts::Prepared(_)) {
            *self = ZEROED;
        }
        match self {
            DemoParts::Prepared(p) => Some(&mut p[..]),
            _ => None,
        }
    }
}

impl DemoStorage {
    /// Its size in bytes.
    pub const BYTES: usize = core::mem::size_of::<DemoStorage>();

    /// Empty storage (usable in a `static` initialiser).
    pub const fn new() -> Self {
        DemoStorage {
            nodes: [DubinsNode::EMPTY; DEMO_CAPACITY],
            tree_index: IndexArrays::new(),
            parts: DemoParts::Empty,
        }
    }
}

/// The firmware's stack peak on the Cortex-M3, rounded up (measured by
/// `tests/firmware/run.sh`).
const FIRMWARE_STACK: usize = 10_000;

// The storage, the firmware's stack, its 1 KiB exception stack and 1 KiB
// to spare must fit the LM3S6965's 64 KiB of RAM.
const _: () = assert!(
    DemoStorage::BYTES + FIRMWARE_STACK + 2048 <= 64 * 1024,
    "the demo storage outgrew the LM3S6965"
);

impl Default for DemoStorage {
    fn default() -> Self {
        Self::new()
    }
}

/// Obstacles of the [`DemoScene::Forest`] scene: a 20 m × 20 m field with
/// trees (circles) and two walls (boxes) between the start in the lower left
/// and the goal in the upper right.
pub static FOREST_OBSTACLES: [Obstacle; 7] = [
    Obstacle::Circle {
        center: [5.0, 6.0],
        radius: 1.5,
    },
    Obstacle::Circle {
        center: [10.0, 10.5],
        radius: 2.0,
    },
    Obstacle::Circle {
        center: [15.0, 5.0],
        radius: 1.5,
    },
    Obstacle::Circle {
        center: [6.0, 15.0],
        radius: 1.2,
    },
    Obstacle::Circle {
        center: [14.5, 14.0],
        radius: 1.0,
    },
    Obstacle::Rect {
        min: [8.0, 0.0],
        max: [9.0, 6.0],
    },
    Obstacle::Rect {
        min: [12.0, 16.0],
        max: [13.0, 20.0],
    },
];

/// Start pose `(x, y, θ)` of the forest scene.
pub const FOREST_START: [f32; 3] = [2.0, 2.0, 0.0];

/// Goal disc of the forest scene.
pub const FOREST_GOAL: PositionGoal = PositionGoal::disc([17.5, 17.5], 1.0);

/// The compiled-in scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DemoScene {
    /// 20 m × 20 m, five trees and two walls, the car at its default
    /// parameters (Ω = 1.38).
    Forest,
}

impl DemoScene {
    /// Short name, the first word of a result line.
    pub fn name(self) -> &'static str {
        match self {
            DemoScene::Forest => "forest",
        }
    }

    /// The scene as a validated planning problem.
    pub fn problem(self) -> Result<Problem<'static, DubinsCar>, DemoError> {
        match self {
            DemoScene::Forest => {
                let world = World::new([0.0, 0.0], [20.0, 20.0], &FOREST_OBSTACLES)
                    .map_err(|(_, e)| DemoError::World(e))?;
                let car = DubinsCar::new(DubinsParams::default()).map_err(DemoError::Param)?;
                Problem::new(
                    car,
                    world,
                    FOREST_START,
                    FOREST_GOAL,
                    Propagation::default(),
                )
                .map_err(DemoError::Problem)
            }
        }
    }
}

/// The planner of a demo run, with default (or problem-relative) parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DemoPlanner {
    /// Kinodynamic RRT, stopping at its first solution.
    Rrt,
    /// Anytime-RRT.
    AnytimeRrt,
    /// AO-RRT.
    AoRrt,
    /// SST, witnesses indexed.
    Sst,
    /// SST\*, witnesses indexed.
    SstStar,
    /// AO-EST.
    AoEst,
}

impl DemoPlanner {
    /// Short name, as on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            DemoPlanner::Rrt => "rrt",
            DemoPlanner::AnytimeRrt => "anytime-rrt",
            DemoPlanner::AoRrt => "ao-rrt",
            DemoPlanner::Sst => "sst",
            DemoPlanner::SstStar => "sst-star",
            DemoPlanner::AoEst => "ao-est",
        }
    }
}

/// The node selector of a demo run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DemoSelector {
    /// The Euclidean baseline by full scan (AO-EST: its own density
    /// selection).
    Euclidean,
    /// The embedded network, by bounded search over the tree's kd-tree.
    Learned,
}

impl DemoSelector {
    /// Short name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DemoSelector::Euclidean => "euclidean",
            DemoSelector::Learned => "learned",
        }
    }
}

/// One demo run: what to plan, how, with which seed and budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoRun {
    /// The scene.
    pub scene: DemoScene,
    /// The planner.
    pub planner: DemoPlanner,
    /// The node selector.
    pub selector: DemoSelector,
    /// Seed of the run's [`Rng`].
    pub seed: u64,
    /// Iteration budget (the run also ends at a solution for RRT, or a
    /// full tree).
    pub max_iterations: u64,
}

/// The runs the firmware performs and the host example reproduces. RRT
/// stops at its first solution (seed 17 needs a bigger tree than the
/// firmware has, so its run ends with a full arena, the outcome a small
/// target must report rather than crash on); the anytime planners use
/// their whole budget ([`DEMO_ANYTIME_ITERATIONS`], [`DEMO_SST_ITERATIONS`];
/// SST\* may fill its witness slots first), and AO-EST, which explores
/// before it exploits, fills the tree before it reaches the goal. The last
/// three plan with the learned selector: RRT to its first solution (seed
/// 5: with seed 7 it fills the tree first), AO-RRT for its budget, and
/// SST until its witness slots are full.
pub const DEMO_RUNS: [DemoRun; 11] = [
    DemoRun::rrt_euclidean(5),
    DemoRun::rrt_euclidean(8),
    DemoRun::rrt_euclidean(17),
    DemoRun::anytime(DemoPlanner::AnytimeRrt, 7, DEMO_ANYTIME_ITERATIONS),
    DemoRun::anytime(DemoPlanner::AoRrt, 7, DEMO_ANYTIME_ITERATIONS),
    DemoRun::anytime(DemoPlanner::Sst, 7, DEMO_SST_ITERATIONS),
    DemoRun::anytime(DemoPlanner::SstStar, 7, DEMO_SST_ITERATIONS),
    DemoRun::anytime(DemoPlanner::AoEst, 7, DEMO_ANYTIME_ITERATIONS),
    // Seed 2: the first of seeds 1–20 whose learned RRT solves within the
    // 800-node tree with the embedded network (12 of the 20 do; 14 with the
    // Euclidean selector).
    DemoRun::rrt_learned(2, DEMO_MAX_ITERATIONS),
    DemoRun::anytime(DemoPlanner::AoRrt, 7, DEMO_ANYTIME_ITERATIONS).learned(),
    DemoRun::anytime(DemoPlanner::Sst, 7, DEMO_SST_ITERATIONS).learned(),
];

/// Iteration budget of the RRT demo runs.
pub const DEMO_MAX_ITERATIONS: u64 = 20_000;

/// Iteration budget of the Anytime-RRT, AO-RRT and AO-EST demo runs.
pub const DEMO_ANYTIME_ITERATIONS: u64 = 800;

/// Iteration budget of the SST and SST\* demo runs (sparse trees make
/// their iterations cheap; they need more of them to reach the goal).
pub const DEMO_SST_ITERATIONS: u64 = 2_000;

impl DemoRun {
    /// RRT with default parameters and the Euclidean selector on the forest
    /// scene, [`DEMO_MAX_ITERATIONS`] iterations at most.
    pub const fn rrt_euclidean(seed: u64) -> Self {
        DemoRun {
            scene: DemoScene::Forest,
            planner: DemoPlanner::Rrt,
            selector: DemoSelector::Euclidean,
            seed,
            max_iterations: DEMO_MAX_ITERATIONS,
        }
    }

    /// RRT with the learned selector on the forest scene, at most
    /// `max_iterations` iterations.
    pub const fn rrt_learned(seed: u64, max_iterations: u64) -> Self {
        DemoRun {
            selector: DemoSelector::Learned,
            max_iterations,
            ..DemoRun::rrt_euclidean(seed)
        }
    }

    /// This run with the learned selector.
    pub const fn learned(self) -> Self {
        DemoRun {
            selector: DemoSelector::Learned,
            ..self
        }
    }

    /// An anytime planner with the Euclidean selector on the forest scene
    /// for `max_iterations` iterations.
    pub const fn anytime(planner: DemoPlanner, seed: u64, max_iterations: u64) -> Self {
        DemoRun {
            scene: DemoScene::Forest,
            planner,
            selector: DemoSelector::Euclidean,
            seed,
            max_iterations,
        }
    }
}

/// Why a demo run could not start. The compiled-in scenes are valid, so
/// seeing one of these means the scene data or a core check changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DemoError {
    /// The scene's world is malformed.
    World(WorldError),
    /// A system parameter is out of its domain.
    Param(ParamError),
    /// The problem was refused.
    Problem(ProblemError),
    /// The embedded network could not be read.
    Weights(WeightsError),
    /// A kd-tree refused its storage.
    Index(crate::index::IndexError),
    /// The combination of planner and selector is not a demo run.
    Unsupported,
}

impl fmt::Display for DemoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DemoError::World(e) => write!(f, "demo scene world: {e}"),
            DemoError::Param(e) => write!(f, "demo scene: {e}"),
            DemoError::Problem(e) => write!(f, "demo problem: {e}"),
            DemoError::Weights(e) => write!(f, "embedded network: {e}"),
            DemoError::Index(e) => write!(f, "demo index: {e}"),
            DemoError::Unsupported => f.write_str("no such demo run"),
        }
    }
}

impl core::error::Error for DemoError {}

/// What a demo run produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoResult {
    /// The run.
    pub run: DemoRun,
    /// The planner's report.
    pub report: Report,
    /// Live nodes in the final tree.
    pub nodes: usize,
    /// [`tree_digest`] of the final tree.
    pub digest: u64,
}

impl fmt::Display for DemoResult {
    /// The result line: scene, planner, selector, seed, whether it solved,
    /// iterations, nodes, solution cost (`none` when unsolved; the shortest
    /// decimal that reads back to the same `f32`) and the digest in hex.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {} {} seed={} solved={} iterations={} nodes={} cost=",
            self.run.scene.name(),
            self.run.planner.name(),
            self.run.selector.name(),
            self.run.seed,
            u8::from(self.report.solved()),
            self.report.iterations,
            self.nodes,
        )?;
        match self.report.cost {
            Some(c) => write!(f, "{c}")?,
            None => f.write_str("none")?,
        }
        write!(f, " digest={:016x}", self.digest)
    }
}

/// Plans `problem` with `planner` and `selector` in `slots`, seeded with
/// `seed`, for at most `max_iterations` iterations, and digests the tree.
/// Every demo run ends up here.
pub fn run_with<P, Sel>(
    run: DemoRun,
    problem: &Problem<'_, DubinsCar>,
    planner: &mut P,
    selector: &mut Sel,
    slots: &mut [DubinsNode],
) -> DemoResult
where
    P: Planner<DubinsCar>,
    Sel: NodeSelector<DubinsCar>,
{
    let mut tree = Tree::new(slots);
    let mut rng = Rng::seed(run.seed);
    let mut limit = IterationLimit(run.max_iterations);
    let report = planner.solve(problem, &mut tree, selector, &mut rng, &mut limit);
    DemoResult {
        run,
        report,
        nodes: tree.len(),
        digest: tree_digest(&tree),
    }
}

/// The tree's kd-tree storage of the demo.
type TreeIndex = IndexArrays<[f32; 3], DEMO_CAPACITY, DEMO_INDEX_POOL, DEMO_HEAP>;

/// Performs one demo run in `storage`.
#[inline(never)]
pub fn run_demo(run: &DemoRun, storage: &mut DemoStorage) -> Result<DemoResult, DemoError> {
    let problem = run.scene.problem()?;
    let metric = Metric::of(problem.system());
    let DemoStorage {
        nodes,
        tree_index,
        parts,
    } = storage;
    let nodes = &mut nodes[..];
    // The learned selector of a planner that needs nothing else keeps
    // every node's prepared quantities in `parts`.
    let learned = run.selector == DemoSelector::Learned;
    macro_rules! prepared {
        () => {
            if learned {
                Some(parts.prepared().ok_or(DemoError::Unsupported)?)
            } else {
                None
            }
        };
    }
    match run.planner {
        DemoPlanner::Rrt => {
            let prepared = prepared!();
            plan(
                run,
                &problem,
                &mut Rrt::default(),
                nodes,
                tree_index,
                prepared,
            )
        }
        DemoPlanner::AnytimeRrt => {
            let prepared = prepared!();
            let mut p = AnytimeRrt::new(AnytimeRrtParams::default());
            plan(run, &problem, &mut p, nodes, tree_index, prepared)
        }
        DemoPlanner::AoRrt => {
            let prepared = prepared!();
            let mut p = AoRrt::new(AoRrtParams::default());
            plan(run, &problem, &mut p, nodes, tree_index, prepared)
        }
        // The witnesses take `parts`: SST's learned selector prepares the
        // states it bounds as it goes (the same bits, more work).
        DemoPlanner::Sst => {
            let (w, wi) = parts.sst().ok_or(DemoError::Unsupported)?;
            let params = if learned {
                SstParams::for_time_scores(&problem)
            } else {
                SstParams::for_problem(&problem)
            };
            let mut p = Sst::indexed(params, w, wi, metric).map_err(DemoError::Index)?;
            plan(run, &problem, &mut p, nodes, tree_index, None)
        }
        DemoPlanner::SstStar => {
            let (w, wi) = parts.sst().ok_or(DemoError::Unsupported)?;
            let params = if learned {
                SstStarParams::for_time_scores(&problem)
            } else {
                SstStarParams::for_problem(&problem)
            };
            let mut p = SstStar::indexed(params, w, wi, metric).map_err(DemoError::Index)?;
            plan(run, &problem, &mut p, nodes, tree_index, None)
        }
        DemoPlanner::AoEst if !learned => {
            let (counts, cache) = parts.est().ok_or(DemoError::Unsupported)?;
            let mut p = AoEst::new(AoEstParams::default(), counts, cache);
            Ok(run_with(*run, &problem, &mut p, &mut NoSelector, nodes))
        }
        DemoPlanner::AoEst => Err(DemoError::Unsupported),
    }
}

/// Plans with `planner` and the run's selector, which searches the tree's
/// kd-tree (the Euclidean answers are those of a full scan, at a fraction
/// of its cost on a small core); the learned one keeps the nodes'
/// prepared quantities in `prepared` if given.
fn plan<P: Planner<DubinsCar>>(
    run: &DemoRun,
    problem: &Problem<'_, DubinsCar>,
    planner: &mut P,
    nodes: &mut [DubinsNode],
    tree_index: &mut TreeIndex,
    prepared: Option<&mut [Prepared]>,
) -> Result<DemoResult, DemoError> {
    match run.selector {
        DemoSelector::Euclidean => plan_euclidean(run, problem, planner, nodes, tree_index),
        DemoSelector::Learned => plan_learned(run, problem, planner, nodes, tree_index, prepared),
    }
}

// One function per planner and selector, never inlined into another: a
// run's stack then holds its own frames only, not every run's at once.

/// [`plan`] with the Euclidean selector.
#[inline(never)]
fn plan_euclidean<P: Planner<DubinsCar>>(
    run: &DemoRun,
    problem: &Problem<'_, DubinsCar>,
    planner: &mut P,
    nodes: &mut [DubinsNode],
    tree_index: &mut TreeIndex,
) -> Result<DemoResult, DemoError> {
    let mut sel = IndexedSelector::new(problem.system(), EuclideanScorer, tree_index.storage())
        .map_err(DemoError::Index)?;
    Ok(run_with(*run, problem, planner, &mut sel, nodes))
}

/// [`plan`] with the learned selector.
#[inline(never)]
fn plan_learned<P: Planner<DubinsCar>>(
    run: &DemoRun,
    problem: &Problem<'_, DubinsCar>,
    planner: &mut P,
    nodes: &mut [DubinsNode],
    tree_index: &mut TreeIndex,
    prepared: Option<&mut [Prepared]>,
) -> Result<DemoResult, DemoError> {
    let car = problem.system();
    let scorer = learned_scorer()?;
    let mut sel =
        IndexedSelector::new(car, scorer, tree_index.storage()).map_err(DemoError::Index)?;
    if let Some(p) = prepared {
        sel.keep_prepared(p).map_err(DemoError::Index)?;
    }
    Ok(run_with(*run, problem, planner, &mut sel, nodes))
}

/// The embedded network as the learned scorer.
fn learned_scorer() -> Result<LearnedScorer<'static>, DemoError> {
    let mlp = crate::nn::embedded::dubins().map_err(DemoError::Weights)?;
    LearnedScorer::new::<DubinsCar>(mlp).map_err(DemoError::Weights)
}

/// RRT with the Euclidean selector on the forest scene, with a given seed
/// and iteration budget.
pub fn run_rrt_demo(
    storage: &mut DemoStorage,
    seed: u64,
    max_iterations: u64,
) -> Result<DemoResult, DemoError> {
    let run = DemoRun {
        max_iterations,
        ..DemoRun::rrt_euclidean(seed)
    };
    run_demo(&run, storage)
}

/// One network's outcome in [`golden_check`]: its `Display` form is the
/// result line `golden SYSTEM cases=N ok` (or `failed: …`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoldenLine {
    /// The system the network is for.
    pub system: &'static str,
    /// The cases checked, or the first mismatch.
    pub result: Result<usize, GoldenMismatch>,
}

impl fmt::Display for GoldenLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.result {
            Ok(n) => write!(f, "golden {} cases={n} ok", self.system),
            Err(e) => write!(f, "golden {} failed: {e}", self.system),
        }
    }
}

/// Verifies each embedded network (Dubins car, tractor–trailer, double
/// pendulum) against its golden vectors: every recorded accumulator and
/// cost must come out bit for bit, from the portable reference
/// ([`golden::verify`]), from the batched kernel of this target
/// ([`Mlp::accumulators`], the path a selection takes) and from a single
/// [`Mlp::predict`]. The three networks take different paths through a
/// kernel (5, 10 and 14 inputs), so all are checked on the board.
#[inline(never)]
pub fn golden_check() -> [GoldenLine; 3] {
    use crate::nn::embedded as e;
    let check = |system: &'static str, mlp: Result<Mlp<'static>, _>, golden: &[u8]| {
        let result = match mlp {
            Ok(mlp) => {
                golden::verify(&mlp, golden).and_then(|n| verify_kernels(&mlp, golden).map(|_| n))
            }
            Err(_) => Err(GoldenMismatch::BadFile(
                "an embedded weights file does not parse",
            )),
        };
        GoldenLine { system, result }
    };
    [
        check("dubins", e::dubins(), e::DUBINS_GOLDEN),
        check("trailer", e::trailer(), e::TRAILER_GOLDEN),
        check("pendulum", e::pendulum(), e::PENDULUM_GOLDEN),
    ]
}

/// The golden cases through [`Mlp::accumulators`] (in groups of 7, 6, 5,
/// 2 and 1 in turn, so that the four-sample kernel and remainders of one,
/// two and three samples all run) and [`Mlp::predict`].
fn verify_kernels(mlp: &Mlp<'_>, golden_file: &[u8]) -> Result<(), GoldenMismatch> {
    const GROUP: usize = 7;
    const SIZES: [usize; 5] = [GROUP, 6, 5, 2, 1];
    let r = golden::parse(golden_file)?;
    let mut feats = [[0.0f32; MAX_FEATURES]; GROUP];
    let mut want = [golden::GoldenCase {
        features: [0.0; MAX_FEATURES],
        accumulator: 0,
        cost_bits: 0,
    }; GROUP];
    let mut got = [0i32; GROUP];
    let mut cases = golden::cases(&r).enumerate().peekable();
    let mut sizes = SIZES.iter().cycle();
    while cases.peek().is_some() {
        let mut n = 0;
        let first = cases.peek().map_or(0, |(i, _)| *i);
        let size = sizes.next().copied().unwrap_or(GROUP);
        for ((_, c), (f, w)) in (&mut cases)
            .take(size)
            .zip(feats.iter_mut().zip(want.iter_mut()))
        {
            *f = c.features;
            *w = c;
            n += 1;
        }
        mlp.accumulators(&feats[..n], &mut got[..n]);
        for (k, ((g, w), f)) in got.iter().zip(&want).zip(&feats).take(n).enumerate() {
            if *g != w.accumulator {
                return Err(GoldenMismatch::Accumulator {
                    case: first + k,
                    expected: w.accumulator,
                    found: *g,
                });
            }
            let bits = mlp.predict(f).to_bits();
            if bits != w.cost_bits {
                return Err(GoldenMismatch::Cost {
                    case: first + k,
                    expected: w.cost_bits,
                    found: bits,
                });
            }
        }
    }
    Ok(())
}

/// The selectors [`selection_probes`] times.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ProbeSelector {
    /// The Euclidean baseline by full scan.
    EuclideanScan,
    /// The Euclidean baseline through the tree's kd-tree.
    EuclideanIndexed,
    /// The embedded network by bounded search over the kd-tree, with every
    /// node's prepared quantities kept (as the learned demo runs do).
    LearnedIndexed,
    /// The same search without the cache: it prepares every state it
    /// bounds (two `libm` calls) as it goes.
    LearnedUncached,
}

impl ProbeSelector {
    /// Every probe, in the order the firmware prints them.
    pub const ALL: [ProbeSelector; 4] = [
        ProbeSelector::EuclideanScan,
        ProbeSelector::EuclideanIndexed,
        ProbeSelector::LearnedIndexed,
        ProbeSelector::LearnedUncached,
    ];

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            ProbeSelector::EuclideanScan => "euclidean full scan",
            ProbeSelector::EuclideanIndexed => "euclidean indexed",
            ProbeSelector::LearnedIndexed => "learned bounded search",
            ProbeSelector::LearnedUncached => "learned bounded search, no prepared cache",
        }
    }
}

/// What [`selection_probes`] measured for one selector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SelectionProbe {
    /// Queries answered.
    pub queries: u32,
    /// Nodes in the tree the queries ran on.
    pub nodes: usize,
    /// Candidates scored over all queries.
    pub scored: u64,
    /// Clock ticks over all queries (selection only).
    pub ticks: u64,
}

/// Grows the tree of RRT with seed 7 (which fills the demo tree before
/// it solves the forest), then, for each of [`ProbeSelector::ALL`], times
/// `queries` nearest-node queries toward the same uniform samples,
/// reading `clock` just before and after each. The firmware's clock
/// counts instructions; all but the ticks is deterministic.
#[inline(never)]
pub fn selection_probes<C: FnMut() -> u64>(
    storage: &mut DemoStorage,
    queries: u32,
    mut clock: C,
) -> Result<[SelectionProbe; 4], DemoError> {
    let problem = DemoScene::Forest.problem()?;
    let DemoStorage {
        nodes,
        tree_index,
        parts,
    } = storage;
    let mut tree = Tree::new(&mut nodes[..]);
    grow_probe_tree(&problem, &mut tree, tree_index)?;
    // Each selector is built in its own frame (below), so that the stack
    // holds one at a time.
    let clock: &mut dyn FnMut() -> u64 = &mut clock;
    let scan = time_selection(
        &problem,
        &tree,
        queries,
        clock,
        &mut EuclideanScan::default(),
    );
    let indexed = probe_euclidean(&problem, &tree, queries, clock, tree_index)?;
    let cached = probe_learned(&problem, &tree, queries, clock, tree_index, Some(parts))?;
    let uncached = probe_learned(&problem, &tree, queries, clock, tree_index, None)?;
    Ok([scan, indexed, cached, uncached])
}

/// Grows the probes' tree: RRT, Euclidean selector, seed 7.
#[inline(never)]
fn grow_probe_tree(
    problem: &Problem<'_, DubinsCar>,
    tree: &mut Tree<'_, [f32; 3], [f32; 2]>,
    tree_index: &mut TreeIndex,
) -> Result<(), DemoError> {
    let mut euclidean =
        IndexedSelector::new(problem.system(), EuclideanScorer, tree_index.storage())
            .map_err(DemoError::Index)?;
    Rrt::default().solve(
        problem,
        tree,
        &mut euclidean,
        &mut Rng::seed(7),
        &mut IterationLimit(DEMO_MAX_ITERATIONS),
    );
    Ok(())
}

/// [`time_selection`] of the Euclidean selector over the tree's kd-tree,
/// rebuilt from every node of `tree`.
#[inline(never)]
fn probe_euclidean(
    problem: &Problem<'_, DubinsCar>,
    tree: &Tree<'_, [f32; 3], [f32; 2]>,
    queries: u32,
    clock: &mut dyn FnMut() -> u64,
    tree_index: &mut TreeIndex,
) -> Result<SelectionProbe, DemoError> {
    let mut sel = IndexedSelector::new(problem.system(), EuclideanScorer, tree_index.storage())
        .map_err(DemoError::Index)?;
    fill_and_time(problem, tree, queries, clock, &mut sel)
}

/// [`time_selection`] of the learned selector over the tree's kd-tree,
/// rebuilt from every node of `tree`, keeping the nodes' prepared
/// quantities in `parts` if given.
#[inline(never)]
fn probe_learned(
    problem: &Problem<'_, DubinsCar>,
    tree: &Tree<'_, [f32; 3], [f32; 2]>,
    queries: u32,
    clock: &mut dyn FnMut() -> u64,
    tree_index: &mut TreeIndex,
    parts: Option<&mut DemoParts>,
) -> Result<SelectionProbe, DemoError> {
    let car = problem.system();
    let storage = tree_index.storage();
    let mut sel =
        IndexedSelector::new(car, learned_scorer()?, storage).map_err(DemoError::Index)?;
    if let Some(prepared) = parts.and_then(DemoParts::prepared) {
        sel.keep_prepared(prepared).map_err(DemoError::Index)?;
    }
    fill_and_time(problem, tree, queries, clock, &mut sel)
}

/// Tells `sel` of every node of `tree`, then [`time_selection`].
fn fill_and_time<Sel: NodeSelector<DubinsCar>>(
    problem: &Problem<'_, DubinsCar>,
    tree: &Tree<'_, [f32; 3], [f32; 2]>,
    queries: u32,
    clock: &mut dyn FnMut() -> u64,
    sel: &mut Sel,
) -> Result<SelectionProbe, DemoError> {
    for (id, _) in tree.iter() {
        sel.inserted(problem.system(), tree, id)
            .map_err(|_| DemoError::Index(crate::index::IndexError::Full))?;
    }
    Ok(time_selection(problem, tree, queries, clock, sel))
}

/// Times `queries` nearest-node queries of `sel` toward uniform samples
/// (the same for every selector), reading `clock` just before and after
/// each; the candidates scored are those of these queries.
fn time_selection<Sel: NodeSelector<DubinsCar>>(
    problem: &Problem<'_, DubinsCar>,
    tree: &Tree<'_, [f32; 3], [f32; 2]>,
    queries: u32,
    clock: &mut dyn FnMut() -> u64,
    sel: &mut Sel,
) -> SelectionProbe {
    let car = problem.system();
    let before = sel.stats().scored;
    let mut rng = Rng::seed(99);
    let mut ticks = 0u64;
    for _ in 0..queries {
        let target = problem.sample_target(0.0, &mut rng);
        let t0 = clock();
        let _ = sel.select(car, tree, &crate::select::Query::nearest(&target));
        ticks += clock().saturating_sub(t0);
    }
    SelectionProbe {
        queries,
        nodes: tree.len(),
        scored: sel.stats().scored - before,
        ticks,
    }
}

/// What [`network_probe`] measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetworkProbe {
    /// Evaluations timed in each way.
    pub evaluations: u32,
    /// The network's multiply-adds per evaluation ([`Mlp::multiply_adds`]).
    pub multiply_adds: usize,
    /// Clock ticks of `evaluations` single evaluations ([`Mlp::predict`]).
    pub single: u64,
    /// Clock ticks of as many evaluations in batches of
    /// [`NETWORK_PROBE_BATCH`] ([`Mlp::predict_batch`], as a selection
    /// scores candidates).
    pub batched: u64,
}

/// Feature vectors per batch of [`network_probe`].
pub const NETWORK_PROBE_BATCH: usize = 8;

/// Times the embedded network on feature vectors of random pose pairs
/// (featurised beforehand), `evaluations` times one by one and as many
/// times in batches of [`NETWORK_PROBE_BATCH`] (`evaluations` is rounded
/// down to a multiple of it), reading `clock` before and after each.
#[inline(never)]
pub fn network_probe<C: FnMut() -> u64>(
    evaluations: u32,
    mut clock: C,
) -> Result<NetworkProbe, DemoError> {
    use crate::nn::features::Featurize;
    let mlp = crate::nn::embedded::dubins().map_err(DemoError::Weights)?;
    let car = DubinsCar::default();
    let problem = DemoScene::Forest.problem()?;
    let mut rng = Rng::seed(3);
    let mut feats = [[0.0f32; MAX_FEATURES]; NETWORK_PROBE_BATCH];
    for f in &mut feats {
        let a = problem.sample_target(0.0, &mut rng);
        let b = problem.sample_target(0.0, &mut rng);
        car.features(mlp.features(), &a, &b, f);
    }
    let rounds = evaluations / NETWORK_PROBE_BATCH as u32;
    let evaluations = rounds * NETWORK_PROBE_BATCH as u32;
    let mut sum = 0.0f32;
    let t0 = clock();
    for i in 0..evaluations {
        let f = core::hint::black_box(&feats[i as usize % NETWORK_PROBE_BATCH]);
        sum += mlp.predict(f);
    }
    let single = clock().saturating_sub(t0);
    let mut out = [0.0f32; NETWORK_PROBE_BATCH];
    let t0 = clock();
    for _ in 0..rounds {
        mlp.predict_batch(core::hint::black_box(&feats), &mut out);
        sum += core::hint::black_box(out[0]);
    }
    let batched = clock().saturating_sub(t0);
    core::hint::black_box(sum);
    Ok(NetworkProbe {
        evaluations,
        multiply_adds: mlp.multiply_adds(),
        single,
        batched,
    })
}
#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::boxed::Box;
    use std::format;

    #[test]
    fn demo_runs_end_as_documented_within_the_firmware_storage() {
        assert_eq!(core::mem::size_of::<DubinsNode>(), 40);
        let mut storage = Box::new(DemoStorage::new());
        let mut solved = 0;
        for run in &DEMO_RUNS {
            let r = run_demo(run, &mut storage).unwrap();
            std::eprintln!("{r}");
            assert!(r.nodes <= DEMO_CAPACITY, "{r}");
            if run.planner == DemoPlanner::Rrt {
                assert!(r.report.iterations < run.max_iterations, "{r}");
                if !r.report.solved() {
                    assert_eq!(r.report.status, crate::plan::Status::TreeFull, "{r}");
                    assert_eq!(r.nodes, DEMO_CAPACITY, "{r}");
                }
            }
            if run.selector == DemoSelector::Learned {
                assert!(r.report.solved(), "every learned demo run solves: {r}");
            }
            if r.report.solved() {
                solved += 1;
            }
        }
        assert!(
            solved >= 9,
            "the forest should be solvable in the firmware's storage"
        );
    }

    #[test]
    fn same_run_same_line() {
        let mut a = Box::new(DemoStorage::new());
        let mut b = Box::new(DemoStorage::new());
        for run in [DEMO_RUNS[0], DEMO_RUNS[5], DEMO_RUNS[8], DEMO_RUNS[10]] {
            let ra = run_demo(&run, &mut a).unwrap();
            let rb = run_demo(&run, &mut b).unwrap();
            assert_eq!(format!("{ra}"), format!("{rb}"));
        }
        let ra = run_demo(&DEMO_RUNS[0], &mut a).unwrap();
        let other = run_demo(&DEMO_RUNS[1], &mut b).unwrap();
        assert_ne!(ra.digest, other.digest);
    }

    #[test]
    fn probes_measure_the_documented_work() {
        let mut storage = Box::new(DemoStorage::new());
        let mut t = 0u64;
        let clock = || {
            t += 1;
            t
        };
        let [scan, indexed, learned, uncached] = selection_probes(&mut storage, 10, clock).unwrap();
        assert_eq!(scan.queries, 10);
        assert_eq!(scan.nodes, DEMO_CAPACITY, "seed 7 fills the tree");
        assert_eq!(scan.scored, 10 * scan.nodes as u64, "a full scan");
        assert_eq!(
            scan.ticks + indexed.ticks + learned.ticks + uncached.ticks,
            40
        );
        assert_eq!(indexed.nodes, scan.nodes);
        assert!(indexed.scored < scan.scored / 4, "{indexed:?}");
        assert!(learned.scored < scan.scored / 2, "{learned:?}");
        assert_eq!(
            learned.scored, uncached.scored,
            "the cache changes no answer"
        );
        let mut n = 0u64;
        let net = network_probe(20, || {
            n += 7;
            n
        })
        .unwrap();
        assert_eq!(net.evaluations, 16, "rounded down to whole batches");
        assert_eq!((net.single, net.batched), (7, 7));
        assert_eq!(net.multiply_adds, 5 * 32 + 4 * 32 * 32 + 32);
    }

    #[test]
    fn the_golden_line_reports_the_checked_cases() {
        for (line, system) in golden_check().iter().zip(["dubins", "trailer", "pendulum"]) {
            let line = format!("{line}");
            assert!(
                line.starts_with(&format!("golden {system} cases=")),
                "{line}"
            );
            assert!(line.ends_with(" ok"), "{line}");
        }
    }

    #[test]
    fn a_small_arena_is_reported_full() {
        let mut storage = Box::new(DemoStorage::new());
        let problem = DemoScene::Forest.problem().unwrap();
        let run = DemoRun::rrt_euclidean(7);
        let r = run_with(
            run,
            &problem,
            &mut Rrt::default(),
            &mut EuclideanScan::default(),
            &mut storage.nodes[..10],
        );
        assert!(!r.report.solved());
        assert_eq!(r.report.status, crate::plan::Status::TreeFull);
        assert_eq!(r.nodes, 10);
        let line = format!("{r}");
        assert!(
            line.starts_with("forest rrt euclidean seed=7 solved=0 "),
            "{line}"
        );
        assert!(line.contains(" cost=none digest="), "{line}");
    }
}
