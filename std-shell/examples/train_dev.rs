//! Development driver for datasets, training and planner-tree labels
//! (`labels` is not in the CLI yet; `dataset` and `train` are, as
//! `l4kde dataset` and `l4kde train`).
//!
//! ```text
//! cargo run --release -p l4kde --example train_dev -- dataset N OUT [SEED]
//! cargo run --release -p l4kde --example train_dev -- train DATA OUT FEATURES [HIDDEN] [MAX_SECONDS]
//! cargo run --release -p l4kde --example train_dev -- labels STARTS ITERS K ANCESTORS OUT
//! ```

use l4kde::dataset::{
    self, planner_labels, DatasetOptions, Labeled, PlannerLabelOptions, TreePairs,
};
use l4kde::train::{train_file, TrainOptions};
use l4kde_core::nn::features::FeatureKind;
use l4kde_core::plan::rrt::{Rrt, RrtParams};
use l4kde_core::select::euclidean::EuclideanScan;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| args.get(i).map(String::as_str).unwrap_or("");
    match arg(0) {
        "dataset" => {
            let opts = DatasetOptions {
                samples: arg(1).parse()?,
                out: PathBuf::from(arg(2)),
                seed: arg(3).parse().unwrap_or(1),
                ..DatasetOptions::default()
            };
            let s = dataset::generate(&opts, true)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        "train" => {
            let opts = TrainOptions {
                data: arg(1).split(',').map(PathBuf::from).collect(),
                out: PathBuf::from(arg(2)),
                features: FeatureKind::from_name(arg(3)).unwrap_or(FeatureKind::Canonical),
                hidden: arg(4).parse().unwrap_or(32),
                max_seconds: arg(5).parse().ok(),
                batch: arg(6).parse().unwrap_or(256),
                lr: arg(7).parse().unwrap_or(3e-3),
                ..TrainOptions::default()
            };
            let s = train_file(&opts)?;
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        "labels" => {
            let opts = PlannerLabelOptions {
                starts: arg(1).parse()?,
                iterations: arg(2).parse()?,
                capacity: arg(2).parse::<usize>()? + 1,
                seed: 1,
                pairs: TreePairs {
                    ancestors: arg(4).parse()?,
                },
            };
            let rrt = Rrt::new(RrtParams {
                goal_bias: 0.0,
                control_samples: arg(3).parse()?,
            });
            let rates = dataset::default_turn_rates();
            let t0 = std::time::Instant::now();
            let pb = dataset::progress_bar(opts.starts as u64, true, "trees");
            let table = planner_labels(
                &opts,
                |_, rng| dataset::planner_labels::dubins_label_problem(&rates, 10.0, rng),
                &rrt,
                &EuclideanScan::default(),
                &pb,
            )?;
            pb.finish_and_clear();
            let secs = t0.elapsed().as_secs_f64();
            table.save(&PathBuf::from(arg(5)))?;
            let q = dataset::planner_labels::dubins_label_quality(&table)?;
            println!("rows {} in {secs:.1} s\n{}", table.rows(), serde_json::to_string_pretty(&q)?);
        }
        "search-car" => search_car(arg(1).parse()?, arg(2).parse()?, arg(3).parse()?, arg(4).parse()?, arg(5).parse()?, arg(6))?,
        "search-labels" => search_labels_dev(arg(1), arg(2).parse()?, arg(3).parse()?, arg(4))?,
        "sst-labels" => sst_labels(arg(1).parse()?, arg(2).parse()?, arg(3).parse()?, arg(4))?,
        _ => anyhow::bail!("usage: dataset N OUT [SEED] | train DATA OUT FEATURES [HIDDEN] [MAX_S] | labels STARTS ITERS K ANCESTORS OUT"),
    }
    Ok(())
}

/// SST* obstacle-free on the car: active nodes' cost-to-come as labels.
fn sst_labels(starts: usize, iters: u64, radius_scale: f32, out: &str) -> anyhow::Result<()> {
    use l4kde_core::prelude::*;
    use rayon::prelude::*;
    let rates = dataset::default_turn_rates();
    let t0 = std::time::Instant::now();
    let parts: Vec<dataset::Table> = (0..starts)
        .into_par_iter()
        .map(|i| {
            let mut rng = dataset::chunk_rng(1, i as u64);
            let problem =
                dataset::planner_labels::dubins_label_problem(&rates, 10.0, &mut rng).unwrap();
            let cap = (iters as usize + 2).min(400_000);
            let mut slots = vec![Node::EMPTY; cap];
            let mut tree = Tree::new(&mut slots);
            let mut w = vec![Witness::EMPTY; cap];
            let wn = IndexStorage::<[f32; 3]>::nodes_for(cap, WITNESS_BUCKET);
            let (mut wl, mut wk, mut wh) = (
                vec![Link::EMPTY; cap],
                vec![KdNode::EMPTY; wn],
                vec![HeapItem::EMPTY; wn + 256],
            );
            let mut p = SstStarParams::for_problem(&problem);
            p.sst.selection_radius *= radius_scale;
            p.sst.witness_radius *= radius_scale;
            p.sst.goal_bias = 0.0;
            let mut sst = SstStar::indexed(
                p,
                &mut w,
                IndexStorage {
                    links: &mut wl,
                    nodes: &mut wk,
                    heap: &mut wh,
                },
                Metric::of(problem.system()),
            )
            .unwrap();
            let n = IndexStorage::<[f32; 3]>::nodes_for(cap, 8);
            let (mut l, mut k, mut h) = (
                vec![Link::EMPTY; cap],
                vec![KdNode::EMPTY; n],
                vec![HeapItem::EMPTY; n + 256],
            );
            let mut sel = EuclideanSelector::new(
                problem.system(),
                EuclideanScorer,
                IndexStorage {
                    links: &mut l,
                    nodes: &mut k,
                    heap: &mut h,
                },
            )
            .unwrap();
            sst.solve(
                &problem,
                &mut tree,
                &mut sel,
                &mut rng,
                &mut IterationLimit(iters),
            );
            let root = tree.root().unwrap();
            let r = tree.get(root).unwrap().state;
            let pairs: Vec<_> = tree
                .iter()
                .filter(|(id, n)| *id != root && n.is_active())
                .map(|(_, n)| (r, n.state, n.cost))
                .collect();
            let mut t = dataset::Table::for_system::<DubinsCar>();
            dataset::rows_of(problem.system(), &pairs, &mut t);
            t
        })
        .collect();
    let mut table = dataset::Table::for_system::<l4kde_core::system::dubins::DubinsCar>();
    for p in parts {
        table.data.extend_from_slice(&p.data);
    }
    let secs = t0.elapsed().as_secs_f64();
    table.save(&PathBuf::from(out))?;
    let q = dataset::planner_labels::dubins_label_quality(&table)?;
    println!(
        "rows {} in {secs:.1} s\n{}",
        table.rows(),
        serde_json::to_string_pretty(&q)?
    );
    Ok(())
}

/// Uniform-cost search on the car: every representative's label against the exact cost.
fn search_car(
    starts: usize,
    step: f32,
    res_pos: f32,
    res_th: f32,
    max_cost: f32,
    controls: &str,
) -> anyhow::Result<()> {
    use l4kde::dataset::search::{uniform_cost_search, SearchOptions};
    use l4kde_core::prelude::*;
    use rayon::prelude::*;
    let rates = dataset::default_turn_rates();
    let t0 = std::time::Instant::now();
    let ncontrols: usize = controls.parse().unwrap_or(3);
    let parts: Vec<(dataset::Table, usize)> = (0..starts)
        .into_par_iter()
        .map(|i| {
            let mut rng = dataset::chunk_rng(1, i as u64);
            let w = rates[rng.below(rates.len() as u32) as usize];
            let car = DubinsCar::new(DubinsParams {
                turn_rate: w,
                ..Default::default()
            })
            .unwrap();
            let e = 4.0 * max_cost + 10.0;
            let world = World::new([-e, -e], [e, e], &[]).unwrap();
            let start = [0.0, 0.0, rng.range(-3.14159, 3.14159)];
            let problem = Problem::new(
                car,
                world,
                start,
                PositionGoal::disc([e - 0.5, e - 0.5], 0.05),
                Propagation {
                    step,
                    min_steps: 1,
                    max_steps: 1,
                },
            )
            .unwrap();
            let s = car.max_steer();
            let us: Vec<[f32; 2]> = (0..ncontrols)
                .map(|k| [1.0, -s + 2.0 * s * k as f32 / (ncontrols - 1) as f32])
                .collect();
            let r = uniform_cost_search(
                &problem,
                &us,
                &SearchOptions {
                    hold_steps: 1,
                    resolution: vec![res_pos, res_pos, res_th],
                    max_cost,
                    max_states: 5_000_000,
                },
            );
            let pairs: Vec<_> = r.iter().skip(1).map(|x| (start, x.state, x.cost)).collect();
            let mut t = dataset::Table::for_system::<DubinsCar>();
            dataset::rows_of(&car, &pairs, &mut t);
            (t, r.len())
        })
        .collect();
    let mut table = dataset::Table::for_system::<DubinsCar>();
    let mut reps = 0;
    for (p, n) in parts {
        table.data.extend_from_slice(&p.data);
        reps += n;
    }
    let secs = t0.elapsed().as_secs_f64();
    println!("{reps} representatives in {secs:.1} s");
    let mut shown = 0;
    for i in 0..table.rows() {
        let r = table.row(i);
        let (car, a, b) = l4kde_core::system::dubins::DubinsCar::from_row(&r[..7])?;
        let ex = dataset::dubins_cost(car.params(), &a, &b).unwrap_or(f32::NAN);
        if r[7] < 0.99 * ex && shown < 8 {
            shown += 1;
            let mut p = *car.params();
            let mut rel = vec![];
            for eps in [1e-6f32, 1e-5, 1e-4, 1e-3] {
                p.turn_rate = car.params().turn_rate * (1.0 + eps);
                rel.push(dataset::dubins_cost(&p, &a, &b).unwrap_or(f32::NAN));
            }
            println!(
                "label {} exact {ex} relaxed {rel:?} a {a:?} b {b:?} w {}",
                r[7],
                car.params().turn_rate
            );
        }
    }
    // Quality by cost band.
    for (lo, hi) in [
        (0.0f32, 1.0f32),
        (1.0, 3.0),
        (3.0, 10.0),
        (10.0, 1e9),
        (0.0, 1e9),
    ] {
        let mut t = dataset::Table::for_system::<DubinsCar>();
        for i in 0..table.rows() {
            let r = table.row(i);
            if r[7] >= lo && r[7] < hi {
                t.push(r);
            }
        }
        if t.rows() == 0 {
            continue;
        }
        // Subsample for speed.
        let mut s = dataset::Table::for_system::<DubinsCar>();
        let step = (t.rows() / 50_000).max(1);
        for i in (0..t.rows()).step_by(step) {
            s.push(t.row(i));
        }
        let q = dataset::planner_labels::dubins_label_quality(&s)?;
        println!(
            "cost [{lo}, {hi}): n {} mean {:.3} p50 {:.3} p90 {:.3} p99 {:.3} min {:.4}",
            t.rows(),
            q.mean_ratio,
            q.p50,
            q.p90,
            q.p99,
            q.min
        );
    }
    Ok(())
}

#[allow(dead_code)]
fn low_ratio_probe() {}

fn search_labels_dev(system: &str, roots: usize, per_root: usize, out: &str) -> anyhow::Result<()> {
    use l4kde::dataset::planner_labels::*;
    let opts = SearchLabelOptions {
        roots,
        per_root,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let pb = dataset::progress_bar(roots as u64, true, "roots");
    let table = match system {
        "dubins" => {
            let rates = dataset::default_turn_rates();
            search_labels(
                &opts,
                |_, rng| dubins_search_problem(&rates, 10.0, rng),
                &pb,
            )?
        }
        "trailer" => search_labels(
            &opts,
            |_, rng| trailer_search_problem(&[0.5], 10.0, rng),
            &pb,
        )?,
        _ => search_labels(
            &opts,
            |_, rng| pendulum_search_problem(&[10.0], &[5.0], rng),
            &pb,
        )?,
    };
    pb.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    table.save(&PathBuf::from(out))?;
    println!("rows {} in {secs:.1} s", table.rows());
    if system == "dubins" {
        let q = dubins_label_quality(&table)?;
        println!("{}", serde_json::to_string_pretty(&q)?);
    }
    Ok(())
}
