//! A resolution-limited uniform-cost search over a system's extreme
//! controls: the obstacle-free "hybrid Dijkstra" that the planner labels
//! ([`mod@super::planner_labels`]) come from.
//!
//! From a root state the search repeatedly takes the cheapest state not
//! yet expanded (a binary heap ordered by cost-to-come, ties by insertion
//! order), **claims its cell** – the state's coordinates divided by a
//! per-coordinate resolution, angles on the circle – unless a cheaper
//! state claimed it first, and expands it with every control of a fixed
//! set, each held for one primitive step ([`SearchOptions::hold_steps`]) through
//! [`Problem::propagate`] (so every motion is valid: the trailer's
//! jackknife limit, the pendulum's rate bound). Each claimed state is a
//! *representative*: the cheapest arrival found in its cell, with the exact
//! duration of the primitive path that reached it, and a link to the
//! representative it was expanded from.
//!
//! Every representative's cost is the duration of a real trajectory from
//! the root to *that* state, so it is an upper bound on the minimum time,
//! exactly as a planner tree's cost-to-come; what makes it near optimal is
//! that the search is a shortest-path search over a fine lattice of full
//! controls instead of a random tree of random controls. It is the
//! obstacle-free part of hybrid A\* (Dolgov et al., 2008) without a
//! heuristic. Its error has two sources: the controls are a finite set
//! held for multiples of the step, and a cell keeps one state, so a
//! slightly costlier arrival whose continuations would have been better is
//! dropped. Both shrink with the step and the resolution; on the Dubins
//! car the result is measured against the exact cost
//! ([`super::planner_labels::dubins_label_quality`]).
//!
//! Deterministic: no randomness, the heap breaks ties by insertion order,
//! and the cell table is only ever looked up, never iterated.

use l4kde_core::problem::Problem;
use l4kde_core::system::System;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};

/// Settings of one search.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOptions {
    /// Number of integration steps each control is held (the problem's
    /// propagation step is the integration step).
    pub hold_steps: u16,
    /// Cell size per state coordinate (rad for angles).
    pub resolution: Vec<f32>,
    /// States costlier than this are not expanded, in s.
    pub max_cost: f32,
    /// Most representatives (the search stops when it has this many).
    pub max_states: usize,
}

/// One representative of the search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reached<X> {
    /// The state.
    pub state: X,
    /// Duration of the primitive path from the root, s.
    pub cost: f32,
    /// Index of the representative it was expanded from (`None`: the root).
    pub parent: Option<u32>,
}

/// A 64-bit mixing hasher for the packed cell keys (SplitMix64's finaliser).
#[derive(Default)]
pub(super) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        let mut z = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) ^ u64::from(b) ^ (self.0 >> 56);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

/// A map from packed cell keys ([`cell_key`]).
pub(super) type CellMap<V> = HashMap<u64, V, BuildHasherDefault<CellHasher>>;

/// The cell of `x`: each coordinate's index `floor(x / res)` (an angle's
/// wrapped into `[0, round(2π / res))`), 16 bits each, packed.
pub(super) fn cell_key(x: &[f32], res: &[f32], angular: &[bool]) -> u64 {
    let mut key = 0u64;
    for (i, (&v, &r)) in x.iter().zip(res).enumerate() {
        let idx = if angular.get(i).copied().unwrap_or(false) {
            let bins = (std::f32::consts::TAU / r).round().max(1.0) as i64;
            let k = ((v + std::f32::consts::PI) / r).floor() as i64;
            k.rem_euclid(bins)
        } else {
            (v / r).floor() as i64
        };
        key = (key << 16) ^ ((idx as u64) & 0xFFFF);
    }
    key
}

/// Heap entry: cost bits (non-negative floats order as their bits),
/// insertion sequence, state, parent.
type Entry<X> = (Reverse<(u32, u64)>, HeapState<X>);

/// The part of a heap entry that does not take part in the ordering.
#[derive(Clone, Copy, Debug)]
struct HeapState<X> {
    state: X,
    cost: f32,
    parent: Option<u32>,
}

impl<X> PartialEq for HeapState<X> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
impl<X> Eq for HeapState<X> {}
impl<X> PartialOrd for HeapState<X> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<X> Ord for HeapState<X> {
    fn cmp(&self, _: &Self) -> std::cmp::Ordering {
        std::cmp::Ordering::Equal
    }
}

