//! `l4kde evaluate`: how good a transition-cost network is, measured two ways
//! against the exact cost.
//!
//! 1. **Held-out pairs**: a fresh dataset drawn with the training
//!    distribution ([`PairSampling`](crate::dataset::PairSampling)) under a
//!    seed of its own. The int8 network's prediction, clamped from below by
//!    [`System::time_lower_bound`] exactly as the planner's
//!    [`LearnedScorer`] does, is compared with the exact Dubins time: MAE,
//!    R², Spearman. When the float network is at hand, the int8 network is
//!    also compared with it (largest and mean absolute difference, Spearman).
//! 2. **Real planner queries**: RRT (baseline selector, full scan) grows
//!    trees on a scene; at several tree states (iteration counts) a number
//!    of random samples is drawn as the planner draws them, every live node
//!    is scored by the Euclidean baseline, by the learned scorer and by the
//!    exact Dubins time ([`ExactDubinsScorer`]), and each selector's choice
//!    is compared with the node of lowest exact cost.
//!    `selection_agreement` is the fraction of queries in which a selector's
//!    node has the lowest exact cost (ties within 10⁻⁴ relative count as
//!    agreement); `selection_regret` the mean ratio of the chosen node's
//!    exact cost to the lowest one (1 is perfect). The same node–sample
//!    pairs also give the learned scorer's MAE, R² and Spearman, overall and
//!    (mean) per query, where ranking is what decides the choice.
//!
//! Everything is deterministic for the options (trees are grown in
//! parallel, one seeded generator each, and gathered in order).

use crate::dataset::{generate_dubins, DatasetOptions, Labeled};
use crate::mlp::FloatMlp;
use crate::plot::register_font;
use crate::quantise::{agreement, feature_vec, spearman, Agreement};
use crate::scene::{Scene, SceneProblem};
use crate::train::{featurize, quality, Quality};
use anyhow::{bail, Context};
use l4kde_core::nn::features::Featurize;
use l4kde_core::nn::Mlp;
use l4kde_core::plan::rrt::Rrt;
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::{EuclideanScan, EuclideanScorer};
use l4kde_core::select::exact::ExactDubinsScorer;
use l4kde_core::select::learned::LearnedScorer;
use l4kde_core::select::TransitionScorer;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::System;
use l4kde_core::tree::{Node, Tree};
use ndarray::Array1;
use plotters::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Held-out pairs shown in the scatter plot (at most).
pub const SCATTER_POINTS: usize = 4000;

/// Relative tolerance within which a node's exact cost counts as the lowest.
pub const TIE_TOLERANCE: f32 = 1e-4;

/// Options of `l4kde evaluate`.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluateOptions {
    /// The system (`"dubins"`).
    pub system: String,
    /// The weights file; `None`: the network compiled into core.
    pub weights: Option<PathBuf>,
    /// The float network; `None`: `<weights stem>.float.json` (or
    /// `weights/dubins.float.json` for the embedded network) when it exists.
    pub float: Option<PathBuf>,
    /// Held-out pairs.
    pub pairs: usize,
    /// Scene the planner trees grow on.
    pub scene: PathBuf,
    /// Trees grown (seeds `seed`, `seed + 1`, ...).
    pub trees: usize,
    /// Tree states measured: RRT iteration counts (a tree that solves its
    /// problem earlier is measured as it is then).
    pub checkpoints: Vec<u64>,
    /// Random samples (queries) per tree state.
    pub queries: usize,
    /// Seed of the held-out pairs and of the first tree.
    pub seed: u64,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for EvaluateOptions {
    fn default() -> Self {
        EvaluateOptions {
            system: "dubins".into(),
            weights: None,
            float: None,
            pairs: 20_000,
            scene: PathBuf::from("std-shell/scenes/dubins_forest.toml"),
            trees: 8,
            checkpoints: vec![300, 1000, 3000, 10_000],
            queries: 50,
            seed: 1000,
            progress: false,
        }
    }
}

/// The network evaluated.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NetworkInfo {
    /// Where it came from (a file, or `embedded`).
    pub source: String,
    /// Its checksum.
    pub checksum: u64,
    /// Its feature kind.
    pub features: String,
    /// Layer widths, first hidden to output.
    pub widths: Vec<usize>,
    /// The float network compared with, if any.
    pub float: Option<String>,
}

/// Results on held-out pairs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HeldOut {
    /// Seed of the pairs.
    pub seed: u64,
    /// Mean exact cost (s).
    pub mean_cost: f32,
    /// The int8 network clamped to the lower bound (what the planner uses).
    pub int8: Quality,
    /// The float network (unclamped), when given.
    pub float: Option<Quality>,
    /// The int8 network against the float one, when given.
    pub int8_vs_float: Option<Agreement>,
}

