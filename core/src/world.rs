//! The planar world: rectangular bounds and circle / axis-aligned box obstacles.
//!
//! Every system of the crate lives in, or projects its body into, the plane:
//! the car is a disc, the trailer two rectangles, the pendulum two thick
//! segments. The world therefore answers a few shape queries, all exact:
//!
//! * [`World::disc_free`]: a disc of radius `r` at a point;
//! * [`World::capsule_free`]: the set swept by a disc moving along a
//!   segment, i.e. a segment thickened by `r`. Checking consecutive
//!   integration states with this query cannot tunnel through an obstacle,
//!   however thin, because it tests the *whole* swept set, not samples;
//! * [`World::rect_free`]: an [`OrientedRect`] (a body of the trailer)
//!   thickened by `r`, i.e. the set of points within `r` of the rectangle.
//!   Against a circle this is the exact point–rectangle distance; against a
//!   box it is a separating-axis overlap test followed, when the two are
//!   apart, by the exact distance between the two convex polygons (which
//!   is reached at a vertex of one of them).
//!
//! Thickening is how a *moving* body is checked: if every point of a body
//! travels at most `ℓ` between two integration states, the swept set lies
//! within `ℓ / 2` of the body at one of the two states (a curve of length
//! `ℓ` from `p` to `q` stays within `ℓ / 2` of `p` or of `q`), so checking
//! both bodies thickened by `ℓ / 2` is conservative.
//!
//! The world borrows its obstacle list, so a firmware can keep it in flash
//! and the core never allocates.

use crate::math::{norm2_sq, point_segment_dist_sq};

/// One obstacle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Obstacle {
    /// A disc.
    Circle {
        /// Centre `[x, y]`.
        center: [f32; 2],
        /// Radius, > 0.
        radius: f32,
    },
    /// An axis-aligned box.
    Rect {
        /// Lower-left corner.
        min: [f32; 2],
        /// Upper-right corner.
        max: [f32; 2],
    },
}

impl Obstacle {
    /// Squared distance from `p` to the obstacle's solid set (0 inside).
    pub fn dist_sq_to_point(&self, p: [f32; 2]) -> f32 {
        match *self {
            Obstacle::Circle { center, radius } => {
                let d = crate::math::sqrt(norm2_sq([p[0] - center[0], p[1] - center[1]])) - radius;
                if d <= 0.0 {
                    0.0
                } else {
                    d * d
                }
            }
            Obstacle::Rect { min, max } => {
                let dx = (min[0] - p[0]).max(0.0).max(p[0] - max[0]);
                let dy = (min[1] - p[1]).max(0.0).max(p[1] - max[1]);
                dx * dx + dy * dy
            }
        }
    }

    /// `true` when the segment `a`–`b`, thickened by `r`, touches the obstacle.
    pub fn hits_capsule(&self, a: [f32; 2], b: [f32; 2], r: f32) -> bool {
        match *self {
            Obstacle::Circle { center, radius } => {
                let reach = radius + r;
                point_segment_dist_sq(center, a, b) <= reach * reach
            }
            Obstacle::Rect { min, max } => segment_rect_dist_sq(a, b, min, max) <= r * r,
        }
    }

    /// `true` when the rectangle thickened by `r` (every point within `r`
    /// of it) touches the obstacle. Exact, up to float rounding.
    pub fn hits_rect(&self, rect: &OrientedRect, r: f32) -> bool {
        match *self {
            Obstacle::Circle { center, radius } => {
                let reach = radius + r;
                rect.dist_sq_to_point(center) <= reach * reach
            }
            Obstacle::Rect { min, max } => rect.dist_sq_to_aabb(min, max) <= r * r,
        }
    }

    /// The obstacle's thinnest extent (diameter, or the box's shorter side).
    pub fn thickness(&self) -> f32 {
        match *self {
            Obstacle::Circle { radius, .. } => 2.0 * radius,
            Obstacle::Rect { min, max } => (max[0] - min[0]).min(max[1] - min[1]),
        }
    }

    /// Checks the obstacle's own numbers.
    pub fn validate(&self) -> Result<(), WorldError> {
        match *self {
            Obstacle::Circle { center, radius } => {
                if !(center[0].is_finite() && center[1].is_finite() && radius.is_finite()) {
                    return Err(WorldError::NotFinite);
                }
                if radius <= 0.0 {
                    return Err(WorldError::NonPositiveRadius);
                }
            }
            Obstacle::Rect { min, max } => {
                if !(min.iter().chain(max.iter()).all(|v| v.is_finite())) {
                    return Err(WorldError::NotFinite);
                }
                if !(max[0] > min[0] && max[1] > min[1]) {
                    return Err(WorldError::EmptyRect);
                }
                if !((max[0] - min[0]).is_finite() && (max[1] - min[1]).is_finite()) {
                    return Err(WorldError::TooLarge);
                }
            }
        }
        Ok(())
    }
}

