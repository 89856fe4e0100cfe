//! One planning run: names → core types, the wall clock, the result.
//!
//! [`plan`] takes a loaded [`Scene`] and [`PlanOptions`] and returns a
//! [`PlanResult`] (plus, on request, a [`Picture`]). Names from the command
//! line or the scene's `[planner]` table are turned into core types by
//! three `match`es, each of which takes one line per entry:
//!
//! * the **system** — the scene's problem variant ([`SceneProblem`]);
//! * the **selector** — in `with_selector`: every selector is an
//!   [`IndexedSelector`] (best-first search over the kd-tree of the nodes)
//!   around a scorer: [`EuclideanScorer`] (the baseline), the
//!   [`LearnedScorer`] over the compiled-in network of the system or
//!   `--weights FILE`, or the [`ExactDubinsScorer`] (Dubins only);
//! * the **planner** — in `with_planner`: `"sst" => execute(..., Sst::new(ctx.planner_params(..)?, &mut witnesses))`.
//!
//! Adding a planner or selector is one arm there plus its name in
//! [`PLANNERS`] / [`SELECTORS`]. Planner parameters are the planner's own
//! serde parameter struct, set by name (see [`crate::params`]): the
//! planner's defaults (for SST and SST\*, the radii of
//! `SstParams::for_selector`: in seconds for a time-valued selector), then
//! the scene's `[planner]` values, then `--param name=value`.
//!
//! What a system offers besides its dynamics (a compiled-in network, an
//! exact scorer, a dataset row format) is its [`ShellSystem`] impl; a
//! selector or option the system lacks is refused before planning, with a
//! message that says why.
//!
//! The core has no clock: the time limit is a [`Monitor`] ([`Clock`]) that
//! reads [`Instant`] before every iteration and records each improvement.

use crate::dataset::{self, TreePairs};
use crate::params;
use crate::render::{Picture, Planar};
use crate::report::{
    digest_hex, AgreementReport, Checkpoint, Improvement, Limits, PathEntry, PlanResult,
    SelectionReport,
};
use crate::scene::{Scene, SceneError, SceneProblem};
use l4kde_core::index::{HeapItem, IndexStorage, KdNode, LeafList, LeafListStorage, Link, Metric};
use l4kde_core::nn::features::Featurize;
use l4kde_core::nn::{Mlp, WeightsError};
use l4kde_core::plan::Status;
use l4kde_core::prelude::*;
use l4kde_core::select::bound::BoundScorer;
use l4kde_core::select::indexed::{
    prepared_bucket, Approximation, IndexedSelector, LeafDataStorage, DEFAULT_BUCKET,
};
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::shadow::Shadow;
use l4kde_core::select::TreeOf;
use l4kde_core::select::BATCH;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Planner names `plan` accepts.
pub const PLANNERS: &[&str] = &["rrt", "anytime-rrt", "ao-rrt", "sst", "sst-star", "ao-est"];
/// Selector names `plan` accepts.
pub const SELECTORS: &[&str] = &["euclidean", "learned", "exact", "bound"];
/// Arena capacity when none is given.
pub const DEFAULT_CAPACITY: usize = 200_000;
/// Largest arena `plan` will allocate, in nodes (about 5 GB with the
/// selector's index for the pendulum; larger asks are refused by name, and
/// an allocation the machine cannot serve is an error, not an abort).
pub const MAX_CAPACITY: usize = 50_000_000;
/// Time limit when neither a time limit nor an iteration limit is given, in s.
pub const DEFAULT_TIME_LIMIT_S: f64 = 10.0;
/// Time limits above this many seconds (about 31.7 years), and `inf`,
/// mean "no time limit".
pub const MAX_TIME_LIMIT_S: f64 = 1e9;
/// Slots of AO-EST's density count table.
pub const AO_EST_COUNTS: usize = 65_536;
/// Slots of AO-EST's extension cache.
pub const AO_EST_CACHE: usize = 512;

/// How to run.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOptions {
    /// Planner name; `None`: the scene's `[planner] name`, else `rrt`.
    pub planner: Option<String>,
    /// Selector name; `None`: the scene's `[planner] selector`, else `euclidean`.
    pub selector: Option<String>,
    /// Seed of the run's random generator.
    pub seed: u64,
    /// Wall-clock budget in s.
    pub time_limit_s: Option<f64>,
    /// Iteration budget.
    pub max_iterations: Option<u64>,
    /// End the run at its first solution, even for an anytime planner.
    pub first_solution: bool,
    /// Arena capacity in nodes.
    pub capacity: usize,
    /// Planner parameters from the command line (override the scene's).
    pub planner_params: Vec<(String, f64)>,
    /// Also build a [`Picture`] of the run.
    pub picture: bool,
    /// A weights file for the learned selector instead of the compiled-in network.
    pub weights: Option<PathBuf>,
    /// Append the final tree's transitions to this dataset file.
    pub record_transitions: Option<PathBuf>,
    /// Also pair each recorded node with up to this many nearest proper
    /// ancestors (see [`TreePairs`]); 0 records (start, node) pairs only.
    pub record_ancestors: usize,
    /// Exact search or an approximate mode of the learned and exact
    /// selectors ([`IndexedSelector::approximate`], [`parse_approximation`]).
    pub approximation: Approximation,
    /// Also ask a copy of the learned or exact selector in this mode every
    /// query, and report how often it picks the run's node ([`Shadow`];
    /// the run itself is the unshadowed one's).
    pub shadow: Option<Approximation>,
    /// The learned selector's excess weight
    /// ([`LearnedScorer::set_excess_weight`]); `None`: the system's
    /// [`ShellSystem::embedded_excess_weight`] with the compiled-in
    /// network, 1 with a `--weights` file.
    pub excess_weight: Option<f32>,
}

/// An excess weight ([`LearnedScorer::set_excess_weight`]) from its
/// command-line spelling: a finite number at least 0.
///
/// ```
/// use l4kde::run::parse_excess_weight;
/// assert_eq!(parse_excess_weight("0.1"), Ok(0.1));
/// assert!(parse_excess_weight("-1").is_err());
/// assert!(parse_excess_weight("nan").is_err());
/// ```
pub fn parse_excess_weight(text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(w) if w.is_finite() && w >= 0.0 => Ok(w),
        Ok(w) => Err(format!("{w} is not a finite number at least 0")),
        Err(e) => Err(format!("`{text}` is not a number: {e}")),
    }
}

