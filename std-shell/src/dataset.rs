//! Training data for the learned transition cost: labelled transition pairs
//! `(x_start, x_goal, params) → cost`, their sampling, and their file format.
//!
//! # The file format
//!
//! A dataset is a CSV file with one header line, comma separated, `.`
//! decimal point, no quoting, one pair per line. `numpy.loadtxt(f,
//! delimiter=",", skiprows=1)`, `numpy.genfromtxt(f, delimiter=",",
//! names=True)` and `pandas.read_csv(f)` read it directly. The columns are
//! the start state, the goal state, the system parameters the network is
//! conditioned on, and the label `cost`, always last. For the Dubins car
//! ([`Labeled`] for [`DubinsCar`]):
//!
//! | column     | unit  | meaning                                                     |
//! |------------|-------|-------------------------------------------------------------|
//! | `x0`       | m     | start position x (a tree node)                              |
//! | `y0`       | m     | start position y                                            |
//! | `theta0`   | rad   | start heading, in `[-π, π)`                                 |
//! | `x1`       | m     | goal position x (the planner's sample)                      |
//! | `y1`       | m     | goal position y                                             |
//! | `theta1`   | rad   | goal heading, in `[-π, π)`                                  |
//! | `turn_rate`| 1/m   | Ω, the car's maximum curvature (minimum turning radius 1/Ω) |
//! | `cost`     | s     | obstacle-free minimum time from start to goal               |
//!
//! Numbers are written in Rust's shortest round-trip form, so reading a file
//! gives back the exact `f32` values that were written. The car's other
//! parameters are [`DubinsParams::default`]'s (`speed_max = 1`, so the cost in
//! seconds equals the Dubins path length in metres).
//!
//! Loading ([`load`], [`load_many`]) refuses, with the file name and the
//! 1-based line number, a line with the wrong number of columns, a field that
//! is not a number, a NaN or an infinity, and an empty line; several files
//! must have the same header.
//!
//! # Labels
//!
//! * **Exact** (the car): the obstacle-free minimum time of a forward-only
//!   car with curvature bound Ω at speed `v_max` is the shortest Dubins path
//!   of radius `1/Ω` divided by `v_max` ([`dubins_cost`], computed in `f64`
//!   by the `dubins_paths` crate, guarded so that it never panics and never
//!   returns NaN).
//! * **From planner trees** (systems without a closed form, see
//!   [`planner_labels()`]): the cost-to-come of the nodes of long obstacle-free
//!   planning runs, an upper bound on the optimum. `l4kde dataset --system
//!   trailer` writes such a set for the tractor–trailer ([`generate_trailer`];
//!   columns: the raw feature names of both states, `turn_rate`,
//!   `trailer_wheelbase`, `cost`).
//!   `l4kde dataset --system double-pendulum` (or `pendulum`) does the same
//!   for the pendulum with the parameters of the pendulum scene
//!   ([`generate_pendulum`]; columns: `θ1, ω1, θ2, ω2` of both states,
//!   `torque1_max`, `torque2_max`, `cost`).
//! * **Online** ([`append_tree`]): the pairs a real planning run's tree
//!   yields, appended to a dataset file in the same format.
//!
//! # Which pairs: matching the planner's queries
//!
//! The network is asked "how expensive is it to go from this tree node to
//! this random sample?" for the candidates a selector scores. With a
//! lower-bound pruned search those candidates are the nodes *near* the
//! sample, and the ones whose ranking decides the choice are the nearest few;
//! early in a run (a small tree) and in the Euclidean fallback the candidates
//! can be anywhere. Uniformly sampled pairs in a 10 m box have a median
//! distance of about 5 m and almost never fall within one turning radius,
//! exactly where the Dubins cost is least like the Euclidean distance (a goal
//! 0.5 m beside the car costs a whole loop). So [`PairSampling`] draws:
//!
//! * the start uniformly in the box `[0, extent]²` with a uniform heading,
//!   and Ω uniformly from the list of turn rates;
//! * with probability `1 − uniform_share` (default 0.8) a **local** goal: the
//!   offset radius log-uniform over `[r_min, r_max]` (default 0.02 m to the
//!   box diagonal, 14.1 m), a uniform direction, redrawn until the goal lies
//!   in the box. Log-uniform puts the same mass on every scale (each factor
//!   of e in distance gets about 15 % of the local pairs);
//! * with probability `uniform_share` (default 0.2) a **global** goal drawn
//!   uniformly in the box, which covers the long-range queries;
//! * the goal heading uniform in `[-π, π)` in both cases (samples carry
//!   random headings);
//! * optionally (`reachable_share`, `--reachable-share`, default 0), before
//!   the two cases above, a **reachable** goal: the end of a random forward
//!   path of two arcs from the start, cheap at every distance (uniform
//!   headings almost never give such pairs). Tried for the car's network
//!   and not shipped: the README's Status has the numbers.
//!
//! Measured on the default 1 M-pair set: median start–goal distance 0.50 m,
//! 25 % of pairs closer than 0.1 m, 60 % closer than 1 m, 82 % closer than
//! 4 m, 64 % within two turning radii. For comparison, the nearest of `N`
//! tree nodes in a 10 m box is about `5/√N` m from a sample (0.16 m at
//! `N = 1000`), and a pruned search scores the nodes out to the best
//! candidate's predicted cost.
//!
//! Generation is split into chunks of [`CHUNK`] pairs, each with its own
//! generator seeded from `(seed, chunk index)`, and the chunks are produced in
//! parallel with rayon and concatenated in order: the file is the same for a
//! seed whatever the number of threads.
//!
//! The same chunks make the stream shardable ([`generate_shard`], `l4kde
//! dataset --shard K/N`): shard `K` of `N` writes the rows
//! `⌊(K−1)·samples/N⌋..⌊K·samples/N⌋` of that file, generating only the
//! chunks they fall in, so the `N` files concatenated in order (`l4kde
//! train --data` takes them all) hold exactly the unsharded file's rows.

pub mod planner_labels;
pub mod search;

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use l4kde_core::nn::features::Featurize;
use l4kde_core::rng::Rng;
use l4kde_core::select::TreeOf;
use l4kde_core::system::dubins::{DubinsCar, DubinsParams};
use l4kde_core::system::pendulum::{DoublePendulum, PendulumParams};
use l4kde_core::system::trailer::{Trailer, TrailerParams};
use l4kde_core::system::System;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

pub use planner_labels::{planner_labels, LabelQuality, PlannerLabelOptions, SearchLabelOptions};

/// Pairs generated per chunk (one seeded generator per chunk).
pub const CHUNK: usize = 4096;

/// Most pairs `l4kde dataset --samples` may ask for (a Dubins set of this
/// size is 1.6 GB in memory and about 4 GB of CSV).
pub const MAX_SAMPLES: usize = 50_000_000;

/// The name of the label column, always the last.
pub const COST_COLUMN: &str = "cost";