/// A number per selector.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PerSelector {
    /// The Euclidean baseline (the system's weighted metric).
    pub euclidean: f64,
    /// The learned scorer (the int8 network, clamped to the lower bound).
    pub learned: f64,
    /// The float network, clamped the same way (when given): how much the
    /// int8 quantisation costs.
    pub learned_f32: Option<f64>,
}

/// Results on real planner queries.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlannerQueries {
    /// The scene.
    pub scene: String,
    /// Trees grown.
    pub trees: usize,
    /// Iteration counts measured.
    pub checkpoints: Vec<u64>,
    /// Mean node count at each checkpoint.
    pub mean_nodes: Vec<f64>,
    /// Queries (samples) compared.
    pub queries: usize,
    /// Node–sample pairs scored.
    pub node_pairs: usize,
    /// Fraction of queries in which the selector's node has the lowest exact cost.
    pub selection_agreement: PerSelector,
    /// Mean exact cost of the chosen node over the lowest exact cost.
    pub selection_regret: PerSelector,
    /// `selection_agreement.learned / selection_agreement.euclidean`.
    pub agreement_ratio: f64,
    /// The learned scorer against the exact cost over all node–sample pairs.
    pub learned: Quality,
    /// Mean over queries of Spearman's correlation across the tree's nodes.
    pub per_query_spearman: PerSelector,
}

/// What `l4kde evaluate` measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvaluateReport {
    /// The network.
    pub network: NetworkInfo,
    /// Held-out pairs.
    pub held_out: HeldOut,
    /// Planner queries.
    pub planner: PlannerQueries,
    /// `(true, predicted)` costs of held-out pairs for the scatter plot.
    #[serde(skip)]
    pub scatter_held_out: Vec<(f32, f32)>,
    /// `(true, predicted)` costs of planner node–sample pairs for the scatter plot.
    #[serde(skip)]
    pub scatter_planner: Vec<(f32, f32)>,
}

/// The weights bytes: a file's, or the embedded network's.
fn weight_bytes(
    opts: &EvaluateOptions,
) -> anyhow::Result<(std::borrow::Cow<'static, [u8]>, String)> {
    if let Some(p) = &opts.weights {
        let b = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
        return Ok((b.into(), p.display().to_string()));
    }
    #[cfg(feature = "embedded-weights")]
    {
        Ok((
            l4kde_core::nn::embedded::DUBINS_WEIGHTS.into(),
            "embedded".to_string(),
        ))
    }
    #[cfg(not(feature = "embedded-weights"))]
    {
        bail!("this build has no embedded network: pass --weights FILE")
    }
}

/// The float network file to compare with, if any.
fn float_path(opts: &EvaluateOptions) -> Option<PathBuf> {
    float_path_for(
        opts.float.as_deref(),
        opts.weights.as_deref(),
        DubinsCar::NAME,
    )
}

/// The float network to compare a `system` network with: `float` if given,
/// else `STEM.float.json` beside the weights file `weights`, else (for the
/// embedded network) `weights/SYSTEM.float.json`; a guessed file only if
/// it exists.
pub(crate) fn float_path_for(
    float: Option<&Path>,
    weights: Option<&Path>,
    system: &str,
) -> Option<PathBuf> {
    if let Some(p) = float {
        return Some(p.to_path_buf());
    }
    let guess = match weights {
        Some(w) => {
            let stem = w.file_stem()?.to_string_lossy().to_string();
            w.with_file_name(format!("{stem}.float.json"))
        }
        None => PathBuf::from(format!("weights/{system}.float.json")),
    };
    guess.exists().then_some(guess)
}

/// Reads the float network at `path`, refusing one whose features are not
/// `mlp`'s.
pub(crate) fn load_float(path: &Path, mlp: &Mlp<'_>) -> anyhow::Result<FloatMlp> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let f: FloatMlp = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a float network", path.display()))?;
    if f.features != mlp.features().name() || f.input_dim() != mlp.input_dim() {
        bail!(
            "{}: its features ({}, {} inputs) are not the weights' ({}, {})",
            path.display(),
            f.features,
            f.input_dim(),
            mlp.features().name(),
            mlp.input_dim()
        );
    }
    Ok(f)
}

/// Most held-out pairs `l4kde evaluate --pairs` may ask for.
pub const MAX_PAIRS: usize = 10_000_000;
/// Most planner trees `l4kde evaluate --trees` may ask for.
pub const MAX_TREES: usize = 10_000;