/// An approximation mode from its command-line spelling: `exact`,
/// `bounds:K` ([`Approximation::LowestBounds`]), `nearest:K`
/// ([`Approximation::NearestMetric`], `K` ≤ 32) or `within:P%`
/// ([`Approximation::Within`], `P` a whole number of per cent, the `%`
/// optional, at most 1000).
///
/// ```
/// use l4kde::run::parse_approximation;
/// use l4kde_core::select::indexed::Approximation;
/// assert_eq!(parse_approximation("nearest:8"), Ok(Approximation::NearestMetric(8)));
/// assert_eq!(parse_approximation("within:10%"), Ok(Approximation::Within(10)));
/// assert!(parse_approximation("nearest:0").is_err());
/// assert!(parse_approximation("within:-5").is_err());
/// ```
pub fn parse_approximation(text: &str) -> Result<Approximation, String> {
    if text == "exact" {
        return Ok(Approximation::Exact);
    }
    let (mode, k) = text.split_once(':').ok_or_else(|| {
        format!("`{text}` is not `exact`, `bounds:K`, `nearest:K` or `within:P%`")
    })?;
    if mode == "within" {
        let digits = k.strip_suffix('%').unwrap_or(k);
        return match digits.parse::<u16>() {
            Ok(p) if p <= 1000 => Ok(Approximation::Within(p)),
            _ => Err(format!(
                "`{k}` in `{text}` is not a whole number of per cent from 0 to 1000"
            )),
        };
    }
    let k: usize = k
        .parse()
        .map_err(|_| format!("`{k}` in `{text}` is not a whole number of candidates"))?;
    match (mode, k) {
        (_, 0) => Err(format!("`{text}`: K must be at least 1")),
        ("bounds", k) => Ok(Approximation::LowestBounds(k)),
        ("nearest", k) if k <= BATCH => Ok(Approximation::NearestMetric(k)),
        ("nearest", k) => Err(format!("`{text}`: nearest takes at most {BATCH} (got {k})")),
        _ => Err(format!(
            "`{mode}` in `{text}` is not `bounds`, `nearest` or `within`"
        )),
    }
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            planner: None,
            selector: None,
            seed: 0,
            time_limit_s: None,
            max_iterations: None,
            first_solution: false,
            capacity: DEFAULT_CAPACITY,
            planner_params: Vec::new(),
            picture: false,
            weights: None,
            record_transitions: None,
            record_ancestors: 0,
            approximation: Approximation::Exact,
            shadow: None,
            excess_weight: None,
        }
    }
}

/// A run that could not start (or whose output could not be written).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RunError {
    /// The scene (or a scene value changed on the command line) is invalid.
    Scene(SceneError),
    /// No planner of that name; `origin` says where the name came from.
    UnknownPlanner {
        /// The name.
        name: String,
        /// `--planner`, or the scene's `planner.name` with its line.
        origin: String,
    },
    /// No selector of that name; `origin` says where the name came from.
    UnknownSelector {
        /// The name.
        name: String,
        /// `--selector`, or the scene's `planner.selector` with its line.
        origin: String,
    },
    /// The selector exists but cannot be used here (the system has no
    /// network or no exact cost, the planner refuses it, the weights file
    /// is unusable); `origin` says where the selector was chosen.
    Selector {
        /// Where the selector (or the weights file) was named.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A planner parameter is unknown or out of range; `origin` says where it was set.
    PlannerParam {
        /// Where the value came from (`--param goal_bias=2`, or the scene's line).
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A limit, capacity or option is unusable.
    Options(String),
    /// The run's transitions could not be recorded.
    Record(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Scene(e) => write!(f, "{e}"),
            RunError::UnknownPlanner { name, origin } => write!(
                f,
                "{origin}: unknown planner `{name}`; known: {}",
                PLANNERS.join(", ")
            ),
            RunError::UnknownSelector { name, origin } => write!(
                f,
                "{origin}: unknown selector `{name}`; known: {}",
                SELECTORS.join(", ")
            ),
            RunError::Selector { origin, message } => write!(f, "{origin}: {message}"),
            RunError::PlannerParam { origin, message } => write!(f, "{origin}: {message}"),
            RunError::Options(m) | RunError::Record(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RunError {}

impl From<SceneError> for RunError {
    fn from(e: SceneError) -> Self {
        RunError::Scene(e)
    }
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// The result, as `--json` writes it.
    pub result: PlanResult,
    /// The run's geometry, when [`PlanOptions::picture`] was set.
    pub picture: Option<Picture>,
    /// Rows appended to [`PlanOptions::record_transitions`], when set.
    pub recorded: Option<usize>,
}

/// What `plan` needs of a system besides its dynamics and its picture.
pub trait ShellSystem: Planar + Featurize + Sized {
    /// The exact obstacle-free cost scorer, where the system has one.
    type Exact: TransitionScorer<Self> + Clone;

    /// The exact scorer, or `None` (then `--selector exact` is refused).
    fn exact() -> Option<Self::Exact>;

    /// The network compiled into the core for this system, or `None`.
    fn embedded_network() -> Option<Result<Mlp<'static>, WeightsError>>;

    /// The excess weight that the learned selector uses with
    /// [`ShellSystem::embedded_network`]
    /// ([`LearnedScorer::set_excess_weight`]): 1 unless the system's
    /// network was measured to plan better with less.
    fn embedded_excess_weight() -> f32 {
        1.0
    }

    /// `true` when datasets have a row format for the system (then
    /// [`ShellSystem::record`] can write its transitions).
    const RECORDS: bool;

    /// Appends the transitions of `tree` to the dataset file at `path`
    /// (see [`dataset::append_tree`]); returns the rows appended.
    fn record(
        &self,
        path: &Path,
        tree: &TreeOf<'_, Self>,
        pairs: TreePairs,
    ) -> anyhow::Result<usize>;
}

/// `Some(l4kde_core::nn::embedded::$network())` when the core is built with
/// its networks (feature `embedded-weights`), `None` otherwise.
macro_rules! embedded {
    ($network:ident) => {{
        #[cfg(feature = "embedded-weights")]
        {
            Some(l4kde_core::nn::embedded::$network())
        }
        #[cfg(not(feature = "embedded-weights"))]
        {
            None
        }
    }};
}

impl ShellSystem for DubinsCar {
    type Exact = ExactDubinsScorer;

    fn exact() -> Option<ExactDubinsScorer> {
        Some(ExactDubinsScorer::default())
    }

    fn embedded_network() -> Option<Result<Mlp<'static>, WeightsError>> {
        embedded!(dubins)
    }

    const RECORDS: bool = true;

    fn record(
        &self,
        path: &Path,
        tree: &TreeOf<'_, Self>,
        pairs: TreePairs,
    ) -> anyhow::Result<usize> {
        dataset::append_tree(path, self, tree, pairs)
    }
}

/// The pendulum: no exact scorer; the embedded network
/// (`nn::embedded::pendulum`, trained for the pendulum scene's parameters);
/// dataset rows as [`dataset::Labeled`] writes them.
impl ShellSystem for DoublePendulum {
    type Exact = EuclideanScorer;

    fn exact() -> Option<EuclideanScorer> {
        None
    }

    fn embedded_network() -> Option<Result<Mlp<'static>, WeightsError>> {
        #[cfg(feature = "embedded-weights")]
        {
            Some(l4kde_core::nn::embedded::pendulum())
        }
        #[cfg(not(feature = "embedded-weights"))]
        {
            None
        }
    }

    const RECORDS: bool = true;

    fn record(
        &self,
        path: &Path,
        tree: &TreeOf<'_, Self>,
        pairs: TreePairs,
    ) -> anyhow::Result<usize> {
        dataset::append_tree(path, self, tree, pairs)
    }
}

/// A system with neither an exact scorer nor a dataset row format, and the
/// given compiled-in network (an `Option`, see [`ShellSystem::embedded_network`]).
macro_rules! plain_shell_system {
    ($system:ty, $network:expr, $excess:expr) => {
        impl ShellSystem for $system {
            type Exact = EuclideanScorer;

            fn exact() -> Option<EuclideanScorer> {
                None
            }

            fn embedded_network() -> Option<Result<Mlp<'static>, WeightsError>> {
                $network
            }

            fn embedded_excess_weight() -> f32 {
                $excess
            }

            const RECORDS: bool = false;

            fn record(
                &self,
                _: &Path,
                _: &TreeOf<'_, Self>,
                _: TreePairs,
            ) -> anyhow::Result<usize> {
                anyhow::bail!("datasets have no row format for system `{}`", Self::NAME)
            }
        }
    };
}

// Trained on lattice-search labels over Ω (see `weights/README.md`).
plain_shell_system!(Trailer, embedded!(trailer), {
    #[cfg(feature = "embedded-weights")]
    {
        l4kde_core::nn::embedded::TRAILER_EXCESS_WEIGHT
    }
    #[cfg(not(feature = "embedded-weights"))]
    {
        1.0
    }
});

/// The wall-clock [`Monitor`]: stops at a time or iteration limit and
/// records every improvement with its time.
#[derive(Clone, Debug)]
pub struct Clock {
    start: Instant,
    time_limit: Option<Duration>,
    max_iterations: Option<u64>,
    first_solution: bool,
    /// Every improvement so far.
    pub improvements: Vec<Improvement>,
    /// Throughput checkpoints so far (see [`Clock::CHECKPOINT_FIRST_S`]).
    pub progress: Vec<Checkpoint>,
    next_checkpoint_s: f64,
}

impl Clock {
    /// A clock started now.
    pub fn start(time_limit: Option<Duration>, max_iterations: Option<u64>) -> Clock {
        Clock {
            start: Instant::now(),
            time_limit,
            max_iterations,
            first_solution: false,
            improvements: Vec::new(),
            progress: Vec::new(),
            next_checkpoint_s: Self::CHECKPOINT_FIRST_S,
        }
    }

    /// The first throughput checkpoint, in s; each next one is twice as
    /// late (0.25 s, 0.5 s, 1 s, 2 s, …).
    pub const CHECKPOINT_FIRST_S: f64 = 0.25;

    /// The clock, also stopping at the first solution when `yes`.
    pub fn stop_at_first_solution(mut self, yes: bool) -> Clock {
        self.first_solution = yes;
        self
    }

    /// Time since the start.
    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }
}