/// A system whose transitions can be stored as dataset rows.
///
/// A row is `start ⊕ goal ⊕ params`, then the cost; [`Labeled::columns`]
/// names everything but the cost. [`Labeled::from_row`] rebuilds the system
/// (its parameters) and both states, so that the trainer can compute the
/// network's inputs with [`Featurize::features`], the very function the
/// planner uses at run time.
pub trait Labeled: Featurize + Sized {
    /// Column names of a row without the final `cost`.
    fn columns() -> &'static [&'static str];

    /// Writes `from ⊕ to ⊕ params` into `out[..columns().len()]`.
    fn write_row(&self, from: &Self::State, to: &Self::State, out: &mut [f32]);

    /// Rebuilds the system and the two states from a row (without the cost).
    fn from_row(row: &[f32]) -> anyhow::Result<(Self, Self::State, Self::State)>;
}

impl Labeled for DubinsCar {
    fn columns() -> &'static [&'static str] {
        &["x0", "y0", "theta0", "x1", "y1", "theta1", "turn_rate"]
    }

    fn write_row(&self, a: &[f32; 3], b: &[f32; 3], out: &mut [f32]) {
        if let Some(o) = out.get_mut(..7) {
            o.copy_from_slice(&[a[0], a[1], a[2], b[0], b[1], b[2], self.params().turn_rate]);
        }
    }

    fn from_row(row: &[f32]) -> anyhow::Result<(Self, [f32; 3], [f32; 3])> {
        let &[x0, y0, t0, x1, y1, t1, turn_rate] = row else {
            bail!("a Dubins row has 7 inputs, got {}", row.len());
        };
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..DubinsParams::default()
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok((car, [x0, y0, t0], [x1, y1, t1]))
    }
}

