//! Scene files: a TOML description of a planning problem, turned into a
//! validated core [`Problem`].
//!
//! ```toml
//! system = "dubins"                 # or "trailer", "double-pendulum"
//! [params]                          # system parameters, all optional
//! turn_rate = 1.38                  # Ω, 1/m
//! [world]
//! min = [0.0, 0.0]
//! max = [20.0, 20.0]
//! obstacles = [
//!   { circle = { center = [6.0, 6.0], radius = 1.5 } },
//!   { rect = { min = [10.0, 0.0], max = [11.0, 12.0] } },
//! ]
//! [start]
//! state = [2.0, 2.0, 0.0]           # x, y, θ (rad)
//! [goal]
//! position = [18.0, 18.0]
//! radius = 1.0
//! # heading = 1.57                  # optional, rad, with heading_tolerance
//! # heading_tolerance = 0.3
//! [propagation]                     # optional, the system's defaults below
//! step = 0.1                        # integration and collision-check step, s
//! min_steps = 1                     # a control is held for min..=max steps
//! max_steps = 20
//! [planner]                         # optional defaults for `l4kde plan`
//! name = "rrt"
//! selector = "euclidean"
//! goal_bias = 0.05                  # any other key: a planner parameter
//! ```
//!
//! # Errors name the file, the line and the field
//!
//! Loading is three passes over the text, each of which can refuse it:
//!
//! 1. the TOML is parsed into a spanned document (`toml::de::DeTable`) and
//!    walked once to record the line of every field path
//!    (`world.obstacles[1].circle.radius` → 7);
//! 2. the same text is deserialised into typed structs with
//!    `deny_unknown_fields`, through `serde_path_to_error`, so a missing,
//!    mistyped or unknown field is reported with its path;
//! 3. the values are checked by the core's own constructors
//!    ([`World::new`], [`DubinsCar::new`], [`Problem::new`]), whose typed
//!    errors ([`WorldError`], [`ParamError`], [`ProblemError`]) are mapped
//!    back to the field that caused them and, through the line table, to
//!    its line.
//!
//! A [`SceneError`] prints as `FILE:LINE: field `PATH`: MESSAGE`.
//!
//! Every number is stored as an `f32`: NaN and infinities (which TOML
//! allows, as `nan` and `inf`) and floats beyond `f32::MAX` are refused in
//! pass 1, before any value is used. A scene file may have at most
//! [`MAX_SCENE_BYTES`] bytes and [`MAX_OBSTACLES`] obstacles.
//!
//! # Systems
//!
//! [`SystemSpec`] is an enum over systems with their resolved parameters.
//! Any other `system` is refused with the list of supported names
//! ([`SYSTEMS`]). Every system parameter has a default (the core's
//! `Default` for the parameter struct), so a scene may leave `[params]` out
//! entirely; a parameter takes the value type of its field (`model =
//! "paper"`, `pivot = [0.0, 0.0]`).
//!
//! | `system` | `start.state` | `[goal]` | default `[propagation]` |
//! |----------|---------------|----------|-------------------------|
//! | `dubins` | `[x, y, θ]` | `position`, `radius`, optional `heading` ± `heading_tolerance` | 0.1 s × 1..=20 |
//! | `trailer` | `[x, y, θ1, θ2]` (tractor, trailer headings) | as `dubins` (the tractor's rear axle; the heading is the tractor's) | 0.1 s × 2..=20 |
//! | `double-pendulum` (or `pendulum`) | `[θ1, ω1, θ2, ω2]` | `tip_height` | 0.05 s × 2..=20 |
//!
//! For the pendulum, `[params] model = "paper"` selects the paper's
//! decoupled dynamics (default `"coupled"`); its world bounds only frame
//! the picture.

use crate::params;
use l4kde_core::prelude::*;
use l4kde_core::system::dubins::ParamError;
use l4kde_core::world::WorldError;
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use toml::de::{DeTable, DeValue};

/// The systems a scene may name (`pendulum` is accepted for `double-pendulum`).
pub const SYSTEMS: &[&str] = &["dubins", "double-pendulum", "trailer"];

/// A refused scene: where, which field, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    /// The scene file as the user named it.
    pub file: String,
    /// 1-based line of the offending field, when the file has one.
    pub line: Option<usize>,
    /// Dotted path of the offending field (`world.obstacles[1].circle.radius`).
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// A system with its resolved parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SystemSpec {
    /// The Dubins car.
    Dubins(DubinsParams),
    /// The double pendulum.
    Pendulum(PendulumParams),
    /// The tractor-trailer.
    Trailer(TrailerParams),
}