/// Squared distance between segment `a`–`b` and the box `[min, max]` (0 on overlap).
fn segment_rect_dist_sq(a: [f32; 2], b: [f32; 2], min: [f32; 2], max: [f32; 2]) -> f32 {
    if segment_intersects_rect(a, b, min, max) {
        return 0.0;
    }
    // Disjoint: the minimum is reached at an endpoint of the segment or at a corner of the box.
    let corners = [min, [max[0], min[1]], max, [min[0], max[1]]];
    let rect = Obstacle::Rect { min, max };
    let mut best = rect.dist_sq_to_point(a).min(rect.dist_sq_to_point(b));
    for c in corners {
        best = best.min(point_segment_dist_sq(c, a, b));
    }
    best
}

/// Liang–Barsky clipping: does segment `a`–`b` meet the closed box?
fn segment_intersects_rect(a: [f32; 2], b: [f32; 2], min: [f32; 2], max: [f32; 2]) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for axis in 0..2 {
        if d[axis] == 0.0 {
            if a[axis] < min[axis] || a[axis] > max[axis] {
                return false;
            }
        } else {
            let inv = 1.0 / d[axis];
            let mut ta = (min[axis] - a[axis]) * inv;
            let mut tb = (max[axis] - a[axis]) * inv;
            if ta > tb {
                core::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// A rectangle with an arbitrary orientation: a centre, a unit axis along
/// its length and two half extents (along the axis, and across it).
///
/// ```
/// use l4kde_core::world::{Obstacle, OrientedRect};
/// // A 2 m × 1 m rectangle at the origin, turned by 45°.
/// let r = OrientedRect::new([0.0, 0.0], core::f32::consts::FRAC_PI_4, 1.0, 0.5);
/// let wall = Obstacle::Rect { min: [1.0, -0.1], max: [2.0, 0.1] };
/// assert!(!wall.hits_rect(&r, 0.0));
/// assert!(wall.hits_rect(&r, 0.2), "thickened by 0.2 m it reaches the wall");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrientedRect {
    /// Centre `[x, y]`.
    pub center: [f32; 2],
    /// Unit vector along the rectangle's length, `[cos θ, sin θ]`.
    pub axis: [f32; 2],
    /// Half extents: `[along the axis, across it]`, both ≥ 0.
    pub half: [f32; 2],
}

impl OrientedRect {
    /// A rectangle centred at `center`, its length turned by `angle` (rad)
    /// from the x axis, with half length `half_length` and half width `half_width`.
    pub fn new(center: [f32; 2], angle: f32, half_length: f32, half_width: f32) -> Self {
        OrientedRect {
            center,
            axis: [crate::math::cos(angle), crate::math::sin(angle)],
            half: [half_length, half_width],
        }
    }

    /// The corners, counter-clockwise, starting behind-right of the centre.
    pub fn corners(&self) -> [[f32; 2]; 4] {
        let [c, s] = self.axis;
        let u = [c * self.half[0], s * self.half[0]];
        let v = [-s * self.half[1], c * self.half[1]];
        let p = self.center;
        [
            [p[0] - u[0] - v[0], p[1] - u[1] - v[1]],
            [p[0] + u[0] - v[0], p[1] + u[1] - v[1]],
            [p[0] + u[0] + v[0], p[1] + u[1] + v[1]],
            [p[0] - u[0] + v[0], p[1] - u[1] + v[1]],
        ]
    }

    /// Coordinates of `p` in the rectangle's frame (along, across).
    #[inline]
    pub fn to_local(&self, p: [f32; 2]) -> [f32; 2] {
        let d = [p[0] - self.center[0], p[1] - self.center[1]];
        let [c, s] = self.axis;
        [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
    }

    /// Squared distance from `p` to the solid rectangle (0 inside).
    pub fn dist_sq_to_point(&self, p: [f32; 2]) -> f32 {
        let l = self.to_local(p);
        let dx = (l[0].abs() - self.half[0]).max(0.0);
        let dy = (l[1].abs() - self.half[1]).max(0.0);
        dx * dx + dy * dy
    }

    /// Separating-axis test against the closed axis-aligned box `[min, max]`:
    /// the four candidate axes are the box's two and the rectangle's two.
    pub fn overlaps_aabb(&self, min: [f32; 2], max: [f32; 2]) -> bool {
        let [c, s] = self.axis;
        let (ac, as_) = (c.abs(), s.abs());
        let [hl, hw] = self.half;
        let bc = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
        let be = [0.5 * (max[0] - min[0]), 0.5 * (max[1] - min[1])];
        let d = [bc[0] - self.center[0], bc[1] - self.center[1]];
        // The box's axes: the rectangle's projected half extents.
        if d[0].abs() > be[0] + hl * ac + hw * as_ {
            return false;
        }
        if d[1].abs() > be[1] + hl * as_ + hw * ac {
            return false;
        }
        // The rectangle's axes: the box's projected half extents.
        let du = c * d[0] + s * d[1];
        let dv = -s * d[0] + c * d[1];
        if du.abs() > hl + be[0] * ac + be[1] * as_ {
            return false;
        }
        dv.abs() <= hw + be[0] * as_ + be[1] * ac
    }

    /// Squared distance between the rectangle and the box `[min, max]` (0 on overlap).
    ///
    /// Two disjoint convex polygons are nearest at a vertex of one of them,
    /// so the distance is the least of the eight vertex-to-polygon distances.
    pub fn dist_sq_to_aabb(&self, min: [f32; 2], max: [f32; 2]) -> f32 {
        if self.overlaps_aabb(min, max) {
            return 0.0;
        }
        let aabb = Obstacle::Rect { min, max };
        let mut best = f32::INFINITY;
        for c in self.corners() {
            best = best.min(aabb.dist_sq_to_point(c));
        }
        for c in [min, [max[0], min[1]], max, [min[0], max[1]]] {
            best = best.min(self.dist_sq_to_point(c));
        }
        best
    }
}

/// What is wrong with a world or an obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum WorldError {
    /// A coordinate or radius is NaN or infinite.
    NotFinite,
    /// `max` is not strictly greater than `min` on both axes.
    EmptyBounds,
    /// A circle's radius is zero or negative.
    NonPositiveRadius,
    /// A box's `max` is not strictly greater than its `min`.
    EmptyRect,
    /// The extent `max − min` of the bounds or of a box overflows `f32`
    /// (e.g. `-f32::MAX..f32::MAX`): every sample drawn in it, and every
    /// distance across it, would be infinite.
    TooLarge,
}

impl core::fmt::Display for WorldError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            WorldError::NotFinite => "a coordinate is not a finite number",
            WorldError::EmptyBounds => "world bounds are empty: max must exceed min on both axes",
            WorldError::NonPositiveRadius => "circle radius must be positive",
            WorldError::EmptyRect => "rect max must exceed min on both axes",
            WorldError::TooLarge => {
                "the extent max - min overflows a 32-bit float (at most 3.4e38)"
            }
        })
    }
}