impl Monitor for Clock {
    fn should_stop(&mut self, p: &Progress) -> bool {
        let elapsed = self.start.elapsed();
        let t = elapsed.as_secs_f64();
        if t >= self.next_checkpoint_s {
            self.progress.push(Checkpoint {
                time_s: t,
                iterations: p.iterations,
                nodes: p.nodes,
            });
            while self.next_checkpoint_s <= t {
                self.next_checkpoint_s *= 2.0;
            }
        }
        self.max_iterations.is_some_and(|m| p.iterations >= m)
            || (self.first_solution && p.best_cost.is_some())
            || self.time_limit.is_some_and(|t| elapsed >= t)
    }

    fn improved(&mut self, p: &Progress) {
        self.improvements.push(Improvement {
            time_s: self.start.elapsed().as_secs_f64(),
            iteration: p.iterations,
            cost: p.best_cost.unwrap_or(f32::NAN),
        });
    }
}

/// Everything a run needs besides the problem and the chosen types.
struct Ctx<'a> {
    scene: &'a Scene,
    options: &'a PlanOptions,
    planner: String,
    selector: String,
    time_limit: Option<Duration>,
    /// Where the planner's and the selector's names came from.
    planner_origin: String,
    selector_origin: String,
    /// The planner's resolved parameters, filled by [`Ctx::planner_params`].
    planner_params: Map<String, Value>,
    /// The learned selector's excess weight, once chosen.
    excess_weight: Option<f32>,
    /// The learned selector's network ([`network_id`]), once chosen.
    network: Option<String>,
}

