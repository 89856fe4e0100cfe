//! Pictures of a planning run, like Figure 2 of the L4KDE paper: the
//! world, its obstacles, the goal region, the tree in light grey, the
//! solution in thick red with the robot's body drawn along it, and the
//! start in blue.
//!
//! * the **car** is a disc along its path;
//! * the **trailer** is its two body rectangles (tractor and trailer) along
//!   the path of the tractor's rear axle;
//! * the **pendulum** is its two links at several instants of the solution
//!   (light to dark red as time goes on) with the tip's trace, the goal
//!   line, and a second panel with the tree and the solution in joint space
//!   `(θ1, θ2)` (both in `[-π, π)`, edges cut where an angle wraps).
//!
//! Drawing is split in two:
//!
//! * [`Picture::new`] turns a problem, a tree and a solution into plain
//!   geometry. It is generic over any [`Planar`] system and re-simulates
//!   every tree edge from its parent's state with the edge's stored control
//!   and duration at the propagation step, so curved edges are drawn as the
//!   arcs the robot actually drove, not as chords.
//! * [`Picture::write_svg`] and [`Picture::write_png`] draw that geometry
//!   with `plotters` (its SVG and bitmap backends). One drawing routine
//!   serves both formats; `plotters` is built without its font features, so
//!   nothing depends on system libraries (the pictures carry no text).
//!
//! World coordinates are mapped to whole pixels once, and consecutive
//! points that land on the same pixel are dropped, which keeps a 100 000
//! edge tree to a few seconds and a few megabytes.

use l4kde_core::math::angle_diff;
use l4kde_core::prelude::*;
use l4kde_core::select::TreeOf;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::f32::consts::PI;
use std::path::Path;

/// A piece of a robot's body in the plane.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A disc.
    Disc {
        /// Centre.
        center: [f32; 2],
        /// Radius, m.
        radius: f32,
    },
    /// A closed polygon (a body rectangle's corners).
    Polygon(Vec<[f32; 2]>),
    /// A thick polyline (the pendulum's links).
    Links {
        /// The joints, in order.
        points: Vec<[f32; 2]>,
        /// Half thickness, m.
        radius: f32,
    },
}

/// A goal region as drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GoalShape {
    /// A disc (centre, radius).
    Disc([f32; 2], f32),
    /// Everything above an altitude (the pendulum's tip line).
    Above(f32),
}

/// What a picture needs to know about a system: where it is in the plane,
/// what its body looks like, and what its goal region looks like.
pub trait Planar: System {
    /// The point whose path is traced in the plane (the car's and the
    /// tractor's reference point, the pendulum's tip).
    fn position(&self, x: &Self::State) -> [f32; 2];
    /// The body at state `x`.
    fn body(&self, x: &Self::State) -> Vec<Shape>;
    /// The goal region, if it can be drawn.
    fn goal_shape(&self, goal: &Self::Goal) -> Option<GoalShape>;
    /// Bodies along the solution are drawn every this many metres of
    /// [`Planar::position`]; `None`: at [`BODY_INSTANTS`] instants evenly
    /// spaced in time.
    fn body_spacing(&self) -> Option<f32>;
    /// Joint-space coordinates for a second panel (the pendulum's
    /// `(θ1, θ2)`); `None`: no second panel, the tree is drawn in the plane.
    fn joint_space(&self, _x: &Self::State) -> Option<[f32; 2]> {
        None
    }
}

/// Bodies drawn along a solution when a system gives no spacing.
pub const BODY_INSTANTS: usize = 8;

impl Planar for DubinsCar {
    fn position(&self, x: &[f32; 3]) -> [f32; 2] {
        [x[0], x[1]]
    }
    fn body(&self, x: &[f32; 3]) -> Vec<Shape> {
        vec![Shape::Disc {
            center: [x[0], x[1]],
            radius: self.params().car_radius,
        }]
    }
    fn goal_shape(&self, goal: &PositionGoal) -> Option<GoalShape> {
        Some(GoalShape::Disc(goal.center, goal.radius))
    }
    fn body_spacing(&self) -> Option<f32> {
        Some((2.5 * self.params().car_radius).max(0.4))
    }
}

