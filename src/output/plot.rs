//! Plots (PNG and SVG, bundled font): learning curves and trajectory maps.
//!
//! Every plot is rendered twice from the same drawing code, once to a PNG bitmap and once to an
//! SVG, each written atomically through [`crate::output::atomic::write_with`]. Text uses DejaVu
//! Sans from the `dejavu` crate, registered with plotters under the family name `sans-serif`, so
//! no system fonts are needed.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use super::atomic;

/// Font family every text element uses; [`ensure_font`] registers DejaVu Sans under it.
const FAMILY: &str = "sans-serif";

/// Colour cycle for learning-curve bands (the "tab10" palette).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

const LEARNED_BLUE: RGBColor = RGBColor(31, 90, 200);
/// Early paths: orange first, then further warm/dark colours so several stay distinguishable.
const EARLY_COLOURS: [RGBColor; 5] = [
    RGBColor(245, 130, 20),
    RGBColor(190, 40, 140),
    RGBColor(140, 86, 75),
    RGBColor(120, 70, 200),
    RGBColor(20, 150, 150),
];
const FAINT_GREY: RGBColor = RGBColor(150, 150, 150);
const OBSTACLE_GREY: RGBColor = RGBColor(120, 120, 120);
const GOAL_GREEN: RGBColor = RGBColor(30, 150, 60);
const COLLISION_RED: RGBColor = RGBColor(215, 25, 28);
const TIMEOUT_GREY: RGBColor = RGBColor(90, 90, 90);
const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);

/// One curve with a shaded band: `mean[i]` at `x[i]`, band between `lo[i]` and `hi[i]`.
///
/// Points where any needed value is non-finite (or missing because the vectors have different
/// lengths) are skipped; the line and band are broken there.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend text (an empty label gets no legend entry).
    pub label: String,
    /// Abscissae (epochs).
    pub x: Vec<f64>,
    /// Central curve.
    pub mean: Vec<f64>,
    /// Lower edge of the shaded band.
    pub lo: Vec<f64>,
    /// Upper edge of the shaded band.
    pub hi: Vec<f64>,
}

/// Two stacked panels sharing the epoch axis: top = greedy success rate (0..1) vs epoch with a
/// shaded CI band (one or more [`Band`]s, each its own colour, legend); bottom = training
/// collisions per epoch (fraction of seeds whose training episode at that epoch ended in
/// collision, 0..1; mean + band, may be smoothed by the caller).
#[derive(Debug, Clone, PartialEq)]
pub struct LearningCurvePlot {
    /// Title drawn above both panels.
    pub title: String,
    /// Label of the shared x axis (drawn under the bottom panel).
    pub x_label: String,
    /// Label of the top panel's y axis.
    pub top_y_label: String,
    /// Curves of the top panel.
    pub top: Vec<Band>,
    /// Label of the bottom panel's y axis.
    pub bottom_y_label: String,
    /// Curves of the bottom panel.
    pub bottom: Vec<Band>,
}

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
    /// Robot radius; its outline is drawn at the start and at the end of each Learned path.
    pub robot_radius: f64,
}

/// Registers DejaVu Sans (regular and bold) as `sans-serif`, once per process.
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("registering the bundled DejaVu Sans font failed")
    }
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), size, FontStyle::Normal)
}

fn bold_font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), size, FontStyle::Bold)
}

/// A figure that can be drawn onto any plotters backend.
trait Figure {
    /// Draws the whole figure onto `root` and presents it; errors are rendered to text.
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Renders `fig` to both files: a PNG via the bitmap backend and an SVG, each atomically.
fn render_both(fig: &impl Figure, png: &Path, svg: &Path, size: (u32, u32)) -> Result<()> {
    ensure_font()?;
    atomic::write_with(png, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        fig.render(root)
            .map_err(|e| anyhow!("drawing {}: {e}", png.display()))
    })?;
    atomic::write_with(svg, |tmp| {
        let root = SVGBackend::new(tmp, size).into_drawing_area();
        fig.render(root)
            .map_err(|e| anyhow!("drawing {}: {e}", svg.display()))
    })
}

