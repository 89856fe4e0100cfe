//! Benchmarks: the paper's experiments, as many planning runs as a bench
//! file asks for, and the tables and figures made from them.
//!
//! A benchmark is a [`Matrix`] (see [`matrix`] for the bench-file format):
//! scenes × system parameter values (the car's turn rate Ω) × planners ×
//! selectors × seeds. [`run()`] makes every run with [`run::plan`]
//! (by planner and selector *name*, so every planner and selector that
//! `l4kde plan` supports is benchmarked too), in parallel on a rayon pool,
//! with a progress bar.
//!
//! # The records file
//!
//! Each finished run is appended to `OUT/runs.jsonl` at once, as one JSON
//! line ([`RunRecord`]) written in one call and flushed
//! ([`crate::atomic::append_line`]), so an interrupted benchmark loses
//! only the runs in flight. With [`BenchOptions::resume`] the runs already
//! in the file (matched by [`RunKey`](crate::results::RunKey): planner,
//! selector, scene, parameter values, seed) are skipped, an incomplete
//! last line (the process was killed while writing it) is dropped with a
//! warning and its run made again, and a line that is not a record
//! anywhere else refuses the file with its line number. The file is
//! compacted to one record per run as it is resumed, so it never holds a
//! run twice. Without `--resume` an existing file is kept as
//! `runs.jsonl.previous` and the benchmark starts afresh. The key holds no
//! limits: resume with the bench file the records were made with, or the
//! tables mix limits.
//!
//! # Runs that cannot be made
//!
//! A run `plan` refuses – a planner or selector it does not support (yet),
//! AO-EST with the learned selector (the core's `Unsupported`), a parameter
//! value out of range, a scene that does not load – is recorded with
//! [`RunRecord::error`] set and shows as `N/A` in the tables; it never
//! stops the benchmark. Such runs are cheap, so a resumed benchmark tries
//! them again, in place of their old records: once `plan` supports them
//! they become real runs.
//!
//! Runs are handed out seed by seed (every configuration's first seed
//! before any second seed), so a benchmark stopped half-way still has
//! every configuration.
//!
//! # Shards and merging
//!
//! With [`BenchOptions::shard`] `K/N` a benchmark makes only its part of
//! the runs ([`shard`] says which: every run in exactly one part, each
//! part with its share of every configuration and about `1/N` of the
//! estimated cost), so a Slurm job array or GNU parallel can run the `N`
//! parts anywhere; each writes its own records folder, resumable like an
//! unsharded one. [`merge::merge`] then checks the parts against the bench
//! file and joins them into one records file, from which
//! [`outputs::write_report`] makes the tables an unsharded run makes.
//!
//! Every record carries the digest of the settings that made it
//! ([`RunRecord::settings_digest`]: the limits, the arena capacity, the
//! first-solution flag and the scene file's bytes). `--resume` refuses a
//! file with a record of this bench made with other settings, or (with a
//! shard) a run of another shard, naming its line: the records would
//! otherwise mix limits, or a merge would find the run twice. A learned
//! record also carries its network and excess weight, and `--resume`
//! refuses one made with another than this build's ([`identity`]).
//!
//! # Timing
//!
//! Runs share the machine: with more jobs than idle cores, wall-clock
//! times grow. For tables meant for comparison use `--jobs 1` on an idle
//! machine, or iteration budgets.

pub mod identity;
pub mod matrix;
pub mod merge;
pub mod outputs;
pub mod shard;

pub use matrix::{BenchFileError, Matrix, Overrides};
pub use shard::Shard;

use crate::report::PlanResult;
use crate::results::{self, Improvement, RunRecord};
use crate::run::{self, PlanOptions};
use crate::scene::Scene;
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The records file inside the output folder.
pub const RUNS_FILE: &str = "runs.jsonl";

/// How to run a benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Output folder (records, tables, figures).
    pub out: PathBuf,
    /// Continue the records file: skip the runs already in it.
    pub resume: bool,
    /// Parallel runs; `None`: one per core.
    pub jobs: Option<usize>,
    /// Draw a progress bar (on stderr, when it is a terminal).
    pub progress: bool,
    /// Make only this part of the runs ([`Shard::WHOLE`]: all of them).
    pub shard: Shard,
}

