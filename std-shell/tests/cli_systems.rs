//! `l4kde plan` on every system, planner and selector: each planner solves
//! each shipped scene of each system, its JSON carries the improvements and
//! the resolved planner parameters, and its path re-simulates through the
//! core's dynamics and validity checks from the start into the goal. The
//! learned and exact selectors plan the car, the learned one the pendulum;
//! what a system or a planner
//! cannot do is refused with a message and a non-zero exit.
//!
//! Every run is bounded by `--max-iterations` (most also end at their first
//! solution, `--first-solution`) with a fixed seed, never by time, so the
//! outcomes are the same however loaded the machine is.

use l4kde::report::PlanResult;
use l4kde::scene::{Scene, SceneProblem};
use l4kde_core::prelude::*;
use l4kde_core::system::Vector;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod cli_common;

use cli_common::{l4kde, plan_json, scene_path};

const PLANNERS: [&str; 6] = ["rrt", "anytime-rrt", "ao-rrt", "sst", "sst-star", "ao-est"];
const SCENES: [&str; 3] = [
    "dubins_forest.toml",
    "pendulum_obstacles.toml",
    "trailer_walls.toml",
];

/// The committed Dubins network.
fn dubins_weights() -> PathBuf {
    committed_weights("dubins.l4w")
}

/// A committed weights file, `weights/NAME`.
fn committed_weights(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../weights")
        .join(name)
}

/// Runs `plan` on a shipped scene with `args` and `--weights weights`.
fn plan_with_weights(scene: &str, args: &[&str], weights: &Path) -> PlanResult {
    let mut with_file = args.to_vec();
    with_file.extend_from_slice(&["--weights", weights.to_str().unwrap()]);
    plan(scene, &with_file).1
}

/// Runs `plan` on a shipped scene; returns the JSON and the parsed result.
fn plan(scene: &str, extra: &[&str]) -> (Value, PlanResult) {
    let text = plan_json(scene, extra);
    (
        serde_json::from_str(&text).unwrap(),
        serde_json::from_str(&text).unwrap(),
    )
}

