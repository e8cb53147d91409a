//! A trajectory map: the arena at equal axis scale with obstacles, start, goal and robot paths,
//! and, for a dynamic scene, the movers' tracks, snapshots and the closest approach.

use std::f64::consts::PI;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::heat::HeatRect;
use super::labels::place_map_labels;
use super::legend::{Glyph, LegendLayout};
use super::{
    ensure_font, font, format_tick, house_axes, render_both, white_with_title, Figure, PlotError,
    COLLISION_RED, EARLY_COLOURS, FAINT_GREY, GOAL_GREEN, LEARNED_BLUE, LINK_GREY, MAP_LABEL_FONT,
    MOVER_FILL_ALPHA, MOVER_PURPLE, OBSTACLE_GREY, TIMEOUT_GREY,
};

/// A static obstacle in arena coordinates (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Disc with centre `(x, y)` and radius `r`.
    Circle {
        /// Centre x.
        x: f64,
        /// Centre y.
        y: f64,
        /// Radius.
        r: f64,
    },
    /// Axis-aligned rectangle with corners `(x0, y0)` and `(x1, y1)`.
    Rect {
        /// First corner x.
        x0: f64,
        /// First corner y.
        y0: f64,
        /// Opposite corner x.
        x1: f64,
        /// Opposite corner y.
        y1: f64,
    },
}

/// How a path is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathStyle {
    /// An early-training path: dashed orange.
    Early,
    /// The learned (final greedy) path: bold blue, drawn on top.
    Learned,
    /// Background paths (e.g. final greedy paths of all other seeds): thin light grey.
    Faint,
}

/// How an episode ended; decides the marker at a path's last point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathEnd {
    /// Reached the goal: no extra marker.
    Goal,
    /// Hit an obstacle or wall: red cross.
    Collision,
    /// Ran out of steps: small grey square.
    Timeout,
}

/// One robot trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct PathLine {
    /// Legend text; `None` gives no legend entry.
    pub label: Option<String>,
    /// Positions in arena coordinates (metres); non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub style: PathStyle,
    /// Outcome, marked at the last point.
    pub end: PathEnd,
}

/// A map of the arena with obstacles, start, goal and robot paths (equal axis scale).
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryPlot {
    /// Title drawn above the map.
    pub title: String,
    /// Arena width in metres (x spans `0..width`).
    pub width: f64,
    /// Arena height in metres (y spans `0..height`).
    pub height: f64,
    /// Static obstacles, drawn filled grey.
    pub obstacles: Vec<Shape>,
    /// Robot start position.
    pub start: (f64, f64),
    /// Robot start heading in radians (counter-clockwise from +x); drawn as a short arrow.
    pub start_heading: f64,
    /// Goal centre.
    pub target: (f64, f64),
    /// Goal radius (the green disc).
    pub goal_radius: f64,
    /// Paths; drawn Faint first, then Early, then Learned on top.
    pub paths: Vec<PathLine>,
    /// Robot radius; its outline is drawn at the start and at the end of each Learned path, and
    /// at every snapshot.
    pub robot_radius: f64,
    /// Paths of moving obstacles over the shown episode.
    pub movers: Vec<MoverTrack>,
    /// Time-stamped snapshots of the robot and every mover (index i of `Snapshot::movers` is
    /// `movers[i]`).
    pub snapshots: Vec<Snapshot>,
    /// The closest approach between the robot and a mover, marked with its distance.
    pub closest: Option<ClosestApproach>,
}

/// The path of one moving obstacle (a disc), drawn as a purple dash-dot line with an arrowhead
/// at its last point showing the direction of motion.
#[derive(Debug, Clone, PartialEq)]
pub struct MoverTrack {
    /// Legend text; `None` gives the entry "moving obstacle", an empty label gives no entry.
    pub label: Option<String>,
    /// Centre positions in arena coordinates (metres), in time order; non-finite points are
    /// skipped.
    pub points: Vec<(f64, f64)>,
    /// Disc radius, used for the mover's discs in [`Snapshot`]s.
    pub radius: f64,
}

/// The robot and every mover at one instant: the robot's disc outline (blue), each mover's disc
/// (translucent purple) and a time label near the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time in seconds since the episode start, shown as `t=12.5 s` (no label if non-finite).
    pub time: f64,
    /// Robot centre.
    pub robot: (f64, f64),
    /// Mover centres; entry i belongs to [`TrajectoryPlot::movers`]`[i]` (entries without a
    /// track, or with a non-finite or non-positive radius, are not drawn).
    pub movers: Vec<(f64, f64)>,
}

