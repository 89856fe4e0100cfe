//! `l4kde plan` end to end: the built binary plans shipped scenes, its JSON
//! has every field, the path replays through the core to the goal without
//! collision, and runs are deterministic.
//!
//! Every run here is bounded by `--max-iterations`, never by time, so the
//! results are the same on any machine however loaded.

use l4kde::report::PlanResult;
use l4kde::scene::{Scene, SceneProblem};
use l4kde_core::prelude::*;
mod cli_common;

use cli_common::{l4kde, plan_json, scene_path};

/// Runs `plan` on a shipped scene with `extra` arguments, returns the JSON
/// text and the parsed result.
fn plan(scene: &str, extra: &[&str]) -> (String, PlanResult) {
    let text = plan_json(scene, extra);
    let result: PlanResult = serde_json::from_str(&text).unwrap();
    (text, result)
}

/// `true` when the Dubins state `x` is in the scene's goal.
fn in_goal(scene: &Scene, x: &[f32; 3]) -> bool {
    match scene.problem().unwrap() {
        SceneProblem::Dubins(problem) => problem.in_goal(x),
        _ => panic!("a Dubins scene"),
    }
}

/// Replays `result.path` from the scene's start with the core's dynamics and
/// validity checks, at the propagation step; returns the final state.
fn replay(scene: &Scene, result: &PlanResult) -> [f32; 3] {
    let SceneProblem::Dubins(problem) = scene.problem().unwrap() else {
        panic!("a Dubins scene")
    };
    let car = problem.system();
    let world = problem.world();
    let dt = result.propagation.step;
    assert_eq!(dt, problem.propagation().step);
    let first = &result.path[0];
    assert_eq!(first.control, None);
    assert_eq!(first.duration, 0.0);
    let mut x: [f32; 3] = first.state.as_slice().try_into().unwrap();
    assert_eq!(&x, problem.start());
    for entry in &result.path[1..] {
        let u: [f32; 2] = entry.control.as_deref().unwrap().try_into().unwrap();
        assert!(car.control_valid(&u), "control {u:?} out of bounds");
        let steps = (entry.duration / dt).round();
        assert!((steps * dt - entry.duration).abs() < 1e-5, "whole steps");
        let p = result.propagation;
        assert!(steps >= f32::from(p.min_steps) && steps <= f32::from(p.max_steps));
        for _ in 0..steps as usize {
            let mut next = car.step(&x, &u, dt);
            car.normalize(&mut next);
            assert!(
                car.transition_valid(world, &x, &next, &u, dt),
                "swept motion collides at {x:?}"
            );
            assert!(car.state_valid(world, &next), "state {next:?} invalid");
            x = next;
        }
        for (a, b) in x.iter().zip(&entry.state) {
            assert!(
                (a - b).abs() < 1e-5,
                "replayed {x:?}, reported {:?}",
                entry.state
            );
        }
    }
    x
}

