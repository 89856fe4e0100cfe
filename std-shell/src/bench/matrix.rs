//! Bench files: which runs a benchmark makes.
//!
//! A bench file (TOML) names the scenes, planners, selectors, system
//! parameter values and seeds; a benchmark runs every combination:
//!
//! ```toml
//! title = "Table 1: Dubins car"     # optional, heads the report
//! scene_dir = "../scenes"           # optional, relative to this file
//! scenes = ["dubins_forest"]        # names in scene_dir, or paths (.toml)
//! planners = ["rrt", "ao-rrt", "anytime-rrt", "sst", "sst-star", "ao-est"]
//! selectors = ["euclidean", "learned"]
//! seeds = 20                        # seeds first_seed, first_seed + 1, ...
//! first_seed = 1                    # optional, default 1
//! time_limit = 10.0                 # s per run
//! max_iterations = 100000           # optional; the first limit reached ends a run
//! capacity = 200000                 # optional, tree nodes
//! first_solution = true             # optional, default true: stop every
//!                                   # planner at its first solution
//! [sweep]                           # optional: system parameter values
//! turn_rate = [0.5, 1.38, 2.26, 3.141592653589793]
//! ```
//!
//! A `[sweep]` parameter applies to every scene whose system has it, as
//! `l4kde plan --set NAME=VALUE` would (a Dubins car's `turn_rate`, Ω);
//! other scenes run once with their own values. Several sweeps make their
//! product.
//!
//! A scene name is looked for as `NAME.toml` next to the bench file, then
//! in `scene_dir` (by default the shell's shipped `scenes/` folder).
//!
//! Errors name the file, the line and the field, as scene errors do:
//! ``table1.toml:4: field `planners[1]`: unknown planner `sstt`; known: ...``.
//! Planner and selector names are checked against the paper's names and
//! the ones `l4kde plan` knows, so a name `plan` does not support *yet* is
//! accepted here and its runs are recorded as `N/A`.

use crate::results::PLANNER_ORDER;
use crate::run;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The shipped quick bench (`l4kde bench --quick`), compiled in.
pub const QUICK: &str = include_str!("../../bench/quick.toml");

/// Where the shipped bench files and scenes are (this crate's folder, as
/// it was built).
const CRATE_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// Selector names of the paper (and the exact oracle), accepted even when
/// `l4kde plan` does not support them yet.
pub const PAPER_SELECTORS: [&str; 3] = ["euclidean", "learned", "exact"];

/// Largest seed count a bench may ask for.
pub const MAX_SEEDS: u64 = 100_000;

/// Most runs one bench may make (scenes × sweep values × planners ×
/// selectors × seeds).
pub const MAX_RUNS: usize = 10_000_000;

/// A refused bench file or command-line value: where, which field, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BenchFileError {
    /// The bench file, or the command-line option.
    pub file: String,
    /// 1-based line of the offending field, when there is one.
    pub line: Option<usize>,
    /// Path of the offending field (`planners[1]`).
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for BenchFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for BenchFileError {}

/// A scene of the bench.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRef {
    /// Its name in records and tables: the file stem.
    pub name: String,
    /// Its file.
    pub path: PathBuf,
}

/// The values of one swept system parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// Parameter name (`turn_rate`).
    pub name: String,
    /// Its values, in order.
    pub values: Vec<f64>,
    /// Where it was set, for errors (`FILE:LINE: field `sweep.turn_rate``).
    pub origin: String,
}

/// Every run of a benchmark, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    /// Where it came from (file name, or `command line`).
    pub source: String,
    /// Heading of the report.
    pub title: String,
    /// Scenes.
    pub scenes: Vec<SceneRef>,
    /// Planner names.
    pub planners: Vec<String>,
    /// Selector names.
    pub selectors: Vec<String>,
    /// Swept system parameters.
    pub sweeps: Vec<Sweep>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Wall-clock budget per run, s.
    pub time_limit_s: Option<f64>,
    /// Iteration budget per run.
    pub max_iterations: Option<u64>,
    /// Arena capacity per run, nodes.
    pub capacity: usize,
    /// End every run at its first solution (default `true`): the paper's
    /// tables and success curves measure the time to the first solution,
    /// and an anytime planner would otherwise use its whole time limit.
    pub first_solution: bool,
    /// Where scene names are looked for: next to the file, then `scene_dir`.
    base_dir: PathBuf,
    scene_dir: PathBuf,
}