/// The closest approach between the robot and a mover: a thin red line between the two centres,
/// labelled with the gap.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosestApproach {
    /// Robot centre at the closest approach.
    pub robot: (f64, f64),
    /// Mover centre at the closest approach.
    pub mover: (f64, f64),
    /// The distance shown in the label (metres, two decimals: `closest: 0.42 m`; no label if
    /// non-finite).
    pub gap: f64,
}

/// Longest side of the plotting area in pixels.
const MAP_PX: f64 = 760.0;

/// Margins, axis-label areas and text sizes around one map's plotting area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct MapStyle {
    pub(super) margin_left: u32,
    pub(super) margin_right: u32,
    pub(super) margin_top: u32,
    pub(super) y_label_area: u32,
    pub(super) x_label_area: u32,
    pub(super) tick_font: f64,
    pub(super) axis_font: f64,
}

/// The style of a single map ([`draw_trajectory`]).
const FULL_MAP: MapStyle = MapStyle {
    margin_left: 12,
    margin_right: 30,
    margin_top: 6,
    y_label_area: 72,
    x_label_area: 58,
    tick_font: 16.0,
    axis_font: 19.0,
};

/// The more compact style of a panel in a grid of maps
/// ([`draw_trajectory_grid`](super::draw_trajectory_grid)).
pub(super) const PANEL_MAP: MapStyle = MapStyle {
    margin_left: 6,
    margin_right: 18,
    margin_top: 4,
    y_label_area: 52,
    x_label_area: 44,
    tick_font: 13.0,
    axis_font: 14.0,
};

/// Pixel geometry of one map's chart: the plotting area with its margins and axis labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ChartLayout {
    style: MapStyle,
    /// Size of the plotting area (the arena itself).
    plot_px: (u32, u32),
}

impl ChartLayout {
    /// The chart of `plot` at `px_per_m` pixels per metre; errors on an invalid arena size.
    pub(super) fn new(plot: &TrajectoryPlot, px_per_m: f64, style: MapStyle) -> Result<Self, String> {
        let (w, h) = arena_size(plot)?;
        let side = |m: f64| ((m * px_per_m).round() as u32).max(40);
        Ok(Self { style, plot_px: (side(w), side(h)) })
    }

    /// Width of the chart: margins, y-label area and plotting area.
    pub(super) fn width(&self) -> u32 {
        self.style.margin_left + self.style.y_label_area + self.plot_px.0 + self.style.margin_right
    }

    /// Height of the chart: top margin, plotting area and x-label area.
    pub(super) fn height(&self) -> u32 {
        self.style.margin_top + self.plot_px.1 + self.style.x_label_area
    }

    /// Horizontal centre of the plotting area, relative to the chart's left edge.
    pub(super) fn plot_centre_x(&self) -> u32 {
        self.style.margin_left + self.style.y_label_area + self.plot_px.0 / 2
    }
}

/// The arena's `(width, height)` if both are finite and positive.
pub(super) fn arena_size(plot: &TrajectoryPlot) -> Result<(f64, f64), String> {
    let (w, h) = (plot.width, plot.height);
    if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
        return Err(format!("trajectory plot: invalid arena size {w} x {h}"));
    }
    Ok((w, h))
}

/// Pixel layout of the trajectory figure, computed once and shared by both backends.
struct MapLayout {
    size: (u32, u32),
    title_h: u32,
    chart: ChartLayout,
    legend: LegendLayout,
}

pub(super) fn legend_entries(plot: &TrajectoryPlot) -> Vec<(Glyph, String)> {
    let mut entries: Vec<(Glyph, String)> = Vec::new();
    let mut push = |g: Glyph, t: &str| {
        if !entries.iter().any(|(eg, et)| *eg == g && et == t) {
            entries.push((g, t.to_string()));
        }
    };
    for style in [PathStyle::Learned, PathStyle::Early, PathStyle::Faint] {
        for (variant, p, _) in drawn_paths(plot, style) {
            if let Some(label) = p.label.as_deref().filter(|l| !l.is_empty()) {
                push(Glyph::Path(style, variant), label);
            }
        }
    }
    push(Glyph::Start, "start");
    push(Glyph::Goal, "goal");
    if !plot.obstacles.is_empty() {
        push(Glyph::Obstacle, "obstacle");
    }
    for (m, _) in drawn_movers(plot) {
        match m.label.as_deref() {
            None => push(Glyph::Mover, "moving obstacle"),
            Some("") => {}
            Some(label) => push(Glyph::Mover, label),
        }
    }
    if plot.snapshots.iter().any(|s| snapshot_drawn(plot, s)) {
        push(Glyph::Snapshot, "snapshot (robot / obstacle)");
    }
    if drawn_closest(plot).is_some() {
        push(Glyph::Closest, "closest approach");
    }
    let ends: Vec<PathEnd> = [PathStyle::Learned, PathStyle::Early, PathStyle::Faint]
        .into_iter()
        .flat_map(|style| drawn_paths(plot, style).map(|(_, p, _)| p.end))
        .collect();
    if ends.contains(&PathEnd::Collision) {
        push(Glyph::Collision, "collision");
    }
    if ends.contains(&PathEnd::Timeout) {
        push(Glyph::Timeout, "timeout");
    }
    entries
}

