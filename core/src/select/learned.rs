//! L4KDE's scorer: the network's predicted obstacle-free transition cost.
//!
//! [`LearnedScorer`] turns a batch of candidate states into feature vectors
//! toward the target ([`Featurize::features`]), evaluates the int8 network on
//! them together ([`Mlp::predict_batch`]) and returns the predicted costs.
//!
//! Each prediction is **clamped from below by
//! [`System::time_lower_bound`](crate::system::System::time_lower_bound)**, the cost no motion can beat (for the car,
//! the straight-line distance raised by the cost of the turns at either
//! end, over top speed), raised by
//! [`System::refine_time_lower_bounds`](crate::system::System::refine_time_lower_bounds)
//! where the system has a tighter one (the car's six-word Dubins bound,
//! within a relative 10⁻⁵ of the Dubins time). The clamp can only move a prediction
//! toward the truth, and it makes [`TransitionScorer::lower_bound`] a true
//! lower bound of the score: a bounded best-first search that visits
//! candidates by increasing lower bound and stops once the bound exceeds
//! the best score found ([`Choice::prune_bound`](super::Choice::prune_bound))
//! returns exactly what a full scan with this scorer returns. On an index
//! cell the bound is [`System::time_lower_bound_box`](crate::system::System::time_lower_bound_box),
//! so whole cells are skipped unscored.
//!
//! ## The excess weight
//!
//! The score is the bound `b` plus a share `w` of what the network
//! predicts above it: `b + w·max(p − b, 0)`
//! ([`LearnedScorer::set_excess_weight`]). With `w = 1`, the default, that
//! is the clamp `max(p, b)` bit for bit; with `w = 0`, the bound alone (the
//! `bound` selector's choice). Any `w ≥ 0` keeps the score at or above the
//! bound, so the bounded search stays exact for the weighted score.
//!
//! `w < 1` shrinks a noisy estimate of the excess toward the provable part.
//! Where the bound is most of the cost and the network's error is of the
//! order of the excess itself, the full excess ranks candidates by noise
//! and makes the search score every node whose bound lies below the
//! noisy best. The trailer is such a system: its pose labels lie a mean
//! 4.1 % above the tractor's bound on held-out rows, its int8 network's
//! predictions 11.6 %, with a mean absolute error (0.48 s) above the mean
//! excess of the labels (0.35 s). Its compiled-in network is used with
//! [`TRAILER_EXCESS_WEIGHT`](crate::nn::embedded::TRAILER_EXCESS_WEIGHT);
//! the car and the pendulum keep 1.
//!
//! ## A first-layer cache?
//!
//! With [`FeatureKind::Raw`](crate::nn::features::FeatureKind::Raw) inputs
//! the first layer splits into a start part (cacheable per node at insertion)
//! and a goal part (once per query), exactly even in int8, since the
//! accumulator is a sum over inputs. It is not implemented: for the paper's
//! architecture (five hidden layers) the first layer is a small share of the
//! work (7·w of the `7·w + 4·w² + w` multiply-adds, 5 % at `w = 32`; the
//! bench `std-shell/benches/nn.rs` measures the fixed per-candidate part),
//! and the canonical features, which are not separable, predict better.

use super::{TransitionScorer, BATCH};
use crate::nn::features::{Featurize, MAX_FEATURES};
use crate::nn::format::WeightsError;
use crate::nn::mlp::{FeatureVec, Mlp};
use crate::system::{Prepared, PreparedState};

/// Candidates featurised and evaluated together (stack: `CHUNK` feature
/// vectors of [`MAX_FEATURES`] `f32`).
const CHUNK: usize = if BATCH < 16 { BATCH } else { 16 };

/// Scores transitions by a network's predicted cost (see the module docs).
#[derive(Clone, Debug)]
pub struct LearnedScorer<'w> {
    mlp: Mlp<'w>,
    /// Networks evaluated so far (for benchmarks).
    pub evaluations: u64,
    /// Candidates per batch in a bounded search
    /// ([`TransitionScorer::batch_hint`]; default [`LEARNED_BATCH`]).
    pub batch: usize,
    /// The share of the prediction above the bound that the score counts
    /// (see the module docs); 1 by default.
    excess_weight: f32,
}

