//! The `l4kde` command line. It only parses arguments and calls the
//! library; every error ends the program with a message on stderr and a
//! non-zero exit code.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use l4kde::bench::{self, merge, outputs, BenchOptions, Matrix, Overrides, Shard};
use l4kde::dataset::{self, DatasetOptions, PairSampling};
use l4kde::evaluate::{self, EvaluateOptions};
use l4kde::params::parse_assignment;
use l4kde::run::{self, PlanOptions};
use l4kde::scene::Scene;
use l4kde::train::{self, TrainOptions};
use l4kde_core::nn::features::FeatureKind;
use l4kde_core::select::indexed::Approximation;
use std::path::PathBuf;
use std::process::ExitCode;

/// Most parallel bench runs (`--jobs`).
const MAX_JOBS: usize = 1024;

/// Most ancestors each recorded node is paired with (`--record-ancestors`).
const MAX_RECORD_ANCESTORS: usize = 64;

/// Kinodynamic motion planning with learned tree expansion (L4KDE).
/// `println!` that keeps going when stdout is closed early (`l4kde plan
/// ... | head`): the summary is for a reader, and one who has stopped
/// reading must not turn a finished run into a panic or lose its files.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` with the same behaviour as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

#[derive(Parser)]
#[command(name = "l4kde", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a scene and report (and optionally draw) the result.
    Plan(PlanArgs),
    /// Run a benchmark (the paper's tables and figures) and report it.
    Bench(BenchArgs),
    /// Generate a labelled dataset of transition pairs (CSV with a header).
    Dataset(DatasetArgs),
    /// Train the transition-cost network, quantise it, and write the weights
    /// file, the float network, the golden vectors and the loss curve.
    Train(TrainArgs),
    /// Measure a network: prediction quality on held-out pairs and node
    /// selection on real planner trees, against the exact cost.
    Evaluate(EvaluateArgs),
}

#[derive(clap::Args)]
struct BenchArgs {
    /// The bench file (TOML); see `bench/` for the paper's.
    #[arg(conflicts_with = "quick")]
    matrix: Option<PathBuf>,
    /// Run the shipped quick bench (a smoke test, under two minutes).
    #[arg(long)]
    quick: bool,
    /// Output folder: runs.jsonl, tables, figures, OMPL logs.
    #[arg(long, value_name = "DIR", default_value = "bench-out")]
    out: PathBuf,
    /// Continue OUT/runs.jsonl: skip the runs already in it.
    #[arg(long)]
    resume: bool,
    /// Only remake the tables and figures from OUT/runs.jsonl (with
    /// --merge: from the shards' records).
    #[arg(long, conflicts_with = "resume")]
    report_only: bool,
    /// Make only part K of N of the bench's runs (1-based; every run is in
    /// one part, each part has its share of every configuration). Each
    /// part writes OUT/runs.jsonl like a whole bench (--resume works);
    /// merge the parts with --report-only --merge.
    #[arg(long, value_name = "K/N", conflicts_with = "report_only")]
    shard: Option<Shard>,
    /// With --report-only: merge the records of these shard folders into
    /// OUT/runs.jsonl, refusing records of another bench or a run twice,
    /// then write the tables, figures and OMPL logs of the whole bench.
    #[arg(long, value_name = "DIR", num_args = 1.., requires = "report_only")]
    merge: Vec<PathBuf>,
    /// With --merge: merge even when some runs of the bench are in no shard
    /// folder (the report says so).
    #[arg(long, requires = "merge")]
    allow_partial: bool,
    /// Runs in parallel [default: one per core].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Planners, comma separated (replaces the bench file's).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    planners: Option<Vec<String>>,
    /// Selectors, comma separated (replaces the bench file's).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    selectors: Option<Vec<String>>,
    /// Scenes, comma separated: names of shipped scenes or paths.
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    scenes: Option<Vec<String>>,
    /// Car turn rates Ω, comma separated (replaces the `turn_rate` sweep).
    #[arg(long, value_delimiter = ',', value_name = "VALUES")]
    turn_rates: Option<Vec<f64>>,
    /// Seeds per configuration (1..=N).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Wall-clock budget per run, s.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
    /// Iteration budget per run (deterministic runs).
    #[arg(long, value_name = "N")]
    max_iterations: Option<u64>,
    /// Training loss curve CSV for Figure 5 (as `l4kde train` writes it).
    #[arg(long, value_name = "FILE")]
    loss_curve: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    no_progress: bool,
}

