//! Placement of a trajectory map's in-map labels (snapshot times, the closest approach): each
//! goes where its box covers the least of the discs, obstacles, lines and labels around it.

use plotters::prelude::*;

use super::map::{
    drawn_closest, drawn_movers, drawn_paths, finite_point, robot_radius_ok, snapshot_movers, snapshot_robot,
    MapChart, PathStyle, Shape, TrajectoryPlot,
};
use super::{finite, font, format_tick, CLOSEST_TEXT_RED, MAP_LABEL_FONT, SNAPSHOT_TEXT};

/// An axis-aligned box in backend pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PxBox {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl PxBox {
    /// The box with centre `c` and half extents `half`.
    fn centred(c: (f64, f64), half: (f64, f64)) -> Self {
        Self { x0: c.0 - half.0, y0: c.1 - half.1, x1: c.0 + half.0, y1: c.1 + half.1 }
    }

    fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }

    /// Area shared with `other`.
    fn overlap(&self, other: &Self) -> f64 {
        let w = self.x1.min(other.x1) - self.x0.max(other.x0);
        let h = self.y1.min(other.y1) - self.y0.max(other.y0);
        w.max(0.0) * h.max(0.0)
    }

    fn contains(&self, p: (f64, f64)) -> bool {
        (self.x0..=self.x1).contains(&p.0) && (self.y0..=self.y1).contains(&p.1)
    }
}

/// A filled region in-map labels should avoid, in backend pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Blob {
    /// A disc with centre `c` and radius `r`.
    Disc { c: (f64, f64), r: f64 },
    /// A box.
    Box(PxBox),
}

impl Blob {
    /// Area of the blob inside `b` (for discs estimated on a 2-pixel grid).
    fn overlap(&self, b: &PxBox) -> f64 {
        const STEP: f64 = 2.0;
        match *self {
            Blob::Box(p) => p.overlap(b),
            Blob::Disc { c, r } => {
                let clip = PxBox {
                    x0: b.x0.max(c.0 - r),
                    y0: b.y0.max(c.1 - r),
                    x1: b.x1.min(c.0 + r),
                    y1: b.y1.min(c.1 + r),
                };
                if clip.area() <= 0.0 {
                    return 0.0;
                }
                let (nx, ny) = (
                    ((clip.x1 - clip.x0) / STEP).ceil() as usize,
                    ((clip.y1 - clip.y0) / STEP).ceil() as usize,
                );
                let inside = (0..nx)
                    .flat_map(|i| (0..ny).map(move |j| (i, j)))
                    .filter(|&(i, j)| {
                        let x = clip.x0 + (i as f64 + 0.5) * STEP;
                        let y = clip.y0 + (j as f64 + 0.5) * STEP;
                        crate::num::hypot(x - c.0, y - c.1) <= r
                    })
                    .count();
                inside as f64 * STEP * STEP
            }
        }
    }
}

/// What in-map labels should avoid, in backend pixels, and the labels placed so far.
struct LabelScene {
    /// The plotting area; label area outside it is penalised.
    bounds: PxBox,
    /// Discs and obstacles.
    blobs: Vec<Blob>,
    /// Points along lines (paths, tracks), at most a few pixels apart.
    points: Vec<(f64, f64)>,
    /// Boxes of the labels placed so far.
    placed: Vec<PxBox>,
}

impl LabelScene {
    /// How badly a label box at `b` would cover things (0 = nothing).
    fn cost(&self, b: &PxBox) -> f64 {
        let labels: f64 = self.placed.iter().map(|p| p.overlap(b)).sum();
        let blobs: f64 = self.blobs.iter().map(|p| p.overlap(b)).sum();
        let points = self.points.iter().filter(|&&p| b.contains(p)).count() as f64;
        let outside = b.area() - b.overlap(&self.bounds);
        10.0 * labels + 3.0 * blobs + 30.0 * points + 50.0 * outside
    }

    /// Picks the cheapest box centre among `candidates` (earlier ones win near-ties), records
    /// the box as placed and returns its centre.
    fn place(&mut self, candidates: &[(f64, f64)], half: (f64, f64)) -> (f64, f64) {
        let mut best: Option<(f64, (f64, f64))> = None;
        for (rank, &c) in candidates.iter().enumerate() {
            let cost = self.cost(&PxBox::centred(c, half)) + rank as f64;
            if best.is_none_or(|(b, _)| cost < b) {
                best = Some((cost, c));
            }
        }
        let centre = best.map_or(candidates.first().copied().unwrap_or_default(), |b| b.1);
        self.placed.push(PxBox::centred(centre, half));
        centre
    }
}

