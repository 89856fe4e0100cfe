//! The core under hostile input: property tests over random worlds,
//! starts, goals and parameters, for all three systems and all six
//! planners, with the scanning and the kd-tree selector.
//!
//! What is generated: degenerate boxes (zero or negative extent), zero
//! and tiny radii, thousands of obstacles, starts and goals on the
//! boundary or outside it, coordinates near `f32::MAX`, NaN and infinities
//! given to every constructor, arenas from 0 to a few hundred nodes, and
//! odd propagation settings. What must hold:
//!
//! * every constructor refuses invalid input with its typed error, and
//!   accepts valid input – never a panic;
//! * every planner on every accepted problem returns a report within its
//!   iteration budget (the monitor is asked before each iteration, and
//!   each iteration does bounded work: the run must end well within a
//!   wall-clock watchdog), with an outcome (`Solved`, `Stopped`,
//!   `TreeFull`, or `Unsupported` for AO-EST with another selector);
//! * the tree it leaves holds only valid, finite states with finite,
//!   non-negative costs, its root is the start, and a reported solution is
//!   a live node in the goal.
//!
//! Cases are drawn from fixed seeds, so a failure names a reproducible
//! case (`L4KDE_ADVERSARIAL_CASES` draws more).

use l4kde_core::index::IndexError;
use l4kde_core::plan::ao_est::{AoEst, AoEstParams, EstCandidate};
use l4kde_core::plan::sst::Witness;
use l4kde_core::prelude::*;
use l4kde_core::select::TreeOf;
use l4kde_core::system::Vector;
use l4kde_core::world::WorldError;
use std::time::{Duration, Instant};

/// Random cases per system (each runs six planners with two selectors).
fn cases() -> u64 {
    std::env::var("L4KDE_ADVERSARIAL_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12)
}

/// The longest one run may take: far above what a bounded run needs.
const WATCHDOG: Duration = Duration::from_secs(20);

// ---------------------------------------------------------------------------
// Generators.

/// A value that is sometimes hostile: NaN, an infinity, zero, negative,
/// tiny, huge.
fn wild(rng: &mut Rng, sane: f32) -> f32 {
    match rng.below(16) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => 0.0,
        4 => -sane,
        5 => f32::MIN_POSITIVE,
        6 => f32::MAX,
        7 => -f32::MAX,
        8 => 1e-30,
        _ => sane * rng.range(0.1, 3.0),
    }
}

/// World bounds: mostly ordinary, sometimes degenerate or enormous.
fn bounds(rng: &mut Rng) -> ([f32; 2], [f32; 2]) {
    match rng.below(24) {
        0 => ([0.0; 2], [0.0; 2]),
        1 => ([5.0, 0.0], [1.0, 10.0]),
        2 => ([-f32::MAX; 2], [f32::MAX; 2]),
        3 => ([-1e38; 2], [1e38; 2]),
        4 => ([0.0; 2], [1e-3; 2]),
        5 => ([f32::NAN, 0.0], [10.0; 2]),
        6 => ([0.0; 2], [f32::INFINITY, 10.0]),
        7 => ([1e30; 2], [1e30 + 1e25; 2]),
        _ => {
            let lo = [rng.range(-50.0, 50.0), rng.range(-50.0, 50.0)];
            let size = rng.range(0.5, 40.0);
            (lo, [lo[0] + size, lo[1] + size * rng.range(0.3, 2.0)])
        }
    }
}

