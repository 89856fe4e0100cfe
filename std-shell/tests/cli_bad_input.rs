//! Bad input to `l4kde plan`: every malformed scene and every bad option is
//! refused with a non-zero exit code, no panic, and a message on stderr
//! that names the file, the line and the field.

use std::path::Path;
use std::process::{Command, Output};

/// A valid scene; each case below breaks one thing in it.
const GOOD: &str = r#"system = "dubins"
[params]
turn_rate = 1.0
[world]
min = [0.0, 0.0]
max = [20.0, 20.0]
obstacles = [
  { circle = { center = [6.0, 6.0], radius = 1.5 } },
  { rect = { min = [10.0, 0.0], max = [11.0, 12.0] } },
]
[start]
state = [2.0, 2.0, 0.0]
[goal]
position = [18.0, 18.0]
radius = 1.0
"#;

fn l4kde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_l4kde"))
        .args(args)
        .output()
        .expect("the l4kde binary runs")
}

fn plan(scene: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["plan", scene.to_str().unwrap(), "--max-iterations", "10"];
    args.extend_from_slice(extra);
    l4kde(&args)
}

/// Asserts that the run failed cleanly and that stderr has every `needle`.
fn refused(out: &Output, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "accepted; stderr: {stderr}");
    assert_eq!(
        out.status.code(),
        Some(1),
        "a clean exit, not a crash: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` not in: {stderr}");
    }
    stderr
}