impl core::error::Error for WorldError {}

/// Bounds plus obstacles.
#[derive(Clone, Copy, Debug)]
pub struct World<'a> {
    min: [f32; 2],
    max: [f32; 2],
    obstacles: &'a [Obstacle],
}

impl<'a> World<'a> {
    /// A validated world. Fails on non-finite, empty or too large bounds
    /// ([`WorldError::TooLarge`]) or a malformed obstacle (the index of the
    /// first bad obstacle is returned with the error).
    pub fn new(
        min: [f32; 2],
        max: [f32; 2],
        obstacles: &'a [Obstacle],
    ) -> Result<Self, (Option<usize>, WorldError)> {
        if !(min.iter().chain(max.iter()).all(|v| v.is_finite())) {
            return Err((None, WorldError::NotFinite));
        }
        if !(max[0] > min[0] && max[1] > min[1]) {
            return Err((None, WorldError::EmptyBounds));
        }
        if !((max[0] - min[0]).is_finite() && (max[1] - min[1]).is_finite()) {
            return Err((None, WorldError::TooLarge));
        }
        for (i, o) in obstacles.iter().enumerate() {
            o.validate().map_err(|e| (Some(i), e))?;
        }
        Ok(World {
            min,
            max,
            obstacles,
        })
    }

    /// Lower-left corner of the bounds.
    pub fn min(&self) -> [f32; 2] {
        self.min
    }

    /// Upper-right corner of the bounds.
    pub fn max(&self) -> [f32; 2] {
        self.max
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &'a [Obstacle] {
        self.obstacles
    }

    /// `true` when the disc of radius `r` at `p` lies inside the bounds.
    pub fn disc_in_bounds(&self, p: [f32; 2], r: f32) -> bool {
        p[0] - r >= self.min[0]
            && p[0] + r <= self.max[0]
            && p[1] - r >= self.min[1]
            && p[1] + r <= self.max[1]
    }