/// Measures a network (see the module docs).
pub fn evaluate(opts: &EvaluateOptions) -> anyhow::Result<EvaluateReport> {
    if opts.system != DubinsCar::NAME {
        bail!(
            "evaluate needs exact costs: only `dubins` has them, got `{}`",
            opts.system
        );
    }
    if opts.pairs < 2 || opts.trees == 0 || opts.queries == 0 || opts.checkpoints.is_empty() {
        bail!("evaluate needs at least 2 pairs, 1 tree, 1 query and 1 checkpoint");
    }
    if opts.pairs > MAX_PAIRS || opts.trees > MAX_TREES {
        bail!(
            "evaluate takes at most {MAX_PAIRS} pairs and {MAX_TREES} trees (got {} and {})",
            opts.pairs,
            opts.trees
        );
    }
    let (bytes, source) = weight_bytes(opts)?;
    let mlp = Mlp::parse(&bytes, DubinsCar::NAME).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    let float_file = float_path(opts);
    let float = float_file
        .as_deref()
        .map(|p| load_float(p, &mlp))
        .transpose()?;
    let network = NetworkInfo {
        source,
        checksum: mlp.checksum(),
        features: mlp.features().name().to_string(),
        widths: mlp
            .layers()
            .iter()
            .map(|l| usize::from(l.outputs))
            .collect(),
        float: float_file.map(|p| p.display().to_string()),
    };
    let (held_out, scatter_held_out) = held_out(opts, &mlp, float.as_ref())?;
    let (planner, scatter_planner) = planner_queries(opts, &mlp, float.as_ref())?;
    Ok(EvaluateReport {
        network,
        held_out,
        planner,
        scatter_held_out,
        scatter_planner,
    })
}

fn held_out(
    opts: &EvaluateOptions,
    mlp: &Mlp<'_>,
    float: Option<&FloatMlp>,
) -> anyhow::Result<(HeldOut, Vec<(f32, f32)>)> {
    let dopts = DatasetOptions {
        samples: opts.pairs,
        seed: opts.seed,
        ..DatasetOptions::default()
    };
    let pb = crate::dataset::progress_bar(opts.pairs as u64, opts.progress, "held-out");
    let (table, _) = generate_dubins(&dopts, &pb)?;
    pb.finish_and_clear();
    let kind = mlp.features();
    let data = featurize::<DubinsCar>(&table, kind)?;
    let truth: Array1<f32> = data.targets().clone();
    let rows: Vec<Vec<f32>> = data.records().outer_iter().map(|r| r.to_vec()).collect();
    let mut int8 = Vec::with_capacity(rows.len());
    for (i, x) in rows.iter().enumerate() {
        let (car, a, b) = DubinsCar::from_row(&table.row(i)[..7])?;
        let p = mlp.predict(&feature_vec(x));
        int8.push(p.max(car.time_lower_bound(&a, &b)));
    }
    let int8 = Array1::from(int8);
    let q_int8 = quality(&int8, &truth)?;
    let (q_float, agree) = float_quality(float, mlp, &rows, &truth)?;
    let step = (truth.len() / SCATTER_POINTS).max(1);
    let scatter = (0..truth.len())
        .step_by(step)
        .map(|i| (truth[i], int8[i]))
        .collect();
    Ok((
        HeldOut {
            seed: opts.seed,
            mean_cost: truth.mean().unwrap_or(0.0),
            int8: q_int8,
            float: q_float,
            int8_vs_float: agree,
        },
        scatter,
    ))
}

/// The float network's quality against `truth` on the feature rows
/// `rows`, and the int8 network's agreement with it; both `None` without
/// a float network.
pub(crate) fn float_quality(
    float: Option<&FloatMlp>,
    mlp: &Mlp<'_>,
    rows: &[Vec<f32>],
    truth: &Array1<f32>,
) -> anyhow::Result<(Option<Quality>, Option<Agreement>)> {
    Ok(match float {
        Some(f) => {
            let pred: Array1<f32> = rows.iter().map(|x| f.predict(x)).collect();
            (Some(quality(&pred, truth)?), Some(agreement(f, mlp, rows)))
        }
        None => (None, None),
    })
}

/// One query's outcome.
struct QueryResult {
    euclidean_agrees: bool,
    learned_agrees: bool,
    float_agrees: bool,
    euclidean_regret: f64,
    learned_regret: f64,
    float_regret: f64,
    euclidean_spearman: f64,
    learned_spearman: f64,
    float_spearman: f64,
    /// `(exact, learned)` of every node.
    pairs: Vec<(f32, f32)>,
}