impl SystemSpec {
    /// The system with default parameters, by scene name.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "dubins" => Some(SystemSpec::Dubins(DubinsParams::default())),
            "double-pendulum" | "pendulum" => Some(SystemSpec::Pendulum(PendulumParams::default())),
            "trailer" => Some(SystemSpec::Trailer(TrailerParams::default())),
            _ => None,
        }
    }

    /// The system's name in the core (`dubins`, `pendulum`, `trailer`).
    pub fn name(&self) -> &'static str {
        match self {
            SystemSpec::Dubins(_) => DubinsCar::NAME,
            SystemSpec::Pendulum(_) => DoublePendulum::NAME,
            SystemSpec::Trailer(_) => Trailer::NAME,
        }
    }

    /// Every parameter, resolved (name → value).
    pub fn params(&self) -> serde_json::Map<String, Value> {
        match self {
            SystemSpec::Dubins(p) => params::named_values(p),
            SystemSpec::Pendulum(p) => params::named_values(p),
            SystemSpec::Trailer(p) => params::named_values(p),
        }
    }

    /// Sets one numeric parameter by name (type checked; ranges are
    /// checked when the scene is validated).
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<(), String> {
        if !value.is_finite() {
            return Err(format!("NaN and infinities are not allowed (got {value})"));
        }
        if value.abs() > f64::from(f32::MAX) {
            return Err(format!(
                "{value} is out of range: system parameters are 32-bit floats"
            ));
        }
        self.set_value(name, params::number(value))
    }

    /// Sets one parameter by name to any JSON value (`"paper"` for the
    /// pendulum's `model`, `[0, 0]` for its `pivot`).
    pub fn set_value(&mut self, name: &str, value: Value) -> Result<(), String> {
        match self {
            SystemSpec::Dubins(p) => params::set_named_value(p, name, value),
            SystemSpec::Pendulum(p) => params::set_named_value(p, name, value),
            SystemSpec::Trailer(p) => params::set_named_value(p, name, value),
        }
    }

    /// Names of the state coordinates, as `start.state` lists them.
    pub fn state_names(&self) -> &'static [&'static str] {
        match self {
            SystemSpec::Dubins(_) => &["x", "y", "theta"],
            SystemSpec::Pendulum(_) => &["theta1", "omega1", "theta2", "omega2"],
            SystemSpec::Trailer(_) => &["x", "y", "theta1", "theta2"],
        }
    }

    /// The system's recommended propagation settings.
    pub fn default_propagation(&self) -> Propagation {
        match self {
            SystemSpec::Dubins(_) => Propagation::default(),
            SystemSpec::Pendulum(_) => DoublePendulum::default_propagation(),
            SystemSpec::Trailer(_) => Trailer::default_propagation(),
        }
    }

    /// `true` when the system's goal is a position disc (else the
    /// pendulum's `tip_height`).
    fn position_goal(&self) -> bool {
        !matches!(self, SystemSpec::Pendulum(_))
    }
}

/// A scene's goal region.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SceneGoal {
    /// A disc (with an optional heading tolerance): the car and the trailer.
    Position(PositionGoal),
    /// The pendulum's tip altitude.
    TipHeight(PendulumGoal),
}

/// The optional `[planner]` table: defaults for the command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlannerDefaults {
    /// Planner name (`rrt`, ...).
    pub name: Option<String>,
    /// Selector name (`euclidean`, ...).
    pub selector: Option<String>,
    /// Planner parameters by name (sorted by name).
    pub params: Vec<(String, f64)>,
}

/// A validated scene. It owns the obstacles; [`Scene::problem`] borrows
/// them into a core [`World`].
#[derive(Clone, Debug)]
pub struct Scene {
    file: String,
    system: SystemSpec,
    min: [f32; 2],
    max: [f32; 2],
    obstacles: Vec<Obstacle>,
    start: Vec<f32>,
    goal: SceneGoal,
    propagation: Propagation,
    planner: PlannerDefaults,
    lines: BTreeMap<String, usize>,
    /// Fields changed after loading, with the command-line text that changed them.
    overrides: BTreeMap<String, String>,
}