/// Obstacles in and around the bounds: on the boundary, degenerate,
/// zero-radius, sometimes thousands.
fn obstacles(rng: &mut Rng, lo: [f32; 2], hi: [f32; 2]) -> Vec<Obstacle> {
    let n = match rng.below(8) {
        0 => 0,
        1 => 2_000 + rng.below(1_000) as usize,
        _ => rng.below(12) as usize,
    };
    let point = |rng: &mut Rng| {
        let x = if lo[0].is_finite() && hi[0].is_finite() {
            rng.range(lo[0], hi[0])
        } else {
            rng.range(-10.0, 10.0)
        };
        let y = if lo[1].is_finite() && hi[1].is_finite() {
            rng.range(lo[1], hi[1])
        } else {
            rng.range(-10.0, 10.0)
        };
        match rng.below(6) {
            0 => [lo[0], y],
            1 => [x, hi[1]],
            _ => [x, y],
        }
    };
    let mut out: Vec<Obstacle> = (0..n)
        .map(|_| {
            let c = point(rng);
            let span = ((hi[0] - lo[0]).abs().min(1e6) * 0.05).max(1e-6);
            if rng.chance(0.5) {
                let radius = match rng.below(8) {
                    0 => 1e-30,
                    1 => f32::MIN_POSITIVE,
                    _ => rng.range(1e-6, span),
                };
                Obstacle::Circle { center: c, radius }
            } else {
                let w = match rng.below(8) {
                    0 => 1e-6,
                    _ => rng.range(1e-6, span),
                };
                Obstacle::Rect {
                    min: c,
                    max: [c[0] + w, c[1] + rng.range(1e-6, span)],
                }
            }
        })
        .collect();
    // A quarter of the worlds get one hostile obstacle somewhere.
    if rng.chance(0.25) {
        let c = point(rng);
        let bad = match rng.below(6) {
            0 => Obstacle::Circle {
                center: c,
                radius: 0.0,
            },
            1 => Obstacle::Circle {
                center: c,
                radius: -1.0,
            },
            2 => Obstacle::Circle {
                center: [f32::NAN, c[1]],
                radius: 1.0,
            },
            3 => Obstacle::Rect { min: c, max: c },
            4 => Obstacle::Rect {
                min: c,
                max: [f32::INFINITY, c[1] + 1.0],
            },
            _ => Obstacle::Rect {
                min: [-f32::MAX, c[1]],
                max: [f32::MAX, c[1] + 1.0],
            },
        };
        let at = rng.below(out.len() as u32 + 1) as usize;
        out.insert(at, bad);
    }
    out
}

/// Tries `make` with fresh starts and goals until the problem is accepted
/// (at most 30 times): starts are drawn anywhere, so most collide.
fn first_accepted<P>(mut make: impl FnMut() -> Option<P>) -> Option<P> {
    (0..30).find_map(|_| make())
}

/// A state of `dim` coordinates near the world, sometimes hostile.
fn state<X: Vector>(rng: &mut Rng, lo: [f32; 2], hi: [f32; 2]) -> X {
    let mut x = X::ZERO;
    for (i, v) in x.as_mut().iter_mut().enumerate() {
        *v = if i < 2 && lo[i].is_finite() && hi[i].is_finite() && rng.below(8) != 0 {
            match rng.below(8) {
                0 => lo[i],
                1 => hi[i],
                _ => rng.range(lo[i], hi[i]),
            }
        } else {
            wild(rng, 1.0)
        };
    }
    x
}

fn goal(rng: &mut Rng, lo: [f32; 2], hi: [f32; 2]) -> PositionGoal {
    let c: [f32; 2] = state(rng, lo, hi);
    let radius = match rng.below(8) {
        0 => wild(rng, 1.0),
        1 => 1e30,
        _ => rng.range(0.2, 3.0),
    };
    let heading = rng
        .chance(0.3)
        .then(|| (wild(rng, 1.0), wild(rng, 0.5).abs()));
    PositionGoal {
        center: c,
        radius,
        heading,
    }
}

fn propagation(rng: &mut Rng, default: Propagation) -> Propagation {
    match rng.below(10) {
        0 => Propagation {
            step: wild(rng, default.step),
            ..default
        },
        1 => Propagation {
            min_steps: 0,
            ..default
        },
        2 => Propagation {
            min_steps: 5,
            max_steps: 4,
            ..default
        },
        3 => Propagation {
            step: 1e-6,
            min_steps: 1,
            max_steps: 1,
        },
        4 => Propagation {
            step: 1.0,
            min_steps: 1,
            max_steps: 3,
        },
        _ => default,
    }
}

// ---------------------------------------------------------------------------
// Running every planner.

#[derive(Clone, Copy, Debug)]
enum Kind {
    Rrt,
    AnytimeRrt,
    AoRrt,
    Sst,
    SstStar,
    AoEst,
}

const KINDS: [Kind; 6] = [
    Kind::Rrt,
    Kind::AnytimeRrt,
    Kind::AoRrt,
    Kind::Sst,
    Kind::SstStar,
    Kind::AoEst,
];

/// Storage a run needs besides the arena.
struct Buffers<X: Vector, U: Vector> {
    slots: Vec<Node<X, U>>,
    witnesses: Vec<Witness<X>>,
    counts: Vec<u32>,
    cache: Vec<EstCandidate<X, U>>,
    links: Vec<Link>,
    kd: Vec<KdNode<X>>,
    heap: Vec<HeapItem>,
    wlinks: Vec<Link>,
    wkd: Vec<KdNode<X>>,
    wheap: Vec<HeapItem>,
}