/// Splits `(x, value)` samples into runs of consecutive finite points.
fn finite_runs<T>(items: impl Iterator<Item = Option<T>>) -> Vec<Vec<T>> {
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for item in items {
        match item {
            Some(p) => current.push(p),
            None => {
                if !current.is_empty() {
                    runs.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Band {
    /// Runs of finite `(x, mean)` points.
    fn mean_runs(&self) -> Vec<Vec<(f64, f64)>> {
        finite_runs(
            self.x
                .iter()
                .zip(&self.mean)
                .map(|(&x, &m)| Some((finite(x)?, finite(m)?))),
        )
    }

    /// Runs of finite `(x, lo, hi)` points.
    fn band_runs(&self) -> Vec<Vec<(f64, f64, f64)>> {
        finite_runs(
            self.x
                .iter()
                .zip(self.lo.iter().zip(&self.hi))
                .map(|(&x, (&lo, &hi))| Some((finite(x)?, finite(lo)?, finite(hi)?))),
        )
    }
}

/// `(min, max)` of the finite values, or `None` if there are none.
fn finite_extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The shared x range over all bands of both panels.
fn curve_x_range(plot: &LearningCurvePlot) -> (f64, f64) {
    let xs = plot.top.iter().chain(&plot.bottom).flat_map(|b| {
        let n = b.mean.len().max(b.lo.len().min(b.hi.len()));
        b.x.iter().take(n).copied()
    });
    match finite_extent(xs) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi - lo < 1e-9 => (lo - 0.5, hi + 0.5),
        Some(r) => r,
    }
}

/// A y range covering `0..1` and all data, with a little padding so lines at 0 and 1 stay visible.
fn curve_y_range(bands: &[Band]) -> (f64, f64) {
    let values = bands
        .iter()
        .flat_map(|b| b.mean.iter().chain(&b.lo).chain(&b.hi).copied());
    let (lo, hi) = finite_extent(values).unwrap_or((0.0, 1.0));
    let (lo, hi) = (lo.min(0.0), hi.max(1.0));
    let pad = 0.03 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Where a panel's legend goes: the corner whose neighbourhood is emptiest at the right end.
fn legend_position(bands: &[Band], y_range: (f64, f64)) -> SeriesLabelPosition {
    let tail: Vec<f64> = bands
        .iter()
        .filter_map(|b| {
            let vals: Vec<f64> = b.mean.iter().copied().filter(|v| v.is_finite()).collect();
            let k = (vals.len() / 4).max(1);
            let tail = &vals[vals.len().saturating_sub(k)..];
            (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64)
        })
        .collect();
    if tail.is_empty() {
        return SeriesLabelPosition::UpperRight;
    }
    let mid = 0.5 * (y_range.0 + y_range.1);
    let mean_tail = tail.iter().sum::<f64>() / tail.len() as f64;
    if mean_tail > mid {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::UpperRight
    }
}

/// Draws one panel of the learning-curve figure.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x_range: (f64, f64),
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let y_range = curve_y_range(bands);
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(30)
        .margin_top(8)
        .margin_bottom(4)
        .x_label_area_size(if x_label.is_empty() { 32 } else { 58 })
        .y_label_area_size(78)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(10)
        .y_labels(6)
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style(font(16.0))
        .axis_desc_style(font(19.0))
        .max_light_lines(1)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(e)?;

    let mut any_label = false;
    for (i, band) in bands.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        for run in band.band_runs() {
            if run.len() < 2 {
                continue;
            }
            let outline: Vec<(f64, f64)> = run
                .iter()
                .map(|&(x, _, hi)| (x, hi))
                .chain(run.iter().rev().map(|&(x, lo, _)| (x, lo)))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    colour.mix(0.22).filled(),
                )))
                .map_err(e)?;
        }
        let mut labelled = false;
        for run in band.mean_runs() {
            let series = if run.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(run[0], 3, colour.filled())))
            } else {
                chart.draw_series(LineSeries::new(run, colour.stroke_width(2)))
            }
            .map_err(e)?;
            if !labelled && !band.label.is_empty() {
                labelled = true;
                any_label = true;
                series.label(band.label.clone()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + Rectangle::new([(0, -7), (26, 7)], colour.mix(0.22).filled())
                        + PathElement::new(vec![(0, 0), (26, 0)], colour.stroke_width(2))
                });
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(legend_position(bands, y_range))
            .margin(12)
            .legend_area_size(34)
            .label_font(font(16.0))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Tick text: at most two decimals, trailing zeros dropped (`100`, `2.5`, `0.25`).
fn format_tick(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

impl Figure for LearningCurvePlot {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        render_curve(root, self)
    }
}