/// An excess weight ([`LearnedScorer::set_excess_weight`]) that is not a
/// finite number at least 0: it would let a score fall below its lower
/// bound (the bounded search would then miss candidates) or be NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BadExcessWeight(pub f32);

impl core::fmt::Display for BadExcessWeight {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "excess weight {} is not a finite number at least 0",
            self.0
        )
    }
}

/// Default candidates per first batch of the learned scorer in a bounded
/// search. On x86-64, where the batches grow ([`LEARNED_BATCH_GROWS`]),
/// 2: the first score then comes after two candidates and prunes the
/// search sooner, and the batches after it (4, 8, …) fill the kernels.
/// Callgrind, the same trees (seed 1, 6 000 iterations at Ω = 0.5), 2
/// against 4: learned RRT on the maze −1.7 %, the pocket −3.5 %, SST on
/// the forest −4.9 %, AO-RRT on the open scene −1.2 %, the pendulum's SST
/// −0.9 %, its RRT and the trailer's ±0.2 %; 1 (no growth) costs 6–44 %
/// more except on the forest's SST. Elsewhere 1: every score prunes the
/// search at once, and a single candidate costs the Cortex-M4F's short
/// forward pass (one sample, no padding) and the Cortex-M3's single
/// evaluation. Against 4 (one group of the four-sample kernels), same
/// trees (`tests/firmware/run.sh`): learned RRT, AO-RRT and SST on the
/// M4F −9.7 %, −1.4 % and −11.1 % instructions, the selection probe
/// −0.7 % (4 candidates scored instead of 7; 2 without growth: −3.7 %
/// there, but RRT and SST take 2.3–3.1 % more than with 1; 2 with growth:
/// +2.9 %); on
/// the M3 −14.2 %, −3.2 %, −13.2 % and −2.2 %. Larger batches evaluate
/// candidates that a tighter bound would have pruned; the selection
/// benchmark measures the trade-off.
pub const LEARNED_BATCH: usize = if cfg!(target_arch = "x86_64") { 2 } else { 1 };

/// Whether the learned scorer's batches grow in a bounded search
/// ([`TransitionScorer::batch_grows`]): on x86-64, whose SIMD kernels
/// evaluate 8 or 16 candidates for little more than 4, yes; elsewhere no,
/// as the boards' kernels cost about the same per candidate in any batch,
/// and a candidate that a tighter bound would have pruned is pure cost
/// (on the Cortex-M4F no growth cut the candidates scored per selection
/// from 51 to the count in the README).
pub const LEARNED_BATCH_GROWS: bool = cfg!(target_arch = "x86_64");

impl<'w> LearnedScorer<'w> {
    /// A scorer for system `S`: refuses a network trained for another system
    /// or with a feature width that does not match `S`'s feature map.
    pub fn new<S: Featurize>(mlp: Mlp<'w>) -> Result<Self, WeightsError> {
        if mlp.system() != S::NAME {
            return Err(WeightsError::WrongSystem);
        }
        if S::feature_dim(mlp.features()) != mlp.input_dim() {
            return Err(WeightsError::WrongFeatures);
        }
        Ok(LearnedScorer {
            mlp,
            evaluations: 0,
            batch: LEARNED_BATCH,
            excess_weight: 1.0,
        })
    }

    /// Scores `bound + w·max(prediction − bound, 0)` from now on (see the
    /// module docs); refuses a `w` that is negative, infinite or NaN.
    pub fn set_excess_weight(&mut self, w: f32) -> Result<(), BadExcessWeight> {
        if w.is_finite() && w >= 0.0 {
            self.excess_weight = w;
            Ok(())
        } else {
            Err(BadExcessWeight(w))
        }
    }

    /// The excess weight (see the module docs).
    pub fn excess_weight(&self) -> f32 {
        self.excess_weight
    }