#[test]
fn the_base_scene_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let out = plan(&path, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn malformed_scenes_name_file_line_and_field() {
    // (name, text to replace, replacement, line, field, words of the message)
    let cases: &[(&str, &str, &str, usize, &str, &str)] = &[
        (
            "negative_radius",
            "radius = 1.5",
            "radius = -1.5",
            8,
            "world.obstacles[0].circle.radius",
            "positive",
        ),
        (
            "zero_radius",
            "radius = 1.5",
            "radius = 0",
            8,
            "world.obstacles[0].circle.radius",
            "positive",
        ),
        (
            "nan_radius",
            "radius = 1.5",
            "radius = nan",
            8,
            "world.obstacles[0].circle.radius",
            "NaN and infinities are not allowed (got `nan`)",
        ),
        (
            // The finding: this was `invalid type: null, expected f32`.
            "nan_turn_rate",
            "turn_rate = 1.0",
            "turn_rate = nan",
            3,
            "params.turn_rate",
            "NaN and infinities are not allowed (got `nan`)",
        ),
        (
            "infinite_start",
            "state = [2.0, 2.0, 0.0]",
            "state = [2.0, -inf, 0.0]",
            12,
            "start.state[1]",
            "NaN and infinities are not allowed (got `-inf`)",
        ),
        (
            "beyond_f32",
            "radius = 1.5",
            "radius = 1e39",
            8,
            "world.obstacles[0].circle.radius",
            "out of range: scene numbers are 32-bit floats",
        ),
        (
            "nan_planner_param",
            "radius = 1.0\n",
            "radius = 1.0\n[planner]\ngoal_bias = nan\n",
            17,
            "planner.goal_bias",
            "NaN and infinities are not allowed",
        ),
        (
            "empty_rect",
            "max = [11.0, 12.0]",
            "max = [9.0, 12.0]",
            9,
            "world.obstacles[1].rect.max",
            "exceed",
        ),
        (
            "unknown_obstacle",
            "{ rect = {",
            "{ box = {",
            9,
            "world.obstacles[1]",
            "box",
        ),
        (
            "obstacle_typo",
            "center = [6.0, 6.0]",
            "centre = [6.0, 6.0]",
            8,
            "world.obstacles[0].circle.centre",
            "unknown field",
        ),
        (
            "missing_field",
            "radius = 1.0\n",
            "",
            13,
            "goal.radius",
            "missing",
        ),
        (
            "mistyped_field",
            "radius = 1.0",
            "radius = \"one\"",
            15,
            "goal.radius",
            "invalid type",
        ),
        (
            "mistyped_array",
            "min = [0.0, 0.0]",
            "min = [0.0]",
            5,
            "world.min",
            "length",
        ),
        (
            "unknown_field",
            "radius = 1.0\n",
            "radius = 1.0\ncolour = 3\n",
            16,
            "goal.colour",
            "unknown field",
        ),
        (
            "unknown_system",
            "\"dubins\"",
            "\"tricycle\"",
            1,
            "system",
            "supported: dubins, double-pendulum, trailer",
        ),
        (
            "empty_world",
            "max = [20.0, 20.0]",
            "max = [0.0, 20.0]",
            6,
            "world.max",
            "empty",
        ),
        (
            "start_in_obstacle",
            "state = [2.0, 2.0, 0.0]",
            "state = [6.0, 6.5, 0.0]",
            12,
            "start.state",
            "collides",
        ),
        (
            "start_outside",
            "state = [2.0, 2.0, 0.0]",
            "state = [-3.0, 2.0, 0.0]",
            12,
            "start.state",
            "outside the world",
        ),
        (
            "start_short",
            "state = [2.0, 2.0, 0.0]",
            "state = [2.0, 2.0]",
            12,
            "start.state",
            "3 numbers",
        ),
        (
            "goal_outside",
            "position = [18.0, 18.0]",
            "position = [30.0, 18.0]",
            14,
            "goal.position",
            "outside the world",
        ),
        (
            "goal_radius",
            "radius = 1.0",
            "radius = -1.0",
            15,
            "goal.radius",
            "positive",
        ),
        (
            "heading_alone",
            "radius = 1.0\n",
            "radius = 1.0\nheading = 1.0\n",
            16,
            "goal.heading_tolerance",
            "missing",
        ),
        (
            "bad_param",
            "turn_rate = 1.0",
            "turn_rate = -1.0",
            3,
            "params.turn_rate",
            "positive",
        ),
        (
            "unknown_param",
            "turn_rate = 1.0",
            "turn_rat = 1.0",
            3,
            "params.turn_rat",
            "known: axle_length",
        ),
        (
            "mistyped_param",
            "turn_rate = 1.0",
            "turn_rate = \"fast\"",
            3,
            "params.turn_rate",
            "invalid type",
        ),
        (
            "missing_table",
            "[start]\nstate = [2.0, 2.0, 0.0]\n",
            "",
            1,
            "start",
            "missing",
        ),
        (
            "propagation_step",
            "radius = 1.0\n",
            "radius = 1.0\n[propagation]\nstep = -0.1\n",
            17,
            "propagation.step",
            "positive",
        ),
        (
            "propagation_order",
            "radius = 1.0\n",
            "radius = 1.0\n[propagation]\nmin_steps = 5\nmax_steps = 2\n",
            18,
            "propagation.max_steps",
            "min_steps",
        ),
        (
            "propagation_zero",
            "radius = 1.0\n",
            "radius = 1.0\n[propagation]\nmin_steps = 0\n",
            17,
            "propagation.min_steps",
            "at least 1",
        ),
        (
            "propagation_range",
            "radius = 1.0\n",
            "radius = 1.0\n[propagation]\nmax_steps = 70000\n",
            17,
            "propagation.max_steps",
            "u16",
        ),
        (
            "propagation_typo",
            "radius = 1.0\n",
            "radius = 1.0\n[propagation]\nsteps = 3\n",
            17,
            "propagation.steps",
            "unknown field",
        ),
        (
            "planner_param_type",
            "radius = 1.0\n",
            "radius = 1.0\n[planner]\ngoal_bias = \"x\"\n",
            17,
            "planner.goal_bias",
            "number",
        ),
        (
            "planner_param_range",
            "radius = 1.0\n",
            "radius = 1.0\n[planner]\ngoal_bias = 2.0\n",
            17,
            "planner.goal_bias",
            "[0, 1]",
        ),
        (
            "planner_param_unknown",
            "radius = 1.0\n",
            "radius = 1.0\n[planner]\nbias = 0.1\n",
            17,
            "planner.bias",
            "unknown parameter",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for &(name, from, to, line, field, words) in cases {
        assert!(GOOD.contains(from), "{name}: the base scene has `{from}`");
        let text = GOOD.replacen(from, to, 1);
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, &text).unwrap();
        let file = path.display().to_string();
        let out = plan(&path, &[]);
        refused(
            &out,
            &[
                &format!("{file}:{line}:"),
                &format!("field `{field}`"),
                words,
            ],
        );
    }
}

#[test]
fn a_toml_syntax_error_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("syntax.toml");
    std::fs::write(&path, GOOD.replacen("radius = 1.0", "radius = ", 1)).unwrap();
    refused(
        &plan(&path, &[]),
        &[&format!("{}:15:", path.display()), "TOML"],
    );
}

#[test]
fn bad_options_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let file = path.display().to_string();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--set", "turn_rate=-1"],
            &["field `params.turn_rate`", "positive", "--set turn_rate=-1"],
        ),
        (
            &["--set", "turnrate=1"],
            &["field `params.turnrate`", "known: axle_length"],
        ),
        (&["--set", "turn_rate"], &["NAME=VALUE"]),
        (
            &["--set", "car_radius=3"],
            &[
                &format!("{file}:12:"),
                "field `start.state`",
                "car radius 3, from `--set car_radius=3`",
            ],
        ),
        (&["--planner", "prm"], &["unknown planner `prm`", "rrt"]),
        (
            &["--selector", "magic"],
            &["unknown selector `magic`", "euclidean"],
        ),
        (
            &["--param", "goal_bias=2"],
            &["--param goal_bias=2", "[0, 1]"],
        ),
        (
            &["--param", "control_samples=0"],
            &["--param control_samples=0", "at least 1"],
        ),
        (
            &["--param", "control_samples=1.5"],
            &["--param control_samples=1.5", "u16"],
        ),
        (
            &["--param", "speed=1"],
            &["unknown parameter `speed`", "goal_bias"],
        ),
        (&["--capacity", "0"], &["--capacity"]),
        (&["--time-limit", "-1"], &["--time-limit", "positive"]),
        (&["--time-limit", "0"], &["--time-limit", "positive"]),
        (&["--time-limit", "nan"], &["--time-limit", "not NaN"]),
        (
            &["--set", "turn_rate=nan"],
            &["turn_rate=nan", "NaN and infinities"],
        ),
        (&["--param", "goal_bias=inf"], &["NaN and infinities"]),
        (&["--capacity", "50000001"], &["--capacity", "2..=50000000"]),
        (
            &["--selector", "learned", "--excess-weight", "-1"],
            &["--excess-weight", "not a finite number at least 0"],
        ),
        (
            &["--selector", "learned", "--excess-weight", "nan"],
            &["--excess-weight", "not a finite number at least 0"],
        ),
        (
            &["--excess-weight", "0.5"],
            &["--excess-weight is for the learned selector", "euclidean"],
        ),
    ];
    for (args, needles) in cases {
        let out = plan(&path, args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted");
        assert!(!stderr.contains("panicked"), "{stderr}");
        for n in *needles {
            assert!(stderr.contains(n), "{args:?}: `{n}` not in: {stderr}");
        }
    }
    let missing = dir.path().join("nope.toml");
    refused(
        &plan(&missing, &[]),
        &[&missing.display().to_string(), "cannot read"],
    );
}