/// What a benchmark did.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchSummary {
    /// Runs the bench file asks for (of this shard, when sharded).
    pub planned: usize,
    /// The shard made.
    pub shard: Shard,
    /// Runs of the whole bench, all shards.
    pub bench_runs: usize,
    /// This shard's share of the bench's estimated cost (1 unsharded).
    pub cost_share: f64,
    /// Of those, already in the records file (skipped).
    pub skipped: usize,
    /// Runs made now, `N/A` ones included.
    pub ran: usize,
    /// Of those, `N/A`: each distinct configuration and reason, with its count.
    pub na: Vec<(String, String, usize)>,
    /// Runs that panicked (recorded as `N/A`; a bug to report).
    pub panicked: usize,
    /// Wall time of the benchmark, s.
    pub wall_s: f64,
    /// Parallel runs used.
    pub jobs: usize,
    /// The records file.
    pub records: PathBuf,
    /// Warnings for the user (dropped lines, a replaced file).
    pub warnings: Vec<String>,
}

/// One scene with one combination of swept parameter values, loaded.
struct Variant {
    name: String,
    system: String,
    group_params: BTreeMap<String, f64>,
    scene: Result<Scene, String>,
    /// [`RunRecord::settings_digest`] of its runs.
    settings: String,
}

/// One run to make.
#[derive(Clone, Debug)]
struct Job {
    variant: usize,
    planner: String,
    selector: String,
    seed: u64,
}

/// The `system` a scene file names, read without validating the scene.
fn raw_system(path: &Path) -> String {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .and_then(|t| t.get("system").and_then(|s| s.as_str()).map(str::to_string))
        .unwrap_or_else(|| "unknown".to_string())
}

/// The digest of what makes a run of `matrix` on the scene file `path`
/// besides its [`RunKey`](results::RunKey): the time limit, the iteration
/// budget, the arena capacity, the first-solution flag and the file's
/// bytes (FNV-1a, 16 hex digits). Seeds, planners and selectors are in the
/// key, so a bench with more seeds accepts the records of one with fewer.
fn settings_digest(matrix: &Matrix, path: &Path) -> String {
    let time = matrix
        .time_limit_s
        .filter(|t| *t <= run::MAX_TIME_LIMIT_S)
        .map_or_else(|| "none".to_string(), |t| format!("{t:?}"));
    let iterations = matrix
        .max_iterations
        .map_or_else(|| "none".to_string(), |n| n.to_string());
    let mut h = l4kde_core::digest::Fnv64::default();
    h.bytes(
        format!(
            "l4kde run settings 1\ntime_limit_s={time}\nmax_iterations={iterations}\ncapacity={}\nfirst_solution={}\nscene=",
            matrix.capacity, matrix.first_solution
        )
        .as_bytes(),
    );
    match std::fs::read(path) {
        Ok(bytes) => h.bytes(&bytes),
        Err(e) => h.bytes(format!("unreadable: {}", e.kind()).as_bytes()),
    }
    format!("{:016x}", h.finish())
}

/// Loads every scene with every combination of the sweeps that apply to
/// its system. A sweep that applies to no scene is an error.
fn variants(matrix: &Matrix) -> Result<Vec<Variant>> {
    let mut out = Vec::new();
    let mut used: BTreeSet<&str> = BTreeSet::new();
    let mut any_loaded = false;
    for s in &matrix.scenes {
        let settings = settings_digest(matrix, &s.path);
        let base = match Scene::load(&s.path) {
            Ok(scene) => scene,
            Err(e) => {
                out.push(Variant {
                    name: s.name.clone(),
                    system: raw_system(&s.path),
                    group_params: BTreeMap::new(),
                    scene: Err(e.to_string()),
                    settings,
                });
                continue;
            }
        };
        any_loaded = true;
        let own = base.system().params();
        let sweeps: Vec<&matrix::Sweep> = matrix
            .sweeps
            .iter()
            .filter(|w| own.contains_key(&w.name))
            .collect();
        used.extend(sweeps.iter().map(|w| w.name.as_str()));
        let mut combos: Vec<Vec<(String, f64)>> = vec![Vec::new()];
        for w in &sweeps {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    w.values.iter().map(move |&v| {
                        let mut c = c.clone();
                        c.push((w.name.clone(), v));
                        c
                    })
                })
                .collect();
        }
        for sets in combos {
            let scene = if sets.is_empty() {
                Ok(base.clone())
            } else {
                Scene::load_with(&s.path, &sets).map_err(|e| e.to_string())
            };
            out.push(Variant {
                name: s.name.clone(),
                system: base.system().name().to_string(),
                group_params: sets.into_iter().collect(),
                scene,
                settings: settings.clone(),
            });
        }
    }
    if any_loaded {
        if let Some(w) = matrix
            .sweeps
            .iter()
            .find(|w| !used.contains(w.name.as_str()))
        {
            return Err(anyhow!(
                "{}: no scene of the bench has the system parameter `{}`",
                w.origin,
                w.name
            ));
        }
    }
    Ok(out)
}

