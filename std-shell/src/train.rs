//! Training the transition-cost network, as a [linfa] algorithm.
//!
//! # The model
//!
//! The paper's network: the input features ([`FeatureKind`], computed by
//! core's [`Featurize::features`](l4kde_core::nn::features::Featurize::features), the same function the planner calls), a
//! per-feature standard scaler (linfa-preprocessing's
//! [`LinearScaler::standard`], stored as `FloatMlp.input_offset/input_scale`
//! with `z = (x − offset)·scale`), `depth` fully connected hidden layers of
//! width `hidden` with ReLU (the paper: 5), one output and a sigmoid.
//! Targets are mapped linearly from `[0, c_max]` (the largest training cost)
//! onto `[0.02, 0.98]`, inside the sigmoid's range where its gradient is
//! not vanishing; the inverse map is `FloatMlp.cost_offset/cost_scale`.
//!
//! # The algorithm
//!
//! [`MlpParams`] is the unchecked parameter set (builder methods); linfa's
//! [`ParamGuard`] checks it into [`MlpValidParams`], which implements
//! linfa's [`Fit`] for a `Dataset<f32, f32, Ix1>`:
//!
//! 1. shuffle the dataset with linfa's [`DatasetBase::shuffle`] (seeded) and
//!    split it with `split_with_ratio` into training and validation sets;
//! 2. fit the standard scaler on the training records;
//! 3. He-initialise the net (seeded) and run minibatch Adam on the MSE loss
//!    in sigmoid units, reshuffling every epoch; halve the learning rate
//!    after `plateau` epochs without improvement; stop after `patience`
//!    epochs without a better validation loss (or after `epochs`, or the
//!    optional wall-time budget) and keep the best weights;
//! 4. report validation MAE and R² in cost units with linfa's
//!    [`SingleTargetRegression`] metrics, plus Spearman's rank correlation.
//!
//! The fitted [`MlpRegressor`] implements linfa's `PredictInplace` (hence
//! `Predict`) and converts to the exchange type [`FloatMlp`]. Everything is
//! deterministic for a seed (and independent of the thread count) unless a
//! wall-time budget cuts training short.
//!
//! # Quantisation-aware training
//!
//! With [`MlpParams::qat_epochs`] `n > 0` the last `n` epochs (or `n` more
//! after early stopping ends the float phase) train the network as the
//! int8 kernel will run it: the inputs are scaled min–max onto `[−1, 1]`
//! instead of standardised (the int8 input has one scale for all features,
//! which then resolves each of them equally), and every forward pass
//! fake-quantises the normalised input, the weights (per output channel,
//! symmetric) and each hidden layer's output (affine, ranges from the float
//! net's activations over [`QAT_CALIBRATION`] training rows, recomputed
//! every [`QAT_RANGE_EVERY`] minibatches), exactly as [`crate::quantise`]
//! will ([`net`], *Quantisation-aware training*). Gradients are
//! straight-through. The step size is multiplied by [`QAT_LR_FACTOR`] when
//! the phase begins, validation uses the fake-quantised net, and the best
//! quantisation-aware epoch is kept. With `n = 0` (the default) training
//! is float only and reproduces the earlier networks bit for bit.
//!
//! # Speed
//!
//! The forward and backward passes ([`net`]) are ndarray matrix products
//! into preallocated buffers; each minibatch is split into two shards whose
//! gradients are computed on both cores and summed in a fixed order.

pub mod net;

use crate::dataset::{self, Labeled, Table};
use crate::mlp::{DenseLayer, FloatMlp};
use crate::quantise::{agreement, feature_vec, quantise, Agreement, MIN_CALIBRATION};
use indicatif::{ProgressBar, ProgressStyle};
use l4kde_core::nn::features::FeatureKind;
use l4kde_core::nn::{FeatureVec, Mlp};
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::pendulum::DoublePendulum;
use l4kde_core::system::trailer::Trailer;
use linfa::dataset::{AsSingleTargets, DatasetBase, Records};
use linfa::prelude::SingleTargetRegression;
use linfa::traits::{Fit, PredictInplace, Transformer};
use linfa::{Dataset, ParamGuard};
use linfa_preprocessing::linear_scaling::LinearScaler;
use ndarray::{s, Array1, Array2, ArrayBase, ArrayView2, Axis, Data, Ix1, Ix2};
use net::{sigmoid, Adam, FakeQuant, Net, Stepper, Workspace};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Fewest samples [`Fit`] accepts.
pub const MIN_SAMPLES: usize = 100;

/// Gradient shards per minibatch (computed in parallel, summed in order).
pub const SHARDS: usize = 2;

/// The checked hyper-parameters (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct MlpValidParams {
    hidden: usize,
    depth: usize,
    learning_rate: f32,
    batch_size: usize,
    epochs: usize,
    patience: usize,
    plateau: usize,
    validation_fraction: f32,
    target_range: (f32, f32),
    seed: u64,
    max_seconds: Option<f64>,
    progress: bool,
    qat_epochs: usize,
}