fn bench(args: BenchArgs) -> Result<()> {
    let mut report = outputs::ReportOptions {
        loss_curve: args.loss_curve,
        ..outputs::ReportOptions::default()
    };
    let overrides = Overrides {
        planners: args.planners,
        selectors: args.selectors,
        scenes: args.scenes,
        turn_rates: args.turn_rates,
        seeds: args.seeds,
        time_limit_s: args.time_limit,
        max_iterations: args.max_iterations,
    };
    let given = args.matrix.is_some() || args.quick || overrides != Overrides::default();
    let load = || -> Result<Matrix> {
        let mut matrix = match (&args.matrix, args.quick) {
            (Some(path), _) => Matrix::load(path)?,
            (None, true) => Matrix::quick()?,
            (None, false) => Matrix::command_line(&overrides)?,
        };
        matrix.apply(&overrides)?;
        Ok(matrix)
    };
    if args.report_only {
        if !args.merge.is_empty() {
            if !given {
                anyhow::bail!(
                    "--merge needs the bench the shards ran (its file, or --quick, with the same options) to check their records against"
                );
            }
            let matrix = load()?;
            report.title = matrix.title.clone();
            let m = merge::merge(
                &matrix,
                &merge::MergeOptions {
                    inputs: args.merge,
                    out: args.out.clone(),
                    allow_partial: args.allow_partial,
                },
            )?;
            out!("{}", m.text());
            report.notes.extend(m.note());
        } else if args.matrix.is_some() || args.quick {
            report.title = load()?.title;
        }
        let r = outputs::write_report(&args.out, &report)?;
        print_report(&args.out, &r);
        return Ok(());
    }
    let matrix = load()?;
    report.title = matrix.title.clone();
    if let Some(jobs) = args.jobs.filter(|j| !(1..=MAX_JOBS).contains(j)) {
        anyhow::bail!("--jobs must be in 1..={MAX_JOBS} (got {jobs})");
    }
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let options = BenchOptions {
        out: args.out.clone(),
        resume: args.resume,
        jobs: args.jobs,
        progress: !args.no_progress,
        shard,
    };
    let summary = bench::run(&matrix, &options)?;
    out!("{}", summary.text());
    if shard.count() > 1 {
        // A shard's tables would be a part's; the merge makes the whole's.
        outln!(
            "shard {shard} done; the tables come from merging every shard: l4kde bench BENCH --report-only --out DIR --merge SHARD_DIR..."
        );
    } else {
        let r = outputs::write_report(&args.out, &report)?;
        print_report(&args.out, &r);
    }
    if summary.panicked > 0 {
        anyhow::bail!("{} runs panicked", summary.panicked);
    }
    Ok(())
}

fn print_report(out: &std::path::Path, r: &outputs::Report) {
    outln!();
    out!("{}", r.tables);
    for n in &r.notes {
        outln!("note: {n}");
    }
    outln!(
        "wrote {} files to {} (see report.md)",
        r.files.len(),
        out.display()
    );
}

#[derive(clap::Args)]
struct PlanArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Planner: rrt, anytime-rrt, ao-rrt, sst, sst-star or ao-est
    /// [default: the scene's `[planner] name`, else rrt].
    #[arg(long)]
    planner: Option<String>,
    /// Node selector: euclidean, learned, exact (Dubins only) or bound (the system's
    /// provable time lower bound as the score, no network)
    /// [default: the scene's `[planner] selector`, else euclidean].
    #[arg(long)]
    selector: Option<String>,
    /// A weights file for the learned selector [default: the network compiled in for the system].
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Learned, exact or bound selector only: `exact` search, or approximate: score the K nodes of
    /// smallest lower bound (`bounds:K`) or the K nearest under the Euclidean metric
    /// (`nearest:K`, K ≤ 32) and take the best of them, or stop once no unscored node can
    /// beat the best found by more than P per cent (`within:P%`, a guaranteed bound; SST's
    /// ball stays exact).
    #[arg(long, value_name = "MODE", default_value = "exact", value_parser = run::parse_approximation)]
    approximate: Approximation,
    /// Also ask a copy of the selector in this mode every query and report how often it
    /// picks the run's node and how much worse its pick is (the run is unchanged).
    #[arg(long, value_name = "MODE", value_parser = run::parse_approximation)]
    shadow: Option<Approximation>,
    /// Learned selector only: score the lower bound plus W times the network's prediction
    /// above it (0: the bound alone, 1: the prediction clamped to the bound) [default: the
    /// system's value for its compiled-in network (the trailer 0.1, the others 1); 1 with
    /// --weights].
    #[arg(long, value_name = "W", allow_negative_numbers = true, value_parser = run::parse_excess_weight)]
    excess_weight: Option<f32>,
    /// Seed of the random generator.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Wall-clock budget in seconds [default: 10, or none when --max-iterations is given].
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
    /// Iteration budget (deterministic runs use this instead of a time limit).
    #[arg(long, value_name = "N")]
    max_iterations: Option<u64>,
    /// End at the first solution, even for an anytime planner.
    #[arg(long)]
    first_solution: bool,
    /// Arena capacity in tree nodes.
    #[arg(long, value_name = "N", default_value_t = run::DEFAULT_CAPACITY)]
    capacity: usize,
    /// A planner parameter, e.g. goal_bias=0.1 (repeatable; overrides the scene's `[planner]`).
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// A system parameter, e.g. turn_rate=0.5 (repeatable; overrides the scene's `[params]`).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    sets: Vec<(String, f64)>,
    /// Write the result as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Draw the scene, tree and solution as SVG here.
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
    /// Draw the scene, tree and solution as PNG here.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Picture width in pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = 800)]
    width: u32,
    /// Append the final tree's (start, node, cost-to-come) transitions to this dataset file.
    #[arg(long, value_name = "FILE")]
    record_transitions: Option<PathBuf>,
    /// With --record-transitions, also pair each node with up to N nearest ancestors.
    #[arg(long, value_name = "N", default_value_t = 0)]
    record_ancestors: usize,
}