impl Planar for Trailer {
    fn position(&self, x: &[f32; 4]) -> [f32; 2] {
        [x[0], x[1]]
    }
    fn body(&self, x: &[f32; 4]) -> Vec<Shape> {
        self.bodies(x)
            .iter()
            .map(|r| Shape::Polygon(r.corners().to_vec()))
            .collect()
    }
    fn goal_shape(&self, goal: &PositionGoal) -> Option<GoalShape> {
        Some(GoalShape::Disc(goal.center, goal.radius))
    }
    fn body_spacing(&self) -> Option<f32> {
        let p = self.params();
        Some(0.75 * (p.tractor_length + p.trailer_length))
    }
}

impl Planar for DoublePendulum {
    fn position(&self, x: &[f32; 4]) -> [f32; 2] {
        self.tip(x)
    }
    fn body(&self, x: &[f32; 4]) -> Vec<Shape> {
        vec![Shape::Links {
            points: self.link_segments(x).to_vec(),
            radius: self.params().link_radius,
        }]
    }
    fn goal_shape(&self, goal: &PendulumGoal) -> Option<GoalShape> {
        Some(GoalShape::Above(goal.tip_height))
    }
    fn body_spacing(&self) -> Option<f32> {
        None
    }
    fn joint_space(&self, x: &[f32; 4]) -> Option<[f32; 2]> {
        Some([x[0], x[2]])
    }
}

/// Polylines stored back to back: line `i` is
/// `points[starts[i]..starts[i + 1]]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polylines {
    /// Every point.
    pub points: Vec<[f32; 2]>,
    /// Start index of each line in `points`, plus a final end index.
    pub starts: Vec<usize>,
}

impl Polylines {
    /// Adds a line.
    fn push(&mut self, line: impl IntoIterator<Item = [f32; 2]>) {
        if self.starts.is_empty() {
            self.starts.push(0);
        }
        self.points.extend(line);
        self.starts.push(self.points.len());
    }

    /// Adds a line of joint-space points, cut into pieces wherever an
    /// angle wraps around.
    fn push_wrapped(&mut self, line: &[[f32; 2]]) {
        let mut from = 0;
        for i in 1..=line.len() {
            let cut = i == line.len()
                || (0..2).any(|k| {
                    (line[i][k] - line[i - 1][k]).abs()
                        > angle_diff(line[i][k], line[i - 1][k]).abs() + 1e-3
                });
            if cut {
                self.push(line[from..i].iter().copied());
                from = i;
            }
        }
    }

    /// Number of lines.
    pub fn len(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// `true` when there is no line.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Line `i`.
    pub fn line(&self, i: usize) -> &[[f32; 2]] {
        match (self.starts.get(i), self.starts.get(i + 1)) {
            (Some(&a), Some(&b)) => self.points.get(a..b).unwrap_or(&[]),
            _ => &[],
        }
    }
}

/// The joint-space panel: the tree and the solution in `(θ1, θ2)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointPanel {
    /// Tree edges.
    pub edges: Polylines,
    /// The solution.
    pub path: Polylines,
    /// The start.
    pub start: [f32; 2],
}

/// A run reduced to plane geometry, ready to draw.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Picture {
    /// Lower-left corner of the world.
    pub min: [f32; 2],
    /// Upper-right corner of the world.
    pub max: [f32; 2],
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The goal region.
    pub goal: Option<GoalShape>,
    /// The start's traced point.
    pub start: [f32; 2],
    /// The body at the start.
    pub start_body: Vec<Shape>,
    /// Tree edges in the plane (empty when a joint panel shows the tree).
    pub edges: Polylines,
    /// The solution's traced point, one per integration step (empty when unsolved).
    pub path: Vec<[f32; 2]>,
    /// The body at instants along the solution, in order.
    pub bodies: Vec<Vec<Shape>>,
    /// The second panel, for systems with a joint space.
    pub joint: Option<JointPanel>,
}