/// The paths of one style that have at least one finite point, numbered in order (the number
/// picks the colour of Early paths), with their finite points.
pub(super) fn drawn_paths(
    plot: &TrajectoryPlot,
    style: PathStyle,
) -> impl Iterator<Item = (usize, &PathLine, Vec<(f64, f64)>)> {
    plot.paths
        .iter()
        .filter(move |p| p.style == style)
        .map(|p| (p, finite_points(&p.points)))
        .filter(|(_, pts)| !pts.is_empty())
        .enumerate()
        .map(|(i, (p, pts))| (i, p, pts))
}

/// The mover tracks with at least one finite point, with their finite points.
pub(super) fn drawn_movers(plot: &TrajectoryPlot) -> impl Iterator<Item = (&MoverTrack, Vec<(f64, f64)>)> {
    plot.movers.iter().map(|m| (m, finite_points(&m.points))).filter(|(_, pts)| !pts.is_empty())
}

/// Whether the robot radius is usable for drawing discs.
pub(super) fn robot_radius_ok(plot: &TrajectoryPlot) -> bool {
    plot.robot_radius.is_finite() && plot.robot_radius > 0.0
}

/// The finite point `p`, if it is one.
pub(super) fn finite_point(p: (f64, f64)) -> Option<(f64, f64)> {
    (p.0.is_finite() && p.1.is_finite()).then_some(p)
}

/// The movers of snapshot `s` that are drawn: `(centre, radius)` of each entry that has a track
/// with a valid radius and a finite centre.
pub(super) fn snapshot_movers<'a>(
    plot: &'a TrajectoryPlot,
    s: &'a Snapshot,
) -> impl Iterator<Item = ((f64, f64), f64)> + 'a {
    s.movers
        .iter()
        .zip(&plot.movers)
        .filter(|(_, m)| m.radius.is_finite() && m.radius > 0.0)
        .filter_map(|(&c, m)| Some((finite_point(c)?, m.radius)))
}

/// The robot centre of snapshot `s` if it is finite (drawn as a disc outline, or as a dot when
/// the robot radius is unusable).
pub(super) fn snapshot_robot(s: &Snapshot) -> Option<(f64, f64)> {
    finite_point(s.robot)
}

/// Whether snapshot `s` draws anything.
fn snapshot_drawn(plot: &TrajectoryPlot, s: &Snapshot) -> bool {
    snapshot_robot(s).is_some() || snapshot_movers(plot, s).next().is_some()
}

/// The closest approach's `(robot, mover)` centres if both are finite.
pub(super) fn drawn_closest(plot: &TrajectoryPlot) -> Option<((f64, f64), (f64, f64))> {
    let c = plot.closest.as_ref()?;
    Some((finite_point(c.robot)?, finite_point(c.mover)?))
}

fn map_layout(plot: &TrajectoryPlot) -> Result<MapLayout, String> {
    let (w, h) = arena_size(plot)?;
    let chart = ChartLayout::new(plot, MAP_PX / w.max(h), FULL_MAP)?;
    let title_h = 52;
    let width = chart.width();
    let avail = width as i32 - 2 * FULL_MAP.margin_left as i32;
    let legend = LegendLayout::new(legend_entries(plot), avail)?;
    let height = title_h + chart.height() + legend.height();
    Ok(MapLayout { size: (width, height), title_h, chart, legend })
}

/// Number of axis labels for a side `side_px` pixels long: 11 along [`MAP_PX`], at least 5.
fn tick_count(side_px: u32) -> usize {
    ((11.0 * f64::from(side_px) / MAP_PX).round() as usize).max(5)
}

/// Polygon approximation of a circle in data coordinates.
pub(super) fn circle_points(cx: f64, cy: f64, r: f64) -> Vec<(f64, f64)> {
    const N: usize = 96;
    (0..=N)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / N as f64;
            let (s, c) = crate::num::sin_cos(a);
            (cx + r * c, cy + r * s)
        })
        .collect()
}