/// Scores every node toward `target` and compares the choices.
fn compare_query(
    car: &DubinsCar,
    states: &[[f32; 3]],
    target: &[f32; 3],
    learned: &mut LearnedScorer<'_>,
    float: Option<&FloatMlp>,
) -> QueryResult {
    let n = states.len();
    let mut exact = vec![0.0f32; n];
    let mut eucl = vec![0.0f32; n];
    let mut pred = vec![0.0f32; n];
    ExactDubinsScorer::default().score_batch(car, states, target, &mut exact);
    EuclideanScorer.score_batch(car, states, target, &mut eucl);
    TransitionScorer::<DubinsCar>::score_batch(learned, car, states, target, &mut pred);
    let kind = learned.mlp().features();
    let mut fpred = vec![0.0f32; if float.is_some() { n } else { 0 }];
    if let Some(f) = float {
        let mut x = vec![0.0f32; f.input_dim()];
        for (o, s) in fpred.iter_mut().zip(states) {
            car.features(kind, s, target, &mut x);
            *o = f.predict(&x).max(car.time_lower_bound(s, target));
        }
    }
    let argmin = |v: &[f32]| {
        v.iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i)
    };
    let best = exact[argmin(&exact)];
    let agrees = |i: usize| exact[i] <= best + TIE_TOLERANCE * (1.0 + best);
    let regret = |i: usize| {
        if best > 0.0 {
            f64::from(exact[i]) / f64::from(best)
        } else if exact[i] > 0.0 {
            f64::INFINITY
        } else {
            1.0
        }
    };
    let (e, l) = (argmin(&eucl), argmin(&pred));
    let fl = if fpred.is_empty() { l } else { argmin(&fpred) };
    let wide = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    let ex = wide(&exact);
    QueryResult {
        euclidean_agrees: agrees(e),
        learned_agrees: agrees(l),
        float_agrees: agrees(fl),
        euclidean_regret: regret(e),
        learned_regret: regret(l),
        float_regret: regret(fl),
        euclidean_spearman: spearman(&ex, &wide(&eucl)),
        learned_spearman: spearman(&ex, &wide(&pred)),
        float_spearman: if fpred.is_empty() {
            0.0
        } else {
            spearman(&ex, &wide(&fpred))
        },
        pairs: exact.into_iter().zip(pred).collect(),
    }
}

