//! Sharding: one benchmark (or dataset) cut into `N` parts that an
//! existing scheduler – a Slurm job array, GNU parallel – runs as `N`
//! independent processes, each with `--shard K/N` (1-based `K`).
//!
//! # Which runs a shard makes
//!
//! Every process computes the same assignment of the whole run matrix to
//! the `N` shards from the bench file alone, and makes its own part; no
//! process talks to another. The assignment is a partition (each run in
//! exactly one shard, whatever `N`, even `N` larger than the number of
//! runs) and is balanced in two ways ([`assign`]):
//!
//! * **every configuration is spread over the shards**: a configuration
//!   (scene and swept parameter values, planner, selector) with `S` seeds
//!   puts `⌊S/N⌋` or `⌈S/N⌉` of its seeds in each shard, so every shard
//!   has its fair share of every scene, Ω, planner and selector. A shard's
//!   records are a sample of the whole bench, and a slow configuration (the
//!   learned selector, an anytime planner that uses its whole time limit)
//!   cannot pile up in one shard;
//! * **the estimated cost is evened out**: the seeds that do not divide
//!   evenly go, most expensive configuration first, to the shards with the
//!   least estimated work so far (longest-processing-time-first). The
//!   estimate ([`estimated_cost_us`]) is a table of measured mean run
//!   times per system, planner and selector, cut by the bench's limits.
//!
//! Interleaving the run list (run `i` to shard `i mod N`) would be simpler
//! but is not balanced: the list cycles through the selectors, so with two
//! selectors and `N = 2` one shard would get every learned run.
//!
//! The same [`Shard`] cuts a dataset's sample stream into contiguous row
//! ranges ([`Shard::rows`]), so the shards' files, concatenated in order,
//! are the unsharded file's rows.

use crate::run;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Most shards a run may be cut into.
pub const MAX_SHARDS: usize = 1_000_000;

/// One part of `N`: `--shard K/N`, `K` in `1..=N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// The whole run: shard 1 of 1.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Shard `index` (1-based) of `count`; refuses `count = 0`, more than
    /// [`MAX_SHARDS`], `index = 0` and `index > count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 {
            return Err(format!(
                "the shard count N of K/N must be at least 1 (got {index}/{count})"
            ));
        }
        if count > MAX_SHARDS {
            return Err(format!(
                "the shard count N of K/N must be at most {MAX_SHARDS} (got {count})"
            ));
        }
        if index == 0 || index > count {
            return Err(format!(
                "the shard K of K/N is 1-based and must be in 1..={count} (got {index}/{count})"
            ));
        }
        Ok(Shard { index, count })
    }

    /// `K`, 1-based.
    pub fn index(self) -> usize {
        self.index
    }

    /// `N`.
    pub fn count(self) -> usize {
        self.count
    }

    /// This shard's contiguous part of `0..len`: rows
    /// `⌊(K−1)·len/N⌋..⌊K·len/N⌋`. The parts of `1/N..N/N` follow each
    /// other and cover `0..len`, and their lengths differ by at most one.
    ///
    /// ```
    /// use l4kde::bench::Shard;
    /// let parts: Vec<_> = (1..=3).map(|k| Shard::new(k, 3).unwrap().rows(10)).collect();
    /// assert_eq!(parts, [0..3, 3..6, 6..10]);
    /// ```
    pub fn rows(self, len: usize) -> Range<usize> {
        let cut = |k: usize| (k as u128 * len as u128 / self.count as u128) as usize;
        cut(self.index - 1)..cut(self.index)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `K/N`, e.g. `2/8`.
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("expected K/N with whole numbers K and N, e.g. 2/8 (got `{s}`)");
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n)
    }
}