/// Runs the search from the problem's start with `controls` (see the
/// module docs). The first representative is the root (cost 0). The
/// problem's world should be large enough that its bounds never bind
/// within `max_cost` (the labels are meant to be obstacle free).
pub fn uniform_cost_search<S: System>(
    problem: &Problem<'_, S>,
    controls: &[S::Control],
    opts: &SearchOptions,
) -> Vec<Reached<S::State>> {
    let sys = problem.system();
    let angular = sys.angular();
    let res = &opts.resolution;
    let dt = problem.propagation().step * f32::from(opts.hold_steps);
    let mut closed: CellMap<()> = CellMap::default();
    let mut best: CellMap<f32> = CellMap::default();
    let mut heap: BinaryHeap<Entry<S::State>> = BinaryHeap::new();
    let mut out = Vec::new();
    let mut seq = 0u64;
    heap.push((
        Reverse((0.0f32.to_bits(), seq)),
        HeapState {
            state: *problem.start(),
            cost: 0.0,
            parent: None,
        },
    ));
    while let Some((_, e)) = heap.pop() {
        if out.len() >= opts.max_states {
            break;
        }
        let key = cell_key(e.state.as_ref(), res, angular);
        if closed.insert(key, ()).is_some() {
            continue;
        }
        let me = out.len() as u32;
        out.push(Reached {
            state: e.state,
            cost: e.cost,
            parent: e.parent,
        });
        if e.cost >= opts.max_cost {
            continue;
        }
        for u in controls {
            let Some(next) = problem.propagate(&e.state, u, opts.hold_steps) else {
                continue;
            };
            let c = e.cost + dt;
            let k = cell_key(next.as_ref(), res, angular);
            if closed.contains_key(&k) {
                continue;
            }
            match best.get_mut(&k) {
                Some(b) if *b <= c => continue,
                Some(b) => *b = c,
                None => {
                    best.insert(k, c);
                }
            }
            seq += 1;
            heap.push((
                Reverse((c.to_bits(), seq)),
                HeapState {
                    state: next,
                    cost: c,
                    parent: Some(me),
                },
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use l4kde_core::system::dubins::DubinsCar;
    use l4kde_core::system::PositionGoal;
    use l4kde_core::world::World;

    #[test]
    fn representatives_are_claimed_in_cost_order_and_chain_to_the_root() {
        let car = DubinsCar::default();
        let world = World::new([-50.0, -50.0], [50.0, 50.0], &[]).unwrap();
        let problem = Problem::new(
            car,
            world,
            [0.0, 0.0, 0.3],
            PositionGoal::disc([40.0, 40.0], 0.1),
            l4kde_core::problem::Propagation {
                step: 0.1,
                min_steps: 1,
                max_steps: 1,
            },
        )
        .unwrap();
        let s = car.max_steer();
        let controls = [[1.0, -s], [1.0, 0.0], [1.0, s]];
        let opts = SearchOptions {
            hold_steps: 1,
            resolution: vec![0.1, 0.1, 0.1],
            max_cost: 3.0,
            max_states: 100_000,
        };
        let r = uniform_cost_search(&problem, &controls, &opts);
        assert!(r.len() > 1000, "{}", r.len());
        assert_eq!(r[0].cost, 0.0);
        assert!(r.windows(2).all(|w| w[0].cost <= w[1].cost));
        for (i, x) in r.iter().enumerate().skip(1) {
            let p = x.parent.unwrap() as usize;
            assert!(p < i);
            assert!((x.cost - r[p].cost - 0.1).abs() < 1e-5);
        }
        // Every representative is reached no faster than a straight line
        // at top speed allows.
        for x in &r {
            let d = (x.state[0].powi(2) + x.state[1].powi(2)).sqrt();
            assert!(x.cost + 1e-4 >= d, "{x:?}");
        }
        // Straight ahead, 2 m: a representative within a cell of it is
        // reached in 2 s, give or take one primitive (a cell keeps one state).
        let (px, py) = (2.0 * 0.3f32.cos(), 2.0 * 0.3f32.sin());
        let ahead = r
            .iter()
            .filter(|x| (x.state[0] - px).hypot(x.state[1] - py) < 0.1)
            .filter(|x| (x.state[2] - 0.3).abs() < 0.1)
            .map(|x| x.cost)
            .fold(f32::INFINITY, f32::min);
        assert!((ahead - 2.0).abs() <= 0.1 + 1e-4, "{ahead}");
        // Deterministic.
        assert_eq!(uniform_cost_search(&problem, &controls, &opts), r);
    }
}
