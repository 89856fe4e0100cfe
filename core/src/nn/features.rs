//! What the network sees: the input features of a transition query.
//!
//! The paper feeds `x_start ⊕ x_goal ⊕ params`; that is
//! [`FeatureKind::Raw`]. Where the system has a symmetry, the network need
//! not learn it: for the car and the trailer, the obstacle-free cost is
//! invariant under translating and rotating both states together, so
//! [`FeatureKind::Canonical`] expresses the goal in the start's frame
//! (`dx', dy'` rotated by `−θ_start`, heading differences as cos/sin) and
//! makes that invariance exact instead of learned.
//!
//! | system   | raw                                              | canonical |
//! |----------|--------------------------------------------------|-----------|
//! | dubins   | `x0 y0 θ0 x1 y1 θ1 Ω` (7)                        | goal in the start's frame (offset length log-compressed, [`radial_compression`]), `cos/sin Δθ`, `Ω` (5) |
//! | trailer  | `x0 y0 θ1₀ θ2₀ x1 y1 θ1₁ θ2₁ Ω L2` (10)          | goal in the tractor's frame, `cos/sin Δθ1`, `cos/sin` of both hitch angles, `Ω L2` (10) |
//! | pendulum | `θ1 ω1 θ2 ω2` of both states, `τ1max τ2max` (10) | every angle as `cos/sin`, rates as they are, `τ1max τ2max` (14) |
//!
//! The pendulum has no symmetry to factor out (gravity fixes the frame), so
//! its canonical map only replaces each angle by its cosine and sine, which
//! removes the artificial jump at `±π` that raw angles have.
//!
//! The same functions build the training set on the host and the network's
//! inputs in core, so the two can never disagree.

use crate::math::{ln_1p_approx, sqrt};
use crate::system::dubins::DubinsCar;
use crate::system::pendulum::DoublePendulum;
use crate::system::trailer::Trailer;
use crate::system::{Prepared, System};

/// Which feature map a network was trained on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum FeatureKind {
    /// `x_start ⊕ x_goal ⊕ params`, as in the paper.
    Raw = 0,
    /// The goal in the start's frame, plus params (exact SE(2) invariance).
    Canonical = 1,
}

impl FeatureKind {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FeatureKind::Raw => "raw",
            FeatureKind::Canonical => "canonical",
        }
    }

    /// Parses [`FeatureKind::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "raw" => Some(FeatureKind::Raw),
            "canonical" => Some(FeatureKind::Canonical),
            _ => None,
        }
    }
}

/// Length scale `r₀` (m) of the radial compression of the car's canonical
/// features (see [`radial_compression`]).
pub const DUBINS_RADIAL_SCALE: f32 = 1.0;

/// The factor `k(r) = r₀ · ln(1 + r / r₀) / r` (1 at `r = 0`) by which the
/// car's canonical features scale the goal offset `(dx', dy')`: its
/// direction is kept and its length `r` becomes `r₀ · ln(1 + r / r₀)`,
/// linear below `r₀` and logarithmic beyond.
///
/// The int8 network quantises its input tensor uniformly; with plain
/// offsets the 256 levels span the longest offset (tens of metres), which
/// leaves a few centimetres per level exactly where the Dubins cost changes
/// fastest and the selector's candidates lie (within a few turning radii).
/// The compression spends the levels evenly in relative distance instead.
///
/// The logarithm is [`ln_1p_approx`] (within 10⁻⁴ of `ln(1 + r/r₀)`,
/// plain `f32` arithmetic, so every target computes the same features);
/// below `r = 0.1 r₀`, where that absolute error would be large relative
/// to `r`, the factor is the series `1 − u/2 + u²/3 − u³/4 + u⁴/5`
/// (`u = r/r₀`), within `u⁵/6 < 2·10⁻⁶` of it there. Either way the
/// compressed offset is within 10⁻⁴ of `r₀ ln(1 + r/r₀)`.
pub fn radial_compression(r: f32) -> f32 {
    let r0 = DUBINS_RADIAL_SCALE;
    let u = r / r0;
    if !(r.is_finite() && r > 0.0) {
        1.0
    } else if u < 0.1 {
        1.0 - u * (0.5 - u * (1.0 / 3.0 - u * (0.25 - u * 0.2)))
    } else {
        r0 * ln_1p_approx(u) / r
    }
}