/// Command-line changes to a bench file: each replaces the file's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--planners`.
    pub planners: Option<Vec<String>>,
    /// `--selectors`.
    pub selectors: Option<Vec<String>>,
    /// `--scenes`: names or paths, looked up like the file's.
    pub scenes: Option<Vec<String>>,
    /// `--turn-rates`: replaces the `turn_rate` sweep.
    pub turn_rates: Option<Vec<f64>>,
    /// `--seeds`: how many.
    pub seeds: Option<u64>,
    /// `--time-limit`, s.
    pub time_limit_s: Option<f64>,
    /// `--max-iterations`.
    pub max_iterations: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    title: Option<String>,
    scene_dir: Option<String>,
    scenes: Spanned<Vec<Spanned<String>>>,
    planners: Spanned<Vec<Spanned<String>>>,
    selectors: Spanned<Vec<Spanned<String>>>,
    seeds: Spanned<u64>,
    first_seed: Option<u64>,
    time_limit: Option<Spanned<f64>>,
    max_iterations: Option<Spanned<u64>>,
    capacity: Option<Spanned<usize>>,
    first_solution: Option<bool>,
    #[serde(default)]
    sweep: BTreeMap<String, Spanned<Vec<f64>>>,
}

/// A field of a parsed bench file, for error messages.
struct At<'a> {
    file: &'a str,
    src: &'a str,
}

impl At<'_> {
    fn line(&self, offset: usize) -> usize {
        let end = offset.min(self.src.len());
        self.src.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    fn error<T>(&self, value: &Spanned<T>, field: &str, message: String) -> BenchFileError {
        BenchFileError {
            file: self.file.to_string(),
            line: Some(self.line(value.span().start)),
            field: Some(field.to_string()),
            message,
        }
    }

    fn origin<T>(&self, value: &Spanned<T>, field: &str) -> String {
        format!(
            "{}:{}: field `{field}`",
            self.file,
            self.line(value.span().start)
        )
    }
}