/// Line style of a path; successive Early paths cycle through [`EARLY_COLOURS`].
pub(super) fn path_shape_style(style: PathStyle, variant: usize) -> ShapeStyle {
    match style {
        PathStyle::Learned => LEARNED_BLUE.stroke_width(3),
        PathStyle::Early => EARLY_COLOURS[variant % EARLY_COLOURS.len()].stroke_width(2),
        PathStyle::Faint => FAINT_GREY.mix(0.55).stroke_width(1),
    }
}

fn finite_points(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect()
}

/// A trajectory plot together with its precomputed pixel layout.
struct MapFigure<'a> {
    plot: &'a TrajectoryPlot,
    layout: MapLayout,
}

impl Figure for MapFigure<'_> {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        render_map(root, self.plot, &self.layout)
    }
}

/// Draws a single map figure: title, chart and legend.
fn render_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    plot: &TrajectoryPlot,
    layout: &MapLayout,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let rest = white_with_title(&root, &plot.title, layout.title_h)?;
    let (chart_area, legend_area) = rest.split_vertically(layout.chart.height());
    draw_map_chart(&chart_area, plot, &layout.chart, &[])?;
    layout.legend.draw(&legend_area, layout.chart.style.margin_left as i32)?;
    root.present().map_err(e)
}