impl MlpValidParams {
    /// Hidden width.
    pub fn hidden(&self) -> usize {
        self.hidden
    }
    /// Number of hidden layers.
    pub fn depth(&self) -> usize {
        self.depth
    }
    /// Adam's initial step size.
    pub fn learning_rate(&self) -> f32 {
        self.learning_rate
    }
    /// Minibatch size.
    pub fn batch_size(&self) -> usize {
        self.batch_size
    }
    /// Most epochs.
    pub fn epochs(&self) -> usize {
        self.epochs
    }
    /// Epochs without validation improvement before stopping.
    pub fn patience(&self) -> usize {
        self.patience
    }
    /// Epochs without improvement before halving the step size (0: never).
    pub fn plateau(&self) -> usize {
        self.plateau
    }
    /// Share of the data held out for validation.
    pub fn validation_fraction(&self) -> f32 {
        self.validation_fraction
    }
    /// The sigmoid interval the cost range `[0, c_max]` is mapped onto.
    pub fn target_range(&self) -> (f32, f32) {
        self.target_range
    }
    /// Seed of shuffling, splitting and initialisation.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Quantisation-aware epochs at the end of training (0: none).
    pub fn qat_epochs(&self) -> usize {
        self.qat_epochs
    }
}

/// The unchecked hyper-parameters; [`ParamGuard::check`] validates them.
///
/// ```
/// use l4kde::train::MlpParams;
/// use linfa::ParamGuard;
/// assert!(MlpParams::new().hidden(32).check_ref().is_ok());
/// assert!(MlpParams::new().learning_rate(-1.0).check_ref().is_err());
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct MlpParams(MlpValidParams);

impl Default for MlpParams {
    fn default() -> Self {
        MlpParams(MlpValidParams {
            hidden: 32,
            depth: 5,
            learning_rate: 3e-3,
            batch_size: 256,
            epochs: 200,
            patience: 8,
            plateau: 3,
            validation_fraction: 0.1,
            target_range: (0.02, 0.98),
            seed: 1,
            max_seconds: None,
            progress: false,
            qat_epochs: 0,
        })
    }
}

impl MlpParams {
    /// The defaults: width 32, depth 5, lr 3e-3, batch 256, ≤ 200 epochs,
    /// patience 8, plateau 3, 10 % validation, targets in [0.02, 0.98], seed 1.
    pub fn new() -> Self {
        Self::default()
    }
    /// Hidden width.
    pub fn hidden(mut self, v: usize) -> Self {
        self.0.hidden = v;
        self
    }
    /// Number of hidden layers.
    pub fn depth(mut self, v: usize) -> Self {
        self.0.depth = v;
        self
    }
    /// Adam's initial step size.
    pub fn learning_rate(mut self, v: f32) -> Self {
        self.0.learning_rate = v;
        self
    }
    /// Minibatch size.
    pub fn batch_size(mut self, v: usize) -> Self {
        self.0.batch_size = v;
        self
    }
    /// Most epochs.
    pub fn epochs(mut self, v: usize) -> Self {
        self.0.epochs = v;
        self
    }
    /// Early-stopping patience in epochs.
    pub fn patience(mut self, v: usize) -> Self {
        self.0.patience = v;
        self
    }
    /// Epochs without improvement before the step size is halved (0: never).
    pub fn plateau(mut self, v: usize) -> Self {
        self.0.plateau = v;
        self
    }
    /// Share of the data held out for validation, in `(0, 0.5]`.
    pub fn validation_fraction(mut self, v: f32) -> Self {
        self.0.validation_fraction = v;
        self
    }
    /// Sigmoid interval for the targets, `0 < lo < hi < 1`.
    pub fn target_range(mut self, lo: f32, hi: f32) -> Self {
        self.0.target_range = (lo, hi);
        self
    }
    /// Seed.
    pub fn seed(mut self, v: u64) -> Self {
        self.0.seed = v;
        self
    }
    /// Stop after this much wall time (breaks determinism when it triggers).
    pub fn max_seconds(mut self, v: Option<f64>) -> Self {
        self.0.max_seconds = v;
        self
    }
    /// Show a progress bar on stderr.
    pub fn progress(mut self, v: bool) -> Self {
        self.0.progress = v;
        self
    }
    /// Quantisation-aware epochs (module docs, *Quantisation-aware
    /// training*): the last `v` of `epochs`, or `v` more after early
    /// stopping would have ended the float phase. 0 (the default) trains
    /// in float only.
    pub fn qat_epochs(mut self, v: usize) -> Self {
        self.0.qat_epochs = v;
        self
    }
}

/// A hyper-parameter out of its domain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MlpParamError(pub String);

impl std::fmt::Display for MlpParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid training parameter: {}", self.0)
    }
}

impl std::error::Error for MlpParamError {}

impl ParamGuard for MlpParams {
    type Checked = MlpValidParams;
    type Error = MlpParamError;

    fn check_ref(&self) -> Result<&MlpValidParams, MlpParamError> {
        let p = &self.0;
        let err = |m: String| Err(MlpParamError(m));
        // The int8 format's limits, checked before training rather than
        // after it, at quantisation.
        let max_width = l4kde_core::nn::format::MAX_WIDTH;
        let max_depth = l4kde_core::nn::format::MAX_LAYERS - 1;
        if !(1..=max_width).contains(&p.hidden) {
            return err(format!(
                "hidden width must be in 1..={max_width} (the int8 weights format's widest layer), got {}",
                p.hidden
            ));
        }
        if !(1..=max_depth).contains(&p.depth) {
            return err(format!(
                "depth must be in 1..={max_depth} hidden layers (the int8 weights format holds {} layers with the output), got {}",
                l4kde_core::nn::format::MAX_LAYERS,
                p.depth
            ));
        }
        if !(p.learning_rate.is_finite() && p.learning_rate > 0.0 && p.learning_rate < 1.0) {
            return err(format!(
                "learning rate must be in (0, 1), got {}",
                p.learning_rate
            ));
        }
        if p.batch_size == 0 {
            return err("batch size must be at least 1".into());
        }
        if p.epochs == 0 {
            return err("epochs must be at least 1".into());
        }
        if p.qat_epochs > p.epochs {
            return err(format!(
                "quantisation-aware epochs ({}) cannot exceed the epochs ({})",
                p.qat_epochs, p.epochs
            ));
        }
        if p.patience == 0 {
            return err("patience must be at least 1".into());
        }
        if !(p.validation_fraction > 0.0 && p.validation_fraction <= 0.5) {
            return err(format!(
                "validation fraction must be in (0, 0.5], got {}",
                p.validation_fraction
            ));
        }
        let (lo, hi) = p.target_range;
        if !(lo > 0.0 && lo < hi && hi < 1.0) {
            return err(format!(
                "target range needs 0 < lo < hi < 1, got ({lo}, {hi})"
            ));
        }
        if let Some(t) = p.max_seconds {
            if !(t.is_finite() && t > 0.0) {
                return err(format!("time budget must be positive, got {t}"));
            }
        }
        Ok(p)
    }

