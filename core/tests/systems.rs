//! The double pendulum and the gooseneck trailer: dynamics against
//! independent references, the world's rectangle queries against brute
//! force, the conservative swept checks, the lower bounds, and RRT on a
//! small scene for each system. Every random case is seeded.

use l4kde_core::math::{angle_diff, wrap_angle};
use l4kde_core::prelude::*;
use l4kde_core::problem::{GoalCheck, ProblemError};
use l4kde_core::system::pendulum::{DoublePendulum, PendulumGoal, PendulumModel, PendulumParams};
use l4kde_core::system::trailer::{Trailer, TrailerParams};
use l4kde_core::world::OrientedRect;
use std::f32::consts::PI;

// ---------------------------------------------------------------------------
// Shared helpers

/// Runs RRT from `seeds` seeds; returns the iterations of each solved run.
/// Every solution is re-simulated from its controls and durations by
/// [`check_path`].
fn rrt_runs<S: System + Copy>(problem: &Problem<'_, S>, seeds: u64, budget: u64) -> Vec<u64>
where
    S::Goal: GoalCheck<S>,
{
    let mut slots = vec![Node::<S::State, S::Control>::EMPTY; 20_000];
    let mut solved = Vec::new();
    for seed in 0..seeds {
        let mut tree = Tree::new(&mut slots);
        let mut rng = Rng::seed(seed);
        let report = Rrt::default().solve(
            problem,
            &mut tree,
            &mut EuclideanScan::default(),
            &mut rng,
            &mut IterationLimit(budget),
        );
        if let Some(goal) = report.solution {
            check_path(problem, &tree, goal);
            solved.push(report.iterations);
        }
    }
    solved
}

/// Re-simulates the path to `goal` step by step: it starts at the start,
/// every edge's control is admissible, every step is valid and reproduces
/// the stored state, and the last state is in the goal.
fn check_path<S: System>(
    problem: &Problem<'_, S>,
    tree: &Tree<'_, S::State, S::Control>,
    goal: NodeId,
) {
    let mut ids = vec![NodeId(0); tree.len()];
    let n = tree.path_to(goal, &mut ids).unwrap();
    let sys = problem.system();
    let dt = problem.propagation().step;
    let mut x = *problem.start();
    assert_eq!(tree.get(ids[0]).unwrap().state, x);
    for id in &ids[1..n] {
        let node = tree.get(*id).unwrap();
        assert!(sys.control_valid(&node.control));
        let steps = (node.duration / dt).round() as u32;
        for _ in 0..steps {
            let mut next = sys.step(&x, &node.control, dt);
            sys.normalize(&mut next);
            assert!(sys.transition_valid(problem.world(), &x, &next, &node.control, dt));
            assert!(sys.state_valid(problem.world(), &next));
            x = next;
        }
        assert_eq!(x, node.state, "re-simulation reproduces the tree");
    }
    assert!(problem.in_goal(&x));
}

/// Every node of a grown tree: the lower bound from each ancestor never
/// exceeds the duration actually spent. Returns the smallest ratio
/// `time / bound` seen (how tight the bound gets).
fn check_lower_bound<S: System>(sys: &S, tree: &Tree<'_, S::State, S::Control>) -> f32 {
    let mut tightest = f32::INFINITY;
    for (id, node) in tree.iter() {
        for anc in tree.ancestors(id).skip(1) {
            let a = tree.get(anc).unwrap();
            let time = node.cost - a.cost;
            let lb = sys.time_lower_bound(&a.state, &node.state);
            assert!(
                lb <= time * (1.0 + 1e-4) + 1e-5,
                "bound {lb} > time {time} from {:?} to {:?}",
                a.state,
                node.state
            );
            // A refined bound (System::refine_time_lower_bounds) holds too,
            // and never lowers the bound.
            let mut refined = [lb];
            sys.refine_time_lower_bounds(
                core::slice::from_ref(&a.state),
                &[sys.prepare(&a.state)],
                &node.state,
                &sys.prepare(&node.state),
                &mut refined,
                f32::INFINITY,
            );
            assert!(refined[0] >= lb);
            assert!(
                refined[0] <= time * (1.0 + 1e-4) + 1e-5,
                "refined bound {} > time {time} from {:?} to {:?}",
                refined[0],
                a.state,
                node.state
            );
            if lb > 0.0 {
                tightest = tightest.min(time / lb);
            }
        }
    }
    tightest
}

// ---------------------------------------------------------------------------
// Double pendulum: dynamics

fn pendulum(model: PendulumModel) -> DoublePendulum {
    DoublePendulum::new(PendulumParams {
        model,
        ..Default::default()
    })
    .unwrap()
}

/// Zero torque, no damping, RK4 with the default 0.01 s substeps inside
/// 0.05 s propagation steps, 20 s of chaotic motion: the energy stays within
/// 1e-3 of `(m1 + m2) g (L1 + L2)` (≈ 0.04 J) of its initial value.
#[test]
fn undamped_unforced_coupled_pendulum_conserves_energy() {
    let p = pendulum(PendulumModel::Coupled);
    let scale = 2.0 * 9.81 * 2.0;
    for start in [
        [2.0, 0.0, 2.5, 1.0],
        [0.3, -1.0, -0.4, 2.0],
        [3.0, 0.0, 0.0, 0.0],
    ] {
        let e0 = p.energy(&start);
        let mut x = start;
        let mut worst = 0.0f32;
        for _ in 0..400 {
            x = p.step(&x, &[0.0, 0.0], 0.05);
            worst = worst.max((p.energy(&x) - e0).abs());
        }
        println!("energy drift from {start:?} over 20 s: {worst:.2e} J");
        assert!(worst <= 1e-3 * scale, "drift {worst} J from {start:?}");
        // The motion really went somewhere (the test would catch a frozen integrator).
        assert!(angle_diff(x[0], start[0]).abs() + angle_diff(x[2], start[2]).abs() > 1e-2);
    }
    // Damping dissipates.
    let damped = DoublePendulum::new(PendulumParams {
        damping: 0.2,
        ..Default::default()
    })
    .unwrap();
    let start = [1.0, 0.0, 1.5, 0.0];
    let mut x = start;
    for _ in 0..200 {
        x = damped.step(&x, &[0.0, 0.0], 0.05);
    }
    assert!(damped.energy(&x) < damped.energy(&start) - 1.0);
}

/// In the paper's model each link is an independent pendulum, so each
/// link's own energy `½ m L² ω² − m g L cos θ` is conserved without torque.
#[test]
fn paper_model_conserves_each_links_energy() {
    let p = pendulum(PendulumModel::Paper);
    let e = |x: &[f32; 4], i: usize| {
        let (th, w) = (x[2 * i], x[2 * i + 1]);
        0.5 * w * w - 9.81 * libm::cosf(th)
    };
    let start = [2.5, 0.0, -1.0, 3.0];
    let mut x = start;
    for _ in 0..400 {
        x = p.step(&x, &[0.0, 0.0], 0.05);
    }
    for i in 0..2 {
        assert!((e(&x, i) - e(&start, i)).abs() < 1e-3 * 9.81, "link {i}");
    }
}

/// `ω̇_i = u_i / (m_i L_i²) − g sin θ_i / L_i`, term by term, with values
/// computed by hand for m = (2, 0.5), L = (1.5, 0.8), g = 9.81 at
/// θ = (0.7, −2.0), ω = (1.3, −0.4), u = (3, −1):
/// torque terms 3 / (2 · 1.5²) = 0.666 667 and −1 / (0.5 · 0.8²) = −3.125,
/// gravity terms −9.81 sin 0.7 / 1.5 = −4.213 184 and −9.81 sin(−2) / 0.8 = 11.150 260.
#[test]
fn paper_model_equations_term_by_term() {
    let base = PendulumParams {
        model: PendulumModel::Paper,
        mass1: 2.0,
        mass2: 0.5,
        length1: 1.5,
        length2: 0.8,
        ..Default::default()
    };
    let x = [0.7, 1.3, -2.0, -0.4];
    let u = [3.0, -1.0];
    let close = |a: f32, b: f32| assert!((a - b).abs() < 2e-5, "{a} vs {b}");
    // The rates are the velocities.
    let full = DoublePendulum::new(base).unwrap().derivative(&x, &u);
    close(full[0], 1.3);
    close(full[2], -0.4);
    // Torque terms alone (no gravity).
    let no_g = DoublePendulum::new(PendulumParams {
        gravity: 0.0,
        ..base
    })
    .unwrap();
    let d = no_g.derivative(&x, &u);
    close(d[1], 0.666_666_7);
    close(d[3], -3.125);
    // Gravity terms alone (no torque).
    let d = DoublePendulum::new(base)
        .unwrap()
        .derivative(&x, &[0.0, 0.0]);
    close(d[1], -4.213_184);
    close(d[3], 11.150_26);
    // Both, and no coupling: link 2's state does not affect link 1.
    close(full[1], -3.546_517);
    close(full[3], 8.025_26);
    let other = DoublePendulum::new(base)
        .unwrap()
        .derivative(&[0.7, 1.3, 0.4, 5.0], &u);
    assert_eq!(other[1], full[1]);
    // Damping adds −b ω_i / (m_i L_i²).
    let damped = DoublePendulum::new(PendulumParams {
        damping: 0.5,
        ..base
    })
    .unwrap()
    .derivative(&x, &u);
    close(damped[1] - full[1], -0.5 * 1.3 / (2.0 * 2.25));
    close(damped[3] - full[3], -0.5 * -0.4 / (0.5 * 0.64));
}

/// An independent Lagrangian in f64: positions and velocities of the two
/// point masses, every partial derivative by central finite differences.
struct Lagrangian {
    l: [f64; 2],
    m: [f64; 2],
    g: f64,
}

impl Lagrangian {
    fn positions(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let p1 = [self.l[0] * q[0].sin(), -self.l[0] * q[0].cos()];
        let p2 = [
            p1[0] + self.l[1] * q[1].sin(),
            p1[1] - self.l[1] * q[1].cos(),
        ];
        [p1, p2]
    }

    /// `T = Σ ½ m_k |ṗ_k|²` with the velocities of the positions above,
    /// `ṗ1 = L1 ω1 (cos θ1, sin θ1)`, `ṗ2 = ṗ1 + L2 ω2 (cos θ2, sin θ2)`.
    fn kinetic(&self, q: [f64; 2], qd: [f64; 2]) -> f64 {
        let v1 = [
            self.l[0] * qd[0] * q[0].cos(),
            self.l[0] * qd[0] * q[0].sin(),
        ];
        let v2 = [
            v1[0] + self.l[1] * qd[1] * q[1].cos(),
            v1[1] + self.l[1] * qd[1] * q[1].sin(),
        ];
        0.5 * self.m[0] * (v1[0] * v1[0] + v1[1] * v1[1])
            + 0.5 * self.m[1] * (v2[0] * v2[0] + v2[1] * v2[1])
    }

    fn potential(&self, q: [f64; 2]) -> f64 {
        let [p1, p2] = self.positions(q);
        self.g * (self.m[0] * p1[1] + self.m[1] * p2[1])
    }

    fn lag(&self, q: [f64; 2], qd: [f64; 2]) -> f64 {
        self.kinetic(q, qd) - self.potential(q)
    }
}

fn partial(f: impl Fn([f64; 2]) -> f64, at: [f64; 2], i: usize, e: f64) -> f64 {
    let mut a = at;
    let mut b = at;
    a[i] += e;
    b[i] -= e;
    (f(a) - f(b)) / (2.0 * e)
}

#[test]
fn coupled_model_matches_an_independent_lagrangian() {
    let params = PendulumParams {
        mass1: 1.3,
        mass2: 0.7,
        length1: 1.1,
        length2: 0.9,
        damping: 0.3,
        ..Default::default()
    };
    let sys = DoublePendulum::new(params).unwrap();
    let lag = Lagrangian {
        l: [1.1, 0.9],
        m: [1.3, 0.7],
        g: 9.81,
    };
    let mut rng = Rng::seed(11);
    for _ in 0..50 {
        let x = sys.sample_state(&World::new([-1.0; 2], [1.0; 2], &[]).unwrap(), &mut rng);
        let u = sys.sample_control(&mut rng);
        let q = [x[0] as f64, x[2] as f64];
        let qd = [x[1] as f64, x[3] as f64];
        let h = 1e-4;
        // p_i = ∂L/∂q̇_i as a function of (q, q̇).
        let mom = |q: [f64; 2], qd: [f64; 2], i: usize| partial(|v| lag.lag(q, v), qd, i, h);
        // M = ∂²T/∂q̇², G = ∂V/∂q.
        let m = sys.mass_matrix([x[0], x[2]]);
        let g = sys.gravity_vector([x[0], x[2]]);
        let mut hess = [[0.0f64; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                hess[i][j] = partial(|v| mom(q, v, i), qd, j, h);
                assert!(
                    (hess[i][j] - m[i][j] as f64).abs() < 1e-4,
                    "M[{i}][{j}] {} vs {}",
                    m[i][j],
                    hess[i][j]
                );
            }
            let dv = partial(|v| lag.potential(v), q, i, h);
            assert!((dv - g[i] as f64).abs() < 1e-3, "G[{i}] {} vs {dv}", g[i]);
        }
        // C q̇ = Σ_j ∂p_i/∂q_j q̇_j − ∂T/∂q_i.
        let c = sys.coriolis_matrix([x[0], x[2]], [x[1], x[3]]);
        for (i, row) in c.iter().enumerate() {
            let mut cq = 0.0;
            for (j, &qdj) in qd.iter().enumerate() {
                cq += partial(|v| mom(v, qd, i), q, j, h) * qdj;
            }
            cq -= partial(|v| lag.kinetic(v, qd), q, i, h);
            let mine = (row[0] * x[1] + row[1] * x[3]) as f64;
            assert!(
                (cq - mine).abs() < 1e-3 * (1.0 + cq.abs()),
                "Cq̇[{i}] {mine} vs {cq}"
            );
        }
        // Euler–Lagrange: H q̈ = ∂L/∂q + Q − (∂p/∂q) q̇, with Q the virtual work
        // of the joint torques and joint damping: τ1 acts on θ1, τ2 on θ2 − θ1.
        let b = 0.3;
        let tau = [u[0] as f64 - b * qd[0], u[1] as f64 - b * (qd[1] - qd[0])];
        let gen = [tau[0] - tau[1], tau[1]];
        let mut rhs = [0.0f64; 2];
        for i in 0..2 {
            rhs[i] = partial(|v| lag.lag(v, qd), q, i, h) + gen[i];
            for (j, &qdj) in qd.iter().enumerate() {
                rhs[i] -= partial(|v| mom(v, qd, i), q, j, h) * qdj;
            }
        }
        let det = hess[0][0] * hess[1][1] - hess[0][1] * hess[1][0];
        let qdd = [
            (hess[1][1] * rhs[0] - hess[0][1] * rhs[1]) / det,
            (hess[0][0] * rhs[1] - hess[1][0] * rhs[0]) / det,
        ];
        let d = sys.derivative(&x, &u);
        for (i, want) in qdd.iter().enumerate() {
            let got = d[2 * i + 1] as f64;
            assert!(
                (got - want).abs() < 2e-3 * (1.0 + want.abs()),
                "q̈[{i}] {got} vs {want} at {x:?}"
            );
        }
    }
}

/// A reference state: hanging at rest, the shoulder torque alone
/// accelerates the arm as `q̈ = M(0)⁻¹ (u1, 0)`: with unit masses and
/// lengths `M = [[2, 1], [1, 1]]`, so `q̈ = (u1, −u1)`.
#[test]
fn coupled_model_reference_state() {
    let p = pendulum(PendulumModel::Coupled);
    let d = p.derivative(&[0.0; 4], &[4.0, 0.0]);
    assert!(
        (d[1] - 4.0).abs() < 1e-5 && (d[3] + 4.0).abs() < 1e-5,
        "{d:?}"
    );
    // The elbow torque alone: Q = (−u2, u2), q̈ = M⁻¹ Q = (−2 u2, 3 u2).
    let d = p.derivative(&[0.0; 4], &[0.0, 1.0]);
    assert!(
        (d[1] + 2.0).abs() < 1e-5 && (d[3] - 3.0).abs() < 1e-5,
        "{d:?}"
    );
}

#[test]
fn acceleration_bounds_hold_inside_the_velocity_box() {
    for model in [PendulumModel::Coupled, PendulumModel::Paper] {
        let p = pendulum(model);
        let a = p.acceleration_bound();
        let world = World::new([-1.0; 2], [1.0; 2], &[]).unwrap();
        let mut rng = Rng::seed(2);
        let mut seen = [0.0f32; 2];
        for _ in 0..20_000 {
            let x = p.sample_state(&world, &mut rng);
            let u = p.sample_control(&mut rng);
            let d = p.derivative(&x, &u);
            seen = [seen[0].max(d[1].abs()), seen[1].max(d[3].abs())];
        }
        assert!(
            seen[0] <= a[0] && seen[1] <= a[1],
            "{model:?} {seen:?} {a:?}"
        );
    }
}

// ---------------------------------------------------------------------------
// Double pendulum: validity, goal, bound, planning

#[test]
fn pendulum_validity_and_goal_checks() {
    let p = pendulum(PendulumModel::Coupled);
    let obs = [Obstacle::Circle {
        center: [0.0, -1.5],
        radius: 0.2,
    }];
    let world = World::new([-2.5; 2], [2.5; 2], &obs).unwrap();
    assert!(
        !p.state_valid(&world, &[0.0; 4]),
        "hanging link 2 hits the disc"
    );
    assert!(p.state_valid(&world, &[1.0, 0.0, 1.0, 0.0]));
    assert!(
        !p.state_valid(&world, &[1.0, 8.5, 1.0, 0.0]),
        "velocity bound"
    );
    assert_eq!(
        p.link_segments(&[PI / 2.0, 0.0, PI / 2.0, 0.0])[2].map(|v| (v * 1e4).round() / 1e4),
        [2.0, 0.0]
    );
    let free = World::new([-2.5; 2], [2.5; 2], &[]).unwrap();
    let prop = DoublePendulum::default_propagation();
    let ok = Problem::new(p, free, [0.0; 4], PendulumGoal { tip_height: 1.9 }, prop);
    assert!(ok.is_ok());
    let too_high = Problem::new(p, free, [0.0; 4], PendulumGoal { tip_height: 2.0 }, prop);
    assert_eq!(too_high.unwrap_err(), ProblemError::GoalUnreachable);
    let nan = Problem::new(
        p,
        free,
        [0.0; 4],
        PendulumGoal {
            tip_height: f32::NAN,
        },
        prop,
    );
    assert_eq!(nan.unwrap_err(), ProblemError::GoalMalformed);
    let g = PendulumGoal { tip_height: 1.0 };
    assert_eq!(p.goal_distance(&g, &[0.0; 4]), 3.0);
    assert!(p.in_goal(&g, &[PI, 0.0, PI, 0.0]));
}

/// Both end states are free, but the arm swings through a 1 cm wall in
/// between: the swept check must refuse the step, with one RK4 substep per
/// step or many.
#[test]
fn a_swinging_link_cannot_pass_through_a_thin_wall() {
    let wall = [Obstacle::Rect {
        min: [-0.005, -1.9],
        max: [0.005, -1.3],
    }];
    let world = World::new([-2.5; 2], [2.5; 2], &wall).unwrap();
    let free = World::new([-2.5; 2], [2.5; 2], &[]).unwrap();
    for max_substep in [0.01, 1.0] {
        let p = DoublePendulum::new(PendulumParams {
            max_substep,
            ..Default::default()
        })
        .unwrap();
        let a = [-0.3, 6.0, -0.3, 6.0];
        let dt = 0.1;
        let b = p.step(&a, &[0.0, 0.0], dt);
        assert!(b[0] > 0.2 && b[2] > 0.2, "swung to the other side: {b:?}");
        assert!(p.state_valid(&world, &a) && p.state_valid(&world, &b));
        assert!(!p.transition_valid(&world, &a, &b, &[0.0, 0.0], dt));
        // Without the wall the same motion is fine with the default substeps:
        // the check can say yes. (One 0.1 s substep is too coarse for the
        // velocity-bound argument at these rates, so it refuses anyway.)
        if max_substep < 0.1 {
            assert!(p.transition_valid(&free, &a, &b, &[0.0, 0.0], dt));
        }
    }
}

/// Whatever the check accepts is valid at a 20× finer resolution too:
/// links clear and rates within the bound at every fine state.
#[test]
fn accepted_pendulum_motions_are_valid_at_fine_resolution() {
    let obs = [
        Obstacle::Circle {
            center: [0.8, -0.9],
            radius: 0.3,
        },
        Obstacle::Rect {
            min: [-1.6, 0.2],
            max: [-0.6, 0.3],
        },
        Obstacle::Rect {
            min: [0.2, 1.2],
            max: [0.25, 2.0],
        },
    ];
    let world = World::new([-2.5; 2], [2.5; 2], &obs).unwrap();
    for model in [PendulumModel::Coupled, PendulumModel::Paper] {
        let p = pendulum(model);
        let fine = DoublePendulum::new(PendulumParams {
            model,
            max_substep: 0.0005,
            ..Default::default()
        })
        .unwrap();
        let mut rng = Rng::seed(21);
        let (mut accepted, mut refused) = (0, 0);
        for _ in 0..3000 {
            let a = p.sample_state(&world, &mut rng);
            if !p.state_valid(&world, &a) {
                continue;
            }
            let u = p.sample_control(&mut rng);
            let dt = 0.05;
            let b = p.step(&a, &u, dt);
            if !(p.transition_valid(&world, &a, &b, &u, dt) && p.state_valid(&world, &b)) {
                refused += 1;
                continue;
            }
            accepted += 1;
            let mut x = a;
            for _ in 0..20 {
                x = fine.step(&x, &u, dt / 20.0);
                assert!(p.state_valid(&world, &x), "{model:?}: {a:?} {u:?} → {x:?}");
            }
        }
        assert!(accepted > 300 && refused > 300, "{accepted} / {refused}");
    }
}

/// Built from the paper's Figure 2: the arm hangs at rest and must lift its
/// tip above a line at 1.5 m (reach 2 m) past a disc right above the pivot
/// (no straight-up lift), a ledge up right and two discs at the sides.
fn pendulum_scene() -> [Obstacle; 4] {
    [
        Obstacle::Circle {
            center: [0.0, 1.1],
            radius: 0.25,
        },
        Obstacle::Circle {
            center: [1.4, -0.7],
            radius: 0.3,
        },
        Obstacle::Circle {
            center: [-1.4, -0.7],
            radius: 0.3,
        },
        Obstacle::Rect {
            min: [1.2, 1.0],
            max: [2.0, 1.3],
        },
    ]
}

#[test]
fn rrt_swings_the_pendulum_above_the_line() {
    let obs = pendulum_scene();
    let world = World::new([-2.5; 2], [2.5; 2], &obs).unwrap();
    for (model, budget) in [
        (PendulumModel::Coupled, 10_000),
        (PendulumModel::Paper, 3_000),
    ] {
        let problem = Problem::new(
            pendulum(model),
            world,
            [0.0; 4],
            PendulumGoal { tip_height: 1.5 },
            DoublePendulum::default_propagation(),
        )
        .unwrap();
        let solved = rrt_runs(&problem, 10, budget);
        println!(
            "pendulum {model:?}: {} / 10 solved, iterations {solved:?}",
            solved.len()
        );
        assert!(solved.len() >= 8, "{model:?}: {solved:?}");
    }
}

#[test]
fn pendulum_time_lower_bound_is_below_every_planned_duration() {
    let world = World::new([-2.5; 2], [2.5; 2], &[]).unwrap();
    for model in [PendulumModel::Coupled, PendulumModel::Paper] {
        let p = pendulum(model);
        let problem = Problem::new(
            p,
            world,
            [0.0; 4],
            PendulumGoal { tip_height: 1.99 },
            DoublePendulum::default_propagation(),
        )
        .unwrap();
        // Seeded RRT runs and AO-RRT runs, whose trees rewire toward
        // cheaper costs-to-come.
        for seed in 1..=4u64 {
            for ao in [false, true] {
                let mut slots = vec![Node::EMPTY; 600];
                let mut tree = Tree::new(&mut slots);
                let report = if ao {
                    AoRrt::default().solve(
                        &problem,
                        &mut tree,
                        &mut EuclideanScan::default(),
                        &mut Rng::seed(seed),
                        &mut IterationLimit(2_000),
                    )
                } else {
                    Rrt::default().solve(
                        &problem,
                        &mut tree,
                        &mut EuclideanScan::default(),
                        &mut Rng::seed(seed),
                        &mut IterationLimit(2_000),
                    )
                };
                assert!(tree.len() > 100, "{report:?}");
                let tightest = check_lower_bound(&p, &tree);
                println!(
                    "pendulum {model:?} seed {seed} ao {ao}: tightest time / bound = {tightest}"
                );
                assert!(tightest < 2.0, "the bound is not vacuous: {tightest}");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Trailer

#[test]
fn trailer_straight_motion_matches_the_closed_form() {
    let t = Trailer::default();
    let v = 0.8;
    let phi0: f32 = 0.6;
    let x0 = [1.0, 2.0, 0.4, 0.4 - phi0];
    let mut x = x0;
    let dt = 0.1;
    for k in 1..=50 {
        x = t.step(&x, &[v, 0.0], dt);
        let s = v * dt * k as f32;
        assert!((x[0] - (1.0 + s * libm::cosf(0.4))).abs() < 1e-4);
        assert!((x[1] - (2.0 + s * libm::sinf(0.4))).abs() < 1e-4);
        assert!((x[2] - 0.4).abs() < 1e-6);
        // φ̇ = −v sin φ / L2  ⇒  tan(φ/2) = tan(φ0/2) · exp(−s / L2).
        let want = 2.0 * libm::atanf(libm::tanf(phi0 / 2.0) * libm::expf(-s / 1.5));
        assert!((t.hitch_angle(&x) - want).abs() < 1e-4, "k={k}");
    }
}

#[test]
fn trailer_constant_curvature_reaches_the_steady_state() {
    for hitch_offset in [0.0f32, -0.3, 0.25] {
        let t = Trailer::new(TrailerParams {
            hitch_offset,
            jackknife_limit: 1.5,
            ..Default::default()
        })
        .unwrap();
        let u = [1.0, t.max_steer()];
        let kappa = libm::tanf(u[1]) / 1.0;
        assert!((kappa - 0.5).abs() < 1e-5);
        let mut x = [0.0, 0.0, 0.0, 0.0];
        // The tractor drives a circle of radius 1/κ about (0, 1/κ).
        for _ in 0..600 {
            x = t.step(&x, &u, 0.05);
            let r = libm::hypotf(x[0], x[1] - 1.0 / kappa);
            assert!((r - 1.0 / kappa).abs() < 1e-3, "radius {r}");
        }
        // sin φ − a κ cos φ = L2 κ  ⇒  φ = atan(aκ) + asin(L2 κ / √(1 + a²κ²)).
        let ak = hitch_offset * kappa;
        let want = libm::atanf(ak) + libm::asinf(1.5 * kappa / libm::sqrtf(1.0 + ak * ak));
        assert!(
            (t.hitch_angle(&x) - want).abs() < 1e-3,
            "a = {hitch_offset}: {} vs {want}",
            t.hitch_angle(&x)
        );
    }
}

#[test]
fn the_jackknife_limit_is_enforced() {
    // L2 Ω = 1.2 > 1: at full lock the hitch angle grows without a steady state.
    let t = Trailer::new(TrailerParams {
        turn_rate: 0.8,
        ..Default::default()
    })
    .unwrap();
    let lim = t.params().jackknife_limit;
    let world = World::new([-50.0; 2], [50.0; 2], &[]).unwrap();
    assert!(t.state_valid(&world, &[0.0, 0.0, 0.0, -lim + 1e-3]));
    assert!(!t.state_valid(&world, &[0.0, 0.0, 0.0, -lim - 1e-3]));
    assert!(!t.state_valid(&world, &[0.0, 0.0, 1.5, -1.0]));
    // Headings are compared on the circle: 3 and −3 rad are 0.28 rad apart.
    assert!(t.state_valid(&world, &[0.0, 0.0, 3.0, -3.0]));
    let problem = Problem::new(
        t,
        world,
        [0.0; 4],
        PositionGoal::disc([40.0, 40.0], 1.0),
        Trailer::default_propagation(),
    )
    .unwrap();
    let u = [1.0, t.max_steer()];
    // Step by step at full lock: accepted steps stay within the limit, and
    // the motion is refused before the limit is crossed.
    let mut x = [0.0; 4];
    let mut refused = false;
    for _ in 0..200 {
        match problem.propagate(&x, &u, 1) {
            Some(next) => {
                assert!(t.hitch_angle(&next).abs() <= lim);
                x = next;
            }
            None => {
                refused = true;
                break;
            }
        }
    }
    assert!(refused, "full lock must jackknife: {x:?}");
    let unchecked = t.step(&x, &u, 0.1);
    assert!(t.hitch_angle(&x).abs() > lim - 0.1);
    assert!(t.hitch_angle(&unchecked).abs() > t.hitch_angle(&x).abs());
    // A planner's tree never holds a jackknifed state.
    let mut slots = vec![Node::EMPTY; 3000];
    let mut tree = Tree::new(&mut slots);
    Rrt::default().solve(
        &problem,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut Rng::seed(1),
        &mut IterationLimit(3000),
    );
    assert!(tree.len() > 1000);
    assert!(tree
        .iter()
        .all(|(_, n)| t.hitch_angle(&n.state).abs() <= lim));
}

/// Exact rectangle queries against brute force: the distance from a
/// rectangle to a convex obstacle is reached on the rectangle's boundary
/// (or is 0 when a point of it is inside), so a dense boundary sample
/// approximates it from above within the sample spacing.
#[test]
fn rectangle_queries_match_brute_force_sampling() {
    let mut rng = Rng::seed(8);
    let samples = 400;
    for case in 0..400 {
        let rect = OrientedRect::new(
            [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)],
            rng.range(-PI, PI),
            rng.range(0.05, 1.5),
            rng.range(0.0, 0.8),
        );
        let obstacle = if case % 2 == 0 {
            Obstacle::Circle {
                center: [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)],
                radius: rng.range(0.05, 1.0),
            }
        } else {
            let min = [rng.range(-3.0, 2.0), rng.range(-3.0, 2.0)];
            Obstacle::Rect {
                min,
                max: [min[0] + rng.range(0.01, 1.5), min[1] + rng.range(0.01, 1.5)],
            }
        };
        let c = rect.corners();
        let perimeter = 4.0 * (rect.half[0] + rect.half[1]);
        let spacing = perimeter / samples as f32;
        // Boundary samples, plus the centre for containment of the obstacle.
        let mut brute = obstacle.dist_sq_to_point(rect.center).sqrt();
        for k in 0..4 {
            let (p, q) = (c[k], c[(k + 1) % 4]);
            for s in 0..=samples / 4 {
                let t = s as f32 / (samples / 4) as f32;
                let pt = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                brute = brute.min(obstacle.dist_sq_to_point(pt).sqrt());
            }
        }
        // The obstacle may also lie entirely inside the rectangle.
        let inside = match obstacle {
            Obstacle::Circle { center, .. } => rect.dist_sq_to_point(center) == 0.0,
            Obstacle::Rect { min, .. } => rect.dist_sq_to_point(min) == 0.0,
        };
        if inside {
            brute = 0.0;
        }
        let exact = match obstacle {
            Obstacle::Circle { center, radius } => {
                (rect.dist_sq_to_point(center).sqrt() - radius).max(0.0)
            }
            Obstacle::Rect { min, max } => rect.dist_sq_to_aabb(min, max).sqrt(),
        };
        assert!(
            exact <= brute + 1e-4 && brute - exact <= spacing + 1e-4,
            "case {case}: exact {exact} brute {brute} ({rect:?}, {obstacle:?})"
        );
        for r in [0.0, 0.1, 0.5] {
            let hit = obstacle.hits_rect(&rect, r);
            if brute <= r - 1e-4 {
                assert!(hit, "case {case} r {r}");
            }
            if exact > r + 1e-4 {
                assert!(!hit, "case {case} r {r}");
            }
        }
    }
    // Bounds: a rectangle corner just outside is caught.
    let world = World::new([0.0; 2], [10.0; 2], &[]).unwrap();
    let r = OrientedRect::new([5.0, 5.0], PI / 4.0, 1.0, 1.0);
    assert!(world.rect_in_bounds(&r, 3.5));
    assert!(!world.rect_in_bounds(&r, 3.6), "corners at 5 ± √2");
}

#[test]
fn a_moving_trailer_cannot_pass_through_a_thin_wall() {
    let wall = [Obstacle::Rect {
        min: [2.0, -0.3],
        max: [2.01, 0.3],
    }];
    let world = World::new([-20.0; 2], [20.0; 2], &wall).unwrap();
    let free = World::new([-20.0; 2], [20.0; 2], &[]).unwrap();
    // A long body cannot skip over a wall between its 0.05 s substeps; with
    // one 5 s substep (and a wide jackknife limit, so that the hitch-angle
    // argument holds over 5 s) only the thickened bodies can catch it.
    for max_substep in [0.05, 100.0] {
        let t = Trailer::new(TrailerParams {
            max_substep,
            jackknife_limit: 3.0,
            ..Default::default()
        })
        .unwrap();
        // One 5 s step at 1 m/s: the whole vehicle, 3.2 m long, ends past the wall.
        let a = [0.0, 0.0, 0.0, 0.0];
        let b = t.step(&a, &[1.0, 0.0], 5.0);
        assert!((b[0] - 5.0).abs() < 1e-4);
        assert!(t.state_valid(&world, &a) && t.state_valid(&world, &b));
        assert!(!t.transition_valid(&world, &a, &b, &[1.0, 0.0], 5.0));
        assert!(t.transition_valid(&free, &a, &b, &[1.0, 0.0], 5.0));
    }
}

#[test]
fn accepted_trailer_motions_are_valid_at_fine_resolution() {
    // A wall, a disc, and a grid of 3 cm posts that a body corner can clip
    // between two states.
    let mut obs = vec![
        Obstacle::Circle {
            center: [4.0, 4.0],
            radius: 1.0,
        },
        Obstacle::Rect {
            min: [1.0, 6.0],
            max: [6.0, 6.05],
        },
    ];
    for i in 0..4 {
        for j in 0..4 {
            obs.push(Obstacle::Circle {
                center: [1.5 + 2.3 * i as f32, 1.2 + 2.5 * j as f32],
                radius: 0.03,
            });
        }
    }
    let world = World::new([0.0; 2], [10.0; 2], &obs).unwrap();
    // Coarse substeps (0.5 s), so that the thickened bodies do the work.
    let t = Trailer::new(TrailerParams {
        max_substep: 0.5,
        ..Default::default()
    })
    .unwrap();
    let fine = Trailer::new(TrailerParams {
        max_substep: 0.002,
        ..Default::default()
    })
    .unwrap();
    let mut rng = Rng::seed(5);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..6000 {
        let a = t.sample_state(&world, &mut rng);
        if !t.state_valid(&world, &a) {
            continue;
        }
        let u = t.sample_control(&mut rng);
        let dt = 0.5;
        let b = t.step(&a, &u, dt);
        if !(t.transition_valid(&world, &a, &b, &u, dt) && t.state_valid(&world, &b)) {
            refused += 1;
            continue;
        }
        accepted += 1;
        let mut x = a;
        for _ in 0..50 {
            x = fine.step(&x, &u, dt / 50.0);
            assert!(t.state_valid(&world, &x), "{a:?} {u:?} → {x:?}");
        }
    }
    assert!(accepted > 300 && refused > 100, "{accepted} / {refused}");
}

#[test]
fn trailer_goal_checks() {
    let world = World::new([0.0; 2], [10.0; 2], &[]).unwrap();
    let t = Trailer::default();
    let prop = Trailer::default_propagation();
    let start = [3.0, 3.0, 0.0, 0.0];
    let outside = Problem::new(t, world, start, PositionGoal::disc([12.0, 5.0], 1.0), prop);
    assert_eq!(outside.unwrap_err(), ProblemError::GoalUnreachable);
    let bad = Problem::new(t, world, start, PositionGoal::disc([5.0, 5.0], 0.0), prop);
    assert_eq!(bad.unwrap_err(), ProblemError::GoalMalformed);
    let jackknifed = Problem::new(
        t,
        world,
        [3.0, 3.0, 0.0, 1.5],
        PositionGoal::disc([5.0, 5.0], 1.0),
        prop,
    );
    assert_eq!(jackknifed.unwrap_err(), ProblemError::StartInvalid);
    let mut g = PositionGoal::disc([5.0, 5.0], 1.0);
    g.heading = Some((PI / 2.0, 0.3));
    assert!(t.in_goal(&g, &[5.2, 5.0, 1.6, 1.0]));
    assert!(!t.in_goal(&g, &[5.2, 5.0, 0.0, 0.0]), "wrong heading");
    let mut rng = Rng::seed(3);
    for _ in 0..200 {
        let x = t.sample_goal(&g, &world, &mut rng);
        assert!(t.in_goal(&g, &x) && t.hitch_angle(&x).abs() <= t.params().jackknife_limit);
    }
}

/// A trailer among walls, after the paper's Figure 2: a 16 m square split
/// by two staggered walls into an S; start bottom left heading east, goal
/// top left (radius 1 m), so the rig must make two U-turns.
fn trailer_scene() -> [Obstacle; 2] {
    [
        Obstacle::Rect {
            min: [0.0, 5.0],
            max: [10.0, 5.4],
        },
        Obstacle::Rect {
            min: [6.0, 10.6],
            max: [16.0, 11.0],
        },
    ]
}

/// The default trailer from the lower left to the upper left of
/// [`trailer_scene`]'s walls.
fn trailer_scene_problem(obs: &[Obstacle]) -> Problem<'_, Trailer> {
    let world = World::new([0.0; 2], [16.0; 2], obs).unwrap();
    Problem::new(
        Trailer::default(),
        world,
        [2.5, 2.5, 0.0, 0.0],
        PositionGoal::disc([3.0, 13.5], 1.0),
        Trailer::default_propagation(),
    )
    .unwrap()
}

#[test]
fn rrt_drives_the_trailer_through_the_walls() {
    let obs = trailer_scene();
    let problem = trailer_scene_problem(&obs);
    let solved = rrt_runs(&problem, 10, 10_000);
    println!(
        "trailer: {} / 10 solved, iterations {solved:?}",
        solved.len()
    );
    assert!(solved.len() >= 8, "{solved:?}");
}

#[test]
fn trailer_time_lower_bound_is_below_every_planned_duration() {
    let world = World::new([0.0; 2], [16.0; 2], &[]).unwrap();
    let t = Trailer::new(TrailerParams {
        hitch_offset: -0.2,
        ..Default::default()
    })
    .unwrap();
    let problem = Problem::new(
        t,
        world,
        [8.0, 8.0, 0.0, 0.0],
        PositionGoal::disc([1.0, 15.0], 0.2),
        Trailer::default_propagation(),
    )
    .unwrap();
    let mut slots = vec![Node::EMPTY; 800];
    let mut tree = Tree::new(&mut slots);
    Rrt::default().solve(
        &problem,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut Rng::seed(6),
        &mut IterationLimit(800),
    );
    assert!(tree.len() > 400);
    let tightest = check_lower_bound(&t, &tree);
    println!("trailer: tightest time / bound = {tightest}");
    // Straight full-speed edges meet the position bound exactly.
    assert!(tightest < 1.5, "{tightest}");
    // Headings wrap: a half turn is far, a full turn is no turn.
    let a = [0.0, 0.0, 0.0, 0.0];
    assert!(t.time_lower_bound(&a, &[0.0, 0.0, PI - 1e-3, PI - 1e-3]) > 6.0);
    assert!(t.time_lower_bound(&a, &[0.0, 0.0, wrap_angle(2.0 * PI), 0.0]) < 1e-3);
}

// ---------------------------------------------------------------------------
// Cost measurement (no assertion on time):
// cargo test --release -p l4kde-core --test systems -- --ignored --nocapture

fn time_steps<S: System + Copy>(name: &str, sys: S, world: &World<'_>, dt: f32, n: usize) {
    let mut rng = Rng::seed(1);
    let mut cases = Vec::with_capacity(n);
    while cases.len() < n {
        let a = sys.sample_state(world, &mut rng);
        if sys.state_valid(world, &a) {
            cases.push((a, sys.sample_control(&mut rng)));
        }
    }
    let clock = std::time::Instant::now();
    let ends: Vec<_> = cases.iter().map(|(a, u)| sys.step(a, u, dt)).collect();
    let t_step = clock.elapsed();
    let clock = std::time::Instant::now();
    let accepted = cases
        .iter()
        .zip(&ends)
        .filter(|((a, u), b)| sys.transition_valid(world, a, b, u, dt))
        .count();
    let t_check = clock.elapsed();
    let per = |d: std::time::Duration| d.as_secs_f64() * 1e6 / n as f64;
    println!(
        "{name}: step({dt} s) {:.2} µs, transition_valid {:.2} µs, {accepted} / {n} accepted",
        per(t_step),
        per(t_check)
    );
}

#[test]
#[ignore = "measurement, run with --ignored --nocapture"]
fn measure_step_costs() {
    let pobs = pendulum_scene();
    let pw = World::new([-2.5; 2], [2.5; 2], &pobs).unwrap();
    for model in [PendulumModel::Coupled, PendulumModel::Paper] {
        time_steps(model.name(), pendulum(model), &pw, 0.05, 200_000);
    }
    let tobs = trailer_scene();
    let tw = World::new([0.0; 2], [16.0; 2], &tobs).unwrap();
    time_steps("trailer", Trailer::default(), &tw, 0.1, 200_000);
    time_steps("dubins", DubinsCar::default(), &tw, 0.1, 200_000);
}

#[test]
fn car_bounds_are_below_every_planned_duration() {
    // The car's bound and its refinement (the six-word Dubins bound)
    // against the durations of RRT trees at two turn rates (their tightness
    // against exact Dubins lengths is `dubins_words`' test).
    for turn_rate in [0.5, 2.0] {
        let world = World::new([0.0; 2], [20.0; 2], &[]).unwrap();
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..Default::default()
        })
        .unwrap();
        let problem = Problem::new(
            car,
            world,
            [10.0, 10.0, 0.3],
            PositionGoal::disc([1.0, 19.0], 0.2),
            Propagation::default(),
        )
        .unwrap();
        let mut slots = vec![Node::EMPTY; 600];
        let mut tree = Tree::new(&mut slots);
        Rrt::default().solve(
            &problem,
            &mut tree,
            &mut EuclideanScan::default(),
            &mut Rng::seed(4),
            &mut IterationLimit(600),
        );
        assert!(tree.len() > 300);
        check_lower_bound(&car, &tree);
    }
}