/// Backend pixel position of a data point, as floats.
fn px<DB: DrawingBackend>(chart: &MapChart<'_, DB>, p: (f64, f64)) -> (f64, f64) {
    let (x, y) = chart.backend_coord(&p);
    (f64::from(x), f64::from(y))
}

/// Appends the pixel polyline through `pts` to `out`, subdivided so points are at most 4 px
/// apart.
fn push_dense_line(out: &mut Vec<(f64, f64)>, pts: &[(f64, f64)]) {
    const STEP: f64 = 4.0;
    if let Some(&first) = pts.first() {
        out.push(first);
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = (crate::num::hypot(b.0 - a.0, b.1 - a.1) / STEP).ceil().clamp(1.0, 10_000.0) as usize;
        out.extend((1..=n).map(|k| {
            let t = k as f64 / n as f64;
            (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
        }));
    }
}

/// Everything labels should keep clear of: discs of snapshots, goal, start and closest approach,
/// static obstacles, and the lines of robot paths, mover tracks and the closest approach.
fn label_scene<DB: DrawingBackend>(chart: &MapChart<'_, DB>, plot: &TrajectoryPlot) -> LabelScene {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let bounds = PxBox {
        x0: f64::from(xr.start),
        y0: f64::from(yr.start),
        x1: f64::from(xr.end),
        y1: f64::from(yr.end),
    };
    let px_per_m = (bounds.x1 - bounds.x0) / plot.width;
    let disc = |c: (f64, f64), r: f64| Blob::Disc { c: px(chart, c), r: r * px_per_m };
    let robot_r = if robot_radius_ok(plot) { plot.robot_radius } else { 0.05 };
    let mut blobs = Vec::new();
    for s in &plot.snapshots {
        if let Some(r) = snapshot_robot(s) {
            blobs.push(disc(r, robot_r));
        }
        blobs.extend(snapshot_movers(plot, s).map(|(c, r)| disc(c, r)));
    }
    if let Some((a, b)) = drawn_closest(plot) {
        for p in [a, b] {
            blobs.push(Blob::Disc { c: px(chart, p), r: 5.0 });
        }
    }
    if let Some(t) = finite_point(plot.target) {
        blobs.push(disc(t, plot.goal_radius.max(0.0)));
    }
    if let Some(s) = finite_point(plot.start) {
        blobs.push(disc(s, robot_r));
    }
    for shape in &plot.obstacles {
        match *shape {
            Shape::Circle { x, y, r } if [x, y, r].iter().all(|v| v.is_finite()) => {
                blobs.push(disc((x, y), r.max(0.0)));
            }
            Shape::Rect { x0, y0, x1, y1 } if [x0, y0, x1, y1].iter().all(|v| v.is_finite()) => {
                let (a, b) = (px(chart, (x0, y0)), px(chart, (x1, y1)));
                blobs.push(Blob::Box(PxBox {
                    x0: a.0.min(b.0),
                    y0: a.1.min(b.1),
                    x1: a.0.max(b.0),
                    y1: a.1.max(b.1),
                }));
            }
            _ => {}
        }
    }
    let mut points = Vec::new();
    for style in [PathStyle::Early, PathStyle::Learned] {
        for (_, _, pts) in drawn_paths(plot, style) {
            let line: Vec<(f64, f64)> = pts.iter().map(|&p| px(chart, p)).collect();
            push_dense_line(&mut points, &line);
        }
    }
    for (_, pts) in drawn_movers(plot) {
        let line: Vec<(f64, f64)> = pts.iter().map(|&p| px(chart, p)).collect();
        push_dense_line(&mut points, &line);
    }
    if let Some((a, b)) = drawn_closest(plot) {
        push_dense_line(&mut points, &[px(chart, a), px(chart, b)]);
    }
    LabelScene { bounds, blobs, points, placed: Vec::new() }
}

/// A text label to draw at a pixel offset from a data point, on a translucent white box.
pub(super) struct MapLabel {
    pub(super) anchor: (f64, f64),
    /// Centre of the text relative to the anchor, in pixels.
    pub(super) offset: (i32, i32),
    pub(super) text: String,
    pub(super) colour: RGBColor,
    /// Half extents of the text's box including its padding, in pixels.
    pub(super) half: (i32, i32),
}