/// The states visited when holding `control` for `duration` from `from`,
/// one per integration step, `from` included.
pub fn resimulate<S: System>(
    system: &S,
    propagation: &Propagation,
    from: &S::State,
    control: &S::Control,
    duration: f32,
) -> Vec<S::State> {
    let steps = (duration / propagation.step).round().max(0.0) as usize;
    let mut out = Vec::with_capacity(steps + 1);
    let mut x = *from;
    out.push(x);
    for _ in 0..steps {
        x = system.step(&x, control, propagation.step);
        system.normalize(&mut x);
        out.push(x);
    }
    out
}

impl Picture {
    /// The geometry of `tree` grown on `problem`, with the path to `solution`.
    pub fn new<S: Planar>(
        problem: &Problem<'_, S>,
        tree: &TreeOf<'_, S>,
        solution: Option<NodeId>,
    ) -> Picture {
        let sys = problem.system();
        let world = problem.world();
        let prop = problem.propagation();
        let start = *problem.start();
        let mut joint = sys.joint_space(&start).map(|q| JointPanel {
            start: q,
            ..JointPanel::default()
        });
        let mut pic = Picture {
            min: world.min(),
            max: world.max(),
            obstacles: world.obstacles().to_vec(),
            goal: sys.goal_shape(problem.goal()),
            start: sys.position(&start),
            start_body: sys.body(&start),
            ..Picture::default()
        };
        for (_, node) in tree.iter() {
            let Some(parent) = node.parent().and_then(|p| tree.get(p)) else {
                continue;
            };
            let states = resimulate(sys, prop, &parent.state, &node.control, node.duration);
            match &mut joint {
                Some(panel) => {
                    let q: Vec<[f32; 2]> =
                        states.iter().filter_map(|x| sys.joint_space(x)).collect();
                    panel.edges.push_wrapped(&q);
                }
                None => pic.edges.push(states.iter().map(|x| sys.position(x))),
            }
        }

        if let Some(goal) = solution {
            let mut chain: Vec<NodeId> = tree.ancestors(goal).collect();
            chain.reverse();
            let mut states = vec![start];
            for pair in chain.windows(2) {
                if let (Some(a), Some(b)) = (tree.get(pair[0]), tree.get(pair[1])) {
                    let seg = resimulate(sys, prop, &a.state, &b.control, b.duration);
                    states.extend_from_slice(&seg[1..]);
                }
            }
            pic.path = states.iter().map(|x| sys.position(x)).collect();
            let picks = match sys.body_spacing() {
                Some(spacing) => spaced(&pic.path, spacing),
                None => instants(states.len(), BODY_INSTANTS),
            };
            pic.bodies = picks.iter().map(|&i| sys.body(&states[i])).collect();
            if let Some(panel) = &mut joint {
                let q: Vec<[f32; 2]> = states.iter().filter_map(|x| sys.joint_space(x)).collect();
                panel.path.push_wrapped(&q);
            }
        }
        pic.joint = joint;
        pic
    }

    /// Number of tree edges drawn (in the plane or in the joint panel).
    pub fn edge_count(&self) -> usize {
        match &self.joint {
            Some(panel) => panel.edges.len(),
            None => self.edges.len(),
        }
    }