fn plan(args: PlanArgs) -> Result<()> {
    if args.record_ancestors > MAX_RECORD_ANCESTORS {
        anyhow::bail!(
            "--record-ancestors must be at most {MAX_RECORD_ANCESTORS} (got {})",
            args.record_ancestors
        );
    }
    let scene = Scene::load_with(&args.scene, &args.sets)?;
    let options = PlanOptions {
        planner: args.planner,
        selector: args.selector,
        seed: args.seed,
        time_limit_s: args.time_limit,
        max_iterations: args.max_iterations,
        first_solution: args.first_solution,
        capacity: args.capacity,
        planner_params: args.params,
        picture: args.svg.is_some() || args.png.is_some(),
        weights: args.weights,
        record_transitions: args.record_transitions,
        record_ancestors: args.record_ancestors,
        approximation: args.approximate,
        shadow: args.shadow,
        excess_weight: args.excess_weight,
    };
    for path in [&args.json, &args.svg, &args.png].into_iter().flatten() {
        create_parent(path)?;
    }
    let outcome = run::plan(&scene, &options)?;
    outln!("{}", outcome.result.summary());
    if let (Some(rows), Some(path)) = (outcome.recorded, &options.record_transitions) {
        outln!("recorded {rows} transitions in {}", path.display());
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&outcome.result)?;
        l4kde::atomic::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
        outln!("wrote {}", path.display());
    }
    if let Some(picture) = &outcome.picture {
        if let Some(path) = &args.svg {
            picture
                .write_svg(path, args.width)
                .map_err(anyhow::Error::msg)?;
            outln!("wrote {}", path.display());
        }
        if let Some(path) = &args.png {
            picture
                .write_png(path, args.width)
                .map_err(anyhow::Error::msg)?;
            outln!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// Creates the folder an output file goes into, before the run, so that a
/// path that cannot be written fails at once and `--svg out/plan.svg` works
/// in a fresh checkout.
fn create_parent(path: &std::path::Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display())),
        _ => Ok(()),
    }
}

/// Arguments of `l4kde dataset`.
#[derive(clap::Args)]
struct DatasetArgs {
    /// The system: `dubins`, `trailer`, `double-pendulum` or `pendulum`.
    #[arg(long, default_value = "dubins")]
    system: String,
    /// Where the labels come from: `exact` (the car's closed form),
    /// `planner` (near-optimal obstacle-free lattice searches, any system),
    /// `pose` (the same searches, labelled with the cheapest arrival at the
    /// target's tractor pose whatever the trailer's heading; the vehicles)
    /// or `tree` (the cost-to-come of obstacle-free RRT trees) [default:
    /// exact for the car, tree for the others].
    #[arg(long, value_name = "SOURCE")]
    labels: Option<dataset::LabelSource>,
    /// Number of pairs.
    #[arg(long, value_name = "N", default_value_t = 200_000)]
    samples: usize,
    /// Output CSV file.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Turn rates Ω to condition on, comma separated (the car, and the
    /// trailer's `planner` labels) [default: 15 values in [0.5, π]].
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    turn_rates: Vec<f32>,
    /// The pendulum's shoulder torque bounds to condition on, N·m, comma
    /// separated; each labelling root draws one [default: 10, the scene's].
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    torques1: Vec<f32>,
    /// The pendulum's elbow torque bounds, drawn independently of the
    /// shoulder's [default: 5].
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    torques2: Vec<f32>,
    /// Seed (the same seed gives the same file, whatever the thread count).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Side of the square box positions are drawn in, in m.
    #[arg(long, value_name = "M", default_value_t = 10.0)]
    extent: f32,
    /// Fraction of pairs whose goal is uniform in the box (the rest are local).
    #[arg(long, value_name = "FRACTION", default_value_t = 0.2)]
    uniform_share: f32,
    /// Fraction of pairs whose goal is the end of a random forward path of
    /// two arcs from the start (`dubins` only; see `PairSampling`).
    #[arg(long, value_name = "FRACTION", default_value_t = 0.0)]
    reachable_share: f32,
    /// Write only part K of N (1-based) of the pairs this command writes
    /// without it: rows ⌊(K−1)·samples/N⌋ to ⌊K·samples/N⌋, so the N files
    /// in order hold the same rows (`dubins` only).
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
}