    /// `true` when the disc of radius `r` at `p` is inside the bounds and touches no obstacle.
    pub fn disc_free(&self, p: [f32; 2], r: f32) -> bool {
        self.disc_in_bounds(p, r) && self.capsule_clear(p, p, r)
    }

    /// `true` when the segment `a`–`b` thickened by `r` is inside the bounds
    /// and touches no obstacle. The bounds are convex, so checking both end
    /// discs is exact for them.
    pub fn capsule_free(&self, a: [f32; 2], b: [f32; 2], r: f32) -> bool {
        self.disc_in_bounds(a, r) && self.disc_in_bounds(b, r) && self.capsule_clear(a, b, r)
    }

    /// Obstacles only, bounds ignored (for bodies allowed outside the box,
    /// such as a pendulum whose base is the world origin).
    pub fn capsule_clear(&self, a: [f32; 2], b: [f32; 2], r: f32) -> bool {
        !self.obstacles.iter().any(|o| o.hits_capsule(a, b, r))
    }

    /// `true` when the rectangle thickened by `r` lies inside the bounds.
    /// The bounds and the rectangle are convex, so checking that every
    /// corner is at least `r` inside is exact.
    pub fn rect_in_bounds(&self, rect: &OrientedRect, r: f32) -> bool {
        rect.corners().iter().all(|&c| self.disc_in_bounds(c, r))
    }

    /// `true` when the rectangle thickened by `r` touches no obstacle (bounds ignored).
    pub fn rect_clear(&self, rect: &OrientedRect, r: f32) -> bool {
        !self.obstacles.iter().any(|o| o.hits_rect(rect, r))
    }

    /// `true` when the rectangle thickened by `r` is inside the bounds and
    /// touches no obstacle.
    pub fn rect_free(&self, rect: &OrientedRect, r: f32) -> bool {
        self.rect_in_bounds(rect, r) && self.rect_clear(rect, r)
    }

    /// The thinnest obstacle's extent, or `None` without obstacles.
    pub fn thinnest_obstacle(&self) -> Option<f32> {
        self.obstacles
            .iter()
            .map(Obstacle::thickness)
            .reduce(f32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OBS: [Obstacle; 2] = [
        Obstacle::Circle {
            center: [5.0, 5.0],
            radius: 1.0,
        },
        Obstacle::Rect {
            min: [8.0, 0.0],
            max: [8.01, 6.0],
        },
    ];

    fn world() -> World<'static> {
        World::new([0.0, 0.0], [10.0, 10.0], &OBS).unwrap()
    }

    #[test]
    fn discs() {
        let w = world();
        assert!(w.disc_free([1.0, 1.0], 0.5));
        assert!(!w.disc_free([0.2, 1.0], 0.5), "leaves the bounds");
        assert!(!w.disc_free([5.0, 6.4], 0.5), "touches the circle");
        assert!(w.disc_free([5.0, 6.6], 0.5));
        assert!(!w.disc_free([8.005, 3.0], 0.0), "inside the thin wall");
    }

    #[test]
    fn a_long_step_cannot_tunnel_through_a_thin_wall() {
        let w = world();
        // Both endpoints are free, the straight motion between them crosses a 1 cm wall.
        assert!(w.disc_free([7.0, 3.0], 0.0) && w.disc_free([9.0, 3.0], 0.0));
        assert!(!w.capsule_free([7.0, 3.0], [9.0, 3.0], 0.0));
        // Grazing the circle tangentially with a thick body is caught too.
        assert!(!w.capsule_free([3.0, 6.4], [7.0, 6.4], 0.5));
        assert!(w.capsule_free([3.0, 6.6], [7.0, 6.6], 0.5));
        // Diagonal crossing of the wall's end.
        assert!(!w.capsule_free([7.9, 6.05], [8.2, 5.75], 0.0));
        assert!(w.capsule_free([7.9, 6.3], [8.2, 6.1], 0.0));
    }

    #[test]
    fn bad_worlds_are_refused() {
        assert_eq!(
            World::new([0.0, 0.0], [0.0, 1.0], &[]).unwrap_err(),
            (None, WorldError::EmptyBounds)
        );
        let bad = [Obstacle::Circle {
            center: [1.0, 1.0],
            radius: -1.0,
        }];
        assert_eq!(
            World::new([0.0, 0.0], [2.0, 2.0], &bad).unwrap_err(),
            (Some(0), WorldError::NonPositiveRadius)
        );
        let nan = [Obstacle::Rect {
            min: [f32::NAN, 0.0],
            max: [1.0, 1.0],
        }];
        assert_eq!(
            World::new([0.0, 0.0], [2.0, 2.0], &nan).unwrap_err(),
            (Some(0), WorldError::NotFinite)
        );
    }
}