/// Draws the map of `plot` (axes, grid, obstacles, walls, goal, start, paths, movers and the
/// dynamic overlay) into `area`, which is `chart.width()` × `chart.height()` pixels; no title,
/// legend or background fill. `heat` (filled rectangles in arena coordinates) is drawn over the
/// grid lines and under everything else (with a heat raster, learned paths get a white halo).
pub(super) fn draw_map_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &TrajectoryPlot,
    layout: &ChartLayout,
    heat: &[HeatRect],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let style = layout.style;
    let (w, h) = (plot.width, plot.height);
    let px_per_m = f64::from(layout.plot_px.0) / w;
    let mut chart = ChartBuilder::on(area)
        .margin_left(style.margin_left)
        .margin_right(style.margin_right)
        .margin_top(style.margin_top)
        .margin_bottom(0)
        .x_label_area_size(style.x_label_area)
        .y_label_area_size(style.y_label_area)
        .build_cartesian_2d(0.0..w, 0.0..h)
        .map_err(e)?;
    house_axes(
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .x_labels(tick_count(layout.plot_px.0))
            .y_labels(tick_count(layout.plot_px.1))
            .x_label_formatter(&|v| format_tick(*v))
            .y_label_formatter(&|v| format_tick(*v)),
        style.tick_font,
        style.axis_font,
    )
    .draw()
    .map_err(e)?;

    // Heat raster, under the obstacles and paths.
    chart.draw_series(heat.iter().map(|r| Rectangle::new([r.from, r.to], r.colour.filled()))).map_err(e)?;

    // Obstacles.
    for shape in &plot.obstacles {
        match *shape {
            Shape::Circle { x, y, r } => {
                if [x, y, r].iter().all(|v| v.is_finite()) && r > 0.0 {
                    let pts = circle_points(x, y, r);
                    chart
                        .draw_series(std::iter::once(Polygon::new(pts.clone(), OBSTACLE_GREY.filled())))
                        .map_err(e)?;
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            pts,
                            RGBColor(70, 70, 70).stroke_width(1),
                        )))
                        .map_err(e)?;
                }
            }
            Shape::Rect { x0, y0, x1, y1 } => {
                if [x0, y0, x1, y1].iter().all(|v| v.is_finite()) {
                    chart
                        .draw_series([
                            Rectangle::new([(x0, y0), (x1, y1)], OBSTACLE_GREY.filled()),
                            Rectangle::new([(x0, y0), (x1, y1)], RGBColor(70, 70, 70)),
                        ])
                        .map_err(e)?;
                }
            }
        }
    }

    // Arena walls.
    chart
        .draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (w, h)], BLACK.stroke_width(3))))
        .map_err(e)?;

    // Goal region.
    let (gx, gy) = plot.target;
    if gx.is_finite() && gy.is_finite() {
        if plot.goal_radius.is_finite() && plot.goal_radius > 0.0 {
            let pts = circle_points(gx, gy, plot.goal_radius);
            chart
                .draw_series(std::iter::once(Polygon::new(pts.clone(), GOAL_GREEN.mix(0.3).filled())))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(pts, GOAL_GREEN.stroke_width(2))))
                .map_err(e)?;
        }
        chart.draw_series(std::iter::once(Circle::new((gx, gy), 3, GOAL_GREEN.filled()))).map_err(e)?;
    }

    // Start marker: robot outline, heading arrow and a black triangle tip.
    let (sx, sy) = plot.start;
    let start_ok = sx.is_finite() && sy.is_finite();
    let robot_ok = plot.robot_radius.is_finite() && plot.robot_radius > 0.0;
    if start_ok {
        if robot_ok {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    circle_points(sx, sy, plot.robot_radius),
                    BLACK.stroke_width(1),
                )))
                .map_err(e)?;
        }
        let heading = if plot.start_heading.is_finite() { plot.start_heading } else { 0.0 };
        let size = w.max(h);
        let len = (0.07 * size).max(if robot_ok { 2.5 * plot.robot_radius } else { 0.0 });
        let head = 0.022 * size;
        let (s, c) = crate::num::sin_cos(heading);
        let tip = (sx + len * c, sy + len * s);
        let base = (tip.0 - head * c, tip.1 - head * s);
        let half = 0.5 * head;
        let tri = vec![tip, (base.0 - half * s, base.1 + half * c), (base.0 + half * s, base.1 - half * c)];
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(sx, sy), base], BLACK.stroke_width(2))))
            .map_err(e)?;
        chart.draw_series(std::iter::once(Polygon::new(tri, BLACK.filled()))).map_err(e)?;
        chart.draw_series(std::iter::once(Circle::new((sx, sy), 4, BLACK.filled()))).map_err(e)?;
    }

    // Moving obstacles' tracks, under the robot paths.
    draw_mover_tracks(&mut chart, plot, px_per_m)?;

    // Paths: Faint first, then Early, then Learned on top.
    for style in [PathStyle::Faint, PathStyle::Early, PathStyle::Learned] {
        for (variant, path, pts) in drawn_paths(plot, style) {
            let Some(&last) = pts.last() else { continue };
            let ss = path_shape_style(style, variant);
            if style == PathStyle::Learned && !heat.is_empty() {
                // A white halo keeps the learned path visible over any heat colour.
                chart
                    .draw_series(std::iter::once(PathElement::new(pts.clone(), WHITE.stroke_width(6))))
                    .map_err(e)?;
            }
            match style {
                PathStyle::Early => chart.draw_series(DashedLineSeries::new(pts, 9, 5, ss)).map(|_| ()),
                _ => chart.draw_series(std::iter::once(PathElement::new(pts, ss))).map(|_| ()),
            }
            .map_err(e)?;
            match path.end {
                PathEnd::Goal => {}
                PathEnd::Collision => {
                    let size = if style == PathStyle::Faint { 5 } else { 7 };
                    chart
                        .draw_series(std::iter::once(Cross::new(last, size, COLLISION_RED.stroke_width(2))))
                        .map_err(e)?;
                }
                PathEnd::Timeout => {
                    let s = if style == PathStyle::Faint { 3 } else { 4 };
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at(last)
                                + Rectangle::new([(-s, -s), (s, s)], TIMEOUT_GREY.filled()),
                        ))
                        .map_err(e)?;
                }
            }
            if style == PathStyle::Learned && robot_ok {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        circle_points(last.0, last.1, plot.robot_radius),
                        LEARNED_BLUE.stroke_width(2),
                    )))
                    .map_err(e)?;
            }
        }
    }

    // Snapshots, the closest approach and their labels, on top of the paths.
    draw_dynamic_overlay(&mut chart, plot, px_per_m)
}

/// The chart of the trajectory map (metres on both axes).
pub(super) type MapChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Dash length of a mover track's dash-dot line, in pixels.
const MOVER_DASH: i32 = 10;
/// Gap between two dashes of a mover track (a dot sits in its middle), in pixels.
const MOVER_GAP: i32 = 8;
/// Length of a mover track's arrowhead, in pixels.
const MOVER_HEAD_PX: f64 = 14.0;

/// Unit direction of motion at the end of `pts`: from the last point back to the most recent
/// point at least `min_len` away (or the farthest earlier one), `None` if all points coincide.
fn end_direction(pts: &[(f64, f64)], min_len: f64) -> Option<(f64, f64)> {
    let (&last, earlier) = pts.split_last()?;
    let dist = |p: &(f64, f64)| crate::num::hypot(last.0 - p.0, last.1 - p.1);
    let from = earlier
        .iter()
        .rev()
        .find(|p| dist(p) >= min_len)
        .or_else(|| earlier.iter().max_by(|a, b| dist(a).total_cmp(&dist(b))))?;
    let d = dist(from);
    (d > 0.0).then(|| ((last.0 - from.0) / d, (last.1 - from.1) / d))
}

