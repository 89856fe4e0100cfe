//! # l4kde-core
//!
//! Kinodynamic tree planners whose node selection can be *learned*
//! (L4KDE, "Learning for KinoDynamic Tree Expansion", Lai, Zhi, Hermans,
//! Ramos). This crate is the planning core: `#![no_std]`, without `alloc`,
//! panic-free on data and deterministic, so that the same planner with the
//! same seed builds the same tree, bit for bit, on a host and on a Cortex-M.
//!
//! ## The pieces
//!
//! * [`system`]: dynamics, control sampling, validity and the baseline
//!   metric of each robot (the Dubins car of the paper in [`system::dubins`]);
//! * [`world`]: planar bounds and obstacles with exact swept-shape queries;
//! * [`problem`]: system + world + start + goal, and the shared motion
//!   primitives (propagate-while-valid, best-of-k directed sampling);
//! * [`tree`]: the fixed-capacity arena tree over caller-provided storage;
//! * [`index`]: the fixed-capacity spatial index over tree nodes and its
//!   best-first search, which makes selection sublinear;
//! * [`select`]: the node-selection seam, where L4KDE replaces the
//!   Euclidean nearest neighbour;
//! * [`plan`]: the planners, their termination ([`plan::Monitor`]) and reports;
//! * [`digest`]: the tree hash that host and firmware compare;
//! * [`demo`]: the compiled-in demo runs that host and firmware share.
//!
//! ## Example: plan a Dubins car with RRT, no allocation
//!
//! ```
//! use l4kde_core::prelude::*;
//!
//! static OBSTACLES: [Obstacle; 1] = [Obstacle::Circle { center: [5.0, 5.0], radius: 1.5 }];
//! let world = World::new([0.0, 0.0], [10.0, 10.0], &OBSTACLES).unwrap();
//! let car = DubinsCar::new(DubinsParams::default()).unwrap();
//! let goal = PositionGoal::disc([8.5, 8.5], 1.0);
//! let problem = Problem::new(car, world, [1.0, 1.0, 0.0], goal, Propagation::default()).unwrap();
//!
//! let mut slots = [Node::EMPTY; 2000];
//! let mut tree = Tree::new(&mut slots);
//! let mut rng = Rng::seed(7);
//! let report = Rrt::default().solve(&problem, &mut tree, &mut EuclideanScan::default(), &mut rng, &mut IterationLimit(20_000));
//! assert!(report.solved());
//! ```
#![no_std]
#![deny(missing_docs)]
#![warn(clippy::std_instead_of_core, clippy::unwrap_used, clippy::expect_used)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

#[cfg(feature = "embedded-weights")]
pub mod demo;
pub mod digest;
pub mod index;
pub mod lanes;
pub mod math;
pub mod nn;
pub mod plan;
pub mod problem;
pub mod rng;
pub mod select;
pub mod system;
pub mod tree;
pub mod world;

/// The names most programs need.
pub mod prelude {
    pub use crate::digest::tree_digest;
    pub use crate::index::{HeapItem, IndexStorage, KdIndex, KdNode, Link, Metric, PointSet};
    pub use crate::plan::anytime_rrt::{AnytimeRrt, AnytimeRrtParams};
    pub use crate::plan::ao_est::{AoEst, AoEstParams, EstCandidate, NoSelector};
    pub use crate::plan::ao_rrt::{AoRrt, AoRrtParams};
    pub use crate::plan::rrt::{Rrt, RrtParams};
    pub use crate::plan::sst::{Sst, SstParams, SstStar, SstStarParams, Witness, WITNESS_BUCKET};
    pub use crate::plan::{IterationLimit, Monitor, Planner, Progress, Report, Status};
    pub use crate::problem::{Problem, ProblemError, Propagation};
    pub use crate::rng::Rng;
    pub use crate::select::euclidean::{EuclideanScan, EuclideanScorer, EuclideanSelector};
    pub use crate::select::exact::ExactDubinsScorer;
    pub use crate::select::indexed::IndexedSelector;
    pub use crate::select::{NodeSelector, Query, Rule, TransitionScorer};
    pub use crate::system::dubins::{DubinsCar, DubinsParams};
    pub use crate::system::pendulum::{
        DoublePendulum, PendulumGoal, PendulumModel, PendulumParams,
    };
    pub use crate::system::trailer::{Trailer, TrailerParams};
    pub use crate::system::{PositionGoal, System};
    pub use crate::tree::{Node, NodeId, Tree};
    pub use crate::world::{Obstacle, OrientedRect, World};
}