/// The trailer's learned selector as shipped (its network, the excess
/// weight of 0.1) and with the clamp: the bounded search over the index,
/// with the nodes' prepared quantities kept, grows exactly the tree of a
/// scan scoring every node, for RRT (nearest rule) and AO-RRT (the
/// state-cost rule once solved).
#[cfg(feature = "embedded-weights")]
#[test]
fn the_trailers_learned_search_grows_the_scans_tree_at_every_excess_weight() {
    use l4kde_core::nn::embedded;
    use l4kde_core::select::indexed::prepared_bucket;
    use l4kde_core::select::learned::LearnedScorer;
    use l4kde_core::select::ScanSelector;

    let obs = trailer_scene();
    let problem = trailer_scene_problem(&obs);
    let cap = 1_500;
    let bucket = prepared_bucket();
    let scorer = |w: f32| {
        let mut s = LearnedScorer::new::<Trailer>(embedded::trailer().unwrap()).unwrap();
        s.set_excess_weight(w).unwrap();
        s
    };
    for w in [embedded::TRAILER_EXCESS_WEIGHT, 1.0] {
        for (planner, seed) in [("rrt", 1u64), ("rrt", 2), ("ao-rrt", 3)] {
            let run = |indexed: bool| {
                let mut slots = vec![Node::<[f32; 4], [f32; 2]>::EMPTY; cap];
                let mut tree = Tree::new(&mut slots);
                let mut rng = Rng::seed(seed);
                let mut limit = IterationLimit(1_200);
                let mut links = vec![Link::EMPTY; cap];
                let mut nodes =
                    vec![KdNode::EMPTY; IndexStorage::<[f32; 4]>::nodes_for(cap, bucket)];
                let mut heap = vec![HeapItem::EMPTY; nodes.len() + 256];
                let mut prepared = vec![[0.0f32; 4]; cap];
                let report = if indexed {
                    let storage = IndexStorage {
                        links: &mut links,
                        nodes: &mut nodes,
                        heap: &mut heap,
                    };
                    let mut sel = IndexedSelector::with_prepared(
                        problem.system(),
                        scorer(w),
                        storage,
                        &mut prepared,
                    )
                    .unwrap();
                    match planner {
                        "rrt" => Rrt::default()
                            .solve(&problem, &mut tree, &mut sel, &mut rng, &mut limit),
                        _ => AoRrt::default()
                            .solve(&problem, &mut tree, &mut sel, &mut rng, &mut limit),
                    }
                } else {
                    let mut sel = ScanSelector::new(scorer(w));
                    match planner {
                        "rrt" => Rrt::default()
                            .solve(&problem, &mut tree, &mut sel, &mut rng, &mut limit),
                        _ => AoRrt::default()
                            .solve(&problem, &mut tree, &mut sel, &mut rng, &mut limit),
                    }
                };
                (
                    tree_digest(&tree),
                    report.iterations,
                    tree.len(),
                    report.solution.is_some(),
                )
            };
            let (scan, indexed) = (run(false), run(true));
            assert_eq!(indexed, scan, "{planner}, seed {seed}, excess weight {w}");
            assert!(
                scan.2 > 100,
                "{planner}, seed {seed}: a tree of {} nodes",
                scan.2
            );
            if planner == "ao-rrt" {
                // Solved within the budget: the later queries weigh cost.
                assert!(scan.3, "AO-RRT, seed {seed}, excess weight {w}: unsolved");
            }
        }
    }
}