/// A range check's failure: the parameter and what is wrong.
type ParamCheck = Result<(), (&'static str, String)>;

impl Ctx<'_> {
    /// The planner's parameter struct: `base` (the planner's defaults),
    /// the scene's `[planner]` values, then `--param`; `check` validates
    /// ranges.
    fn planner_params<T: Serialize + DeserializeOwned>(
        &mut self,
        base: T,
        check: fn(&T) -> ParamCheck,
    ) -> Result<T, RunError> {
        let mut p = base;
        let scene_origin = |name: &str| {
            let field = format!("planner.{name}");
            match self.scene.line_of(&field) {
                Some(l) => format!("{}:{l}: field `{field}`", self.scene.file()),
                None => format!("{}: field `{field}`", self.scene.file()),
            }
        };
        let mut origins: Vec<(String, String)> = Vec::new();
        let from_scene = self
            .scene
            .planner()
            .params
            .iter()
            .map(|(n, v)| (n, *v, true));
        let from_cli = self
            .options
            .planner_params
            .iter()
            .map(|(n, v)| (n, *v, false));
        for (name, value, in_scene) in from_scene.chain(from_cli) {
            let origin = if in_scene {
                scene_origin(name)
            } else {
                format!("--param {name}={value}")
            };
            params::set_named(&mut p, name, value).map_err(|message| RunError::PlannerParam {
                origin: origin.clone(),
                message: format!("{message} (planner `{}`)", self.planner),
            })?;
            let leaf = name.rsplit('.').next().unwrap_or(name).to_string();
            origins.retain(|(n, _)| *n != leaf);
            origins.push((leaf, origin));
        }
        check(&p).map_err(|(name, message)| RunError::PlannerParam {
            origin: origins
                .iter()
                .find(|(n, _)| n == name)
                .map_or_else(|| format!("parameter `{name}`"), |(_, o)| o.clone()),
            message: format!("{message} (planner `{}`)", self.planner),
        })?;
        self.planner_params = params::named_values(&p);
        Ok(p)
    }

    /// A selector that cannot be used here.
    fn selector_error(&self, message: String) -> RunError {
        RunError::Selector {
            origin: format!("{} `{}`", self.selector_origin, self.selector),
            message,
        }
    }
}

/// `Err` naming `name` unless `ok`.
fn require(ok: bool, name: &'static str, what: impl FnOnce() -> String) -> ParamCheck {
    if ok {
        Ok(())
    } else {
        Err((name, what()))
    }
}

fn check_goal_bias(goal_bias: f32) -> ParamCheck {
    require((0.0..=1.0).contains(&goal_bias), "goal_bias", || {
        format!("must be in [0, 1] (got {goal_bias})")
    })
}

fn check_control_samples(k: u16) -> ParamCheck {
    require(k >= 1, "control_samples", || {
        "must be at least 1 (got 0)".into()
    })
}

fn check_fraction(value: f32, name: &'static str) -> ParamCheck {
    require(value > 0.0 && value <= 1.0, name, || {
        format!("must be in (0, 1] (got {value})")
    })
}

/// RRT's parameter ranges.
fn check_rrt(p: &RrtParams) -> ParamCheck {
    check_goal_bias(p.goal_bias)?;
    check_control_samples(p.control_samples)
}

/// Anytime-RRT's parameter ranges.
fn check_anytime_rrt(p: &AnytimeRrtParams) -> ParamCheck {
    check_goal_bias(p.goal_bias)?;
    check_control_samples(p.control_samples)?;
    require((0.0..1.0).contains(&p.epsilon), "epsilon", || {
        format!("must be in [0, 1) (got {})", p.epsilon)
    })?;
    require(p.weight_step >= 0.0, "weight_step", || {
        format!("must be zero or positive (got {})", p.weight_step)
    })?;
    check_fraction(p.min_distance_weight, "min_distance_weight")
}

/// AO-RRT's parameter ranges.
fn check_ao_rrt(p: &AoRrtParams) -> ParamCheck {
    check_goal_bias(p.goal_bias)?;
    check_control_samples(p.control_samples)?;
    require(p.cost_weight >= 0.0, "cost_weight", || {
        format!("must be zero or positive (got {})", p.cost_weight)
    })?;
    check_fraction(p.rebuild_fraction, "rebuild_fraction")
}

/// SST's parameter ranges.
fn check_sst(p: &SstParams) -> ParamCheck {
    check_goal_bias(p.goal_bias)?;
    require(p.selection_radius > 0.0, "selection_radius", || {
        format!("must be positive (got {})", p.selection_radius)
    })?;
    require(p.witness_radius >= 0.0, "witness_radius", || {
        format!("must be zero or positive (got {})", p.witness_radius)
    })
}

/// SST*'s parameter ranges.
fn check_sst_star(p: &SstStarParams) -> ParamCheck {
    check_sst(&p.sst)?;
    check_fraction(p.shrink, "shrink")?;
    require(p.initial_batch >= 1, "initial_batch", || {
        "must be at least 1 (got 0)".into()
    })
}

/// AO-EST's parameter ranges.
fn check_ao_est(p: &AoEstParams) -> ParamCheck {
    require(p.cells >= 1, "cells", || {
        "must be at least 1 (got 0)".into()
    })?;
    require(p.extension_tries >= 1, "extension_tries", || {
        "must be at least 1 (got 0)".into()
    })?;
    require(p.reweigh_every >= 1, "reweigh_every", || {
        "must be at least 1 (got 0)".into()
    })?;
    check_fraction(p.rebuild_fraction, "rebuild_fraction")
}

/// What names a network in reports and bench records: its weights file's
/// checksum ([`Mlp::checksum`], FNV-1a 64) as 16 hex digits. Two runs with
/// the same id ran the same network, bit for bit.
pub fn network_id(mlp: &Mlp<'_>) -> String {
    format!("{:016x}", mlp.checksum())
}

/// The learned selector a run of `system` gets without `--weights` and
/// `--excess-weight`: the [`network_id`] of the network compiled in for
/// it and its excess weight ([`ShellSystem::embedded_excess_weight`]).
/// `None` for a system this build has no usable network for, or an
/// unknown one.
pub fn default_learned(system: &str) -> Option<(String, f32)> {
    fn of<S: ShellSystem>() -> Option<(String, f32)> {
        let mlp = S::embedded_network()?.ok()?;
        Some((network_id(&mlp), S::embedded_excess_weight()))
    }
    match system {
        DubinsCar::NAME => of::<DubinsCar>(),
        DoublePendulum::NAME => of::<DoublePendulum>(),
        Trailer::NAME => of::<Trailer>(),
        _ => None,
    }
}