/// A filled arrowhead triangle with its tip at `tip`, pointing along the unit vector `dir`.
fn arrowhead(tip: (f64, f64), dir: (f64, f64), len: f64) -> Vec<(f64, f64)> {
    let (c, s) = dir;
    let base = (tip.0 - len * c, tip.1 - len * s);
    let half = 0.42 * len;
    vec![tip, (base.0 - half * s, base.1 + half * c), (base.0 + half * s, base.1 - half * c)]
}

/// Draws every mover's track: a purple dash-dot line with an arrowhead at its last point (a lone
/// point is a dot).
fn draw_mover_tracks<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    plot: &TrajectoryPlot,
    px_per_m: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let head = MOVER_HEAD_PX / px_per_m;
    for (_, pts) in drawn_movers(plot) {
        let Some(&last) = pts.last() else { continue };
        if pts.len() >= 2 {
            chart
                .draw_series(DashedLineSeries::new(
                    pts.clone(),
                    MOVER_DASH,
                    MOVER_GAP,
                    MOVER_PURPLE.stroke_width(2),
                ))
                .map_err(e)?;
            chart
                .draw_series(DottedLineSeries::new(
                    pts.clone(),
                    MOVER_DASH + MOVER_GAP / 2,
                    MOVER_DASH + MOVER_GAP,
                    |c| Circle::new(c, 1, MOVER_PURPLE.filled()),
                ))
                .map_err(e)?;
        }
        match end_direction(&pts, 0.5 * head) {
            Some(dir) => chart
                .draw_series(std::iter::once(Polygon::new(arrowhead(last, dir, head), MOVER_PURPLE.filled())))
                .map(|_| ()),
            None => {
                chart.draw_series(std::iter::once(Circle::new(last, 4, MOVER_PURPLE.filled()))).map(|_| ())
            }
        }
        .map_err(e)?;
    }
    Ok(())
}

/// Draws the snapshots (link lines, mover discs, robot outlines), the closest approach and the
/// labels of both. A label's translucent white box goes under the discs and markers (it only
/// hides lines and grid behind the text); its text goes on top of everything.
fn draw_dynamic_overlay<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    plot: &TrajectoryPlot,
    px_per_m: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let robot_ok = robot_radius_ok(plot);
    let robot_r = if robot_ok { plot.robot_radius } else { 0.0 };
    let labels = place_map_labels(chart, plot, px_per_m)?;

    // Thin grey links between the robot and each mover of a snapshot, edge to edge.
    for s in &plot.snapshots {
        let Some(r) = snapshot_robot(s) else { continue };
        for (m, mr) in snapshot_movers(plot, s) {
            let (dx, dy) = (m.0 - r.0, m.1 - r.1);
            let d = crate::num::hypot(dx, dy);
            if d <= robot_r + mr + 2.0 / px_per_m {
                continue;
            }
            let (ux, uy) = (dx / d, dy / d);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(r.0 + robot_r * ux, r.1 + robot_r * uy), (m.0 - mr * ux, m.1 - mr * uy)],
                    LINK_GREY.stroke_width(1),
                )))
                .map_err(e)?;
        }
    }
    // Label boxes.
    for label in &labels {
        let (ox, oy) = label.offset;
        let (hx, hy) = label.half;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(label.anchor)
                    + Rectangle::new([(ox - hx, oy - hy), (ox + hx, oy + hy)], WHITE.mix(0.82).filled()),
            ))
            .map_err(e)?;
    }
    // Mover discs, then robot outlines on top.
    for s in &plot.snapshots {
        for (m, mr) in snapshot_movers(plot, s) {
            let pts = circle_points(m.0, m.1, mr);
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts.clone(),
                    MOVER_PURPLE.mix(MOVER_FILL_ALPHA).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(pts, MOVER_PURPLE.stroke_width(2))))
                .map_err(e)?;
        }
    }
    for s in &plot.snapshots {
        let Some(r) = snapshot_robot(s) else { continue };
        if robot_ok {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    circle_points(r.0, r.1, robot_r),
                    LEARNED_BLUE.stroke_width(2),
                )))
                .map_err(e)?;
        } else {
            chart.draw_series(std::iter::once(Circle::new(r, 3, LEARNED_BLUE.filled()))).map_err(e)?;
        }
    }

    // Closest approach: a thin red line between the centres, with dots at both ends.
    if let Some((a, b)) = drawn_closest(plot) {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![a, b], COLLISION_RED.stroke_width(2))))
            .map_err(e)?;
        chart.draw_series([a, b].map(|p| Circle::new(p, 3, COLLISION_RED.filled()))).map_err(e)?;
    }

    // Label texts.
    for label in labels {
        let (ox, oy) = label.offset;
        let style = font(MAP_LABEL_FONT).color(&label.colour).pos(Pos::new(HPos::Center, VPos::Center));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(label.anchor) + Text::new(label.text, (ox, oy), style),
            ))
            .map_err(e)?;
    }
    Ok(())
}