/// The largest feature vector of any system and kind.
pub const MAX_FEATURES: usize = 16;

/// Systems whose transitions a network can score.
pub trait Featurize: System {
    /// Number of features of `kind`.
    fn feature_dim(kind: FeatureKind) -> usize;

    /// Column names of `kind`, in order.
    fn feature_names(kind: FeatureKind) -> &'static [&'static str];

    /// Writes the features of the transition `from → to` into `out[..feature_dim(kind)]`.
    /// `out` must be at least that long; shorter buffers are left untouched.
    fn features(&self, kind: FeatureKind, from: &Self::State, to: &Self::State, out: &mut [f32]) {
        let (pf, pt) = (self.prepare(from), self.prepare(to));
        self.features_prepared(kind, from, &pf, to, &pt, out);
    }

    /// [`Featurize::features`] from states prepared with
    /// [`System::prepare`] (`pf`, `pt`), which supply every cosine and sine
    /// the feature map needs: no transcendental per pair. `features` is
    /// this with the states prepared on the spot, so the two agree bit for
    /// bit.
    fn features_prepared(
        &self,
        kind: FeatureKind,
        from: &Self::State,
        pf: &Prepared,
        to: &Self::State,
        pt: &Prepared,
        out: &mut [f32],
    );
}

/// `(cos(b − a), sin(b − a))` from `(cos a, sin a)` and `(cos b, sin b)`.
#[inline]
fn cos_sin_diff(ca: f32, sa: f32, cb: f32, sb: f32) -> (f32, f32) {
    (cb * ca + sb * sa, sb * ca - cb * sa)
}

impl Featurize for DubinsCar {
    fn feature_dim(kind: FeatureKind) -> usize {
        match kind {
            FeatureKind::Raw => 7,
            FeatureKind::Canonical => 5,
        }
    }

    fn feature_names(kind: FeatureKind) -> &'static [&'static str] {
        match kind {
            FeatureKind::Raw => &["x0", "y0", "theta0", "x1", "y1", "theta1", "turn_rate"],
            FeatureKind::Canonical => &[
                "dx_local",
                "dy_local",
                "cos_dtheta",
                "sin_dtheta",
                "turn_rate",
            ],
        }
    }

    /// Canonical: with `pa = [cos θa, sin θa, …]` (the car's
    /// [`System::prepare`]), the goal offset in the start's frame, scaled
    /// by [`radial_compression`], and `cos/sin(θb − θa)` from the
    /// angle-difference identities.
    fn features_prepared(
        &self,
        kind: FeatureKind,
        a: &[f32; 3],
        pa: &Prepared,
        b: &[f32; 3],
        pb: &Prepared,
        out: &mut [f32],
    ) {
        let omega = self.params().turn_rate;
        match kind {
            FeatureKind::Raw => {
                if let Some(o) = out.get_mut(..7) {
                    o.copy_from_slice(&[a[0], a[1], a[2], b[0], b[1], b[2], omega]);
                }
            }
            FeatureKind::Canonical => {
                if let Some(o) = out.get_mut(..5) {
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let (c, s) = (pa[0], pa[1]);
                    let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
                    let k = radial_compression(sqrt(lx * lx + ly * ly));
                    let (cd, sd) = cos_sin_diff(c, s, pb[0], pb[1]);
                    o.copy_from_slice(&[lx * k, ly * k, cd, sd, omega]);
                }
            }
        }
    }
}

impl Featurize for Trailer {
    fn feature_dim(_kind: FeatureKind) -> usize {
        10
    }

