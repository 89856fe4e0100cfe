//! Training end to end: a tiny dataset is trained for a few epochs,
//! quantised and written with its golden vectors, which core then replays
//! bit for bit; the evaluation runs on the result; the CLI refuses bad
//! datasets with their line numbers.

use l4kde::dataset::{generate_dubins, DatasetOptions, Table};
use l4kde::evaluate::{evaluate, scatter_png, EvaluateOptions};
use l4kde::mlp::FloatMlp;
use l4kde::train::{train_file, TrainOptions, CALIBRATION_SEED};
use l4kde_core::nn::features::FeatureKind;
use l4kde_core::nn::golden::verify;
use l4kde_core::nn::Mlp;
use std::path::PathBuf;
use std::process::Command;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("l4kde-train-quantise-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn table(samples: usize, seed: u64) -> Table {
    let opts = DatasetOptions {
        samples,
        seed,
        ..DatasetOptions::default()
    };
    generate_dubins(&opts, &indicatif::ProgressBar::hidden())
        .unwrap()
        .0
}

/// Trains a tiny network into `dir()/<name>.l4w` and returns the options used.
fn tiny(name: &str, kind: FeatureKind) -> (TrainOptions, l4kde::train::TrainSummary) {
    let data = dir().join(format!("{name}.csv"));
    table(2000, 4).save(&data).unwrap();
    let opts = TrainOptions {
        data: vec![data],
        out: dir().join(format!("{name}.l4w")),
        hidden: 8,
        epochs: 3,
        features: kind,
        progress: false,
        ..TrainOptions::default()
    };
    let s = train_file(&opts).unwrap();
    (opts, s)
}