impl Labeled for Trailer {
    fn columns() -> &'static [&'static str] {
        Trailer::feature_names(l4kde_core::nn::features::FeatureKind::Raw)
    }

    fn write_row(&self, a: &[f32; 4], b: &[f32; 4], out: &mut [f32]) {
        let p = self.params();
        if let Some(o) = out.get_mut(..10) {
            o[..4].copy_from_slice(a);
            o[4..8].copy_from_slice(b);
            o[8] = p.turn_rate;
            o[9] = p.trailer_wheelbase;
        }
    }

    fn from_row(row: &[f32]) -> anyhow::Result<(Self, [f32; 4], [f32; 4])> {
        let &[x0, y0, a0, b0, x1, y1, a1, b1, turn_rate, trailer_wheelbase] = row else {
            bail!("a trailer row has 10 inputs, got {}", row.len());
        };
        let t = Trailer::new(TrailerParams {
            turn_rate,
            trailer_wheelbase,
            ..TrailerParams::default()
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok((t, [x0, y0, a0, b0], [x1, y1, a1, b1]))
    }
}

/// The pendulum's row is its raw features, `θ1, ω1, θ2, ω2` of both states
/// and the two torque bounds. The other parameters are not stored:
/// [`Labeled::from_row`] rebuilds the arm with
/// [`planner_labels::pendulum_label_params`] (the pendulum scene's paper
/// model, `velocity_max = 8`) and the row's torque bounds, so rows recorded
/// from a run with other parameters (e.g. the coupled model) read back as
/// that parameter set.
impl Labeled for DoublePendulum {
    fn columns() -> &'static [&'static str] {
        DoublePendulum::feature_names(l4kde_core::nn::features::FeatureKind::Raw)
    }

    fn write_row(&self, a: &[f32; 4], b: &[f32; 4], out: &mut [f32]) {
        let p = self.params();
        if let Some(o) = out.get_mut(..10) {
            o[..4].copy_from_slice(a);
            o[4..8].copy_from_slice(b);
            o[8] = p.torque1_max;
            o[9] = p.torque2_max;
        }
    }

    fn from_row(row: &[f32]) -> anyhow::Result<(Self, [f32; 4], [f32; 4])> {
        let &[t10, w10, t20, w20, t11, w11, t21, w21, torque1_max, torque2_max] = row else {
            bail!("a pendulum row has 10 inputs, got {}", row.len());
        };
        let arm = DoublePendulum::new(PendulumParams {
            torque1_max,
            torque2_max,
            ..planner_labels::pendulum_label_params()
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok((arm, [t10, w10, t20, w20], [t11, w11, t21, w21]))
    }
}

/// The exact obstacle-free minimum time from `a` to `b` of a forward-only
/// car: the shortest Dubins path of radius `1 / turn_rate`, divided by
/// `speed_max`. `None` (never a panic, never NaN) for non-finite input,
/// non-positive parameters, or a numerical failure of the solver.
///
/// ```
/// use l4kde::dataset::dubins_cost;
/// use l4kde_core::system::dubins::DubinsParams;
/// let p = DubinsParams { turn_rate: 1.0, ..DubinsParams::default() };
/// // Straight ahead: the distance.
/// assert!((dubins_cost(&p, &[0.0, 0.0, 0.0], &[3.0, 0.0, 0.0]).unwrap() - 3.0).abs() < 1e-5);
/// assert!(dubins_cost(&p, &[f32::NAN, 0.0, 0.0], &[3.0, 0.0, 0.0]).is_none());
/// ```
pub fn dubins_cost(params: &DubinsParams, a: &[f32; 3], b: &[f32; 3]) -> Option<f32> {
    use dubins_paths::f64::{DubinsPath, PosRot};
    let finite = a.iter().chain(b).all(|v| v.is_finite());
    let ok = finite
        && params.turn_rate.is_finite()
        && params.turn_rate > 0.0
        && params.speed_max.is_finite()
        && params.speed_max > 0.0;
    if !ok {
        return None;
    }
    let rho = 1.0 / f64::from(params.turn_rate);
    let q0 = PosRot::from_floats(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
    let q1 = PosRot::from_floats(f64::from(b[0]), f64::from(b[1]), f64::from(b[2]));
    // The solver returns errors rather than panicking; the guard keeps a
    // future regression from taking a whole generation run down.
    let len =
        std::panic::catch_unwind(|| DubinsPath::shortest_from(q0, q1, rho).map(|p| p.length()))
            .ok()?
            .ok()?;
    let t = (len / f64::from(params.speed_max)) as f32;
    (t.is_finite() && t >= 0.0).then_some(t)
}

/// The paper's default turn rates: 15 equally spaced values in `[0.5, π]`.
pub fn default_turn_rates() -> Vec<f32> {
    let (lo, hi) = (0.5f64, std::f64::consts::PI);
    (0..15)
        .map(|i| (lo + (hi - lo) * f64::from(i) / 14.0) as f32)
        .collect()
}

/// How pairs are drawn (see the module docs for why).
#[derive(Clone, Debug, PartialEq)]
pub struct PairSampling {
    /// Side of the square box `[0, extent]²` positions are drawn in, in m.
    pub extent: f32,
    /// Fraction of pairs whose goal is uniform in the box (the rest are local).
    pub uniform_share: f32,
    /// Smallest local offset radius, in m.
    pub r_min: f32,
    /// Largest local offset radius, in m.
    pub r_max: f32,
    /// Fraction of pairs whose goal is **reachable**: the end of a forward
    /// path of two arcs from the start (each of a curvature uniform in
    /// `[−0.9 Ω, 0.9 Ω]`, total length log-uniform in `[r_min, r_max]`), so that
    /// the cost is at most the path's length however close the goal is.
    /// Uniform goal headings almost never give such pairs, yet they are
    /// the cheap transitions a planner's queries turn on. Default 0.
    pub reachable_share: f32,
}

impl Default for PairSampling {
    /// A 10 m box, 20 % global pairs, local radii log-uniform in `[0.02, 10√2]`.
    fn default() -> Self {
        PairSampling {
            extent: 10.0,
            uniform_share: 0.2,
            r_min: 0.02,
            r_max: 10.0 * std::f32::consts::SQRT_2,
            reachable_share: 0.0,
        }
    }
}

impl PairSampling {
    /// Checks the numbers.
    pub fn validate(&self) -> anyhow::Result<()> {
        let ok = self.extent.is_finite()
            && self.extent > 0.0
            && (0.0..=1.0).contains(&self.uniform_share)
            && (0.0..=1.0).contains(&self.reachable_share)
            && self.r_min.is_finite()
            && self.r_min > 0.0
            && self.r_max.is_finite()
            && self.r_max >= self.r_min;
        if !ok {
            bail!("pair sampling needs extent > 0, uniform_share and reachable_share in [0, 1], 0 < r_min <= r_max: {self:?}");
        }
        Ok(())
    }

    /// Draws one Dubins pair `(start, goal)` for a car of turn rate
    /// `turn_rate` (only reachable goals depend on it). With
    /// `reachable_share` 0 no draw is spent on it, so such sets are the
    /// ones made before it existed.
    pub fn sample_dubins(&self, rng: &mut Rng, turn_rate: f32) -> ([f32; 3], [f32; 3]) {
        use std::f32::consts::PI;
        let e = self.extent;
        let a = [rng.range(0.0, e), rng.range(0.0, e), rng.range(-PI, PI)];
        if self.reachable_share > 0.0 && rng.chance(self.reachable_share) {
            if let Some((b, _)) = self.reachable_goal(rng, &a, turn_rate) {
                return (a, b);
            }
        }
        let uniform = |rng: &mut Rng| [rng.range(0.0, e), rng.range(0.0, e)];
        let p = if rng.chance(self.uniform_share) {
            uniform(rng)
        } else {
            let ratio = self.r_max / self.r_min;
            let mut found = None;
            for _ in 0..64 {
                let r = self.r_min * ratio.powf(rng.unit());
                let phi = rng.range(-PI, PI);
                let q = [a[0] + r * phi.cos(), a[1] + r * phi.sin()];
                if (0.0..=e).contains(&q[0]) && (0.0..=e).contains(&q[1]) {
                    found = Some(q);
                    break;
                }
            }
            found.unwrap_or_else(|| uniform(rng))
        };
        (a, [p[0], p[1], rng.range(-PI, PI)])
    }

    /// The end of a random two-arc forward path from `a` that stays in the
    /// box (up to 64 tries; `None` if none did), heading wrapped.
    /// Also returns the length driven.
    fn reachable_goal(
        &self,
        rng: &mut Rng,
        a: &[f32; 3],
        turn_rate: f32,
    ) -> Option<([f32; 3], f32)> {
        let e = self.extent;
        let ratio = self.r_max / self.r_min;
        for _ in 0..64 {
            let length = self.r_min * ratio.powf(rng.unit());
            let first = length * rng.unit();
            let mut x = *a;
            for l in [first, length - first] {
                // 0.9 Ω at most: a goal on the edge of what a short path
                // reaches would cost a loop after rounding.
                let k = 0.9 * turn_rate;
                x = drive_arc(&x, rng.range(-k, k), l);
            }
            if (0.0..=e).contains(&x[0]) && (0.0..=e).contains(&x[1]) {
                return Some(([x[0], x[1], l4kde_core::math::wrap_angle(x[2])], length));
            }
        }
        None
    }
}

/// The pose after driving `length` forward from `x` at curvature `k`: the
/// chord `length·sinc(h)` at heading `θ + h`, `h = k·length/2` (stable for
/// short and straight arcs), in f64.
fn drive_arc(x: &[f32; 3], k: f32, length: f32) -> [f32; 3] {
    let (k, l, th) = (f64::from(k), f64::from(length), f64::from(x[2]));
    let h = 0.5 * k * l;
    let sinc = if h.abs() < 1e-8 { 1.0 } else { h.sin() / h };
    let chord = l * sinc;
    [
        (f64::from(x[0]) + chord * (th + h).cos()) as f32,
        (f64::from(x[1]) + chord * (th + h).sin()) as f32,
        (th + 2.0 * h) as f32,
    ]
}

/// Where the labels of `l4kde dataset` come from (`--labels`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelSource {
    /// The closed-form minimum time ([`dubins_cost`]; the car only).
    Exact,
    /// The lattice search for systems without a closed form
    /// ([`planner_labels::search_labels`]), on any system.
    Planner,
    /// The lattice search's pose labels (`--labels pose`,
    /// [`SearchLabelOptions::pose`]): the cheapest arrival at the target's
    /// pose whatever the rest of its state (the trailer's heading), for
    /// the vehicles.
    Pose,
    /// The cost-to-come of obstacle-free RRT trees ([`planner_labels()`]),
    /// the procedure the shipped trailer and pendulum networks were
    /// trained on.
    Tree,
}

impl LabelSource {
    /// The source a system gets when none is asked for: exact for the
    /// car, trees for the others (what their shipped networks were
    /// trained on).
    pub fn default_for(system: &str) -> Self {
        if system == DubinsCar::NAME {
            LabelSource::Exact
        } else {
            LabelSource::Tree
        }
    }
}

impl std::str::FromStr for LabelSource {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> anyhow::Result<Self> {
        match s {
            "exact" => Ok(LabelSource::Exact),
            "planner" | "search" => Ok(LabelSource::Planner),
            "pose" => Ok(LabelSource::Pose),
            "tree" => Ok(LabelSource::Tree),
            _ => bail!("unknown label source `{s}`: exact, planner, pose or tree"),
        }
    }
}

/// Options of `l4kde dataset`.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetOptions {
    /// The system: `"dubins"`, `"trailer"`, `"double-pendulum"` or `"pendulum"`.
    pub system: String,
    /// Number of pairs.
    pub samples: usize,
    /// Output CSV file.
    pub out: PathBuf,
    /// Turn rates Ω to condition on (each pair draws one uniformly).
    pub turn_rates: Vec<f32>,
    /// The pendulum's shoulder torque bounds to condition on, N·m (each
    /// labelling root draws one uniformly).
    pub torque1_limits: Vec<f32>,
    /// The pendulum's elbow torque bounds to condition on, N·m (drawn
    /// independently of the shoulder's).
    pub torque2_limits: Vec<f32>,
    /// Seed; the same seed gives the same file.
    pub seed: u64,
    /// The pair distribution (exact labels; the other sources use its
    /// `extent` only).
    pub sampling: PairSampling,
    /// Where the labels come from (`None`: [`LabelSource::default_for`]
    /// the system).
    pub labels: Option<LabelSource>,
}

impl Default for DatasetOptions {
    fn default() -> Self {
        DatasetOptions {
            system: "dubins".into(),
            samples: 200_000,
            out: PathBuf::from("dubins.csv"),
            turn_rates: default_turn_rates(),
            torque1_limits: vec![planner_labels::pendulum_label_params().torque1_max],
            torque2_limits: vec![planner_labels::pendulum_label_params().torque2_max],
            seed: 1,
            sampling: PairSampling::default(),
            labels: None,
        }
    }
}

/// What [`generate`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    /// Pairs written.
    pub samples: usize,
    /// The file written.
    pub out: PathBuf,
    /// Pairs the exact solver could not label (they were redrawn).
    pub redrawn: usize,
    /// Smallest and largest cost.
    pub cost_range: (f32, f32),
    /// Mean cost.
    pub cost_mean: f32,
    /// Wall time in s.
    pub seconds: f64,
}

