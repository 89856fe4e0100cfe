//! Labels for systems without a closed-form minimum time.
//!
//! Two procedures, both generic over the system:
//!
//! * **Search labels** ([`search_labels`], `l4kde dataset --labels
//!   planner`, on any system): from each of
//!   many root states, an obstacle-free uniform-cost search over the
//!   system's extreme controls on a fine state lattice
//!   ([`super::search::uniform_cost_search`]) at a few scales; every
//!   representative it claims is reached by a real trajectory whose
//!   duration is its label, and the search makes that duration the
//!   cheapest found for its cell. Labels are drawn from the
//!   representatives log-uniformly in cost, some of them paired with an
//!   ancestor on their own path instead of the root (a sub-path of a
//!   shortest path is a shortest path). On the Dubins car, where the exact
//!   cost is known, they are within a few per cent of it
//!   ([`dubins_label_quality`]): `l4kde dataset --system dubins --labels
//!   planner --samples 40000` gives label / exact cost mean 1.026, median
//!   1.014, p90 1.061, p99 1.151, min 1.000 (two minutes on two cores),
//!   where `--labels tree` gives mean 3.24, median 2.72, p90 4.94.
//! * **Pose labels** (`--labels pose`, [`SearchLabelOptions::pose`]; the
//!   vehicles): the same searches, but a label is the cheapest arrival,
//!   through the start, at the *pose* of the target (the coordinates a
//!   goal checks, [`SearchLabeled::pose_coordinates`]: the tractor's rear
//!   axle and heading, in the scale's cells), whatever the trailer's
//!   heading; the row's target is a member of that pose cell drawn
//!   uniformly, so its hitch angle varies while the label does not. A
//!   planner's sample carries a hitch angle drawn uniformly, which its
//!   extension does not try to reach and its goal does not check;
//!   state labels price reaching it, pose labels do not (the README's
//!   Table 2 measures what that does to node choice). On the car, whose
//!   pose is its state, they are the state labels.
//! * **Tree labels** ([`planner_labels()`], `--labels tree`): the
//!   cost-to-come of the nodes of long obstacle-free planning runs, the
//!   earlier procedure, kept for comparison:
//!
//!   1. for each of `starts` start states, build an obstacle-free problem
//!      whose goal cannot be reached (so the run grows its tree for the
//!      whole iteration budget) – the caller's `make` closure decides the
//!      world, the start and the system parameters;
//!   2. run the planner for `iterations` iterations;
//!   3. every tree node yields the pair `(root, node, cost-to-come)`, and
//!      optionally `(ancestor, node, cost difference)` for its nearest
//!      ancestors ([`TreePairs`]).
//!
//! Either way every label is the duration of a feasible trajectory, an
//! **upper bound** on the true minimum time; how far above it is depends
//! on the procedure. A non-optimising planner such as RRT labels each node
//! with the duration of whatever path happened to reach it first (for the
//! car about 3× the optimum); SST\* run long improves that (1.4× after
//! 200 000 iterations), the lattice search reaches a few per cent for a
//! fraction of the work. On the trailer (no exact cost) the search labels
//! sit at a median 1.0–1.08× the tractor's Dubins lower bound
//! ([`l4kde_core::system::System::time_lower_bound`]),
//! the tree labels at 2.0–2.2×.
//!
//! Roots (starts) are processed in parallel, each with its own generator
//! seeded from `(seed, root index)`, and concatenated in order:
//! deterministic for a seed.

use super::search::{cell_key, uniform_cost_search, CellMap, Reached, SearchOptions};
use super::{chunk_rng, dubins_cost, rows_of, tree_pairs, Labeled, Table, TreePairs};
use indicatif::ProgressBar;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::problem::{GoalCheck, Problem, Propagation};
use l4kde_core::rng::Rng;
use l4kde_core::select::NodeSelector;
use l4kde_core::system::dubins::{DubinsCar, DubinsParams};
use l4kde_core::system::pendulum::{DoublePendulum, PendulumGoal, PendulumModel, PendulumParams};
use l4kde_core::system::trailer::{Trailer, TrailerParams};
use l4kde_core::system::{PositionGoal, System};
use l4kde_core::tree::{Node, Tree};
use l4kde_core::world::World;
use rayon::prelude::*;

/// Options of [`planner_labels`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerLabelOptions {
    /// Number of start states (one planning run each).
    pub starts: usize,
    /// Iterations per run.
    pub iterations: u64,
    /// Tree capacity per run (the run ends early when it is full).
    pub capacity: usize,
    /// Seed.
    pub seed: u64,
    /// Which pairs each tree yields.
    pub pairs: TreePairs,
}

impl Default for PlannerLabelOptions {
    fn default() -> Self {
        PlannerLabelOptions {
            starts: 100,
            iterations: 2_000,
            capacity: 2_001,
            seed: 1,
            pairs: TreePairs { ancestors: 0 },
        }
    }
}