    /// Writes the picture as SVG, `width` pixels wide.
    /// The file appears whole or not at all ([`crate::atomic`]).
    pub fn write_svg(&self, path: &Path, width: u32) -> Result<(), String> {
        let size = self.size(width);
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            self.draw(&root, size).map_err(|e| e.to_string())?;
            root.present()
                .map_err(|e| format!("cannot draw {}: {e}", path.display()))?;
        }
        crate::atomic::write(path, text)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    /// Writes the picture as PNG, `width` pixels wide.
    /// The file appears whole or not at all ([`crate::atomic`]).
    pub fn write_png(&self, path: &Path, width: u32) -> Result<(), String> {
        let size = self.size(width);
        crate::atomic::write_with(path, |tmp| {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            self.draw(&root, size)
                .map_err(|e| anyhow::anyhow!("drawing failed: {e}"))?;
            root.present()
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
        })
        .map_err(|e| format!("{e:#}"))
    }

    /// Pixel size for a given width, keeping the world's aspect ratio (a
    /// joint panel takes the right half, the world the left).
    fn size(&self, width: u32) -> (u32, u32) {
        let w = (self.max[0] - self.min[0]).max(f32::MIN_POSITIVE);
        let h = (self.max[1] - self.min[1]).max(f32::MIN_POSITIVE);
        let width = width.clamp(64, 8192);
        let panel = if self.joint.is_some() {
            width / 2
        } else {
            width
        };
        let height = ((panel as f32 - 2.0 * MARGIN) * h / w + 2.0 * MARGIN).clamp(64.0, 8192.0);
        (width, height as u32)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        size: (u32, u32),
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        match &self.joint {
            Some(panel) => {
                let half = size.0 / 2;
                let (left, right) = root.split_horizontally(half);
                self.draw_world(&left, (half, size.1))?;
                panel.draw(&right, (size.0 - half, size.1))
            }
            None => self.draw_world(root, size),
        }
    }

    fn draw_world<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        size: (u32, u32),
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let map = PixelMap::new(self.min, self.max, size);

        // The world's bounds.
        root.draw(&Rectangle::new(
            [
                map.px(self.min[0], self.max[1]),
                map.px(self.max[0], self.min[1]),
            ],
            BLACK.stroke_width(2),
        ))?;

        // The goal region under everything else.
        let green = RGBColor(40, 170, 60);
        match self.goal {
            Some(GoalShape::Disc(c, r)) => {
                let centre = map.px(c[0], c[1]);
                root.draw(&Circle::new(centre, map.len(r), green.mix(0.3).filled()))?;
                root.draw(&Circle::new(centre, map.len(r), green.stroke_width(2)))?;
            }
            Some(GoalShape::Above(y)) => {
                let y = y.clamp(self.min[1], self.max[1]);
                root.draw(&Rectangle::new(
                    [map.px(self.min[0], self.max[1]), map.px(self.max[0], y)],
                    green.mix(0.15).filled(),
                ))?;
                root.draw(&PathElement::new(
                    vec![map.px(self.min[0], y), map.px(self.max[0], y)],
                    green.stroke_width(2),
                ))?;
            }
            None => {}
        }

        // The tree.
        draw_lines(root, &map, &self.edges, TREE_GREY.stroke_width(1))?;

        // Obstacles on top of the tree, so edges never seem to cross them.
        let fill = RGBColor(70, 70, 80).filled();
        for o in &self.obstacles {
            match *o {
                Obstacle::Circle { center, radius } => {
                    root.draw(&Circle::new(
                        map.px(center[0], center[1]),
                        map.len(radius),
                        fill,
                    ))?;
                }
                Obstacle::Rect { min, max } => {
                    root.draw(&Rectangle::new(
                        [map.px(min[0], max[1]), map.px(max[0], min[1])],
                        fill,
                    ))?;
                }
            }
        }

        // The body along the solution (later instants darker), then the
        // solution itself.
        let n = self.bodies.len().max(1) as f64;
        for (i, body) in self.bodies.iter().enumerate() {
            let shade = 0.35 + 0.5 * (i + 1) as f64 / n;
            draw_body(root, &map, body, RED_PATH.mix(shade))?;
        }
        let mut pts = Vec::new();
        map.polyline(&self.path, &mut pts);
        if pts.len() >= 2 {
            root.draw(&PathElement::new(pts, RED_PATH.stroke_width(3)))?;
        }