impl Matrix {
    /// Reads and validates the bench file at `path`.
    pub fn load(path: &Path) -> Result<Matrix, BenchFileError> {
        let file = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| BenchFileError {
            file: file.clone(),
            line: None,
            field: None,
            message: format!("cannot read the bench file: {e}"),
        })?;
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        Matrix::parse(&src, &file, &base)
    }

    /// The shipped quick bench (`bench/quick.toml`, compiled in).
    pub fn quick() -> Result<Matrix, BenchFileError> {
        Matrix::parse(
            QUICK,
            "bench/quick.toml",
            &Path::new(CRATE_DIR).join("bench"),
        )
    }

    /// A bench given on the command line alone: every value from
    /// [`Overrides`], with defaults of all six planners, `euclidean` and
    /// `learned`, 10 seeds and the `plan` time limit; scenes are required.
    pub fn command_line(overrides: &Overrides) -> Result<Matrix, BenchFileError> {
        let mut m = Matrix {
            source: "command line".to_string(),
            title: "Benchmark".to_string(),
            scenes: Vec::new(),
            planners: PLANNER_ORDER.iter().map(|p| p.to_string()).collect(),
            selectors: vec!["euclidean".into(), "learned".into()],
            sweeps: Vec::new(),
            seeds: (1..=10).collect(),
            time_limit_s: None,
            max_iterations: None,
            capacity: run::DEFAULT_CAPACITY,
            first_solution: true,
            base_dir: PathBuf::new(),
            scene_dir: Path::new(CRATE_DIR).join("scenes"),
        };
        m.apply(overrides)?;
        if m.scenes.is_empty() {
            return Err(cli_error(
                "--scenes",
                "no scenes: give a bench file, --quick, or --scenes".into(),
            ));
        }
        Ok(m)
    }

    /// Parses and validates bench-file text; `file` names it in errors and
    /// scene names are looked for in `base_dir` first.
    pub fn parse(src: &str, file: &str, base_dir: &Path) -> Result<Matrix, BenchFileError> {
        let at = At { file, src };
        let whole = |line: Option<usize>, field: Option<String>, message: String| BenchFileError {
            file: file.to_string(),
            line,
            field,
            message,
        };
        let de = toml::de::Deserializer::parse(src).map_err(|e| {
            whole(
                e.span().map(|s| at.line(s.start)),
                None,
                format!("invalid TOML: {}", e.message().trim()),
            )
        })?;
        let doc: Doc = serde_path_to_error::deserialize(de).map_err(|e| {
            // `Spanned` values add a private segment to the path.
            let path = e
                .path()
                .to_string()
                .split('.')
                .filter(|s| !s.starts_with("$__"))
                .collect::<Vec<_>>()
                .join(".");
            let message = e.inner().message().trim().to_string();
            let line = e.inner().span().map(|s| at.line(s.start));
            let field = match message.strip_prefix("missing field `") {
                Some(rest) => rest.split('`').next().map(str::to_string),
                None if message.starts_with("unknown field `") => {
                    message.split('`').nth(1).map(str::to_string)
                }
                None => (!path.is_empty() && path != ".").then_some(path),
            };
            whole(line.or(Some(1)), field, message)
        })?;

        let scene_dir = match &doc.scene_dir {
            Some(d) => base_dir.join(d),
            None => Path::new(CRATE_DIR).join("scenes"),
        };
        let mut m = Matrix {
            source: file.to_string(),
            title: doc.title.clone().unwrap_or_else(|| {
                Path::new(file)
                    .file_stem()
                    .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned())
            }),
            scenes: Vec::new(),
            planners: Vec::new(),
            selectors: Vec::new(),
            sweeps: Vec::new(),
            seeds: Vec::new(),
            time_limit_s: None,
            max_iterations: None,
            capacity: run::DEFAULT_CAPACITY,
            first_solution: true,
            base_dir: base_dir.to_path_buf(),
            scene_dir,
        };

        let list = |v: &Spanned<Vec<Spanned<String>>>, field: &str| {
            if v.get_ref().is_empty() {
                return Err(at.error(v, field, "must list at least one".into()));
            }
            Ok(())
        };
        list(&doc.scenes, "scenes")?;
        for (i, s) in doc.scenes.get_ref().iter().enumerate() {
            let scene = m
                .resolve(s.get_ref())
                .map_err(|msg| at.error(s, &format!("scenes[{i}]"), msg))?;
            m.push_scene(scene)
                .map_err(|msg| at.error(s, &format!("scenes[{i}]"), msg))?;
        }
        list(&doc.planners, "planners")?;
        for (i, p) in doc.planners.get_ref().iter().enumerate() {
            push_name(&mut m.planners, p.get_ref(), &known_planners(), "planner")
                .map_err(|msg| at.error(p, &format!("planners[{i}]"), msg))?;
        }
        list(&doc.selectors, "selectors")?;
        for (i, s) in doc.selectors.get_ref().iter().enumerate() {
            push_name(
                &mut m.selectors,
                s.get_ref(),
                &known_selectors(),
                "selector",
            )
            .map_err(|msg| at.error(s, &format!("selectors[{i}]"), msg))?;
        }
        m.seeds = seeds(doc.first_seed.unwrap_or(1), *doc.seeds.get_ref())
            .map_err(|msg| at.error(&doc.seeds, "seeds", msg))?;
        if let Some(t) = &doc.time_limit {
            m.time_limit_s =
                Some(time_limit(*t.get_ref()).map_err(|msg| at.error(t, "time_limit", msg))?);
        }
        if let Some(n) = &doc.max_iterations {
            m.max_iterations = Some(
                max_iterations(*n.get_ref()).map_err(|msg| at.error(n, "max_iterations", msg))?,
            );
        }
        if let Some(f) = doc.first_solution {
            m.first_solution = f;
        }
        if let Some(c) = &doc.capacity {
            let c_val = *c.get_ref();
            if !(2..=run::MAX_CAPACITY).contains(&c_val) {
                return Err(at.error(
                    c,
                    "capacity",
                    format!("must be in 2..={} nodes (got {c_val})", run::MAX_CAPACITY),
                ));
            }
            m.capacity = c_val;
        }
        for (name, values) in &doc.sweep {
            let field = format!("sweep.{name}");
            let sweep = Sweep {
                name: name.clone(),
                values: sweep_values(values.get_ref())
                    .map_err(|msg| at.error(values, &field, msg))?,
                origin: at.origin(values, &field),
            };
            m.sweeps.push(sweep);
        }
        m.default_limit();
        m.check_size(file)?;
        Ok(m)
    }

    /// Refuses a bench of more than [`MAX_RUNS`] runs.
    fn check_size(&self, origin: &str) -> Result<(), BenchFileError> {
        let combos = self
            .sweeps
            .iter()
            .try_fold(1usize, |n, s| n.checked_mul(s.values.len()));
        let runs = [
            self.scenes.len(),
            self.planners.len(),
            self.selectors.len(),
            self.seeds.len(),
        ]
        .into_iter()
        .try_fold(combos.unwrap_or(usize::MAX), |n, k| n.checked_mul(k))
        .unwrap_or(usize::MAX);
        if runs > MAX_RUNS {
            return Err(cli_error(
                origin,
                format!(
                    "the bench asks for {runs} runs, more than the {MAX_RUNS} one bench may make"
                ),
            ));
        }
        Ok(())
    }

    /// Applies command-line changes; errors name the option.
    pub fn apply(&mut self, o: &Overrides) -> Result<(), BenchFileError> {
        if let Some(ps) = &o.planners {
            self.planners = names(ps, &known_planners(), "planner", "--planners")?;
        }
        if let Some(ss) = &o.selectors {
            self.selectors = names(ss, &known_selectors(), "selector", "--selectors")?;
        }
        if let Some(scenes) = &o.scenes {
            if scenes.is_empty() {
                return Err(cli_error("--scenes", "must list at least one".into()));
            }
            self.scenes.clear();
            for s in scenes {
                let scene = self.resolve(s).map_err(|msg| cli_error("--scenes", msg))?;
                self.push_scene(scene)
                    .map_err(|msg| cli_error("--scenes", msg))?;
            }
        }
        if let Some(ws) = &o.turn_rates {
            let values = sweep_values(ws).map_err(|msg| cli_error("--turn-rates", msg))?;
            self.sweeps.retain(|s| s.name != "turn_rate");
            self.sweeps.push(Sweep {
                name: "turn_rate".into(),
                values,
                origin: "--turn-rates".into(),
            });
        }
        if let Some(n) = o.seeds {
            self.seeds = seeds(1, n).map_err(|msg| cli_error("--seeds", msg))?;
        }
        if let Some(t) = o.time_limit_s {
            self.time_limit_s = Some(time_limit(t).map_err(|msg| cli_error("--time-limit", msg))?);
        }
        if let Some(n) = o.max_iterations {
            self.max_iterations =
                Some(max_iterations(n).map_err(|msg| cli_error("--max-iterations", msg))?);
        }
        self.default_limit();
        self.check_size("the command line")
    }

    /// Without any limit a run gets `plan`'s default time limit.
    fn default_limit(&mut self) {
        if self.time_limit_s.is_none() && self.max_iterations.is_none() {
            self.time_limit_s = Some(run::DEFAULT_TIME_LIMIT_S);
        }
    }

    /// The file of a scene name: `NAME.toml` (or `NAME` when it ends in
    /// `.toml`) next to the bench file, else in the scene folder.
    fn resolve(&self, name: &str) -> Result<SceneRef, String> {
        let file = if name.ends_with(".toml") {
            name.to_string()
        } else {
            format!("{name}.toml")
        };
        let mut tried: Vec<PathBuf> = Vec::new();
        for dir in [&self.base_dir, &self.scene_dir] {
            let path = dir.join(&file);
            if path.is_file() {
                let stem = path
                    .file_stem()
                    .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned());
                return Ok(SceneRef { name: stem, path });
            }
            if !tried.contains(&path) {
                tried.push(path);
            }
        }
        let tried: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
        Err(format!(
            "scene `{name}` not found (looked for {})",
            tried.join(" and ")
        ))
    }

    fn push_scene(&mut self, scene: SceneRef) -> Result<(), String> {
        if self.scenes.iter().any(|s| s.name == scene.name) {
            return Err(format!("scene `{}` is listed twice", scene.name));
        }
        self.scenes.push(scene);
        Ok(())
    }

    /// How many runs the bench makes, at most (before the sweeps are
    /// matched to the scenes' systems).
    pub fn max_runs(&self) -> usize {
        let combos: usize = self.sweeps.iter().map(|s| s.values.len()).product();
        self.scenes.len() * combos * self.planners.len() * self.selectors.len() * self.seeds.len()
    }
}