/// The run key of a job, to match records already in the file.
fn job_key(job: &Job, v: &Variant) -> results::RunKey {
    RunRecord {
        planner: job.planner.clone(),
        selector: job.selector.clone(),
        scene: v.name.clone(),
        group_params: v.group_params.clone(),
        seed: job.seed,
        ..RunRecord::default()
    }
    .key()
}

/// The record of a run `plan` made.
fn record_of(result: PlanResult, job: &Job, v: &Variant) -> RunRecord {
    // The core's `Unsupported` (AO-EST with a learned selector) is not a run.
    let error = matches!(result.status.as_str(), "unsupported" | "unknown").then(|| {
        format!(
            "the planner refused the selector (status `{}`)",
            result.status
        )
    });
    RunRecord {
        scene: v.name.clone(),
        system: result.system,
        planner: job.planner.clone(),
        selector: job.selector.clone(),
        seed: job.seed,
        time_limit_s: result.limits.time_limit_s.unwrap_or(result.elapsed_s),
        group_params: v.group_params.clone(),
        solved: result.solved,
        time_to_solution_s: result.time_to_solution_s,
        cost: result.cost.map(f64::from),
        iterations: result.iterations,
        tree_nodes: result.tree_nodes as u64,
        wall_s: result.elapsed_s,
        selection_s: None,
        improvements: result
            .improvements
            .iter()
            .map(|i| Improvement {
                time_s: i.time_s,
                iterations: i.iteration,
                cost: f64::from(i.cost),
            })
            .collect(),
        status: result.status,
        first_solution_iteration: result.first_solution_iteration,
        digest: Some(result.digest),
        max_iterations: result.limits.max_iterations,
        params: result.params,
        planner_params: result.planner_params,
        scored_per_query: (result.selection.queries > 0)
            .then_some(result.selection.scored_per_query),
        progress: result.progress,
        error,
        settings_digest: Some(v.settings.clone()),
        network: result.selection.network,
        excess_weight: result.selection.excess_weight.map(f64::from),
    }
}

/// The record of a run that could not be made.
fn na_record(job: &Job, v: &Variant, matrix: &Matrix, error: String) -> RunRecord {
    RunRecord {
        scene: v.name.clone(),
        system: v.system.clone(),
        planner: job.planner.clone(),
        selector: job.selector.clone(),
        seed: job.seed,
        // No limit (a huge one) is recorded as 0, as JSON has no infinity.
        time_limit_s: matrix
            .time_limit_s
            .filter(|t| *t <= run::MAX_TIME_LIMIT_S)
            .unwrap_or(0.0),
        group_params: v.group_params.clone(),
        status: "n/a".to_string(),
        max_iterations: matrix.max_iterations,
        error: Some(error),
        settings_digest: Some(v.settings.clone()),
        ..RunRecord::default()
    }
}

/// Why `plan` refused a run, in the bench's words (the bench, not a
/// command-line option, chose the names).
fn refusal(e: &run::RunError) -> String {
    match e {
        run::RunError::UnknownPlanner { name, .. } => format!(
            "`l4kde plan` does not support the planner `{name}` (it knows {})",
            run::PLANNERS.join(", ")
        ),
        run::RunError::UnknownSelector { name, .. } => format!(
            "`l4kde plan` does not support the selector `{name}` (it knows {})",
            run::SELECTORS.join(", ")
        ),
        other => other.to_string(),
    }
}

/// The text of a panic payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string())
}

/// Makes one run; the flag says it panicked.
fn make(job: &Job, v: &Variant, matrix: &Matrix) -> (RunRecord, bool) {
    let scene = match &v.scene {
        Ok(s) => s,
        Err(e) => return (na_record(job, v, matrix, e.clone()), false),
    };
    let options = PlanOptions {
        planner: Some(job.planner.clone()),
        selector: Some(job.selector.clone()),
        seed: job.seed,
        time_limit_s: matrix.time_limit_s,
        max_iterations: matrix.max_iterations,
        capacity: matrix.capacity,
        first_solution: matrix.first_solution,
        ..PlanOptions::default()
    };
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run::plan(scene, &options)));
    match outcome {
        Ok(Ok(o)) => (record_of(o.result, job, v), false),
        Ok(Err(e)) => (na_record(job, v, matrix, refusal(&e)), false),
        Err(p) => (
            na_record(
                job,
                v,
                matrix,
                format!("panicked: {}", panic_text(p.as_ref())),
            ),
            true,
        ),
    }
}