        // The start.
        let blue = RGBColor(30, 80, 200);
        draw_body(root, &map, &self.start_body, blue.mix(0.9))?;
        let start = map.px(self.start[0], self.start[1]);
        root.draw(&Circle::new(start, 4, blue.filled()))?;
        Ok(())
    }
}

impl JointPanel {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        size: (u32, u32),
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let map = PixelMap::new([-PI, -PI], [PI, PI], size);
        root.draw(&Rectangle::new(
            [map.px(-PI, PI), map.px(PI, -PI)],
            BLACK.stroke_width(2),
        ))?;
        // Axes through θ = 0 (hanging down).
        let axis = RGBColor(200, 200, 220).stroke_width(1);
        root.draw(&PathElement::new(
            vec![map.px(-PI, 0.0), map.px(PI, 0.0)],
            axis,
        ))?;
        root.draw(&PathElement::new(
            vec![map.px(0.0, -PI), map.px(0.0, PI)],
            axis,
        ))?;
        draw_lines(root, &map, &self.edges, TREE_GREY.stroke_width(1))?;
        draw_lines(root, &map, &self.path, RED_PATH.stroke_width(3))?;
        let blue = RGBColor(30, 80, 200);
        root.draw(&Circle::new(
            map.px(self.start[0], self.start[1]),
            5,
            blue.filled(),
        ))?;
        Ok(())
    }
}

/// The solution's colour.
const RED_PATH: RGBColor = RGBColor(215, 25, 30);
/// The tree's colour.
const TREE_GREY: RGBColor = RGBColor(165, 165, 165);

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &PixelMap,
    lines: &Polylines,
    style: ShapeStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut pts = Vec::new();
    for i in 0..lines.len() {
        map.polyline(lines.line(i), &mut pts);
        if pts.len() >= 2 {
            root.draw(&PathElement::new(std::mem::take(&mut pts), style))?;
        }
    }
    Ok(())
}

fn draw_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &PixelMap,
    body: &[Shape],
    colour: RGBAColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut pts = Vec::new();
    for shape in body {
        match shape {
            Shape::Disc { center, radius } => {
                root.draw(&Circle::new(
                    map.px(center[0], center[1]),
                    map.len(*radius).max(2),
                    colour.stroke_width(1),
                ))?;
            }
            Shape::Polygon(corners) => {
                map.polyline(corners, &mut pts);
                if let Some(&first) = pts.first() {
                    pts.push(first);
                }
                root.draw(&PathElement::new(
                    std::mem::take(&mut pts),
                    colour.stroke_width(1),
                ))?;
            }
            Shape::Links { points, radius } => {
                map.polyline(points, &mut pts);
                let width = (2 * map.len(*radius)).max(2) as u32;
                for &p in &pts {
                    root.draw(&Circle::new(p, width.max(3) as i32, colour.filled()))?;
                }
                root.draw(&PathElement::new(
                    std::mem::take(&mut pts),
                    colour.stroke_width(width),
                ))?;
            }
        }
    }
    Ok(())
}

/// Margin around the world, in pixels.
const MARGIN: f32 = 10.0;

/// World → pixel mapping (y up in the world, down in the picture).
struct PixelMap {
    min: [f32; 2],
    max_y: f32,
    scale: f32,
}

impl PixelMap {
    fn new(min: [f32; 2], max: [f32; 2], size: (u32, u32)) -> PixelMap {
        let w = (max[0] - min[0]).max(f32::MIN_POSITIVE);
        let h = (max[1] - min[1]).max(f32::MIN_POSITIVE);
        let sx = (size.0 as f32 - 2.0 * MARGIN) / w;
        let sy = (size.1 as f32 - 2.0 * MARGIN) / h;
        PixelMap {
            min,
            max_y: max[1],
            scale: sx.min(sy).max(f32::MIN_POSITIVE),
        }
    }