#[test]
fn equalised_training_writes_the_same_function_with_valid_golden_vectors() {
    let data = dir().join("eq.csv");
    table(2000, 4).save(&data).unwrap();
    let run = |alpha: f32, name: &str| {
        let opts = TrainOptions {
            data: vec![data.clone()],
            out: dir().join(format!("{name}.l4w")),
            hidden: 8,
            epochs: 2,
            equalise: alpha,
            progress: false,
            ..TrainOptions::default()
        };
        (train_file(&opts).unwrap(), opts)
    };
    let (plain, _) = run(0.0, "eq0");
    let (eq, opts) = run(0.5, "eq5");
    // Training is deterministic and equalising changes only the scales, so
    // the two float networks compute the same costs.
    let load = |p: &std::path::Path| -> FloatMlp {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (f0, f5) = (load(&plain.float_json), load(&eq.float_json));
    assert_ne!(f0, f5, "the equalised network has other weights");
    for x in table(50, 9).data.chunks(8) {
        let mut v = vec![0.0; f0.input_dim()];
        use l4kde::dataset::Labeled;
        use l4kde_core::nn::features::Featurize;
        let (car, a, b) = l4kde_core::system::dubins::DubinsCar::from_row(&x[..7]).unwrap();
        car.features(FeatureKind::Canonical, &a, &b, &mut v);
        let (p0, p5) = (f0.predict(&v), f5.predict(&v));
        assert!((p0 - p5).abs() <= 1e-3 * (1.0 + p0.abs()), "{p0} vs {p5}");
    }
    let bytes = std::fs::read(&opts.out).unwrap();
    let mlp = Mlp::parse(&bytes, "dubins").unwrap();
    assert_eq!(verify(&mlp, &std::fs::read(&eq.golden).unwrap()), Ok(64));
}

#[test]
fn quantisation_aware_epochs_run_last_and_keep_a_valid_network() {
    let data = dir().join("qat.csv");
    table(2000, 4).save(&data).unwrap();
    let opts = TrainOptions {
        data: vec![data],
        out: dir().join("qat.l4w"),
        hidden: 8,
        epochs: 4,
        qat_epochs: 2,
        progress: false,
        ..TrainOptions::default()
    };
    let s = train_file(&opts).unwrap();
    assert_eq!(s.qat_from_epoch, Some(3));
    assert!(
        s.best_epoch >= 3,
        "the kept net is a quantisation-aware one"
    );
    let bytes = std::fs::read(&opts.out).unwrap();
    let mlp = Mlp::parse(&bytes, "dubins").unwrap();
    assert_eq!(verify(&mlp, &std::fs::read(&s.golden).unwrap()), Ok(64));
    let float = TrainOptions {
        qat_epochs: 0,
        out: dir().join("qat_off.l4w"),
        ..opts.clone()
    };
    assert_eq!(train_file(&float).unwrap().qat_from_epoch, None);
    let too_many = TrainOptions {
        qat_epochs: 5,
        ..opts
    };
    let e = train_file(&too_many).unwrap_err().to_string();
    assert!(e.contains("quantisation-aware epochs"), "{e}");
}

#[test]
fn training_writes_weights_whose_golden_vectors_core_reproduces() {
    for kind in [FeatureKind::Raw, FeatureKind::Canonical] {
        let name = format!("tiny_{}", kind.name());
        let (opts, s) = tiny(&name, kind);
        let bytes = std::fs::read(&opts.out).unwrap();
        let mlp = Mlp::parse(&bytes, "dubins").unwrap();
        assert_eq!(mlp.features(), kind);
        assert_eq!(mlp.checksum(), s.checksum);
        assert_eq!(mlp.layers().len(), 6, "5 hidden layers and the output");
        assert_eq!(mlp.weights().record().calibration.seed, CALIBRATION_SEED);
        assert!(mlp.weights().record().calibration.samples >= 500);
        let golden = std::fs::read(&s.golden).unwrap();
        assert_eq!(verify(&mlp, &golden), Ok(64));
        let float: FloatMlp =
            serde_json::from_str(&std::fs::read_to_string(&s.float_json).unwrap()).unwrap();
        assert_eq!(float.features, kind.name());
        // Even a barely trained net ranks like its float original.
        assert!(s.int8_vs_float.spearman > 0.9, "{:?}", s.int8_vs_float);
        assert!(s.int8_vs_float.samples > 0 && s.int8_validation.samples > 0);
        assert_eq!(std::fs::read(&s.curve_png).unwrap()[1..4], *b"PNG");
        // Same data, same seed: the same bytes.
        let again = train_file(&opts).unwrap();
        assert_eq!(again.checksum, s.checksum);
        assert_eq!(std::fs::read(&opts.out).unwrap(), bytes);
    }
}

#[test]
fn training_on_too_few_samples_for_calibration_says_so() {
    let data = dir().join("few.csv");
    table(300, 2).save(&data).unwrap();
    let opts = TrainOptions {
        data: vec![data],
        out: dir().join("few.l4w"),
        hidden: 4,
        epochs: 1,
        progress: false,
        ..TrainOptions::default()
    };
    let e = train_file(&opts).unwrap_err().to_string();
    assert!(e.contains("too few samples") && e.contains("300"), "{e}");
    assert!(!opts.out.exists(), "nothing is written");
}

#[test]
fn evaluation_reports_fractions_and_draws_the_scatter() {
    let (opts, _) = tiny("eval", FeatureKind::Canonical);
    let eopts = EvaluateOptions {
        weights: Some(opts.out.clone()),
        pairs: 300,
        scene: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/dubins_forest.toml"),
        trees: 2,
        checkpoints: vec![40, 80],
        queries: 5,
        ..EvaluateOptions::default()
    };
    let r = evaluate(&eopts).unwrap();
    let p = &r.planner;
    assert_eq!(p.queries, 2 * 2 * 5);
    for f in [
        p.selection_agreement.euclidean,
        p.selection_agreement.learned,
    ] {
        assert!((0.0..=1.0).contains(&f), "{p:?}");
    }
    assert!(p.selection_regret.euclidean >= 1.0 && p.selection_regret.learned >= 1.0);
    assert!(
        p.selection_agreement.learned_f32.is_some(),
        "the float net is found beside the weights"
    );
    assert!(r.held_out.int8_vs_float.is_some());
    assert_eq!(r.held_out.int8.samples, 300);
    // Deterministic.
    assert_eq!(evaluate(&eopts).unwrap(), r);
    let png = dir().join("eval.png");
    scatter_png(&png, &r).unwrap();
    assert_eq!(std::fs::read(&png).unwrap()[1..4], *b"PNG");
    // Another system has no exact cost.
    let e = evaluate(&EvaluateOptions {
        system: "pendulum".into(),
        ..eopts
    })
    .unwrap_err();
    assert!(e.to_string().contains("dubins"), "{e}");
}

fn l4kde(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_l4kde"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_cli_refuses_bad_datasets_with_their_line_numbers() {
    let h = "x0,y0,theta0,x1,y1,theta1,turn_rate,cost\n";
    let good = "1,2,0.5,3,4,-0.5,1.2,3.3\n";
    let cases = [
        (
            "nan",
            format!("{h}{good}1,2,NaN,3,4,-0.5,1.2,3.3\n"),
            ":3:",
            "finite",
        ),
        (
            "short",
            format!("{h}{good}{good}1,2,3\n"),
            ":4:",
            "expected 8 columns, found 3",
        ),
        (
            "word",
            format!("{h}1,2,0.5,3,x,-0.5,1.2,3.3\n"),
            ":2:",
            "not a number",
        ),
    ];
    for (name, text, line, what) in &cases {
        let path = dir().join(format!("bad_{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let out = dir().join(format!("bad_{name}.l4w"));
        let (ok, _, err) = l4kde(&[
            "train",
            "--data",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok, "{name}: accepted");
        assert!(
            err.contains(&format!("bad_{name}.csv{line}")),
            "{name}: {err}"
        );
        assert!(err.contains(what), "{name}: {err}");
        assert!(!out.exists());
    }
    let (ok, _, err) = l4kde(&[
        "dataset",
        "--system",
        "rocket",
        "--samples",
        "10",
        "--out",
        "x.csv",
    ]);
    assert!(!ok && err.contains("only `dubins`"), "{err}");
}

#[test]
fn the_cli_generates_trains_and_evaluates() {
    let csv = dir().join("cli.csv");
    let (ok, out, err) = l4kde(&[
        "dataset",
        "--samples",
        "1500",
        "--seed",
        "3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("wrote 1500 pairs"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("x0,y0,theta0,x1,y1,theta1,turn_rate,cost\n"));
    let w = dir().join("cli.l4w");
    let (ok, out, err) = l4kde(&[
        "train",
        "--data",
        csv.to_str().unwrap(),
        "--out",
        w.to_str().unwrap(),
        "--hidden",
        "8",
        "--epochs",
        "2",
    ]);
    assert!(ok, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(summary["samples"], 1500);
    assert!(dir().join("cli.golden").exists() && dir().join("cli.float.json").exists());
    let json = dir().join("cli_eval.json");
    let png = dir().join("cli_eval.png");
    let scene = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/dubins_forest.toml");
    let (ok, _, err) = l4kde(&[
        "evaluate",
        "--weights",
        w.to_str().unwrap(),
        "--pairs",
        "200",
        "--trees",
        "1",
        "--scene",
        scene.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let a = &report["planner"]["selection_agreement"];
    assert!(a["euclidean"].as_f64().unwrap() <= 1.0 && a["learned"].as_f64().unwrap() >= 0.0);
    assert_eq!(std::fs::read(&png).unwrap()[1..4], *b"PNG");
    // The same network on the labelled file itself: exact labels never lie
    // below the lower bound, so every ratio to it is at least 1.
    let fit = dir().join("cli_fit.json");
    let (ok, _, err) = l4kde(&[
        "evaluate",
        "--weights",
        w.to_str().unwrap(),
        "--data",
        csv.to_str().unwrap(),
        "--json",
        fit.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    assert_eq!(fit["rows"], 1500);
    assert_eq!(fit["labels_below_bound"], 0);
    assert!(
        fit["label_over_bound"]["p50"].as_f64().unwrap() >= 1.0,
        "{fit}"
    );
    assert!(
        fit["prediction_over_bound"]["p50"].as_f64().unwrap() >= 1.0,
        "{fit}"
    );
    assert!(fit["float"]["spearman"].as_f64().is_some(), "{fit}");
    // A Dubins file is refused for the trailer, naming the header.
    let (ok, _, err) = l4kde(&[
        "evaluate",
        "--system",
        "trailer",
        "--data",
        csv.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("header"), "{err}");
}

#[test]
fn trailer_tree_labels_go_through_the_same_pipeline() {
    let csv = dir().join("trailer.csv");
    let opts = DatasetOptions {
        system: "trailer".into(),
        samples: 700,
        out: csv.clone(),
        seed: 2,
        ..DatasetOptions::default()
    };
    let s = l4kde::dataset::generate(&opts, false).unwrap();
    assert_eq!(s.samples, 700);
    let t = l4kde::dataset::load(&csv).unwrap();
    assert!(t.is_for::<l4kde_core::system::trailer::Trailer>());
    assert!(t.costs().iter().all(|c| c.is_finite() && *c > 0.0));
    let again = dir().join("trailer_again.csv");
    l4kde::dataset::generate(
        &DatasetOptions {
            out: again.clone(),
            ..opts
        },
        false,
    )
    .unwrap();
    assert_eq!(std::fs::read(&csv).unwrap(), std::fs::read(&again).unwrap());
    let train = TrainOptions {
        data: vec![csv],
        out: dir().join("trailer.l4w"),
        hidden: 4,
        epochs: 1,
        progress: false,
        ..TrainOptions::default()
    };
    let s = train_file(&train).unwrap();
    assert_eq!(s.system, "trailer");
    let bytes = std::fs::read(&train.out).unwrap();
    let mlp = Mlp::parse(&bytes, "trailer").unwrap();
    assert_eq!(verify(&mlp, &std::fs::read(&s.golden).unwrap()), Ok(64));
    // Tree labels are costs of feasible paths: never below the trailer's
    // provable bound.
    let fit = l4kde::label_fit::label_fit::<l4kde_core::system::trailer::Trailer>(&mlp, None, &t)
        .unwrap();
    assert_eq!(fit.rows, 700);
    assert_eq!(fit.labels_below_bound, 0);
    assert!(fit.label_over_bound.unwrap().p50 >= 1.0);
}
