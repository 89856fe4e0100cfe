//! The cost of the node lower bounds that a learned or exact search
//! evaluates for every node of an index leaf it opens.
//!
//! ```text
//! cargo bench -p l4kde --bench node_bounds
//! ```
//!
//! Nanoseconds per node, per-thread CPU time (best of 7 runs of at least
//! 30 ms), of `System::time_lower_bounds_prepared` (the cheap bound every
//! node of an opened leaf gets) and of that plus
//! `System::refine_time_lower_bounds` (the car's six-word Dubins bound, for
//! the nodes about to be scored), on batches of 8, 16, 24, 32 and 48 random
//! states (48: a leaf of the learned selector's bucket on AVX-512 CPUs),
//! 4 096 batches cycled so that the states come from memory as in a
//! search. The car at Ω = 0.5 and the trailer at its defaults; which
//! lanes run is the CPU's (sixteen, in pairs of registers for groups of
//! more than sixteen, with AVX-512; eight with AVX2; four otherwise).
//! Every width gives the same bits (`wide_narrow_and_scalar_node_bounds_agree_bit_for_bit`),
//! so only the time differs between machines.
//!
//! Then the cell bounds a search evaluates for every index node it
//! expands: nanoseconds per cell of `System::time_lower_bound_box_prepared`
//! one cell at a time and of `System::time_lower_bound_boxes_prepared`
//! two and four at once (a node's children, or its grandchildren; on
//! x86-64 in the lanes of one register), on random cells of 0.25–2 m with
//! heading intervals of any width.

use l4kde_core::rng::Rng;
use l4kde_core::system::dubins::{DubinsCar, DubinsParams};
use l4kde_core::system::trailer::{Trailer, TrailerParams};
use l4kde_core::system::{Prepared, System};
use std::f32::consts::PI;
use std::hint::black_box;

mod timing;
use timing::time;

/// Batches cycled through per measurement.
const BATCHES: usize = 4096;

/// `BATCHES` batches of `n` states from `state`, prepared, and a target.
fn batches<S: System>(
    sys: &S,
    n: usize,
    rng: &mut Rng,
    state: impl Fn(&mut Rng) -> S::State,
) -> (Vec<S::State>, Vec<Prepared>, S::State, Prepared) {
    let states: Vec<S::State> = (0..n * BATCHES).map(|_| state(rng)).collect();
    let prepared = states.iter().map(|x| sys.prepare(x)).collect();
    let to = state(rng);
    let pt = sys.prepare(&to);
    (states, prepared, to, pt)
}

/// Nanoseconds per node of the cheap bound and, with `refine`, of the
/// cheap bound then the refined one, on batches of `n`.
fn per_node<S: System>(
    sys: &S,
    n: usize,
    refine: bool,
    state: impl Fn(&mut Rng) -> S::State,
) -> f64 {
    let mut rng = Rng::seed(7 + n as u64);
    let (states, prepared, to, pt) = batches(sys, n, &mut rng, state);
    let mut out = vec![0.0f32; n];
    let mut next = 0usize;
    let ns = time(|| {
        let r = next * n..(next + 1) * n;
        next = (next + 1) % BATCHES;
        let (from, pf) = (&states[r.clone()], &prepared[r]);
        sys.time_lower_bounds_prepared(from, pf, &to, &pt, &mut out, f32::INFINITY);
        if refine {
            sys.refine_time_lower_bounds(from, pf, &to, &pt, &mut out, f32::INFINITY);
        }
        black_box(&mut out);
    });
    ns / n as f64
}