fn cli_error(option: &str, message: String) -> BenchFileError {
    BenchFileError {
        file: option.to_string(),
        line: None,
        field: None,
        message,
    }
}

/// The planner names a bench accepts: the paper's and `plan`'s.
pub fn known_planners() -> Vec<&'static str> {
    let mut v: Vec<&str> = PLANNER_ORDER.to_vec();
    v.extend(run::PLANNERS.iter().filter(|p| !PLANNER_ORDER.contains(p)));
    v
}

/// The selector names a bench accepts: the paper's and `plan`'s.
pub fn known_selectors() -> Vec<&'static str> {
    let mut v: Vec<&str> = PAPER_SELECTORS.to_vec();
    v.extend(
        run::SELECTORS
            .iter()
            .filter(|s| !PAPER_SELECTORS.contains(s)),
    );
    v
}

fn push_name(out: &mut Vec<String>, name: &str, known: &[&str], what: &str) -> Result<(), String> {
    if !known.contains(&name) {
        return Err(format!(
            "unknown {what} `{name}`; known: {}",
            known.join(", ")
        ));
    }
    if out.iter().any(|n| n == name) {
        return Err(format!("{what} `{name}` is listed twice"));
    }
    out.push(name.to_string());
    Ok(())
}

fn names(
    list: &[String],
    known: &[&str],
    what: &str,
    option: &str,
) -> Result<Vec<String>, BenchFileError> {
    if list.is_empty() {
        return Err(cli_error(option, "must list at least one".into()));
    }
    let mut out = Vec::new();
    for n in list {
        push_name(&mut out, n.trim(), known, what).map_err(|m| cli_error(option, m))?;
    }
    Ok(out)
}

