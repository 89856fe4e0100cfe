//! Datasets and training: determinism, the file format and its refusals,
//! the linfa algorithm, and the exchange type it writes.

use l4kde::dataset::{
    self, append_tree, dubins_cost, generate_dubins, load, parse, planner_labels,
    planner_labels::{dubins_label_problem, dubins_label_quality},
    DatasetOptions, Labeled, PlannerLabelOptions, Table, TreePairs,
};
use l4kde::mlp::FloatMlp;
use l4kde::train::{featurize, MlpParams, TrainError, TrainOptions};
use l4kde_core::nn::features::{FeatureKind, Featurize};
use l4kde_core::plan::rrt::{Rrt, RrtParams};
use l4kde_core::plan::{IterationLimit, Planner};
use l4kde_core::rng::Rng;
use l4kde_core::select::euclidean::EuclideanScan;
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::tree::{Node, Tree};
use linfa::prelude::*;
use ndarray::Array1;
use std::path::PathBuf;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("l4kde-dataset-train-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn small(samples: usize, seed: u64) -> Table {
    let opts = DatasetOptions {
        samples,
        seed,
        ..DatasetOptions::default()
    };
    generate_dubins(&opts, &indicatif::ProgressBar::hidden())
        .unwrap()
        .0
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn generation_is_deterministic_whatever_the_thread_count() {
    let n = 2 * dataset::CHUNK + 17;
    let one = in_pool(1, || small(n, 9));
    let two = in_pool(2, || small(n, 9));
    let three = in_pool(3, || small(n, 9));
    assert_eq!(one.rows(), n);
    let bits = |t: &Table| t.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(bits(&one), bits(&three));
    assert_ne!(bits(&one), bits(&small(n, 10)), "the seed matters");
    // Every label is the exact cost of its row, and finite.
    for i in (0..n).step_by(97) {
        let r = one.row(i);
        let (car, a, b) = DubinsCar::from_row(&r[..7]).unwrap();
        assert_eq!(dubins_cost(car.params(), &a, &b), Some(r[7]));
    }
}

#[test]
fn csv_round_trip_is_exact_and_pandas_shaped() {
    let t = small(500, 3);
    let path = temp("round_trip.csv");
    t.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("x0,y0,theta0,x1,y1,theta1,turn_rate,cost\n"));
    let back = load(&path).unwrap();
    assert_eq!(back.columns, t.columns);
    assert_eq!(back.rows(), 500);
    for (a, b) in back.data.iter().zip(&t.data) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    // The default turn rates are the paper's 15 values in [0.5, π].
    let mut rates: Vec<u32> = t.data.chunks(8).map(|r| r[6].to_bits()).collect();
    rates.sort_unstable();
    rates.dedup();
    assert_eq!(rates.len(), 15);
}

#[test]
fn bad_lines_are_refused_with_their_line_number() {
    let h = "x0,y0,theta0,x1,y1,theta1,turn_rate,cost\n";
    let good = "1,2,0.5,3,4,-0.5,1.2,3.3\n";
    let cases = [
        (
            format!("{h}{good}1,2,NaN,3,4,-0.5,1.2,3.3\n"),
            ":3:",
            "finite",
        ),
        (
            format!("{h}1,2,0.5,3,4,-0.5,1.2\n"),
            ":2:",
            "expected 8 columns, found 7",
        ),
        (
            format!("{h}{good}{good}1,2,0.5,3,4,-0.5,1.2,3.3,9\n"),
            ":4:",
            "found 9",
        ),
        (
            format!("{h}{good}1,2,abc,3,4,-0.5,1.2,3.3\n"),
            ":3:",
            "not a number",
        ),
        (format!("{h}{good}\n{good}"), ":3:", "empty line"),
        (format!("{h}1,2,0.5,3,4,-0.5,1.2,inf\n"), ":2:", "finite"),
    ];
    for (text, line, what) in &cases {
        let e = parse("f.csv", text).unwrap_err().to_string();
        assert!(e.contains(&format!("f.csv{line}")), "{e}");
        assert!(e.contains(what), "{e}");
    }
    assert!(parse("f.csv", "").is_err());
    assert!(parse("f.csv", "a,b\n")
        .unwrap_err()
        .to_string()
        .contains("cost"));
    let ok = parse("f.csv", &format!("{h}{}\r\n{good}", good.trim_end())).unwrap();
    assert_eq!(ok.rows(), 2);
    // Files with different headers are not mixed.
    let a = temp("mix_a.csv");
    let b = temp("mix_b.csv");
    std::fs::write(&a, format!("{h}{good}")).unwrap();
    std::fs::write(&b, "p,q,cost\n1,2,3\n").unwrap();
    let e = dataset::load_many(&[a, b]).unwrap_err().to_string();
    assert!(e.contains("differs"), "{e}");
}