/// Opens the records file for appending; returns it with the records it
/// already holds (when resuming) and warnings.
///
/// Resuming reads the file with [`results::read_records`]: an incomplete
/// last line is dropped (its run is made again), damage anywhere else
/// refuses the file. The file is then rewritten, through a temporary file
/// ([`crate::atomic`]), to hold one record per run: the last of each
/// [`RunKey`](results::RunKey), minus the `N/A` records of runs this
/// benchmark asks for (`planned`), which are tried again and appended
/// anew. So however often a benchmark is killed and resumed, its records
/// hold every run once. A kept record for which `refuse` gives a reason
/// refuses the file, naming its line.
fn open_records(
    path: &Path,
    resume: bool,
    planned: &BTreeSet<results::RunKey>,
    refuse: &dyn Fn(&RunRecord) -> Option<String>,
) -> Result<(File, Vec<RunRecord>, Vec<String>)> {
    let mut warnings = Vec::new();
    let mut existing = Vec::new();
    if path.exists() {
        if resume {
            let name = path.display().to_string();
            let read = results::load_records(path)
                .context("cannot resume: only an incomplete last line can be dropped")?;
            warnings.extend(read.torn_warning(&name));
            let mut last: BTreeMap<results::RunKey, usize> = BTreeMap::new();
            for (i, l) in read.lines.iter().enumerate() {
                last.insert(l.record.key(), i);
            }
            let mut text = String::new();
            let mut retried = 0;
            for (i, l) in read.lines.iter().enumerate() {
                let key = l.record.key();
                if last.get(&key) != Some(&i) {
                    continue;
                }
                if let Some(why) = refuse(&l.record) {
                    bail!("{name}:{}: cannot resume: {why}", l.line);
                }
                if !l.record.is_run() && planned.contains(&key) {
                    retried += 1;
                    continue;
                }
                text.push_str(&l.text);
                text.push('\n');
                existing.push(l.record.clone());
            }
            let dropped = read.lines.len() - existing.len();
            if dropped > 0 || read.torn.is_some() {
                crate::atomic::write(path, &text)
                    .with_context(|| format!("rewriting {}", path.display()))?;
            }
            if dropped > retried {
                warnings.push(format!(
                    "{name}: {} older records of runs recorded again later were dropped",
                    dropped - retried
                ));
            }
        } else if std::fs::metadata(path)
            .map(|m| m.len() > 0)
            .unwrap_or(false)
        {
            let old = path.with_extension("jsonl.previous");
            std::fs::rename(path, &old)
                .with_context(|| format!("moving {} aside", path.display()))?;
            warnings.push(format!(
                "{} existed: kept as {} (use --resume to continue it)",
                path.display(),
                old.display()
            ));
        }
    }
    let file =
        crate::atomic::open_append(path).with_context(|| format!("opening {}", path.display()))?;
    Ok((file, existing, warnings))
}

/// Every run of a bench in the order an unsharded benchmark makes them
/// (seed by seed: every configuration's first seed, then the second, ...),
/// with its shard.
struct Runs {
    jobs: Vec<Job>,
    /// The 0-based shard of each job.
    shard_of: Vec<usize>,
    /// The estimated cost of each shard, µs.
    loads: Vec<u64>,
}