/// Labels pairs with the cost-to-come of planning trees (see the module docs).
///
/// `make(i, rng)` builds the problem of start `i`; `planner` and `selector`
/// are cloned for every run.
pub fn planner_labels<'w, S, P, Sel, F>(
    opts: &PlannerLabelOptions,
    make: F,
    planner: &P,
    selector: &Sel,
    progress: &ProgressBar,
) -> anyhow::Result<Table>
where
    S: Labeled + Sync,
    S::State: Send + Sync,
    S::Control: Send + Sync,
    P: Planner<S> + Clone + Sync,
    Sel: NodeSelector<S> + Clone + Sync,
    F: Fn(usize, &mut Rng) -> anyhow::Result<Problem<'w, S>> + Sync,
{
    if opts.capacity < 2 {
        anyhow::bail!("tree capacity must be at least 2");
    }
    let parts: Vec<anyhow::Result<Table>> = (0..opts.starts)
        .into_par_iter()
        .map(|i| {
            let mut rng = chunk_rng(opts.seed, i as u64);
            let problem = make(i, &mut rng)?;
            let mut slots = vec![Node::<S::State, S::Control>::EMPTY; opts.capacity];
            let mut tree = Tree::new(&mut slots);
            let mut p = planner.clone();
            let mut sel = selector.clone();
            p.solve(
                &problem,
                &mut tree,
                &mut sel,
                &mut rng,
                &mut IterationLimit(opts.iterations),
            );
            let mut t = Table::for_system::<S>();
            rows_of(
                problem.system(),
                &tree_pairs::<S>(&tree, opts.pairs),
                &mut t,
            );
            progress.inc(1);
            Ok(t)
        })
        .collect();
    let mut table = Table::for_system::<S>();
    for p in parts {
        table.data.extend_from_slice(&p?.data);
    }
    Ok(table)
}

/// One scale of the lattice search of [`search_labels`]: its
/// propagation, cell sizes and cost range.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchScale {
    /// Integration step of the propagation, s.
    pub step: f32,
    /// Integration steps each control is held (one primitive).
    pub hold_steps: u16,
    /// Cell size per state coordinate (rad for angles).
    pub resolution: Vec<f32>,
    /// The scale labels costs from the previous scale's `max_cost` (the
    /// first: [`SearchLabelOptions::min_cost`]) up to this, in s.
    pub max_cost: f32,
    /// Most representatives of one search.
    pub max_states: usize,
}

/// A system whose labels the lattice search can make: the controls it
/// expands with and its scales.
pub trait SearchLabeled: Labeled + Copy
where
    Self::Goal: GoalCheck<Self>,
{
    /// The controls every state is expanded with (for a time-optimal
    /// problem, the extreme ones: full speed, a few steering angles; every
    /// corner of the torque box).
    fn search_controls(&self) -> Vec<Self::Control>;

    /// The scales, finest first, with increasing `max_cost`.
    fn search_scales(&self) -> Vec<SearchScale>;

    /// How many leading state coordinates make the system's pose, the
    /// part of a state a goal constrains (pose labels,
    /// [`SearchLabelOptions::pose`]); `None`: the system has no pose short
    /// of its whole state.
    fn pose_coordinates(&self) -> Option<usize> {
        None
    }
}

/// Options of [`search_labels`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchLabelOptions {
    /// Number of roots (one search per scale each).
    pub roots: usize,
    /// Labels drawn per root.
    pub per_root: usize,
    /// Share of the labels whose start is a random ancestor of the labelled
    /// state on its own search path instead of the root.
    pub ancestor_share: f32,
    /// Share of the labels drawn uniformly over a scale's representatives
    /// (the rest are drawn log-uniformly in cost).
    pub uniform_share: f32,
    /// Smallest cost labelled, s.
    pub min_cost: f32,
    /// Largest cost labelled, s (the scales above it are not searched;
    /// default: all of them).
    pub max_cost: f32,
    /// Seed.
    pub seed: u64,
    /// Pose labels: a label is the cheapest arrival, through the start,
    /// at the target's pose ([`SearchLabeled::pose_coordinates`]: the
    /// tractor's position and heading), whatever the rest of the state
    /// (the trailer's heading), instead of the cost of the target state
    /// itself (see [`search_labels`]).
    pub pose: bool,
}

impl Default for SearchLabelOptions {
    /// 2 000 labels per root, a quarter of them from ancestors, a fifth
    /// drawn uniformly, costs from 0.05 s up to the last scale's.
    fn default() -> Self {
        SearchLabelOptions {
            roots: 100,
            per_root: 2_000,
            ancestor_share: 0.25,
            uniform_share: 0.2,
            min_cost: 0.05,
            max_cost: f32::INFINITY,
            seed: 1,
            pose: false,
        }
    }
}

/// Log-cost bins per scale of [`search_labels`].
const BINS_PER_SCALE: usize = 8;

/// Near-optimal labels from lattice searches (see the module docs).
///
/// `make(i, rng)` builds root `i`'s problem: its system (parameters), its
/// start (the root) and an obstacle-free world large enough that its
/// bounds never bind (the propagation is replaced by each scale's). Of
/// every root, [`SearchLabelOptions::per_root`] labels are drawn, shared
/// between the scales in proportion to the logarithmic width of their
/// cost ranges; within a scale, a label is a representative drawn
/// log-uniformly in cost (or, with probability `uniform_share`, uniformly),
/// each at most once, paired with the root or, with probability
/// `ancestor_share`, with a uniformly drawn proper ancestor of it on its
/// own search path (label: the cost difference).
pub fn search_labels<'w, S, F>(
    opts: &SearchLabelOptions,
    make: F,
    progress: &ProgressBar,
) -> anyhow::Result<Table>
where
    S: SearchLabeled + Sync,
    S::Goal: GoalCheck<S>,
    S::State: Send + Sync,
    S::Control: Send + Sync,
    F: Fn(usize, &mut Rng) -> anyhow::Result<Problem<'w, S>> + Sync,
{
    if !(opts.min_cost.is_finite() && opts.min_cost > 0.0) {
        anyhow::bail!("the smallest labelled cost must be positive");
    }
    if opts.max_cost.is_nan() || opts.max_cost <= opts.min_cost {
        anyhow::bail!("the largest labelled cost must exceed the smallest");
    }
    let parts: Vec<anyhow::Result<Table>> = (0..opts.roots)
        .into_par_iter()
        .map(|i| {
            let mut rng = chunk_rng(opts.seed, i as u64);
            let problem = make(i, &mut rng)?;
            let t = root_labels(opts, &problem, &mut rng)?;
            progress.inc(1);
            Ok(t)
        })
        .collect();
    let mut table = Table::for_system::<S>();
    for p in parts {
        table.data.extend_from_slice(&p?.data);
    }
    Ok(table)
}