#[test]
fn param_guard_rejects_bad_parameters() {
    assert!(MlpParams::new().check_ref().is_ok());
    let bad = [
        MlpParams::new().hidden(0),
        MlpParams::new().depth(0),
        MlpParams::new().learning_rate(f32::NAN),
        MlpParams::new().learning_rate(0.0),
        MlpParams::new().batch_size(0),
        MlpParams::new().epochs(0),
        MlpParams::new().patience(0),
        MlpParams::new().validation_fraction(0.0),
        MlpParams::new().validation_fraction(0.9),
        MlpParams::new().target_range(0.9, 0.1),
        MlpParams::new().target_range(0.0, 0.5),
        MlpParams::new().max_seconds(Some(-1.0)),
    ];
    for p in bad {
        assert!(p.clone().check().is_err(), "{p:?} accepted");
        // The unchecked set refuses to fit too, through linfa's blanket impl.
        let ds = Dataset::new(
            ndarray::Array2::<f32>::zeros((200, 2)),
            Array1::<f32>::zeros(200),
        );
        let r: Result<_, TrainError> = p.fit(&ds);
        assert!(matches!(r, Err(TrainError::Params(_))));
    }
}

fn dubins_data(n: usize, kind: FeatureKind) -> Dataset<f32, f32, ndarray::Ix1> {
    featurize::<DubinsCar>(&small(n, 21), kind).unwrap()
}