/// Measured mean wall time per run to the first solution (s) and per
/// iteration (µs), per system, planner and selector: the committed
/// Table 1, Table 2 and exact-selector benches (`bench/results/`, 20
/// seeds, one job at a time). Only their ratios matter.
const MEASURED: &[(&str, &str, &str, f64, f64)] = &[
    ("dubins", "rrt", "euclidean", 0.0069, 2.4),
    ("dubins", "rrt", "learned", 0.0747, 42.4),
    ("dubins", "rrt", "exact", 0.0902, 36.4),
    ("dubins", "ao-rrt", "euclidean", 0.0333, 8.6),
    ("dubins", "ao-rrt", "learned", 0.0272, 43.4),
    ("dubins", "ao-rrt", "exact", 0.0292, 35.9),
    ("dubins", "anytime-rrt", "euclidean", 0.0334, 8.6),
    ("dubins", "anytime-rrt", "learned", 0.0273, 43.5),
    ("dubins", "anytime-rrt", "exact", 0.0307, 37.8),
    ("dubins", "sst", "euclidean", 0.0140, 2.9),
    ("dubins", "sst", "learned", 0.0403, 14.7),
    ("dubins", "sst", "exact", 0.0444, 9.7),
    ("dubins", "sst-star", "euclidean", 0.0098, 2.9),
    ("dubins", "sst-star", "learned", 0.0295, 15.2),
    ("dubins", "sst-star", "exact", 0.0287, 12.1),
    ("dubins", "ao-est", "euclidean", 0.1203, 9.7),
    ("pendulum", "rrt", "euclidean", 0.0036, 10.4),
    ("pendulum", "rrt", "learned", 0.3407, 329.1),
    ("pendulum", "ao-rrt", "euclidean", 0.0454, 92.3),
    ("pendulum", "ao-rrt", "learned", 0.1289, 367.4),
    ("pendulum", "anytime-rrt", "euclidean", 0.0447, 91.0),
    ("pendulum", "anytime-rrt", "learned", 0.1227, 349.8),
    ("pendulum", "sst", "euclidean", 0.0054, 13.7),
    ("pendulum", "sst", "learned", 0.1043, 152.0),
    ("pendulum", "sst-star", "euclidean", 0.0053, 12.5),
    ("pendulum", "sst-star", "learned", 0.1107, 174.1),
    ("pendulum", "ao-est", "euclidean", 0.0367, 49.5),
    ("trailer", "rrt", "euclidean", 0.0382, 10.1),
    ("trailer", "rrt", "learned", 2.5625, 879.6),
    ("trailer", "ao-rrt", "euclidean", 0.0474, 55.3),
    ("trailer", "ao-rrt", "learned", 0.3255, 380.6),
    ("trailer", "anytime-rrt", "euclidean", 0.0437, 50.9),
    ("trailer", "anytime-rrt", "learned", 0.3086, 360.9),
    ("trailer", "sst", "euclidean", 0.0649, 11.1),
    ("trailer", "sst", "learned", 0.3723, 84.2),
    ("trailer", "sst-star", "euclidean", 0.0459, 10.5),
    ("trailer", "sst-star", "learned", 0.4007, 120.6),
    ("trailer", "ao-est", "euclidean", 0.1484, 38.5),
];

/// What a run costs when the table has no entry: a Euclidean run's or a
/// network's (about the medians of [`MEASURED`]).
fn fallback(selector: &str) -> (f64, f64) {
    if selector == "euclidean" {
        (0.04, 10.0)
    } else {
        (0.3, 200.0)
    }
}

/// The limits that decide how long a run may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunLimits {
    /// Wall-clock budget, s (`None` or more than [`run::MAX_TIME_LIMIT_S`]: none).
    pub time_limit_s: Option<f64>,
    /// Iteration budget.
    pub max_iterations: Option<u64>,
    /// Every planner ends at its first solution.
    pub first_solution: bool,
}

