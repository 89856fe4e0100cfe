//! The time lower bounds the selectors prune with are valid: never above
//! the exact Dubins time (over many random pose pairs and turning radii),
//! and their index-cell versions never above the bound of a pose in the
//! cell, on all three systems.

use l4kde_core::math::wrap_angle;
use l4kde_core::prelude::*;
use l4kde_core::select::exact::dubins_length;

mod common;

fn random_pose(rng: &mut Rng, span: f32) -> [f32; 3] {
    [
        rng.range(-span, span),
        rng.range(-span, span),
        rng.range(-3.5, 3.5),
    ]
}

#[test]
fn dubins_bound_never_exceeds_the_exact_dubins_time() {
    let mut rng = Rng::seed(3);
    let mut ratio_old = 0.0f64;
    let mut ratio_new = 0.0f64;
    let mut n = 0u32;
    for &(turn_rate, speed) in &[(1.38, 1.0), (0.5, 2.0), (3.0, 0.7), (1.0, 1.0)] {
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            speed_max: speed,
            ..DubinsParams::default()
        })
        .unwrap();
        let rho = 1.0 / turn_rate;
        for i in 0..60_000 {
            // Mostly near pairs, where headings matter most.
            let span = [0.3, 1.0, 3.0, 10.0][i % 4] * rho;
            let a = random_pose(&mut rng, span);
            let mut b = random_pose(&mut rng, span);
            if i % 7 == 0 {
                // Exactly aligned or opposite headings, and on-axis goals.
                b[2] = wrap_angle(a[2] + [0.0, core::f32::consts::PI][i % 2]);
            }
            if i % 11 == 0 {
                b[0] = a[0];
            }
            let exact = dubins_length(&a, &b, rho) / speed;
            let lb = car.time_lower_bound(&a, &b);
            assert!(
                lb <= exact * (1.0 + 1e-5) + 1e-5,
                "Ω={turn_rate}: bound {lb} > exact {exact} from {a:?} to {b:?}"
            );
            assert!(lb >= 0.0);
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / speed;
            if exact > 0.0 {
                ratio_old += f64::from(d / exact);
                ratio_new += f64::from(lb / exact);
                n += 1;
            }
        }
    }
    let (old, new) = (ratio_old / f64::from(n), ratio_new / f64::from(n));
    eprintln!("mean bound / exact: distance only {old:.3}, heading-aware {new:.3}");
    assert!(new > old + 0.05, "the bound got tighter: {old} → {new}");
}

#[test]
fn dubins_bound_of_a_goal_behind_the_car() {
    let car = DubinsCar::default();
    let rho = 1.0 / car.params().turn_rate;
    let lb = car.time_lower_bound(&[0.0, 0.0, 0.0], &[-1.0, 0.0, 0.0]);
    let exact = dubins_length(&[0.0, 0.0, 0.0], &[-1.0, 0.0, 0.0], rho);
    assert!(lb >= rho * core::f32::consts::PI * 0.999, "{lb}");
    assert!(lb <= exact, "{lb} vs {exact}");
    assert_eq!(
        car.time_lower_bound(&[1.0, 2.0, 0.5], &[1.0, 2.0, 0.5]),
        0.0
    );
    let nan = car.time_lower_bound(&[f32::NAN, 0.0, 0.0], &[1.0, 0.0, 0.0]);
    assert!(!nan.is_nan());
}

/// A random box in canonical coordinates (angles within `[-π, π)`) and a
/// random point inside it.
fn box_and_point<const N: usize>(
    rng: &mut Rng,
    spans: &[f32; N],
    angular: &[bool],
) -> ([f32; N], [f32; N], [f32; N]) {
    let (mut lo, mut hi, mut p) = ([0.0; N], [0.0; N], [0.0; N]);
    for i in 0..N {
        let (a, b) = if angular[i] {
            let pi = core::f32::consts::PI;
            let w = rng.range(0.0, 2.0 * pi) * [0.02, 0.2, 1.0][rng.below(3) as usize];
            let a = rng.range(-pi, pi - w);
            (a, a + w)
        } else {
            let c = rng.range(-spans[i], spans[i]);
            let w = rng.range(0.0, spans[i]) * [0.01, 0.1, 1.0][rng.below(3) as usize];
            (c, c + w)
        };
        lo[i] = a;
        hi[i] = b;
        p[i] = if rng.chance(0.1) {
            [a, b][rng.below(2) as usize]
        } else {
            rng.range(a, b)
        };
    }
    (lo, hi, p)
}