/// Nanoseconds per cell of the cell bound, `group` cells per call (1, 2
/// or 4), on `BATCHES` groups of random cells from `cell` and one target.
fn per_cell<S: System>(
    sys: &S,
    group: usize,
    state: impl Fn(&mut Rng) -> S::State,
    cell: impl Fn(&mut Rng) -> (S::State, S::State),
) -> f64 {
    let mut rng = Rng::seed(11);
    let cells: Vec<(S::State, S::State)> = (0..4 * BATCHES).map(|_| cell(&mut rng)).collect();
    let to = state(&mut rng);
    let pt = sys.prepare(&to);
    let mut next = 0usize;
    let ns = time(|| {
        let g = &cells[4 * next..4 * next + 4];
        next = (next + 1) % BATCHES;
        let out = match group {
            4 => sys.time_lower_bound_boxes_prepared::<4>(
                [&g[0].0, &g[1].0, &g[2].0, &g[3].0],
                [&g[0].1, &g[1].1, &g[2].1, &g[3].1],
                &to,
                &pt,
            ),
            2 => {
                let [a, b] = sys.time_lower_bound_boxes_prepared::<2>(
                    [&g[0].0, &g[1].0],
                    [&g[0].1, &g[1].1],
                    &to,
                    &pt,
                );
                let [c, d] = sys.time_lower_bound_boxes_prepared::<2>(
                    [&g[2].0, &g[3].0],
                    [&g[2].1, &g[3].1],
                    &to,
                    &pt,
                );
                [a, b, c, d]
            }
            _ => core::array::from_fn(|k| {
                sys.time_lower_bound_box_prepared(&g[k].0, &g[k].1, &to, &pt)
            }),
        };
        black_box(out);
    });
    ns / 4.0
}

fn main() {
    timing::print_cpu_kernels();
    let car = DubinsCar::new(DubinsParams {
        turn_rate: 0.5,
        ..Default::default()
    })
    .expect("valid car");
    let trailer = Trailer::new(TrailerParams::default()).expect("valid trailer");
    let pose = |rng: &mut Rng| {
        [
            rng.range(0.0, 10.0),
            rng.range(0.0, 10.0),
            rng.range(-PI, PI),
        ]
    };
    let rig = |rng: &mut Rng| {
        let t1 = rng.range(-PI, PI);
        [
            rng.range(0.0, 16.0),
            rng.range(0.0, 16.0),
            t1,
            t1 - rng.range(-1.0, 1.0),
        ]
    };
    println!("\nns per node, batches of n (per-thread CPU time, best of 7)\n");
    println!("| bound | n = 8 | 16 | 24 | 32 | 48 |");
    println!("|---|---:|---:|---:|---:|---:|");
    let sizes = [8, 16, 24, 32, 48];
    let row = |name: &str, f: &dyn Fn(usize) -> f64| {
        let cells: Vec<String> = sizes.iter().map(|&n| format!("{:.2}", f(n))).collect();
        println!("| {name} | {} |", cells.join(" | "));
    };
    row("car, cheap (Ω = 0.5)", &|n| per_node(&car, n, false, pose));
    row("car, cheap + six words", &|n| per_node(&car, n, true, pose));
    row("trailer, cheap", &|n| per_node(&trailer, n, false, rig));

    // Cells: a corner in the scene, sides of 0.25–2 m, a heading interval
    // of any width within [−π, π] (the trailer's second heading likewise).
    let heading = |rng: &mut Rng| {
        let w = rng.range(0.0, 2.0 * PI);
        let lo = rng.range(-PI, PI - w);
        (lo, lo + w)
    };
    let car_cell = |rng: &mut Rng| {
        let (x, y) = (rng.range(0.0, 10.0), rng.range(0.0, 10.0));
        let (h0, h1) = heading(rng);
        (
            [x, y, h0],
            [x + rng.range(0.25, 2.0), y + rng.range(0.25, 2.0), h1],
        )
    };
    let rig_cell = |rng: &mut Rng| {
        let (x, y) = (rng.range(0.0, 16.0), rng.range(0.0, 16.0));
        let ((h0, h1), (g0, g1)) = (heading(rng), heading(rng));
        (
            [x, y, h0, g0],
            [x + rng.range(0.25, 2.0), y + rng.range(0.25, 2.0), h1, g1],
        )
    };
    println!("\nns per cell (per-thread CPU time, best of 7)\n");
    println!("| cell bound | one at a time | two | four |");
    println!("|---|---:|---:|---:|");
    let cell_row = |name: &str, f: &dyn Fn(usize) -> f64| {
        println!("| {name} | {:.2} | {:.2} | {:.2} |", f(1), f(2), f(4));
    };
    cell_row("car (Ω = 0.5)", &|g| per_cell(&car, g, pose, car_cell));
    cell_row("trailer", &|g| per_cell(&trailer, g, rig, rig_cell));
}