fn make_dataset(a: DatasetArgs) -> Result<()> {
    let measure =
        a.system == "dubins" && a.labels.is_some_and(|l| l != dataset::LabelSource::Exact);
    let opts = DatasetOptions {
        system: a.system,
        samples: a.samples,
        out: a.out,
        turn_rates: if a.turn_rates.is_empty() {
            dataset::default_turn_rates()
        } else {
            a.turn_rates
        },
        torque1_limits: if a.torques1.is_empty() {
            DatasetOptions::default().torque1_limits
        } else {
            a.torques1
        },
        torque2_limits: if a.torques2.is_empty() {
            DatasetOptions::default().torque2_limits
        } else {
            a.torques2
        },
        seed: a.seed,
        sampling: PairSampling {
            extent: a.extent,
            uniform_share: a.uniform_share,
            reachable_share: a.reachable_share,
            r_max: a.extent * std::f32::consts::SQRT_2,
            ..PairSampling::default()
        },
        labels: a.labels,
    };
    let s = match a.shard {
        Some(shard) => dataset::generate_shard(&opts, shard, true)?,
        None => dataset::generate(&opts, true)?,
    };
    outln!(
        "wrote {} pairs to {} in {:.1} s (cost {:.3}..{:.3} s, mean {:.3} s, {} redrawn)",
        s.samples,
        s.out.display(),
        s.seconds,
        s.cost_range.0,
        s.cost_range.1,
        s.cost_mean,
        s.redrawn
    );
    if measure {
        // The car has exact costs: say how near optimal the labels are.
        let table = dataset::load(&s.out)?;
        let q = dataset::planner_labels::dubins_label_quality(&table)?;
        outln!(
            "label / exact cost over {} pairs: mean {:.3}, median {:.3}, p90 {:.3}, p99 {:.3}, min {:.3}; {:.1} % within 10 %",
            q.pairs,
            q.mean_ratio,
            q.p50,
            q.p90,
            q.p99,
            q.min,
            100.0 * q.within_10pct
        );
    }
    Ok(())
}

/// Arguments of `l4kde train`.
#[derive(clap::Args)]
struct TrainArgs {
    /// Dataset files with the same header (comma separated or repeated).
    #[arg(long, value_delimiter = ',', required = true, value_name = "FILE")]
    data: Vec<PathBuf>,
    /// Output int8 weights file; `<stem>.float.json`, `<stem>.golden` and
    /// `<stem>.loss.{csv,png}` are written beside it.
    #[arg(long, value_name = "FILE", default_value = "weights/dubins.l4w")]
    out: PathBuf,
    /// Hidden width.
    #[arg(long, value_name = "N", default_value_t = 32)]
    hidden: usize,
    /// Hidden layers (the paper: 5).
    #[arg(long, value_name = "N", default_value_t = 5)]
    depth: usize,
    /// Most epochs.
    #[arg(long, value_name = "N", default_value_t = 200)]
    epochs: usize,
    /// Minibatch size.
    #[arg(long, value_name = "N", default_value_t = 256)]
    batch: usize,
    /// Adam's initial learning rate.
    #[arg(long, default_value_t = 3e-3)]
    lr: f32,
    /// Early-stopping patience in epochs.
    #[arg(long, value_name = "EPOCHS", default_value_t = 8)]
    patience: usize,
    /// Input features: raw (x_start ⊕ x_goal ⊕ params) or canonical (goal in the start's frame).
    #[arg(long, default_value = "canonical", value_parser = ["raw", "canonical"])]
    features: String,
    /// Seed of shuffling, splitting and initialisation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Share of the data held out for validation.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.1)]
    validation: f32,
    /// Stop after this many seconds of training (breaks determinism when it triggers).
    #[arg(long, value_name = "SECONDS")]
    max_seconds: Option<f64>,
    /// Loss-curve path prefix (`.csv` and `.png` are appended) [default: `<out stem>.loss`].
    #[arg(long, value_name = "PREFIX")]
    curve: Option<PathBuf>,
    /// Also write the training summary as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Quantisation-aware epochs at the end (fake-quantised int8 weights and
    /// activations, straight-through gradients); 0: float training only.
    #[arg(long, value_name = "N", default_value_t = 0)]
    qat_epochs: usize,
    /// Equalise the activation ranges before quantising, with this exponent
    /// in [0, 1] (the same function; 0: off, 1: every channel stretched to
    /// its tensor's range).
    #[arg(long, value_name = "ALPHA", default_value_t = 0.0)]
    equalise: f32,
}