fn check_box_bounds<S: System<State = [f32; N]>, const N: usize>(
    name: &str,
    sys: &S,
    spans: [f32; N],
    rounds: usize,
) -> f32 {
    let mut rng = Rng::seed(9);
    let mut pruned = 0usize;
    let mut mean = 0.0f32;
    for _ in 0..rounds {
        let (lo, hi, p) = box_and_point(&mut rng, &spans, sys.angular());
        let (_, _, target) = box_and_point(&mut rng, &spans, sys.angular());
        let bp = sys.time_lower_bound(&p, &target);
        let bb = sys.time_lower_bound_box(&lo, &hi, &target);
        let prepared = sys.time_lower_bound_box_prepared(&lo, &hi, &target, &sys.prepare(&target));
        assert_eq!(
            bb.to_bits(),
            prepared.to_bits(),
            "{name}: prepared box bound"
        );
        assert!(
            bb <= bp,
            "{name}: box bound {bb} > point bound {bp}: box {lo:?}..{hi:?}, point {p:?}, target {target:?}"
        );
        assert!(bb >= 0.0);
        if bb > 0.0 {
            pruned += 1;
        }
        if bp > 0.0 {
            mean += bb / bp;
        }
    }
    assert!(
        pruned * 2 > rounds,
        "{name}: the box bound is mostly not trivial"
    );
    mean / rounds as f32
}

#[test]
fn box_bounds_never_exceed_the_bound_of_a_point_in_the_box() {
    let car = DubinsCar::default();
    let r = check_box_bounds("dubins", &car, [3.0, 3.0, 0.0], 200_000);
    eprintln!("dubins: mean box/point bound {r:.3}");
    // The cell terms that use the turning circles, at the smallest and
    // the largest turn rate of the benches (radii 2 and 1/π), boxes and
    // targets within a few radii of each other.
    for (turn_rate, span) in [(0.5f32, 4.0f32), (core::f32::consts::PI, 1.0)] {
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..DubinsParams::default()
        })
        .unwrap();
        let r = check_box_bounds("dubins", &car, [span, span, 0.0], 200_000);
        eprintln!("dubins Ω = {turn_rate}: mean box/point bound {r:.3}");
    }
    let pendulum = DoublePendulum::default();
    let r = check_box_bounds("pendulum", &pendulum, [0.0, 8.0, 0.0, 8.0], 100_000);
    eprintln!("pendulum: mean box/point bound {r:.3}");
    let trailer = Trailer::default();
    let r = check_box_bounds("trailer", &trailer, [5.0, 5.0, 0.0, 0.0], 100_000);
    eprintln!("trailer: mean box/point bound {r:.3}");
}