    fn feature_names(kind: FeatureKind) -> &'static [&'static str] {
        match kind {
            FeatureKind::Raw => &[
                "x0",
                "y0",
                "theta1_0",
                "theta2_0",
                "x1",
                "y1",
                "theta1_1",
                "theta2_1",
                "turn_rate",
                "trailer_wheelbase",
            ],
            FeatureKind::Canonical => &[
                "dx_local",
                "dy_local",
                "cos_dtheta1",
                "sin_dtheta1",
                "cos_hitch0",
                "sin_hitch0",
                "cos_hitch1",
                "sin_hitch1",
                "turn_rate",
                "trailer_wheelbase",
            ],
        }
    }

    /// Canonical: with `pa = [cos θ1, sin θ1, cos h, sin h]` (the
    /// trailer's [`System::prepare`], `h` the hitch angle), the goal in the
    /// tractor's frame, `cos/sin(θ1b − θ1a)` from the angle-difference
    /// identities, and the cosines and sines of both hitch angles.
    fn features_prepared(
        &self,
        kind: FeatureKind,
        a: &[f32; 4],
        pa: &Prepared,
        b: &[f32; 4],
        pb: &Prepared,
        out: &mut [f32],
    ) {
        let (omega, l2) = (self.params().turn_rate, self.params().trailer_wheelbase);
        let Some(o) = out.get_mut(..10) else {
            return;
        };
        match kind {
            FeatureKind::Raw => {
                o.copy_from_slice(&[a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], omega, l2]);
            }
            FeatureKind::Canonical => {
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let (c, s) = (pa[0], pa[1]);
                let (cd, sd) = cos_sin_diff(c, s, pb[0], pb[1]);
                o.copy_from_slice(&[
                    c * dx + s * dy,
                    -s * dx + c * dy,
                    cd,
                    sd,
                    pa[2],
                    pa[3],
                    pb[2],
                    pb[3],
                    omega,
                    l2,
                ]);
            }
        }
    }
}

impl Featurize for DoublePendulum {
    fn feature_dim(kind: FeatureKind) -> usize {
        match kind {
            FeatureKind::Raw => 10,
            FeatureKind::Canonical => 14,
        }
    }