/// A scene's problem, typed by its system.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub enum SceneProblem<'a> {
    /// A Dubins-car problem.
    Dubins(Problem<'a, DubinsCar>),
    /// A double-pendulum problem.
    Pendulum(Problem<'a, DoublePendulum>),
    /// A tractor-trailer problem.
    Trailer(Problem<'a, Trailer>),
}

// ---------------------------------------------------------------------------
// The typed document (pass 2).

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    system: String,
    #[serde(default)]
    params: BTreeMap<String, toml::Value>,
    world: WorldDoc,
    start: StartDoc,
    goal: GoalDoc,
    propagation: Option<PropagationDoc>,
    planner: Option<PlannerDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldDoc {
    min: [f32; 2],
    max: [f32; 2],
    #[serde(default)]
    obstacles: Vec<ObstacleDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
enum ObstacleDoc {
    Circle(CircleDoc),
    Rect(RectDoc),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CircleDoc {
    center: [f32; 2],
    radius: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RectDoc {
    min: [f32; 2],
    max: [f32; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartDoc {
    state: Vec<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GoalDoc {
    position: Option<[f32; 2]>,
    radius: Option<f32>,
    heading: Option<f32>,
    heading_tolerance: Option<f32>,
    tip_height: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PropagationDoc {
    step: Option<f32>,
    min_steps: Option<u16>,
    max_steps: Option<u16>,
}

#[derive(Deserialize)]
struct PlannerDoc {
    name: Option<String>,
    selector: Option<String>,
    #[serde(flatten)]
    params: BTreeMap<String, toml::Value>,
}

// ---------------------------------------------------------------------------
// The line table (pass 1).

/// The byte offsets where lines start, to turn an offset into a line
/// number in `O(log n)` (counting newlines for each of the many fields of
/// a big scene would be quadratic).
struct Lines(Vec<usize>);

impl Lines {
    fn of(src: &str) -> Lines {
        let mut starts = vec![0];
        starts.extend(
            src.bytes()
                .enumerate()
                .filter(|(_, b)| *b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Lines(starts)
    }

    /// 1-based line of a byte offset.
    fn line(&self, offset: usize) -> usize {
        self.0.partition_point(|&start| start <= offset)
    }
}

/// 1-based line of a byte offset.
fn line_of(src: &str, offset: usize) -> usize {
    Lines::of(src).line(offset.min(src.len()))
}

fn record_lines(src: &Lines, prefix: &str, table: &DeTable<'_>, out: &mut BTreeMap<String, usize>) {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        out.insert(path.clone(), src.line(key.span().start));
        record_value(src, &path, value.get_ref(), out);
    }
}

fn record_value(src: &Lines, path: &str, value: &DeValue<'_>, out: &mut BTreeMap<String, usize>) {
    match value {
        DeValue::Table(t) => record_lines(src, path, t, out),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.insert(p.clone(), src.line(item.span().start));
                record_value(src, &p, item.get_ref(), out);
            }
        }
        _ => {}
    }
}

/// The first number in `table` that a scene cannot hold: a NaN or an
/// infinity (`nan`, `inf` are valid TOML), or a float beyond the range of
/// `f32`, which every scene value is stored in (`1e39` would silently
/// become an infinity). Returns (field path, byte offset, message).
fn bad_number(prefix: &str, table: &DeTable<'_>) -> Option<(String, usize, String)> {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        if let Some(bad) = bad_value(&path, value) {
            return Some(bad);
        }
    }
    None
}

fn bad_value(path: &str, value: &toml::Spanned<DeValue<'_>>) -> Option<(String, usize, String)> {
    match value.get_ref() {
        DeValue::Table(t) => bad_number(path, t),
        DeValue::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, item)| bad_value(&format!("{path}[{i}]"), item)),
        DeValue::Float(f) => {
            let text = f.as_str();
            let message = match text.parse::<f64>() {
                Ok(v) if v.is_nan() || v.is_infinite() => {
                    format!("NaN and infinities are not allowed (got `{text}`)")
                }
                Ok(v) if v.abs() > f64::from(f32::MAX) => format!(
                    "`{text}` is out of range: scene numbers are 32-bit floats, at most {:e} in magnitude",
                    f32::MAX
                ),
                _ => return None,
            };
            Some((path.to_string(), value.span().start, message))
        }
        _ => None,
    }
}

/// Most bytes a scene file may have.
pub const MAX_SCENE_BYTES: usize = 16 << 20;
/// Most obstacles a scene may have (every collision check visits each).
pub const MAX_OBSTACLES: usize = 100_000;

/// The line of `field` or of its nearest recorded ancestor.
fn lookup(lines: &BTreeMap<String, usize>, field: &str) -> Option<usize> {
    let mut f = field;
    loop {
        if let Some(&l) = lines.get(f) {
            return Some(l);
        }
        let cut = f.rfind(['.', '['])?;
        f = &f[..cut];
    }
}

// ---------------------------------------------------------------------------
// Loading.

impl Scene {
    /// Reads and validates the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Scene::load_with(path, &[])
    }

    /// Reads the scene file at `path`, overrides system parameters
    /// (`--set name=value`, in order), then validates the result, so an
    /// override may also repair a file value (a smaller `car_radius` that
    /// frees the start).
    pub fn load_with(path: &Path, sets: &[(String, f64)]) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let fail = |message: String| SceneError {
            file: file.clone(),
            line: None,
            field: None,
            message,
        };
        // Refuse a huge file before reading it.
        let len = std::fs::metadata(path)
            .map_err(|e| fail(format!("cannot read the scene file: {e}")))?
            .len();
        if len > MAX_SCENE_BYTES as u64 {
            return Err(fail(format!(
                "the scene file has {len} bytes, more than the {MAX_SCENE_BYTES} a scene may have"
            )));
        }
        let src = std::fs::read_to_string(path)
            .map_err(|e| fail(format!("cannot read the scene file: {e}")))?;
        Scene::parse_with(&src, &file, sets)
    }

    /// Parses and validates scene text; `file` names it in errors.
    ///
    /// ```
    /// use l4kde::scene::{Scene, SystemSpec};
    /// let text = "system = \"dubins\"\n\
    ///             [world]\nmin = [0, 0]\nmax = [10, 10]\n\
    ///             obstacles = [{ circle = { center = [5, 5], radius = -1 } }]\n\
    ///             [start]\nstate = [1, 1, 0]\n\
    ///             [goal]\nposition = [9, 9]\nradius = 0.5\n";
    /// let err = Scene::parse(text, "x.toml").unwrap_err();
    /// assert_eq!(
    ///     err.to_string(),
    ///     "x.toml:5: field `world.obstacles[0].circle.radius`: must be positive (got -1)"
    /// );
    /// let scene = Scene::parse(&text.replace("-1", "1"), "x.toml").unwrap();
    /// assert!(matches!(scene.system(), SystemSpec::Dubins(p) if p.turn_rate == 1.38));
    /// ```
    pub fn parse(src: &str, file: &str) -> Result<Scene, SceneError> {
        Scene::parse_with(src, file, &[])
    }

    /// [`Scene::parse`] with system parameter overrides applied before the
    /// scene is validated (see [`Scene::load_with`]).
    pub fn parse_with(src: &str, file: &str, sets: &[(String, f64)]) -> Result<Scene, SceneError> {
        if src.len() > MAX_SCENE_BYTES {
            return Err(SceneError {
                file: file.to_string(),
                line: None,
                field: None,
                message: format!(
                    "the scene file has {} bytes, more than the {MAX_SCENE_BYTES} a scene may have",
                    src.len()
                ),
            });
        }
        let mut scene = Scene::build(src, file)?;
        for (name, value) in sets {
            let field = format!("params.{name}");
            let origin = format!("--set {name}={value}");
            scene
                .system
                .set_param(name, *value)
                .map_err(|m| SceneError {
                    file: file.to_string(),
                    line: None,
                    field: Some(field.clone()),
                    message: format!("{m} (from `{origin}`)"),
                })?;
            scene.overrides.insert(field, origin);
        }
        scene.validate()?;
        Ok(scene)
    }

    /// Parses scene text and checks its structure and the values that need
    /// no other value; [`Scene::validate`] checks the rest.
    fn build(src: &str, file: &str) -> Result<Scene, SceneError> {
        let fail = |line: Option<usize>, field: Option<String>, message: String| SceneError {
            file: file.to_string(),
            line,
            field,
            message,
        };

        // Pass 1: syntax, and the line of every field.
        let root = DeTable::parse(src).map_err(|e| {
            fail(
                e.span().map(|s| line_of(src, s.start)),
                None,
                format!("invalid TOML: {}", e.message().trim()),
            )
        })?;
        let mut lines = BTreeMap::new();
        record_lines(&Lines::of(src), "", root.get_ref(), &mut lines);
        if let Some((field, offset, message)) = bad_number("", root.get_ref()) {
            return Err(fail(Some(line_of(src, offset)), Some(field), message));
        }

        // Pass 2: structure and types.
        let de = toml::de::Deserializer::from(root);
        let doc: Doc = serde_path_to_error::deserialize(de).map_err(|e| {
            let span = e.inner().span();
            let (field, message) = describe_serde_error(&e.path().to_string(), e.inner().message());
            let line = span
                .filter(|s| s.start > 0 || field.is_empty())
                .map(|s| line_of(src, s.start))
                .or_else(|| lookup(&lines, &field))
                .or(Some(1));
            fail(line, (!field.is_empty()).then_some(field), message)
        })?;

        // Pass 3: values, through the core's constructors.
        let at = |field: &str, message: String| {
            fail(lookup(&lines, field), Some(field.to_string()), message)
        };
        let mut system = SystemSpec::by_name(&doc.system).ok_or_else(|| {
            at(
                "system",
                format!(
                    "unknown system \"{}\"; supported: {}",
                    doc.system,
                    SYSTEMS.join(", ")
                ),
            )
        })?;
        for (name, value) in &doc.params {
            let value = serde_json::to_value(value).unwrap_or(Value::Null);
            system.set_value(name, value).map_err(|m| {
                at(
                    &format!("params.{name}"),
                    format!("{m} (system `{}`)", doc.system),
                )
            })?;
        }

        if doc.world.obstacles.len() > MAX_OBSTACLES {
            return Err(at(
                "world.obstacles",
                format!(
                    "{} obstacles are more than the {MAX_OBSTACLES} a scene may have",
                    doc.world.obstacles.len()
                ),
            ));
        }
        let obstacles = doc
            .world
            .obstacles
            .iter()
            .map(|o| match *o {
                ObstacleDoc::Circle(CircleDoc { center, radius }) => {
                    Obstacle::Circle { center, radius }
                }
                ObstacleDoc::Rect(RectDoc { min, max }) => Obstacle::Rect { min, max },
            })
            .collect();

        let dim = system.state_names().len();
        if doc.start.state.len() != dim {
            return Err(at(
                "start.state",
                format!(
                    "system `{}` needs {dim} numbers [{}], got {}",
                    system.name(),
                    system.state_names().join(", "),
                    doc.start.state.len()
                ),
            ));
        }

        let goal = goal_of(&system, &doc.goal, &|line_field, field, message| {
            fail(lookup(&lines, line_field), Some(field.to_string()), message)
        })?;

        let defaults = system.default_propagation();
        let propagation = doc.propagation.map_or(defaults, |p| Propagation {
            step: p.step.unwrap_or(defaults.step),
            min_steps: p.min_steps.unwrap_or(defaults.min_steps),
            max_steps: p.max_steps.unwrap_or(defaults.max_steps),
        });

        let planner = match doc.planner {
            None => PlannerDefaults::default(),
            Some(p) => {
                let mut params = Vec::with_capacity(p.params.len());
                for (name, value) in p.params {
                    let number = match value {
                        toml::Value::Integer(i) => i as f64,
                        toml::Value::Float(f) => f,
                        toml::Value::Boolean(b) => f64::from(u8::from(b)),
                        other => {
                            return Err(at(
                                &format!("planner.{name}"),
                                format!(
                                    "a planner parameter must be a number or a boolean (got {} `{other}`)",
                                    other.type_str()
                                ),
                            ))
                        }
                    };
                    params.push((name, number));
                }
                PlannerDefaults {
                    name: p.name,
                    selector: p.selector,
                    params,
                }
            }
        };

        let scene = Scene {
            file: file.to_string(),
            system,
            min: doc.world.min,
            max: doc.world.max,
            obstacles,
            start: doc.start.state,
            goal,
            propagation,
            planner,
            lines,
            overrides: BTreeMap::new(),
        };
        Ok(scene)
    }

    /// Overrides a system parameter (`--set name=value`) and re-validates
    /// the scene; on failure the scene is unchanged.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<(), SceneError> {
        let field = format!("params.{name}");
        let origin = format!("--set {name}={value}");
        let before = self.system;
        self.system.set_param(name, value).map_err(|m| SceneError {
            file: self.file.clone(),
            line: None,
            field: Some(field.clone()),
            message: format!("{m} (from `{origin}`)"),
        })?;
        let previous = self.overrides.insert(field.clone(), origin);
        if let Err(e) = self.validate() {
            self.system = before;
            match previous {
                Some(p) => self.overrides.insert(field, p),
                None => self.overrides.remove(&field),
            };
            return Err(e);
        }
        Ok(())
    }

    /// An error about `field`, located at its line in the file, or at the
    /// command-line option that last set it.
    fn error_at(&self, field: &str, message: String) -> SceneError {
        match self.overrides.get(field) {
            Some(origin) => SceneError {
                file: self.file.clone(),
                line: None,
                field: Some(field.to_string()),
                message: format!("{message} (from `{origin}`)"),
            },
            None => SceneError {
                file: self.file.clone(),
                line: lookup(&self.lines, field),
                field: Some(field.to_string()),
                message,
            },
        }
    }

    /// Checks every value by building the core problem.
    fn validate(&self) -> Result<(), SceneError> {
        self.problem().map(|_| ())
    }

    /// The world, borrowing the scene's obstacles.
    pub fn world(&self) -> Result<World<'_>, SceneError> {
        World::new(self.min, self.max, &self.obstacles).map_err(|(index, e)| {
            let (field, message) = match index {
                None => match e {
                    WorldError::EmptyBounds => (
                        "world.max".to_string(),
                        format!(
                            "the world is empty: max must exceed min on both axes (min = {:?}, max = {:?})",
                            self.min, self.max
                        ),
                    ),
                    other => {
                        let part = if self.min.iter().all(|v| v.is_finite()) { "max" } else { "min" };
                        (format!("world.{part}"), format!("{other}"))
                    }
                },
                Some(i) => {
                    let base = format!("world.obstacles[{i}]");
                    match (e, self.obstacles.get(i)) {
                        (WorldError::NonPositiveRadius, Some(Obstacle::Circle { radius, .. })) => (
                            format!("{base}.circle.radius"),
                            format!("must be positive (got {radius})"),
                        ),
                        (WorldError::EmptyRect, Some(Obstacle::Rect { min, max })) => (
                            format!("{base}.rect.max"),
                            format!(
                                "must exceed `min` on both axes (min = {min:?}, max = {max:?})"
                            ),
                        ),
                        (other, Some(Obstacle::Circle { radius, .. })) => {
                            let part = if radius.is_finite() { "center" } else { "radius" };
                            (format!("{base}.circle.{part}"), format!("{other}"))
                        }
                        (other, Some(Obstacle::Rect { min, .. })) => {
                            let part = if min.iter().all(|v| v.is_finite()) { "max" } else { "min" };
                            (format!("{base}.rect.{part}"), format!("{other}"))
                        }
                        (other, None) => (base, format!("{other}")),
                    }
                }
            };
            self.error_at(&field, message)
        })
    }

    /// The validated core problem.
    pub fn problem(&self) -> Result<SceneProblem<'_>, SceneError> {
        let world = self.world()?;
        let prop = self.propagation;
        match (self.system, self.goal) {
            (SystemSpec::Dubins(params), SceneGoal::Position(goal)) => {
                let car = DubinsCar::new(params).map_err(|e| self.param_error(e))?;
                let start = self.start_array::<3>()?;
                self.check_goal()?;
                Problem::new(car, world, start, goal, prop)
                    .map(SceneProblem::Dubins)
                    .map_err(|e| self.problem_error(e, || self.car_start_message(&start)))
            }
            (SystemSpec::Trailer(params), SceneGoal::Position(goal)) => {
                let rig = Trailer::new(params).map_err(|e| self.param_error(e))?;
                let start = self.start_array::<4>()?;
                self.check_goal()?;
                Problem::new(rig, world, start, goal, prop)
                    .map(SceneProblem::Trailer)
                    .map_err(|e| self.problem_error(e, || self.trailer_start_message(&rig, &start)))
            }
            (SystemSpec::Pendulum(params), SceneGoal::TipHeight(goal)) => {
                let arm = DoublePendulum::new(params).map_err(|e| self.param_error(e))?;
                let start = self.start_array::<4>()?;
                if !goal.tip_height.is_finite() {
                    return Err(self.error_at(
                        "goal.tip_height",
                        format!("must be finite (got {})", goal.tip_height),
                    ));
                }
                Problem::new(arm, world, start, goal, prop)
                    .map(SceneProblem::Pendulum)
                    .map_err(|e| match e {
                        ProblemError::GoalUnreachable => self.error_at(
                            "goal.tip_height",
                            format!(
                                "the tip cannot reach {} m: the pivot is at height {} and the arm reaches {} m",
                                goal.tip_height,
                                params.pivot[1],
                                arm.reach()
                            ),
                        ),
                        other => {
                            self.problem_error(other, || self.pendulum_start_message(&arm, &start))
                        }
                    })
            }
            _ => Err(self.error_at("goal", "does not fit the system".into())),
        }
    }

    /// Why the car's start is invalid.
    fn car_start_message(&self, start: &[f32; 3]) -> String {
        let SystemSpec::Dubins(params) = self.system else {
            return String::new();
        };
        let body_radius = params.car_radius;
        let p = [start[0], start[1]];
        let radius = match self.overrides.get("params.car_radius") {
            Some(origin) => format!("car radius {body_radius}, from `{origin}`"),
            None => format!("car radius {body_radius}"),
        };
        if !start.iter().all(|v| v.is_finite()) {
            "must be finite numbers".to_string()
        } else if let Some(i) = self
            .obstacles
            .iter()
            .position(|o| o.hits_capsule(p, p, body_radius))
        {
            format!("the start {start:?} collides with `world.obstacles[{i}]` ({radius})")
        } else if !(p[0] - body_radius >= self.min[0]
            && p[0] + body_radius <= self.max[0]
            && p[1] - body_radius >= self.min[1]
            && p[1] + body_radius <= self.max[1])
        {
            format!(
                "the start {p:?} is outside the world {:?}..{:?} ({radius})",
                self.min, self.max
            )
        } else {
            format!("{}", ProblemError::StartInvalid)
        }
    }

    /// The index of the first obstacle for which `clear` (given a world
    /// holding only that obstacle) is false.
    fn blocking_obstacle(&self, clear: impl Fn(&World<'_>) -> bool) -> Option<usize> {
        self.obstacles.iter().position(|o| {
            World::new(self.min, self.max, std::slice::from_ref(o))
                .map(|w| !clear(&w))
                .unwrap_or(false)
        })
    }

    /// Why the trailer's start is invalid.
    fn trailer_start_message(&self, rig: &Trailer, start: &[f32; 4]) -> String {
        let hitch = rig.hitch_angle(start);
        let limit = rig.params().jackknife_limit;
        if !start.iter().all(|v| v.is_finite()) {
            "must be finite numbers".to_string()
        } else if hitch.abs() > limit {
            format!(
                "the start's hitch angle θ1 − θ2 = {hitch:.3} rad exceeds the jackknife limit {limit:.3} rad"
            )
        } else if let Some(i) =
            self.blocking_obstacle(|w| rig.bodies(start).iter().all(|b| w.rect_clear(b, 0.0)))
        {
            format!("the start {start:?} puts the tractor or the trailer on `world.obstacles[{i}]`")
        } else {
            format!(
                "the start {start:?} puts the tractor or the trailer outside the world {:?}..{:?}",
                self.min, self.max
            )
        }
    }

    /// Why the pendulum's start is invalid.
    fn pendulum_start_message(&self, arm: &DoublePendulum, start: &[f32; 4]) -> String {
        let w = arm.params().velocity_max;
        if !start.iter().all(|v| v.is_finite()) {
            "must be finite numbers".to_string()
        } else if start[1].abs() > w || start[3].abs() > w {
            format!("the start's rates ω1, ω2 must be within velocity_max = {w} rad/s")
        } else if let Some(i) = self.blocking_obstacle(|world| arm.links_clear(world, start)) {
            format!("the start {start:?} puts a link on `world.obstacles[{i}]`")
        } else {
            format!("{}", ProblemError::StartInvalid)
        }
    }

    fn param_error(&self, e: ParamError) -> SceneError {
        let got = self
            .system
            .params()
            .get(e.field)
            .map(|v| format!(" (got {v})"))
            .unwrap_or_default();
        self.error_at(
            &format!("params.{}", e.field),
            format!("must be {}{got}", e.expected),
        )
    }

    fn start_array<const N: usize>(&self) -> Result<[f32; N], SceneError> {
        <[f32; N]>::try_from(self.start.as_slice()).map_err(|_| {
            self.error_at(
                "start.state",
                format!("needs {N} numbers, got {}", self.start.len()),
            )
        })
    }

    /// The goal checks of the core, split per field for a precise message.
    fn check_goal(&self) -> Result<(), SceneError> {
        let SceneGoal::Position(g) = &self.goal else {
            return Ok(());
        };
        if !(g.center.iter().all(|v| v.is_finite())) {
            return Err(self.error_at("goal.position", "must be finite numbers".into()));
        }
        if !(g.radius.is_finite() && g.radius > 0.0) {
            return Err(self.error_at(
                "goal.radius",
                format!("must be positive (got {})", g.radius),
            ));
        }
        if let Some((h, tol)) = g.heading {
            if !h.is_finite() {
                return Err(self.error_at("goal.heading", format!("must be finite (got {h})")));
            }
            if !(tol.is_finite() && tol > 0.0) {
                return Err(self.error_at(
                    "goal.heading_tolerance",
                    format!("must be positive (got {tol})"),
                ));
            }
        }
        Ok(())
    }

    fn problem_error(&self, e: ProblemError, start_message: impl FnOnce() -> String) -> SceneError {
        match e {
            ProblemError::StartInvalid => self.error_at("start.state", start_message()),
            ProblemError::GoalUnreachable => match self.goal {
                SceneGoal::Position(g) => self.error_at(
                    "goal.position",
                    format!(
                        "the goal disc (centre {:?}, radius {}) lies outside the world {:?}..{:?}",
                        g.center, g.radius, self.min, self.max
                    ),
                ),
                SceneGoal::TipHeight(_) => self.error_at("goal.tip_height", format!("{e}")),
            },
            ProblemError::GoalMalformed => self.error_at("goal", format!("{e}")),
            ProblemError::BadPropagation => {
                let p = &self.propagation;
                let (field, message) = if !(p.step.is_finite() && p.step > 0.0) {
                    (
                        "propagation.step",
                        format!("must be positive (got {})", p.step),
                    )
                } else if p.min_steps < 1 {
                    ("propagation.min_steps", "must be at least 1 (got 0)".into())
                } else {
                    (
                        "propagation.max_steps",
                        format!(
                            "must be at least `min_steps` (got max_steps = {}, min_steps = {})",
                            p.max_steps, p.min_steps
                        ),
                    )
                };
                self.error_at(field, message)
            }
            other => self.error_at("", format!("{other}")),
        }
    }

    /// The scene file as named when loaded.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The system and its resolved parameters.
    pub fn system(&self) -> &SystemSpec {
        &self.system
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The start state's coordinates.
    pub fn start(&self) -> &[f32] {
        &self.start
    }

    /// The goal region.
    pub fn goal(&self) -> &SceneGoal {
        &self.goal
    }

    /// The propagation settings, defaults filled in.
    pub fn propagation(&self) -> &Propagation {
        &self.propagation
    }

    /// The `[planner]` defaults.
    pub fn planner(&self) -> &PlannerDefaults {
        &self.planner
    }

    /// The line of a field path in the file, if it is there.
    pub fn line_of(&self, field: &str) -> Option<usize> {
        lookup(&self.lines, field)
    }
}

/// The goal of `doc` for `system`: a disc (with an optional heading
/// tolerance) for the car and the trailer, a tip altitude for the pendulum.
/// Fields of the other kind are refused by name. `near(line_field, field,
/// message)` makes an error about `field` at the line of `line_field`.
fn goal_of(
    system: &SystemSpec,
    doc: &GoalDoc,
    near: &dyn Fn(&str, &str, String) -> SceneError,
) -> Result<SceneGoal, SceneError> {
    let at = |field: &str, message: String| near(field, field, message);
    let name = system.name();
    if !system.position_goal() {
        let stray = [
            ("goal.position", doc.position.is_some()),
            ("goal.radius", doc.radius.is_some()),
            ("goal.heading", doc.heading.is_some()),
            ("goal.heading_tolerance", doc.heading_tolerance.is_some()),
        ];
        if let Some((field, _)) = stray.iter().find(|(_, set)| *set) {
            return Err(at(
                field,
                format!("system `{name}` has no position goal; give `goal.tip_height` (m) only"),
            ));
        }
        let tip_height = doc.tip_height.ok_or_else(|| {
            at(
                "goal.tip_height",
                format!("missing (required): the altitude the tip of `{name}` must reach, m"),
            )
        })?;
        return Ok(SceneGoal::TipHeight(PendulumGoal { tip_height }));
    }
    if doc.tip_height.is_some() {
        return Err(at(
            "goal.tip_height",
            format!("system `{name}` has a position goal (`position`, `radius`), not a tip height"),
        ));
    }
    let position = doc
        .position
        .ok_or_else(|| at("goal.position", "missing (required)".into()))?;
    let radius = doc
        .radius
        .ok_or_else(|| at("goal.radius", "missing (required)".into()))?;
    let heading = match (doc.heading, doc.heading_tolerance) {
        (None, None) => None,
        (Some(h), Some(tol)) => Some((h, tol)),
        (Some(_), None) => {
            return Err(near(
                "goal.heading",
                "goal.heading_tolerance",
                "missing: `goal.heading` needs `goal.heading_tolerance` (rad)".into(),
            ))
        }
        (None, Some(_)) => {
            return Err(near(
                "goal.heading_tolerance",
                "goal.heading",
                "missing: `goal.heading_tolerance` needs `goal.heading` (rad)".into(),
            ))
        }
    };
    Ok(SceneGoal::Position(PositionGoal {
        center: position,
        radius,
        heading,
    }))
}

/// Turns a serde error (path, message) into (field path, message) in the
/// scene's own words: `missing field `x`` at `a.b` becomes field `a.b.x`,
/// `unknown field `x`` names `a.b.x` too.
fn describe_serde_error(path: &str, message: &str) -> (String, String) {
    let path = if path == "." { "" } else { path };
    let join = |name: &str| {
        if path.is_empty() {
            name.to_string()
        } else {
            format!("{path}.{name}")
        }
    };
    let quoted = |m: &str| m.split('`').nth(1).map(str::to_string);
    let message = message.trim();
    if let Some(rest) = message.strip_prefix("missing field") {
        if let Some(name) = quoted(rest) {
            return (join(&name), "missing (required)".to_string());
        }
    }
    if let Some(rest) = message.strip_prefix("unknown field") {
        if let Some(name) = quoted(rest) {
            let known = rest
                .split_once("expected")
                .map(|(_, k)| format!("; expected {}", k.trim()))
                .unwrap_or_default();
            let field = if path.ends_with(&name) {
                path.to_string()
            } else {
                join(&name)
            };
            return (field, format!("unknown field{known}"));
        }
    }
    if let Some(rest) = message.strip_prefix("unknown variant") {
        let known = rest
            .split_once("expected")
            .map(|(_, k)| format!("; expected {}", k.trim()))
            .unwrap_or_default();
        let name = quoted(rest).unwrap_or_default();
        return (path.to_string(), format!("unknown kind `{name}`{known}"));
    }
    (path.to_string(), message.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = "system = \"dubins\"\n[params]\nturn_rate = 0.8\n[world]\nmin = [0, 0]\nmax = [10, 10]\nobstacles = [\n  { circle = { center = [5, 5], radius = 1 } },\n]\n[start]\nstate = [1, 1, 0]\n[goal]\nposition = [9, 9]\nradius = 0.5\n";

    #[test]
    fn fields_map_to_their_lines() {
        let s = Scene::parse(SCENE, "s.toml").unwrap();
        assert_eq!(s.line_of("system"), Some(1));
        assert_eq!(s.line_of("params.turn_rate"), Some(3));
        assert_eq!(s.line_of("world.obstacles[0]"), Some(8));
        assert_eq!(s.line_of("world.obstacles[0].circle.radius"), Some(8));
        assert_eq!(s.line_of("goal.radius"), Some(14));
        assert_eq!(
            s.line_of("goal.heading"),
            Some(12),
            "falls back to the table"
        );
        assert_eq!(s.line_of("nothing"), None);
    }

    #[test]
    fn defaults_are_filled_in() {
        let s = Scene::parse(SCENE, "s.toml").unwrap();
        let SystemSpec::Dubins(p) = *s.system() else {
            panic!("a Dubins scene")
        };
        assert_eq!(p.turn_rate, 0.8);
        assert_eq!(
            DubinsParams {
                turn_rate: 1.38,
                ..p
            },
            DubinsParams::default()
        );
        assert_eq!(*s.propagation(), Propagation::default());
        assert_eq!(*s.planner(), PlannerDefaults::default());
        assert_eq!(s.start(), &[1.0, 1.0, 0.0]);
        assert!(matches!(s.problem(), Ok(SceneProblem::Dubins(_))));
    }

    #[test]
    fn a_refused_override_leaves_the_scene_unchanged() {
        let mut s = Scene::parse(SCENE, "s.toml").unwrap();
        // A car too big for its start: refused, and the old radius kept.
        let e = s.set_param("car_radius", 2.0).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("start.state"));
        let SystemSpec::Dubins(p) = *s.system() else {
            panic!("a Dubins scene")
        };
        assert_eq!(p.car_radius, DubinsParams::default().car_radius);
        let e = s.set_param("turn_rate", 0.0).unwrap_err();
        assert!(e.to_string().contains("--set turn_rate=0"), "{e}");
        assert_eq!(e.line, None);
        s.set_param("turn_rate", 3.0).unwrap();
        let SystemSpec::Dubins(p) = *s.system() else {
            panic!("a Dubins scene")
        };
        assert_eq!(p.turn_rate, 3.0);
    }

    #[test]
    fn pendulum_and_trailer_scenes_take_their_own_goals_and_defaults() {
        let pendulum = "system = \"pendulum\"\n[params]\nmodel = \"paper\"\npivot = [0, 0.5]\n[world]\nmin = [-3, -3]\nmax = [3, 3]\n[start]\nstate = [0, 0, 0, 0]\n[goal]\ntip_height = 1.0\n[propagation]\nmax_steps = 10\n";
        let s = Scene::parse(pendulum, "p.toml").unwrap();
        let SystemSpec::Pendulum(p) = *s.system() else {
            panic!("a pendulum scene")
        };
        assert_eq!((p.model, p.pivot), (PendulumModel::Paper, [0.0, 0.5]));
        assert_eq!(
            *s.propagation(),
            Propagation {
                max_steps: 10,
                ..DoublePendulum::default_propagation()
            }
        );
        assert_eq!(
            *s.goal(),
            SceneGoal::TipHeight(PendulumGoal { tip_height: 1.0 })
        );
        assert!(matches!(s.problem(), Ok(SceneProblem::Pendulum(_))));
        let e = Scene::parse(&pendulum.replace("tip_height = 1.0", ""), "p.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("goal.tip_height"));

        let trailer = "system = \"trailer\"\n[world]\nmin = [0, 0]\nmax = [16, 16]\n[start]\nstate = [3, 3, 0, 0]\n[goal]\nposition = [12, 12]\nradius = 1\n";
        let s = Scene::parse(trailer, "t.toml").unwrap();
        assert_eq!(*s.propagation(), Trailer::default_propagation());
        assert!(matches!(s.problem(), Ok(SceneProblem::Trailer(_))));
        let e = Scene::parse(&trailer.replace("radius = 1\n", ""), "t.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml:7: field `goal.radius`: missing (required)"
        );
    }

    #[test]
    fn nan_infinities_and_huge_floats_are_named_where_they_are() {
        for (from, to, expected) in [
            (
                "turn_rate = 0.8",
                "turn_rate = nan",
                "s.toml:3: field `params.turn_rate`: NaN and infinities are not allowed (got `nan`)",
            ),
            (
                "radius = 0.5",
                "radius = +inf",
                "s.toml:14: field `goal.radius`: NaN and infinities are not allowed (got `+inf`)",
            ),
            (
                "center = [5, 5]",
                "center = [5, -nan]",
                "s.toml:8: field `world.obstacles[0].circle.center[1]`: NaN and infinities are not allowed (got `-nan`)",
            ),
            (
                "max = [10, 10]",
                "max = [10, 4e38]",
                "s.toml:6: field `world.max[1]`: `4e38` is out of range: scene numbers are 32-bit floats, at most 3.4028235e38 in magnitude",
            ),
        ] {
            assert!(SCENE.contains(from), "{from}");
            let e = Scene::parse(&SCENE.replace(from, to), "s.toml").unwrap_err();
            assert_eq!(e.to_string(), expected);
        }
        let mut s = Scene::parse(SCENE, "s.toml").unwrap();
        let e = s.set_param("turn_rate", f64::NAN).unwrap_err();
        assert!(
            e.to_string().contains("NaN and infinities are not allowed"),
            "{e}"
        );
        let e = s.set_param("turn_rate", 1e300).unwrap_err();
        assert!(e.to_string().contains("out of range"), "{e}");
    }

    #[test]
    fn too_many_obstacles_or_bytes_are_refused_by_name() {
        let many = "{ circle = { center = [5, 5], radius = 1 } },\n".repeat(MAX_OBSTACLES + 1);
        let text = SCENE.replace("  { circle = { center = [5, 5], radius = 1 } },\n", &many);
        let e = Scene::parse(&text, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("world.obstacles"));
        assert!(e.message.contains("more than the 100000"), "{e}");
        let huge = format!("{SCENE}#{}\n", "x".repeat(MAX_SCENE_BYTES));
        let e = Scene::parse(&huge, "s.toml").unwrap_err();
        assert!(
            e.to_string().starts_with("s.toml: the scene file has"),
            "{e}"
        );
    }

    #[test]
    fn serde_messages_become_field_paths() {
        assert_eq!(
            describe_serde_error("world", "missing field `max`"),
            ("world.max".to_string(), "missing (required)".to_string())
        );
        assert_eq!(
            describe_serde_error(".", "missing field `goal`").0,
            "goal".to_string()
        );
        let (f, m) = describe_serde_error(
            "goal",
            "unknown field `colour`, expected `position` or `radius`",
        );
        assert_eq!(f, "goal.colour");
        assert!(m.contains("expected `position` or `radius`"), "{m}");
    }
}