    /// The network.
    pub fn mlp(&self) -> &Mlp<'w> {
        &self.mlp
    }

    /// The network's predictions for chunks of up to 16 candidates, each
    /// combined with its lower bound by the excess weight (the module
    /// docs; with 1, clamped to it): the bounds computed for the chunk at once
    /// ([`System::time_lower_bounds_prepared`](crate::system::System::time_lower_bounds_prepared)),
    /// or, with `GIVEN`, read from `out` on entry (see
    /// [`TransitionScorer::score_prepared_bounded`]).
    fn score_chunks<S: Featurize, const GIVEN: bool>(
        &mut self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        out: &mut [f32],
    ) {
        // A scorer built for another system (a caller bypassing `new`) must
        // not read garbage features: it falls back to the lower bound.
        let usable = self.mlp.system() == S::NAME;
        let kind = self.mlp.features();
        let mut feats: [FeatureVec; CHUNK] = [[0.0; MAX_FEATURES]; CHUNK];
        for ((xs, ps), os) in from
            .chunks(CHUNK)
            .zip(prepared.chunks(CHUNK))
            .zip(out.chunks_mut(CHUNK))
        {
            let n = xs.len().min(ps.len()).min(os.len());
            let os = &mut os[..n];
            let mut lb = [0.0f32; CHUNK];
            if GIVEN {
                lb[..n].copy_from_slice(os);
            } else {
                super::raised_time_bounds(system, &xs[..n], &ps[..n], to, &mut lb[..n]);
            }
            if usable {
                for ((f, x), p) in feats.iter_mut().zip(xs).zip(ps) {
                    system.features_prepared(kind, x, p, &to.state, &to.prepared, f);
                }
                self.mlp.predict_batch(&feats[..n], os);
                self.evaluations += n as u64;
            } else {
                os.fill(0.0);
            }
            let w = self.excess_weight;
            if w == 1.0 {
                for (o, l) in os.iter_mut().zip(&lb) {
                    *o = o.max(*l);
                }
            } else {
                for (o, l) in os.iter_mut().zip(&lb) {
                    *o = weigh_excess(*o, *l, w);
                }
            }
        }
    }
}

/// `bound + w·max(prediction − bound, 0)`, or `max(prediction, bound)`
/// where that is not a finite sum (a bound of `−∞`, which the search
/// passes for a NaN one, a NaN bound, which `max` ignores as the clamp
/// does, or an infinite one): never below `bound` for `w ≥ 0`, since
/// adding a number at least 0 cannot round below it.
#[inline]
fn weigh_excess(prediction: f32, bound: f32, w: f32) -> f32 {
    let excess = prediction - bound;
    if excess.is_finite() {
        bound + w * excess.max(0.0)
    } else {
        prediction.max(bound)
    }
}

impl<S: Featurize> TransitionScorer<S> for LearnedScorer<'_> {
    fn name(&self) -> &'static str {
        "learned"
    }

    super::prepared_time_scorer!(S);

    /// Features from the prepared quantities ([`Featurize::features_prepared`]),
    /// the network on chunks of up to 16 candidates, each prediction combined
    /// by the excess weight with (by default: clamped to)
    /// [`System::time_lower_bound_prepared`](crate::system::System::time_lower_bound_prepared)
    /// (computed for the chunk at once, [`System::time_lower_bounds_prepared`](crate::system::System::time_lower_bounds_prepared)).
    fn score_prepared(
        &mut self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        out: &mut [f32],
    ) {
        self.score_chunks::<S, false>(system, from, prepared, to, out);
    }

    /// [`TransitionScorer::score_prepared`] with each prediction combined
    /// with the bound given in `scores` (the same bits: the bound of a
    /// candidate is the one [`TransitionScorer::score_prepared`] computes,
    /// and a network's prediction is never NaN, so a NaN bound passed as
    /// `−∞` counts for nothing either way: the score is the prediction).
    fn score_prepared_bounded(
        &mut self,
        system: &S,
        from: &[S::State],
        prepared: &[Prepared],
        to: &PreparedState<S::State>,
        scores: &mut [f32],
    ) {
        self.score_chunks::<S, true>(system, from, prepared, to, scores);
    }

    super::system_time_bounds!();

    fn batch_hint(&self) -> usize {
        self.batch.max(1)
    }

    /// [`LEARNED_BATCH_GROWS`].
    fn batch_grows(&self) -> bool {
        LEARNED_BATCH_GROWS
    }
}

#[cfg(all(test, feature = "embedded-weights"))]
mod tests {
    extern crate std;
    use super::*;
    use crate::rng::Rng;
    use crate::system::dubins::{DubinsCar, DubinsParams};
    use crate::system::System;
    use crate::world::World;
    use std::string::ToString;