/// Splits `total` into parts proportional to `weights` (largest remainders).
fn apportion(total: usize, weights: &[f64]) -> Vec<usize> {
    let sum: f64 = weights.iter().sum();
    if weights.is_empty() || sum.is_nan() || sum <= 0.0 {
        return vec![0; weights.len()];
    }
    let exact: Vec<f64> = weights.iter().map(|w| total as f64 * w / sum).collect();
    let mut parts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut order: Vec<usize> = (0..weights.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let short = total - parts.iter().sum::<usize>();
    for &k in order.iter().take(short) {
        parts[k] += 1;
    }
    parts
}

/// The labels of one root (see [`search_labels`]).
fn root_labels<S>(
    opts: &SearchLabelOptions,
    problem: &Problem<'_, S>,
    rng: &mut Rng,
) -> anyhow::Result<Table>
where
    S: SearchLabeled,
    S::Goal: GoalCheck<S>,
{
    let sys = problem.system();
    let controls = sys.search_controls();
    let scales = sys.search_scales();
    let mut ranges = Vec::with_capacity(scales.len());
    let mut lo = opts.min_cost;
    let mut scales = scales;
    for sc in &mut scales {
        if sc.max_cost.is_nan() || sc.max_cost <= lo {
            anyhow::bail!("search scales need increasing costs above the smallest label");
        }
        if lo >= opts.max_cost {
            break;
        }
        sc.max_cost = sc.max_cost.min(opts.max_cost);
        ranges.push((lo, sc.max_cost));
        lo = sc.max_cost;
    }
    scales.truncate(ranges.len());
    let widths: Vec<f64> = ranges.iter().map(|&(a, b)| f64::from(b / a).ln()).collect();
    let counts = apportion(opts.per_root, &widths);
    let mut pairs = Vec::with_capacity(opts.per_root);
    for ((sc, &(lo, hi)), &n) in scales.iter().zip(&ranges).zip(&counts) {
        let p = Problem::new(
            *sys,
            *problem.world(),
            *problem.start(),
            *problem.goal(),
            Propagation {
                step: sc.step,
                min_steps: 1,
                max_steps: sc.hold_steps.max(1),
            },
        )
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        let reached = uniform_cost_search(
            &p,
            &controls,
            &SearchOptions {
                hold_steps: sc.hold_steps.max(1),
                resolution: sc.resolution.clone(),
                max_cost: hi,
                max_states: sc.max_states,
            },
        );
        let cells = match (opts.pose, sys.pose_coordinates()) {
            (false, _) => None,
            (true, Some(k)) => Some(PoseCells::of(sys, &reached, &sc.resolution[..k])),
            (true, None) => anyhow::bail!("system `{}` has no pose to label", S::NAME),
        };
        draw_labels(opts, &reached, (lo, hi), n, rng, &mut pairs, cells.as_ref());
    }
    let mut t = Table::for_system::<S>();
    rows_of(sys, &pairs, &mut t);
    Ok(t)
}

/// The representatives of one search grouped by the cell of their pose
/// (the leading coordinates, at the scale's resolution; angles on the
/// circle): the candidates of a pose label.
#[derive(Debug)]
struct PoseCells {
    /// Per representative, its cell.
    cell_of: Vec<u32>,
    /// Per cell, its representatives in claim order (increasing cost).
    members: Vec<Vec<u32>>,
}

impl PoseCells {
    /// The cells of the first `resolution.len()` coordinates, as the search
    /// keys its own ([`cell_key`]).
    fn of<S: System>(sys: &S, reached: &[Reached<S::State>], resolution: &[f32]) -> PoseCells {
        let angular = sys.angular();
        let mut index = CellMap::<u32>::default();
        let mut cell_of = Vec::with_capacity(reached.len());
        let mut members: Vec<Vec<u32>> = Vec::new();
        for (i, r) in reached.iter().enumerate() {
            let fresh = members.len() as u32;
            let c = *index
                .entry(cell_key(r.state.as_ref(), resolution, angular))
                .or_insert(fresh);
            if c == fresh {
                members.push(Vec::new());
            }
            members[c as usize].push(i as u32);
            cell_of.push(c);
        }
        PoseCells { cell_of, members }
    }
}

/// Whether representative `m` is `a` or lies below it on the search's
/// paths (a parent is always claimed before its children, so the walk
/// stops once it passes below `a`'s index).
fn descends_from<X>(reached: &[Reached<X>], mut m: u32, a: u32) -> bool {
    loop {
        if m == a {
            return true;
        }
        if m < a {
            return false;
        }
        match reached.get(m as usize).and_then(|r| r.parent) {
            Some(p) => m = p,
            None => return false,
        }
    }
}

/// Draws `n` labels of `reached` with costs in `(lo, hi]` into `pairs`.
fn draw_labels<X: Copy>(
    opts: &SearchLabelOptions,
    reached: &[Reached<X>],
    (lo, hi): (f32, f32),
    n: usize,
    rng: &mut Rng,
    pairs: &mut Vec<(X, X, f32)>,
    pose: Option<&PoseCells>,
) {
    let Some(root) = reached.first() else {
        return;
    };
    let (llo, lhi) = (lo.ln(), hi.ln());
    let bin_of = |c: f32| {
        let b = ((c.ln() - llo) / (lhi - llo) * BINS_PER_SCALE as f32).floor();
        (b.max(0.0) as usize).min(BINS_PER_SCALE - 1)
    };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); BINS_PER_SCALE];
    let mut all = Vec::new();
    for (i, r) in reached.iter().enumerate() {
        if r.cost > lo && r.cost <= hi {
            bins[bin_of(r.cost)].push(i as u32);
            all.push(i as u32);
        }
    }
    // Fisher–Yates with the root's generator: each bin is drawn from its end.
    let shuffle = |v: &mut Vec<u32>, rng: &mut Rng| {
        for i in (1..v.len()).rev() {
            let j = rng.below(i as u32 + 1) as usize;
            v.swap(i, j);
        }
    };
    for b in &mut bins {
        shuffle(b, rng);
    }
    shuffle(&mut all, rng);
    let mut used = vec![false; reached.len()];
    let mut left = all.len();
    for _ in 0..n {
        if left == 0 {
            break;
        }
        let pick = if rng.chance(opts.uniform_share) {
            loop {
                match all.pop() {
                    Some(i) if used[i as usize] => continue,
                    other => break other,
                }
            }
        } else {
            let want = bin_of((llo + (lhi - llo) * rng.unit()).exp());
            // The wanted bin, else the nearest one that still has a state.
            let mut found = None;
            'search: for d in 0..BINS_PER_SCALE {
                for b in [want.wrapping_sub(d), want + d] {
                    let Some(bin) = bins.get_mut(b) else {
                        continue;
                    };
                    while let Some(i) = bin.pop() {
                        if !used[i as usize] {
                            found = Some(i);
                            break 'search;
                        }
                    }
                }
            }
            found
        };
        let Some(i) = pick else {
            continue;
        };
        used[i as usize] = true;
        left -= 1;
        let x = &reached[i as usize];
        // The proper ancestors of x, nearest first (the root excluded).
        let mut start = (root.state, 0.0f32, 0u32);
        if rng.chance(opts.ancestor_share) {
            let mut chain = Vec::new();
            let mut p = x.parent;
            while let Some(k) = p {
                if k == 0 {
                    break;
                }
                let a = &reached[k as usize];
                chain.push((a.state, a.cost, k));
                p = a.parent;
            }
            if !chain.is_empty() {
                start = chain[rng.below(chain.len() as u32) as usize];
            }
        }
        match pose {
            None => pairs.push((start.0, x.state, x.cost - start.1)),
            Some(cells) => {
                // The cheapest member of x's pose cell reached through the
                // start (x itself is one), and as the target a member drawn
                // uniformly, so that the rest of its state varies (by a
                // generator of its own, so that the draws of x and the
                // starts are those of the state labels).
                let members = &cells.members[cells.cell_of[i as usize] as usize];
                let best = members
                    .iter()
                    .map(|&m| &reached[m as usize])
                    .zip(members)
                    .filter(|(r, &m)| r.cost < x.cost && descends_from(reached, m, start.2))
                    .map(|(r, _)| r.cost)
                    .fold(x.cost, f32::min);
                let target = members[Rng::seed(u64::from(i)).below(members.len() as u32) as usize];
                pairs.push((start.0, reached[target as usize].state, best - start.1));
            }
        }
    }
}