impl<X: Vector, U: Vector> Buffers<X, U> {
    fn new(capacity: usize, rng: &mut Rng) -> Self {
        let cells = IndexStorage::<X>::nodes_for(capacity, 8);
        let wcells = IndexStorage::<X>::nodes_for(capacity, WITNESS_BUCKET);
        // Sometimes starve the side tables, so that their "full" paths run.
        let starve = rng.chance(0.15);
        let side = |n: usize| if starve { n.min(1) } else { n };
        Buffers {
            slots: vec![Node::EMPTY; capacity],
            witnesses: vec![Witness::EMPTY; side(capacity)],
            counts: vec![0; side(4096)],
            cache: vec![EstCandidate::EMPTY; side(64)],
            links: vec![Link::EMPTY; capacity],
            kd: vec![KdNode::EMPTY; cells],
            heap: vec![HeapItem::EMPTY; side(cells + 64)],
            wlinks: vec![Link::EMPTY; capacity],
            wkd: vec![KdNode::EMPTY; wcells],
            wheap: vec![HeapItem::EMPTY; wcells + 64],
        }
    }
}

/// Stops after `budget` iterations and counts the questions.
struct Budget {
    budget: u64,
    asked: u64,
    improvements: u64,
}

impl Monitor for Budget {
    fn should_stop(&mut self, p: &Progress) -> bool {
        self.asked += 1;
        assert!(
            p.iterations <= self.budget,
            "the run went on past its budget"
        );
        p.iterations >= self.budget
    }

    fn improved(&mut self, p: &Progress) {
        self.improvements += 1;
        assert!(p.best_cost.is_some_and(|c| c.is_finite() && c >= 0.0));
    }
}

/// The checks every finished run must pass.
fn check_run<S: System>(
    what: &str,
    problem: &Problem<'_, S>,
    tree: &TreeOf<'_, S>,
    report: &Report,
    monitor: &Budget,
    elapsed: Duration,
) {
    assert!(elapsed < WATCHDOG, "{what}: took {elapsed:?}");
    assert!(report.iterations <= monitor.budget, "{what}: {report:?}");
    assert!(
        matches!(
            report.status,
            Status::Solved | Status::Stopped | Status::TreeFull | Status::Unsupported
        ),
        "{what}: {report:?}"
    );
    if report.status == Status::Stopped {
        assert_eq!(report.iterations, monitor.budget, "{what}: stopped early");
    }
    assert!(tree.len() <= tree.capacity(), "{what}");
    if report.status == Status::Unsupported {
        return;
    }
    if let Some(root) = tree.root() {
        let r = tree.get(root).unwrap();
        assert_eq!(r.state.as_ref(), problem.start().as_ref(), "{what}: root");
    }
    for (_, n) in tree.iter() {
        assert!(
            n.state.as_ref().iter().all(|v| v.is_finite()),
            "{what}: a non-finite state {:?}",
            n.state.as_ref()
        );
        assert!(
            problem.system().state_valid(problem.world(), &n.state),
            "{what}: an invalid state {:?}",
            n.state.as_ref()
        );
        assert!(
            n.cost.is_finite() && n.cost >= 0.0,
            "{what}: cost {}",
            n.cost
        );
    }
    match report.solution {
        Some(id) => {
            let n = tree
                .get(id)
                .unwrap_or_else(|| panic!("{what}: dead solution"));
            assert!(
                problem.in_goal(&n.state),
                "{what}: solution not in the goal"
            );
            let cost = report.cost.unwrap();
            assert!((cost - n.cost).abs() <= 1e-3 * cost.max(1.0), "{what}");
            assert!(monitor.improvements >= 1, "{what}: no improvement reported");
        }
        None => assert!(report.cost.is_none(), "{what}"),
    }
}