/// Every size a user can ask for has a ceiling, and a request beyond it
/// is refused by name before anything is allocated or read.
#[test]
fn sizes_beyond_their_ceiling_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let scene = path.to_str().unwrap();
    let csv = dir.path().join("d.csv");
    let out = dir.path().join("o");
    let (csv, out) = (csv.to_str().unwrap(), out.to_str().unwrap());
    let cases: &[(&[&str], &str)] = &[
        (
            &["plan", scene, "--capacity", "1000000000000"],
            "--capacity must be in 2..=50000000",
        ),
        (
            &["plan", scene, "--record-ancestors", "65"],
            "--record-ancestors must be at most 64",
        ),
        (
            &["dataset", "--samples", "50000001", "--out", csv],
            "--samples must be in 1..=50000000",
        ),
        (
            &["dataset", "--samples", "0", "--out", csv],
            "--samples must be in 1..=50000000",
        ),
        (
            &["train", "--data", csv, "--hidden", "129"],
            "hidden width must be in 1..=128",
        ),
        (
            &["train", "--data", csv, "--depth", "8"],
            "depth must be in 1..=7",
        ),
        (
            &["evaluate", "--pairs", "20000000"],
            "at most 10000000 pairs",
        ),
        (
            &["bench", "--quick", "--jobs", "0", "--out", out],
            "--jobs must be in 1..=1024",
        ),
        (
            &["bench", "--quick", "--jobs", "5000", "--out", out],
            "--jobs must be in 1..=1024",
        ),
        (
            &[
                "bench",
                "--quick",
                "--seeds",
                "100000",
                "--turn-rates",
                "1,2,3,4,5,6,7,8,9,10",
                "--out",
                out,
            ],
            "more than the 10000000 one bench may make",
        ),
    ];
    for (args, needle) in cases {
        let out = l4kde(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: `{needle}` not in {stderr}"
        );
    }
    assert!(!Path::new(csv).exists(), "nothing written");
}

/// The finding: `--time-limit 1e20` panicked in `Duration::from_secs_f64`
/// (exit 101). A huge limit, or `inf`, is no limit.
#[test]
fn a_huge_time_limit_means_no_limit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    for limit in ["1e20", "inf", "1.7976931348623157e308", "1e9"] {
        let json = dir.path().join("r.json");
        let out = plan(
            &path,
            &["--time-limit", limit, "--json", json.to_str().unwrap()],
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "--time-limit {limit}: {stderr}");
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let expected = if limit == "1e9" {
            serde_json::json!(1e9)
        } else {
            serde_json::Value::Null
        };
        assert_eq!(r["limits"]["time_limit_s"], expected, "{limit}");
        assert_eq!(r["limits"]["max_iterations"], 10);
    }
}

#[test]
fn an_override_can_repair_a_file_value() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big_car.toml");
    // A 3 m car does not fit at the start...
    std::fs::write(
        &path,
        GOOD.replacen("turn_rate = 1.0", "car_radius = 3.0", 1),
    )
    .unwrap();
    refused(&plan(&path, &[]), &["field `start.state`", "car radius 3"]);
    // ...a 0.1 m one does; overrides apply before the scene is validated.
    let out = plan(&path, &["--set", "car_radius=0.1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