#[test]
fn cell_bounds_near_the_targets_turning_circles_stay_below_every_pose() {
    // The car's cell bound is tightest, and its margins thinnest, for
    // small cells just outside the target's turning circles (the backward
    // tangent) and for turns near 0 or a full turn. Cells are drawn there
    // (centres 1 to 1.5 ρ from a circle's centre, or anywhere within 4 ρ),
    // of every heading width, and the cell bound must stay below the node
    // bound of 64 poses in each (corners and edges included).
    let pi = core::f32::consts::PI;
    let mut rng = Rng::seed(77);
    for &turn_rate in &[0.5f32, 1.38, pi] {
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..DubinsParams::default()
        })
        .unwrap();
        let rho = 1.0 / turn_rate;
        for round in 0..6_000 {
            let th = rng.range(-pi, pi);
            let target = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), th];
            let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let centre = [
                target[0] - side * rho * th.sin(),
                target[1] + side * rho * th.cos(),
            ];
            let (r, a) = if round % 2 == 0 {
                (rho * rng.range(1.0, 1.5), rng.range(-pi, pi))
            } else {
                (rho * rng.range(0.0, 4.0), rng.range(-pi, pi))
            };
            let c = [centre[0] + r * a.cos(), centre[1] + r * a.sin()];
            let w = rho * [0.01f32, 0.05, 0.2, 0.6][round % 4];
            let hw = [0.01f32, 0.3, 1.5, 2.0 * pi][(round / 4) % 4];
            let h0 = rng.range(-pi, pi - hw.min(2.0 * pi - 1e-3));
            let lo = [c[0] - 0.5 * w, c[1] - 0.3 * w, h0];
            let hi = [c[0] + 0.5 * w, c[1] + 0.7 * w, (h0 + hw).min(pi - 1e-6)];
            let pt = car.prepare(&target);
            let bb = car.time_lower_bound_box_prepared(&lo, &hi, &target, &pt);
            for k in 0..64 {
                let mut p = [0.0f32; 3];
                for i in 0..3 {
                    p[i] = match k % 8 {
                        0 => lo[i],
                        1 => hi[i],
                        _ => rng.range(lo[i], hi[i]),
                    };
                }
                let bp = car.time_lower_bound(&p, &target);
                assert!(
                    bb <= bp,
                    "Ω = {turn_rate}: cell bound {bb} > node bound {bp}: cell {lo:?}..{hi:?}, pose {p:?}, target {target:?}"
                );
            }
        }
    }
}

/// Cell bounds of `sys` two, three and four at a time on `rounds` random
/// groups of cells (spans cycling through `spans`) equal single calls bit
/// for bit: targets inside, on the edge of and outside the first cell,
/// every 97th round a special value in one coordinate of the first cell
/// or the target.
fn check_grouped_cell_bounds<S: System<State = [f32; N]>, const N: usize>(
    sys: &S,
    rng: &mut Rng,
    spans: &[[f32; N]],
    rounds: usize,
) {
    let specials = [0.0f32, -0.0, 1e-30, 1e30, f32::MAX, f32::INFINITY, f32::NAN];
    let pi = core::f32::consts::PI;
    for round in 0..rounds {
        let spans = &spans[round % spans.len()];
        let (mut lo0, mut hi0, p0) = box_and_point(rng, spans, sys.angular());
        let others: [([f32; N], [f32; N], [f32; N]); 3] =
            core::array::from_fn(|_| box_and_point(rng, spans, sys.angular()));
        let mut target = match round % 6 {
            // Inside the first cell, or on its edge (a corner, the heading
            // at an end of its interval or at −π).
            0 => p0,
            1 => {
                let mut t = lo0;
                t[1] = hi0[1];
                t[2] = [lo0[2], hi0[2], -pi][rng.below(3) as usize];
                t
            }
            _ => box_and_point(rng, spans, sys.angular()).2,
        };
        if round % 97 == 0 {
            let v = specials[rng.below(7) as usize];
            let i = rng.below(N as u32) as usize;
            match rng.below(3) {
                0 => lo0[i] = v,
                1 => hi0[i] = v,
                _ => target[i] = v,
            }
        }
        let pt = sys.prepare(&target);
        let lo = [&lo0, &others[0].0, &others[1].0, &others[2].0];
        let hi = [&hi0, &others[0].1, &others[1].1, &others[2].1];
        let single: [u32; 4] = core::array::from_fn(|k| {
            sys.time_lower_bound_box_prepared(lo[k], hi[k], &target, &pt)
                .to_bits()
        });
        let two = sys.time_lower_bound_boxes_prepared([lo[0], lo[1]], [hi[0], hi[1]], &target, &pt);
        let three = sys.time_lower_bound_boxes_prepared(
            [lo[0], lo[1], lo[2]],
            [hi[0], hi[1], hi[2]],
            &target,
            &pt,
        );
        let four = sys.time_lower_bound_boxes_prepared(lo, hi, &target, &pt);
        let what = format!("cells {lo:?}..{hi:?}, target {target:?}");
        assert_eq!(two.map(f32::to_bits), [single[0], single[1]], "two: {what}");
        assert_eq!(
            three.map(f32::to_bits),
            [single[0], single[1], single[2]],
            "three: {what}"
        );
        assert_eq!(four.map(f32::to_bits), single, "four: {what}");
    }
}