/// Plans `scene` as `options` say.
pub fn plan(scene: &Scene, options: &PlanOptions) -> Result<PlanOutcome, RunError> {
    let defaults = scene.planner();
    let (planner, planner_origin) = choose(
        scene,
        options.planner.as_deref(),
        defaults.name.as_deref(),
        ("--planner", "planner.name", "rrt"),
    );
    let (selector, selector_origin) = choose(
        scene,
        options.selector.as_deref(),
        defaults.selector.as_deref(),
        ("--selector", "planner.selector", "euclidean"),
    );
    if options.capacity < 2 || options.capacity > MAX_CAPACITY {
        return Err(RunError::Options(format!(
            "--capacity must be in 2..={MAX_CAPACITY} nodes (got {})",
            options.capacity
        )));
    }
    let time_limit = time_limit(options.time_limit_s, options.max_iterations)
        .map_err(|m| RunError::Options(format!("--time-limit {m}")))?;
    if !PLANNERS.contains(&planner.as_str()) {
        return Err(RunError::UnknownPlanner {
            name: planner,
            origin: planner_origin,
        });
    }
    if !SELECTORS.contains(&selector.as_str()) {
        return Err(RunError::UnknownSelector {
            name: selector,
            origin: selector_origin,
        });
    }
    let approximate = options.approximation != Approximation::Exact || options.shadow.is_some();
    if approximate && selector == "euclidean" {
        return Err(RunError::Options(format!(
            "--approximate and --shadow are for the learned, exact and bound selectors, but the selector is `{selector}` (from {selector_origin})"
        )));
    }
    if options.excess_weight.is_some() && selector != "learned" {
        return Err(RunError::Options(format!(
            "--excess-weight is for the learned selector, but the selector is `{selector}` (from {selector_origin})"
        )));
    }
    if options.weights.is_some() && selector != "learned" {
        return Err(RunError::Options(format!(
            "--weights is for the learned selector, but the selector is `{selector}` (from {selector_origin})"
        )));
    }
    let mut ctx = Ctx {
        scene,
        options,
        planner,
        selector,
        time_limit,
        planner_origin,
        selector_origin,
        planner_params: Map::new(),
        excess_weight: None,
        network: None,
    };
    match scene.problem()? {
        SceneProblem::Dubins(problem) => with_selector(&problem, &mut ctx),
        SceneProblem::Pendulum(problem) => with_selector(&problem, &mut ctx),
        SceneProblem::Trailer(problem) => with_selector(&problem, &mut ctx),
    }
}

/// The wall-clock budget of a run from `--time-limit` seconds:
///
/// * NaN, zero or a negative number is refused (the message says why);
/// * more than [`MAX_TIME_LIMIT_S`] (`1e20`, `inf`) is no limit at all;
/// * without a time limit the run gets [`DEFAULT_TIME_LIMIT_S`], unless it
///   has an iteration budget.
///
/// ```
/// use l4kde::run::time_limit;
/// use std::time::Duration;
/// assert_eq!(time_limit(Some(2.5), None), Ok(Some(Duration::from_millis(2500))));
/// assert_eq!(time_limit(Some(1e20), None), Ok(None));
/// assert_eq!(time_limit(Some(f64::INFINITY), Some(10)), Ok(None));
/// assert_eq!(time_limit(None, Some(10)), Ok(None));
/// assert!(time_limit(Some(f64::NAN), None).unwrap_err().contains("NaN"));
/// assert!(time_limit(Some(-1.0), None).is_err());
/// ```
pub fn time_limit(
    seconds: Option<f64>,
    max_iterations: Option<u64>,
) -> Result<Option<Duration>, String> {
    match seconds {
        Some(t) if t.is_nan() => Err("must be a number of seconds, not NaN".into()),
        Some(t) if t <= 0.0 => Err(format!(
            "must be a positive number of seconds (got {t}); give a huge one (or `inf`) for no limit"
        )),
        Some(t) if t > MAX_TIME_LIMIT_S => Ok(None),
        // Finite and at most 1e9 s: always representable.
        Some(t) => Ok(Duration::try_from_secs_f64(t).ok()),
        None if max_iterations.is_some() => Ok(None),
        None => Ok(Some(Duration::from_secs_f64(DEFAULT_TIME_LIMIT_S))),
    }
}

/// A name from the command line, else from the scene, else the default,
/// with where it came from.
fn choose(
    scene: &Scene,
    cli: Option<&str>,
    in_scene: Option<&str>,
    (option, field, default): (&str, &str, &str),
) -> (String, String) {
    match (cli, in_scene) {
        (Some(n), _) => (n.to_string(), option.to_string()),
        (None, Some(n)) => {
            let origin = match scene.line_of(field) {
                Some(l) => format!("{}:{l}: field `{field}`", scene.file()),
                None => format!("{}: field `{field}`", scene.file()),
            };
            (n.to_string(), origin)
        }
        (None, None) => (default.to_string(), "default".to_string()),
    }
}

/// The slices of a selector's spatial index, sized for an arena.
struct IndexBuffers<X> {
    links: Vec<Link>,
    nodes: Vec<KdNode<X>>,
    heap: Vec<HeapItem>,
}

/// The storage of an index's contiguous leaf lists
/// ([`l4kde_core::index::KdIndex::keep_leaf_lists`]): an entry per index
/// node and a slab of twice the capacity's ids (stale copies accumulate
/// until the slab starts over).
struct LeafListBuffers {
    entries: Vec<LeafList>,
    ids: Vec<u32>,
}

/// The storage of a selector's per-slot node data beside its leaf lists
/// ([`IndexedSelector::keep_leaf_data`]): as many entries as the lists'
/// slab has ids.
struct LeafDataBuffers<X> {
    states: Vec<X>,
    prepared: Vec<[f32; 4]>,
    costs: Vec<f32>,
}

impl<X: l4kde_core::system::Vector> LeafDataBuffers<X> {
    fn for_lists(lists: &LeafListBuffers) -> Result<Self, RunError> {
        let n = lists.ids.len();
        Ok(LeafDataBuffers {
            states: try_vec(X::ZERO, n, "leaf data states")?,
            prepared: try_vec([0.0; 4], n, "leaf data prepared quantities")?,
            costs: try_vec(0.0, n, "leaf data costs")?,
        })
    }

    fn storage(&mut self) -> LeafDataStorage<'_, X> {
        LeafDataStorage {
            states: &mut self.states,
            prepared: &mut self.prepared,
            costs: &mut self.costs,
        }
    }
}

impl LeafListBuffers {
    fn with_bucket<X: l4kde_core::system::Vector>(
        capacity: usize,
        bucket: usize,
    ) -> Result<LeafListBuffers, RunError> {
        let nodes = IndexStorage::<X>::nodes_for(capacity, bucket);
        Ok(LeafListBuffers {
            entries: try_vec(LeafList::EMPTY, nodes, "leaf list entries")?,
            ids: try_vec(0u32, capacity.saturating_mul(2), "leaf list slots")?,
        })
    }

    fn storage(&mut self) -> LeafListStorage<'_> {
        LeafListStorage {
            entries: &mut self.entries,
            ids: &mut self.ids,
        }
    }
}