/// The runs of `matrix` on its `variants`, assigned to `shards` shards
/// ([`shard::assign`], with [`shard::estimated_cost_us`]).
fn plan_runs(matrix: &Matrix, variants: &[Variant], shards: usize) -> Runs {
    let limits = shard::RunLimits {
        time_limit_s: matrix.time_limit_s,
        max_iterations: matrix.max_iterations,
        first_solution: matrix.first_solution,
    };
    let mut configs: Vec<(usize, &String, &String)> = Vec::new();
    for vi in 0..variants.len() {
        for planner in &matrix.planners {
            for selector in &matrix.selectors {
                configs.push((vi, planner, selector));
            }
        }
    }
    let costs: Vec<u64> = configs
        .iter()
        .map(|&(vi, planner, selector)| {
            let v = &variants[vi];
            match v.scene {
                Ok(_) => shard::estimated_cost_us(&v.system, planner, selector, limits),
                // A scene that does not load makes `N/A` records at once.
                Err(_) => 1,
            }
        })
        .collect();
    let seeds = matrix.seeds.len();
    let (by_config, loads) = shard::assign(&costs, seeds, shards);
    let mut jobs = Vec::with_capacity(configs.len() * seeds);
    let mut shard_of = Vec::with_capacity(configs.len() * seeds);
    for (si, &seed) in matrix.seeds.iter().enumerate() {
        for (c, &(variant, planner, selector)) in configs.iter().enumerate() {
            jobs.push(Job {
                variant,
                planner: planner.clone(),
                selector: selector.clone(),
                seed,
            });
            shard_of.push(by_config[c * seeds + si]);
        }
    }
    Runs {
        jobs,
        shard_of,
        loads,
    }
}

/// A run in words, for errors: `rrt/learned on dubins_forest Ω=1.38, seed 3`.
pub(crate) fn describe(r: &RunRecord) -> String {
    format!("{} on {}, seed {}", r.config(), r.group(), r.seed)
}

/// One run a bench asks for, as [`merge`] checks records against it.
pub(crate) struct PlannedRun {
    /// Its key.
    pub key: results::RunKey,
    /// The [`RunRecord::settings_digest`] its record must carry.
    pub settings: String,
    /// It in words ([`describe`]).
    pub label: String,
}

/// Every run `matrix` asks for, in the order an unsharded benchmark makes them.
pub(crate) fn planned_runs(matrix: &Matrix) -> Result<Vec<PlannedRun>> {
    let variants = variants(matrix)?;
    let runs = plan_runs(matrix, &variants, 1);
    Ok(runs
        .jobs
        .iter()
        .map(|j| {
            let v = &variants[j.variant];
            let key = job_key(j, v);
            let label = describe(&RunRecord {
                planner: j.planner.clone(),
                selector: j.selector.clone(),
                scene: v.name.clone(),
                group_params: v.group_params.clone(),
                seed: j.seed,
                ..RunRecord::default()
            });
            PlannedRun {
                key,
                settings: v.settings.clone(),
                label,
            }
        })
        .collect())
}