#[test]
fn grouped_cell_bounds_equal_single_ones_bit_for_bit() {
    // Two to four index cells bounded together (lanes of one register on
    // x86-64) give the bits of single calls: random cells of every size and
    // heading width, targets inside and outside them, cells that touch
    // the target, headings at ±π, huge and non-finite coordinates, on the
    // car and the trailer (whose tractor term is the car's, its trailer
    // term per cell).
    let mut rng = Rng::seed(41);
    let pi = core::f32::consts::PI;
    let sizes = [0.05f32, 1.0, 4.0, 30.0];
    for &turn_rate in &[0.5f32, 1.38, pi] {
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..DubinsParams::default()
        })
        .unwrap();
        let spans = sizes.map(|s| [s, s, 0.0]);
        check_grouped_cell_bounds(&car, &mut rng, &spans, 40_000);
    }
    for rig in rigs() {
        let spans = sizes.map(|s| [s, s, 0.0, 0.0]);
        check_grouped_cell_bounds(&rig, &mut rng, &spans, 20_000);
    }
}

/// The batched bounds of `from` to `to` equal the single ones bit for
/// bit, prepared and not.
fn check_batched_bounds<S: System>(sys: &S, from: &[S::State], to: &S::State)
where
    S::State: core::fmt::Debug,
{
    let pf: Vec<_> = from.iter().map(|x| sys.prepare(x)).collect();
    let pt = sys.prepare(to);
    let mut out = vec![f32::NAN; from.len()];
    sys.time_lower_bounds_prepared(from, &pf, to, &pt, &mut out, f32::INFINITY);
    for ((x, p), o) in from.iter().zip(&pf).zip(&out) {
        let single = sys.time_lower_bound_prepared(x, p, to, &pt);
        assert_eq!(o.to_bits(), single.to_bits(), "{x:?} → {to:?}");
        assert_eq!(single.to_bits(), sys.time_lower_bound(x, to).to_bits());
    }
}

#[test]
fn batched_dubins_bounds_equal_single_ones_bit_for_bit() {
    // The four-lane (SSE2 on x86-64) bound must give the scalar bits for
    // every input: random poses at every scale, coincident and opposite
    // poses, huge and non-finite coordinates, every batch length.
    let mut rng = Rng::seed(17);
    let specials = [0.0f32, -0.0, 1e-30, 1e30, f32::MAX, f32::INFINITY, f32::NAN];
    for &turn_rate in &[0.5f32, 1.38, 3.0] {
        let car = DubinsCar::new(DubinsParams {
            turn_rate,
            ..DubinsParams::default()
        })
        .unwrap();
        for round in 0..3000 {
            let n = 1 + round % 72;
            let span = [0.01, 1.0, 10.0, 1e4][round % 4];
            let to = random_pose(&mut rng, span);
            let mut from: Vec<[f32; 3]> = (0..n).map(|_| random_pose(&mut rng, span)).collect();
            if round % 5 == 0 {
                from[0] = to;
                let k = rng.below(n as u32) as usize;
                from[k][rng.below(3) as usize] = specials[rng.below(7) as usize];
            }
            check_batched_bounds(&car, &from, &to);
        }
    }
}

/// The shortest path to a point is at least `ρ` times its bearing (the
/// bound the node and cell bounds add): checked against `best`, the
/// shortest over final headings.
fn check_bearing_bound(p: [f32; 2], rho: f32, best: f32) {
    let bearing = p[1].atan2(p[0]).abs();
    assert!(
        best >= rho * bearing * (1.0 - 1e-4) - 1e-4,
        "ρ={rho} {p:?}: best {best} < ρ·ψ = {}",
        rho * bearing
    );
}

