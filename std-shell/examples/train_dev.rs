//! Development driver for datasets, training and planner-tree labels
//! (`labels` is not in the CLI yet; `dataset` and `train` are, as
//! `l4kde dataset` and `l4kde train`).
//!
//! ```text
//! cargo run --release -p l4kde --example train_dev -- dataset N OUT [SEED]
//! cargo run --release -p l4kde --example train_dev -- train DATA OUT FEATURES [HIDDEN] [MAX_SECONDS]
//! cargo run --release -p l4kde --example train_dev -- labels STARTS ITERS K ANCESTORS OUT
//! ```

use l4kde::dataset::{self, planner_labels, DatasetOptions, PlannerLabelOptions, TreePairs};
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
        "search-labels" => search_labels_dev(arg(1), arg(2).parse()?, arg(3).parse()?, arg(4))?,
        "trailer-compare" => trailer_compare(arg(1).parse()?, arg(2).parse()?)?,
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

/// The trailer's search labels against its previous (RRT tree) labels:
/// for every node of a tree-label run from a root, the cheapest search
/// representative from the same root in the node's cell (0.2 m, 0.15 rad,
/// 0.2 rad: the coarsest search scale's), and both against the tractor's
/// Dubins lower bound.
fn trailer_compare(roots: usize, per_root: usize) -> anyhow::Result<()> {
    use l4kde::dataset::planner_labels::SearchLabeled;
    use l4kde::dataset::search::{uniform_cost_search, SearchOptions};
    use l4kde_core::prelude::*;
    use l4kde_core::system::PositionGoal;
    use rayon::prelude::*;
    use std::collections::HashMap;
    let key = |x: &[f32; 4]| {
        let w = |v: f32, r: f32| (v / r).floor() as i32;
        let a = |v: f32, r: f32| {
            let bins = (std::f32::consts::TAU / r).round() as i32;
            (((v + std::f32::consts::PI) / r).floor() as i32).rem_euclid(bins)
        };
        [w(x[0], 0.2), w(x[1], 0.2), a(x[2], 0.15), a(x[3], 0.2)]
    };
    let t0 = std::time::Instant::now();
    let per: Vec<Vec<(f32, f32, f32, f32)>> = (0..roots)
        .into_par_iter()
        .map(|i| {
            let iters = dataset::TRAILER_LABEL_ITERATIONS;
            let lopts = PlannerLabelOptions {
                starts: 1,
                iterations: iters,
                capacity: iters as usize + 1,
                seed: 100 + i as u64,
                pairs: TreePairs { ancestors: 0 },
            };
            let rrt = Rrt::new(RrtParams {
                goal_bias: 0.0,
                control_samples: 4,
            });
            let pb = indicatif::ProgressBar::hidden();
            let table = planner_labels(
                &lopts,
                |_, rng| planner_labels::trailer_label_problem(10.0, rng),
                &rrt,
                &EuclideanScan::default(),
                &pb,
            )
            .unwrap();
            let row0 = table.row(0);
            let root = [row0[0], row0[1], row0[2], row0[3]];
            let t = Trailer::default();
            let m = 25.0;
            let world = World::new([-m, -m], [10.0 + m, 10.0 + m], &[]).unwrap();
            let goal = PositionGoal::disc([-m + 0.01, -m + 0.01], 0.001);
            let controls = t.search_controls();
            let mut best: HashMap<[i32; 4], ([f32; 4], f32)> = HashMap::new();
            for sc in t.search_scales() {
                let p = Problem::new(
                    t,
                    world,
                    root,
                    goal,
                    Propagation {
                        step: sc.step,
                        min_steps: 1,
                        max_steps: sc.hold_steps,
                    },
                )
                .unwrap();
                let r = uniform_cost_search(
                    &p,
                    &controls,
                    &SearchOptions {
                        hold_steps: sc.hold_steps,
                        resolution: sc.resolution.clone(),
                        max_cost: sc.max_cost,
                        max_states: sc.max_states,
                    },
                );
                for x in &r {
                    let e = best
                        .entry(key(&x.state))
                        .or_insert((x.state, f32::INFINITY));
                    if x.cost < e.1 {
                        *e = (x.state, x.cost);
                    }
                }
            }
            let step = (table.rows() / per_root.max(1)).max(1);
            let mut out = Vec::new();
            for k in (0..table.rows()).step_by(step) {
                let r = table.row(k);
                let b = [r[4], r[5], r[6], r[7]];
                if let Some(&(s, c)) = best.get(&key(&b)) {
                    out.push((
                        r[10],
                        c,
                        t.time_lower_bound(&root, &b),
                        t.time_lower_bound(&root, &s),
                    ));
                }
            }
            eprintln!(
                "root {i}: {} tree nodes, {} matched",
                table.rows(),
                out.len()
            );
            out
        })
        .collect();
    let all: Vec<_> = per.into_iter().flatten().collect();
    let stats = |name: &str, v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            return;
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        println!(
            "{name}: n {n} mean {mean:.3} p10 {:.3} median {:.3} p90 {:.3}",
            v[n / 10],
            v[n / 2],
            v[(n * 9) / 10]
        );
    };
    for min_cost in [0.0f32, 2.0] {
        let sel: Vec<_> = all.iter().filter(|x| x.0 >= min_cost).collect();
        println!("tree labels of at least {min_cost} s:");
        stats(
            "  search / tree label",
            &mut sel.iter().map(|x| f64::from(x.1 / x.0)).collect(),
        );
        stats(
            "  tree label / bound",
            &mut sel
                .iter()
                .filter(|x| x.2 > 0.0)
                .map(|x| f64::from(x.0 / x.2))
                .collect(),
        );
        stats(
            "  search label / bound",
            &mut sel
                .iter()
                .filter(|x| x.3 > 0.0)
                .map(|x| f64::from(x.1 / x.3))
                .collect(),
        );
    }
    println!("in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}