fn train_network(a: TrainArgs) -> Result<()> {
    let opts = TrainOptions {
        data: a.data,
        out: a.out,
        hidden: a.hidden,
        depth: a.depth,
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        patience: a.patience,
        features: FeatureKind::from_name(&a.features).unwrap_or(FeatureKind::Canonical),
        seed: a.seed,
        validation_fraction: a.validation,
        max_seconds: a.max_seconds,
        curve: a.curve,
        progress: true,
        qat_epochs: a.qat_epochs,
        equalise: a.equalise,
    };
    let s = train::train_file(&opts)?;
    let text = serde_json::to_string_pretty(&s)?;
    outln!("{text}");
    if let Some(path) = &a.json {
        l4kde::atomic::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Arguments of `l4kde evaluate`.
#[derive(clap::Args)]
struct EvaluateArgs {
    /// The system (`dubins`).
    #[arg(long, default_value = "dubins")]
    system: String,
    /// Weights file [default: the network compiled into core].
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// The float network to compare the int8 one with [default: `<weights stem>.float.json`, if present].
    #[arg(long, value_name = "FILE")]
    float: Option<PathBuf>,
    /// Held-out pairs drawn (with the dataset distribution).
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    pairs: usize,
    /// Scene whose planner trees the selection is measured on.
    #[arg(
        long,
        value_name = "FILE",
        default_value = "std-shell/scenes/dubins_forest.toml"
    )]
    scene: PathBuf,
    /// RRT runs (one tree each, seeds `seed`, `seed + 1`, ...).
    #[arg(long, value_name = "N", default_value_t = 8)]
    trees: usize,
    /// Seed of the held-out pairs and the first tree.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Write the report as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Draw predicted vs true cost as PNG here.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Instead, measure the network on the labelled pairs of this dataset
    /// (any system, e.g. a held-out turn rate): its fit to the labels and
    /// how far labels and predictions lie above the lower bound.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["pairs", "scene", "trees", "png"])]
    data: Option<PathBuf>,
}

fn evaluate_network(a: EvaluateArgs) -> Result<()> {
    if let Some(data) = &a.data {
        return evaluate_labels(&a, data);
    }
    let opts = EvaluateOptions {
        system: a.system,
        weights: a.weights,
        float: a.float,
        pairs: a.pairs,
        scene: a.scene,
        trees: a.trees,
        seed: a.seed,
        progress: true,
        ..EvaluateOptions::default()
    };
    let report = evaluate::evaluate(&opts)?;
    print_json(&report, a.json.as_deref())?;
    if let Some(path) = &a.png {
        evaluate::scatter_png(path, &report)?;
        outln!("wrote {}", path.display());
    }
    Ok(())
}

/// Prints `report` as JSON and, with `json`, writes it there too.
fn print_json(report: &impl serde::Serialize, json: Option<&std::path::Path>) -> Result<()> {
    let text = serde_json::to_string_pretty(report)?;
    outln!("{text}");
    if let Some(path) = json {
        l4kde::atomic::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
        outln!("wrote {}", path.display());
    }
    Ok(())
}

/// `l4kde evaluate --data FILE`: [`l4kde::label_fit`] for the system named.
fn evaluate_labels(a: &EvaluateArgs, data: &std::path::Path) -> Result<()> {
    let report = l4kde::label_fit::label_fit_files(
        &a.system,
        a.weights.as_deref(),
        a.float.as_deref(),
        data,
    )?;
    print_json(&report, a.json.as_deref())?;
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => plan(args),
        Command::Bench(args) => bench(args),
        Command::Dataset(args) => make_dataset(args),
        Command::Train(args) => train_network(args),
        Command::Evaluate(args) => evaluate_network(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