/// The shortest Dubins length from the origin, heading along `+x`, to the
/// point `p` over `n` evenly spaced final headings.
fn best_over_headings(p: [f32; 2], rho: f32, n: usize) -> f32 {
    (0..n)
        .map(|k| {
            let th = -core::f32::consts::PI + k as f32 * core::f32::consts::TAU / n as f32;
            dubins_length(&[0.0, 0.0, 0.0], &[p[0], p[1], th], rho)
        })
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn pose_to_point_relaxation_is_the_free_heading_optimum() {
    // Outside both turning circles the relaxation is the shortest path to
    // the point with any final heading (Bui et al.): never above the Dubins
    // length to any heading, and within the heading grid's resolution of
    // the best of 720 headings.
    use l4kde_core::system::dubins::pose_to_point_length;
    let mut rng = Rng::seed(23);
    let rho = 1.5f32;
    let mut checked = 0;
    while checked < 400 {
        let p = [rng.range(-8.0, 8.0), rng.range(-8.0, 8.0)];
        let outside = |cy: f32| p[0] * p[0] + (p[1] - cy) * (p[1] - cy) > rho * rho * 1.01;
        if !(outside(rho) && outside(-rho)) {
            continue;
        }
        checked += 1;
        let relax = pose_to_point_length(p[0], p[1].abs(), rho);
        let best = best_over_headings(p, rho, 720);
        check_bearing_bound(p, rho, best);
        assert!(
            relax <= best * (1.0 + 1e-5) + 1e-5,
            "{p:?}: {relax} > {best}"
        );
        assert!(relax >= best - 0.02 * rho, "{p:?}: {relax} ≪ {best}");
    }
}

#[test]
fn pose_to_point_relaxation_inside_a_turning_circle_is_the_free_heading_optimum() {
    // Inside a turning circle the relaxation is the shortest right–left
    // (or left–right) path: never above the Dubins length to any final
    // heading, and within the heading grid's resolution of the best of
    // 1440, at several radii, including points near the circle's edge and
    // near the start.
    use l4kde_core::system::dubins::pose_to_point_length;
    let mut rng = Rng::seed(29);
    for &rho in &[0.3f32, 1.5, 2.0] {
        let mut checked = 0;
        while checked < 300 {
            let p = [rng.range(-2.0, 2.0) * rho, rng.range(-2.0, 2.0) * rho];
            let inside = |cy: f32| p[0] * p[0] + (p[1] - cy) * (p[1] - cy) < rho * rho;
            if !(inside(rho) || inside(-rho)) {
                continue;
            }
            checked += 1;
            let relax = pose_to_point_length(p[0], p[1].abs(), rho);
            let best = best_over_headings(p, rho, 1440);
            check_bearing_bound(p, rho, best);
            assert!(
                relax <= best * (1.0 + 1e-5) + 1e-5,
                "ρ={rho} {p:?}: {relax} > {best}"
            );
            let deep = |cy: f32| p[0] * p[0] + (p[1] - cy) * (p[1] - cy) < 0.99 * rho * rho;
            if deep(rho) || deep(-rho) {
                assert!(
                    relax >= best - 0.02 * rho,
                    "ρ={rho} {p:?}: {relax} ≪ {best}"
                );
                // A point inside a turning circle needs more than a half turn.
                assert!(
                    relax >= (core::f32::consts::PI - 1e-3) * rho,
                    "ρ={rho} {p:?}: {relax} < πρ"
                );
            }
        }
    }
}

#[test]
fn batched_bounds_skip_no_node_deep_inside_a_turning_circle() {
    // The batched bound skips the RL lengths for a group of four nodes none
    // of which has the target deep inside a turning circle: groups that mix
    // such nodes with others, in every position, give the single bounds'
    // bits (and the single bound does not skip).
    let car = DubinsCar::new(DubinsParams {
        turn_rate: 0.5,
        ..DubinsParams::default()
    })
    .unwrap();
    let to = [0.0f32, 0.0, 0.0];
    let mut rng = Rng::seed(31);
    for round in 0..4000 {
        let n = 1 + round % 9;
        let from: Vec<[f32; 3]> = (0..n)
            .map(|_| {
                if rng.chance(0.3) {
                    // Beside the target, heading along it: the target is
                    // inside the node's turning circle (radius 2).
                    [
                        rng.range(-0.5, 0.5),
                        rng.range(1.0, 3.0),
                        rng.range(-0.3, 0.3),
                    ]
                } else {
                    random_pose(&mut rng, 6.0)
                }
            })
            .collect();
        check_batched_bounds(&car, &from, &to);
    }
}

/// A random trailer state: tractor pose in `[-span, span]²`, any heading,
/// hitch angle within the jackknife limit.
fn random_rig(rng: &mut Rng, span: f32, t: &Trailer) -> [f32; 4] {
    let th = rng.range(-3.5, 3.5);
    let lim = t.params().jackknife_limit;
    [
        rng.range(-span, span),
        rng.range(-span, span),
        th,
        wrap_angle(th - rng.range(-lim, lim)),
    ]
}

fn rigs() -> Vec<Trailer> {
    [
        (0.5, 0.0, 1.0),
        (0.3, 0.0, 2.0),
        (1.0, -0.4, 1.0),
        (0.5, 0.3, 0.7),
    ]
    .iter()
    .map(|&(turn_rate, hitch_offset, speed_max)| {
        Trailer::new(TrailerParams {
            turn_rate,
            hitch_offset,
            speed_max,
            ..TrailerParams::default()
        })
        .unwrap()
    })
    .collect()
}

/// The bound before the tractor's Dubins time: distance, tractor heading
/// and trailer heading, each over its largest rate.
fn old_trailer_bound(t: &Trailer, a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let p = t.params();
    let v = p.speed_max;
    let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / v;
    let h1 = l4kde_core::math::angle_diff(b[2], a[2]).abs() / (p.turn_rate * v);
    let rate2 = v * (1.0 + p.hitch_offset.abs() * p.turn_rate) / p.trailer_wheelbase;
    let h2 = l4kde_core::math::angle_diff(b[3], a[3]).abs() / rate2;
    d.max(h1).max(h2)
}

#[test]
fn trailer_bound_is_the_tractors_dubins_time_at_most() {
    // Never above the exact Dubins time of the tractor's poses (the
    // tractor is a forward-only car with the rig's Ω and top speed) unless
    // the trailer's own heading term decides, and at least the old
    // distance/heading bound up to its slack.
    let mut rng = Rng::seed(31);
    for t in rigs() {
        let p = *t.params();
        let rho = 1.0 / p.turn_rate;
        let rate2 = p.speed_max * (1.0 + p.hitch_offset.abs() * p.turn_rate) / p.trailer_wheelbase;
        for i in 0..40_000 {
            let span = [0.3, 1.0, 3.0, 10.0][i % 4] * rho;
            let a = random_rig(&mut rng, span, &t);
            let b = random_rig(&mut rng, span, &t);
            let lb = t.time_lower_bound(&a, &b);
            let tractor =
                dubins_length(&[a[0], a[1], a[2]], &[b[0], b[1], b[2]], rho) / p.speed_max;
            let trailer = l4kde_core::math::angle_diff(b[3], a[3]).abs() / rate2;
            assert!(lb >= 0.0 && lb.is_finite());
            assert!(
                lb <= tractor.max(trailer) * (1.0 + 1e-5) + 1e-5,
                "{p:?}: bound {lb} > tractor {tractor} / trailer {trailer}: {a:?} → {b:?}"
            );
            let old = old_trailer_bound(&t, &a, &b);
            assert!(lb >= old * (1.0 - 2e-4) - 1e-4, "{lb} < old {old}");
        }
    }
    // A goal straight behind the tractor is half a turning circle away.
    let t = Trailer::default();
    let lb = t.time_lower_bound(&[0.0, 0.0, 0.0, 0.0], &[-1.0, 0.0, 0.0, 0.0]);
    assert!(lb >= 2.0 * core::f32::consts::PI * 0.999, "{lb}");
    let nan = t.time_lower_bound(&[f32::NAN, 0.0, 0.0, 0.0], &[1.0, 0.0, 0.0, 0.0]);
    assert!(!nan.is_nan());
}

#[test]
fn batched_trailer_bounds_equal_single_ones_bit_for_bit() {
    let mut rng = Rng::seed(37);
    let specials = [0.0f32, -0.0, 1e-30, 1e30, f32::MAX, f32::INFINITY, f32::NAN];
    for t in rigs() {
        for round in 0..2000 {
            let n = 1 + round % 72;
            let span = [0.01, 1.0, 10.0, 1e4][round % 4];
            let to = random_rig(&mut rng, span, &t);
            let mut from: Vec<[f32; 4]> = (0..n).map(|_| random_rig(&mut rng, span, &t)).collect();
            if round % 5 == 0 {
                from[0] = to;
                let k = rng.below(n as u32) as usize;
                from[k][rng.below(4) as usize] = specials[rng.below(7) as usize];
            }
            check_batched_bounds(&t, &from, &to);
        }
    }
}

/// Every node of obstacle-free trailer runs of three planners: its
/// cost-to-come is at least the bound from the root, and its cost
/// difference to each of its ancestors at least the bound from that
/// ancestor (every tree path is a real trajectory).
#[test]
fn trailer_bound_never_exceeds_the_cost_of_a_planned_motion() {
    let mut worst = f32::INFINITY;
    let (mut sum_new, mut sum_old, mut n) = (0.0f64, 0.0f64, 0u64);
    for (k, t) in rigs().into_iter().enumerate() {
        let world = World::new([-60.0, -60.0], [60.0, 60.0], &[]).unwrap();
        let goal = PositionGoal::disc([59.9, 59.9], 1e-3);
        let problem = Problem::new(
            t,
            world,
            [0.0, 0.0, 0.7, 0.5],
            goal,
            Trailer::default_propagation(),
        )
        .unwrap();
        for (j, kind) in [
            common::Kind::Rrt,
            common::Kind::AoRrt,
            common::Kind::SstStar,
        ]
        .into_iter()
        .enumerate()
        {
            let mut slots = vec![Node::EMPTY; 2500];
            let mut tree = Tree::new(&mut slots);
            let mut storage = common::Storage::new(2500);
            common::run(
                kind,
                &problem,
                &mut tree,
                &mut storage,
                (10 * k + j) as u64,
                &mut IterationLimit(2000),
            );
            for (_, node) in tree.iter() {
                let mut anc = node.parent();
                while let Some(a) = anc {
                    let an = tree.get(a).unwrap();
                    let cost = node.cost - an.cost;
                    let lb = t.time_lower_bound(&an.state, &node.state);
                    assert!(
                        lb <= cost + 1e-4,
                        "{kind:?}: bound {lb} > cost {cost}: {:?} → {:?}",
                        an.state,
                        node.state
                    );
                    if an.parent().is_none() && cost > 0.0 {
                        worst = worst.min(cost - lb);
                        sum_new += f64::from(lb / cost);
                        sum_old += f64::from(old_trailer_bound(&t, &an.state, &node.state) / cost);
                        n += 1;
                    }
                    anc = an.parent();
                }
            }
        }
    }
    let (new, old) = (sum_new / n as f64, sum_old / n as f64);
    eprintln!("trailer root bound / cost-to-come over {n} nodes: old {old:.3}, new {new:.3}; least slack {worst}");
    assert!(n > 10_000);
    assert!(
        new > old,
        "the tractor's Dubins bound is tighter: {old} → {new}"
    );
}

#[test]
fn batched_pendulum_bounds_equal_single_ones_bit_for_bit() {
    use l4kde_core::system::pendulum::{DoublePendulum, PendulumModel, PendulumParams};
    let mut rng = Rng::seed(41);
    let specials = [
        0.0f32,
        -0.0,
        1e-30,
        -1e-30,
        1e30,
        -1e30,
        f32::MAX,
        f32::INFINITY,
        -f32::INFINITY,
        f32::NAN,
        core::f32::consts::PI,
        -core::f32::consts::PI,
    ];
    for model in [PendulumModel::Paper, PendulumModel::Coupled] {
        let p = DoublePendulum::new(PendulumParams {
            model,
            ..PendulumParams::default()
        })
        .unwrap();
        let w = p.params().velocity_max;
        let state = |rng: &mut Rng, span: f32| {
            [
                rng.range(-span, span),
                rng.range(-w, w),
                rng.range(-span, span),
                rng.range(-w, w),
            ]
        };
        for round in 0..4000 {
            let n = 1 + round % 23;
            let span = [0.01, 1.0, core::f32::consts::PI, 1e3][round % 4];
            let to = state(&mut rng, span);
            let mut from: Vec<[f32; 4]> = (0..n).map(|_| state(&mut rng, span)).collect();
            if round % 3 == 0 {
                from[0] = to;
                from[n - 1][1] = to[1];
                let k = rng.below(n as u32) as usize;
                from[k][rng.below(4) as usize] = specials[rng.below(12) as usize];
            }
            check_batched_bounds(&p, &from, &to);
            for x in &from {
                let single = p.time_lower_bound(x, &to);
                assert!(single >= 0.0, "{x:?} → {to:?}: {single}");
            }
        }
    }
}

#[test]
fn pose_to_point_relaxation_is_symmetric_in_y() {
    // The public length mirrors a point on the right (y < 0) to the left:
    // the same bits for (x, y) and (x, −y), and never above the best of
    // 720 final headings to the unmirrored point.
    use l4kde_core::system::dubins::pose_to_point_length;
    let mut rng = Rng::seed(31);
    let rho = 2.0f32;
    for _ in 0..400 {
        let p = [rng.range(-8.0, 8.0), rng.range(-8.0, -0.01)];
        let right = pose_to_point_length(p[0], p[1], rho);
        let left = pose_to_point_length(p[0], -p[1], rho);
        assert_eq!(right.to_bits(), left.to_bits(), "{p:?}");
        let best = best_over_headings(p, rho, 720);
        assert!(
            right <= best * (1.0 + 1e-5) + 1e-5,
            "{p:?}: {right} > {best}"
        );
    }
}

#[test]
fn pose_to_point_relaxation_on_the_band_inside_a_circles_edge() {
    // On the band just inside a turning circle's edge the relaxation is
    // the smaller of the RL length and ρ·φ_c: never above the Dubins
    // length to any of 1 440 final headings, and positive away from the
    // start (where φ_c is not small).
    use l4kde_core::system::dubins::pose_to_point_length;
    let pi = core::f32::consts::PI;
    let mut rng = Rng::seed(37);
    for &rho in &[0.3f32, 1.5, 2.0] {
        let mut positive = 0;
        for _ in 0..300 {
            let r = rho * (1.0 - rng.range(0.0, 1e-3)).sqrt();
            let a = rng.range(-pi, pi);
            let p = [r * a.cos(), rho + r * a.sin()];
            let relax = pose_to_point_length(p[0], p[1], rho);
            let best = best_over_headings(p, rho, 1440);
            // Near the start the paths turn almost fully, where the `f32`
            // Dubins reference errs by up to about 10⁻³ρ (one such point,
            // ρ = 0.3: 1.84961 against 1.84987 in `f64` over 200 000
            // headings, the bound 1.84984).
            assert!(
                relax <= best * (1.0 + 1e-5) + 1e-3 * rho,
                "ρ={rho} {p:?}: {relax} > {best}"
            );
            if relax > 0.1 * rho {
                positive += 1;
            }
        }
        assert!(positive > 250, "ρ={rho}: the band answers about 0");
    }
}