/// Runs `kind` with the scanning selector (`indexed = false`) or the
/// kd-tree one, and checks the run.
fn run_one<S: System>(
    what: &str,
    problem: &Problem<'_, S>,
    kind: Kind,
    indexed: bool,
    capacity: usize,
    budget: u64,
    rng: &mut Rng,
) {
    let mut b = Buffers::<S::State, S::Control>::new(capacity, rng);
    let seed = rng.next_u32() as u64;
    let Buffers {
        slots,
        witnesses,
        counts,
        cache,
        links,
        kd,
        heap,
        wlinks,
        wkd,
        wheap,
    } = &mut b;
    let mut tree = Tree::new(slots);
    let mut monitor = Budget {
        budget,
        asked: 0,
        improvements: 0,
    };
    let mut run_rng = Rng::seed(seed);
    let start = Instant::now();
    let storage = IndexStorage {
        links,
        nodes: kd,
        heap,
    };
    let witness_storage = IndexStorage {
        links: wlinks,
        nodes: wkd,
        heap: wheap,
    };
    let report = if indexed {
        match IndexedSelector::new(problem.system(), EuclideanScorer, storage) {
            Ok(mut sel) => solve(
                kind,
                problem,
                &mut tree,
                &mut sel,
                witnesses,
                witness_storage,
                counts,
                cache,
                &mut run_rng,
                &mut monitor,
            ),
            // A starved index is refused at construction: an outcome too.
            Err(IndexError::BadStorage) => return,
            Err(e) => panic!("{what}: the index refused its storage: {e:?}"),
        }
    } else {
        let mut sel = EuclideanScan::default();
        solve(
            kind,
            problem,
            &mut tree,
            &mut sel,
            witnesses,
            witness_storage,
            counts,
            cache,
            &mut run_rng,
            &mut monitor,
        )
    };
    let what = format!("{what} {kind:?} indexed={indexed} capacity={capacity} seed={seed}");
    check_run(&what, problem, &tree, &report, &monitor, start.elapsed());
}

#[allow(clippy::too_many_arguments)]
fn solve<'w, S: System, Sel: NodeSelector<S>>(
    kind: Kind,
    problem: &Problem<'_, S>,
    tree: &mut TreeOf<'_, S>,
    sel: &mut Sel,
    witnesses: &'w mut [Witness<S::State>],
    witness_index: IndexStorage<'w, S::State>,
    counts: &mut [u32],
    cache: &mut [EstCandidate<S::State, S::Control>],
    rng: &mut Rng,
    monitor: &mut Budget,
) -> Report {
    let metric = Metric::of(problem.system());
    let sst = SstParams::for_problem(problem);
    let sst_star = SstStarParams::for_problem(problem);
    let indexed_witnesses = rng.chance(0.5);
    match kind {
        Kind::Rrt => Rrt::default().solve(problem, tree, sel, rng, monitor),
        Kind::AnytimeRrt => AnytimeRrt::default().solve(problem, tree, sel, rng, monitor),
        Kind::AoRrt => AoRrt::default().solve(problem, tree, sel, rng, monitor),
        Kind::Sst if indexed_witnesses => match Sst::indexed(sst, witnesses, witness_index, metric)
        {
            Ok(mut p) => p.solve(problem, tree, sel, rng, monitor),
            Err(_) => Sst::new(sst, &mut []).solve(problem, tree, sel, rng, monitor),
        },
        Kind::Sst => Sst::new(sst, witnesses).solve(problem, tree, sel, rng, monitor),
        Kind::SstStar if indexed_witnesses => {
            match SstStar::indexed(sst_star, witnesses, witness_index, metric) {
                Ok(mut p) => p.solve(problem, tree, sel, rng, monitor),
                Err(_) => SstStar::new(sst_star, &mut []).solve(problem, tree, sel, rng, monitor),
            }
        }
        Kind::SstStar => SstStar::new(sst_star, witnesses).solve(problem, tree, sel, rng, monitor),
        Kind::AoEst => AoEst::new(AoEstParams::default(), counts, cache)
            .solve(problem, tree, sel, rng, monitor),
    }
}

/// Capacities from none at all to a few hundred nodes.
fn capacity(rng: &mut Rng) -> usize {
    match rng.below(6) {
        0 => rng.below(3) as usize,
        1 => 2 + rng.below(8) as usize,
        _ => 16 + rng.below(300) as usize,
    }
}