#[test]
fn plans_a_shipped_scene_and_reports_every_field() {
    let (text, result) = plan(
        "dubins_forest.toml",
        &["--seed", "7", "--max-iterations", "20000"],
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "solved",
        "time_to_solution_s",
        "cost",
        "iterations",
        "tree_nodes",
        "digest",
        "planner",
        "selector",
        "seed",
        "params",
        "planner_params",
        "propagation",
        "scene",
        "status",
        "path",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}` in {text}");
    }
    for key in [
        "turn_rate",
        "axle_length",
        "speed_max",
        "car_radius",
        "heading_weight",
    ] {
        assert!(v["params"][key].is_number(), "params.{key}");
    }
    for key in ["step", "min_steps", "max_steps"] {
        assert!(v["propagation"][key].is_number(), "propagation.{key}");
    }
    for key in ["goal_bias", "control_samples"] {
        assert!(v["planner_params"][key].is_number(), "planner_params.{key}");
    }
    assert!(result.solved);
    assert_eq!(result.status, "solved");
    assert_eq!(
        (result.planner.as_str(), result.selector.as_str()),
        ("rrt", "euclidean")
    );
    assert_eq!(result.seed, 7);
    assert!(result.scene.ends_with("dubins_forest.toml"));
    assert_eq!(result.digest.len(), 16);
    assert!(result.time_to_solution_s.unwrap() >= 0.0);
    assert!(result.tree_nodes >= result.path.len());
    assert_eq!(v["params"]["turn_rate"].as_f64().unwrap() as f32, 1.38);

    // The cost is the path's duration, and the path replays to the goal.
    let total: f32 = result.path.iter().map(|e| e.duration).sum();
    assert!(
        (total - result.cost.unwrap()).abs() < 1e-3,
        "{total} vs {:?}",
        result.cost
    );
    let scene = Scene::load(&scene_path("dubins_forest.toml")).unwrap();
    let end = replay(&scene, &result);
    assert!(in_goal(&scene, &end), "ends in the goal: {end:?}");
}

#[test]
fn solves_every_shipped_scene_at_low_and_high_turn_rates() {
    for scene_name in [
        "dubins_forest.toml",
        "dubins_walls.toml",
        "dubins_open_behind.toml",
    ] {
        for omega in ["0.5", "3.141592653589793"] {
            let set = format!("turn_rate={omega}");
            let (_, result) = plan(
                scene_name,
                &["--seed", "7", "--max-iterations", "60000", "--set", &set],
            );
            assert!(
                result.solved,
                "{scene_name} at Ω = {omega}: {}",
                result.status
            );
            let mut scene = Scene::load(&scene_path(scene_name)).unwrap();
            scene
                .set_param("turn_rate", omega.parse().unwrap())
                .unwrap();
            let end = replay(&scene, &result);
            assert!(in_goal(&scene, &end));
            assert_eq!(
                result.params["turn_rate"].as_f64().unwrap() as f32,
                omega.parse::<f32>().unwrap()
            );
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_digest() {
    let args = ["--seed", "11", "--max-iterations", "3000"];
    let (_, a) = plan("dubins_walls.toml", &args);
    let (_, b) = plan("dubins_walls.toml", &args);
    assert_eq!(a.digest, b.digest);
    assert_eq!(a.path, b.path);
    assert_eq!(a.iterations, b.iterations);
    let (_, c) = plan(
        "dubins_walls.toml",
        &["--seed", "12", "--max-iterations", "3000"],
    );
    assert_ne!(a.digest, c.digest, "another seed grows another tree");
}

/// The digest of one fixed run, pinned.
///
/// It changes whenever the core's planning changes (sampling order, the
/// dynamics, validity checks, the digest itself): update the constant
/// then, after checking that the change was meant. The firmware prints the
/// digest of its own compiled-in run, which is a separate pin.
#[test]
fn pinned_digest() {
    const PINNED: &str = "c1469a9a4c652ca2";
    let (_, r) = plan(
        "dubins_forest.toml",
        &["--seed", "7", "--max-iterations", "400"],
    );
    assert_eq!(r.iterations, 400, "iteration-limited run: {}", r.status);
    assert_eq!(r.tree_nodes, 255);
    assert_eq!(r.digest, PINNED, "dubins_forest, seed 7, 400 iterations");
}

#[test]
fn a_full_arena_is_an_outcome_not_a_failure() {
    let (_, r) = plan(
        "dubins_forest.toml",
        &[
            "--seed",
            "7",
            "--max-iterations",
            "5000",
            "--capacity",
            "50",
        ],
    );
    assert_eq!(r.status, "tree_full");
    assert!(!r.solved);
    assert_eq!(r.tree_nodes, 50);
    assert_eq!(r.time_to_solution_s, None);
    assert_eq!(r.cost, None);
    assert!(r.path.is_empty());
}

#[test]
fn scene_planner_defaults_and_command_line_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    let text = std::fs::read_to_string(scene_path("dubins_open_behind.toml")).unwrap();
    std::fs::write(
        &scene,
        format!("{text}\n[propagation]\nstep = 0.05\nmax_steps = 30\n\n[planner]\nname = \"rrt\"\ngoal_bias = 0.2\n"),
    )
    .unwrap();
    let json = dir.path().join("r.json");
    let out = l4kde(&[
        "plan",
        scene.to_str().unwrap(),
        "--max-iterations",
        "100",
        "--param",
        "control_samples=3",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: PlanResult = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r.planner_params["goal_bias"].as_f64().unwrap() as f32, 0.2);
    assert_eq!(r.planner_params["control_samples"], 3);
    assert_eq!(r.propagation.step, 0.05);
    assert_eq!((r.propagation.min_steps, r.propagation.max_steps), (1, 30));
    assert_eq!(r.limits.max_iterations, Some(100));
    assert_eq!(
        r.limits.time_limit_s, None,
        "an iteration limit alone is not timed"
    );
}

#[test]
fn draws_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("p.svg");
    let png = dir.path().join("p.png");
    let scene = scene_path("dubins_walls.toml");
    let out = l4kde(&[
        "plan",
        scene.to_str().unwrap(),
        "--max-iterations",
        "20000",
        "--svg",
        svg.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--width",
        "400",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("<svg") && svg.contains("</svg>"));
    assert!(
        svg.matches("<polyline").count() > 100,
        "tree edges are drawn"
    );
    let png = std::fs::read(&png).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The IHDR chunk holds the width.
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 400);
}

/// `--shadow` leaves the run as it is and reports how an approximate copy
/// of the selector agreed; `--approximate` changes the run; both are
/// refused for the Euclidean selector and for a bad mode.
#[test]
fn shadow_measures_an_approximate_mode_without_changing_the_run() {
    let base = [
        "--selector",
        "learned",
        "--seed",
        "3",
        "--max-iterations",
        "600",
        "--set",
        "turn_rate=0.5",
    ];
    let (_, exact) = plan("dubins_forest.toml", &base);
    assert!(exact.selection.agreement.is_none());
    let (text, shadowed) = plan(
        "dubins_forest.toml",
        &[&base[..], &["--shadow", "bounds:2"]].concat(),
    );
    assert_eq!(shadowed.digest, exact.digest);
    assert_eq!(shadowed.selection.queries, exact.selection.queries);
    assert_eq!(shadowed.selection.scored, exact.selection.scored);
    let a = shadowed
        .selection
        .agreement
        .clone()
        .expect("an agreement report");
    assert!(text.contains("\"agreement\""));
    assert_eq!(a.mode, "bounds:2");
    assert_eq!(a.judge, "exact");
    assert_eq!(a.queries, exact.selection.queries);
    assert!(a.same_node < a.queries && a.same_node > 0, "{a:?}");
    assert!((a.agreement - a.same_node as f64 / a.queries as f64).abs() < 1e-12);
    let (_, rough) = plan(
        "dubins_forest.toml",
        &[&base[..], &["--approximate", "nearest:4"]].concat(),
    );
    assert_ne!(rough.digest, exact.digest);
    assert!(rough.selection.scored <= 4 * rough.selection.queries);
    let (_, within) = plan(
        "dubins_forest.toml",
        &[&base[..], &["--approximate", "within:0%"]].concat(),
    );
    assert_eq!(within.digest, exact.digest, "within:0% is the exact search");

    for (args, needle) in [
        (
            vec!["--approximate", "nearest:4"],
            "learned, exact and bound selectors",
        ),
        (
            vec!["--selector", "learned", "--shadow", "nearest:33"],
            "at most 32",
        ),
        (
            vec!["--selector", "learned", "--approximate", "bounds:0"],
            "at least 1",
        ),
        (
            vec!["--selector", "learned", "--approximate", "near:3"],
            "not `bounds`, `nearest` or `within`",
        ),
        (
            vec!["--selector", "learned", "--approximate", "within:2000%"],
            "from 0 to 1000",
        ),
    ] {
        let scene = scene_path("dubins_forest.toml");
        let mut all = vec!["plan", scene.to_str().unwrap(), "--max-iterations", "10"];
        all.extend(args.iter().copied());
        let out = l4kde(&all);
        assert!(!out.status.success(), "{args:?} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// `--selector bound` plans every system, deterministically, and its
/// search ends at the first node whose score is known to be lowest: where
/// the system does not raise its bound (trailer, pendulum) the score is
/// the node bound the best-first search orders by, so it scores exactly
/// one node per RRT query; the car raises its bound to the six-word one
/// at scoring, so a raised node can fall behind the next and a few are
/// scored.
#[test]
fn the_bound_selector_scores_one_node_per_rrt_query_unless_the_bound_is_raised() {
    for (scene, extra, raises) in [
        ("dubins_forest.toml", vec!["--set", "turn_rate=0.5"], true),
        ("trailer_walls.toml", vec![], false),
        ("pendulum_obstacles.toml", vec![], false),
    ] {
        let args = [
            &["--selector", "bound", "--planner", "rrt", "--seed", "3"][..],
            &["--max-iterations", "300"],
            &extra[..],
        ]
        .concat();
        let (_, a) = plan(scene, &args);
        let (_, b) = plan(scene, &args);
        assert_eq!(a.selector, "bound");
        assert_eq!(a.digest, b.digest, "{scene}: the same seed, the same tree");
        let (q, n) = (a.selection.queries, a.selection.scored);
        assert!(q > 0, "{scene}");
        if raises {
            assert!(n > q && n < 4 * q, "{scene}: {n} scored in {q} queries");
        } else {
            assert_eq!(n, q, "{scene}: one node scored per query");
        }
    }
}
