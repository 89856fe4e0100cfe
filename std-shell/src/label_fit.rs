//! `l4kde evaluate --data FILE`: how a network fits a labelled dataset of
//! any system, and how tight the system's provable lower bound is.
//!
//! The car has exact costs, so `l4kde evaluate` without `--data` measures
//! its network against them ([`crate::evaluate`]). The trailer and the
//! pendulum have none: what can be measured is the fit to labels the
//! network did not train on (a dataset drawn under another seed, or at
//! parameters outside the training set, such as a held-out turn rate), and
//! the two ratios that decide how much the bounded search prunes:
//!
//! * **label / bound**: how far the best known cost of a pair (its label,
//!   an upper bound on the optimum for planner labels) lies above
//!   [`System::time_lower_bound`]. Near 1, the bound is nearly as good as
//!   the cost and prunes almost every node that cannot win.
//! * **prediction / bound**: the same for the int8 network's prediction,
//!   clamped to the bound as [`LearnedScorer`](l4kde_core::select::learned::LearnedScorer)
//!   clamps it. The search scores every node whose bound lies below the
//!   best prediction, so predictions far above the bounds score many nodes.
//! * **the excess weights that fit best**: the `w ≥ 0` for which
//!   `bound + w·max(prediction − bound, 0)` fits the labels best in
//!   squared and in absolute error (the scorer's excess weight,
//!   [`LearnedScorer::set_excess_weight`](l4kde_core::select::learned::LearnedScorer::set_excess_weight)),
//!   with the mean absolute errors there, at 0 and at 1. They describe
//!   the labels, not the planners, which choose the weight a network is
//!   shipped with (`weights/README.md`).
//!
//! Every figure is over all rows of the file, in file order, so the report
//! is deterministic.

use crate::dataset::{Labeled, Table};
use crate::evaluate::{float_path_for, load_float};
use crate::mlp::FloatMlp;
use crate::quantise::{feature_vec, Agreement};
use crate::run::ShellSystem;
use crate::train::{featurize, quality, Quality};
use anyhow::{bail, Context};
use l4kde_core::nn::Mlp;
use l4kde_core::system::{dubins::DubinsCar, pendulum::DoublePendulum, trailer::Trailer, System};
use ndarray::Array1;
use std::path::Path;

/// Mean, median and 90th percentile of a ratio.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RatioStats {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
}

impl RatioStats {
    /// The statistics of `values` (finite ones only); `None` if none is.
    pub fn of(values: &[f64]) -> Option<RatioStats> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Some(RatioStats {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            p50: at(0.5),
            p90: at(0.9),
        })
    }
}

/// What [`label_fit`] measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LabelFit {
    /// The system.
    pub system: String,
    /// Rows evaluated.
    pub rows: usize,
    /// Mean label, s.
    pub mean_label: f32,
    /// The int8 network, clamped to the lower bound, against the labels.
    pub int8: Quality,
    /// The float network (unclamped) against the labels, when given.
    pub float: Option<Quality>,
    /// The int8 network against the float one, when given.
    pub int8_vs_float: Option<Agreement>,
    /// Label over lower bound, over the rows whose bound is positive.
    pub label_over_bound: Option<RatioStats>,
    /// Clamped int8 prediction over lower bound, same rows.
    pub prediction_over_bound: Option<RatioStats>,
    /// Rows whose label lies below the lower bound by more than 0.1 %
    /// (0 for correct labels and a correct bound).
    pub labels_below_bound: usize,
    /// The excess weights that fit the labels best, `None` if the network
    /// never predicts above the bound.
    pub excess_weight_fit: Option<ExcessWeightFit>,
}

/// The excess weights that fit the labels best (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ExcessWeightFit {
    /// `w = Σ e·(label − bound) / Σ e²` over the rows, `e` the int8
    /// prediction's excess over the bound, raised to 0 if negative: the
    /// least squared error of `bound + w·e` against the labels.
    pub least_squares: f64,
    /// The `w ≥ 0` of the least mean absolute error (the median of
    /// `(label − bound) / e` weighted by `e`, over the rows with `e > 0`).
    pub least_absolute: f64,
    /// Mean absolute error of `bound + w·e` at `least_absolute`, s.
    pub mae: f64,
    /// The same with `w = 1` (the clamp), s.
    pub mae_at_1: f64,
    /// The same with `w = 0` (the bound alone), s.
    pub mae_at_0: f64,
}