/// Draws the arena map with obstacles, start, goal and paths to `png` and `svg`.
///
/// The plotting area has equal x and y scale (760 px along the arena's longer side); the legend
/// (labelled paths plus start/goal/obstacle and end markers in use) sits under the map.
pub fn draw_trajectory(plot: &TrajectoryPlot, png: &Path, svg: &Path) -> Result<(), PlotError> {
    ensure_font()?;
    let layout = map_layout(plot).map_err(PlotError::layout(png))?;
    let size = layout.size;
    render_both(&MapFigure { plot, layout }, png, svg, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    use crate::output::plot::test_util::{check_outputs, cleanup, scratch_dir};

    #[test]
    fn draws_trajectory() {
        let dir = scratch_dir("traj");
        let (png, svg) = (dir.join("traj.png"), dir.join("traj.svg"));
        let title = "Trajectories: seed 0";
        let spiral = |k: f64, n: usize| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    let t = i as f64 / (n - 1) as f64;
                    (1.0 + 7.5 * t, 1.0 + 7.5 * t * t + k * (t * 6.0).sin())
                })
                .collect()
        };
        let mut paths = Vec::new();
        for k in 0..6 {
            paths.push(PathLine {
                label: (k == 0).then(|| "other seeds (final)".to_string()),
                points: spiral(0.3 * k as f64 - 0.8, 60)
                    .into_iter()
                    .take(if k == 3 { 25 } else { 60 })
                    .collect(),
                style: PathStyle::Faint,
                end: if k == 3 { PathEnd::Collision } else { PathEnd::Goal },
            });
        }
        paths.push(PathLine {
            label: Some("epoch 1".to_string()),
            points: (0..40).map(|i| (1.0 + i as f64 * 0.1, 1.0 + (i as f64 * 0.3).sin() * 0.5)).collect(),
            style: PathStyle::Early,
            end: PathEnd::Collision,
        });
        paths.push(PathLine {
            label: Some("epoch 20".to_string()),
            points: (0..50).map(|i| (1.0 + i as f64 * 0.05, 1.0 + i as f64 * 0.12)).collect(),
            style: PathStyle::Early,
            end: PathEnd::Timeout,
        });
        paths.push(PathLine {
            label: Some("learned (greedy)".to_string()),
            points: spiral(0.6, 80),
            style: PathStyle::Learned,
            end: PathEnd::Goal,
        });
        paths.push(PathLine {
            label: Some("empty".to_string()),
            points: vec![],
            style: PathStyle::Learned,
            end: PathEnd::Goal,
        });
        let plot = TrajectoryPlot {
            title: title.to_string(),
            width: 10.0,
            height: 10.0,
            obstacles: vec![
                Shape::Circle { x: 4.0, y: 3.0, r: 0.8 },
                Shape::Circle { x: 6.5, y: 6.0, r: 0.6 },
                Shape::Rect { x0: 2.0, y0: 6.0, x1: 3.5, y1: 8.5 },
            ],
            start: (1.0, 1.0),
            start_heading: 0.6,
            target: (8.5, 8.5),
            goal_radius: 0.5,
            paths,
            robot_radius: 0.2,
            movers: vec![],
            snapshots: vec![],
            closest: None,
        };
        draw_trajectory(&plot, &png, &svg).expect("draw trajectory");
        check_outputs(&png, &svg, title);

        // A wide arena with no paths still renders.
        let wide = TrajectoryPlot {
            title: "wide".to_string(),
            width: 20.0,
            height: 6.0,
            obstacles: vec![],
            start: (1.0, 3.0),
            start_heading: 0.0,
            target: (18.0, 3.0),
            goal_radius: 0.6,
            paths: vec![],
            robot_radius: 0.25,
            movers: vec![],
            snapshots: vec![],
            closest: None,
        };
        draw_trajectory(&wide, &dir.join("wide.png"), &dir.join("wide.svg")).expect("draw wide trajectory");

        // Invalid arena sizes are an error naming the file.
        let bad = TrajectoryPlot { width: 0.0, ..wide };
        let err = draw_trajectory(&bad, &dir.join("bad.png"), &dir.join("bad.svg")).expect_err("zero width");
        assert!(err.to_string().contains("bad.png"));
        cleanup(&dir);
    }

    /// A Fig. 8/9-style scene: the robot crosses a 10×8 arena from (1, 4) to (9, 4), swerving
    /// south to pass behind another robot that drives north along x = 5 from (5, 2).
    fn dynamic_scene() -> TrajectoryPlot {
        let (robot_r, mover_r) = (0.2, 0.3);
        let robot = |t: f64| {
            let x = 1.0 + 0.5 * t;
            (x, 4.0 - 1.1 * (-((x - 5.4) / 1.2).powi(2)).exp())
        };
        let mover = |t: f64| (5.0, 2.0 + 0.3 * t);
        let times: Vec<f64> = (0..=160).map(|i| i as f64 * 0.1).collect();
        let (t_min, d_min) = times
            .iter()
            .map(|&t| {
                let (r, m) = (robot(t), mover(t));
                (t, (r.0 - m.0).hypot(r.1 - m.1))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("non-empty times");
        TrajectoryPlot {
            title: "Moving obstacle: the robot yields, then reaches the target".to_string(),
            width: 10.0,
            height: 8.0,
            obstacles: vec![],
            start: (1.0, 4.0),
            start_heading: 0.0,
            target: (9.0, 4.0),
            goal_radius: 0.4,
            paths: vec![PathLine {
                label: Some("learned (greedy)".to_string()),
                points: times.iter().map(|&t| robot(t)).collect(),
                style: PathStyle::Learned,
                end: PathEnd::Goal,
            }],
            robot_radius: robot_r,
            movers: vec![MoverTrack {
                label: None,
                points: times.iter().map(|&t| mover(t)).collect(),
                radius: mover_r,
            }],
            snapshots: [2.0, 6.0, 8.5, 12.5]
                .into_iter()
                .map(|t| Snapshot { time: t, robot: robot(t), movers: vec![mover(t)] })
                .collect(),
            closest: Some(ClosestApproach {
                robot: robot(t_min),
                mover: mover(t_min),
                gap: d_min - robot_r - mover_r,
            }),
        }
    }

    #[test]
    fn draws_dynamic_scene() {
        let dir = scratch_dir("dynamic");
        let (png, svg) = (dir.join("dynamic.png"), dir.join("dynamic.svg"));
        let plot = dynamic_scene();
        draw_trajectory(&plot, &png, &svg).expect("draw dynamic scene");
        check_outputs(&png, &svg, &plot.title);
        let svg_text = fs::read_to_string(&svg).expect("read svg");
        let gap = plot.closest.as_ref().map(|c| c.gap).unwrap_or(f64::NAN);
        for text in [
            "moving obstacle".to_string(),
            "snapshot (robot / obstacle)".to_string(),
            "closest approach".to_string(),
            format!("closest: {gap:.2} m"),
            "t=2 s".to_string(),
            "t=8.5 s".to_string(),
        ] {
            assert!(svg_text.contains(&text), "SVG contains {text:?}");
        }

        // Degenerate dynamic input is skipped without error: non-finite points, a mover that
        // never moves, snapshot entries without a track, no usable robot radius, a NaN gap.
        let odd = TrajectoryPlot {
            title: "odd".to_string(),
            robot_radius: 0.0,
            movers: vec![
                MoverTrack {
                    label: Some(String::new()),
                    points: vec![(3.0, 3.0), (f64::NAN, 1.0), (3.0, 3.0)],
                    radius: f64::INFINITY,
                },
                MoverTrack { label: Some("parked robot".to_string()), points: vec![(7.0, 6.0)], radius: 0.3 },
                MoverTrack { label: None, points: vec![], radius: 0.3 },
            ],
            snapshots: vec![
                Snapshot {
                    time: f64::NAN,
                    robot: (2.0, 2.0),
                    movers: vec![(3.0, 3.0), (7.0, 6.0), (1.0, 1.0), (5.0, 5.0)],
                },
                Snapshot { time: 1.0, robot: (f64::NAN, 2.0), movers: vec![] },
                Snapshot { time: 2.0, robot: (7.0, 6.0), movers: vec![(f64::INFINITY, 0.0), (7.0, 6.0)] },
            ],
            closest: Some(ClosestApproach { robot: (7.0, 6.0), mover: (7.0, 6.0), gap: f64::NAN }),
            ..dynamic_scene()
        };
        draw_trajectory(&odd, &dir.join("odd.png"), &dir.join("odd.svg")).expect("draw odd dynamic scene");
        let odd_svg = fs::read_to_string(dir.join("odd.svg")).expect("read odd svg");
        assert!(odd_svg.contains("parked robot"));
        assert!(!odd_svg.contains("closest: "));
        cleanup(&dir);
    }
}