    fn feature_names(kind: FeatureKind) -> &'static [&'static str] {
        match kind {
            FeatureKind::Raw => &[
                "theta1_0",
                "omega1_0",
                "theta2_0",
                "omega2_0",
                "theta1_1",
                "omega1_1",
                "theta2_1",
                "omega2_1",
                "torque1_max",
                "torque2_max",
            ],
            FeatureKind::Canonical => &[
                "cos_theta1_0",
                "sin_theta1_0",
                "omega1_0",
                "cos_theta2_0",
                "sin_theta2_0",
                "omega2_0",
                "cos_theta1_1",
                "sin_theta1_1",
                "omega1_1",
                "cos_theta2_1",
                "sin_theta2_1",
                "omega2_1",
                "torque1_max",
                "torque2_max",
            ],
        }
    }

    /// Canonical: with `pa = [cos θ1, sin θ1, cos θ2, sin θ2]` (the
    /// pendulum's [`System::prepare`]), every angle as its cosine and sine.
    fn features_prepared(
        &self,
        kind: FeatureKind,
        a: &[f32; 4],
        pa: &Prepared,
        b: &[f32; 4],
        pb: &Prepared,
        out: &mut [f32],
    ) {
        let (t1, t2) = (self.params().torque1_max, self.params().torque2_max);
        match kind {
            FeatureKind::Raw => {
                if let Some(o) = out.get_mut(..10) {
                    o.copy_from_slice(&[a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], t1, t2]);
                }
            }
            FeatureKind::Canonical => {
                if let Some(o) = out.get_mut(..14) {
                    o.copy_from_slice(&[
                        pa[0], pa[1], a[1], pa[2], pa[3], a[3], pb[0], pb[1], b[1], pb[2], pb[3],
                        b[3], t1, t2,
                    ]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{cos, sin};

    #[test]
    fn canonical_features_are_invariant_under_rigid_motions() {
        let car = DubinsCar::default();
        let (a, b) = ([1.0, 2.0, 0.3], [4.0, -1.0, 2.9]);
        let mut f1 = [0.0; 5];
        car.features(FeatureKind::Canonical, &a, &b, &mut f1);
        // Rotate both poses by 1 rad about the origin and translate them.
        let (c, s) = (cos(1.0), sin(1.0));
        let tf = |p: [f32; 3]| {
            [
                c * p[0] - s * p[1] + 7.0,
                s * p[0] + c * p[1] - 3.0,
                crate::math::wrap_angle(p[2] + 1.0),
            ]
        };
        let mut f2 = [0.0; 5];
        car.features(FeatureKind::Canonical, &tf(a), &tf(b), &mut f2);
        for (x, y) in f1.iter().zip(&f2) {
            assert!((x - y).abs() < 1e-5, "{f1:?} vs {f2:?}");
        }
        assert_eq!(
            DubinsCar::feature_names(FeatureKind::Raw).len(),
            DubinsCar::feature_dim(FeatureKind::Raw)
        );
    }

    #[test]
    fn the_goal_offset_keeps_its_direction_and_is_log_compressed() {
        let car = DubinsCar::default();
        let mut f = [0.0; 5];
        // Straight ahead by r: the first feature is r0 ln(1 + r / r0).
        let mut last = 0.0;
        for r in [0.0f32, 1e-7, 0.01, 0.1, 1.0, 5.0, 30.0, 1e6] {
            car.features(FeatureKind::Canonical, &[0.0; 3], &[r, 0.0, 0.0], &mut f);
            let want = DUBINS_RADIAL_SCALE * libm::log1pf(r / DUBINS_RADIAL_SCALE);
            assert!(
                (f[0] - want).abs() <= crate::math::LN_1P_APPROX_ERROR + 1e-6 * want,
                "{r}: {f:?}"
            );
            assert!(f[0] >= last && f[1] == 0.0);
            last = f[0];
        }
        // Short offsets are almost unchanged; the direction is kept.
        car.features(
            FeatureKind::Canonical,
            &[1.0, 1.0, 0.0],
            &[1.0, 1.003, 0.0],
            &mut f,
        );
        assert!(f[0].abs() < 1e-6 && (f[1] - 0.003).abs() < 1e-5, "{f:?}");
        car.features(FeatureKind::Canonical, &[0.0; 3], &[3.0, 4.0, 0.0], &mut f);
        assert!((f[1] / f[0] - 4.0 / 3.0).abs() < 1e-5, "{f:?}");
        assert!(
            (f[0].hypot(f[1]) - libm::log1pf(5.0)).abs() < 2.0 * crate::math::LN_1P_APPROX_ERROR
        );
        assert_eq!(radial_compression(f32::NAN), 1.0);
        assert_eq!(radial_compression(f32::INFINITY), 1.0);
    }

    #[test]
    fn trailer_and_pendulum_feature_maps() {
        let t = Trailer::default();
        let (a, b) = ([1.0, 2.0, 0.3, 0.1], [4.0, -1.0, 2.9, 2.5]);
        let mut f1 = [0.0; 10];
        t.features(FeatureKind::Canonical, &a, &b, &mut f1);
        let (c, s) = (cos(1.0), sin(1.0));
        let tf = |p: [f32; 4]| {
            [
                c * p[0] - s * p[1] + 7.0,
                s * p[0] + c * p[1] - 3.0,
                crate::math::wrap_angle(p[2] + 1.0),
                crate::math::wrap_angle(p[3] + 1.0),
            ]
        };
        let mut f2 = [0.0; 10];
        t.features(FeatureKind::Canonical, &tf(a), &tf(b), &mut f2);
        for (x, y) in f1.iter().zip(&f2) {
            assert!((x - y).abs() < 1e-5, "{f1:?} vs {f2:?}");
        }
        for kind in [FeatureKind::Raw, FeatureKind::Canonical] {
            assert_eq!(
                Trailer::feature_names(kind).len(),
                Trailer::feature_dim(kind)
            );
            assert_eq!(
                DoublePendulum::feature_names(kind).len(),
                DoublePendulum::feature_dim(kind)
            );
            assert!(DoublePendulum::feature_dim(kind) <= MAX_FEATURES);
        }
        // Pendulum canonical features do not jump across ±π.
        let p = DoublePendulum::default();
        let mut g1 = [0.0; 14];
        let mut g2 = [0.0; 14];
        let z = [0.5, 1.0, -0.2, 0.0];
        p.features(
            FeatureKind::Canonical,
            &[core::f32::consts::PI - 1e-5, 0.0, 0.0, 0.0],
            &z,
            &mut g1,
        );
        p.features(
            FeatureKind::Canonical,
            &[1e-5 - core::f32::consts::PI, 0.0, 0.0, 0.0],
            &z,
            &mut g2,
        );
        for (x, y) in g1.iter().zip(&g2) {
            assert!((x - y).abs() < 1e-4);
        }
    }
}