/// The search scales of the car and the trailer: positions and headings
/// in cells of 0.05 m and 0.05 rad up to 1.5 s, 0.1 m and 0.1 rad up to 5
/// s, 0.2 m and 0.15 rad up to `far` s, primitives one integration step
/// of the cell size (at top speed `v`); `extra` are the further
/// angular coordinates' cells (the trailer's heading) at each scale.
fn vehicle_scales(v: f32, far: f32, extra: [f32; 3], max_states: usize) -> Vec<SearchScale> {
    [
        (0.05f32, 0.05f32, 1.5f32),
        (0.1, 0.1, 5.0),
        (0.2, 0.15, far),
    ]
    .iter()
    .zip(extra)
    .map(|(&(cell, angle, max_cost), e)| {
        let mut resolution = vec![cell, cell, angle];
        if e > 0.0 {
            resolution.push(e);
        }
        SearchScale {
            step: cell / v,
            hold_steps: 1,
            resolution,
            max_cost,
            max_states,
        }
    })
    .collect()
}

/// Steering angles of the vehicles' search: `n` equally spaced in `[-s, s]`.
fn steering_levels(s: f32, n: usize) -> impl Iterator<Item = f32> {
    (0..n).map(move |k| -s + 2.0 * s * k as f32 / (n - 1).max(1) as f32)
}

/// Largest cost the car's and the trailer's searches label, s at 1 m/s.
pub const VEHICLE_MAX_COST: f32 = 20.0;

impl SearchLabeled for DubinsCar {
    /// Top speed with seven steering angles from full left to full right.
    fn search_controls(&self) -> Vec<[f32; 2]> {
        let v = self.params().speed_max;
        steering_levels(self.max_steer(), 7)
            .map(|s| [v, s])
            .collect()
    }

    fn search_scales(&self) -> Vec<SearchScale> {
        vehicle_scales(
            self.params().speed_max,
            VEHICLE_MAX_COST / self.params().speed_max,
            [0.0; 3],
            3_000_000,
        )
    }

    /// The whole state: the car's pose labels are its state labels.
    fn pose_coordinates(&self) -> Option<usize> {
        Some(3)
    }
}

impl SearchLabeled for Trailer {
    /// Top speed with seven steering angles from full left to full right.
    fn search_controls(&self) -> Vec<[f32; 2]> {
        let v = self.params().speed_max;
        steering_levels(self.max_steer(), 7)
            .map(|s| [v, s])
            .collect()
    }