#[test]
fn too_few_samples_say_so() {
    let ds = dubins_data(50, FeatureKind::Canonical);
    let e = MlpParams::new().fit(&ds).unwrap_err();
    assert!(
        matches!(e, TrainError::TooFewSamples { have: 50, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("too few samples"));
}

#[test]
fn training_reduces_the_loss_and_is_deterministic() {
    let ds = dubins_data(3000, FeatureKind::Canonical);
    let params = MlpParams::new()
        .hidden(16)
        .epochs(15)
        .batch_size(64)
        .patience(15)
        .seed(4);
    let a = params.fit(&ds).unwrap();
    let first = a.history[0].val_loss;
    let best = a.history[a.best_epoch].val_loss;
    assert!(a.best_epoch > 0);
    assert!(best < 0.3 * first, "val loss {first} -> {best}");
    assert!(a.history.last().unwrap().train_loss < a.history[0].train_loss);
    assert!(a.validation.r2 > 0.5, "{:?}", a.validation);
    let b = in_pool(1, || params.fit(&ds).unwrap());
    assert_eq!(a.net, b.net, "same seed, one thread: same weights");
    assert_eq!(a.split, (2700, 300));
}

#[test]
fn the_written_float_mlp_predicts_what_the_model_predicts() {
    let table = small(1500, 8);
    for kind in [FeatureKind::Raw, FeatureKind::Canonical] {
        let ds = featurize::<DubinsCar>(&table, kind).unwrap();
        let model = MlpParams::new()
            .hidden(8)
            .epochs(3)
            .seed(2)
            .fit(&ds)
            .unwrap();
        let mlp = model.to_float_mlp("dubins", kind);
        assert_eq!(mlp.input_dim(), DubinsCar::feature_dim(kind));
        assert_eq!(mlp.layers.len(), 6, "5 hidden layers and the output");
        assert!(mlp.layers[..5].iter().all(|l| l.relu) && !mlp.layers[5].relu);
        // Through JSON, as the quantiser reads it.
        let json = serde_json::to_string(&mlp).unwrap();
        let mlp: FloatMlp = serde_json::from_str(&json).unwrap();
        assert_eq!(mlp.features, kind.name());
        let pred: Array1<f32> = model.predict(ds.records());
        for i in 0..200 {
            let r = table.row(i);
            let (car, a, b) = DubinsCar::from_row(&r[..7]).unwrap();
            let mut f = [0.0f32; 7];
            car.features(kind, &a, &b, &mut f);
            let p = mlp.predict(&f[..mlp.input_dim()]);
            assert!(
                (p - pred[i]).abs() <= 1e-4 * (1.0 + p.abs()),
                "{kind:?} row {i}: FloatMlp {p} vs model {}",
                pred[i]
            );
        }
    }
}

#[test]
fn train_file_writes_the_model_and_the_loss_curve() {
    let data = temp("tf.csv");
    small(1200, 5).save(&data).unwrap();
    let out = temp("tf.l4w");
    let opts = TrainOptions {
        data: vec![data.clone(), data],
        out: out.clone(),
        hidden: 8,
        epochs: 2,
        progress: false,
        ..TrainOptions::default()
    };
    let s = l4kde::train::train_file(&opts).unwrap();
    assert_eq!(s.samples, 2400, "both files are read");
    assert_eq!(s.float_json, temp("tf.float.json"));
    let mlp: FloatMlp =
        serde_json::from_str(&std::fs::read_to_string(&s.float_json).unwrap()).unwrap();
    assert_eq!(mlp.system, "dubins");
    assert_eq!(s.curve_csv, temp("tf.loss.csv"));
    let csv = std::fs::read_to_string(&s.curve_csv).unwrap();
    assert!(csv.starts_with("epoch,wall_s,train_loss,val_loss\n"));
    assert_eq!(csv.lines().count(), 1 + 3, "epoch 0 and two epochs");
    let png = std::fs::read(&s.curve_png).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn tree_transitions_append_to_a_dataset_file() {
    let rates = [1.0f32];
    let mut rng = Rng::seed(3);
    let problem = dubins_label_problem(&rates, 10.0, &mut rng).unwrap();
    let mut slots = vec![Node::EMPTY; 300];
    let mut tree = Tree::new(&mut slots);
    Rrt::default().solve(
        &problem,
        &mut tree,
        &mut EuclideanScan::default(),
        &mut rng,
        &mut IterationLimit(299),
    );
    let nodes = tree.len();
    assert!(nodes > 100);
    let path = temp("online.csv");
    let _ = std::fs::remove_file(&path);
    let pairs = TreePairs { ancestors: 0 };
    let n1 = append_tree(&path, problem.system(), &tree, pairs).unwrap();
    assert_eq!(n1, nodes - 1, "one pair per non-root node");
    let n2 = append_tree(&path, problem.system(), &tree, TreePairs { ancestors: 2 }).unwrap();
    assert!(n2 > n1 && n2 <= 3 * n1);
    let t = load(&path).unwrap();
    assert!(t.is_for::<DubinsCar>());
    assert_eq!(t.rows(), n1 + n2);
    // Root pairs start at the root; tree labels are never below the optimum.
    for i in 0..n1 {
        let r = t.row(i);
        assert_eq!(&r[..3], problem.start().as_slice());
        let (car, a, b) = DubinsCar::from_row(&r[..7]).unwrap();
        assert!(r[7] + 1e-3 >= dubins_cost(car.params(), &a, &b).unwrap());
    }
    // A file of another system is not appended to.
    let other = temp("other.csv");
    std::fs::write(&other, "p,q,cost\n1,2,3\n").unwrap();
    let e = append_tree(&other, problem.system(), &tree, pairs).unwrap_err();
    assert!(e.to_string().contains("does not match"), "{e}");
}

#[test]
fn planner_labels_are_upper_bounds_and_deterministic() {
    let rates = dataset::default_turn_rates();
    let opts = PlannerLabelOptions {
        starts: 6,
        iterations: 200,
        capacity: 201,
        seed: 2,
        pairs: TreePairs { ancestors: 1 },
    };
    let rrt = Rrt::new(RrtParams {
        goal_bias: 0.0,
        control_samples: 4,
    });
    let run = |threads| {
        in_pool(threads, || {
            planner_labels(
                &opts,
                |_, rng| dubins_label_problem(&rates, 10.0, rng),
                &rrt,
                &EuclideanScan::default(),
                &indicatif::ProgressBar::hidden(),
            )
            .unwrap()
        })
    };
    let a = run(1);
    assert_eq!(a, run(2));
    assert!(a.rows() > 6 * 150);
    let q = dubins_label_quality(&a).unwrap();
    assert!(q.min >= 0.999, "{q:?}");
    assert!(
        q.mean_ratio > 1.0 && q.p50 <= q.p90 && q.p90 <= q.p99,
        "{q:?}"
    );
}

/// The pendulum's state-to-state lower bound never exceeds a label: the
/// lattice-search labels (`--labels planner`, over several torque bounds)
/// and the tree labels (`--labels tree`) are durations of real motions.
#[test]
fn pendulum_bound_never_exceeds_a_planner_label() {
    use l4kde_core::system::pendulum::DoublePendulum;
    use l4kde_core::system::System;
    let check = |table: &Table, what: &str| {
        let w = DoublePendulum::columns().len();
        let mut tightest = f32::INFINITY;
        for i in 0..table.rows() {
            let r = table.row(i);
            let (sys, a, b) = DoublePendulum::from_row(&r[..w]).unwrap();
            let lb = sys.time_lower_bound(&a, &b);
            assert!(
                lb <= r[w] * (1.0 + 1e-5),
                "{what} row {i}: bound {lb} > label {}: {a:?} → {b:?}",
                r[w]
            );
            if lb > 0.0 {
                tightest = tightest.min(r[w] / lb);
            }
        }
        eprintln!(
            "{what}: {} rows, tightest label / bound {tightest}",
            table.rows()
        );
        assert!(table.rows() >= 400 && tightest < 1.5, "{what}: {tightest}");
    };
    let sopts = planner_labels::SearchLabelOptions {
        roots: 2,
        per_root: 250,
        max_cost: 0.8,
        ..Default::default()
    };
    let search = planner_labels::search_labels(
        &sopts,
        |_, rng| planner_labels::pendulum_search_problem(&[4.0, 10.0], &[2.0, 5.0], rng),
        &indicatif::ProgressBar::hidden(),
    )
    .unwrap();
    check(&search, "search labels");
    let out = temp("pendulum_tree.csv");
    let opts = DatasetOptions {
        system: "double-pendulum".into(),
        samples: 3000,
        out: out.clone(),
        labels: Some(dataset::LabelSource::Tree),
        ..DatasetOptions::default()
    };
    dataset::generate(&opts, false).unwrap();
    check(&load(&out).unwrap(), "tree labels");
}

/// `--torques1` / `--torques2` reach the pendulum's labelling runs: every
/// row carries one of the listed bounds, each listed bound occurs, and
/// lists that are empty or not positive are refused with the option named.
#[test]
fn pendulum_torque_lists_reach_the_labels() {
    use l4kde_core::system::pendulum::DoublePendulum;
    let torques_of = |table: &Table| {
        let w = DoublePendulum::columns().len();
        let mut seen: Vec<(f32, f32)> = (0..table.rows())
            .map(|i| {
                let (sys, _, _) = DoublePendulum::from_row(&table.row(i)[..w]).unwrap();
                (sys.params().torque1_max, sys.params().torque2_max)
            })
            .collect();
        seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
        seen.dedup();
        seen
    };
    let out = temp("pendulum_torques.csv");
    let opts = DatasetOptions {
        system: "double-pendulum".into(),
        samples: 6000,
        out: out.clone(),
        labels: Some(dataset::LabelSource::Tree),
        torque1_limits: vec![6.0, 12.0],
        torque2_limits: vec![3.0],
        ..DatasetOptions::default()
    };
    dataset::generate(&opts, false).unwrap();
    assert_eq!(
        torques_of(&load(&out).unwrap()),
        vec![(6.0, 3.0), (12.0, 3.0)]
    );
    // The default is the scene's pair only.
    let opts = DatasetOptions {
        samples: 1000,
        torque1_limits: DatasetOptions::default().torque1_limits,
        torque2_limits: DatasetOptions::default().torque2_limits,
        ..opts
    };
    dataset::generate(&opts, false).unwrap();
    assert_eq!(torques_of(&load(&out).unwrap()), vec![(10.0, 5.0)]);
    for (t1, t2, name) in [
        (vec![], vec![5.0], "--torques1"),
        (vec![10.0], vec![-1.0], "--torques2"),
        (vec![f32::NAN], vec![5.0], "--torques1"),
    ] {
        let bad = DatasetOptions {
            torque1_limits: t1,
            torque2_limits: t2,
            ..opts.clone()
        };
        let e = dataset::generate(&bad, false).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

/// Pose labels (`--labels pose`) on the trailer, pair by pair against
/// the state labels of the same searches (the same draws): the same
/// start, a target in the same tractor pose cell (hitch angles free), and
/// a label no dearer, cheaper for some pairs; the pendulum, which has no
/// pose, is refused.
#[test]
fn trailer_pose_labels_are_cheapest_arrivals_at_the_tractor_pose() {
    use l4kde_core::system::trailer::Trailer;
    let make = |_: usize, rng: &mut l4kde_core::rng::Rng| {
        planner_labels::trailer_search_problem(&[1.0], 10.0, rng)
    };
    let sopts = dataset::SearchLabelOptions {
        roots: 2,
        per_root: 400,
        max_cost: 3.0,
        seed: 5,
        ..Default::default()
    };
    let pb = indicatif::ProgressBar::hidden();
    let state = planner_labels::search_labels(&sopts, make, &pb).unwrap();
    let pose_opts = dataset::SearchLabelOptions {
        pose: true,
        ..sopts
    };
    let pose = planner_labels::search_labels(&pose_opts, make, &pb).unwrap();
    assert_eq!(
        pose.data,
        planner_labels::search_labels(&pose_opts, make, &pb)
            .unwrap()
            .data
    );
    assert_eq!(pose.rows(), state.rows());
    assert!(pose.rows() > 700, "{}", pose.rows());
    let w = Trailer::columns().len();
    let (mut cheaper, mut moved) = (0, 0);
    for i in 0..pose.rows() {
        let (p, s) = (pose.row(i), state.row(i));
        let (_, pa, pb) = Trailer::from_row(&p[..w]).unwrap();
        let (_, sa, sb) = Trailer::from_row(&s[..w]).unwrap();
        assert_eq!(pa, sa, "row {i}: another start");
        // The coarsest scale's pose cell: 0.2 m and 0.15 rad.
        assert!(
            (pb[0] - sb[0]).abs() < 0.2 && (pb[1] - sb[1]).abs() < 0.2,
            "row {i}"
        );
        assert!(
            l4kde_core::math::angle_diff(pb[2], sb[2]).abs() < 0.15,
            "row {i}"
        );
        assert!(
            p[w] >= 0.0 && p[w] <= s[w],
            "row {i}: pose {} > state {}",
            p[w],
            s[w]
        );
        cheaper += usize::from(p[w] < s[w]);
        moved += usize::from(pb[3] != sb[3]);
    }
    assert!(
        cheaper > 10 && moved > 10,
        "{cheaper} cheaper, {moved} other hitch angles"
    );
    let bad = DatasetOptions {
        system: "double-pendulum".into(),
        samples: 10,
        out: temp("pendulum_pose.csv"),
        labels: Some(dataset::LabelSource::Pose),
        ..DatasetOptions::default()
    };
    let e = dataset::generate(&bad, false).unwrap_err().to_string();
    assert!(e.contains("pose"), "{e}");
}