/// Padding around an in-map label's text, in pixels.
const LABEL_PAD: (i32, i32) = (3, 2);

/// Half extents (with padding) of the box around `text` in the in-map label font.
fn label_half(text: &str) -> Result<(i32, i32), String> {
    let (w, h) = font(MAP_LABEL_FONT).box_size(text).map_err(|e| format!("measuring label {text:?}: {e}"))?;
    Ok(((w as i32 + 1) / 2 + LABEL_PAD.0, (h as i32 + 1) / 2 + LABEL_PAD.1))
}

/// Places the in-map labels where they cover the least: the closest approach's first (beside
/// the line's midpoint), then the snapshot times (alternately preferring above and below the
/// robot disc).
pub(super) fn place_map_labels<DB: DrawingBackend>(
    chart: &MapChart<'_, DB>,
    plot: &TrajectoryPlot,
    px_per_m: f64,
) -> Result<Vec<MapLabel>, String> {
    let robot_r = if robot_radius_ok(plot) { plot.robot_radius } else { 0.0 };
    let mut labels = Vec::new();
    if plot.closest.is_none() && plot.snapshots.is_empty() {
        return Ok(labels);
    }
    let mut scene = label_scene(chart, plot);
    // Clearance between a label's box and what it labels, in pixels.
    let gap = 5.0;
    if let (Some((a, b)), Some(c)) = (drawn_closest(plot), plot.closest.as_ref()) {
        if c.gap.is_finite() {
            let text = format!("closest: {:.2} m", c.gap);
            let half = label_half(&text)?;
            let (pa, pb) = (px(chart, a), px(chart, b));
            let mid = (0.5 * (pa.0 + pb.0), 0.5 * (pa.1 + pb.1));
            let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
            let len = crate::num::hypot(dx, dy);
            let (nx, ny) = if len > 0.0 { (-dy / len, dx / len) } else { (0.0, -1.0) };
            let (hx, hy) = (f64::from(half.0), f64::from(half.1));
            let reach = gap + nx.abs() * hx + ny.abs() * hy;
            // Beside the midpoint on either side, else shifted along the line or further out.
            let mut candidates = Vec::new();
            for (along, out) in [(0.0, 0.0), (0.3, 0.0), (-0.3, 0.0), (0.0, 12.0), (0.3, 12.0)] {
                let c = (mid.0 + along * dx, mid.1 + along * dy);
                for side in [1.0, -1.0] {
                    let d = side * (reach + out);
                    candidates.push((c.0 + d * nx, c.1 + d * ny));
                }
            }
            let centre = scene.place(&candidates, (hx, hy));
            labels.push(MapLabel {
                anchor: a,
                offset: ((centre.0 - pa.0).round() as i32, (centre.1 - pa.1).round() as i32),
                text,
                colour: CLOSEST_TEXT_RED,
                half,
            });
        }
    }
    let r_px = robot_r * px_per_m;
    let timed = plot.snapshots.iter().filter_map(|s| Some((snapshot_robot(s)?, finite(s.time)?)));
    for (i, (r, time)) in timed.enumerate() {
        let text = format!("t={} s", format_tick(time));
        let half = label_half(&text)?;
        let (hx, hy) = (f64::from(half.0), f64::from(half.1));
        let c = px(chart, r);
        let (ax, ay) = (r_px + gap + hx, r_px + gap + hy);
        let (dx, dy) = (0.72 * r_px + gap + hx, 0.72 * r_px + gap + hy);
        let above = (c.0, c.1 - ay);
        let below = (c.0, c.1 + ay);
        let (first, second) = if i % 2 == 0 { (above, below) } else { (below, above) };
        let candidates = [
            first,
            second,
            (c.0 + ax, c.1),
            (c.0 - ax, c.1),
            (c.0 + dx, c.1 - dy),
            (c.0 + dx, c.1 + dy),
            (c.0 - dx, c.1 - dy),
            (c.0 - dx, c.1 + dy),
        ];
        let centre = scene.place(&candidates, (hx, hy));
        labels.push(MapLabel {
            anchor: r,
            offset: ((centre.0 - c.0).round() as i32, (centre.1 - c.1).round() as i32),
            text,
            colour: SNAPSHOT_TEXT,
            half,
        });
    }
    Ok(labels)
}