    /// The car's scales, with the trailer's heading in cells of 0.1, 0.15
    /// and 0.2 rad.
    fn search_scales(&self) -> Vec<SearchScale> {
        vehicle_scales(
            self.params().speed_max,
            VEHICLE_MAX_COST / self.params().speed_max,
            [0.1, 0.15, 0.2],
            6_000_000,
        )
    }

    /// The tractor's rear axle and heading (what a [`PositionGoal`]
    /// checks), not the trailer's heading.
    fn pose_coordinates(&self) -> Option<usize> {
        Some(3)
    }
}

impl SearchLabeled for DoublePendulum {
    /// Every corner of the torque box and the zero torque of each joint.
    fn search_controls(&self) -> Vec<[f32; 2]> {
        let (t1, t2) = (self.params().torque1_max, self.params().torque2_max);
        let mut v = Vec::with_capacity(9);
        for a in [-t1, 0.0, t1] {
            for b in [-t2, 0.0, t2] {
                v.push([a, b]);
            }
        }
        v
    }

    /// Angles in cells of 0.04 / 0.08 / 0.16 rad and rates of 0.16 / 0.32
    /// / 0.64 rad/s, primitives of 0.02 / 0.04 / 0.08 s, up to 0.4, 1.2
    /// and 4 s.
    fn search_scales(&self) -> Vec<SearchScale> {
        [
            (0.04f32, 0.16f32, 0.02f32, 0.4f32),
            (0.08, 0.32, 0.04, 1.2),
            (0.16, 0.64, 0.08, 4.0),
        ]
        .iter()
        .map(|&(a, w, dt, max_cost)| SearchScale {
            step: dt,
            hold_steps: 1,
            resolution: vec![a, w, a, w],
            max_cost,
            max_states: 3_000_000,
        })
        .collect()
    }
}

/// Half width of the margin around the label box that the vehicles'
/// search worlds add, m per m/s of top speed: beyond the farthest cost
/// labelled, so that the world's bounds never bind.
const VEHICLE_MARGIN: f32 = VEHICLE_MAX_COST + 5.0;