/// An in-memory dataset: named columns, row-major `f32` data.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Table {
    /// Column names, the last one `cost`.
    pub columns: Vec<String>,
    /// `rows × columns.len()` values, row-major.
    pub data: Vec<f32>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(columns: &[&str]) -> Self {
        Table {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            data: Vec::new(),
        }
    }

    /// The header of a system's dataset: its [`Labeled::columns`] and `cost`.
    pub fn for_system<S: Labeled>() -> Self {
        let mut cols: Vec<&str> = S::columns().to_vec();
        cols.push(COST_COLUMN);
        Table::new(&cols)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.width()).unwrap_or(0)
    }

    /// Row `i` (panics when out of range, like slice indexing).
    pub fn row(&self, i: usize) -> &[f32] {
        let w = self.width();
        &self.data[i * w..(i + 1) * w]
    }

    /// The `cost` column.
    pub fn costs(&self) -> Vec<f32> {
        let w = self.width();
        self.data.chunks_exact(w).map(|r| r[w - 1]).collect()
    }

    /// `true` when the columns are exactly the system's.
    pub fn is_for<S: Labeled>(&self) -> bool {
        self.columns == Table::for_system::<S>().columns
    }

    /// The header line (without newline).
    pub fn header(&self) -> String {
        self.columns.join(",")
    }

    /// Appends a row of [`Table::width`] values.
    pub fn push(&mut self, row: &[f32]) {
        debug_assert_eq!(row.len(), self.width());
        self.data.extend_from_slice(row);
    }

    /// Writes the rows (no header) as CSV text.
    pub fn write_rows(&self, out: &mut impl Write) -> std::io::Result<()> {
        let mut line = String::new();
        for r in self.data.chunks_exact(self.width().max(1)) {
            line.clear();
            for (i, v) in r.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                let _ = write!(line, "{v}");
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    /// Writes header and rows to `path`, replacing the file whole (a
    /// killed run leaves the previous file, see [`crate::atomic`]).
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut w = crate::atomic::AtomicFile::create(path)
            .with_context(|| format!("creating {}", path.display()))?;
        writeln!(w, "{}", self.header())?;
        self.write_rows(&mut w)?;
        w.commit()
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(())
    }
}

/// Parses CSV text (header + rows). `name` is used in error messages.
pub fn parse(name: &str, text: &str) -> anyhow::Result<Table> {
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        bail!("{name}: empty file, expected a header line");
    };
    let columns: Vec<String> = header
        .trim_end_matches('\r')
        .split(',')
        .map(|c| c.trim().to_string())
        .collect();
    if columns.iter().any(String::is_empty) {
        bail!("{name}:1: empty column name in header `{header}`");
    }
    if columns.last().map(String::as_str) != Some(COST_COLUMN) {
        bail!("{name}:1: the last column must be `{COST_COLUMN}`, header is `{header}`");
    }
    let mut table = Table {
        columns,
        data: Vec::new(),
    };
    let w = table.width();
    for (i, line) in lines.enumerate() {
        let lineno = i + 2;
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            bail!("{name}:{lineno}: empty line");
        }
        let mut n = 0;
        for field in line.split(',') {
            n += 1;
            if n > w {
                break;
            }
            let f = field.trim();
            let v: f32 = f.parse().map_err(|_| {
                anyhow::anyhow!(
                    "{name}:{lineno}: column {n} (`{}`): `{f}` is not a number",
                    table.columns[n - 1]
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{name}:{lineno}: column {n} (`{}`): `{f}` is not a finite number",
                    table.columns[n - 1]
                );
            }
            table.data.push(v);
        }
        if n != w {
            let got = line.split(',').count();
            bail!("{name}:{lineno}: expected {w} columns, found {got}");
        }
    }
    Ok(table)
}

/// Loads one dataset file.
pub fn load(path: &Path) -> anyhow::Result<Table> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse(&path.display().to_string(), &text)
}

/// Loads and concatenates several files with the same header.
pub fn load_many(paths: &[PathBuf]) -> anyhow::Result<Table> {
    let mut all: Option<Table> = None;
    for p in paths {
        let t = load(p)?;
        match &mut all {
            None => all = Some(t),
            Some(a) => {
                if a.columns != t.columns {
                    bail!(
                        "{}: header `{}` differs from the first file's `{}`",
                        p.display(),
                        t.header(),
                        a.header()
                    );
                }
                a.data.extend_from_slice(&t.data);
            }
        }
    }
    all.ok_or_else(|| anyhow::anyhow!("no dataset file given"))
}

/// The generator of chunk `chunk` for `seed` (SplitMix64 mixing).
pub fn chunk_rng(seed: u64, chunk: u64) -> Rng {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    Rng::seed(mix(seed ^ mix(chunk)))
}

/// Generates the exact Dubins dataset in memory (in parallel on the current
/// rayon pool; the result does not depend on its size). Returns the table
/// and the number of pairs that had to be redrawn.
pub fn generate_dubins(
    opts: &DatasetOptions,
    progress: &ProgressBar,
) -> anyhow::Result<(Table, usize)> {
    generate_dubins_rows(opts, 0..opts.samples, progress)
}