/// Runs the benchmark (its shard [`BenchOptions::shard`]), appending a
/// record per run to `OUT/runs.jsonl`.
pub fn run(matrix: &Matrix, options: &BenchOptions) -> Result<BenchSummary> {
    let start = Instant::now();
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("creating {}", options.out.display()))?;
    let path = options.out.join(RUNS_FILE);
    let variants = variants(matrix)?;

    let shard = options.shard;
    let mine = shard.index() - 1;
    let Runs {
        jobs: jobs_all,
        shard_of,
        loads,
    } = plan_runs(matrix, &variants, shard.count());
    // Every run of the bench: its shard and the settings its record has.
    let bench: BTreeMap<results::RunKey, (usize, &str)> = jobs_all
        .iter()
        .zip(&shard_of)
        .map(|(j, &k)| {
            let v = &variants[j.variant];
            (job_key(j, v), (k, v.settings.as_str()))
        })
        .collect();
    let planned: BTreeSet<results::RunKey> = bench
        .iter()
        .filter(|(_, (k, _))| *k == mine)
        .map(|(key, _)| key.clone())
        .collect();
    let this_build = identity::ThisBuild::for_systems(variants.iter().map(|v| v.system.as_str()));
    let refuse = |r: &RunRecord| -> Option<String> {
        let (k, settings) = bench.get(&r.key())?;
        if let Some(d) = r.settings_digest.as_deref().filter(|d| d != settings) {
            return Some(format!(
                "the record of {} was made with other run settings than this bench's (settings digest {d}, not {settings}: another time limit, iteration budget, capacity, first_solution or scene file); resume with the bench file and options it was made with, or start afresh without --resume",
                describe(r)
            ));
        }
        if *k == mine {
            if let Some(why) = this_build.refuses(r) {
                return Some(why);
            }
        }
        (*k != mine).then(|| {
            format!(
                "{} belongs to shard {}/{}, not to {shard}: resume a shard's folder with the --shard it was started with",
                describe(r),
                k + 1,
                shard.count()
            )
        })
    };
    let (file, existing, mut warnings) = open_records(&path, options.resume, &planned, &refuse)?;
    let unchecked = identity::unidentified(&existing);
    if unchecked > 0 {
        warnings.push(format!(
            "{}: {unchecked} learned records carry no network and excess weight (written before records kept them), so they could not be checked against this build's learned selector",
            path.display()
        ));
    }
    let done: BTreeSet<results::RunKey> = existing
        .iter()
        .filter(|r| r.is_run())
        .map(RunRecord::key)
        .collect();
    let in_shard: Vec<Job> = jobs_all
        .iter()
        .zip(&shard_of)
        .filter(|(_, &k)| k == mine)
        .map(|(j, _)| j.clone())
        .collect();
    let todo: Vec<Job> = in_shard
        .iter()
        .filter(|j| !done.contains(&job_key(j, &variants[j.variant])))
        .cloned()
        .collect();
    let total_cost: u64 = loads.iter().sum();
    let cost_share = if total_cost == 0 {
        1.0
    } else {
        loads[mine] as f64 / total_cost as f64
    };

    let jobs = options
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
        .clamp(1, todo.len().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("starting the worker threads")?;
    let bar = if options.progress {
        ProgressBar::new(todo.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30.cyan/blue}] {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );

    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let panicked = AtomicUsize::new(0);
    let writer: Mutex<(File, Option<anyhow::Error>)> = Mutex::new((file, None));
    let na: Mutex<BTreeMap<(String, String), usize>> = Mutex::new(BTreeMap::new());
    let ran = AtomicUsize::new(0);
    pool.scope(|s| {
        for _ in 0..jobs {
            s.spawn(|_| loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = todo.get(i) else { break };
                let v = &variants[job.variant];
                let (record, panic) = make(job, v, matrix);
                if panic {
                    panicked.fetch_add(1, Ordering::Relaxed);
                }
                if let Some(e) = &record.error {
                    if let Ok(mut m) = na.lock() {
                        *m.entry((record.config(), e.clone())).or_default() += 1;
                    }
                }
                let line = serde_json::to_string(&record).map(|l| l + "\n");
                let mut w = match writer.lock() {
                    Ok(w) => w,
                    Err(poisoned) => poisoned.into_inner(),
                };
                // One whole line per write, flushed (see `crate::atomic`).
                let written = line.map_err(anyhow::Error::from).and_then(|l| {
                    crate::atomic::append_line(&mut w.0, &l).map_err(anyhow::Error::from)
                });
                if let Err(e) = written {
                    w.1.get_or_insert(e.context(format!("writing {}", path.display())));
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
                drop(w);
                ran.fetch_add(1, Ordering::Relaxed);
                bar.set_message(format!(
                    "{} {} seed {}",
                    record.group(),
                    record.config(),
                    job.seed
                ));
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    let (_, write_error) = writer.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = write_error {
        return Err(e);
    }
    let na = na
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .map(|((config, reason), n)| (config, reason, n))
        .collect();
    Ok(BenchSummary {
        planned: in_shard.len(),
        shard,
        bench_runs: jobs_all.len(),
        cost_share,
        skipped: in_shard.len() - todo.len(),
        ran: ran.into_inner(),
        na,
        panicked: panicked.into_inner(),
        wall_s: start.elapsed().as_secs_f64(),
        jobs,
        records: path,
        warnings,
    })
}

impl BenchSummary {
    /// A few lines for the terminal.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for w in &self.warnings {
            s.push_str(&format!("warning: {w}\n"));
        }
        let what = if self.shard.count() > 1 {
            format!(
                "shard {}: {} of the bench's {} runs ({:.1} % of its estimated cost)",
                self.shard,
                self.planned,
                self.bench_runs,
                100.0 * self.cost_share
            )
        } else {
            format!("{} runs in the bench", self.planned)
        };
        s.push_str(&format!(
            "{what}: {} already done, {} made now ({} N/A) in {:.1} s on {} jobs\n",
            self.skipped,
            self.ran,
            self.na.iter().map(|n| n.2).sum::<usize>(),
            self.wall_s,
            self.jobs
        ));
        for (config, reason, n) in &self.na {
            s.push_str(&format!("N/A ×{n} {config}: {reason}\n"));
        }
        if self.panicked > 0 {
            s.push_str(&format!(
                "error: {} runs panicked (recorded as N/A)\n",
                self.panicked
            ));
        }
        s.push_str(&format!("records: {}\n", self.records.display()));
        s
    }
}