    #[test]
    fn scores_are_network_predictions_clamped_to_the_raised_lower_bound() {
        let mlp = crate::nn::embedded::dubins().unwrap();
        let mut sc = LearnedScorer::new::<DubinsCar>(mlp.clone()).unwrap();
        let car = DubinsCar::new(DubinsParams {
            turn_rate: 1.0,
            ..Default::default()
        })
        .unwrap();
        let world = World::new([0.0, 0.0], [10.0, 10.0], &[]).unwrap();
        let mut rng = Rng::seed(11);
        let to = car.sample_state(&world, &mut rng);
        let mut from = [[0.0f32; 3]; 37];
        for f in &mut from {
            *f = car.sample_state(&world, &mut rng);
        }
        let mut out = [0.0f32; 37];
        TransitionScorer::<DubinsCar>::score_batch(&mut sc, &car, &from, &to, &mut out);
        let mut clamped = 0;
        // Each candidate's raised bound, for the excess weights below.
        let mut bounds = [0.0f32; 37];
        for ((x, s), bound) in from.iter().zip(&out).zip(&mut bounds) {
            let mut f = [0.0; MAX_FEATURES];
            car.features(mlp.features(), x, &to, &mut f);
            let raw = mlp.predict(&f);
            let lb = TransitionScorer::<DubinsCar>::lower_bound(&sc, &car, x, &to);
            // The clamp is the bound raised by the six-word bound.
            let mut raised = [lb];
            let target = PreparedState::new(&car, &to);
            TransitionScorer::<DubinsCar>::refine_bounds(
                &sc,
                &car,
                core::slice::from_ref(x),
                &[car.prepare(x)],
                &target,
                &mut raised,
                f32::INFINITY,
            );
            assert!(raised[0] >= lb);
            *bound = raised[0];
            assert_eq!(s.to_bits(), raw.max(raised[0]).to_bits());
            assert!(*s >= raised[0]);
            clamped += usize::from(raw < lb);
        }
        assert_eq!(sc.evaluations, 37);
        // On random far-apart pairs a reasonable network rarely undercuts
        // the cheap bound (the raised one is within 10⁻⁵ of the exact cost,
        // which it undercuts about half the time).
        assert!(clamped < 37 / 2, "{clamped} predictions below the bound");

        // An excess weight scores the bound plus that share of the
        // prediction above it; 1 is the clamp bit for bit, 0 the bound.
        for w in [0.0f32, 0.1, 0.5, 1.0, 3.0] {
            sc.set_excess_weight(w).unwrap();
            assert_eq!(sc.excess_weight(), w);
            let mut weighted = [0.0f32; 37];
            TransitionScorer::<DubinsCar>::score_batch(&mut sc, &car, &from, &to, &mut weighted);
            for ((s, ws), &b) in out.iter().zip(&weighted).zip(&bounds) {
                let want = if w == 1.0 { *s } else { b + w * (s - b) };
                assert_eq!(ws.to_bits(), want.to_bits(), "w = {w}");
                assert!(*ws >= b);
                if w == 0.0 {
                    assert_eq!(ws.to_bits(), b.to_bits());
                }
            }
        }
    }

    #[test]
    fn excess_weights_that_could_undercut_the_bound_are_refused() {
        let mlp = crate::nn::embedded::dubins().unwrap();
        let mut sc = LearnedScorer::new::<DubinsCar>(mlp).unwrap();
        for w in [-0.5, -f32::MIN_POSITIVE, f32::NAN, f32::INFINITY] {
            let e = sc.set_excess_weight(w).unwrap_err();
            assert!(e.to_string().contains("not a finite number at least 0"));
            assert_eq!(sc.excess_weight(), 1.0, "a refused weight changes nothing");
        }
        assert!(sc.set_excess_weight(0.0).is_ok());
    }

    #[test]
    fn a_bound_that_is_not_finite_leaves_the_prediction() {
        assert_eq!(weigh_excess(2.0, f32::NEG_INFINITY, 0.1), 2.0);
        assert_eq!(weigh_excess(2.0, f32::NAN, 0.1), 2.0);
        assert_eq!(weigh_excess(2.0, f32::INFINITY, 0.1), f32::INFINITY);
        assert_eq!(weigh_excess(2.0, 3.0, 0.1), 3.0);
        assert_eq!(weigh_excess(3.0, 2.0, 0.0), 2.0);
    }
}