impl ExcessWeightFit {
    /// The fit over rows of `(excess, label − bound)`; `None` if every
    /// excess is 0 (or none is finite).
    pub fn of(rows: &[(f64, f64)]) -> Option<ExcessWeightFit> {
        let rows: Vec<(f64, f64)> = rows
            .iter()
            .copied()
            .filter(|(e, y)| e.is_finite() && y.is_finite())
            .collect();
        let ee: f64 = rows.iter().map(|(e, _)| e * e).sum();
        if rows.is_empty() || ee <= 0.0 {
            return None;
        }
        let ey: f64 = rows.iter().map(|(e, y)| e * y).sum();
        // Σ |w·e − y| is piecewise linear in w with slope Σ e·sign(w − y/e)
        // (rows with e = 0 do not depend on w): least where the e-weighted
        // share of ratios below w reaches one half.
        let mut ratios: Vec<(f64, f64)> = rows
            .iter()
            .filter(|(e, _)| *e > 0.0)
            .map(|(e, y)| (y / e, *e))
            .collect();
        ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = ratios.iter().map(|r| r.1).sum();
        let mut seen = 0.0;
        let mut least_absolute = 0.0;
        for (ratio, e) in &ratios {
            seen += e;
            if seen >= total / 2.0 {
                least_absolute = ratio.max(0.0);
                break;
            }
        }
        let mae =
            |w: f64| rows.iter().map(|(e, y)| (w * e - y).abs()).sum::<f64>() / rows.len() as f64;
        Some(ExcessWeightFit {
            least_squares: (ey / ee).max(0.0),
            least_absolute,
            mae: mae(least_absolute),
            mae_at_1: mae(1.0),
            mae_at_0: mae(0.0),
        })
    }
}

/// `l4kde evaluate --system SYSTEM --data DATA`: loads the network
/// (`weights`, or the one compiled in for the system), its float version
/// (`float`, or the file beside the weights, see
/// [`crate::evaluate`]'s rule) and the labelled file, and measures them
/// with [`label_fit`].
pub fn label_fit_files(
    system: &str,
    weights: Option<&Path>,
    float: Option<&Path>,
    data: &Path,
) -> anyhow::Result<LabelFit> {
    fn fit<S: ShellSystem + Labeled + System>(
        weights: Option<&Path>,
        float: Option<&Path>,
        table: &Table,
    ) -> anyhow::Result<LabelFit> {
        let owned;
        let mlp = match weights {
            Some(p) => {
                owned = std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?;
                Mlp::parse(&owned, S::NAME).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
            }
            None => match S::embedded_network() {
                Some(Ok(m)) => m,
                Some(Err(e)) => bail!("the embedded {} network: {e}", S::NAME),
                None => bail!("this build has no embedded network: pass --weights FILE"),
            },
        };
        let float = float_path_for(float, weights, S::NAME)
            .map(|p| load_float(&p, &mlp))
            .transpose()?;
        label_fit::<S>(&mlp, float.as_ref(), table)
    }
    let table = crate::dataset::load(data)?;
    match system {
        "dubins" => fit::<DubinsCar>(weights, float, &table),
        "trailer" => fit::<Trailer>(weights, float, &table),
        "double-pendulum" | "pendulum" => fit::<DoublePendulum>(weights, float, &table),
        other => bail!("unknown system `{other}`: expected dubins, trailer or double-pendulum"),
    }
}