/// `n` copies of `value`, or an error naming `what` when the allocator
/// refuses the memory (instead of aborting the process).
fn try_vec<T: Clone>(value: T, n: usize, what: &str) -> Result<Vec<T>, RunError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        RunError::Options(format!(
            "cannot allocate {n} {what} ({} MB): use a smaller --capacity",
            n.saturating_mul(std::mem::size_of::<T>()) >> 20
        ))
    })?;
    v.resize(n, value);
    Ok(v)
}

impl<X: l4kde_core::system::Vector> IndexBuffers<X> {
    fn for_capacity(capacity: usize) -> Result<IndexBuffers<X>, RunError> {
        IndexBuffers::with_bucket(capacity, DEFAULT_BUCKET)
    }

    fn with_bucket(capacity: usize, bucket: usize) -> Result<IndexBuffers<X>, RunError> {
        let nodes = IndexStorage::<X>::nodes_for(capacity, bucket);
        Ok(IndexBuffers {
            links: try_vec(Link::EMPTY, capacity, "index links")?,
            nodes: try_vec(KdNode::EMPTY, nodes, "index cells")?,
            heap: try_vec(
                HeapItem::EMPTY,
                nodes.saturating_add(256),
                "search heap slots",
            )?,
        })
    }

    fn storage(&mut self) -> IndexStorage<'_, X> {
        IndexStorage {
            links: &mut self.links,
            nodes: &mut self.nodes,
            heap: &mut self.heap,
        }
    }
}

/// SST's witness slots and the kd-tree storage over them, sized for an arena.
struct WitnessBuffers<X> {
    slots: Vec<Witness<X>>,
    index: IndexBuffers<X>,
}

impl<X: l4kde_core::system::Vector> WitnessBuffers<X> {
    fn for_capacity(capacity: usize) -> Result<WitnessBuffers<X>, RunError> {
        Ok(WitnessBuffers {
            slots: try_vec(Witness::EMPTY, capacity, "witness slots")?,
            index: IndexBuffers::with_bucket(capacity, WITNESS_BUCKET)?,
        })
    }

    fn parts(&mut self) -> (&mut [Witness<X>], IndexStorage<'_, X>) {
        (&mut self.slots, self.index.storage())
    }
}

fn witness_index_error(e: l4kde_core::index::IndexError) -> RunError {
    RunError::Options(format!("cannot build the witness index: {e}"))
}

/// Picks the selector by name: an indexed selector around the scorer.
fn with_selector<S: ShellSystem>(
    problem: &Problem<'_, S>,
    ctx: &mut Ctx<'_>,
) -> Result<PlanOutcome, RunError> {
    let sys = problem.system();
    let index_error = |e| RunError::Options(format!("cannot build the node index: {e}"));
    match ctx.selector.as_str() {
        "euclidean" => {
            let mut buffers = IndexBuffers::<S::State>::for_capacity(ctx.options.capacity)?;
            let mut sel = IndexedSelector::new(sys, EuclideanScorer, buffers.storage())
                .map_err(index_error)?;
            with_planner(problem, &mut sel, ctx)
        }
        "learned" => {
            let bytes;
            let mlp = match &ctx.options.weights {
                Some(path) => {
                    bytes = std::fs::read(path).map_err(|e| RunError::Selector {
                        origin: format!("--weights {}", path.display()),
                        message: format!("cannot read the weights file: {e}"),
                    })?;
                    Mlp::parse(&bytes, S::NAME).map_err(|e| RunError::Selector {
                        origin: format!("--weights {}", path.display()),
                        message: format!("not a usable `{}` network: {e}", S::NAME),
                    })?
                }
                None => match S::embedded_network() {
                    Some(Ok(mlp)) => mlp,
                    Some(Err(e)) => {
                        return Err(ctx.selector_error(format!(
                            "the compiled-in `{}` network is unusable: {e}",
                            S::NAME
                        )))
                    }
                    None => {
                        return Err(ctx.selector_error(format!(
                            "this build has no compiled-in network for system `{}`; \
                             pass one with --weights FILE",
                            S::NAME
                        )))
                    }
                },
            };
            ctx.network = Some(network_id(&mlp));
            let mut scorer = LearnedScorer::new::<S>(mlp).map_err(|e| {
                ctx.selector_error(format!("the network does not fit `{}`: {e}", S::NAME))
            })?;
            let excess = ctx
                .options
                .excess_weight
                .unwrap_or(match ctx.options.weights {
                    Some(_) => 1.0,
                    None => S::embedded_excess_weight(),
                });
            scorer
                .set_excess_weight(excess)
                .map_err(|e| RunError::Selector {
                    origin: "--excess-weight".to_string(),
                    message: e.to_string(),
                })?;
            ctx.excess_weight = Some(excess);
            match S::exact() {
                Some(judge) => with_bounded(problem, scorer, judge, ctx),
                None => {
                    let judge = scorer.clone();
                    with_bounded(problem, scorer, judge, ctx)
                }
            }
        }
        "exact" => {
            let (Some(scorer), Some(judge)) = (S::exact(), S::exact()) else {
                return Err(ctx.selector_error(format!(
                    "system `{}` has no exact obstacle-free cost (only `dubins` has)",
                    S::NAME
                )));
            };
            with_bounded(problem, scorer, judge, ctx)
        }
        "bound" => match S::exact() {
            Some(judge) => with_bounded(problem, BoundScorer, judge, ctx),
            None => with_bounded(problem, BoundScorer, BoundScorer, ctx),
        },
        other => Err(RunError::UnknownSelector {
            name: other.to_string(),
            origin: ctx.selector_origin.clone(),
        }),
    }
}