fn render_curve<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    plot: &LearningCurvePlot,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let body = root.margin(10, 0, 0, 0);
    let body = body.titled(&plot.title, bold_font(24.0)).map_err(e)?;
    let (_, h) = body.dim_in_pixel();
    let (top, bottom) = body.split_vertically((h as f64 * 0.55).round() as u32);
    let x_range = curve_x_range(plot);
    draw_panel(&top, x_range, "", &plot.top_y_label, &plot.top)?;
    draw_panel(
        &bottom,
        x_range,
        &plot.x_label,
        &plot.bottom_y_label,
        &plot.bottom,
    )?;
    root.present().map_err(e)
}

/// Draws the two-panel learning-curve figure to `png` (1000×800) and `svg`.
pub fn draw_learning_curve(plot: &LearningCurvePlot, png: &Path, svg: &Path) -> Result<()> {
    render_both(plot, png, svg, (1000, 800))
}

// ---------------------------------------------------------------------------------------------
// Trajectory map
// ---------------------------------------------------------------------------------------------

/// Pixel layout of the trajectory figure, computed once and shared by both backends.
struct MapLayout {
    size: (u32, u32),
    title_h: u32,
    margin_left: u32,
    margin_right: u32,
    margin_top: u32,
    y_label_area: u32,
    x_label_area: u32,
    plot_px: (u32, u32),
    legend: Vec<LegendRow>,
    legend_row_h: u32,
}

/// What a legend entry's sample looks like.
#[derive(Clone, Copy, PartialEq)]
enum Glyph {
    Path(PathStyle, usize),
    Start,
    Goal,
    Obstacle,
    Collision,
    Timeout,
}

struct LegendItem {
    glyph: Glyph,
    text: String,
    /// Left x of the item inside the legend strip.
    x: i32,
}

struct LegendRow {
    items: Vec<LegendItem>,
}

const LEGEND_FONT: f64 = 16.0;
const LEGEND_SAMPLE_W: i32 = 34;
const LEGEND_GAP: i32 = 26;

/// Longest side of the plotting area in pixels.
const MAP_PX: f64 = 760.0;