/// The estimated cost of one run, in µs (at least 1): the measured mean
/// time to a first solution (the table `MEASURED` in the source) for a run that ends there (RRT
/// always, every planner with `first_solution`), else the whole budget;
/// either way at most the budget (the time limit, or the iteration budget
/// times the measured time per iteration). A run `plan` refuses at once
/// (an unknown planner or selector, AO-EST with a network) costs 1.
pub fn estimated_cost_us(system: &str, planner: &str, selector: &str, limits: RunLimits) -> u64 {
    let refused = !run::PLANNERS.contains(&planner)
        || !run::SELECTORS.contains(&selector)
        || (planner == "ao-est" && selector != "euclidean");
    if refused {
        return 1;
    }
    let (first_s, per_iteration_us) = MEASURED
        .iter()
        .find(|m| m.0 == system && m.1 == planner && m.2 == selector)
        .map_or_else(|| fallback(selector), |m| (m.3, m.4));
    let by_time = limits
        .time_limit_s
        .filter(|t| *t <= run::MAX_TIME_LIMIT_S)
        .unwrap_or(f64::INFINITY);
    let by_iterations = limits
        .max_iterations
        .map_or(f64::INFINITY, |n| n as f64 * per_iteration_us * 1e-6);
    let budget = by_time.min(by_iterations);
    let seconds = if limits.first_solution || planner == "rrt" || !budget.is_finite() {
        first_s.min(budget)
    } else {
        budget
    };
    (seconds * 1e6).clamp(1.0, 1e15) as u64
}