/// Runs `plan` expecting a refusal; returns stderr.
fn refused(scene: &Path, extra: &[&str], needles: &[&str]) -> String {
    let mut args = vec!["plan", scene.to_str().unwrap(), "--max-iterations", "100"];
    args.extend_from_slice(extra);
    let out = l4kde(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "{args:?} was accepted");
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` not in: {stderr}");
    }
    stderr
}

/// Re-simulates `result.path` from the problem's start with the system's
/// `step` at the propagation step, checking every step's motion and state
/// with the core's validity checks, each stored state against the
/// re-simulated one, the durations against the cost, and the end against
/// the goal.
fn replay<S: System>(problem: &Problem<'_, S>, result: &PlanResult) {
    let sys = problem.system();
    let world = problem.world();
    let p = result.propagation;
    assert_eq!(p, *problem.propagation());
    let state = |v: &[f32]| {
        let mut x = S::State::default();
        assert_eq!(v.len(), S::State::DIM);
        x.as_mut().copy_from_slice(v);
        x
    };
    let first = &result.path[0];
    assert_eq!((first.control.as_ref(), first.duration), (None, 0.0));
    let mut x = state(&first.state);
    assert_eq!(&x, problem.start());
    let mut total = 0.0f64;
    for (i, entry) in result.path.iter().enumerate().skip(1) {
        let mut u = S::Control::default();
        u.as_mut()
            .copy_from_slice(entry.control.as_deref().expect("a control"));
        assert!(
            sys.control_valid(&u),
            "edge {i}: control {u:?} out of bounds"
        );
        let steps = (entry.duration / p.step).round();
        assert!(
            (steps * p.step - entry.duration).abs() < 1e-4,
            "whole steps"
        );
        assert!(steps >= f32::from(p.min_steps) && steps <= f32::from(p.max_steps));
        for _ in 0..steps as usize {
            let mut next = sys.step(&x, &u, p.step);
            sys.normalize(&mut next);
            assert!(
                sys.transition_valid(world, &x, &next, &u, p.step),
                "edge {i}: the motion from {x:?} collides"
            );
            assert!(sys.state_valid(world, &next), "edge {i}: {next:?} invalid");
            x = next;
        }
        let stored = state(&entry.state);
        let gap = x
            .as_ref()
            .iter()
            .zip(stored.as_ref())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(gap < 1e-4, "edge {i}: replayed {x:?}, stored {stored:?}");
        x = stored;
        total += f64::from(entry.duration);
    }
    assert!(problem.in_goal(&x), "the path ends outside the goal: {x:?}");
    let cost = f64::from(result.cost.unwrap());
    assert!(
        (total - cost).abs() < 1e-3 * (1.0 + cost),
        "{total} vs {cost}"
    );
}

/// [`replay`] on the shipped scene's own problem.
fn replay_scene(scene: &str, result: &PlanResult) {
    let scene = Scene::load(&scene_path(scene)).unwrap();
    match scene.problem().unwrap() {
        SceneProblem::Dubins(p) => replay(&p, result),
        SceneProblem::Pendulum(p) => replay(&p, result),
        SceneProblem::Trailer(p) => replay(&p, result),
        _ => panic!("a system this test does not know"),
    }
}

/// The JSON fields of a solved run.
fn check_fields(json: &Value, planner: &str, selector: &str) {
    assert_eq!(json["planner"], planner);
    assert_eq!(json["selector"], selector);
    assert_eq!(json["solved"], true);
    let improvements = json["improvements"].as_array().expect("improvements");
    assert!(!improvements.is_empty());
    for i in improvements {
        for key in ["time_s", "iterations", "cost"] {
            assert!(i[key].is_number(), "improvement without `{key}`: {i}");
        }
    }
    let params = json["planner_params"].as_object().expect("planner_params");
    assert!(!params.is_empty(), "{planner}: no resolved parameters");
    assert!(json["params"].as_object().is_some_and(|p| !p.is_empty()));
}

#[test]
fn every_planner_solves_every_system() {
    for scene in SCENES {
        for planner in PLANNERS {
            let (json, r) = plan(
                scene,
                &[
                    "--planner",
                    planner,
                    "--seed",
                    "1",
                    "--max-iterations",
                    "60000",
                    "--first-solution",
                ],
            );
            assert!(r.solved, "{planner} on {scene}: {}", r.status);
            check_fields(&json, planner, "euclidean");
            replay_scene(scene, &r);
            assert_eq!(
                r.first_solution_iteration,
                Some(r.iterations),
                "--first-solution ends there"
            );
        }
    }
}

#[test]
fn anytime_planners_report_each_improvement() {
    for planner in ["anytime-rrt", "ao-rrt", "sst-star"] {
        let (json, r) = plan(
            "dubins_forest.toml",
            &[
                "--planner",
                planner,
                "--seed",
                "3",
                "--max-iterations",
                "6000",
            ],
        );
        assert_eq!(r.status, "stopped", "{planner} runs to its budget");
        assert_eq!(r.iterations, 6000);
        check_fields(&json, planner, "euclidean");
        let costs: Vec<f32> = r.improvements.iter().map(|i| i.cost).collect();
        assert!(costs.len() >= 2, "{planner}: {costs:?}");
        assert!(
            costs.windows(2).all(|w| w[1] < w[0]),
            "{planner}: {costs:?}"
        );
        assert_eq!(r.cost, costs.last().copied());
        replay_scene("dubins_forest.toml", &r);
    }
}

#[test]
fn planner_parameters_resolve_and_report() {
    // SST's radii come from the problem; a nested SST* parameter is set by
    // its short name; booleans take true/false.
    let (json, _) = plan(
        "dubins_forest.toml",
        &["--planner", "sst", "--max-iterations", "10"],
    );
    let radius = json["planner_params"]["selection_radius"].as_f64().unwrap();
    assert!(
        radius > 0.25,
        "problem-relative radius, not the default: {radius}"
    );
    let (json, _) = plan(
        "dubins_forest.toml",
        &[
            "--planner",
            "sst-star",
            "--param",
            "witness_radius=0.3",
            "--param",
            "shrink=0.9",
            "--max-iterations",
            "10",
        ],
    );
    let p = &json["planner_params"];
    assert_eq!(p["sst"]["witness_radius"].as_f64().unwrap() as f32, 0.3);
    assert_eq!(p["shrink"].as_f64().unwrap() as f32, 0.9);
    let (json, _) = plan(
        "dubins_forest.toml",
        &[
            "--planner",
            "anytime-rrt",
            "--param",
            "reject_samples=false",
            "--max-iterations",
            "10",
        ],
    );
    assert_eq!(json["planner_params"]["reject_samples"], false);
}

#[test]
fn learned_and_exact_selectors_plan_the_car() {
    for selector in ["learned", "exact"] {
        for planner in ["rrt", "anytime-rrt", "ao-rrt", "sst", "sst-star"] {
            let (json, r) = plan(
                "dubins_forest.toml",
                &[
                    "--planner",
                    planner,
                    "--selector",
                    selector,
                    "--seed",
                    "2",
                    "--max-iterations",
                    "40000",
                    "--first-solution",
                ],
            );
            assert!(r.solved, "{planner} with {selector}: {}", r.status);
            check_fields(&json, planner, selector);
            replay_scene("dubins_forest.toml", &r);
        }
    }
}

#[test]
fn learned_selector_plans_the_trailer_with_its_compiled_in_network() {
    // Seed 10 solves at iteration 462 with the committed network and its
    // excess weight (seeds 1–9 within 3 300).
    let (json, r) = plan(
        "trailer_walls.toml",
        &[
            "--planner",
            "rrt",
            "--selector",
            "learned",
            "--seed",
            "10",
            "--max-iterations",
            "5000",
            "--first-solution",
        ],
    );
    assert!(r.solved, "rrt with learned on the trailer: {}", r.status);
    check_fields(&json, "rrt", "learned");
    replay_scene("trailer_walls.toml", &r);
}

#[test]
fn the_trailer_network_scores_with_its_excess_weight() {
    let args = [
        "--planner",
        "rrt",
        "--selector",
        "learned",
        "--seed",
        "3",
        "--max-iterations",
        "400",
    ];
    let excess = |json: &Value| {
        json["selection"]["excess_weight"]
            .as_f64()
            .map(|w| w as f32)
    };
    let (json, default) = plan("trailer_walls.toml", &args);
    assert_eq!(excess(&json), Some(0.1));
    // The same network from its file scores with 1 unless told otherwise.
    let file = committed_weights("trailer.l4w");
    let mut with_file = args.to_vec();
    with_file.extend_from_slice(&["--weights", file.to_str().unwrap()]);
    let (json, full) = plan("trailer_walls.toml", &with_file);
    assert_eq!(excess(&json), Some(1.0));
    with_file.extend_from_slice(&["--excess-weight", "0.1"]);
    let (_, weighted) = plan("trailer_walls.toml", &with_file);
    assert_eq!(weighted.digest, default.digest);
    assert_ne!(
        full.digest, default.digest,
        "the weight changes the choices"
    );
    // The car's network keeps the clamp; the other selectors report none.
    let (json, _) = plan(
        "dubins_forest.toml",
        &["--selector", "learned", "--max-iterations", "50"],
    );
    assert_eq!(excess(&json), Some(1.0));
    let (json, _) = plan("dubins_forest.toml", &["--max-iterations", "50"]);
    assert_eq!(excess(&json), None);
}

#[test]
fn a_weights_file_replaces_the_compiled_in_network() {
    let weights = dubins_weights();
    let args = [
        "--selector",
        "learned",
        "--seed",
        "4",
        "--max-iterations",
        "2000",
    ];
    let (_, embedded) = plan("dubins_forest.toml", &args);
    let loaded = plan_with_weights("dubins_forest.toml", &args, &weights);
    assert_eq!(
        embedded.digest, loaded.digest,
        "the committed file is the compiled-in network"
    );
}

/// The committed torque-conditioned pendulum network plans an arm with
/// torque limits no network was trained on, to a valid solution, as the
/// compiled-in single-torque network does (which of the two is faster
/// there is measured over 20 seeds in `weights/README.md`, not on one).
#[test]
fn the_torque_conditioned_pendulum_network_plans_other_torques() {
    let weights = committed_weights("pendulum_torques.l4w");
    let args = [
        "--selector",
        "learned",
        "--seed",
        "1",
        "--max-iterations",
        "5000",
        "--first-solution",
        "--set",
        "torque1_max=7",
        "--set",
        "torque2_max=3.5",
    ];
    let (_, compiled_in) = plan("pendulum_obstacles.toml", &args);
    let conditioned = plan_with_weights("pendulum_obstacles.toml", &args, &weights);
    assert!(compiled_in.solved && conditioned.solved);
    assert_ne!(
        compiled_in.digest, conditioned.digest,
        "the two networks grow different trees"
    );
    replay_scene("pendulum_obstacles.toml", &compiled_in);
    replay_scene("pendulum_obstacles.toml", &conditioned);
}

#[test]
fn records_the_transitions_of_the_tree() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("online.csv");
    let scene = scene_path("dubins_forest.toml");
    let run = || {
        let out = l4kde(&[
            "plan",
            scene.to_str().unwrap(),
            "--max-iterations",
            "500",
            "--record-transitions",
            csv.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let stdout = run();
    assert!(stdout.contains("recorded"), "{stdout}");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    run();
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len() - 1, 2 * (rows - 1), "appended, one header");
    assert!(lines[0].contains("cost"), "{}", lines[0]);
    // A file of another system's rows is refused after the run.
    let pendulum = scene_path("pendulum_obstacles.toml");
    refused(
        &pendulum,
        &["--record-transitions", csv.to_str().unwrap()],
        &["--record-transitions", "header"],
    );
}

#[test]
fn the_learned_selector_plans_the_pendulum_and_records_its_tree() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pendulum.csv");
    let (json, result) = plan(
        "pendulum_obstacles.toml",
        &[
            "--selector",
            "learned",
            "--planner",
            "ao-rrt",
            "--seed",
            "1",
            "--max-iterations",
            "5000",
            "--first-solution",
            "--record-transitions",
            csv.to_str().unwrap(),
        ],
    );
    assert!(result.solved, "{json}");
    assert_eq!(json["selector"], "learned", "{json}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("theta1_0,") && header.ends_with(",torque2_max,cost"),
        "{header}"
    );
    assert!(lines.count() > 10);
}

#[test]
fn draws_the_pendulum_and_the_trailer() {
    let dir = tempfile::tempdir().unwrap();
    for (scene, file) in [
        ("pendulum_obstacles.toml", "p.svg"),
        ("trailer_walls.toml", "t.png"),
    ] {
        let out_file = dir.path().join(file);
        let flag = if file.ends_with("svg") {
            "--svg"
        } else {
            "--png"
        };
        plan(
            scene,
            &["--max-iterations", "3000", flag, out_file.to_str().unwrap()],
        );
        let bytes = std::fs::read(&out_file).unwrap();
        assert!(bytes.len() > 1000, "{file}: {} bytes", bytes.len());
    }
}

#[test]
fn what_cannot_be_planned_is_refused() {
    let dubins = scene_path("dubins_forest.toml");
    let pendulum = scene_path("pendulum_obstacles.toml");
    refused(
        &dubins,
        &["--planner", "prm"],
        &["--planner", "unknown planner `prm`", "sst-star", "ao-est"],
    );
    refused(
        &dubins,
        &["--planner", "ao-est", "--selector", "learned"],
        &["--selector `learned`", "AO-EST", "density"],
    );
    refused(
        &dubins,
        &["--planner", "ao-est", "--selector", "exact"],
        &["AO-EST", "`exact`"],
    );
    refused(
        &pendulum,
        &["--selector", "exact"],
        &["--selector `exact`", "pendulum", "no exact"],
    );
    // Every system has a compiled-in network now; a network made for
    // another system is refused by name.
    refused(
        &pendulum,
        &[
            "--selector",
            "learned",
            "--weights",
            dubins_weights().to_str().unwrap(),
        ],
        &["--weights", "dubins"],
    );
    refused(
        &dubins,
        &["--selector", "magic"],
        &["unknown selector `magic`"],
    );
    refused(
        &dubins,
        &["--weights", dubins_weights().to_str().unwrap()],
        &["--weights is for the learned selector"],
    );
    refused(
        &dubins,
        &["--planner", "sst", "--param", "selection_radius=-1"],
        &["--param selection_radius=-1", "positive", "sst"],
    );
}

#[test]
fn bad_weights_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let dubins = scene_path("dubins_forest.toml");
    let good = std::fs::read(dubins_weights()).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let learned = |file: &Path| {
        vec![
            "--selector".to_string(),
            "learned".to_string(),
            "--weights".to_string(),
            file.to_str().unwrap().to_string(),
        ]
    };
    let run = |scene: &Path, file: &Path, needles: &[&str]| {
        let args = learned(file);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(scene, &args, needles);
    };
    let garbage = write(
        "garbage.l4w",
        b"this is not a network at all, not even close",
    );
    run(&dubins, &garbage, &["--weights", "garbage.l4w", "magic"]);
    let mut corrupt = good.clone();
    let mid = corrupt.len() / 2;
    corrupt[mid] ^= 0x55;
    let corrupt = write("corrupt.l4w", &corrupt);
    run(&dubins, &corrupt, &["corrupt.l4w", "checksum"]);
    let truncated = write("short.l4w", &good[..6]);
    run(&dubins, &truncated, &["short.l4w", "truncated"]);
    let missing = dir.path().join("missing.l4w");
    run(&dubins, &missing, &["missing.l4w", "cannot read"]);
    // A car's network for the trailer.
    run(
        &scene_path("trailer_walls.toml"),
        &dubins_weights(),
        &["dubins.l4w", "another system"],
    );
}

#[test]
fn bad_system_scenes_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        // (scene, text, replacement, expected location, words)
        (
            "pendulum_obstacles.toml",
            "model = \"paper\"",
            "model = \"rigid\"",
            ":9: field `params.model`",
            "unknown variant",
        ),
        (
            "pendulum_obstacles.toml",
            "tip_height = 1.5 ",
            "tip_height = 2.5 ",
            ":28: field `goal.tip_height`",
            "cannot reach",
        ),
        (
            "pendulum_obstacles.toml",
            "tip_height = 1.5 ",
            "position = [0.0, 1.0] ",
            ":28: field `goal.position`",
            "tip_height",
        ),
        (
            "pendulum_obstacles.toml",
            "state = [0.0, 0.0, 0.0, 0.0]",
            "state = [0.0, 0.0, 0.0]",
            ":25: field `start.state`",
            "4 numbers",
        ),
        (
            "pendulum_obstacles.toml",
            "state = [0.0, 0.0, 0.0, 0.0]",
            "state = [3.14159, 0.0, 3.14159, 0.0]",
            ":25: field `start.state`",
            "obstacles[0]",
        ),
        (
            "trailer_walls.toml",
            "state = [2.5, 2.5, 0.0, 0.0]",
            "state = [2.5, 2.5, 0.0, 1.5]",
            ":22: field `start.state`",
            "jackknife",
        ),
        (
            "trailer_walls.toml",
            "state = [2.5, 2.5, 0.0, 0.0]",
            "state = [5.0, 5.2, 0.0, 0.0]",
            ":22: field `start.state`",
            "obstacles[0]",
        ),
        (
            "trailer_walls.toml",
            "radius = 1.0",
            "tip_height = 1.0",
            ":26: field `goal.tip_height`",
            "position goal",
        ),
        (
            "trailer_walls.toml",
            "jackknife_limit = 1.0472",
            "jackknife_limit = 4.0",
            ":9: field `params.jackknife_limit`",
            "(0, π)",
        ),
    ];
    for (i, (scene, from, to, location, words)) in cases.iter().enumerate() {
        let text = std::fs::read_to_string(scene_path(scene)).unwrap();
        assert!(text.contains(from), "case {i}: `{from}` not in {scene}");
        let path = dir.path().join(format!("case{i}.toml"));
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let location = format!("case{i}.toml{location}");
        refused(&path, &[], &[&location, words]);
    }
}