/// Draws cases for a system until `cases()` of them were accepted by
/// `Problem::new`, and runs every planner on each with both selectors;
/// returns (accepted, refused) counts.
fn campaign<S: System, F>(name: &str, seed: u64, make: F) -> (u64, u64)
where
    F: Fn(
        &mut Rng,
        &'static [Obstacle],
        [f32; 2],
        [f32; 2],
    ) -> Option<Result<Problem<'static, S>, String>>,
    S::Goal: 'static,
{
    let mut rng = Rng::seed(seed);
    let (mut accepted, mut refused, mut draws) = (0, 0, 0u64);
    while accepted < cases() && draws < 200 * cases() {
        draws += 1;
        let (lo, hi) = bounds(&mut rng);
        // Leaked so the problem can borrow them for 'static; a few MB in all.
        let obs: &'static [Obstacle] = Box::leak(obstacles(&mut rng, lo, hi).into_boxed_slice());
        match make(&mut rng, obs, lo, hi) {
            None => refused += 1,
            Some(Err(e)) => panic!("{name} draw {draws}: {e}"),
            Some(Ok(problem)) => {
                accepted += 1;
                // Fewer iterations with thousands of obstacles, to stay fast.
                let budget = if obs.len() > 100 { 4 } else { 120 };
                for kind in KINDS {
                    for indexed in [false, true] {
                        let cap = capacity(&mut rng);
                        run_one(
                            &format!("{name} draw {draws}"),
                            &problem,
                            kind,
                            indexed,
                            cap,
                            budget,
                            &mut rng,
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "{name}: {accepted} problems planned, {refused} refused by a constructor, in {draws} draws"
    );
    assert_eq!(accepted, cases(), "{name}: too few valid problems drawn");
    assert!(
        refused > 0,
        "{name}: the generator never produced an invalid case"
    );
    (accepted, refused)
}

/// The world as `World::new` must judge it, computed independently.
fn world_should_be_valid(lo: [f32; 2], hi: [f32; 2], obs: &[Obstacle]) -> bool {
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    let extent_ok = finite(&lo) && finite(&hi) && hi[0] > lo[0] && hi[1] > lo[1];
    let extent_finite = (hi[0] - lo[0]).is_finite() && (hi[1] - lo[1]).is_finite();
    extent_ok
        && extent_finite
        && obs.iter().all(|o| match *o {
            Obstacle::Circle { center, radius } => {
                finite(&center) && radius.is_finite() && radius > 0.0
            }
            Obstacle::Rect { min, max } => {
                finite(&min)
                    && finite(&max)
                    && max[0] > min[0]
                    && max[1] > min[1]
                    && (max[0] - min[0]).is_finite()
                    && (max[1] - min[1]).is_finite()
            }
        })
}

/// The world, checked against [`world_should_be_valid`].
fn world(
    lo: [f32; 2],
    hi: [f32; 2],
    obs: &'static [Obstacle],
) -> Result<Option<World<'static>>, String> {
    let should = world_should_be_valid(lo, hi, obs);
    match World::new(lo, hi, obs) {
        Ok(w) if should => Ok(Some(w)),
        Err(_) if !should => Ok(None),
        Ok(_) => Err(format!(
            "World::new accepted {lo:?}..{hi:?} with {} obstacles",
            obs.len()
        )),
        Err(e) => Err(format!(
            "World::new refused a valid world {lo:?}..{hi:?}: {e:?}"
        )),
    }
}

// ---------------------------------------------------------------------------
// The tests.

#[test]
fn dubins_car_under_adversarial_worlds() {
    campaign::<DubinsCar, _>("dubins", 0xd0b1, |rng, obs, lo, hi| {
        let w = match world(lo, hi, obs) {
            Ok(Some(w)) => w,
            Ok(None) => return None,
            Err(e) => return Some(Err(e)),
        };
        let mut params = DubinsParams::default();
        if rng.chance(0.2) {
            params.turn_rate = wild(rng, params.turn_rate);
            params.car_radius = wild(rng, params.car_radius);
        }
        let car = match DubinsCar::new(params) {
            Ok(c) => c,
            Err(_) => return None,
        };
        let start: [f32; 3] = state(rng, lo, hi);
        let prop = propagation(rng, Propagation::default());
        Problem::new(car, w, start, goal(rng, lo, hi), prop)
            .ok()
            .map(Ok)
    });
}

#[test]
fn trailer_under_adversarial_worlds() {
    campaign::<Trailer, _>("trailer", 0x7a11, |rng, obs, lo, hi| {
        let w = match world(lo, hi, obs) {
            Ok(Some(w)) => w,
            Ok(None) => return None,
            Err(e) => return Some(Err(e)),
        };
        let mut params = TrailerParams::default();
        // A hostile `max_substep` makes every step 4096 RK4 substeps, each
        // checked against every obstacle: bounded, but with thousands of
        // obstacles minutes per iteration, so only in small worlds here.
        if obs.len() <= 100 && rng.chance(0.2) {
            params.turn_rate = wild(rng, params.turn_rate);
            params.max_substep = wild(rng, params.max_substep);
        }
        let rig = Trailer::new(params).ok()?;
        let mut start: [f32; 4] = state(rng, lo, hi);
        if rng.chance(0.7) {
            start[3] = start[2];
        }
        let prop = propagation(rng, Trailer::default_propagation());
        Problem::new(rig, w, start, goal(rng, lo, hi), prop)
            .ok()
            .map(Ok)
    });
}

#[test]
fn double_pendulum_under_adversarial_worlds() {
    campaign::<DoublePendulum, _>("pendulum", 0x9e4d, |rng, obs, lo, hi| {
        let w = match world(lo, hi, obs) {
            Ok(Some(w)) => w,
            Ok(None) => return None,
            Err(e) => return Some(Err(e)),
        };
        let mut params = PendulumParams::default();
        if rng.chance(0.3) {
            params.model = PendulumModel::Paper;
        }
        if rng.chance(0.2) {
            params.length1 = wild(rng, params.length1);
            params.damping = wild(rng, 0.1).abs();
        }
        let arm = DoublePendulum::new(params).ok()?;
        let prop = propagation(rng, DoublePendulum::default_propagation());
        first_accepted(|| {
            let mut start: [f32; 4] = state(rng, lo, hi);
            if rng.chance(0.7) {
                start = [rng.range(-3.0, 3.0), 0.0, rng.range(-3.0, 3.0), 0.0];
            }
            let tip = match rng.below(6) {
                0 => wild(rng, 1.0),
                _ => rng.range(-2.0, 2.5),
            };
            Problem::new(arm, w, start, PendulumGoal { tip_height: tip }, prop).ok()
        })
        .map(Ok)
    });
}

/// NaN and infinities given to every field of every constructor are
/// refused with the constructor's typed error; so are the degenerate
/// values each documents.
#[test]
fn constructors_refuse_non_finite_input_field_by_field() {
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    // World bounds and obstacles.
    for v in bad {
        for i in 0..4 {
            let mut b = [0.0, 0.0, 10.0, 10.0];
            b[i] = v;
            let e = World::new([b[0], b[1]], [b[2], b[3]], &[]).unwrap_err();
            assert_eq!(e, (None, WorldError::NotFinite), "bound {i} = {v}");
        }
        for i in 0..3 {
            let mut c = [1.0, 1.0, 1.0];
            c[i] = v;
            let o = [Obstacle::Circle {
                center: [c[0], c[1]],
                radius: c[2],
            }];
            let e = World::new([0.0; 2], [10.0; 2], &o).unwrap_err();
            assert_eq!(e.0, Some(0), "circle field {i} = {v}: {e:?}");
        }
        for i in 0..4 {
            let mut r = [1.0, 1.0, 2.0, 2.0];
            r[i] = v;
            let o = [Obstacle::Rect {
                min: [r[0], r[1]],
                max: [r[2], r[3]],
            }];
            let e = World::new([0.0; 2], [10.0; 2], &o).unwrap_err();
            assert_eq!(e.0, Some(0), "rect field {i} = {v}: {e:?}");
        }
    }
    // Bounds whose extent overflows f32 are refused too: every sample in
    // them would be infinite.
    assert_eq!(
        World::new([-f32::MAX; 2], [f32::MAX; 2], &[]).unwrap_err(),
        (None, WorldError::TooLarge)
    );
    let wide = [Obstacle::Rect {
        min: [-f32::MAX, 0.0],
        max: [f32::MAX, 1.0],
    }];
    assert_eq!(
        World::new([0.0; 2], [1.0; 2], &wide).unwrap_err(),
        (Some(0), WorldError::TooLarge)
    );
    assert!(World::new([-1e38; 2], [1e38; 2], &[]).is_ok());
    assert_eq!(
        World::new(
            [0.0; 2],
            [1.0; 2],
            &[Obstacle::Circle {
                center: [0.5; 2],
                radius: 0.0
            }]
        )
        .unwrap_err(),
        (Some(0), WorldError::NonPositiveRadius)
    );

    // Every f32 field of every system's parameters.
    fn each_field<P: Copy, T, E: core::fmt::Debug>(
        base: P,
        fields: &[fn(&mut P) -> &mut f32],
        new: fn(P) -> Result<T, E>,
        name: &str,
    ) {
        assert!(new(base).is_ok(), "{name}: the defaults are valid");
        for (i, field) in fields.iter().enumerate() {
            for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let mut p = base;
                *field(&mut p) = v;
                assert!(new(p).is_err(), "{name}: field {i} = {v} accepted");
            }
        }
    }
    each_field(
        DubinsParams::default(),
        &[
            |p| &mut p.turn_rate,
            |p| &mut p.axle_length,
            |p| &mut p.speed_max,
            |p| &mut p.car_radius,
            |p| &mut p.heading_weight,
        ],
        DubinsCar::new,
        "dubins",
    );
    each_field(
        TrailerParams::default(),
        &[
            |p| &mut p.turn_rate,
            |p| &mut p.wheelbase,
            |p| &mut p.trailer_wheelbase,
            |p| &mut p.hitch_offset,
            |p| &mut p.speed_max,
            |p| &mut p.jackknife_limit,
            |p| &mut p.tractor_length,
            |p| &mut p.tractor_width,
            |p| &mut p.tractor_rear_overhang,
            |p| &mut p.trailer_length,
            |p| &mut p.trailer_width,
            |p| &mut p.trailer_rear_overhang,
            |p| &mut p.max_substep,
            |p| &mut p.heading_weight,
            |p| &mut p.trailer_weight,
        ],
        Trailer::new,
        "trailer",
    );
    each_field(
        PendulumParams::default(),
        &[
            |p| &mut p.length1,
            |p| &mut p.length2,
            |p| &mut p.mass1,
            |p| &mut p.mass2,
            |p| &mut p.gravity,
            |p| &mut p.damping,
            |p| &mut p.torque1_max,
            |p| &mut p.torque2_max,
            |p| &mut p.velocity_max,
            |p| &mut p.pivot[0],
            |p| &mut p.pivot[1],
            |p| &mut p.link_radius,
            |p| &mut p.max_substep,
            |p| &mut p.velocity_weight,
        ],
        DoublePendulum::new,
        "pendulum",
    );

    // Problems: a non-finite start, goal or step.
    let w = World::new([0.0; 2], [10.0; 2], &[]).unwrap();
    let car = DubinsCar::default();
    let g = PositionGoal::disc([8.0, 8.0], 1.0);
    let p = Propagation::default();
    for v in bad {
        for i in 0..3 {
            let mut s = [1.0, 1.0, 0.0];
            s[i] = v;
            assert_eq!(
                Problem::new(car, w, s, g, p).unwrap_err(),
                ProblemError::StartInvalid,
                "start[{i}] = {v}"
            );
        }
        for goal in [
            PositionGoal::disc([v, 8.0], 1.0),
            PositionGoal::disc([8.0, 8.0], v),
            PositionGoal {
                heading: Some((v, 0.1)),
                ..g
            },
            PositionGoal {
                heading: Some((0.0, v)),
                ..g
            },
        ] {
            assert_eq!(
                Problem::new(car, w, [1.0, 1.0, 0.0], goal, p).unwrap_err(),
                ProblemError::GoalMalformed,
                "{goal:?}"
            );
        }
        let step = Propagation { step: v, ..p };
        assert_eq!(
            Problem::new(car, w, [1.0, 1.0, 0.0], g, step).unwrap_err(),
            ProblemError::BadPropagation
        );
        let arm = DoublePendulum::default();
        let wp = World::new([-3.0; 2], [3.0; 2], &[]).unwrap();
        assert!(Problem::new(
            arm,
            wp,
            [0.0; 4],
            PendulumGoal { tip_height: v },
            DoublePendulum::default_propagation()
        )
        .is_err());
    }
    // An arena of no slots refuses its root; planning on it is TreeFull.
    let mut none: [Node<[f32; 3], [f32; 2]>; 0] = [];
    let mut tree = Tree::new(&mut none);
    assert!(tree.add_root([1.0, 1.0, 0.0]).is_err());
    let problem = Problem::new(car, w, [1.0, 1.0, 0.0], g, p).unwrap();
    let r = Rrt::default().solve(
        &problem,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut Rng::seed(1),
        &mut IterationLimit(10),
    );
    assert_eq!(r.status, Status::TreeFull);
}