    fn px(&self, x: f32, y: f32) -> (i32, i32) {
        (
            (MARGIN + (x - self.min[0]) * self.scale).round() as i32,
            (MARGIN + (self.max_y - y) * self.scale).round() as i32,
        )
    }

    fn len(&self, l: f32) -> i32 {
        (l * self.scale).round() as i32
    }

    /// `points` in pixels into `out`, without consecutive repeats.
    fn polyline(&self, points: &[[f32; 2]], out: &mut Vec<(i32, i32)>) {
        out.clear();
        for p in points {
            let q = self.px(p[0], p[1]);
            if out.last() != Some(&q) {
                out.push(q);
            }
        }
    }
}

/// Indices of points along `path` spaced by about `spacing` of travel,
/// first and last included.
fn spaced(path: &[[f32; 2]], spacing: f32) -> Vec<usize> {
    if path.is_empty() {
        return Vec::new();
    }
    let spacing = spacing.max(1e-3);
    let mut out = vec![0];
    let mut travelled = 0.0;
    for (i, w) in path.windows(2).enumerate() {
        travelled += ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        if travelled >= spacing {
            out.push(i + 1);
            travelled = 0.0;
        }
    }
    if out.last() != Some(&(path.len() - 1)) {
        out.push(path.len() - 1);
    }
    out
}

/// `count` indices spread evenly over `0..len`, first and last included.
fn instants(len: usize, count: usize) -> Vec<usize> {
    match (len, count) {
        (0, _) | (_, 0) => Vec::new(),
        (1, _) | (_, 1) => vec![len - 1],
        _ => {
            let mut out: Vec<usize> = (0..count).map(|k| k * (len - 1) / (count - 1)).collect();
            out.dedup();
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resimulation_matches_the_tree() {
        let car = DubinsCar::default();
        let prop = Propagation::default();
        let from = [1.0, 1.0, 0.3];
        let u = [0.8, 0.4];
        let states = resimulate(&car, &prop, &from, &u, 1.2);
        assert_eq!(states.len(), 13);
        let mut x = from;
        for _ in 0..12 {
            x = car.step(&x, &u, 0.1);
        }
        assert_eq!(states[12], x);
    }

    #[test]
    fn bodies_are_spaced_along_the_path_or_in_time() {
        let path: Vec<[f32; 2]> = (0..=100).map(|i| [i as f32 * 0.1, 0.0]).collect();
        let f = spaced(&path, 0.5);
        assert_eq!(f.first(), Some(&0));
        assert_eq!(f.last(), Some(&100));
        assert!(f.len() >= 19 && f.len() <= 22, "{}", f.len());
        assert!(spaced(&[], 0.5).is_empty());
        assert_eq!(instants(101, 5), vec![0, 25, 50, 75, 100]);
        assert_eq!(instants(3, 8), vec![0, 1, 2]);
        assert!(instants(0, 8).is_empty());
    }

    #[test]
    fn joint_space_lines_are_cut_where_an_angle_wraps() {
        let mut lines = Polylines::default();
        lines.push_wrapped(&[[3.0, 0.0], [3.1, 0.0], [-3.1, 0.0], [-3.0, 0.1]]);
        assert_eq!(lines.len(), 2);
        assert_eq!(lines.line(0), &[[3.0, 0.0], [3.1, 0.0]]);
        assert_eq!(lines.line(1), &[[-3.1, 0.0], [-3.0, 0.1]]);
    }

    #[test]
    fn pixels_dedupe_and_flip_y() {
        let m = PixelMap::new([0.0, 0.0], [10.0, 10.0], (120, 120));
        assert_eq!(m.px(0.0, 0.0), (10, 110));
        assert_eq!(m.px(10.0, 10.0), (110, 10));
        let mut out = Vec::new();
        m.polyline(&[[0.0, 0.0], [0.01, 0.0], [5.0, 5.0]], &mut out);
        assert_eq!(out, vec![(10, 110), (60, 60)]);
    }
}