    fn check(self) -> Result<MlpValidParams, MlpParamError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

/// Why training failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum TrainError {
    /// A hyper-parameter is out of its domain.
    Params(MlpParamError),
    /// Not enough samples to train and validate.
    TooFewSamples {
        /// Samples given.
        have: usize,
        /// Samples needed.
        need: usize,
    },
    /// A target is negative or not finite.
    BadTarget(usize, f32),
    /// The loss became NaN (try a smaller learning rate).
    Diverged(usize),
    /// An error from linfa.
    Linfa(linfa::Error),
    /// An error from the scaler.
    Preprocessing(String),
}

impl std::fmt::Display for TrainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrainError::Params(e) => e.fmt(f),
            TrainError::TooFewSamples { have, need } => write!(
                f,
                "too few samples to train: {have} given, at least {need} needed"
            ),
            TrainError::BadTarget(i, v) => {
                write!(
                    f,
                    "sample {i}: cost {v} is not a non-negative finite number"
                )
            }
            TrainError::Diverged(e) => write!(
                f,
                "the loss became NaN in epoch {e}; try a smaller learning rate"
            ),
            TrainError::Linfa(e) => e.fmt(f),
            TrainError::Preprocessing(e) => write!(f, "scaler: {e}"),
        }
    }
}

impl std::error::Error for TrainError {}

impl From<MlpParamError> for TrainError {
    fn from(e: MlpParamError) -> Self {
        TrainError::Params(e)
    }
}

impl From<linfa::Error> for TrainError {
    fn from(e: linfa::Error) -> Self {
        TrainError::Linfa(e)
    }
}

/// One point of the loss curve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EpochRecord {
    /// Epoch (0: before training).
    pub epoch: usize,
    /// Wall time since training started, in s.
    pub wall_s: f64,
    /// Mean training MSE of the epoch (sigmoid units).
    pub train_loss: f64,
    /// Validation MSE after the epoch (sigmoid units).
    pub val_loss: f64,
}

/// Prediction quality on held-out pairs, in cost units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Quality {
    /// Pairs evaluated.
    pub samples: usize,
    /// Mean absolute error (s).
    pub mae: f32,
    /// Coefficient of determination.
    pub r2: f32,
    /// Spearman's rank correlation of predicted and true cost.
    pub spearman: f64,
}

/// A fitted network with its scaling, training history and validation quality.
#[derive(Clone, Debug)]
pub struct MlpRegressor {
    /// Scaler offsets (feature means).
    pub input_offset: Array1<f32>,
    /// Scaler scales (1 / standard deviation).
    pub input_scale: Array1<f32>,
    /// The best network found.
    pub net: Net,
    /// Cost at sigmoid output 0.
    pub cost_offset: f32,
    /// Cost per unit of sigmoid output.
    pub cost_scale: f32,
    /// The loss curve.
    pub history: Vec<EpochRecord>,
    /// The epoch whose weights were kept.
    pub best_epoch: usize,
    /// Quality on the validation split.
    pub validation: Quality,
    /// Training / validation sample counts.
    pub split: (usize, usize),
    /// The dataset rows of the validation split (the rest trained).
    pub validation_rows: Vec<usize>,
    /// The first quantisation-aware epoch, if any.
    pub qat_from: Option<usize>,
}

impl MlpRegressor {
    /// Predicted costs of raw (unscaled) feature rows.
    pub fn predict_costs(&self, x: ArrayView2<'_, f32>) -> Array1<f32> {
        let z = (&x - &self.input_offset.view().insert_axis(Axis(0)))
            * self.input_scale.view().insert_axis(Axis(0));
        let s = predict_sigmoid(&self.net, z.view());
        s.mapv(|v| self.cost_offset + self.cost_scale * v)
    }

    /// The exchange type for quantisation (`system`, feature kind name).
    pub fn to_float_mlp(&self, system: &str, features: FeatureKind) -> FloatMlp {
        let last = self.net.layers.len().saturating_sub(1);
        FloatMlp {
            system: system.to_string(),
            features: features.name().to_string(),
            input_offset: self.input_offset.to_vec(),
            input_scale: self.input_scale.to_vec(),
            layers: self
                .net
                .layers
                .iter()
                .enumerate()
                .map(|(i, l)| DenseLayer {
                    inputs: l.w.nrows(),
                    outputs: l.w.ncols(),
                    // FloatMlp is row-major [outputs][inputs]: the transpose.
                    weights: l.w.t().iter().copied().collect(),
                    bias: l.b.to_vec(),
                    relu: i != last,
                })
                .collect(),
            cost_offset: self.cost_offset,
            cost_scale: self.cost_scale,
        }
    }
}