/// The car's root for [`search_labels`]: Ω drawn from `turn_rates`, the
/// start uniform in `[0, extent]²` with a uniform heading, in an
/// obstacle-free world that extends [`VEHICLE_MAX_COST`] (times the top
/// speed) and more beyond the box on every side.
pub fn dubins_search_problem(
    turn_rates: &[f32],
    extent: f32,
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, DubinsCar>> {
    let w = *turn_rates
        .get(rng.below(turn_rates.len() as u32) as usize)
        .ok_or_else(|| anyhow::anyhow!("no turn rates"))?;
    let car = DubinsCar::new(DubinsParams {
        turn_rate: w,
        ..DubinsParams::default()
    })
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let m = VEHICLE_MARGIN * car.params().speed_max;
    let world = World::new([-m, -m], [extent + m, extent + m], &[])
        .map_err(|(_, e)| anyhow::anyhow!("{e}"))?;
    let start = [
        rng.range(0.0, extent),
        rng.range(0.0, extent),
        rng.range(-std::f32::consts::PI, std::f32::consts::PI),
    ];
    let goal = PositionGoal::disc([-m + 0.01, -m + 0.01], 0.001);
    Problem::new(car, world, start, goal, Default::default()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The trailer's root for [`search_labels`]: Ω drawn from `turn_rates`
/// (the other parameters [`TrailerParams::default`]'s), the tractor's
/// rear axle uniform in `[0, extent]²`, its heading uniform, the hitch
/// angle uniform within 90 % of the jackknife limit, in an obstacle-free
/// world with the margin of [`dubins_search_problem`].
pub fn trailer_search_problem(
    turn_rates: &[f32],
    extent: f32,
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, Trailer>> {
    let w = *turn_rates
        .get(rng.below(turn_rates.len() as u32) as usize)
        .ok_or_else(|| anyhow::anyhow!("no turn rates"))?;
    let params = TrailerParams {
        turn_rate: w,
        ..TrailerParams::default()
    };
    let t = Trailer::new(params).map_err(|e| anyhow::anyhow!("{e}"))?;
    let m = VEHICLE_MARGIN * params.speed_max;
    let world = World::new([-m, -m], [extent + m, extent + m], &[])
        .map_err(|(_, e)| anyhow::anyhow!("{e}"))?;
    let th = rng.range(-std::f32::consts::PI, std::f32::consts::PI);
    let h = 0.9 * params.jackknife_limit;
    let start = [
        rng.range(0.0, extent),
        rng.range(0.0, extent),
        th,
        l4kde_core::math::wrap_angle(th - rng.range(-h, h)),
    ];
    let goal = PositionGoal::disc([-m + 0.01, -m + 0.01], 0.001);
    Problem::new(t, world, start, goal, Default::default()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The pendulum's root for [`search_labels`]: [`pendulum_label_params`]
/// with `torque1_max` and `torque2_max` drawn from the two lists, the
/// start uniform over the state space, and the unreachable goal of
/// [`pendulum_label_problem`].
pub fn pendulum_search_problem(
    torques1: &[f32],
    torques2: &[f32],
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, DoublePendulum>> {
    let pick = |v: &[f32], rng: &mut Rng| {
        v.get(rng.below(v.len() as u32) as usize)
            .copied()
            .ok_or_else(|| anyhow::anyhow!("no torque bounds"))
    };
    let (t1, t2) = (pick(torques1, rng)?, pick(torques2, rng)?);
    let params = PendulumParams {
        torque1_max: t1,
        torque2_max: t2,
        ..pendulum_label_params()
    };
    pendulum_problem_with(params, rng)
}

/// An obstacle-free pendulum problem with `params`: the start uniform over
/// the state space, the goal just below full reach ([`pendulum_label_problem`]
/// with other parameters).
pub fn pendulum_problem_with(
    params: PendulumParams,
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, DoublePendulum>> {
    let arm = DoublePendulum::new(params).map_err(|e| anyhow::anyhow!("{e}"))?;
    let h = PENDULUM_LABEL_HALF_EXTENT;
    let world = World::new([-h, -h], [h, h], &[]).map_err(|(_, e)| anyhow::anyhow!("{e}"))?;
    let start = arm.sample_state(&world, rng);
    let goal = PendulumGoal {
        tip_height: params.pivot[1] + arm.reach() * (1.0 - 1e-6),
    };
    Problem::new(
        arm,
        world,
        start,
        goal,
        DoublePendulum::default_propagation(),
    )
    .map_err(|e| anyhow::anyhow!("{e}"))
}

/// An obstacle-free Dubins labelling problem in the box `[0, extent]²`: the
/// start uniform (0.5 m from the walls), Ω drawn from `turn_rates`, and a goal
/// no state can reach (a disc at the box corner, smaller than the car's
/// footprint margin), so the planner grows its tree for the whole budget.
pub fn dubins_label_problem(
    turn_rates: &[f32],
    extent: f32,
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, DubinsCar>> {
    let w = *turn_rates
        .get(rng.below(turn_rates.len() as u32) as usize)
        .ok_or_else(|| anyhow::anyhow!("no turn rates"))?;
    let params = DubinsParams {
        turn_rate: w,
        ..DubinsParams::default()
    };
    let car = DubinsCar::new(params).map_err(|e| anyhow::anyhow!("{e}"))?;
    let world =
        World::new([0.0, 0.0], [extent, extent], &[]).map_err(|(_, e)| anyhow::anyhow!("{e}"))?;
    let m = 0.5f32.min(0.25 * extent);
    let start = [
        rng.range(m, extent - m),
        rng.range(m, extent - m),
        rng.range(-std::f32::consts::PI, std::f32::consts::PI),
    ];
    let goal_radius = 0.5 * params.car_radius.max(1e-3);
    let goal = PositionGoal::disc([0.0, 0.0], goal_radius);
    Problem::new(car, world, start, goal, Default::default()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// An obstacle-free trailer labelling problem in the box `[0, extent]²`
/// (default parameters): the tractor's rear axle uniform 3 m from the walls
/// (clamped to the box's middle third for small boxes), its heading uniform,
/// the hitch angle uniform within half the jackknife limit, and an
/// unreachable goal (a small disc at the box corner, where the body cannot
/// fit), so the planner grows its tree for the whole budget.
pub fn trailer_label_problem(
    extent: f32,
    rng: &mut Rng,
) -> anyhow::Result<Problem<'static, Trailer>> {
    let params = TrailerParams::default();
    let t = Trailer::new(params).map_err(|e| anyhow::anyhow!("{e}"))?;
    let world =
        World::new([0.0, 0.0], [extent, extent], &[]).map_err(|(_, e)| anyhow::anyhow!("{e}"))?;
    let m = 3.0f32.min(extent / 3.0);
    let th = rng.range(-std::f32::consts::PI, std::f32::consts::PI);
    let h = 0.5 * params.jackknife_limit;
    let start = [
        rng.range(m, extent - m),
        rng.range(m, extent - m),
        th,
        l4kde_core::math::wrap_angle(th + rng.range(-h, h)),
    ];
    let goal = PositionGoal::disc([0.0, 0.0], 0.05);
    Problem::new(t, world, start, goal, Default::default()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The pendulum parameters the pendulum labels (and the embedded pendulum
/// network) are for: those of `std-shell/scenes/pendulum_obstacles.toml`,
/// the paper's decoupled model with `torque1_max = 10` N·m,
/// `torque2_max = 5` N·m, `velocity_max = 8` rad/s, and
/// [`PendulumParams::default`] for everything else (unit links and masses,
/// `g = 9.81`, no damping, the pivot at the origin).
pub fn pendulum_label_params() -> PendulumParams {
    PendulumParams {
        model: PendulumModel::Paper,
        torque1_max: 10.0,
        torque2_max: 5.0,
        velocity_max: 8.0,
        ..PendulumParams::default()
    }
}

/// Half side of the obstacle-free square world of [`pendulum_label_problem`]
/// (that of the pendulum scene, in m; it only frames the arm, whose reach is 2 m).
pub const PENDULUM_LABEL_HALF_EXTENT: f32 = 2.5;

/// An obstacle-free pendulum labelling problem with
/// [`pendulum_label_params`]: the start uniform over the state space (both
/// angles in `[-π, π)`, both rates in `[-velocity_max, velocity_max)`), the
/// system's default propagation, and a tip altitude a hair below the full
/// reach (only the arm pointing straight up within about 10⁻³ rad meets it),
/// so the planner grows its tree for practically the whole budget.
pub fn pendulum_label_problem(rng: &mut Rng) -> anyhow::Result<Problem<'static, DoublePendulum>> {
    pendulum_problem_with(pendulum_label_params(), rng)
}

/// Pairs closer than this (in m) are left out of [`dubins_label_quality`].
///
/// A tree edge driven slowly moves the car a millimetre along an arc whose
/// lateral offset (`Ω s² / 2`, below 1e-6 m) is smaller than the `f32`
/// rounding of the stored positions; the rounded end pose is then, exactly,
/// reachable only by a whole loop, and the exact cost of the *stored* pair
/// is that loop while the tree reached it in a fraction of a second. Such
/// pairs say nothing about the planner's labels.
pub const QUALITY_MIN_DISTANCE: f32 = 0.05;

/// Relative increase of Ω in [`relaxed_dubins_cost`].
pub const QUALITY_TURN_RELAXATION: f32 = 1e-3;

/// The exact Dubins cost of `a → b` for a car whose turn-rate limit is Ω
/// raised by [`QUALITY_TURN_RELAXATION`] (the smaller of the two costs):
/// what label qualities are measured against.
///
/// A full-lock arc, which the search's extreme controls drive all the
/// time, ends in a pose that the exact car reaches at exactly its largest
/// curvature; once the end pose is rounded to `f32` it may need a
/// curvature a hair above Ω, and the exact cost of the stored pair jumps
/// to a whole loop (`2π/Ω` more) although a real trajectory of that
/// duration reached it (a rounding of 10⁻⁶ m across a 5 cm arc asks for
/// a curvature about 3·10⁻⁴ Ω higher). A car with Ω larger by 10⁻³ can
/// follow every path
/// of the exact car, so its cost is never larger: ratios against it are at
/// least the ratios against the exact cost wherever that is continuous,
/// and only the rounding artefacts go.
pub fn relaxed_dubins_cost(p: &DubinsParams, a: &[f32; 3], b: &[f32; 3]) -> Option<f32> {
    let relaxed = DubinsParams {
        turn_rate: p.turn_rate * (1.0 + QUALITY_TURN_RELAXATION),
        ..*p
    };
    match (dubins_cost(p, a, b), dubins_cost(&relaxed, a, b)) {
        (Some(e), Some(r)) => Some(e.min(r)),
        (e, r) => e.or(r),
    }
}

/// How near optimal a set of Dubins labels is: the ratio label / exact cost
/// ([`relaxed_dubins_cost`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LabelQuality {
    /// Pairs compared (pairs closer than [`QUALITY_MIN_DISTANCE`] are skipped).
    pub pairs: usize,
    /// Pairs skipped for being closer than [`QUALITY_MIN_DISTANCE`].
    pub skipped: usize,
    /// Mean of label / exact.
    pub mean_ratio: f64,
    /// Median ratio.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Smallest ratio (1 up to rounding: labels are upper bounds).
    pub min: f64,
    /// Fraction of labels within 10 % of the exact cost.
    pub within_10pct: f64,
}

/// Compares a Dubins table's labels with the exact Dubins costs.
pub fn dubins_label_quality(table: &Table) -> anyhow::Result<LabelQuality> {
    if !table.is_for::<DubinsCar>() {
        anyhow::bail!("not a Dubins dataset: header `{}`", table.header());
    }
    let mut ratios = Vec::with_capacity(table.rows());
    let mut skipped = 0;
    for i in 0..table.rows() {
        let r = table.row(i);
        let (car, a, b) = DubinsCar::from_row(&r[..7])?;
        if (b[0] - a[0]).hypot(b[1] - a[1]) < QUALITY_MIN_DISTANCE {
            skipped += 1;
            continue;
        }
        if let Some(exact) = relaxed_dubins_cost(car.params(), &a, &b) {
            ratios.push(f64::from(r[7]) / f64::from(exact));
        }
    }
    if ratios.is_empty() {
        anyhow::bail!("no pair to compare");
    }
    ratios.sort_by(f64::total_cmp);
    let q = |p: f64| ratios[((ratios.len() - 1) as f64 * p).round() as usize];
    Ok(LabelQuality {
        pairs: ratios.len(),
        skipped,
        mean_ratio: ratios.iter().sum::<f64>() / ratios.len() as f64,
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        min: ratios[0],
        within_10pct: ratios.iter().filter(|&&r| r <= 1.1).count() as f64 / ratios.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The car's search labels, on a few roots and costs up to 5 s: every
    /// label is the duration of a real trajectory, so never below the
    /// exact cost (against Ω relaxed by 10⁻³ for the `f32` rounding of
    /// full-lock arcs, see [`relaxed_dubins_cost`]; pairs closer than
    /// [`QUALITY_MIN_DISTANCE`] left out as there), and near it: measured
    /// mean 1.03, p90 1.06 on 15 000 labels of the full cost range.
    #[test]
    fn car_search_labels_are_real_and_near_optimal() {
        let rates = super::super::default_turn_rates();
        let opts = SearchLabelOptions {
            roots: 3,
            per_root: 400,
            max_cost: 5.0,
            seed: 5,
            ..SearchLabelOptions::default()
        };
        let pb = ProgressBar::hidden();
        let make = |_: usize, rng: &mut Rng| dubins_search_problem(&rates, 10.0, rng);
        let table = search_labels(&opts, make, &pb).unwrap();
        assert_eq!(table.rows(), 1200);
        for i in 0..table.rows() {
            let r = table.row(i);
            let (car, a, b) = DubinsCar::from_row(&r[..7]).unwrap();
            assert!(r[7] > 0.0 && r[7] <= 5.0 + 1e-3);
            if (b[0] - a[0]).hypot(b[1] - a[1]) < QUALITY_MIN_DISTANCE {
                continue;
            }
            let exact = relaxed_dubins_cost(car.params(), &a, &b).unwrap();
            assert!(
                r[7] >= exact * (1.0 - 1e-5),
                "label {} below the exact cost {exact}: {a:?} → {b:?}, Ω {}",
                r[7],
                car.params().turn_rate
            );
        }
        let q = dubins_label_quality(&table).unwrap();
        assert!(q.min >= 1.0 - 1e-5, "{q:?}");
        assert!(q.mean_ratio <= 1.1 && q.p90 <= 1.2, "{q:?}");
        // Deterministic for a seed.
        let one = SearchLabelOptions {
            roots: 1,
            per_root: 50,
            max_cost: 1.0,
            ..opts
        };
        let t1 = search_labels(&one, make, &pb).unwrap();
        assert_eq!(t1.data, search_labels(&one, make, &pb).unwrap().data);
    }

    /// Pose labels on a hand-made search: the cheapest member of the
    /// target's pose cell that descends from the start, whichever member
    /// is the target; state labels are the target's own cost.
    #[test]
    fn pose_labels_take_the_cheapest_arrival_at_the_pose_through_the_start() {
        // Representatives 2 and 3 share a pose cell (0.2 m, 0.15 rad)
        // with different trailer headings; 2 is reached straight from the
        // root and is the cheaper arrival, 3 through 1.
        let r = |state: [f32; 4], cost: f32, parent: Option<u32>| Reached {
            state,
            cost,
            parent,
        };
        let reached = [
            r([0.0, 0.0, 0.0, 0.0], 0.0, None),
            r([1.0, 0.0, 0.0, 0.0], 1.0, Some(0)),
            r([2.03, 0.06, 0.03, -0.3], 1.8, Some(0)),
            r([2.02, 0.05, 0.02, 0.3], 2.0, Some(1)),
            r([4.0, 0.0, 0.0, 0.0], 4.0, Some(2)),
        ];
        let trailer = Trailer::new(TrailerParams::default()).unwrap();
        let cells = PoseCells::of(&trailer, &reached, &[0.2, 0.2, 0.15]);
        assert_eq!(cells.cell_of[2], cells.cell_of[3]);
        assert_eq!(cells.members.len(), 4);
        assert!(descends_from(&reached, 4, 2) && descends_from(&reached, 3, 0));
        assert!(!descends_from(&reached, 2, 1) && !descends_from(&reached, 3, 2));
        for (ancestors, seed) in [(0.0, 1), (1.0, 2), (0.5, 3)] {
            let opts = SearchLabelOptions {
                ancestor_share: ancestors,
                uniform_share: 1.0,
                pose: true,
                ..SearchLabelOptions::default()
            };
            let mut pairs = Vec::new();
            let mut rng = Rng::seed(seed);
            for _ in 0..20 {
                draw_labels(
                    &opts,
                    &reached,
                    (0.5, 5.0),
                    4,
                    &mut rng,
                    &mut pairs,
                    Some(&cells),
                );
            }
            assert_eq!(pairs.len(), 80);
            let mut seen = [false; 3];
            for (a, b, label) in &pairs {
                let in_cell = b[0] > 2.0 && b[0] < 2.1;
                let cost = |x: &[f32; 4]| reached.iter().find(|r| r.state == *x).unwrap().cost;
                let want = match (a[0], in_cell) {
                    // From the root: 2's cost, whichever member is the target.
                    (0.0, true) => 1.8,
                    // From 1: only 3 is reached through it.
                    (1.0, true) => 1.0,
                    (_, false) => cost(b) - cost(a),
                    _ => unreachable!("{a:?} → {b:?}"),
                };
                assert_eq!(*label, want, "{a:?} → {b:?}");
                seen[0] |= in_cell && b[3] > 0.0;
                seen[1] |= in_cell && b[3] < 0.0;
                seen[2] |= a[0] == 1.0 && in_cell;
            }
            // Both members serve as targets; ancestors start some labels.
            assert!(seen[0] && seen[1], "{seen:?}");
            assert_eq!(seen[2], ancestors > 0.0, "{seen:?}");
        }
        // Without pose cells the labels are the targets' own costs.
        let mut pairs = Vec::new();
        let opts = SearchLabelOptions {
            ancestor_share: 0.0,
            uniform_share: 1.0,
            ..SearchLabelOptions::default()
        };
        draw_labels(
            &opts,
            &reached,
            (0.5, 5.0),
            4,
            &mut Rng::seed(1),
            &mut pairs,
            None,
        );
        for (_, b, label) in &pairs {
            let own = reached.iter().find(|x| x.state == *b).unwrap().cost;
            assert_eq!(*label, own);
        }
    }

    /// The trailer's time lower bound (the tractor's Dubins time) never
    /// exceeds a search label, the duration of a real trajectory, and is
    /// tight on them, at every turn rate the roots draw.
    #[test]
    fn trailer_bound_never_exceeds_a_search_label() {
        let opts = SearchLabelOptions {
            roots: 2,
            per_root: 400,
            max_cost: 3.0,
            seed: 9,
            ..SearchLabelOptions::default()
        };
        let opts = SearchLabelOptions { roots: 4, ..opts };
        let rates = [0.5, 2.0];
        let make = |_: usize, rng: &mut Rng| trailer_search_problem(&rates, 10.0, rng);
        let table = search_labels(&opts, make, &ProgressBar::hidden()).unwrap();
        assert!(table.rows() > 1000, "{}", table.rows());
        // The roots draw their turn rate from the list: both occur.
        for w in rates {
            assert!(
                (0..table.rows()).any(|i| table.row(i)[8] == w),
                "no row at Ω = {w}"
            );
        }
        let mut ratio = 0.0f64;
        for i in 0..table.rows() {
            let r = table.row(i);
            let (t, a, b) = Trailer::from_row(&r[..10]).unwrap();
            let lb = t.time_lower_bound(&a, &b);
            assert!(
                lb <= r[10] + 1e-4,
                "bound {lb} > label {}: {a:?} → {b:?}",
                r[10]
            );
            ratio += f64::from(lb / r[10]);
        }
        let mean = ratio / table.rows() as f64;
        assert!(mean > 0.8, "mean bound / label {mean}");
    }

    #[test]
    fn apportion_splits_by_weight() {
        assert_eq!(apportion(10, &[1.0, 1.0]), vec![5, 5]);
        assert_eq!(apportion(10, &[3.0, 1.0, 0.0]).iter().sum::<usize>(), 10);
        assert_eq!(apportion(5, &[]), Vec::<usize>::new());
    }
}