/// Measures `mlp` (and `float`, if given) on the labelled rows of `table`
/// for system `S` (see the module docs).
pub fn label_fit<S: Labeled + System>(
    mlp: &Mlp<'_>,
    float: Option<&FloatMlp>,
    table: &Table,
) -> anyhow::Result<LabelFit> {
    if table.rows() < 2 {
        bail!(
            "the dataset has {} rows: at least 2 are needed",
            table.rows()
        );
    }
    if mlp.input_dim() != S::feature_dim(mlp.features()) {
        bail!(
            "the network takes {} inputs, the {} features {}",
            mlp.input_dim(),
            S::NAME,
            S::feature_dim(mlp.features())
        );
    }
    if let Some(f) = float {
        if f.features != mlp.features().name() || f.input_dim() != mlp.input_dim() {
            bail!(
                "the float network's features ({}, {} inputs) are not the int8 network's ({}, {})",
                f.features,
                f.input_dim(),
                mlp.features().name(),
                mlp.input_dim()
            );
        }
    }
    let data = featurize::<S>(table, mlp.features())?;
    let truth: Array1<f32> = data.targets().clone();
    let rows: Vec<Vec<f32>> = data.records().outer_iter().map(|r| r.to_vec()).collect();
    let w = S::columns().len();
    let mut int8 = Vec::with_capacity(rows.len());
    let (mut over_label, mut over_pred) = (Vec::new(), Vec::new());
    let mut excess = Vec::with_capacity(rows.len());
    let mut below = 0;
    for (i, x) in rows.iter().enumerate() {
        let (sys, a, b) = S::from_row(&table.row(i)[..w])?;
        let bound = sys.time_lower_bound(&a, &b);
        let p = mlp.predict(&feature_vec(x)).max(bound);
        int8.push(p);
        let label = truth[i];
        excess.push((f64::from(p - bound), f64::from(label - bound)));
        if label < bound * 0.999 {
            below += 1;
        }
        if bound > 0.0 {
            over_label.push(f64::from(label / bound));
            over_pred.push(f64::from(p / bound));
        }
    }
    let int8 = Array1::from(int8);
    let (q_float, agree) = crate::evaluate::float_quality(float, mlp, &rows, &truth)?;
    Ok(LabelFit {
        system: S::NAME.to_string(),
        rows: rows.len(),
        mean_label: truth.mean().unwrap_or(0.0),
        int8: quality(&int8, &truth)?,
        float: q_float,
        int8_vs_float: agree,
        label_over_bound: RatioStats::of(&over_label),
        prediction_over_bound: RatioStats::of(&over_pred),
        labels_below_bound: below,
        excess_weight_fit: ExcessWeightFit::of(&excess),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excess_weight_fits_recover_a_proportional_excess_and_ignore_zero_excesses() {
        // Labels a fifth of the way from the bound to the prediction.
        let rows: Vec<(f64, f64)> = [0.5, 1.0, 2.0, 4.0].iter().map(|&e| (e, 0.2 * e)).collect();
        let f = ExcessWeightFit::of(&rows).unwrap();
        assert!((f.least_squares - 0.2).abs() < 1e-12, "{f:?}");
        assert!((f.least_absolute - 0.2).abs() < 1e-12, "{f:?}");
        assert!(f.mae < 1e-12 && f.mae_at_0 > f.mae && f.mae_at_1 > f.mae);
        // One outlier moves the squared fit, not the absolute one.
        let mut outlier = rows.clone();
        outlier.push((1.0, 50.0));
        let g = ExcessWeightFit::of(&outlier).unwrap();
        assert!(g.least_squares > 1.0, "{g:?}");
        assert!((g.least_absolute - 0.2).abs() < 1e-12, "{g:?}");
        // Rows the network never predicts above the bound cannot fit a weight.
        assert_eq!(ExcessWeightFit::of(&[(0.0, 1.0), (0.0, 0.0)]), None);
        assert_eq!(ExcessWeightFit::of(&[(f64::NAN, 1.0)]), None);
        // Labels below the bound give no negative weight.
        let below = ExcessWeightFit::of(&[(1.0, -1.0), (2.0, -0.5)]).unwrap();
        assert_eq!((below.least_squares, below.least_absolute), (0.0, 0.0));
    }

    #[test]
    fn ratio_stats_are_the_mean_median_and_p90_of_the_finite_values() {
        let v: Vec<f64> = (1..=11)
            .map(f64::from)
            .chain([f64::NAN, f64::INFINITY])
            .collect();
        let s = RatioStats::of(&v).unwrap();
        assert_eq!(s.mean, 6.0);
        assert_eq!(s.p50, 6.0);
        assert_eq!(s.p90, 10.0);
        assert!(RatioStats::of(&[f64::NAN]).is_none());
    }
}