fn seeds(first: u64, n: u64) -> Result<Vec<u64>, String> {
    if n == 0 || n > MAX_SEEDS {
        return Err(format!("must be in 1..={MAX_SEEDS} (got {n})"));
    }
    let last = first
        .checked_add(n - 1)
        .ok_or_else(|| format!("seeds from {first} overflow"))?;
    Ok((first..=last).collect())
}

/// A positive number of seconds; huge ones (and `inf`) mean no limit, as
/// for `l4kde plan` ([`run::time_limit`]).
fn time_limit(t: f64) -> Result<f64, String> {
    run::time_limit(Some(t), None).map(|_| t)
}

fn max_iterations(n: u64) -> Result<u64, String> {
    if n == 0 {
        Err("must be at least 1 (got 0)".into())
    } else {
        Ok(n)
    }
}

fn sweep_values(values: &[f64]) -> Result<Vec<f64>, String> {
    if values.is_empty() {
        return Err("must list at least one value".into());
    }
    let mut out: Vec<f64> = Vec::new();
    for &v in values {
        if !v.is_finite() {
            return Err(format!("values must be finite numbers (got {v})"));
        }
        if out.contains(&v) {
            return Err(format!("value {v} is listed twice"));
        }
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "scenes = [\"dubins_forest\"]\nplanners = [\"rrt\"]\nselectors = [\"euclidean\", \"learned\"]\nseeds = 3\nmax_iterations = 50\n[sweep]\nturn_rate = [0.5, 1]\n";

    fn parse(src: &str) -> Result<Matrix, BenchFileError> {
        Matrix::parse(src, "b.toml", Path::new(""))
    }

    fn err(src: &str) -> String {
        parse(src).unwrap_err().to_string()
    }

    #[test]
    fn a_good_file_and_its_overrides() {
        let m = parse(GOOD).unwrap();
        assert_eq!(m.title, "b");
        assert_eq!(m.scenes[0].name, "dubins_forest");
        assert_eq!(m.seeds, vec![1, 2, 3]);
        assert_eq!((m.time_limit_s, m.max_iterations), (None, Some(50)));
        assert_eq!(m.sweeps[0].values, vec![0.5, 1.0]);
        assert_eq!(m.sweeps[0].origin, "b.toml:7: field `sweep.turn_rate`");
        assert_eq!(m.max_runs(), 12);
        let mut m2 = m.clone();
        m2.apply(&Overrides {
            planners: Some(vec!["sst".into(), "rrt".into()]),
            turn_rates: Some(vec![2.26]),
            seeds: Some(2),
            time_limit_s: Some(0.5),
            ..Overrides::default()
        })
        .unwrap();
        assert_eq!(m2.planners, ["sst", "rrt"]);
        assert_eq!(m2.max_runs(), 8);
        assert_eq!(m2.time_limit_s, Some(0.5));
        let e = m2
            .apply(&Overrides {
                selectors: Some(vec!["magic".into()]),
                ..Overrides::default()
            })
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--selectors: unknown selector `magic`; known: euclidean, learned, exact, bound"
        );
        assert!(Matrix::quick().is_ok());
    }

    #[test]
    fn errors_name_the_line_and_the_field() {
        assert_eq!(
            err(&GOOD.replace("[\"rrt\"]", "[\"rrt\",\n  \"sstt\"]")),
            "b.toml:3: field `planners[1]`: unknown planner `sstt`; known: rrt, ao-rrt, anytime-rrt, sst, sst-star, ao-est"
        );
        assert_eq!(
            err(&GOOD.replace("seeds = 3", "seeds = \"3\"")),
            "b.toml:4: field `seeds`: invalid type: string \"3\", expected u64"
        );
        assert_eq!(
            err(&GOOD.replace("seeds = 3", "seeds = 0")),
            "b.toml:4: field `seeds`: must be in 1..=100000 (got 0)"
        );
        assert!(
            err(&GOOD.replace("seeds = 3\n", ""))
                .starts_with("b.toml:1: field `seeds`: missing field"),
            "{}",
            err(&GOOD.replace("seeds = 3\n", ""))
        );
        let e = err(&format!("seeds_ = 3\n{GOOD}"));
        assert!(
            e.starts_with("b.toml:1: field `seeds_`: unknown field"),
            "{e}"
        );
        let e = err(&GOOD.replace("[0.5, 1]", "3"));
        assert!(
            e.starts_with("b.toml:7: field `sweep.turn_rate`: invalid type"),
            "{e}"
        );
        assert!(err(&GOOD.replace("dubins_forest", "nowhere"))
            .starts_with("b.toml:1: field `scenes[0]`: scene `nowhere` not found"));
        assert_eq!(
            err(&GOOD.replace("[0.5, 1]", "[0.5, 0.5]")),
            "b.toml:7: field `sweep.turn_rate`: value 0.5 is listed twice"
        );
        let e = err("scenes = [\n");
        assert!(
            e.starts_with("b.toml:") && e.contains("invalid TOML"),
            "{e}"
        );
    }
}