fn planner_queries(
    opts: &EvaluateOptions,
    mlp: &Mlp<'_>,
    float: Option<&FloatMlp>,
) -> anyhow::Result<(PlannerQueries, Vec<(f32, f32)>)> {
    let scene = Scene::load(&opts.scene).map_err(|e| anyhow::anyhow!("{e}"))?;
    let SceneProblem::Dubins(problem) = scene.problem().map_err(|e| anyhow::anyhow!("{e}"))? else {
        anyhow::bail!(
            "{}: the planner-query evaluation needs a Dubins scene (system = \"dubins\")",
            opts.scene.display()
        );
    };
    // Each worker clones the scorer (it counts its evaluations).
    let scorer =
        LearnedScorer::new::<DubinsCar>(mlp.clone()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut checkpoints = opts.checkpoints.clone();
    checkpoints.sort_unstable();
    checkpoints.dedup();
    let capacity = checkpoints.last().copied().unwrap_or(1) as usize + 2;
    let pb = crate::dataset::progress_bar(opts.trees as u64, opts.progress, "trees");
    let per_tree: Vec<(Vec<usize>, Vec<QueryResult>)> = (0..opts.trees)
        .into_par_iter()
        .map(|t| {
            let seed = opts.seed.wrapping_add(t as u64);
            let mut learned = scorer.clone();
            let mut slots = vec![Node::EMPTY; capacity];
            let mut nodes = Vec::new();
            let mut results = Vec::new();
            let car = problem.system();
            for (k, &iters) in checkpoints.iter().enumerate() {
                let mut tree = Tree::new(&mut slots);
                // The same seed regrows the same tree, so each checkpoint
                // extends the previous one.
                let mut rng = Rng::seed(seed);
                Rrt::default().solve(
                    &problem,
                    &mut tree,
                    &mut EuclideanScan::default(),
                    &mut rng,
                    &mut IterationLimit(iters),
                );
                let states: Vec<[f32; 3]> = tree.iter().map(|(_, n)| n.state).collect();
                nodes.push(states.len());
                let mut qrng = Rng::seed(seed ^ (0x5155_4552 + k as u64));
                for _ in 0..opts.queries {
                    let target = problem.sample_target(0.0, &mut qrng);
                    results.push(compare_query(car, &states, &target, &mut learned, float));
                }
            }
            pb.inc(1);
            (nodes, results)
        })
        .collect();
    pb.finish_and_clear();
    let mut mean_nodes = vec![0.0f64; checkpoints.len()];
    let mut all: Vec<&QueryResult> = Vec::new();
    for (nodes, results) in &per_tree {
        for (m, &n) in mean_nodes.iter_mut().zip(nodes) {
            *m += n as f64 / opts.trees as f64;
        }
        all.extend(results);
    }
    let q = all.len() as f64;
    let frac = |f: fn(&QueryResult) -> bool| all.iter().filter(|r| f(r)).count() as f64 / q;
    let mean = |f: fn(&QueryResult) -> f64| all.iter().map(|r| f(r)).sum::<f64>() / q;
    let with_float = |v: f64| float.is_some().then_some(v);
    let agreement = PerSelector {
        euclidean: frac(|r| r.euclidean_agrees),
        learned: frac(|r| r.learned_agrees),
        learned_f32: with_float(frac(|r| r.float_agrees)),
    };
    let pairs: Vec<(f32, f32)> = all.iter().flat_map(|r| r.pairs.iter().copied()).collect();
    let truth: Array1<f32> = pairs.iter().map(|p| p.0).collect();
    let pred: Array1<f32> = pairs.iter().map(|p| p.1).collect();
    let learned = quality(&pred, &truth)?;
    let step = (pairs.len() / SCATTER_POINTS).max(1);
    let scatter = pairs.iter().step_by(step).copied().collect();
    Ok((
        PlannerQueries {
            scene: opts.scene.display().to_string(),
            trees: opts.trees,
            checkpoints,
            mean_nodes,
            queries: all.len(),
            node_pairs: pairs.len(),
            selection_agreement: agreement,
            selection_regret: PerSelector {
                euclidean: mean(|r| r.euclidean_regret),
                learned: mean(|r| r.learned_regret),
                learned_f32: with_float(mean(|r| r.float_regret)),
            },
            agreement_ratio: if agreement.euclidean > 0.0 {
                agreement.learned / agreement.euclidean
            } else {
                f64::INFINITY
            },
            learned,
            per_query_spearman: PerSelector {
                euclidean: mean(|r| r.euclidean_spearman),
                learned: mean(|r| r.learned_spearman),
                learned_f32: with_float(mean(|r| r.float_spearman)),
            },
        },
        scatter,
    ))
}

/// Draws predicted vs true cost (held-out pairs and planner node–sample
/// pairs) with the diagonal, as PNG (written whole or not at all).
pub fn scatter_png(path: &Path, report: &EvaluateReport) -> anyhow::Result<()> {
    register_font();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let all = || {
        report
            .scatter_held_out
            .iter()
            .chain(&report.scatter_planner)
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let hi = all().map(|p| p.0.max(p.1)).fold(1.0f32, f32::max) * 1.03;
    crate::atomic::write_with(path, |tmp| draw_scatter(tmp, path, report, hi))
}

/// Draws the scatter plot into `tmp` (named `path` in errors).
fn draw_scatter(tmp: &Path, path: &Path, report: &EvaluateReport, hi: f32) -> anyhow::Result<()> {
    let root = BitMapBackend::new(tmp, (800, 800)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("plotting {}: {e:?}", path.display());
    root.fill(&WHITE).map_err(e)?;
    let title = format!(
        "{} · {} · held-out MAE {:.3} s, Spearman {:.4}",
        DubinsCar::NAME,
        report.network.features,
        report.held_out.int8.mae,
        report.held_out.int8.spearman
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..hi, 0.0..hi)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("exact Dubins time (s)")
        .y_desc("predicted (int8, clamped) (s)")
        .draw()
        .map_err(e)?;
    let blue = RGBColor(31, 119, 180).mix(0.35);
    let orange = RGBColor(255, 127, 14).mix(0.35);
    chart
        .draw_series(
            report
                .scatter_held_out
                .iter()
                .map(|&(t, p)| Circle::new((t, p), 2, blue.filled())),
        )
        .map_err(e)?
        .label("held-out pairs")
        .legend(move |(x, y)| Circle::new((x, y), 4, blue.filled()));
    chart
        .draw_series(
            report
                .scatter_planner
                .iter()
                .map(|&(t, p)| Circle::new((t, p), 2, orange.filled())),
        )
        .map_err(e)?
        .label("planner tree nodes → samples")
        .legend(move |(x, y)| Circle::new((x, y), 4, orange.filled()));
    chart
        .draw_series(LineSeries::new(
            [(0.0, 0.0), (hi, hi)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?
        .label("predicted = exact")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