fn legend_entries(plot: &TrajectoryPlot) -> Vec<(Glyph, String)> {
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
fn drawn_paths(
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

fn map_layout(plot: &TrajectoryPlot) -> Result<MapLayout> {
    let (w, h) = (plot.width, plot.height);
    if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
        bail!("trajectory plot: invalid arena size {w} x {h}");
    }
    let scale = MAP_PX / w.max(h);
    let plot_px = (
        ((w * scale).round() as u32).max(40),
        ((h * scale).round() as u32).max(40),
    );
    let (margin_left, margin_right, margin_top) = (12, 30, 6);
    let (y_label_area, x_label_area, title_h) = (72, 58, 52);
    let width = margin_left + y_label_area + plot_px.0 + margin_right;

    // Legend rows, wrapped to the figure width.
    let f = font(LEGEND_FONT);
    let avail = width as i32 - 2 * margin_left as i32;
    let mut rows: Vec<LegendRow> = Vec::new();
    let mut row = LegendRow { items: Vec::new() };
    let mut x = 0;
    for (glyph, text) in legend_entries(plot) {
        let (tw, _) = f
            .box_size(&text)
            .map_err(|e| anyhow!("measuring legend text {text:?}: {e}"))?;
        let item_w = LEGEND_SAMPLE_W + 8 + tw as i32;
        if !row.items.is_empty() && x + item_w > avail {
            rows.push(std::mem::replace(&mut row, LegendRow { items: Vec::new() }));
            x = 0;
        }
        row.items.push(LegendItem { glyph, text, x });
        x += item_w + LEGEND_GAP;
    }
    if !row.items.is_empty() {
        rows.push(row);
    }
    // Centre each row.
    for r in &mut rows {
        if let Some(last) = r.items.last() {
            let (tw, _) = f.box_size(&last.text).unwrap_or((0, 0));
            let used = last.x + LEGEND_SAMPLE_W + 8 + tw as i32;
            let shift = ((avail - used) / 2).max(0);
            for it in &mut r.items {
                it.x += shift;
            }
        }
    }
    let legend_row_h = 26;
    let legend_h = if rows.is_empty() {
        6
    } else {
        rows.len() as u32 * legend_row_h + 14
    };
    let height = title_h + margin_top + plot_px.1 + x_label_area + legend_h;
    Ok(MapLayout {
        size: (width, height),
        title_h,
        margin_left,
        margin_right,
        margin_top,
        y_label_area,
        x_label_area,
        plot_px,
        legend: rows,
        legend_row_h,
    })
}

/// Number of axis labels for a side of length `side` so both axes get a similar grid spacing.
fn tick_count(side: f64, longest: f64) -> usize {
    ((11.0 * side / longest).round() as usize).max(5)
}

/// Polygon approximation of a circle in data coordinates.
fn circle_points(cx: f64, cy: f64, r: f64) -> Vec<(f64, f64)> {
    const N: usize = 96;
    (0..=N)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / N as f64;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

/// Line style of a path; successive Early paths cycle through [`EARLY_COLOURS`].
fn path_shape_style(style: PathStyle, variant: usize) -> ShapeStyle {
    match style {
        PathStyle::Learned => LEARNED_BLUE.stroke_width(3),
        PathStyle::Early => EARLY_COLOURS[variant % EARLY_COLOURS.len()].stroke_width(2),
        PathStyle::Faint => FAINT_GREY.mix(0.55).stroke_width(1),
    }
}

fn finite_points(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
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

fn render_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    plot: &TrajectoryPlot,
    layout: &MapLayout,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (title_area, rest) = root.split_vertically(layout.title_h);
    let (tw, _) = title_area.dim_in_pixel();
    title_area
        .draw_text(
            &plot.title,
            &bold_font(22.0)
                .into_text_style(&title_area)
                .pos(Pos::new(HPos::Center, VPos::Center)),
            (tw as i32 / 2, layout.title_h as i32 / 2 + 4),
        )
        .map_err(e)?;
    let chart_h = layout.margin_top + layout.plot_px.1 + layout.x_label_area;
    let (chart_area, legend_area) = rest.split_vertically(chart_h);

    let (w, h) = (plot.width, plot.height);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin_left(layout.margin_left)
        .margin_right(layout.margin_right)
        .margin_top(layout.margin_top)
        .margin_bottom(0)
        .x_label_area_size(layout.x_label_area)
        .y_label_area_size(layout.y_label_area)
        .build_cartesian_2d(0.0..w, 0.0..h)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_labels(tick_count(w, w.max(h)))
        .y_labels(tick_count(h, w.max(h)))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .label_style(font(16.0))
        .axis_desc_style(font(19.0))
        .max_light_lines(1)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(e)?;

    // Obstacles.
    for shape in &plot.obstacles {
        match *shape {
            Shape::Circle { x, y, r } => {
                if [x, y, r].iter().all(|v| v.is_finite()) && r > 0.0 {
                    let pts = circle_points(x, y, r);
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            pts.clone(),
                            OBSTACLE_GREY.filled(),
                        )))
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
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (w, h)],
            BLACK.stroke_width(3),
        )))
        .map_err(e)?;

    // Goal region.
    let (gx, gy) = plot.target;
    if gx.is_finite() && gy.is_finite() {
        if plot.goal_radius.is_finite() && plot.goal_radius > 0.0 {
            let pts = circle_points(gx, gy, plot.goal_radius);
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts.clone(),
                    GOAL_GREEN.mix(0.3).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts,
                    GOAL_GREEN.stroke_width(2),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(std::iter::once(Circle::new(
                (gx, gy),
                3,
                GOAL_GREEN.filled(),
            )))
            .map_err(e)?;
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
        let heading = if plot.start_heading.is_finite() {
            plot.start_heading
        } else {
            0.0
        };
        let size = w.max(h);
        let len = (0.07 * size).max(if robot_ok {
            2.5 * plot.robot_radius
        } else {
            0.0
        });
        let head = 0.022 * size;
        let (c, s) = (heading.cos(), heading.sin());
        let tip = (sx + len * c, sy + len * s);
        let base = (tip.0 - head * c, tip.1 - head * s);
        let half = 0.5 * head;
        let tri = vec![
            tip,
            (base.0 - half * s, base.1 + half * c),
            (base.0 + half * s, base.1 - half * c),
        ];
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(sx, sy), base],
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Polygon::new(tri, BLACK.filled())))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Circle::new((sx, sy), 4, BLACK.filled())))
            .map_err(e)?;
    }

    // Paths: Faint first, then Early, then Learned on top.
    for style in [PathStyle::Faint, PathStyle::Early, PathStyle::Learned] {
        for (variant, path, pts) in drawn_paths(plot, style) {
            let Some(&last) = pts.last() else { continue };
            let ss = path_shape_style(style, variant);
            match style {
                PathStyle::Early => chart
                    .draw_series(DashedLineSeries::new(pts, 9, 5, ss))
                    .map(|_| ()),
                _ => chart
                    .draw_series(std::iter::once(PathElement::new(pts, ss)))
                    .map(|_| ()),
            }
            .map_err(e)?;
            match path.end {
                PathEnd::Goal => {}
                PathEnd::Collision => {
                    let size = if style == PathStyle::Faint { 5 } else { 7 };
                    chart
                        .draw_series(std::iter::once(Cross::new(
                            last,
                            size,
                            COLLISION_RED.stroke_width(2),
                        )))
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

    // Legend strip under the map.
    let text_style = font(LEGEND_FONT)
        .into_text_style(&legend_area)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let x0 = layout.margin_left as i32;
    for (r, row) in layout.legend.iter().enumerate() {
        let y = 4 + (r as u32 * layout.legend_row_h + layout.legend_row_h / 2) as i32;
        for item in &row.items {
            let x = x0 + item.x;
            draw_legend_glyph(&legend_area, item.glyph, x, y).map_err(e)?;
            legend_area
                .draw_text(&item.text, &text_style, (x + LEGEND_SAMPLE_W + 8, y))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)
}

/// Draws the sample of one legend entry, `LEGEND_SAMPLE_W` pixels wide, centred on row `y`.
fn draw_legend_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    glyph: Glyph,
    x: i32,
    y: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mid = x + LEGEND_SAMPLE_W / 2;
    match glyph {
        Glyph::Path(PathStyle::Early, variant) => area.draw(&DashedPathElement::new(
            vec![(x, y), (x + LEGEND_SAMPLE_W, y)],
            9,
            5,
            path_shape_style(PathStyle::Early, variant),
        )),
        Glyph::Path(style, variant) => area.draw(&PathElement::new(
            vec![(x, y), (x + LEGEND_SAMPLE_W, y)],
            path_shape_style(style, variant),
        )),
        Glyph::Start => {
            area.draw(&PathElement::new(
                vec![(x + 6, y), (x + LEGEND_SAMPLE_W - 8, y)],
                BLACK.stroke_width(2),
            ))?;
            area.draw(&Circle::new((x + 6, y), 4, BLACK.filled()))?;
            area.draw(&Polygon::new(
                vec![
                    (x + LEGEND_SAMPLE_W, y),
                    (x + LEGEND_SAMPLE_W - 12, y - 6),
                    (x + LEGEND_SAMPLE_W - 12, y + 6),
                ],
                BLACK.filled(),
            ))
        }
        Glyph::Goal => {
            area.draw(&Circle::new((mid, y), 8, GOAL_GREEN.mix(0.3).filled()))?;
            area.draw(&Circle::new((mid, y), 8, GOAL_GREEN.stroke_width(2)))
        }
        Glyph::Obstacle => area.draw(&Rectangle::new(
            [(mid - 9, y - 7), (mid + 9, y + 7)],
            OBSTACLE_GREY.filled(),
        )),
        Glyph::Collision => area.draw(&Cross::new((mid, y), 7, COLLISION_RED.stroke_width(2))),
        Glyph::Timeout => area.draw(&Rectangle::new(
            [(mid - 4, y - 4), (mid + 4, y + 4)],
            TIMEOUT_GREY.filled(),
        )),
    }
}

/// Draws the arena map with obstacles, start, goal and paths to `png` and `svg`.
///
/// The plotting area has equal x and y scale (760 px along the arena's longer side); the legend
/// (labelled paths plus start/goal/obstacle and end markers in use) sits under the map.
pub fn draw_trajectory(plot: &TrajectoryPlot, png: &Path, svg: &Path) -> Result<()> {
    ensure_font()?;
    let layout = map_layout(plot).map_err(|e| anyhow!("drawing {}: {e}", png.display()))?;
    let size = layout.size;
    render_both(&MapFigure { plot, layout }, png, svg, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::path::PathBuf;

    fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("qavoid-plot-{name}-{}", std::process::id()));
        fs::create_dir_all(&dir).expect("create scratch dir");
        dir
    }

    /// Removes the scratch folder unless `QAVOID_KEEP_PLOTS` is set (to inspect the images).
    fn cleanup(dir: &Path) {
        if std::env::var_os("QAVOID_KEEP_PLOTS").is_none() {
            let _ = fs::remove_dir_all(dir);
        }
    }

    fn check_outputs(png: &Path, svg: &Path, title: &str) {
        let png_bytes = fs::read(png).expect("read png");
        assert!(!png_bytes.is_empty());
        assert_eq!(&png_bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG magic");
        let svg_text = fs::read_to_string(svg).expect("read svg");
        assert!(!svg_text.is_empty());
        assert!(svg_text.contains(title), "SVG contains the title");
        // No temporary files left behind.
        assert!(!atomic::tmp_path(png).exists());
        assert!(!atomic::tmp_path(svg).exists());
    }

    fn band(label: &str, n: usize, f: impl Fn(f64) -> f64, width: f64) -> Band {
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 10.0).collect();
        let mean: Vec<f64> = x.iter().map(|&e| f(e)).collect();
        Band {
            label: label.to_string(),
            lo: mean.iter().map(|m| (m - width).max(0.0)).collect(),
            hi: mean.iter().map(|m| (m + width).min(1.0)).collect(),
            x,
            mean,
        }
    }

    #[test]
    fn draws_learning_curve() {
        let dir = scratch_dir("curve");
        let (png, svg) = (dir.join("curve.png"), dir.join("curve.svg"));
        let title = "Learning curve: static obstacles (10 seeds)";
        let plot = LearningCurvePlot {
            title: title.to_string(),
            x_label: "epoch".to_string(),
            top_y_label: "greedy success rate".to_string(),
            top: vec![
                band("DQN (95% CI)", 51, |e| 1.0 - (-e / 120.0).exp(), 0.12),
                band("tabular Q", 51, |e| 0.8 * (1.0 - (-e / 250.0).exp()), 0.1),
            ],
            bottom_y_label: "training collisions".to_string(),
            bottom: vec![band(
                "collision fraction",
                51,
                |e| 0.9 * (-e / 150.0).exp(),
                0.08,
            )],
        };
        draw_learning_curve(&plot, &png, &svg).expect("draw curve");
        check_outputs(&png, &svg, title);

        // Empty and degenerate bands are skipped without error.
        let empty = LearningCurvePlot {
            title: "empty".to_string(),
            x_label: String::new(),
            top_y_label: String::new(),
            top: vec![Band {
                label: "nothing".to_string(),
                x: vec![],
                mean: vec![],
                lo: vec![],
                hi: vec![],
            }],
            bottom_y_label: String::new(),
            bottom: vec![Band {
                label: String::new(),
                x: vec![5.0, 6.0],
                mean: vec![f64::NAN, 0.5],
                lo: vec![0.1],
                hi: vec![],
            }],
        };
        draw_learning_curve(&empty, &dir.join("empty.png"), &dir.join("empty.svg"))
            .expect("draw empty curve");
        cleanup(&dir);
    }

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
                end: if k == 3 {
                    PathEnd::Collision
                } else {
                    PathEnd::Goal
                },
            });
        }
        paths.push(PathLine {
            label: Some("epoch 1".to_string()),
            points: (0..40)
                .map(|i| (1.0 + i as f64 * 0.1, 1.0 + (i as f64 * 0.3).sin() * 0.5))
                .collect(),
            style: PathStyle::Early,
            end: PathEnd::Collision,
        });
        paths.push(PathLine {
            label: Some("epoch 20".to_string()),
            points: (0..50)
                .map(|i| (1.0 + i as f64 * 0.05, 1.0 + i as f64 * 0.12))
                .collect(),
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
                Shape::Circle {
                    x: 4.0,
                    y: 3.0,
                    r: 0.8,
                },
                Shape::Circle {
                    x: 6.5,
                    y: 6.0,
                    r: 0.6,
                },
                Shape::Rect {
                    x0: 2.0,
                    y0: 6.0,
                    x1: 3.5,
                    y1: 8.5,
                },
            ],
            start: (1.0, 1.0),
            start_heading: 0.6,
            target: (8.5, 8.5),
            goal_radius: 0.5,
            paths,
            robot_radius: 0.2,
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
        };
        draw_trajectory(&wide, &dir.join("wide.png"), &dir.join("wide.svg"))
            .expect("draw wide trajectory");

        // Invalid arena sizes are an error naming the file.
        let bad = TrajectoryPlot { width: 0.0, ..wide };
        let err = draw_trajectory(&bad, &dir.join("bad.png"), &dir.join("bad.svg"))
            .expect_err("zero width");
        assert!(err.to_string().contains("bad.png"));
        cleanup(&dir);
    }
}