/// The rows `rows` of the exact Dubins dataset [`generate_dubins`] makes
/// for `opts` (the end is cut to `opts.samples`): only the chunks those
/// rows fall in are generated. The count returned is of the pairs redrawn
/// before each returned row, so the counts of consecutive ranges add up.
pub fn generate_dubins_rows(
    opts: &DatasetOptions,
    rows: std::ops::Range<usize>,
    progress: &ProgressBar,
) -> anyhow::Result<(Table, usize)> {
    opts.sampling.validate()?;
    if opts.turn_rates.is_empty() {
        bail!("at least one turn rate is needed");
    }
    for &w in &opts.turn_rates {
        if !(w.is_finite() && w > 0.0) {
            bail!("turn rates must be positive numbers, got {w}");
        }
    }
    let rows = rows.start.min(opts.samples)..rows.end.min(opts.samples);
    let chunks = if rows.is_empty() {
        0..0
    } else {
        rows.start / CHUNK..rows.end.div_ceil(CHUNK)
    };
    let width = Table::for_system::<DubinsCar>().width();
    let parts: Vec<(Vec<f32>, usize)> = chunks
        .into_par_iter()
        .map(|c| {
            let mut rng = chunk_rng(opts.seed, c as u64);
            let n = CHUNK.min(opts.samples - c * CHUNK);
            // The rows of this chunk that are asked for.
            let keep =
                rows.start.max(c * CHUNK) - c * CHUNK..rows.end.min(c * CHUNK + n) - c * CHUNK;
            let mut data = Vec::with_capacity(keep.len() * width);
            let mut redrawn = 0;
            let mut row = [0.0f32; 8];
            let mut done = 0;
            while done < keep.end {
                let w = opts.turn_rates[rng.below(opts.turn_rates.len() as u32) as usize];
                let (a, b) = opts.sampling.sample_dubins(&mut rng, w);
                let params = DubinsParams {
                    turn_rate: w,
                    ..DubinsParams::default()
                };
                let Some(cost) = dubins_cost(&params, &a, &b) else {
                    if done >= keep.start {
                        redrawn += 1;
                    }
                    continue;
                };
                if done >= keep.start {
                    // Validated above, so `new` cannot fail; stay panic-free anyway.
                    let car = DubinsCar::new(params).unwrap_or_default();
                    car.write_row(&a, &b, &mut row);
                    row[7] = cost;
                    data.extend_from_slice(&row);
                }
                done += 1;
            }
            progress.inc(keep.len() as u64);
            (data, redrawn)
        })
        .collect();
    let mut table = Table::for_system::<DubinsCar>();
    let mut redrawn = 0;
    for (d, r) in parts {
        table.data.extend_from_slice(&d);
        redrawn += r;
    }
    Ok((table, redrawn))
}