/// The learned, exact or bound selector around `scorer`: exact, in approximate
/// mode ([`PlanOptions::candidates`]), or shadowed by an approximate copy
/// that `judge` prices ([`PlanOptions::shadow_candidates`]).
fn with_bounded<S, Sc, J>(
    problem: &Problem<'_, S>,
    scorer: Sc,
    judge: J,
    ctx: &mut Ctx<'_>,
) -> Result<PlanOutcome, RunError>
where
    S: ShellSystem,
    Sc: TransitionScorer<S> + Clone,
    J: TransitionScorer<S>,
{
    let sys = problem.system();
    let capacity = ctx.options.capacity;
    let index_error = |e| RunError::Options(format!("cannot build the node index: {e}"));
    let bucket = prepared_bucket();
    let mut buffers = IndexBuffers::<S::State>::with_bucket(capacity, bucket)?;
    let mut lists = LeafListBuffers::with_bucket::<S::State>(capacity, bucket)?;
    let mut prepared = vec![[0.0; 4]; capacity];
    let mut sel = IndexedSelector::with_prepared(sys, scorer, buffers.storage(), &mut prepared)
        .map_err(index_error)?;
    let mut leaf_data = LeafDataBuffers::<S::State>::for_lists(&lists)?;
    sel.index_mut().keep_leaf_lists(lists.storage());
    sel.keep_leaf_data(leaf_data.storage())
        .map_err(index_error)?;
    sel.approximate(ctx.options.approximation);
    let Some(mode) = ctx.options.shadow else {
        return with_planner(problem, &mut sel, ctx);
    };
    let mut shadow_buffers = IndexBuffers::<S::State>::with_bucket(capacity, bucket)?;
    let mut shadow_lists = LeafListBuffers::with_bucket::<S::State>(capacity, bucket)?;
    let mut shadow_prepared = vec![[0.0; 4]; capacity];
    let mut shadow = IndexedSelector::with_prepared(
        sys,
        sel.scorer.clone(),
        shadow_buffers.storage(),
        &mut shadow_prepared,
    )
    .map_err(index_error)?;
    let mut shadow_data = LeafDataBuffers::<S::State>::for_lists(&shadow_lists)?;
    shadow.index_mut().keep_leaf_lists(shadow_lists.storage());
    shadow
        .keep_leaf_data(shadow_data.storage())
        .map_err(index_error)?;
    shadow.approximate(mode);
    let mut shadowed = Shadow::new(sel, shadow, judge);
    let mut outcome = with_planner(problem, &mut shadowed, ctx)?;
    let st = shadowed.stats;
    outcome.result.selection.agreement = Some(AgreementReport {
        mode: approximation_name(mode),
        queries: st.queries,
        same_node: st.same_node,
        agreement: st.agreement(),
        mean_value_ratio: (st.priced > 0).then(|| st.mean_ratio()),
        max_value_ratio: (st.priced > 0).then(|| f64::from(st.ratio_max)),
        worse: st.worse,
        judge: shadowed.judge.name().to_string(),
    });
    Ok(outcome)
}

/// The command-line spelling of an approximation mode.
pub fn approximation_name(mode: Approximation) -> String {
    match mode {
        Approximation::Exact => "exact".into(),
        Approximation::LowestBounds(k) => format!("bounds:{k}"),
        Approximation::NearestMetric(k) => format!("nearest:{k}"),
        Approximation::Within(p) => format!("within:{p}%"),
    }
}

/// Picks the planner by name.
fn with_planner<S: ShellSystem, Sel: NodeSelector<S>>(
    problem: &Problem<'_, S>,
    selector: &mut Sel,
    ctx: &mut Ctx<'_>,
) -> Result<PlanOutcome, RunError> {
    let capacity = ctx.options.capacity;
    match ctx.planner.as_str() {
        "rrt" => {
            let p = ctx.planner_params(RrtParams::default(), check_rrt)?;
            execute(problem, Rrt::new(p), selector, ctx)
        }
        "anytime-rrt" => {
            let p = ctx.planner_params(AnytimeRrtParams::default(), check_anytime_rrt)?;
            execute(problem, AnytimeRrt::new(p), selector, ctx)
        }
        "ao-rrt" => {
            let p = ctx.planner_params(AoRrtParams::default(), check_ao_rrt)?;
            execute(problem, AoRrt::new(p), selector, ctx)
        }
        "sst" => {
            let p = ctx.planner_params(SstParams::for_selector(problem, selector), check_sst)?;
            let mut w = WitnessBuffers::for_capacity(capacity)?;
            let (slots, index) = w.parts();
            let sst = Sst::indexed(p, slots, index, Metric::of(problem.system()))
                .map_err(witness_index_error)?;
            execute(problem, sst, selector, ctx)
        }
        "sst-star" => {
            let p = ctx.planner_params(
                SstStarParams::for_selector(problem, selector),
                check_sst_star,
            )?;
            let mut w = WitnessBuffers::for_capacity(capacity)?;
            let (slots, index) = w.parts();
            let sst = SstStar::indexed(p, slots, index, Metric::of(problem.system()))
                .map_err(witness_index_error)?;
            execute(problem, sst, selector, ctx)
        }
        "ao-est" => {
            AoEst::<S::State, S::Control>::check_selector::<S, Sel>(selector)
                .map_err(|e| ctx.selector_error(e.to_string()))?;
            let p = ctx.planner_params(AoEstParams::default(), check_ao_est)?;
            let mut counts = vec![0u32; AO_EST_COUNTS];
            let mut cache = vec![EstCandidate::EMPTY; AO_EST_CACHE];
            execute(
                problem,
                AoEst::new(p, &mut counts, &mut cache),
                selector,
                ctx,
            )
        }
        other => Err(RunError::UnknownPlanner {
            name: other.to_string(),
            origin: ctx.planner_origin.clone(),
        }),
    }
}

/// The name a report gives a status.
pub fn status_name(status: Status) -> &'static str {
    match status {
        Status::Solved => "solved",
        Status::Stopped => "stopped",
        Status::TreeFull => "tree_full",
        Status::Unsupported => "unsupported",
        _ => "unknown",
    }
}