impl<D: Data<Elem = f32>> PredictInplace<ArrayBase<D, Ix2>, Array1<f32>> for MlpRegressor {
    fn predict_inplace(&self, x: &ArrayBase<D, Ix2>, y: &mut Array1<f32>) {
        y.assign(&self.predict_costs(x.view()));
    }

    fn default_target(&self, x: &ArrayBase<D, Ix2>) -> Array1<f32> {
        Array1::zeros(x.nrows())
    }
}

/// Training rows the quantisation-aware epochs calibrate activation ranges
/// on (the first ones of the shuffled training split; the quantiser draws
/// [`CALIBRATION_SAMPLES`] of its own).
pub const QAT_CALIBRATION: usize = 1000;

/// Factor on the step size when the quantisation-aware epochs begin.
pub const QAT_LR_FACTOR: f32 = 0.5;

/// Minibatches between two re-calibrations of the activation ranges in the
/// quantisation-aware epochs.
pub const QAT_RANGE_EVERY: usize = 64;

/// Per-feature `(offset, scale)` mapping the records' range onto
/// `[−1, 1]` (`z = (x − offset)·scale`); a constant feature maps to 0.
fn min_max_scaling(x: ArrayView2<'_, f32>) -> (Array1<f32>, Array1<f32>) {
    let d = x.ncols();
    let (mut o, mut sc) = (Array1::zeros(d), Array1::ones(d));
    for (j, col) in x.columns().into_iter().enumerate() {
        let (lo, hi) = col
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        if lo.is_finite() && hi.is_finite() {
            o[j] = 0.5 * (lo + hi);
            if hi > lo {
                sc[j] = 2.0 / (hi - lo);
            }
        }
    }
    (o, sc)
}

/// The fake quantisation of each hidden layer's output, from the float
/// net's activation ranges over `calib`, as the quantiser chooses them.
fn qat_ranges(net: &Net, calib: ArrayView2<'_, f32>, ws: &mut Workspace) -> Vec<FakeQuant> {
    net.activation_ranges(calib, ws)
        .into_iter()
        .map(|(lo, hi)| FakeQuant::covering(lo, hi))
        .collect()
}

/// Rows evaluated per parallel work item in prediction.
const EVAL_CHUNK: usize = 8192;

/// Sigmoid outputs of scaled rows, in parallel chunks.
fn predict_sigmoid(net: &Net, z: ArrayView2<'_, f32>) -> Array1<f32> {
    let chunks: Vec<ArrayView2<'_, f32>> = z.axis_chunks_iter(Axis(0), EVAL_CHUNK).collect();
    let parts: Vec<Array1<f32>> = chunks
        .par_iter()
        .map(|c| {
            let mut ws = Workspace::default();
            net.logits(c.view(), &mut ws).mapv(sigmoid)
        })
        .collect();
    let mut out = Vec::with_capacity(z.nrows());
    for p in parts {
        out.extend(p.iter().copied());
    }
    Array1::from(out)
}

/// Mean squared error in sigmoid units.
fn mse(net: &Net, z: ArrayView2<'_, f32>, t: &Array1<f32>) -> f64 {
    let s = predict_sigmoid(net, z);
    let n = t.len().max(1) as f64;
    s.iter()
        .zip(t)
        .map(|(&a, &b)| f64::from(a - b).powi(2))
        .sum::<f64>()
        / n
}

/// Spearman's rank correlation of two `f32` series (tie-averaged ranks,
/// [`crate::quantise::spearman`]); 0 for fewer than two pairs.
pub fn spearman(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().min(b.len());
    let wide = |v: &[f32]| v[..n].iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    crate::quantise::spearman(&wide(a), &wide(b))
}

/// Quality of predictions against truth, with linfa's regression metrics.
pub fn quality(pred: &Array1<f32>, truth: &Array1<f32>) -> Result<Quality, TrainError> {
    Ok(Quality {
        samples: truth.len(),
        mae: pred.mean_absolute_error(truth)?,
        r2: pred.r2(truth)?,
        spearman: spearman(
            pred.as_slice().unwrap_or(&pred.to_vec()),
            truth.as_slice().unwrap_or(&truth.to_vec()),
        ),
    })
}