/// A progress bar for `len` items, hidden when `show` is false.
pub fn progress_bar(len: u64, show: bool, what: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template("{msg:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta})")
    {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb
}

/// `l4kde dataset`: generates a dataset file and reports on it.
pub fn generate(opts: &DatasetOptions, progress: bool) -> anyhow::Result<DatasetSummary> {
    let t0 = std::time::Instant::now();
    if !(1..=MAX_SAMPLES).contains(&opts.samples) {
        bail!(
            "--samples must be in 1..={MAX_SAMPLES} (got {})",
            opts.samples
        );
    }
    let system = if opts.system == "double-pendulum" {
        DoublePendulum::NAME
    } else {
        opts.system.as_str()
    };
    if ![DubinsCar::NAME, Trailer::NAME, DoublePendulum::NAME].contains(&system) {
        bail!(
            "no labels for system `{}`: only `dubins`, `trailer` and `double-pendulum` are labelled",
            opts.system
        );
    }
    let source = opts.labels.unwrap_or(LabelSource::default_for(system));
    if system == DoublePendulum::NAME {
        check_torques(opts)?;
    }
    match (system, source) {
        (s, LabelSource::Pose) if s == DoublePendulum::NAME => {
            bail!("--labels pose needs a vehicle (dubins or trailer): the pendulum has no pose")
        }
        (_, LabelSource::Planner | LabelSource::Pose) => {
            return generate_search(opts, system, progress, t0)
        }
        (s, LabelSource::Exact) if s != DubinsCar::NAME => {
            bail!("--labels exact: the {s} has no closed-form minimum time (use planner or tree)")
        }
        (s, LabelSource::Tree) if s == Trailer::NAME => {
            return generate_trailer(opts, progress, t0)
        }
        (s, LabelSource::Tree) if s == DoublePendulum::NAME => {
            return generate_pendulum(opts, progress, t0)
        }
        (_, LabelSource::Tree) => return generate_dubins_tree(opts, progress, t0),
        _ => {}
    }
    let pb = progress_bar(opts.samples as u64, progress, "pairs");
    let (table, redrawn) = generate_dubins(opts, &pb)?;
    pb.finish_and_clear();
    save_and_summarise(&table, &opts.out, redrawn, t0)
}

/// `l4kde dataset --shard K/N`: writes shard `shard` of the sample stream
/// [`generate`] would write for `opts` (see the module docs), the rows
/// [`Shard::rows`](crate::bench::Shard::rows) of `opts.samples`. Only the
/// exact Dubins labels can be cut this way: a planner-tree set (trailer,
/// pendulum) is the first `samples` rows of trees whose sizes are known
/// only once they are grown, so it is refused with the reason.
pub fn generate_shard(
    opts: &DatasetOptions,
    shard: crate::bench::Shard,
    progress: bool,
) -> anyhow::Result<DatasetSummary> {
    let t0 = std::time::Instant::now();
    if !(1..=MAX_SAMPLES).contains(&opts.samples) {
        bail!(
            "--samples must be in 1..={MAX_SAMPLES} (got {})",
            opts.samples
        );
    }
    if opts.system != DubinsCar::NAME {
        bail!(
            "--shard {shard}: only the `dubins` set can be sharded; the `{}` set is the first --samples rows of planner trees whose sizes are known only once they are grown, so a shard cannot know where its rows start (give each job its own --seed instead: `l4kde train --data` takes all the files)",
            opts.system
        );
    }
    if shard.count() > opts.samples {
        bail!(
            "--shard {shard}: more shards than the {} samples; use at most {} shards",
            opts.samples,
            opts.samples
        );
    }
    let rows = shard.rows(opts.samples);
    let pb = progress_bar(rows.len() as u64, progress, "pairs");
    let (table, redrawn) = generate_dubins_rows(opts, rows, &pb)?;
    pb.finish_and_clear();
    save_and_summarise(&table, &opts.out, redrawn, t0)
}

/// Writes `table` to `out` and describes it.
fn save_and_summarise(
    table: &Table,
    out: &Path,
    redrawn: usize,
    t0: std::time::Instant,
) -> anyhow::Result<DatasetSummary> {
    table.save(out)?;
    let costs = table.costs();
    let lo = costs.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = costs.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mean =
        (costs.iter().map(|&c| f64::from(c)).sum::<f64>() / costs.len().max(1) as f64) as f32;
    Ok(DatasetSummary {
        samples: table.rows(),
        out: out.to_path_buf(),
        redrawn,
        cost_range: (lo, hi),
        cost_mean: mean,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// `l4kde dataset --labels planner`: lattice-search labels
/// ([`planner_labels::search_labels`] with [`SearchLabelOptions::default`]'s
/// labels per root, as many roots as `samples` needs; the first `samples`
/// rows are written). The car's roots draw Ω from the turn rates and
/// start in the `extent` box ([`planner_labels::dubins_search_problem`]),
/// and so do the trailer's ([`planner_labels::trailer_search_problem`],
/// its other parameters the defaults); the pendulum's
/// ([`planner_labels::pendulum_search_problem`]) have the parameters its
/// tree labels have.
pub fn generate_search(
    opts: &DatasetOptions,
    system: &str,
    progress: bool,
    t0: std::time::Instant,
) -> anyhow::Result<DatasetSummary> {
    opts.sampling.validate()?;
    let base = SearchLabelOptions::default();
    let per_root = base.per_root.min(opts.samples);
    let sopts = SearchLabelOptions {
        roots: opts.samples.div_ceil(per_root),
        per_root,
        seed: opts.seed,
        pose: opts.labels == Some(LabelSource::Pose),
        ..base
    };
    let extent = opts.sampling.extent;
    let batch = |sopts: &SearchLabelOptions, pb: &ProgressBar| -> anyhow::Result<Table> {
        if system == DubinsCar::NAME {
            let rates = &opts.turn_rates;
            planner_labels::search_labels(
                sopts,
                |_, rng| planner_labels::dubins_search_problem(rates, extent, rng),
                pb,
            )
        } else if system == Trailer::NAME {
            let rates = &opts.turn_rates;
            planner_labels::search_labels(
                sopts,
                |_, rng| planner_labels::trailer_search_problem(rates, extent, rng),
                pb,
            )
        } else {
            let (t1, t2) = (&opts.torque1_limits, &opts.torque2_limits);
            planner_labels::search_labels(
                sopts,
                |_, rng| planner_labels::pendulum_search_problem(t1, t2, rng),
                pb,
            )
        }
    };
    // A root may yield fewer labels than asked (few states in a cost
    // range): further batches of roots, seeded from the seed plus the
    // batch index, until there are enough rows.
    // No roots: the system's empty table.
    let mut table = batch(
        &SearchLabelOptions { roots: 0, ..sopts },
        &ProgressBar::hidden(),
    )?;
    let mut start = 0u64;
    while table.rows() < opts.samples {
        let missing = opts.samples - table.rows();
        let more = SearchLabelOptions {
            roots: missing.div_ceil(per_root),
            seed: opts.seed.wrapping_add(start),
            ..sopts
        };
        let pb = progress_bar(more.roots as u64, progress, "roots");
        let part = batch(&more, &pb)?;
        pb.finish_and_clear();
        if part.rows() == 0 {
            bail!("the {system}'s searches labelled no pair");
        }
        table.data.extend_from_slice(&part.data);
        start += 1;
    }
    table.data.truncate(opts.samples * table.width());
    save_and_summarise(&table, &opts.out, 0, t0)
}

/// Iterations of each labelling run of [`generate_dubins_tree`].
pub const DUBINS_LABEL_ITERATIONS: u64 = 2_000;

/// `l4kde dataset --system dubins --labels tree`: the car's labels by the
/// trailer's tree procedure ([`generate_trailer`]), from
/// [`planner_labels::dubins_label_problem`] starts in the `extent` box,
/// for comparison with the exact labels.
pub fn generate_dubins_tree(
    opts: &DatasetOptions,
    progress: bool,
    t0: std::time::Instant,
) -> anyhow::Result<DatasetSummary> {
    opts.sampling.validate()?;
    let extent = opts.sampling.extent;
    let rates = &opts.turn_rates;
    let table = tree_label_set(opts, progress, "car", DUBINS_LABEL_ITERATIONS, |_, rng| {
        planner_labels::dubins_label_problem(rates, extent, rng)
    })?;
    save_and_summarise(&table, &opts.out, 0, t0)
}

/// Iterations of each labelling run of [`generate_trailer`].
pub const TRAILER_LABEL_ITERATIONS: u64 = 2_000;

/// `l4kde dataset --system trailer`: planner-tree labels (no closed form),
/// [`planner_labels()`] with obstacle-free RRT runs (best-of-4 controls, no
/// goal bias) of [`TRAILER_LABEL_ITERATIONS`] iterations from
/// [`planner_labels::trailer_label_problem`] starts in the `extent` box,
/// root pairs only, as many runs as `samples` needs; the first `samples`
/// rows are written. The labels are upper bounds on the minimum time (see
/// the module docs of [`planner_labels`](mod@planner_labels) for how far
/// above: about 2.5× on the car).
pub fn generate_trailer(
    opts: &DatasetOptions,
    progress: bool,
    t0: std::time::Instant,
) -> anyhow::Result<DatasetSummary> {
    opts.sampling.validate()?;
    let extent = opts.sampling.extent;
    let table = tree_label_set(
        opts,
        progress,
        "trailer",
        TRAILER_LABEL_ITERATIONS,
        |_, rng| planner_labels::trailer_label_problem(extent, rng),
    )?;
    save_and_summarise(&table, &opts.out, 0, t0)
}

/// Iterations of each labelling run of [`generate_pendulum`].
pub const PENDULUM_LABEL_ITERATIONS: u64 = 2_000;

/// `l4kde dataset --system double-pendulum` (or `pendulum`): planner-tree
/// labels like the trailer's ([`generate_trailer`]: obstacle-free RRT runs,
/// best-of-4 controls, no goal bias, [`PENDULUM_LABEL_ITERATIONS`]
/// iterations, root pairs), from [`planner_labels::pendulum_label_problem`]
/// starts drawn uniformly over the state space, for the parameters of the
/// pendulum scene ([`planner_labels::pendulum_label_params`]). The labels
/// are upper bounds on the minimum time. The box options do not apply.
pub fn generate_pendulum(
    opts: &DatasetOptions,
    progress: bool,
    t0: std::time::Instant,
) -> anyhow::Result<DatasetSummary> {
    let (t1, t2) = (&opts.torque1_limits, &opts.torque2_limits);
    // One torque pair draws nothing, so the default file is the one made
    // before the torques could vary.
    let fixed = match (t1.as_slice(), t2.as_slice()) {
        (&[a], &[b]) => Some(PendulumParams {
            torque1_max: a,
            torque2_max: b,
            ..planner_labels::pendulum_label_params()
        }),
        _ => None,
    };
    let table = tree_label_set(
        opts,
        progress,
        "pendulum",
        PENDULUM_LABEL_ITERATIONS,
        |_, rng| match fixed {
            Some(p) => planner_labels::pendulum_problem_with(p, rng),
            None => planner_labels::pendulum_search_problem(t1, t2, rng),
        },
    )?;
    save_and_summarise(&table, &opts.out, 0, t0)
}

/// Refuses empty, non-positive or non-finite pendulum torque lists.
fn check_torques(opts: &DatasetOptions) -> anyhow::Result<()> {
    for (name, list) in [
        ("--torques1", &opts.torque1_limits),
        ("--torques2", &opts.torque2_limits),
    ] {
        if list.is_empty() {
            bail!("{name}: at least one torque bound is needed");
        }
        if let Some(t) = list.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            bail!("{name}: torque bounds must be positive numbers of N·m, got {t}");
        }
    }
    Ok(())
}

/// The first `opts.samples` root pairs of obstacle-free RRT runs (best-of-4
/// controls, no goal bias, `iterations` iterations each) on
/// the problems `make` builds; batches of runs are added, each batch seeded
/// from `opts.seed` plus its index, until there are enough rows.
fn tree_label_set<'w, S, F>(
    opts: &DatasetOptions,
    progress: bool,
    what: &str,
    iterations: u64,
    make: F,
) -> anyhow::Result<Table>
where
    S: Labeled + Sync,
    S::State: Send + Sync,
    S::Control: Send + Sync,
    F: Fn(usize, &mut Rng) -> anyhow::Result<l4kde_core::problem::Problem<'w, S>> + Sync,
{
    use l4kde_core::plan::rrt::{Rrt, RrtParams};
    use l4kde_core::select::euclidean::EuclideanScan;
    let per_run = (iterations as usize / 2).max(1);
    let lopts = PlannerLabelOptions {
        starts: opts.samples.div_ceil(per_run),
        iterations,
        capacity: iterations as usize + 1,
        seed: opts.seed,
        pairs: TreePairs { ancestors: 0 },
    };
    let rrt = Rrt::new(RrtParams {
        goal_bias: 0.0,
        control_samples: 4,
    });
    let mut table = Table::for_system::<S>();
    let mut start = 0;
    while table.rows() < opts.samples {
        let more = PlannerLabelOptions {
            seed: opts.seed.wrapping_add(start),
            ..lopts
        };
        let pb = progress_bar(more.starts as u64, progress, "trees");
        let part = planner_labels(&more, &make, &rrt, &EuclideanScan::default(), &pb)?;
        pb.finish_and_clear();
        if part.rows() == 0 {
            bail!("the {what}'s labelling runs grew no tree");
        }
        table.data.extend_from_slice(&part.data);
        start += 1;
    }
    table.data.truncate(opts.samples * table.width());
    Ok(table)
}

/// Which pairs a tree yields (see [`tree_pairs`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TreePairs {
    /// Besides the (root, node) pair, also pair each node with up to this
    /// many of its nearest proper ancestors (their cost difference is the
    /// duration of the tree path between them). 0: root pairs only.
    pub ancestors: usize,
}

/// The `(from, to, cost)` transitions of a tree: every non-root node with
/// the root (cost-to-come), plus ancestor pairs as `pairs` asks. Node order
/// is slot order, so the result is deterministic.
pub fn tree_pairs<S: System>(
    tree: &TreeOf<'_, S>,
    pairs: TreePairs,
) -> Vec<(S::State, S::State, f32)> {
    let mut out = Vec::new();
    let Some(root) = tree.root() else {
        return out;
    };
    for (id, node) in tree.iter() {
        if id == root {
            continue;
        }
        for (k, anc) in tree.ancestors(id).skip(1).enumerate() {
            if anc == root || k >= pairs.ancestors {
                break;
            }
            if let Some(a) = tree.get(anc) {
                out.push((a.state, node.state, node.cost - a.cost));
            }
        }
        if let Some(r) = tree.get(root) {
            out.push((r.state, node.state, node.cost - r.cost));
        }
    }
    out
}

/// Turns transitions into table rows for a system.
pub fn rows_of<S: Labeled>(system: &S, pairs: &[(S::State, S::State, f32)], table: &mut Table) {
    let w = S::columns().len();
    let mut row = vec![0.0f32; w + 1];
    for (a, b, c) in pairs {
        system.write_row(a, b, &mut row[..w]);
        row[w] = *c;
        if row.iter().all(|v| v.is_finite()) {
            table.push(&row);
        }
    }
}

/// Online ("life-long") data: appends the transitions of a planning run's
/// tree to the dataset file at `path` (created with its header when missing
/// or empty; an existing file must have the system's header). Returns the
/// number of rows appended. `l4kde plan --record-transitions FILE` calls this
/// after a run; `l4kde train` reads such files like any other.
pub fn append_tree<S: Labeled>(
    path: &Path,
    system: &S,
    tree: &TreeOf<'_, S>,
    pairs: TreePairs,
) -> anyhow::Result<usize> {
    let mut table = Table::for_system::<S>();
    rows_of(system, &tree_pairs::<S>(tree, pairs), &mut table);
    append_rows(path, &table)
}

/// Appends `table`'s rows to `path`, writing the header if the file is new
/// or empty and checking it otherwise. The file is rewritten through a
/// temporary file ([`crate::atomic`]), so it holds all the new rows or
/// none of them.
pub fn append_rows(path: &Path, table: &Table) -> anyhow::Result<usize> {
    let existing = match std::fs::File::open(path) {
        Ok(f) => {
            let mut first = String::new();
            std::io::BufReader::new(f)
                .read_line(&mut first)
                .with_context(|| format!("reading {}", path.display()))?;
            Some(first.trim_end().to_string())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).with_context(|| format!("opening {}", path.display())),
    };
    let header = table.header();
    let need_header = match existing.as_deref() {
        None | Some("") => true,
        Some(h) if h == header => false,
        Some(h) => bail!(
            "{}:1: header `{h}` does not match the recorded system's `{header}`",
            path.display()
        ),
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // The old rows, then the new ones, into a temporary file renamed over
    // the old one: a run killed while recording leaves the file as it was,
    // never with a torn last row that `l4kde train` would refuse.
    let mut w = crate::atomic::AtomicFile::create(path)
        .with_context(|| format!("creating {}", path.display()))?;
    if need_header {
        writeln!(w, "{header}")?;
    } else {
        let mut old =
            std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
        let copied = std::io::copy(&mut old, &mut w)
            .with_context(|| format!("reading {}", path.display()))?;
        if copied > 0 && !ends_with_newline(path)? {
            w.write_all(b"\n")?;
        }
    }
    table.write_rows(&mut w)?;
    w.commit()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(table.rows())
}

/// `true` when the file's last byte is a newline.
fn ends_with_newline(path: &Path) -> anyhow::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    if f.seek(SeekFrom::End(0))? == 0 {
        return Ok(true);
    }
    f.seek(SeekFrom::End(-1))?;
    let mut last = [0u8; 1];
    f.read_exact(&mut last)?;
    Ok(last[0] == b'\n')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turn_rates_match_the_paper() {
        let w = default_turn_rates();
        assert_eq!(w.len(), 15);
        assert_eq!(w[0], 0.5);
        assert!((w[14] - std::f32::consts::PI).abs() < 1e-6);
    }

    #[test]
    fn the_exact_cost_is_never_beaten_by_a_driven_trajectory() {
        // Drive random full-speed controls; the time taken is an upper bound
        // on the minimum time, and the straight-line distance a lower one.
        let mut rng = Rng::seed(11);
        for _ in 0..300 {
            let w = rng.range(0.5, 3.1);
            let params = DubinsParams {
                turn_rate: w,
                ..DubinsParams::default()
            };
            let car = DubinsCar::new(params).unwrap();
            let start = [
                rng.range(0.0, 10.0),
                rng.range(0.0, 10.0),
                rng.range(-3.1, 3.1),
            ];
            let mut x = start;
            let mut t = 0.0f32;
            for _ in 0..rng.below(4) + 1 {
                let u = [1.0, rng.range(-car.max_steer(), car.max_steer())];
                let d = rng.range(0.05, 2.0);
                x = car.step(&x, &u, d);
                t += d;
            }
            let c = dubins_cost(&params, &start, &x).unwrap();
            assert!(c <= t + 1e-3, "exact {c} above a driven {t}");
            assert!(c + 1e-4 >= car.time_lower_bound(&start, &x));
        }
    }

    #[test]
    fn degenerate_inputs_give_none_or_a_number() {
        let p = DubinsParams::default();
        assert_eq!(
            dubins_cost(&p, &[1.0, 1.0, 0.5], &[1.0, 1.0, 0.5]),
            Some(0.0)
        );
        assert!(dubins_cost(&p, &[0.0, 0.0, f32::INFINITY], &[1.0, 0.0, 0.0]).is_none());
        let bad = DubinsParams {
            turn_rate: 0.0,
            ..p
        };
        assert!(dubins_cost(&bad, &[0.0; 3], &[1.0, 0.0, 0.0]).is_none());
        // Huge coordinates and angles far outside [-π, π) stay finite.
        let c = dubins_cost(&p, &[1e6, -1e6, 100.0], &[-1e6, 1e6, -77.0]).unwrap();
        assert!(c.is_finite() && c > 2e6);
        // The goal just beside the car costs about a loop, not its distance.
        let beside = dubins_cost(&p, &[0.0, 0.0, 0.0], &[0.0, 0.1, 0.0]).unwrap();
        assert!(beside > 4.0, "{beside}");
    }

    #[test]
    fn local_offsets_follow_the_documented_mixture() {
        let s = PairSampling::default();
        let mut rng = Rng::seed(5);
        let n = 20_000;
        let mut under1 = 0;
        for _ in 0..n {
            let (a, b) = s.sample_dubins(&mut rng, 1.0);
            assert!((0.0..=10.0).contains(&b[0]) && (0.0..=10.0).contains(&b[1]));
            if ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() < 1.0 {
                under1 += 1;
            }
        }
        let frac = under1 as f32 / n as f32;
        // Log-uniform over [0.02, 14.1] with box rejection, 80 % local.
        assert!((0.3..0.6).contains(&frac), "{frac}");
    }

    /// Reachable goals cost at most the path driven to them (the exact
    /// Dubins time at the pair's turn rate) and lie in the box, and at
    /// share 0.5 far more pairs are cheap than without them.
    #[test]
    fn reachable_goals_are_cheap_in_the_box_and_at_their_share() {
        use std::f32::consts::PI;
        let zero = PairSampling::default();
        let s = PairSampling {
            reachable_share: 1.0,
            ..PairSampling::default()
        };
        let mut rng = Rng::seed(7);
        for i in 0..4000 {
            let w = [0.5, 1.38, PI][i % 3];
            let params = DubinsParams {
                turn_rate: w,
                ..DubinsParams::default()
            };
            let a = [
                rng.range(0.0, 10.0),
                rng.range(0.0, 10.0),
                rng.range(-PI, PI),
            ];
            let Some((b, length)) = s.reachable_goal(&mut rng, &a, w) else {
                continue;
            };
            assert!((0.0..=10.0).contains(&b[0]) && (0.0..=10.0).contains(&b[1]));
            assert!((-PI..PI).contains(&b[2]), "{b:?}");
            let c = dubins_cost(&params, &a, &b).unwrap();
            assert!(
                c <= length * (1.0 + 1e-4) + 1e-3,
                "cost {c} above the driven {length}"
            );
        }
        // Half reachable, half as before: the cheap share shows in the costs.
        let half = PairSampling {
            reachable_share: 0.5,
            ..PairSampling::default()
        };
        let cheap = |s: &PairSampling| {
            let mut rng = Rng::seed(8);
            let p = DubinsParams {
                turn_rate: 0.5,
                ..DubinsParams::default()
            };
            (0..4000)
                .filter(|_| {
                    let (a, b) = s.sample_dubins(&mut rng, 0.5);
                    let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    // Cheaper than half a loop beyond the distance.
                    dubins_cost(&p, &a, &b).unwrap() < d + 2.0
                })
                .count() as f32
                / 4000.0
        };
        let (before, after) = (cheap(&zero), cheap(&half));
        assert!(after > before + 0.3, "cheap pairs {before} → {after}");
    }

    #[test]
    fn pendulum_labels_use_the_pendulum_scene_parameters() {
        let scene = crate::scene::Scene::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/pendulum_obstacles.toml"),
        )
        .unwrap();
        let crate::scene::SystemSpec::Pendulum(p) = *scene.system() else {
            panic!("a pendulum scene")
        };
        assert_eq!(p, planner_labels::pendulum_label_params());
    }

    #[test]
    fn pendulum_rows_round_trip_and_label_small_sets() {
        let dir = tempfile::tempdir().unwrap();
        let opts = DatasetOptions {
            system: "double-pendulum".into(),
            samples: 1500,
            out: dir.path().join("p.csv"),
            ..DatasetOptions::default()
        };
        let summary = generate(&opts, false).unwrap();
        assert_eq!(summary.samples, 1500);
        assert!(summary.cost_range.0 > 0.0 && summary.cost_range.1.is_finite());
        let table = load(&opts.out).unwrap();
        assert!(table.is_for::<DoublePendulum>());
        let w = DoublePendulum::columns().len();
        let (arm, a, b) = DoublePendulum::from_row(&table.row(0)[..w]).unwrap();
        assert_eq!(*arm.params(), planner_labels::pendulum_label_params());
        let mut row = vec![0.0; w];
        arm.write_row(&a, &b, &mut row);
        assert_eq!(row, table.row(0)[..w]);
        // The same seed gives the same file.
        let again = dir.path().join("q.csv");
        generate(
            &DatasetOptions {
                out: again.clone(),
                ..opts.clone()
            },
            false,
        )
        .unwrap();
        assert_eq!(
            std::fs::read(&opts.out).unwrap(),
            std::fs::read(&again).unwrap()
        );
        assert!(DoublePendulum::from_row(&[0.0; 3]).is_err());
    }
}