/// Assigns the runs of `costs.len()` configurations × `seeds` seeds to
/// `shards` shards. Returns the 0-based shard of every run, configuration
/// by configuration (run `c·seeds + s` is seed `s` of configuration `c`),
/// and the estimated cost of each shard.
///
/// Configuration `c` (estimated cost `costs[c]` per run) gives every shard
/// `⌊seeds/shards⌋` of its seeds, rotated by `c` so that a seed number
/// does not always land in the same shard, and its remaining
/// `seeds mod shards` seeds to the shards with the least cost so far, one
/// each. Configurations are taken most expensive first (ties in their
/// order), ties between shards go to the lower index: the result depends
/// on the arguments alone.
///
/// ```
/// use l4kde::bench::shard::assign;
/// // Two configurations, one ten times dearer, three seeds, two shards.
/// let (shard, load) = assign(&[10, 1], 3, 2);
/// assert_eq!(shard, [0, 1, 0, 1, 0, 1]);
/// assert_eq!(load, [21, 12]);
/// ```
pub fn assign(costs: &[u64], seeds: usize, shards: usize) -> (Vec<usize>, Vec<u64>) {
    let shards = shards.max(1);
    let mut out = vec![0usize; costs.len() * seeds];
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by_key(|&c| (Reverse(costs[c]), c));
    let (rounds, rest) = (seeds / shards, seeds % shards);
    // Every full round adds the same cost to every shard, so the heap
    // holds only what the remainders added; `uniform` is the rest.
    let mut uniform: u64 = 0;
    let mut extra = vec![0u64; shards];
    let mut heap: BinaryHeap<Reverse<(u64, usize)>> =
        (0..shards).map(|k| Reverse((0, k))).collect();
    for c in order {
        let cost = costs[c];
        let runs = &mut out[c * seeds..(c + 1) * seeds];
        for (s, slot) in runs.iter_mut().take(rounds * shards).enumerate() {
            *slot = (s + c) % shards;
        }
        uniform = uniform.saturating_add(cost.saturating_mul(rounds as u64));
        let mut taken = Vec::with_capacity(rest);
        for slot in runs.iter_mut().skip(rounds * shards) {
            let Some(Reverse((load, k))) = heap.pop() else {
                break;
            };
            *slot = k;
            taken.push((load.saturating_add(cost), k));
        }
        for (load, k) in taken {
            extra[k] = load;
            heap.push(Reverse((load, k)));
        }
    }
    let load = extra.iter().map(|e| e.saturating_add(uniform)).collect();
    (out, load)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse_with_reasons() {
        assert_eq!("2/8".parse::<Shard>(), Shard::new(2, 8));
        assert_eq!(" 1 / 1 ".parse::<Shard>(), Ok(Shard::WHOLE));
        assert_eq!(Shard::new(3, 7).unwrap().to_string(), "3/7");
        for (text, why) in [
            ("0/3", "1-based and must be in 1..=3 (got 0/3)"),
            ("4/3", "must be in 1..=3 (got 4/3)"),
            ("1/0", "must be at least 1 (got 1/0)"),
            ("0/0", "must be at least 1 (got 0/0)"),
            ("2", "expected K/N"),
            ("a/3", "expected K/N"),
            ("-1/3", "expected K/N"),
            ("1/2/3", "expected K/N"),
            ("1/2000000", "at most 1000000"),
        ] {
            let e = text.parse::<Shard>().unwrap_err();
            assert!(e.contains(why), "{text}: {e}");
        }
    }

    #[test]
    fn row_ranges_tile_the_stream() {
        for len in [0usize, 1, 2, 7, 10, 4096, 100_003] {
            for n in [1usize, 2, 3, 7, 16, 1000] {
                let mut next = 0;
                for k in 1..=n {
                    let r = Shard::new(k, n).unwrap().rows(len);
                    assert_eq!(r.start, next, "len {len}, {k}/{n}");
                    assert!(r.len() <= len / n + 1 && r.len() >= len / n);
                    next = r.end;
                }
                assert_eq!(next, len);
            }
        }
        assert_eq!(
            Shard::new(2, 2).unwrap().rows(usize::MAX),
            usize::MAX / 2..usize::MAX
        );
    }

    /// A small deterministic generator for the property test.
    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        *state >> 33
    }

    #[test]
    fn every_run_in_one_shard_and_every_configuration_spread() {
        let mut rng = 7u64;
        for _ in 0..300 {
            let configs = 1 + (lcg(&mut rng) % 40) as usize;
            let seeds = 1 + (lcg(&mut rng) % 25) as usize;
            let shards = 1 + (lcg(&mut rng) % 30) as usize;
            let costs: Vec<u64> = (0..configs).map(|_| 1 + lcg(&mut rng) % 1000).collect();
            let (shard, load) = assign(&costs, seeds, shards);
            assert_eq!(shard.len(), configs * seeds);
            assert!(shard.iter().all(|&k| k < shards));
            // The loads are the runs' costs, shard by shard.
            let mut sum = vec![0u64; shards];
            for (i, &k) in shard.iter().enumerate() {
                sum[k] += costs[i / seeds];
            }
            assert_eq!(sum, load);
            // Each configuration: ⌊S/N⌋ or ⌈S/N⌉ seeds per shard.
            for c in 0..configs {
                let mut per = vec![0usize; shards];
                for &k in &shard[c * seeds..(c + 1) * seeds] {
                    per[k] += 1;
                }
                let (lo, hi) = (seeds / shards, seeds.div_ceil(shards));
                assert!(per.iter().all(|&p| p == lo || p == hi), "{per:?}");
            }
            // Balanced: no shard above the mean by more than the dearest run.
            let total: u64 = costs.iter().sum::<u64>() * seeds as u64;
            let max = *load.iter().max().unwrap();
            let dearest = *costs.iter().max().unwrap();
            assert!(
                max as f64 <= total as f64 / shards as f64 + dearest as f64,
                "{load:?} {costs:?} {seeds}"
            );
            // Deterministic.
            assert_eq!(assign(&costs, seeds, shards), (shard, load));
        }
    }

    #[test]
    fn costs_follow_the_limits() {
        let first = RunLimits {
            time_limit_s: Some(10.0),
            max_iterations: None,
            first_solution: true,
        };
        let e = estimated_cost_us("dubins", "rrt", "euclidean", first);
        let l = estimated_cost_us("dubins", "rrt", "learned", first);
        assert_eq!((e, l), (6_900, 74_700));
        // An anytime planner that keeps going uses its whole time limit.
        let anytime = RunLimits {
            first_solution: false,
            ..first
        };
        assert_eq!(
            estimated_cost_us("dubins", "ao-rrt", "euclidean", anytime),
            10_000_000
        );
        assert_eq!(estimated_cost_us("dubins", "rrt", "euclidean", anytime), e);
        // The iteration budget caps it; refused runs cost nothing.
        let short = RunLimits {
            time_limit_s: Some(1e20),
            max_iterations: Some(100),
            first_solution: false,
        };
        assert_eq!(estimated_cost_us("trailer", "sst", "learned", short), 8_420);
        assert_eq!(estimated_cost_us("dubins", "ao-est", "learned", first), 1);
        assert_eq!(estimated_cost_us("dubins", "magic", "euclidean", first), 1);
        assert_eq!(estimated_cost_us("robot", "rrt", "learned", first), 300_000);
    }
}