/// Runs the chosen planner and selector on the problem.
fn execute<S: ShellSystem, P: Planner<S>, Sel: NodeSelector<S>>(
    problem: &Problem<'_, S>,
    mut planner: P,
    selector: &mut Sel,
    ctx: &mut Ctx<'_>,
) -> Result<PlanOutcome, RunError> {
    let options = ctx.options;
    let pairs = TreePairs {
        ancestors: options.record_ancestors,
    };
    if let Some(path) = options.record_transitions.as_ref().filter(|_| !S::RECORDS) {
        // Refused before planning: nothing could be kept of the run.
        return Err(RunError::Record(format!(
            "--record-transitions {}: datasets have no row format for system `{}`",
            path.display(),
            S::NAME
        )));
    }
    let mut slots = Vec::new();
    slots.try_reserve_exact(options.capacity).map_err(|_| {
        RunError::Options(format!("cannot allocate {} tree nodes", options.capacity))
    })?;
    slots.resize(options.capacity, Node::<S::State, S::Control>::EMPTY);
    let mut tree = Tree::new(&mut slots);
    let mut rng = Rng::seed(options.seed);

    let mut clock = Clock::start(ctx.time_limit, options.max_iterations)
        .stop_at_first_solution(options.first_solution);
    let report = planner.solve(problem, &mut tree, selector, &mut rng, &mut clock);
    let elapsed = clock.elapsed().as_secs_f64();
    if report.status == Status::Unsupported {
        return Err(ctx.selector_error(format!(
            "planner `{}` cannot run with this selector on system `{}`",
            planner.name(),
            S::NAME
        )));
    }

    let recorded = match &options.record_transitions {
        Some(path) => Some(problem.system().record(path, &tree, pairs).map_err(|e| {
            RunError::Record(format!("--record-transitions {}: {e:#}", path.display()))
        })?),
        None => None,
    };

    let path = report
        .solution
        .map(|goal| path_entries(&tree, goal))
        .unwrap_or_default();
    let time_to_solution_s = report
        .solved()
        .then(|| clock.improvements.first().map_or(elapsed, |i| i.time_s));
    let picture = options
        .picture
        .then(|| Picture::new(problem, &tree, report.solution));
    let result = PlanResult {
        scene: ctx.scene.file().to_string(),
        system: S::NAME.to_string(),
        planner: planner.name().to_string(),
        selector: selector.name().to_string(),
        seed: options.seed,
        status: status_name(report.status).to_string(),
        solved: report.solved(),
        time_to_solution_s,
        first_solution_iteration: report.first_solution_iteration,
        cost: report.cost,
        iterations: report.iterations,
        tree_nodes: tree.len(),
        digest: digest_hex(tree_digest(&tree)),
        elapsed_s: elapsed,
        iterations_per_s: if elapsed > 0.0 {
            report.iterations as f64 / elapsed
        } else {
            0.0
        },
        params: ctx.scene.system().params(),
        planner_params: std::mem::take(&mut ctx.planner_params),
        propagation: *problem.propagation(),
        limits: Limits {
            time_limit_s: ctx.time_limit.map(|t| t.as_secs_f64()),
            max_iterations: options.max_iterations,
            first_solution: options.first_solution,
            capacity: options.capacity,
        },
        improvements: std::mem::take(&mut clock.improvements),
        progress: std::mem::take(&mut clock.progress),
        selection: {
            let st = selector.stats();
            SelectionReport {
                queries: st.queries,
                scored: st.scored,
                scored_per_query: if st.queries > 0 {
                    st.scored as f64 / st.queries as f64
                } else {
                    0.0
                },
                agreement: None,
                excess_weight: ctx.excess_weight,
                network: ctx.network.clone(),
            }
        },
        path,
    };
    Ok(PlanOutcome {
        result,
        picture,
        recorded,
    })
}

/// The path root → `goal` as report entries.
fn path_entries<X: l4kde_core::system::Vector, U: l4kde_core::system::Vector>(
    tree: &Tree<'_, X, U>,
    goal: NodeId,
) -> Vec<PathEntry> {
    let mut ids: Vec<NodeId> = tree.ancestors(goal).collect();
    ids.reverse();
    ids.iter()
        .filter_map(|&id| tree.get(id))
        .map(|n| {
            let root = n.parent().is_none();
            PathEntry {
                state: n.state.as_ref().to_vec(),
                control: (!root).then(|| n.control.as_ref().to_vec()),
                duration: if root { 0.0 } else { n.duration },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn progress(iterations: u64) -> Progress {
        Progress {
            iterations,
            nodes: 1,
            best_cost: None,
        }
    }

    #[test]
    fn the_clock_stops_at_either_limit() {
        let mut c = Clock::start(None, Some(10));
        assert!(!c.should_stop(&progress(9)));
        assert!(c.should_stop(&progress(10)));
        let mut c = Clock::start(Some(Duration::ZERO), None);
        assert!(
            c.should_stop(&progress(0)),
            "an elapsed budget stops at once"
        );
        let mut c = Clock::start(None, Some(10)).stop_at_first_solution(true);
        let solved = Progress {
            best_cost: Some(1.0),
            ..progress(3)
        };
        assert!(c.should_stop(&solved));
        let mut c = Clock::start(None, None);
        assert!(!c.should_stop(&progress(u64::MAX)));
        assert!(!c.should_stop(&solved), "anytime planners go on by default");
        c.improved(&Progress {
            best_cost: Some(3.0),
            ..progress(5)
        });
        assert_eq!(c.improvements.len(), 1);
        assert_eq!(
            (c.improvements[0].iteration, c.improvements[0].cost),
            (5, 3.0)
        );
    }

    #[test]
    fn unknown_names_say_where_they_came_from() {
        let text = "system = \"dubins\"\n[world]\nmin = [0, 0]\nmax = [10, 10]\n[start]\nstate = [1, 1, 0]\n[goal]\nposition = [9, 9]\nradius = 0.5\n[planner]\nselector = \"magic\"\n";
        let scene = Scene::parse(text, "s.toml").unwrap();
        let e = plan(&scene, &PlanOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.toml:11: field `planner.selector`: unknown selector `magic`; known: euclidean, learned, exact, bound"
        );
        let options = PlanOptions {
            planner: Some("prm".into()),
            selector: Some("euclidean".into()),
            max_iterations: Some(1),
            ..PlanOptions::default()
        };
        let e = plan(&scene, &options).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--planner: unknown planner `prm`; known: rrt, anytime-rrt, ao-rrt, sst, sst-star, ao-est"
        );
    }

    #[test]
    fn a_time_limit_ends_an_unsolvable_run() {
        // The goal is walled in: only the clock can end this run.
        let text = "system = \"dubins\"\n[world]\nmin = [0, 0]\nmax = [10, 10]\nobstacles = [\n{ rect = { min = [7, 7], max = [10, 7.5] } },\n{ rect = { min = [7, 7], max = [7.5, 10] } },\n]\n[start]\nstate = [1, 1, 0]\n[goal]\nposition = [9, 9]\nradius = 0.5\n";
        let scene = Scene::parse(text, "s.toml").unwrap();
        let options = PlanOptions {
            time_limit_s: Some(0.2),
            capacity: 1_000_000,
            ..PlanOptions::default()
        };
        let r = plan(&scene, &options).unwrap().result;
        assert_eq!(r.status, "stopped");
        assert!(!r.solved && r.time_to_solution_s.is_none() && r.path.is_empty());
        assert_eq!(r.limits.time_limit_s, Some(0.2));
        assert!(r.elapsed_s >= 0.2, "stopped by the clock, not earlier");
    }
}