fn bar(p: &MlpValidParams) -> ProgressBar {
    if !p.progress {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(p.epochs as u64);
    if let Ok(style) =
        ProgressStyle::with_template("epoch {pos}/{len} [{elapsed_precise}] {wide_bar} {msg}")
    {
        pb.set_style(style);
    }
    pb
}

impl Fit<Array2<f32>, Array1<f32>, TrainError> for MlpValidParams {
    type Object = MlpRegressor;

    fn fit(&self, dataset: &Dataset<f32, f32, Ix1>) -> Result<MlpRegressor, TrainError> {
        let t0 = Instant::now();
        let p = self;
        let n = dataset.nsamples();
        let need = MIN_SAMPLES.max((20.0 / p.validation_fraction).ceil() as usize);
        if n < need {
            return Err(TrainError::TooFewSamples { have: n, need });
        }
        for (i, &c) in dataset.as_single_targets().iter().enumerate() {
            if !(c.is_finite() && c >= 0.0) {
                return Err(TrainError::BadTarget(i, c));
            }
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(p.seed);
        // linfa's shuffle and split.
        // The same permutation linfa's shuffle draws, to name the rows of each split.
        let mut order_probe: Vec<usize> = (0..n).collect();
        order_probe.shuffle(&mut rng.clone());
        let shuffled = dataset.shuffle(&mut rng);
        let (train, valid) = shuffled.split_with_ratio(1.0 - p.validation_fraction);
        let validation_rows = order_probe.split_off(train.nsamples());
        // linfa-preprocessing's standard scaler, fitted on the training split.
        let scaler = LinearScaler::standard()
            .fit(&train)
            .map_err(|e| TrainError::Preprocessing(e.to_string()))?;
        let (input_offset, input_scale, train, valid) = if p.qat_epochs > 0 {
            // Min–max to [−1, 1]: the int8 input has one scale for all
            // features, which then resolves each of them equally.
            let (o, sc) = min_max_scaling(train.records().view());
            let apply = |d: &Dataset<f32, f32, Ix1>| {
                let x =
                    (d.records() - &o.view().insert_axis(Axis(0))) * sc.view().insert_axis(Axis(0));
                Dataset::new(x, d.targets().to_owned())
            };
            let (t, v) = (apply(&train), apply(&valid));
            (o, sc, t, v)
        } else {
            let o = scaler.offsets().clone();
            let sc = scaler.scales().clone();
            let t: Dataset<f32, f32, Ix1> = scaler.transform(train);
            let v: Dataset<f32, f32, Ix1> = scaler.transform(valid);
            (o, sc, t, v)
        };
        let c_max = train
            .targets()
            .iter()
            .copied()
            .fold(0.0f32, f32::max)
            .max(1e-6);
        let (lo, hi) = p.target_range;
        let cost_scale = c_max / (hi - lo);
        let cost_offset = -lo * cost_scale;
        let to_unit = |c: f32| lo + (hi - lo) * c / c_max;
        let t_train = train.targets().mapv(to_unit);
        let t_valid = valid.targets().mapv(to_unit);
        let x_train = train.records();
        let x_valid = valid.records();
        let (n_train, dim) = x_train.dim();

        let mut net = Net::he(dim, p.hidden, p.depth, &mut rng);
        let mut adam = Adam::new(&net);
        let mut stepper = Stepper::new(&net, SHARDS);
        let batch = p.batch_size.min(n_train);
        let mut xb = Array2::<f32>::zeros((batch, dim));
        let mut tb = Array1::<f32>::zeros(batch);
        let mut order: Vec<usize> = (0..n_train).collect();

        let pb = bar(p);
        let first_val = mse(&net, x_valid.view(), &t_valid);
        let first_train = mse(&net, x_train.view(), &t_train);
        let mut history = vec![EpochRecord {
            epoch: 0,
            wall_s: t0.elapsed().as_secs_f64(),
            train_loss: first_train,
            val_loss: first_val,
        }];
        let mut best = (first_val, 0usize, net.clone());
        let mut lr = p.learning_rate;
        let mut since_best = 0usize;
        // Quantisation-aware training: the calibration rows, the input's
        // fake quantisation (the scaler is fixed, so it is too), the
        // fake-quantised net and validation records, and the epoch it began.
        let calib = x_train.slice(s![..n_train.min(QAT_CALIBRATION), ..]);
        let input_quant = {
            let (lo, hi) = calib
                .iter()
                .fold((0.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            FakeQuant::covering(lo, hi)
        };
        let mut qws = Workspace::default();
        let mut qnet = net.clone();
        let mut x_valid_q = Array2::<f32>::zeros((0, dim));
        let mut qat_from: Option<usize> = None;
        let mut float_stopped = false;
        let mut last_epoch = p.epochs;
        let mut epoch = 0usize;
        while epoch < last_epoch {
            epoch += 1;
            if p.qat_epochs > 0
                && qat_from.is_none()
                && (float_stopped || epoch + p.qat_epochs > p.epochs)
            {
                qat_from = Some(epoch);
                last_epoch = epoch + p.qat_epochs - 1;
                x_valid_q = x_valid.mapv(|v| input_quant.apply(v, false));
                // Keep the best quantisation-aware net, not a float one.
                best.0 = f64::INFINITY;
                since_best = 0;
                lr *= QAT_LR_FACTOR;
            }
            let qat = qat_from.is_some();
            order.shuffle(&mut rng);
            let mut sse = 0.0f64;
            for (step, idx) in order.chunks(batch).enumerate() {
                let m = idx.len();
                for (r, &i) in idx.iter().enumerate() {
                    xb.row_mut(r).assign(&x_train.row(i));
                    tb[r] = t_train[i];
                }
                if qat {
                    if step % QAT_RANGE_EVERY == 0 {
                        let ranges = qat_ranges(&net, calib, &mut qws);
                        qnet.act_quant = ranges;
                    }
                    let aq = std::mem::take(&mut qnet.act_quant);
                    net.fake_quantise_into(&mut qnet, &aq);
                    xb.slice_mut(s![..m, ..])
                        .mapv_inplace(|v| input_quant.apply(v, false));
                    // Straight-through: the rounded net's gradient updates
                    // the float weights.
                    sse += stepper.gradient(&qnet, xb.slice(s![..m, ..]), tb.slice(s![..m]));
                } else {
                    sse += stepper.gradient(&net, xb.slice(s![..m, ..]), tb.slice(s![..m]));
                }
                adam.step(&mut net, stepper.grads(), lr);
            }
            let train_loss = sse / n_train as f64;
            let val_loss = if qat {
                let ranges = qat_ranges(&net, calib, &mut qws);
                net.fake_quantise_into(&mut qnet, &ranges);
                mse(&qnet, x_valid_q.view(), &t_valid)
            } else {
                mse(&net, x_valid.view(), &t_valid)
            };
            if !(train_loss.is_finite() && val_loss.is_finite()) {
                pb.abandon();
                return Err(TrainError::Diverged(epoch));
            }
            history.push(EpochRecord {
                epoch,
                wall_s: t0.elapsed().as_secs_f64(),
                train_loss,
                val_loss,
            });
            if val_loss < best.0 {
                best = (val_loss, epoch, net.clone());
                since_best = 0;
            } else {
                since_best += 1;
                if p.plateau > 0 && since_best.is_multiple_of(p.plateau) {
                    lr *= 0.5;
                }
            }
            pb.set_position(epoch as u64);
            pb.set_message(format!(
                "{}train {train_loss:.3e} val {val_loss:.3e} best {:.3e} @{} lr {lr:.1e}",
                if qat { "qat " } else { "" },
                best.0,
                best.1
            ));
            if since_best >= p.patience {
                if p.qat_epochs > 0 && !qat {
                    // Early stopping ends the float phase, not training.
                    float_stopped = true;
                    best.0 = f64::INFINITY;
                    continue;
                }
                break;
            }
            if p.max_seconds
                .is_some_and(|m| t0.elapsed().as_secs_f64() >= m)
            {
                break;
            }
        }
        pb.finish_and_clear();
        let (_, best_epoch, net) = best;
        let mut model = MlpRegressor {
            input_offset,
            input_scale,
            net,
            cost_offset,
            cost_scale,
            history,
            best_epoch,
            validation: Quality {
                samples: 0,
                mae: 0.0,
                r2: 0.0,
                spearman: 0.0,
            },
            split: (n_train, x_valid.nrows()),
            validation_rows,
            qat_from,
        };
        // Validation quality in cost units, on the scaled records.
        let s_valid = predict_sigmoid(&model.net, x_valid.view());
        let pred = s_valid.mapv(|v| cost_offset + cost_scale * v);
        model.validation = quality(&pred, valid.targets())?;
        Ok(model)
    }
}

/// The network inputs and targets of a dataset table, for system `S`,
/// computed with core's [`Featurize::features`](l4kde_core::nn::features::Featurize::features).
pub fn featurize<S: Labeled>(
    table: &Table,
    kind: FeatureKind,
) -> anyhow::Result<Dataset<f32, f32, Ix1>> {
    if !table.is_for::<S>() {
        anyhow::bail!(
            "the dataset's header `{}` is not the {} header `{}`",
            table.header(),
            S::NAME,
            Table::for_system::<S>().header()
        );
    }
    let d = S::feature_dim(kind);
    let w = S::columns().len();
    let rows = table.rows();
    let mut x = vec![0.0f32; rows * d];
    let mut y = Vec::with_capacity(rows);
    for (i, out) in x.chunks_exact_mut(d).enumerate() {
        let r = table.row(i);
        let (sys, a, b) =
            S::from_row(&r[..w]).map_err(|e| anyhow::anyhow!("row {}: {e}", i + 1))?;
        sys.features(kind, &a, &b, out);
        y.push(r[w]);
    }
    let x = Array2::from_shape_vec((rows, d), x)?;
    let names: Vec<String> = S::feature_names(kind)
        .iter()
        .map(|s| s.to_string())
        .collect();
    Ok(DatasetBase::new(x, Array1::from(y)).with_feature_names(names))
}

/// Options of `l4kde train`.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainOptions {
    /// Dataset files (same header), concatenated.
    pub data: Vec<PathBuf>,
    /// Output int8 weights file (`.l4w`); the float network, the golden
    /// vectors and the loss curve go next to it ([`TrainOptions::artefacts`]).
    pub out: PathBuf,
    /// Hidden width.
    pub hidden: usize,
    /// Hidden layers.
    pub depth: usize,
    /// Most epochs.
    pub epochs: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Adam's initial step size.
    pub lr: f32,
    /// Early-stopping patience (epochs).
    pub patience: usize,
    /// Input features.
    pub features: FeatureKind,
    /// Seed.
    pub seed: u64,
    /// Validation share.
    pub validation_fraction: f32,
    /// Optional wall-time budget in s.
    pub max_seconds: Option<f64>,
    /// Where the loss curve goes: `<curve>.csv` and `<curve>.png`; `None`
    /// puts it next to `out` as `<out stem>.loss.csv/.png`.
    pub curve: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
    /// Quantisation-aware epochs at the end (0: none; see [`MlpParams::qat_epochs`]).
    pub qat_epochs: usize,
    /// Exponent of the activation range equalisation applied before
    /// quantisation ([`crate::equalise`]; 0: none).
    pub equalise: f32,
}

impl Default for TrainOptions {
    fn default() -> Self {
        let p = MlpParams::default().0;
        TrainOptions {
            data: Vec::new(),
            out: PathBuf::from("weights/dubins.l4w"),
            hidden: p.hidden,
            depth: p.depth,
            epochs: p.epochs,
            batch: p.batch_size,
            lr: p.learning_rate,
            patience: p.patience,
            features: FeatureKind::Canonical,
            seed: p.seed,
            validation_fraction: p.validation_fraction,
            max_seconds: None,
            curve: None,
            progress: true,
            qat_epochs: p.qat_epochs,
            equalise: 0.0,
        }
    }
}

impl TrainOptions {
    /// The linfa parameter set these options describe.
    pub fn params(&self) -> MlpParams {
        MlpParams::new()
            .hidden(self.hidden)
            .depth(self.depth)
            .epochs(self.epochs)
            .batch_size(self.batch)
            .learning_rate(self.lr)
            .patience(self.patience)
            .seed(self.seed)
            .validation_fraction(self.validation_fraction)
            .max_seconds(self.max_seconds)
            .progress(self.progress)
            .qat_epochs(self.qat_epochs)
    }

    /// The file name of `out` without its extension (`dubins` for `dubins.l4w`).
    fn stem(&self) -> String {
        self.out
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "model".into())
    }

    /// The files written besides `out`: the float network
    /// (`<stem>.float.json`) and the golden vectors (`<stem>.golden`).
    pub fn artefacts(&self) -> (PathBuf, PathBuf) {
        let stem = self.stem();
        (
            self.out.with_file_name(format!("{stem}.float.json")),
            self.out.with_file_name(format!("{stem}.golden")),
        )
    }

    /// `(csv, png)` paths of the loss curve.
    pub fn curve_paths(&self) -> (PathBuf, PathBuf) {
        let base = self
            .curve
            .clone()
            .unwrap_or_else(|| self.out.with_file_name(format!("{}.loss", self.stem())));
        let with = |ext: &str| {
            let mut s = base.clone().into_os_string();
            s.push(ext);
            PathBuf::from(s)
        };
        (with(".csv"), with(".png"))
    }
}

/// What [`train_file`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrainSummary {
    /// System trained for.
    pub system: String,
    /// Feature kind.
    pub features: String,
    /// Samples loaded.
    pub samples: usize,
    /// Training / validation split.
    pub split: (usize, usize),
    /// Hidden width and depth.
    pub hidden: usize,
    /// Hidden layers.
    pub depth: usize,
    /// Trainable parameters.
    pub parameters: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Epoch of the kept weights.
    pub best_epoch: usize,
    /// The first quantisation-aware epoch (`None`: float training only).
    pub qat_from_epoch: Option<usize>,
    /// Best validation MSE (sigmoid units).
    pub best_val_loss: f64,
    /// Wall time from the start of fitting to the best epoch, in s.
    pub seconds_to_best: f64,
    /// Wall time of the whole fit, in s.
    pub seconds_total: f64,
    /// Wall time of loading and featurising the data, in s.
    pub seconds_loading: f64,
    /// Validation quality in cost units.
    pub validation: Quality,
    /// The int8 weights file written.
    pub out: PathBuf,
    /// Its checksum (FNV-1a 64, as core reports it).
    pub checksum: u64,
    /// The float network (`FloatMlp` JSON) written.
    pub float_json: PathBuf,
    /// The golden vectors written.
    pub golden: PathBuf,
    /// Seed of the calibration sample (recorded in the weights file).
    pub calibration_seed: u64,
    /// Size of the calibration sample.
    pub calibration_samples: usize,
    /// The int8 network against the float one on [`AGREEMENT_SAMPLES`]
    /// validation rows.
    pub int8_vs_float: Agreement,
    /// The int8 network's quality on the same validation rows.
    pub int8_validation: Quality,
    /// The loss-curve CSV written.
    pub curve_csv: PathBuf,
    /// The loss-curve PNG written.
    pub curve_png: PathBuf,
}

/// Writes the loss curve as CSV: `epoch,wall_s,train_loss,val_loss`
/// (whole or not at all).
pub fn write_curve_csv(path: &Path, history: &[EpochRecord]) -> anyhow::Result<()> {
    use anyhow::Context;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = crate::atomic::AtomicFile::create(path)
        .with_context(|| format!("creating {}", path.display()))?;
    writeln!(f, "epoch,wall_s,train_loss,val_loss")?;
    for r in history {
        writeln!(
            f,
            "{},{:.3},{:e},{:e}",
            r.epoch, r.wall_s, r.train_loss, r.val_loss
        )?;
    }
    f.commit()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Seed of the calibration sample drawn from the training split.
pub const CALIBRATION_SEED: u64 = 0x4341_4c49; // "CALI"

/// Calibration samples (at least [`MIN_CALIBRATION`]).
pub const CALIBRATION_SAMPLES: usize = 1000;

/// Seed of the golden inputs drawn from the validation split.
pub const GOLDEN_SEED: u64 = 0x474f_4c44; // "GOLD"

/// Validation rows the int8 network is compared on.
pub const AGREEMENT_SAMPLES: usize = 20_000;

/// `count` distinct row indices out of `rows`, drawn with `seed`, in drawing order.
fn pick_rows(rows: &[usize], count: usize, seed: u64) -> Vec<usize> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut v = rows.to_vec();
    let (picked, _) = v.partial_shuffle(&mut rng, count.min(rows.len()));
    picked.to_vec()
}

/// Feature rows of `data` at `idx`.
fn feature_rows(data: &Dataset<f32, f32, Ix1>, idx: &[usize]) -> Vec<Vec<f32>> {
    idx.iter()
        .map(|&i| data.records().row(i).to_vec())
        .collect()
}

/// Trains on a featurised dataset, quantises the result and writes the int8
/// weights, the float network, the golden vectors and the loss curve.
///
/// Calibration uses [`CALIBRATION_SAMPLES`] training rows drawn with
/// [`CALIBRATION_SEED`]; the golden file holds [`crate::golden::CASES`]` − 4`
/// validation rows drawn with [`GOLDEN_SEED`] and the four
/// [`crate::golden::edge_inputs`].
pub fn train_dataset<S: Labeled>(
    opts: &TrainOptions,
    data: &Dataset<f32, f32, Ix1>,
    seconds_loading: f64,
) -> anyhow::Result<TrainSummary> {
    use anyhow::Context;
    let params = opts.params().check()?;
    let n = data.nsamples();
    let need = MIN_CALIBRATION.max(MIN_SAMPLES);
    if n < need {
        anyhow::bail!(
            "too few samples to train: {n} given, at least {need} needed (quantisation calibrates on {MIN_CALIBRATION} of them)"
        );
    }
    let model = params.fit(data)?;
    let float = model.to_float_mlp(S::NAME, opts.features);
    let valid_rows = model.validation_rows.clone();
    let mut is_valid = vec![false; n];
    for &i in &valid_rows {
        is_valid[i] = true;
    }
    let train_rows: Vec<usize> = (0..n).filter(|&i| !is_valid[i]).collect();
    let calibration = feature_rows(
        data,
        &pick_rows(
            if train_rows.len() >= MIN_CALIBRATION {
                &train_rows
            } else {
                &valid_rows
            },
            CALIBRATION_SAMPLES,
            CALIBRATION_SEED,
        ),
    );
    // Equalising keeps the float function, so the float JSON written below
    // is the equalised network (the one the int8 file quantises).
    let float = crate::equalise::equalise(&float, &calibration, opts.equalise);
    let bytes = quantise(&float, &calibration, CALIBRATION_SEED)?;
    let mlp = Mlp::parse(&bytes, S::NAME).map_err(|e| anyhow::anyhow!("{e}"))?;
    let check_idx = pick_rows(&valid_rows, AGREEMENT_SAMPLES, GOLDEN_SEED ^ 1);
    let check = feature_rows(data, &check_idx);
    let int8_vs_float = agreement(&float, &mlp, &check);
    let pred: Array1<f32> = check.iter().map(|x| mlp.predict(&feature_vec(x))).collect();
    let truth: Array1<f32> = check_idx.iter().map(|&i| data.targets()[i]).collect();
    let int8_validation = quality(&pred, &truth)?;
    let golden_idx = pick_rows(&valid_rows, crate::golden::CASES - 4, GOLDEN_SEED);
    let mut golden: Vec<FeatureVec> = feature_rows(data, &golden_idx)
        .iter()
        .map(|x| feature_vec(x))
        .collect();
    golden.extend(crate::golden::edge_inputs(mlp.input_dim()));

    let (float_json, golden_path) = opts.artefacts();
    if let Some(dir) = opts.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    // Each file is replaced whole (`crate::atomic`): a run killed here
    // leaves every previous file intact or already replaced, never half.
    crate::atomic::write(&opts.out, &bytes)
        .with_context(|| format!("writing {}", opts.out.display()))?;
    crate::atomic::write(&float_json, serde_json::to_string(&float)? + "\n")
        .with_context(|| format!("writing {}", float_json.display()))?;
    crate::golden::write(&golden_path, &mlp, &golden)
        .with_context(|| format!("writing {}", golden_path.display()))?;
    let (csv, png) = opts.curve_paths();
    write_curve_csv(&csv, &model.history)?;
    crate::plot::loss_curve_png(
        &png,
        &model.history,
        &format!("{} · {}", S::NAME, opts.features.name()),
    )?;
    let best = model
        .history
        .iter()
        .find(|r| r.epoch == model.best_epoch)
        .copied()
        .unwrap_or(model.history[0]);
    Ok(TrainSummary {
        system: S::NAME.to_string(),
        features: opts.features.name().to_string(),
        samples: data.nsamples(),
        split: model.split,
        hidden: opts.hidden,
        depth: opts.depth,
        parameters: model.net.parameters(),
        epochs: model.history.len() - 1,
        best_epoch: model.best_epoch,
        qat_from_epoch: model.qat_from,
        best_val_loss: best.val_loss,
        seconds_to_best: best.wall_s,
        seconds_total: model.history.last().map_or(0.0, |r| r.wall_s),
        seconds_loading,
        validation: model.validation,
        out: opts.out.clone(),
        checksum: mlp.checksum(),
        float_json,
        golden: golden_path,
        calibration_seed: CALIBRATION_SEED,
        calibration_samples: calibration.len(),
        int8_vs_float,
        int8_validation,
        curve_csv: csv,
        curve_png: png,
    })
}

/// `l4kde train`: loads the files, computes the features, trains,
/// quantises, and writes the weights file, the `FloatMlp` JSON, the golden
/// vectors and the loss curve (CSV and PNG).
pub fn train_file(opts: &TrainOptions) -> anyhow::Result<TrainSummary> {
    let t0 = Instant::now();
    // Refuse bad hyper-parameters before reading a possibly large dataset.
    opts.params().check()?;
    let table = dataset::load_many(&opts.data)?;
    if table.is_for::<DubinsCar>() {
        let data = featurize::<DubinsCar>(&table, opts.features)?;
        return train_dataset::<DubinsCar>(opts, &data, t0.elapsed().as_secs_f64());
    }
    if table.is_for::<Trailer>() {
        let data = featurize::<Trailer>(&table, opts.features)?;
        return train_dataset::<Trailer>(opts, &data, t0.elapsed().as_secs_f64());
    }
    if table.is_for::<DoublePendulum>() {
        let data = featurize::<DoublePendulum>(&table, opts.features)?;
        return train_dataset::<DoublePendulum>(opts, &data, t0.elapsed().as_secs_f64());
    }
    anyhow::bail!(
        "no known system has the dataset header `{}` (dubins: `{}`; trailer: `{}`; pendulum: `{}`)",
        table.header(),
        Table::for_system::<DubinsCar>().header(),
        Table::for_system::<Trailer>().header(),
        Table::for_system::<DoublePendulum>().header()
    )
}
