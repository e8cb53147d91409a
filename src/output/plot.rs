//! Plots (PNG and SVG, bundled font): learning curves and trajectory maps.
//!
//! Every plot is rendered twice from the same drawing code, once to a PNG bitmap and once to an
//! SVG, each written atomically through [`crate::output::atomic::write_with`]. Text uses DejaVu
//! Sans from the `dejavu` crate, registered with plotters under the family name `sans-serif`, so
//! no system fonts are needed.
//!
//! A trajectory map can also show moving obstacles (other robots, drawn as discs) in the manner
//! of the paper's Fig. 8 and Fig. 9: each mover's path as a purple dash-dot line with an
//! arrowhead, time-stamped snapshots of the robot and every mover, and the closest approach
//! between them marked with its distance. Without movers, snapshots or a closest approach the
//! map is exactly the static one.
//!
//! Several maps can share one figure as a grid of panels ([`draw_trajectory_grid`]) with one
//! scale and one legend; [`draw_heat_grid`] draws such a grid with a heatmap under each map
//! (e.g. a Q-network's greedy action or max_a Q over the arena), with a category legend or
//! viridis colour bars.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use super::atomic;

/// Font family every text element uses; [`ensure_font`] registers DejaVu Sans under it.
const FAMILY: &str = "sans-serif";

/// Colour cycle for learning-curve bands (the "tab10" palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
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
/// Moving obstacles: their tracks, discs and legend samples.
const MOVER_PURPLE: RGBColor = RGBColor(128, 60, 170);
/// Opacity of a mover's disc fill in a snapshot.
const MOVER_FILL_ALPHA: f64 = 0.35;
/// The thin line joining the robot and a mover of the same snapshot.
const LINK_GREY: RGBColor = RGBColor(130, 130, 130);
/// Text of the closest-approach label (a darker shade of the marker line).
const CLOSEST_TEXT_RED: RGBColor = RGBColor(175, 20, 25);
/// Text of the snapshot time labels.
const SNAPSHOT_TEXT: RGBColor = RGBColor(35, 35, 35);
/// Font size of the in-map labels (snapshot times, closest approach).
const MAP_LABEL_FONT: f64 = 15.0;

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
    render_pair(fig, fig, png, svg, size)
}

/// Renders `png_fig` to a PNG and `svg_fig` to an SVG of the same size, each atomically; the two
/// figures differ only where a vector file needs a lighter drawing (e.g. a coarser raster).
fn render_pair(
    png_fig: &impl Figure,
    svg_fig: &impl Figure,
    png: &Path,
    svg: &Path,
    size: (u32, u32),
) -> Result<()> {
    ensure_font()?;
    atomic::write_with(png, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        png_fig.render(root).map_err(|e| anyhow!("drawing {}: {e}", png.display()))
    })?;
    atomic::write_with(svg, |tmp| {
        let root = SVGBackend::new(tmp, size).into_drawing_area();
        svg_fig.render(root).map_err(|e| anyhow!("drawing {}: {e}", svg.display()))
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
        finite_runs(self.x.iter().zip(&self.mean).map(|(&x, &m)| Some((finite(x)?, finite(m)?))))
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
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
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
    let values = bands.iter().flat_map(|b| b.mean.iter().chain(&b.lo).chain(&b.hi).copied());
    let (lo, hi) = finite_extent(values).unwrap_or((0.0, 1.0));
    let (lo, hi) = (lo.min(0.0), hi.max(1.0));
    let pad = 0.03 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Width (px) of the legend column beside the learning-curve panels: wide enough for the longest
/// label, so that no legend covers a curve.
const CURVE_LEGEND_MAX: u32 = 460;
const CURVE_LEGEND_FONT: f64 = 15.0;

fn curve_legend_width(plot: &LearningCurvePlot) -> u32 {
    let longest = plot.top.iter().chain(&plot.bottom).map(|b| b.label.chars().count()).max().unwrap_or(0);
    // DejaVu Sans at 15 px averages about 8 px a character; the sample and padding take 56.
    ((longest as u32 * 8) + 56).clamp(160, CURVE_LEGEND_MAX)
}

/// Draws one panel of the learning-curve figure: the chart, and its legend in the column to the
/// right of it (outside the plotting area, so that it hides no data).
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend_w: u32,
    x_range: (f64, f64),
    x_label: &str,
    y_label: &str,
    bands: &[Band],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = area.dim_in_pixel();
    let (plot_area, legend_area) = area.split_horizontally(w.saturating_sub(legend_w));
    let y_range = curve_y_range(bands);
    let mut chart = ChartBuilder::on(&plot_area)
        .margin_left(10)
        .margin_right(20)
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

    let mut legend = Vec::new();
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
                .draw_series(std::iter::once(Polygon::new(outline, colour.mix(0.22).filled())))
                .map_err(e)?;
        }
        let runs = band.mean_runs();
        for run in &runs {
            if run.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(run[0], 3, colour.filled())))
            } else {
                chart.draw_series(LineSeries::new(run.clone(), colour.stroke_width(2)))
            }
            .map_err(e)?;
        }
        if !runs.is_empty() && !band.label.is_empty() {
            legend.push((colour, band.label.as_str()));
        }
    }
    // The legend: one row per labelled band, from the top of the column.
    for (k, (colour, label)) in legend.into_iter().enumerate() {
        let y = 20 + 30 * k as i32;
        legend_area.draw(&Rectangle::new([(6, y - 7), (32, y + 7)], colour.mix(0.22).filled())).map_err(e)?;
        legend_area.draw(&PathElement::new(vec![(6, y), (32, y)], colour.stroke_width(2))).map_err(e)?;
        let style = TextStyle::from(font(CURVE_LEGEND_FONT)).pos(Pos::new(HPos::Left, VPos::Center));
        legend_area.draw(&Text::new(label.to_owned(), (40, y), style)).map_err(e)?;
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
    let legend_w = curve_legend_width(plot);
    draw_panel(&top, legend_w, x_range, "", &plot.top_y_label, &plot.top)?;
    draw_panel(&bottom, legend_w, x_range, &plot.x_label, &plot.bottom_y_label, &plot.bottom)?;
    root.present().map_err(e)
}

/// Draws the two-panel learning-curve figure to `png` and `svg`: 1000×800 for the charts, plus
/// the legend column to their right.
pub fn draw_learning_curve(plot: &LearningCurvePlot, png: &Path, svg: &Path) -> Result<()> {
    render_both(plot, png, svg, (1000 + curve_legend_width(plot), 800))
}

// ---------------------------------------------------------------------------------------------
// Trajectory map
// ---------------------------------------------------------------------------------------------

/// What a legend entry's sample looks like.
#[derive(Clone, Copy, PartialEq)]
enum Glyph {
    Path(PathStyle, usize),
    Start,
    Goal,
    Obstacle,
    Collision,
    Timeout,
    Mover,
    Snapshot,
    Closest,
    /// A filled colour square (a heatmap category).
    Swatch(RGBColor),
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

/// Margins, axis-label areas and text sizes around one map's plotting area.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MapStyle {
    margin_left: u32,
    margin_right: u32,
    margin_top: u32,
    y_label_area: u32,
    x_label_area: u32,
    tick_font: f64,
    axis_font: f64,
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

/// The more compact style of a panel in a grid of maps ([`draw_trajectory_grid`]).
const PANEL_MAP: MapStyle = MapStyle {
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
struct ChartLayout {
    style: MapStyle,
    /// Size of the plotting area (the arena itself).
    plot_px: (u32, u32),
}

impl ChartLayout {
    /// The chart of `plot` at `px_per_m` pixels per metre; errors on an invalid arena size.
    fn new(plot: &TrajectoryPlot, px_per_m: f64, style: MapStyle) -> Result<Self> {
        let (w, h) = arena_size(plot)?;
        let side = |m: f64| ((m * px_per_m).round() as u32).max(40);
        Ok(Self { style, plot_px: (side(w), side(h)) })
    }

    /// Width of the chart: margins, y-label area and plotting area.
    fn width(&self) -> u32 {
        self.style.margin_left + self.style.y_label_area + self.plot_px.0 + self.style.margin_right
    }

    /// Height of the chart: top margin, plotting area and x-label area.
    fn height(&self) -> u32 {
        self.style.margin_top + self.plot_px.1 + self.style.x_label_area
    }

    /// Horizontal centre of the plotting area, relative to the chart's left edge.
    fn plot_centre_x(&self) -> u32 {
        self.style.margin_left + self.style.y_label_area + self.plot_px.0 / 2
    }
}

/// The arena's `(width, height)` if both are finite and positive.
fn arena_size(plot: &TrajectoryPlot) -> Result<(f64, f64)> {
    let (w, h) = (plot.width, plot.height);
    if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
        bail!("trajectory plot: invalid arena size {w} x {h}");
    }
    Ok((w, h))
}

/// Legend entries laid out in centred rows.
struct LegendLayout {
    rows: Vec<LegendRow>,
    row_h: u32,
}

impl LegendLayout {
    /// Wraps `entries` into rows at most `avail` pixels wide, each row centred.
    fn new(entries: Vec<(Glyph, String)>, avail: i32) -> Result<Self> {
        let f = font(LEGEND_FONT);
        let mut rows: Vec<LegendRow> = Vec::new();
        let mut row = LegendRow { items: Vec::new() };
        let mut x = 0;
        for (glyph, text) in entries {
            let (tw, _) = f.box_size(&text).map_err(|e| anyhow!("measuring legend text {text:?}: {e}"))?;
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
        Ok(Self { rows, row_h: 26 })
    }

    /// Height of the legend strip (a small gap if there are no entries).
    fn height(&self) -> u32 {
        if self.rows.is_empty() {
            6
        } else {
            self.rows.len() as u32 * self.row_h + 14
        }
    }

    /// Draws the rows into `area`, starting `x0` pixels from its left edge.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, x0: i32) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let text_style = font(LEGEND_FONT).into_text_style(area).pos(Pos::new(HPos::Left, VPos::Center));
        for (r, row) in self.rows.iter().enumerate() {
            let y = 4 + (r as u32 * self.row_h + self.row_h / 2) as i32;
            for item in &row.items {
                let x = x0 + item.x;
                draw_legend_glyph(area, item.glyph, x, y).map_err(e)?;
                area.draw_text(&item.text, &text_style, (x + LEGEND_SAMPLE_W + 8, y)).map_err(e)?;
            }
        }
        Ok(())
    }
}

/// Pixel layout of the trajectory figure, computed once and shared by both backends.
struct MapLayout {
    size: (u32, u32),
    title_h: u32,
    chart: ChartLayout,
    legend: LegendLayout,
}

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

/// The mover tracks with at least one finite point, with their finite points.
fn drawn_movers(plot: &TrajectoryPlot) -> impl Iterator<Item = (&MoverTrack, Vec<(f64, f64)>)> {
    plot.movers.iter().map(|m| (m, finite_points(&m.points))).filter(|(_, pts)| !pts.is_empty())
}

/// Whether the robot radius is usable for drawing discs.
fn robot_radius_ok(plot: &TrajectoryPlot) -> bool {
    plot.robot_radius.is_finite() && plot.robot_radius > 0.0
}

/// The finite point `p`, if it is one.
fn finite_point(p: (f64, f64)) -> Option<(f64, f64)> {
    (p.0.is_finite() && p.1.is_finite()).then_some(p)
}

/// The movers of snapshot `s` that are drawn: `(centre, radius)` of each entry that has a track
/// with a valid radius and a finite centre.
fn snapshot_movers<'a>(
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
fn snapshot_robot(s: &Snapshot) -> Option<(f64, f64)> {
    finite_point(s.robot)
}

/// Whether snapshot `s` draws anything.
fn snapshot_drawn(plot: &TrajectoryPlot, s: &Snapshot) -> bool {
    snapshot_robot(s).is_some() || snapshot_movers(plot, s).next().is_some()
}

/// The closest approach's `(robot, mover)` centres if both are finite.
fn drawn_closest(plot: &TrajectoryPlot) -> Option<((f64, f64), (f64, f64))> {
    let c = plot.closest.as_ref()?;
    Some((finite_point(c.robot)?, finite_point(c.mover)?))
}

fn map_layout(plot: &TrajectoryPlot) -> Result<MapLayout> {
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
fn circle_points(cx: f64, cy: f64, r: f64) -> Vec<(f64, f64)> {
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
fn path_shape_style(style: PathStyle, variant: usize) -> ShapeStyle {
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

/// Fills the figure white and centres the bold title in a strip `title_h` pixels high; returns
/// the area below it.
fn white_with_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    title_h: u32,
) -> Result<DrawingArea<DB, Shift>, String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (title_area, rest) = root.split_vertically(title_h);
    let (tw, _) = title_area.dim_in_pixel();
    title_area
        .draw_text(
            title,
            &bold_font(22.0).into_text_style(&title_area).pos(Pos::new(HPos::Center, VPos::Center)),
            (tw as i32 / 2, title_h as i32 / 2 + 4),
        )
        .map_err(e)?;
    Ok(rest)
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
fn draw_map_chart<DB: DrawingBackend>(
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
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_labels(tick_count(layout.plot_px.0))
        .y_labels(tick_count(layout.plot_px.1))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .label_style(font(style.tick_font))
        .axis_desc_style(font(style.axis_font))
        .max_light_lines(1)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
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
type MapChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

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
struct MapLabel {
    anchor: (f64, f64),
    /// Centre of the text relative to the anchor, in pixels.
    offset: (i32, i32),
    text: String,
    colour: RGBColor,
    /// Half extents of the text's box including its padding, in pixels.
    half: (i32, i32),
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
fn place_map_labels<DB: DrawingBackend>(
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
        Glyph::Obstacle => {
            area.draw(&Rectangle::new([(mid - 9, y - 7), (mid + 9, y + 7)], OBSTACLE_GREY.filled()))
        }
        Glyph::Collision => area.draw(&Cross::new((mid, y), 7, COLLISION_RED.stroke_width(2))),
        Glyph::Timeout => {
            area.draw(&Rectangle::new([(mid - 4, y - 4), (mid + 4, y + 4)], TIMEOUT_GREY.filled()))
        }
        Glyph::Mover => {
            let end = x + LEGEND_SAMPLE_W;
            for (a, b) in [(x, x + 8), (x + 16, x + 24)] {
                area.draw(&PathElement::new(vec![(a, y), (b, y)], MOVER_PURPLE.stroke_width(2)))?;
            }
            area.draw(&Circle::new((x + 12, y), 1, MOVER_PURPLE.filled()))?;
            area.draw(&Polygon::new(
                vec![(end, y), (end - 11, y - 5), (end - 11, y + 5)],
                MOVER_PURPLE.filled(),
            ))
        }
        Glyph::Snapshot => {
            area.draw(&Circle::new((x + 8, y), 7, LEARNED_BLUE.stroke_width(2)))?;
            let m = (x + LEGEND_SAMPLE_W - 8, y);
            area.draw(&Circle::new(m, 7, MOVER_PURPLE.mix(MOVER_FILL_ALPHA).filled()))?;
            area.draw(&Circle::new(m, 7, MOVER_PURPLE.stroke_width(2)))
        }
        Glyph::Closest => {
            let (a, b) = ((x + 4, y + 4), (x + LEGEND_SAMPLE_W - 4, y - 4));
            area.draw(&PathElement::new(vec![a, b], COLLISION_RED.stroke_width(2)))?;
            area.draw(&Circle::new(a, 3, COLLISION_RED.filled()))?;
            area.draw(&Circle::new(b, 3, COLLISION_RED.filled()))
        }
        Glyph::Swatch(colour) => {
            let corners = [(mid - 9, y - 8), (mid + 9, y + 8)];
            area.draw(&Rectangle::new(corners, colour.filled()))?;
            area.draw(&Rectangle::new(corners, RGBColor(60, 60, 60)))
        }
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

/// Height of a grid's figure title strip.
const GRID_TITLE_H: u32 = 52;
/// Height of each panel's title strip.
const PANEL_TITLE_H: u32 = 26;
/// Size of a panel title (bold).
const PANEL_TITLE_FONT: f64 = 16.0;
/// Left and right margin of a grid, in pixels.
const GRID_PAD: u32 = 8;
/// Pixels along the longest arena side of all panels, if the grid stays narrow enough.
const GRID_MAP_PX: f64 = 380.0;
/// Grids with many columns shrink their scale to stay within this width...
const GRID_MAX_WIDTH: u32 = 1800;
/// ...but never below this many pixels along the longest arena side.
const GRID_MIN_MAP_PX: f64 = 200.0;

/// Pixel layout of one panel inside its grid cell.
struct GridPanel {
    chart: ChartLayout,
    /// Left edge of the chart relative to the cell (the chart is centred horizontally).
    chart_x: u32,
    /// The panel title, shortened with `…` if it would not fit in the cell.
    title: String,
    /// Horizontal centre of the title relative to the cell (over the plotting area).
    title_x: i32,
}

/// Pixel layout of a grid of maps, computed once and shared by both backends.
struct GridLayout {
    size: (u32, u32),
    columns: usize,
    rows: usize,
    /// Size of every cell: panel title strip plus the largest panel's chart.
    cell: (u32, u32),
    panels: Vec<GridPanel>,
    legend: LegendLayout,
}

/// Sort key giving the order of a single map's legend: paths (learned, early, faint), start,
/// goal, obstacle, movers, snapshot, closest approach, collision, timeout.
fn glyph_rank(glyph: Glyph) -> usize {
    match glyph {
        Glyph::Path(PathStyle::Learned, _) => 0,
        Glyph::Path(PathStyle::Early, _) => 1,
        Glyph::Path(PathStyle::Faint, _) => 2,
        Glyph::Start => 3,
        Glyph::Goal => 4,
        Glyph::Obstacle => 5,
        Glyph::Mover => 6,
        Glyph::Snapshot => 7,
        Glyph::Closest => 8,
        Glyph::Collision => 9,
        Glyph::Timeout => 10,
        Glyph::Swatch(_) => 11,
    }
}

/// The union of all panels' legend entries: each (glyph, text) pair once, in the order of a
/// single map's legend (entries of the same kind in order of first appearance).
fn grid_legend_entries<'a>(panels: impl IntoIterator<Item = &'a TrajectoryPlot>) -> Vec<(Glyph, String)> {
    let mut entries: Vec<(Glyph, String)> = Vec::new();
    for entry in panels.into_iter().flat_map(legend_entries) {
        if !entries.contains(&entry) {
            entries.push(entry);
        }
    }
    entries.sort_by_key(|(glyph, _)| glyph_rank(*glyph));
    entries
}

fn grid_layout(panels: &[TrajectoryPlot], columns: usize) -> Result<GridLayout> {
    if panels.is_empty() {
        bail!("trajectory grid: no panels to draw");
    }
    if columns == 0 {
        bail!("trajectory grid: columns must be at least 1");
    }
    let titled: Vec<(&str, &TrajectoryPlot)> = panels.iter().map(|p| (p.title.as_str(), p)).collect();
    grid_layout_with(&titled, columns, grid_legend_entries(panels))
}

/// The layout of a grid of `(panel title, map)` panels with the legend `entries`; `panels` must
/// not be empty and `columns` must be positive.
fn grid_layout_with(
    panels: &[(&str, &TrajectoryPlot)],
    columns: usize,
    entries: Vec<(Glyph, String)>,
) -> Result<GridLayout> {
    let columns = columns.max(1).min(panels.len().max(1));
    let rows = panels.len().div_ceil(columns);
    let mut longest = 0.0_f64;
    for (i, (title, p)) in panels.iter().enumerate() {
        let (w, h) = arena_size(p).map_err(|e| anyhow!("panel {i} ({title:?}): {e}"))?;
        longest = longest.max(w).max(h);
    }

    // One scale for all panels, chosen so the largest arena fills a cell.
    let extra = PANEL_MAP.margin_left + PANEL_MAP.y_label_area + PANEL_MAP.margin_right;
    let fit = ((GRID_MAX_WIDTH - 2 * GRID_PAD) / columns as u32).saturating_sub(extra);
    let map_px = GRID_MAP_PX.min(f64::from(fit)).max(GRID_MIN_MAP_PX);
    let px_per_m = map_px / longest;
    let charts: Vec<ChartLayout> =
        panels.iter().map(|(_, p)| ChartLayout::new(p, px_per_m, PANEL_MAP)).collect::<Result<_>>()?;
    let cell_w = charts.iter().map(ChartLayout::width).max().unwrap_or(0);
    let cell_h = PANEL_TITLE_H + charts.iter().map(ChartLayout::height).max().unwrap_or(0);

    let title_font = bold_font(PANEL_TITLE_FONT);
    let mut laid_out = Vec::with_capacity(panels.len());
    for ((title, _), chart) in panels.iter().zip(charts) {
        let chart_x = (cell_w - chart.width()) / 2;
        let centre = chart_x + chart.plot_centre_x();
        let room = 2 * centre.min(cell_w - centre);
        let (title, _) = fit_label(title, &title_font, room.saturating_sub(8))?;
        laid_out.push(GridPanel { chart, chart_x, title, title_x: centre as i32 });
    }

    let width = 2 * GRID_PAD + columns as u32 * cell_w;
    let legend = LegendLayout::new(entries, (width - 2 * GRID_PAD) as i32)?;
    let height = GRID_TITLE_H + rows as u32 * cell_h + legend.height();
    Ok(GridLayout { size: (width, height), columns, rows, cell: (cell_w, cell_h), panels: laid_out, legend })
}

/// A grid of trajectory plots under one title, with its precomputed pixel layout.
struct GridFigure<'a> {
    title: &'a str,
    plots: &'a [TrajectoryPlot],
    layout: GridLayout,
}

impl Figure for GridFigure<'_> {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        render_grid(root, self.title, self.plots, &self.layout)
    }
}

/// Draws a grid figure: title, one titled chart per cell (row-major) and the shared legend.
fn render_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    plots: &[TrajectoryPlot],
    layout: &GridLayout,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    draw_grid(&root, title, layout, |i, area, chart| draw_map_chart(area, &plots[i], chart, &[]))?;
    root.present().map_err(e)
}

/// Fills the figure white and draws the title, one titled cell per panel (row-major; `chart`
/// draws panel `i`'s chart into its area) and the shared legend; returns the area below the
/// legend (empty unless the layout's figure is taller).
fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    layout: &GridLayout,
    mut chart: impl FnMut(usize, &DrawingArea<DB, Shift>, &ChartLayout) -> Result<(), String>,
) -> Result<DrawingArea<DB, Shift>, String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let rest = white_with_title(root, title, GRID_TITLE_H)?;
    let (cell_w, cell_h) = layout.cell;
    let (grid_area, legend_area) = rest.split_vertically(layout.rows as u32 * cell_h);
    let title_style =
        bold_font(PANEL_TITLE_FONT).into_text_style(&grid_area).pos(Pos::new(HPos::Center, VPos::Center));
    for (i, panel) in layout.panels.iter().enumerate() {
        let (row, col) = ((i / layout.columns) as u32, (i % layout.columns) as u32);
        let cell = grid_area.clone().shrink((GRID_PAD + col * cell_w, row * cell_h), layout.cell);
        cell.draw_text(&panel.title, &title_style, (panel.title_x, PANEL_TITLE_H as i32 / 2 + 3))
            .map_err(e)?;
        let chart_area =
            cell.shrink((panel.chart_x, PANEL_TITLE_H), (panel.chart.width(), panel.chart.height()));
        chart(i, &chart_area, &panel.chart)?;
    }
    let (legend_area, below) = legend_area.split_vertically(layout.legend.height());
    layout.legend.draw(&legend_area, GRID_PAD as i32)?;
    Ok(below)
}

/// Several arena maps in a grid (row-major, `columns` per row) under one title, e.g. one policy on
/// several held-out layouts, or several controllers (rows) on the same layouts (columns).
///
/// Each panel is drawn like [`draw_trajectory`] draws a map, with its own `title` as a small
/// bold panel title and slightly smaller axis text. All panels share one scale (metres to
/// pixels), so arenas of equal size look equal: the largest arena side of all panels gets 380 px
/// (less for more than three columns, keeping the figure at most about 1800 px wide, but never
/// below 200 px), and every cell is sized for the largest panel, smaller maps centred in theirs.
/// A 3 × 2 grid of 8 × 8 m arenas is 1384 px wide. With fewer panels than `columns`, the grid has
/// one column per panel.
///
/// There is a single legend, below the grid: the union of all panels' legend entries, each
/// (sample, text) pair once, in the order a single map's legend uses. Per-panel legends would
/// mostly repeat each other (start, goal, obstacle, the same path labels), and dropping entries
/// that all panels share would hide what the common symbols mean.
///
/// Errors (writing no file) if `panels` is empty, `columns` is 0 or a panel's arena size is
/// invalid.
pub fn draw_trajectory_grid(
    title: &str,
    panels: &[TrajectoryPlot],
    columns: usize,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    ensure_font()?;
    let layout = grid_layout(panels, columns).map_err(|e| anyhow!("drawing {}: {e}", png.display()))?;
    let size = layout.size;
    render_both(&GridFigure { title, plots: panels, layout }, png, svg, size)
}

// ---------------------------------------------------------------------------------------------
// Heatmaps ("Q maps")
// ---------------------------------------------------------------------------------------------

/// What a heatmap's cells hold.
#[derive(Debug, Clone, PartialEq)]
pub enum HeatValues {
    /// One category index per cell (e.g. the greedy action): `0..labels.len()` (a finite value
    /// that is not one of these indices is an error), drawn in a fixed qualitative palette of
    /// [`CATEGORY_COLOURS`]`.len()` colour-blind-friendly colours (more labels are an error),
    /// explained by legend entries with these labels.
    Categorical {
        /// The name of each category, by index.
        labels: Vec<String>,
    },
    /// A continuous value per cell (e.g. max_a Q), drawn on a perceptually uniform sequential
    /// colormap (viridis) with a colour bar labelled `label`.
    Continuous {
        /// The colour bar's label; panels with the same label share one bar and one range.
        label: String,
    },
}

/// One heatmap panel over an arena.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatPanel {
    /// Panel title (the map's own title is not used).
    pub title: String,
    /// The arena map drawn over the heatmap (axes, obstacles, walls, goal, start, paths, movers
    /// and snapshots, exactly as in a [`draw_trajectory_grid`] panel).
    pub map: TrajectoryPlot,
    /// Number of cells along x.
    pub nx: usize,
    /// Number of cells along y.
    pub ny: usize,
    /// Cells row-major from the bottom left: value `j * nx + i` belongs to the cell covering
    /// `x ∈ [i·w/nx, (i+1)·w/nx)`, `y ∈ [j·h/ny, (j+1)·h/ny)` of the `w × h` arena. A non-finite
    /// value (NaN, e.g. inside an obstacle) means no value: nothing is drawn there.
    pub values: Vec<f64>,
    /// How the values are coloured.
    pub kind: HeatValues,
}

/// Qualitative palette for heatmap categories: the Okabe–Ito colours without black (which the
/// start marker, walls and text use), then Paul Tol's wine and olive.
pub const CATEGORY_COLOURS: [RGBColor; 9] = [
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(240, 228, 66),  // yellow
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(136, 34, 85),   // wine
    RGBColor(153, 153, 51),  // olive
];

/// Viridis, sampled at `t`; [`viridis`] interpolates linearly in between.
const VIRIDIS: [(f64, RGBColor); 10] = [
    (0.0, RGBColor(68, 1, 84)),
    (0.125, RGBColor(72, 40, 120)),
    (0.25, RGBColor(62, 73, 137)),
    (0.375, RGBColor(49, 104, 142)),
    (0.5, RGBColor(38, 130, 142)),
    (0.625, RGBColor(31, 158, 137)),
    (0.75, RGBColor(53, 183, 121)),
    (0.875, RGBColor(110, 206, 88)),
    (0.9375, RGBColor(184, 222, 41)),
    (1.0, RGBColor(253, 231, 37)),
];

/// Colour levels of the continuous map: `t` is rounded to one of this many steps, so cells of
/// nearly equal value get exactly equal colours (and merge into one rectangle).
const HEAT_LEVELS: f64 = 256.0;

/// In the SVG, each panel's raster is drawn with at most this many rectangles (see
/// [`draw_heat_grid`]).
const SVG_HEAT_MAX_RECTS: usize = 4096;

/// Width of a colour bar's gradient, in pixels.
const COLOUR_BAR_W: u32 = 320;
/// Height of a colour bar's gradient, in pixels.
const COLOUR_BAR_H: u32 = 14;
/// Room left and right of a colour bar for its end tick labels.
const COLOUR_BAR_SIDE: u32 = 30;
/// Horizontal gap between colour bars in one row.
const COLOUR_BAR_GAP: u32 = 40;
/// Height of one colour bar block: label, gradient, ticks and tick labels.
const COLOUR_BAR_BLOCK_H: u32 = 70;
/// Font size of a colour bar's label.
const COLOUR_BAR_LABEL_FONT: f64 = 15.0;
/// Font size of a colour bar's tick labels.
const COLOUR_BAR_TICK_FONT: f64 = 13.0;

/// The viridis colour at `t ∈ [0, 1]` (clamped), rounded to one of [`HEAT_LEVELS`] levels.
fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let t = (t * (HEAT_LEVELS - 1.0)).round() / (HEAT_LEVELS - 1.0);
    let k = VIRIDIS.iter().position(|&(at, _)| at >= t).unwrap_or(VIRIDIS.len() - 1).max(1);
    let ((t0, c0), (t1, c1)) = (VIRIDIS[k - 1], VIRIDIS[k]);
    let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2))
}

/// One filled rectangle of a heat raster, in arena coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeatRect {
    from: (f64, f64),
    to: (f64, f64),
    colour: RGBColor,
}

/// A rectangle of equal-colour blocks: block columns `i0..i1`, block rows `j0..j1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BlockRect {
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
    colour: RGBColor,
}

/// Merges a `bx × by` grid of block colours (row-major from the bottom; `None` = nothing drawn)
/// into rectangles: each row into runs of equal colour, and each run into the rectangle of the
/// row below that ends in the same run (same columns, same colour).
fn merge_blocks(bx: usize, by: usize, colours: &[Option<RGBColor>]) -> Vec<BlockRect> {
    let mut done: Vec<BlockRect> = Vec::new();
    // Rectangles still growing upwards, keyed by their run; `open` is sorted by `i0`.
    let mut open: Vec<BlockRect> = Vec::new();
    for j in 0..by {
        let row = &colours[j * bx..(j + 1) * bx];
        let mut next: Vec<BlockRect> = Vec::new();
        let mut i = 0;
        let mut candidates = open.drain(..).peekable();
        while i < bx {
            let Some(colour) = row[i] else {
                i += 1;
                continue;
            };
            let start = i;
            while i < bx && row[i] == Some(colour) {
                i += 1;
            }
            // Close the open rectangles that end before this run starts.
            while let Some(c) = candidates.next_if(|c| c.i0 < start) {
                done.push(c);
            }
            match candidates.next_if(|c| c.i0 == start && c.i1 == i && c.colour == colour) {
                Some(mut c) => {
                    c.j1 = j + 1;
                    next.push(c);
                }
                None => next.push(BlockRect { i0: start, i1: i, j0: j, j1: j + 1, colour }),
            }
        }
        done.extend(candidates);
        open = next;
    }
    done.extend(open);
    done
}

/// The colour map of one panel: the category palette, or viridis over `range`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum HeatScale {
    Categorical,
    Continuous((f64, f64)),
}

/// The block colours of `panel` with `k × k` cells per block (blocks at the top and right edges
/// may be smaller): categorical blocks take their most frequent category (ties: the lower
/// index), continuous blocks the mean of their values; a block without values is `None`.
fn block_colours(panel: &HeatPanel, scale: HeatScale, k: usize) -> (usize, usize, Vec<Option<RGBColor>>) {
    let (nx, ny) = (panel.nx, panel.ny);
    let (bx, by) = (nx.div_ceil(k), ny.div_ceil(k));
    let mut out = Vec::with_capacity(bx * by);
    let mut counts = [0usize; CATEGORY_COLOURS.len()];
    for bj in 0..by {
        for bi in 0..bx {
            let cells = (bj * k..((bj + 1) * k).min(ny))
                .flat_map(|j| (bi * k..((bi + 1) * k).min(nx)).map(move |i| j * nx + i))
                .map(|idx| panel.values[idx])
                .filter(|v| v.is_finite());
            out.push(match scale {
                HeatScale::Categorical => {
                    counts.fill(0);
                    for v in cells {
                        counts[v as usize] += 1;
                    }
                    let (best, &n) =
                        counts.iter().enumerate().rev().max_by_key(|(_, &n)| n).unwrap_or((0, &0));
                    (n > 0).then_some(CATEGORY_COLOURS[best])
                }
                HeatScale::Continuous((lo, hi)) => {
                    let (sum, n) = cells.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
                    (n > 0).then(|| viridis((sum / n as f64 - lo) / (hi - lo)))
                }
            });
        }
    }
    (bx, by, out)
}

/// The raster of `panel` at `k × k` cells per block, as merged rectangles in arena coordinates.
fn heat_rects(panel: &HeatPanel, scale: HeatScale, k: usize) -> Vec<HeatRect> {
    let (bx, by, colours) = block_colours(panel, scale, k);
    let (nx, ny) = (panel.nx, panel.ny);
    let (cw, ch) = (panel.map.width / nx as f64, panel.map.height / ny as f64);
    merge_blocks(bx, by, &colours)
        .into_iter()
        .map(|r| HeatRect {
            from: ((r.i0 * k) as f64 * cw, (r.j0 * k) as f64 * ch),
            to: ((r.i1 * k).min(nx) as f64 * cw, (r.j1 * k).min(ny) as f64 * ch),
            colour: r.colour,
        })
        .collect()
}

/// The raster of `panel` for the SVG: full resolution if that merges into at most
/// [`SVG_HEAT_MAX_RECTS`] rectangles, else the smallest block size that does; with the block size.
fn svg_heat_rects(panel: &HeatPanel, scale: HeatScale) -> (Vec<HeatRect>, usize) {
    let mut k = 1;
    loop {
        let rects = heat_rects(panel, scale, k);
        if rects.len() <= SVG_HEAT_MAX_RECTS {
            return (rects, k);
        }
        k += 1;
    }
}

/// Checks one panel's cell grid and values.
fn check_heat_panel(panel: &HeatPanel) -> Result<()> {
    let (nx, ny) = (panel.nx, panel.ny);
    if nx == 0 || ny == 0 {
        bail!("empty cell grid {nx} x {ny}");
    }
    let cells = nx.checked_mul(ny).ok_or_else(|| anyhow!("cell grid {nx} x {ny} too large"))?;
    if panel.values.len() != cells {
        bail!("{} values for a {nx} x {ny} cell grid (expected {cells})", panel.values.len());
    }
    if let HeatValues::Categorical { labels } = &panel.kind {
        if labels.len() > CATEGORY_COLOURS.len() {
            bail!("{} categories but only {} category colours", labels.len(), CATEGORY_COLOURS.len());
        }
        let index = |v: f64| v.fract() == 0.0 && v >= 0.0 && v < labels.len() as f64;
        if let Some(&v) = panel.values.iter().find(|&&v| v.is_finite() && !index(v)) {
            bail!("value {v} is not a category index (0..{})", labels.len());
        }
    }
    Ok(())
}

/// Nice tick values over `lo..=hi` (about three to six) and their spacing.
fn nice_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let raw = (hi - lo) / 5.0;
    let mag = crate::num::pow(10.0, crate::num::log10(raw).floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|f| f * mag).find(|&s| s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil();
    let ticks = (0..)
        .map(|n| (first + f64::from(n)) * step)
        .take_while(|&v| v <= hi + 1e-9 * step)
        .take(20)
        .map(|v| if v.abs() < 1e-9 * step { 0.0 } else { v })
        .collect();
    (ticks, step)
}

/// Tick text with as many decimals as the spacing `step` needs.
fn tick_text(v: f64, step: f64) -> String {
    let decimals = (0..8).find(|&d| {
        let scaled = step * 10f64.powi(d);
        (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
    });
    format!("{v:.*}", decimals.unwrap_or(8) as usize)
}

/// One colour bar: a label, a viridis gradient over `range` and its ticks.
struct ColourBar {
    /// The label, shortened with `…` to the block's width.
    label: String,
    range: (f64, f64),
    /// Left edge of the bar's block inside the strip, and its row.
    x: i32,
    row: u32,
}

/// The colour bars under a heat grid, in centred rows.
struct ColourBarStrip {
    bars: Vec<ColourBar>,
    rows: u32,
}

impl ColourBarStrip {
    /// Lays out one bar per `(label, range)` in rows at most `avail` pixels wide.
    fn new(groups: &[(String, (f64, f64))], avail: u32) -> Result<Self> {
        let block_w = COLOUR_BAR_W + 2 * COLOUR_BAR_SIDE;
        let per_row = (((avail + COLOUR_BAR_GAP) / (block_w + COLOUR_BAR_GAP)) as usize).max(1);
        let f = font(COLOUR_BAR_LABEL_FONT);
        let mut bars = Vec::with_capacity(groups.len());
        for (row, chunk) in groups.chunks(per_row).enumerate() {
            let used = chunk.len() as u32 * (block_w + COLOUR_BAR_GAP) - COLOUR_BAR_GAP;
            let x0 = avail.saturating_sub(used) / 2;
            for (n, (label, range)) in chunk.iter().enumerate() {
                let (label, _) = fit_label(label, &f, block_w)?;
                let x = (x0 + n as u32 * (block_w + COLOUR_BAR_GAP)) as i32;
                bars.push(ColourBar { label, range: *range, x, row: row as u32 });
            }
        }
        Ok(Self { rows: groups.len().div_ceil(per_row) as u32, bars })
    }

    /// Height of the strip (nothing without bars).
    fn height(&self) -> u32 {
        if self.rows == 0 {
            0
        } else {
            self.rows * COLOUR_BAR_BLOCK_H + 8
        }
    }

    /// Draws the bars into `area`, starting `x0` pixels from its left edge.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, x0: i32) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let label_style =
            font(COLOUR_BAR_LABEL_FONT).into_text_style(area).pos(Pos::new(HPos::Center, VPos::Center));
        let tick_style =
            font(COLOUR_BAR_TICK_FONT).into_text_style(area).pos(Pos::new(HPos::Center, VPos::Top));
        let (bw, bh) = (COLOUR_BAR_W as i32, COLOUR_BAR_H as i32);
        for bar in &self.bars {
            let left = x0 + bar.x + COLOUR_BAR_SIDE as i32;
            let top = (bar.row * COLOUR_BAR_BLOCK_H) as i32;
            area.draw_text(&bar.label, &label_style, (left + bw / 2, top + 12)).map_err(e)?;
            let y = top + 24;
            for px in 0..bw {
                let colour = viridis((f64::from(px) + 0.5) / f64::from(bw));
                area.draw(&Rectangle::new([(left + px, y), (left + px + 1, y + bh)], colour.filled()))
                    .map_err(e)?;
            }
            area.draw(&Rectangle::new([(left, y), (left + bw, y + bh)], BLACK.stroke_width(1))).map_err(e)?;
            let (lo, hi) = bar.range;
            let (ticks, step) = nice_ticks(lo, hi);
            for v in ticks {
                let tx = left + ((v - lo) / (hi - lo) * f64::from(bw)).round() as i32;
                area.draw(&PathElement::new(vec![(tx, y + bh), (tx, y + bh + 5)], BLACK.stroke_width(1)))
                    .map_err(e)?;
                area.draw_text(&tick_text(v, step), &tick_style, (tx, y + bh + 7)).map_err(e)?;
            }
        }
        Ok(())
    }
}

/// Pixel layout and colour scales of a heat grid, computed once and shared by both backends.
struct HeatLayout {
    size: (u32, u32),
    grid: GridLayout,
    bars: ColourBarStrip,
    /// Each panel's colour scale.
    scales: Vec<HeatScale>,
}

/// The colour range of continuous values: their finite extent (`0..1` without values; a single
/// value `v` gets `v - 0.5..v + 0.5`).
fn value_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    match finite_extent(values.copied()) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) => (lo - 0.5, hi + 0.5),
        Some(r) => r,
    }
}

fn heat_layout(panels: &[HeatPanel], columns: usize) -> Result<HeatLayout> {
    if panels.is_empty() {
        bail!("heat grid: no panels to draw");
    }
    if columns == 0 {
        bail!("heat grid: columns must be at least 1");
    }
    let mut categories: Option<&[String]> = None;
    for (i, p) in panels.iter().enumerate() {
        check_heat_panel(p).map_err(|e| anyhow!("heat grid: panel {i} ({:?}): {e}", p.title))?;
        if let HeatValues::Categorical { labels } = &p.kind {
            match categories {
                None => categories = Some(labels),
                Some(first) if first != labels.as_slice() => bail!(
                    "heat grid: panel {i} ({:?}): categories {labels:?} differ from {first:?} of an \
                     earlier panel (one legend explains all categorical panels)",
                    p.title
                ),
                Some(_) => {}
            }
        }
    }

    // One range per continuous label, over all panels with that label.
    let mut groups: Vec<(String, (f64, f64))> = Vec::new();
    for p in panels {
        if let HeatValues::Continuous { label } = &p.kind {
            if !groups.iter().any(|(l, _)| l == label) {
                let values = panels
                    .iter()
                    .filter(|q| matches!(&q.kind, HeatValues::Continuous { label: l } if l == label))
                    .flat_map(|q| &q.values);
                groups.push((label.clone(), value_range(values)));
            }
        }
    }
    let scales = panels
        .iter()
        .map(|p| match &p.kind {
            HeatValues::Categorical { .. } => HeatScale::Categorical,
            HeatValues::Continuous { label } => HeatScale::Continuous(
                groups.iter().find(|(l, _)| l == label).map(|(_, r)| *r).unwrap_or((0.0, 1.0)),
            ),
        })
        .collect();

    let mut entries: Vec<(Glyph, String)> = categories
        .unwrap_or_default()
        .iter()
        .zip(CATEGORY_COLOURS)
        .map(|(label, colour)| (Glyph::Swatch(colour), label.clone()))
        .collect();
    entries.extend(grid_legend_entries(panels.iter().map(|p| &p.map)));
    let titled: Vec<(&str, &TrajectoryPlot)> = panels.iter().map(|p| (p.title.as_str(), &p.map)).collect();
    let grid = grid_layout_with(&titled, columns, entries)?;
    let bars = ColourBarStrip::new(&groups, grid.size.0 - 2 * GRID_PAD)?;
    let size = (grid.size.0, grid.size.1 + bars.height());
    Ok(HeatLayout { size, grid, bars, scales })
}

/// A heat grid with its layout and the rasters for one backend.
struct HeatFigure<'a> {
    title: &'a str,
    panels: &'a [HeatPanel],
    layout: &'a HeatLayout,
    rasters: Vec<Vec<HeatRect>>,
}

impl Figure for HeatFigure<'_> {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let below = draw_grid(&root, self.title, &self.layout.grid, |i, area, chart| {
            draw_map_chart(area, &self.panels[i].map, chart, &self.rasters[i])
        })?;
        self.layout.bars.draw(&below, GRID_PAD as i32)?;
        root.present().map_err(e)
    }
}

/// Heatmap panels over arenas in a grid (row-major, `columns` per row) under one title, e.g. a
/// Q-network's greedy action and max_a Q over the arena at a few headings.
///
/// The grid is laid out like [`draw_trajectory_grid`] (same cells, scale, panel titles and
/// legend), with each panel's heat raster drawn over the grid lines and under the obstacles,
/// goal, start, paths and movers of its [`HeatPanel::map`]. Cells without a value are left
/// white. Categorical panels use [`CATEGORY_COLOURS`] by index; all categorical panels must have
/// the same labels, listed (all of them, in index order) first in the one legend under the grid,
/// followed by the map entries. Continuous panels use viridis; panels sharing a label share one
/// value range (the finite extent of all their values) and one colour bar, drawn in a strip under
/// the legend (one bar per distinct label, in order of first appearance).
///
/// The PNG draws every cell (runs of equal colour merged into rectangles, which changes no
/// pixel). The SVG keeps its size bounded: each panel's raster, after merging equal-colour runs
/// in a row and stacking equal runs of consecutive rows, is drawn with at most 4096 rectangles.
/// A raster that needs more is drawn at the smallest coarser resolution that fits, averaging
/// `k × k` cell blocks (continuous: mean of the values; categorical: most frequent category).
/// In practice categorical maps with large uniform regions stay at full resolution and
/// continuous maps over 64 cells a side are drawn at about 64 × 64 blocks, so an SVG costs at
/// most about 0.4 MB per panel.
///
/// Errors (writing no file) if `panels` is empty, `columns` is 0, a panel has `nx` or `ny` 0 or
/// `values.len() != nx * ny`, more than [`CATEGORY_COLOURS`]`.len()` categories, a finite value
/// that is not a category index, categories that differ from another panel's, or an invalid
/// arena size.
pub fn draw_heat_grid(
    title: &str,
    panels: &[HeatPanel],
    columns: usize,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    ensure_font()?;
    let layout = heat_layout(panels, columns).map_err(|e| anyhow!("drawing {}: {e}", png.display()))?;
    let png_rasters = panels.iter().zip(&layout.scales).map(|(p, &s)| heat_rects(p, s, 1)).collect();
    let svg_rasters = panels.iter().zip(&layout.scales).map(|(p, &s)| svg_heat_rects(p, s).0).collect();
    let png_fig = HeatFigure { title, panels, layout: &layout, rasters: png_rasters };
    let svg_fig = HeatFigure { title, panels, layout: &layout, rasters: svg_rasters };
    render_pair(&png_fig, &svg_fig, png, svg, layout.size)
}

// ---------------------------------------------------------------------------------------------
// Interval ("forest") plot
// ---------------------------------------------------------------------------------------------

/// One condition's interval in an [`IntervalPlot`]: a point estimate and its interval.
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalRow {
    /// Condition name, drawn right-aligned left of the plotting area (labels wider than half the
    /// figure are shortened with `…`).
    pub label: String,
    /// Point estimate, drawn as a vertical tick (not drawn if non-finite or outside the x range).
    pub point: f64,
    /// Lower end of the interval; `-∞` runs the bar to the left edge (with an arrow tip), NaN
    /// draws the point only.
    pub lo: f64,
    /// Upper end of the interval; `+∞` runs the bar to the right edge (with an arrow tip), NaN
    /// draws the point only.
    pub hi: f64,
    /// Drawn in the accent colour with a bold label (the reference condition).
    pub highlight: bool,
}

/// Horizontal intervals, one row per condition, top to bottom in the given order (the
/// rliable-style "forest plot" of final performance in an ablation study).
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalPlot {
    /// Title drawn above the plot.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// The conditions, top to bottom.
    pub rows: Vec<IntervalRow>,
    /// A vertical dashed line (e.g. the reference condition's point), if any; not drawn if
    /// non-finite or outside the x range.
    pub reference: Option<f64>,
    /// x-axis range; `None` = from the finite points, interval ends and reference, with a little
    /// padding.
    pub x_range: Option<(f64, f64)>,
}

/// Colour of ordinary rows (tab10 blue).
const INTERVAL_BLUE: RGBColor = PALETTE[0];
/// Colour of highlighted rows (tab10 orange).
const INTERVAL_ACCENT: RGBColor = PALETTE[1];
/// The dashed reference line.
const REFERENCE_GREY: RGBColor = RGBColor(70, 70, 70);
/// Font size of the row labels.
const ROW_LABEL_FONT: f64 = 17.0;
/// Vertical pitch of the rows in pixels.
const ROW_PX: u32 = 34;
/// Widest row label in pixels before it is shortened (half the figure width).
const MAX_ROW_LABEL_PX: u32 = 500;
/// Figure width in pixels.
const INTERVAL_WIDTH: u32 = 1000;

/// Pixel layout and resolved data of the interval figure, shared by both backends.
struct IntervalLayout {
    size: (u32, u32),
    title_h: u32,
    /// Width of the area left of the plotting area that holds the row labels.
    label_area: u32,
    x_label_area: u32,
    margin_top: u32,
    margin_right: u32,
    margin_bottom: u32,
    /// The row labels as drawn (possibly shortened).
    labels: Vec<String>,
    x_range: (f64, f64),
}

/// Font of a row label: bold for highlighted rows.
fn row_font(highlight: bool) -> FontDesc<'static> {
    if highlight {
        bold_font(ROW_LABEL_FONT)
    } else {
        font(ROW_LABEL_FONT)
    }
}

/// `text` shortened with a trailing `…` until its width in `f` is at most `max_px`, together
/// with that width.
fn fit_label(text: &str, f: &FontDesc<'_>, max_px: u32) -> Result<(String, u32)> {
    let measure = |s: &str| f.box_size(s).map_err(|e| anyhow!("measuring label {s:?}: {e}"));
    let (w, _) = measure(text)?;
    if w <= max_px {
        return Ok((text.to_string(), w));
    }
    let chars: Vec<char> = text.chars().collect();
    for keep in (0..chars.len()).rev() {
        let head: String = chars[..keep].iter().collect();
        let candidate = format!("{}…", head.trim_end());
        let (w, _) = measure(&candidate)?;
        if w <= max_px {
            return Ok((candidate, w));
        }
    }
    Ok(("…".to_string(), measure("…")?.0))
}

/// The x range of the data (finite points, interval ends and reference) padded by 5 % per side.
fn interval_x_range(plot: &IntervalPlot) -> Result<(f64, f64)> {
    if let Some((lo, hi)) = plot.x_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            bail!("interval plot: invalid x range {lo} .. {hi}");
        }
        return Ok((lo, hi));
    }
    let values = plot.rows.iter().flat_map(|r| [r.point, r.lo, r.hi]).chain(plot.reference);
    Ok(match finite_extent(values) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi - lo <= 1e-12 * lo.abs().max(1.0) => {
            let pad = 0.1 * lo.abs().max(1.0);
            (lo - pad, hi + pad)
        }
        Some((lo, hi)) => {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        }
    })
}

fn interval_layout(plot: &IntervalPlot) -> Result<IntervalLayout> {
    let x_range = interval_x_range(plot)?;
    let mut labels = Vec::with_capacity(plot.rows.len());
    let mut widest = 0;
    for row in &plot.rows {
        let (text, w) = fit_label(&row.label, &row_font(row.highlight), MAX_ROW_LABEL_PX)?;
        widest = widest.max(w);
        labels.push(text);
    }
    // Room for the labels plus a gap to the plotting area; at least enough for the first x tick
    // label, which is centred on the left edge.
    let label_area = (widest + 24).max(56);
    let (title_h, margin_top, x_label_area, margin_right, margin_bottom) = (52, 6, 54, 36, 8);
    // An empty plot keeps one row's height so its axis and note have room.
    let plot_h = 24 + ROW_PX * (plot.rows.len() as u32).max(1);
    let height = title_h + margin_top + plot_h + x_label_area + margin_bottom;
    Ok(IntervalLayout {
        size: (INTERVAL_WIDTH, height),
        title_h,
        label_area,
        x_label_area,
        margin_top,
        margin_right,
        margin_bottom,
        labels,
        x_range,
    })
}

/// An interval plot together with its precomputed pixel layout.
struct IntervalFigure<'a> {
    plot: &'a IntervalPlot,
    layout: IntervalLayout,
}

impl Figure for IntervalFigure<'_> {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        render_intervals(root, self.plot, &self.layout)
    }
}

/// Where an interval's end is drawn, in pixels: at a value, or at the edge with an arrow tip
/// because the end lies beyond the x range (including ±∞).
#[derive(Clone, Copy)]
enum BarEnd {
    At(i32),
    Open(i32),
}

impl BarEnd {
    fn px(self) -> i32 {
        match self {
            BarEnd::At(x) | BarEnd::Open(x) => x,
        }
    }
}

fn render_intervals<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    plot: &IntervalPlot,
    layout: &IntervalLayout,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let rest = white_with_title(&root, &plot.title, layout.title_h)?;

    let n = plot.rows.len();
    let (x0, x1) = layout.x_range;
    // Row i (from the top) is centred on y = n - i - 0.5; the extra half row keeps the bars clear
    // of the axes.
    let pad = 12.0 / f64::from(ROW_PX);
    let y_top = n.max(1) as f64 + pad;
    let mut chart = ChartBuilder::on(&rest)
        .margin_left(0)
        .margin_right(layout.margin_right)
        .margin_top(layout.margin_top)
        .margin_bottom(layout.margin_bottom)
        .x_label_area_size(layout.x_label_area)
        .y_label_area_size(layout.label_area)
        .build_cartesian_2d(x0..x1, -pad..y_top)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_y_axis()
        .x_desc(plot.x_label.as_str())
        .x_labels(10)
        .x_label_formatter(&|v| format_tick(*v))
        .label_style(font(16.0))
        .axis_desc_style(font(19.0))
        .max_light_lines(1)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(e)?;

    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (left, right) = (xr.start, xr.end - 1);
    let inside = |v: f64| v.is_finite() && v >= x0 && v <= x1;
    let to_px = |v: f64| chart.backend_coord(&(v, 0.0)).0;
    let row_y = |i: usize| chart.backend_coord(&(x0, n as f64 - i as f64 - 0.5)).1;

    if n == 0 {
        let style = font(17.0).color(&TIMEOUT_GREY).pos(Pos::new(HPos::Center, VPos::Center));
        let centre = ((left + right) / 2, (yr.start + yr.end) / 2);
        root.draw_text("(no conditions)", &style, centre).map_err(e)?;
    }

    // Reference line, under the bars.
    if let Some(r) = plot.reference.filter(|&r| inside(r)) {
        let x = to_px(r);
        root.draw(&DashedPathElement::new(
            vec![(x, yr.start), (x, yr.end)],
            7,
            5,
            REFERENCE_GREY.stroke_width(2),
        ))
        .map_err(e)?;
    }

    let half_bar = 8;
    for (i, (row, label)) in plot.rows.iter().zip(&layout.labels).enumerate() {
        let colour = if row.highlight { INTERVAL_ACCENT } else { INTERVAL_BLUE };
        let y = row_y(i);
        // Interval ends: NaN (or an infinity on the wrong side) leaves the point only.
        let (lo, hi) = if row.lo <= row.hi { (row.lo, row.hi) } else { (row.hi, row.lo) };
        let lo_end = match lo {
            v if v.is_nan() || v == f64::INFINITY => None,
            v if v < x0 => Some(BarEnd::Open(left)),
            v if v > x1 => None,
            v => Some(BarEnd::At(to_px(v))),
        };
        let hi_end = match hi {
            v if v.is_nan() || v == f64::NEG_INFINITY => None,
            v if v > x1 => Some(BarEnd::Open(right)),
            v if v < x0 => None,
            v => Some(BarEnd::At(to_px(v))),
        };
        if let (Some(a), Some(b)) = (lo_end, hi_end) {
            // An open end stops short of the edge; the arrow tip reaches it.
            let tip = 13;
            let ax = if matches!(a, BarEnd::Open(_)) { a.px() + tip } else { a.px() };
            let bx = if matches!(b, BarEnd::Open(_)) { b.px() - tip } else { b.px() };
            if bx > ax {
                root.draw(&Rectangle::new(
                    [(ax, y - half_bar), (bx, y + half_bar)],
                    colour.mix(0.3).filled(),
                ))
                .map_err(e)?;
                root.draw(&Rectangle::new([(ax, y - half_bar), (bx, y + half_bar)], colour.mix(0.75)))
                    .map_err(e)?;
            }
            for end in [a, b] {
                if let BarEnd::Open(edge) = end {
                    let back = if edge == left { edge + tip + 1 } else { edge - tip - 1 };
                    root.draw(&Polygon::new(
                        vec![(edge, y), (back, y - half_bar - 3), (back, y + half_bar + 3)],
                        colour.mix(0.85).filled(),
                    ))
                    .map_err(e)?;
                }
            }
        }
        if inside(row.point) {
            let x = to_px(row.point);
            root.draw(&Rectangle::new(
                [(x - 2, y - half_bar - 5), (x + 2, y + half_bar + 5)],
                colour.filled(),
            ))
            .map_err(e)?;
        }
        let style = row_font(row.highlight).color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center));
        root.draw_text(label, &style, (left - 12, y)).map_err(e)?;
    }
    root.present().map_err(e)
}

/// Draws the interval ("forest") plot to `png` and `svg`: one row per condition, top to bottom,
/// each with its label on the left (right-aligned; the label area is sized from the longest
/// label), a translucent bar from `lo` to `hi` and a vertical tick at the point. Highlighted rows
/// are orange with a bold label, the others blue; an end beyond the x range (e.g. an infinite
/// `hi`) runs the bar to the edge with an arrow tip.
///
/// The figure is 1000 px wide and `144 + 34` px per row tall. With no rows it is a titled
/// figure with an empty axis and the note "(no conditions)". An invalid `x_range` (non-finite
/// or not increasing) is an error naming `png`.
pub fn draw_intervals(plot: &IntervalPlot, png: &Path, svg: &Path) -> Result<()> {
    ensure_font()?;
    let layout = interval_layout(plot).map_err(|e| anyhow!("drawing {}: {e}", png.display()))?;
    let size = layout.size;
    render_both(&IntervalFigure { plot, layout }, png, svg, size)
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
            bottom: vec![band("collision fraction", 51, |e| 0.9 * (-e / 150.0).exp(), 0.08)],
        };
        draw_learning_curve(&plot, &png, &svg).expect("draw curve");
        check_outputs(&png, &svg, title);

        // Empty and degenerate bands are skipped without error.
        let empty = LearningCurvePlot {
            title: "empty".to_string(),
            x_label: String::new(),
            top_y_label: String::new(),
            top: vec![Band { label: "nothing".to_string(), x: vec![], mean: vec![], lo: vec![], hi: vec![] }],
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

    /// The width and height stored in a PNG's IHDR chunk.
    fn png_size(png: &Path) -> (u32, u32) {
        let bytes = fs::read(png).expect("read png");
        let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        (be(16), be(20))
    }

    /// A simple panel: a `w` × `h` arena with one obstacle and one learned path ending at `end`.
    fn grid_panel(title: &str, w: f64, h: f64, end: PathEnd) -> TrajectoryPlot {
        TrajectoryPlot {
            title: title.to_string(),
            width: w,
            height: h,
            obstacles: vec![Shape::Circle { x: 0.5 * w, y: 0.5 * h, r: 0.8 }],
            start: (1.0, 1.0),
            start_heading: 0.8,
            target: (w - 1.0, h - 1.0),
            goal_radius: 0.4,
            paths: vec![PathLine {
                label: Some("learned (greedy)".to_string()),
                points: (0..=20)
                    .map(|i| i as f64 / 20.0)
                    .map(|t| (1.0 + t * (w - 2.0), 1.0 + t * t * (h - 2.0)))
                    .collect(),
                style: PathStyle::Learned,
                end,
            }],
            robot_radius: 0.2,
            movers: vec![],
            snapshots: vec![],
            closest: None,
        }
    }

    #[test]
    fn draws_trajectory_grid() {
        let dir = scratch_dir("grid");
        let (png, svg) = (dir.join("grid.png"), dir.join("grid.svg"));
        let title = "Held-out layouts: greedy policy";
        let titles: Vec<String> = (0..4).map(|i| format!("layout {} — goal", 1_000_003 + i)).collect();
        let mut panels: Vec<TrajectoryPlot> =
            titles.iter().map(|t| grid_panel(t, 8.0, 8.0, PathEnd::Goal)).collect();
        panels[3].paths[0].end = PathEnd::Collision;
        panels[2].paths.push(PathLine {
            label: Some("early (epoch 5)".to_string()),
            points: vec![(1.0, 1.0), (3.0, 2.0), (4.0, 2.5)],
            style: PathStyle::Early,
            end: PathEnd::Timeout,
        });
        draw_trajectory_grid(title, &panels, 2, &png, &svg).expect("draw grid");
        check_outputs(&png, &svg, title);

        // Two 8 m columns of PANEL_MAP charts at 380 px per 8 m, two rows, one legend row.
        let chart_w = PANEL_MAP.margin_left + PANEL_MAP.y_label_area + 380 + PANEL_MAP.margin_right;
        let chart_h = PANEL_MAP.margin_top + 380 + PANEL_MAP.x_label_area;
        let legend_h = 26 + 14;
        let expected = (2 * GRID_PAD + 2 * chart_w, GRID_TITLE_H + 2 * (PANEL_TITLE_H + chart_h) + legend_h);
        assert_eq!(expected, (928, 1000));
        assert_eq!(png_size(&png), expected);

        let svg_text = fs::read_to_string(&svg).expect("read svg");
        for t in &titles {
            assert!(svg_text.contains(t.as_str()), "SVG contains panel title {t:?}");
        }
        // One legend for all panels: shared entries once, each panel's own entries included.
        assert_eq!(svg_text.matches("learned (greedy)").count(), 1, "legend entries are deduplicated");
        for text in ["early (epoch 5)", "start", "goal", "obstacle", "collision", "timeout"] {
            assert!(svg_text.contains(text), "SVG legend contains {text:?}");
        }

        // A 3 × 2 grid of 8 × 8 m arenas stays within about 1500 px.
        let six: Vec<TrajectoryPlot> =
            (0..6).map(|i| grid_panel(&format!("p{i}"), 8.0, 8.0, PathEnd::Goal)).collect();
        let (six_png, six_svg) = (dir.join("six.png"), dir.join("six.svg"));
        draw_trajectory_grid("six", &six, 3, &six_png, &six_svg).expect("draw 3 x 2 grid");
        assert_eq!(png_size(&six_png).0, 2 * GRID_PAD + 3 * chart_w);
        assert!(png_size(&six_png).0 <= 1500);

        // Mixed arena sizes share one scale (the 16 m side gets 380 px, so 8 m get 190 px) and
        // the cells fit the largest; fewer panels than columns give one column per panel.
        let mixed =
            [grid_panel("wide", 16.0, 8.0, PathEnd::Goal), grid_panel("small", 8.0, 8.0, PathEnd::Goal)];
        let (mixed_png, mixed_svg) = (dir.join("mixed.png"), dir.join("mixed.svg"));
        draw_trajectory_grid("mixed", &mixed, 4, &mixed_png, &mixed_svg).expect("draw mixed grid");
        let mixed_chart_h = PANEL_MAP.margin_top + 190 + PANEL_MAP.x_label_area;
        assert_eq!(
            png_size(&mixed_png),
            (2 * GRID_PAD + 2 * chart_w, GRID_TITLE_H + PANEL_TITLE_H + mixed_chart_h + legend_h)
        );
        cleanup(&dir);
    }

    #[test]
    fn trajectory_grid_rejects_bad_input() {
        let dir = scratch_dir("grid-bad");
        let (png, svg) = (dir.join("bad.png"), dir.join("bad.svg"));
        let panels = vec![grid_panel("a", 8.0, 8.0, PathEnd::Goal)];
        let err = draw_trajectory_grid("no columns", &panels, 0, &png, &svg).expect_err("zero columns");
        assert!(err.to_string().contains("columns"), "{err}");
        let err = draw_trajectory_grid("no panels", &[], 2, &png, &svg).expect_err("no panels");
        assert!(err.to_string().contains("no panels"), "{err}");
        let bad = vec![panels[0].clone(), TrajectoryPlot { width: f64::NAN, ..panels[0].clone() }];
        let err = draw_trajectory_grid("bad arena", &bad, 2, &png, &svg).expect_err("invalid arena");
        assert!(err.to_string().contains("bad.png") && err.to_string().contains("panel 1"), "{err}");
        assert!(!png.exists() && !svg.exists(), "no file written");
        assert!(!atomic::tmp_path(&png).exists() && !atomic::tmp_path(&svg).exists());
        cleanup(&dir);
    }

    /// A heat panel over an 8 × 8 m `grid_panel` map: `f(x, y)` at each cell centre, NaN inside
    /// the central obstacle (radius 0.8 m around (4, 4)).
    fn heat_panel(title: &str, n: usize, kind: HeatValues, f: impl Fn(f64, f64) -> f64) -> HeatPanel {
        let map = grid_panel("", 8.0, 8.0, PathEnd::Goal);
        let c = 8.0 / n as f64;
        let values = (0..n * n)
            .map(|idx| {
                let (x, y) = (((idx % n) as f64 + 0.5) * c, ((idx / n) as f64 + 0.5) * c);
                if (x - 4.0).hypot(y - 4.0) < 0.8 {
                    f64::NAN
                } else {
                    f(x, y)
                }
            })
            .collect();
        HeatPanel { title: title.to_string(), map, nx: n, ny: n, values, kind }
    }

    fn actions() -> Vec<String> {
        ["turn left", "straight on", "turn right"].iter().map(|s| s.to_string()).collect()
    }

    /// Greedy-action-like categories: left of the diagonal 0, right of it 2, near it 1.
    fn sectors(x: f64, y: f64) -> f64 {
        let d = y - x;
        if d > 1.0 {
            0.0
        } else if d < -1.0 {
            2.0
        } else {
            1.0
        }
    }

    #[test]
    fn draws_heat_grid() {
        let dir = scratch_dir("heat");
        let (png, svg) = (dir.join("heat.png"), dir.join("heat.svg"));
        let title = "Q maps: seed 0 after 300 epochs";
        let cat = || HeatValues::Categorical { labels: actions() };
        let q = || HeatValues::Continuous { label: "max_a Q(s, a)".to_string() };
        let panels = vec![
            heat_panel("greedy, heading 0°", 16, cat(), sectors),
            heat_panel("greedy, heading 90°", 16, cat(), |x, y| sectors(y, x)),
            heat_panel("max Q, heading 0°", 16, q(), |x, y| -(x - 7.0).hypot(y - 7.0)),
            heat_panel("max Q, heading 90°", 16, q(), |x, y| 2.0 - 0.5 * (x - 7.0).hypot(y - 7.0)),
        ];
        assert!(panels.iter().all(|p| p.values.iter().filter(|v| v.is_nan()).count() >= 4), "a few NaNs");
        draw_heat_grid(title, &panels, 2, &png, &svg).expect("draw heat grid");
        check_outputs(&png, &svg, title);

        // The trajectory grid's cells (two 8 m columns at 380 px), one legend row (three
        // categories, then the map entries) and one colour bar block for the shared label.
        let chart_w = PANEL_MAP.margin_left + PANEL_MAP.y_label_area + 380 + PANEL_MAP.margin_right;
        let chart_h = PANEL_MAP.margin_top + 380 + PANEL_MAP.x_label_area;
        let legend_h = 26 + 14;
        let bars_h = COLOUR_BAR_BLOCK_H + 8;
        let expected =
            (2 * GRID_PAD + 2 * chart_w, GRID_TITLE_H + 2 * (PANEL_TITLE_H + chart_h) + legend_h + bars_h);
        assert_eq!(expected, (928, 1078));
        assert_eq!(png_size(&png), expected);

        let svg_text = fs::read_to_string(&svg).expect("read svg");
        for p in &panels {
            assert!(svg_text.contains(p.title.as_str()), "SVG contains panel title {:?}", p.title);
        }
        for text in
            actions().iter().map(String::as_str).chain(["learned (greedy)", "start", "goal", "obstacle"])
        {
            let element = format!("\n{text}\n"); // SVG text elements hold their text on a line of its own
            assert_eq!(svg_text.matches(&element).count(), 1, "SVG legend contains {text:?} once");
        }
        assert_eq!(svg_text.matches("max_a Q(s, a)").count(), 1, "panels sharing a label share one bar");
        // The category colours are used, white is never painted for NaN cells.
        for colour in &CATEGORY_COLOURS[..3] {
            let hex = format!("#{:02X}{:02X}{:02X}", colour.0, colour.1, colour.2);
            assert!(svg_text.contains(&hex), "SVG uses category colour {hex}");
        }

        // Panels sharing a label share one range covering both; another label gets its own bar.
        let layout = heat_layout(&panels, 2).expect("layout");
        let (HeatScale::Continuous(a), HeatScale::Continuous(b)) = (layout.scales[2], layout.scales[3])
        else {
            panic!("continuous scales expected");
        };
        assert_eq!(a, b);
        let all = finite_extent(panels[2].values.iter().chain(&panels[3].values).copied()).expect("values");
        assert_eq!(a, all);
        assert_eq!(layout.scales[0], HeatScale::Categorical);
        let mut own = panels.clone();
        own[3].kind = HeatValues::Continuous { label: "V(s) [other net]".to_string() };
        let layout = heat_layout(&own, 2).expect("layout");
        assert_ne!(layout.scales[2], layout.scales[3]);
        assert_eq!(layout.bars.bars.len(), 2);
        let (own_png, own_svg) = (dir.join("own.png"), dir.join("own.svg"));
        draw_heat_grid("own bars", &own, 2, &own_png, &own_svg).expect("draw heat grid with two bars");
        let own_text = fs::read_to_string(&own_svg).expect("read svg");
        assert!(own_text.contains("max_a Q(s, a)") && own_text.contains("V(s) [other net]"));
        // Two bars fit side by side: same figure size.
        assert_eq!(png_size(&own_png), expected);
        cleanup(&dir);
    }

    #[test]
    fn heat_grid_rejects_bad_input() {
        let dir = scratch_dir("heat-bad");
        let (png, svg) = (dir.join("bad.png"), dir.join("bad.svg"));
        let good = heat_panel("ok", 4, HeatValues::Categorical { labels: actions() }, sectors);
        let fails = |panels: &[HeatPanel], columns: usize, what: &str| {
            let err = draw_heat_grid("bad", panels, columns, &png, &svg).expect_err(what);
            let msg = format!("{err:#}");
            assert!(msg.contains("bad.png"), "{what}: {msg}");
            assert!(!png.exists() && !svg.exists(), "{what}: no file written");
            assert!(!atomic::tmp_path(&png).exists() && !atomic::tmp_path(&svg).exists());
            msg
        };
        assert!(fails(&[], 2, "no panels").contains("no panels"));
        assert!(fails(std::slice::from_ref(&good), 0, "zero columns").contains("columns"));
        let short = HeatPanel { values: vec![0.0; 15], ..good.clone() };
        assert!(fails(&[good.clone(), short], 2, "short values").contains("panel 1"));
        assert!(fails(&[HeatPanel { nx: 0, values: vec![], ..good.clone() }], 1, "nx 0").contains("0 x 4"));
        assert!(fails(&[HeatPanel { ny: 0, values: vec![], ..good.clone() }], 1, "ny 0").contains("4 x 0"));
        let many = HeatValues::Categorical { labels: (0..10).map(|i| format!("a{i}")).collect() };
        assert!(fails(&[HeatPanel { kind: many, ..good.clone() }], 1, "10 categories").contains("categories"));
        let mut outside = good.clone();
        outside.values[0] = 3.0;
        assert!(fails(&[outside], 1, "index 3 of 3").contains("category index"));
        let mut fraction = good.clone();
        fraction.values[5] = 0.5;
        assert!(fails(&[fraction], 1, "index 0.5").contains("category index"));
        let other =
            HeatPanel { kind: HeatValues::Categorical { labels: vec!["a".into(); 3] }, ..good.clone() };
        assert!(fails(&[good.clone(), other], 2, "different labels").contains("differ"));
        let bad_arena = HeatPanel { map: TrajectoryPlot { width: 0.0, ..good.map.clone() }, ..good.clone() };
        assert!(fails(&[bad_arena], 1, "bad arena").contains("arena size"));
        cleanup(&dir);
    }

    /// Every cell is covered by exactly one merged rectangle, of that cell's colour.
    fn assert_covers(bx: usize, by: usize, colours: &[Option<RGBColor>], rects: &[BlockRect]) {
        let mut seen = vec![None; bx * by];
        for r in rects {
            for j in r.j0..r.j1 {
                for i in r.i0..r.i1 {
                    assert!(seen[j * bx + i].is_none(), "cell ({i}, {j}) covered twice");
                    seen[j * bx + i] = Some(r.colour);
                }
            }
        }
        assert_eq!(seen, colours);
    }

    #[test]
    fn merges_equal_colour_cells() {
        let (a, b) = (Some(CATEGORY_COLOURS[0]), Some(CATEGORY_COLOURS[1]));
        // Rows from the bottom: a a b | a a b | b _ b | a a a
        let colours = vec![a, a, b, a, a, b, b, None, b, a, a, a];
        let rects = merge_blocks(3, 4, &colours);
        assert_covers(3, 4, &colours, &rects);
        assert_eq!(rects.len(), 4, "{rects:?}");
        assert!(rects.contains(&BlockRect { i0: 0, i1: 2, j0: 0, j1: 2, colour: CATEGORY_COLOURS[0] }));
        assert!(rects.contains(&BlockRect { i0: 2, i1: 3, j0: 0, j1: 3, colour: CATEGORY_COLOURS[1] }));
        // Pseudo-random colours and holes.
        let mut state = 12345u64;
        let noisy: Vec<Option<RGBColor>> = (0..37 * 23)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let k = (state >> 60) as usize % 4;
                (k < 3).then(|| CATEGORY_COLOURS[k])
            })
            .collect();
        assert_covers(37, 23, &noisy, &merge_blocks(37, 23, &noisy));
        // Coarser blocks: majority category, mean value.
        let p = heat_panel("p", 4, HeatValues::Categorical { labels: actions() }, |x, _| {
            if x < 6.0 {
                0.0
            } else {
                2.0
            }
        });
        let (bx, by, c) = block_colours(&p, HeatScale::Categorical, 3);
        assert_eq!((bx, by), (2, 2));
        assert_eq!(c, vec![a, Some(CATEGORY_COLOURS[2]), a, Some(CATEGORY_COLOURS[2])]);
        let rects = heat_rects(&p, HeatScale::Categorical, 3);
        assert_eq!(rects.len(), 2);
        assert!(rects.iter().all(|r| r.to.0 <= 8.0 && r.to.1 == 8.0 && r.from.1 == 0.0));
    }

    #[test]
    fn colour_scales_and_ticks() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(0.5), RGBColor(38, 130, 142));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        // Lightness rises monotonically (a sequential map).
        let luma = |c: RGBColor| 0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2);
        let l: Vec<f64> = (0..=64).map(|i| luma(viridis(f64::from(i) / 64.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
        let (ticks, step) = nice_ticks(0.0, 1.0);
        assert_eq!((ticks.len(), step), (6, 0.2));
        assert!(ticks.iter().enumerate().all(|(i, &t)| (t - 0.2 * i as f64).abs() < 1e-12), "{ticks:?}");
        assert_eq!(
            ticks.iter().map(|&t| tick_text(t, step)).collect::<Vec<_>>(),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(nice_ticks(0.0, 1.2), (vec![0.0, 0.25, 0.5, 0.75, 1.0], 0.25));
        let (ticks, step) = nice_ticks(-13.7, 2.1);
        assert_eq!((ticks, step), (vec![-10.0, -5.0, 0.0], 5.0));
        assert_eq!(tick_text(0.25, 0.25), "0.25");
        assert_eq!(tick_text(-10.0, 5.0), "-10");
        assert_eq!(tick_text(0.003, 0.001), "0.003");
        assert_eq!(value_range([f64::NAN].iter()), (0.0, 1.0));
        assert_eq!(value_range([3.0, 3.0].iter()), (2.5, 3.5));
        assert_eq!(value_range([f64::INFINITY, -1.0, 2.0].iter()), (-1.0, 2.0));
    }

    #[test]
    fn heat_svg_stays_small() {
        let dir = scratch_dir("heat-size");
        // One 256 × 256 categorical panel with large uniform regions: full resolution, small.
        let cat = heat_panel("sectors", 256, HeatValues::Categorical { labels: actions() }, sectors);
        let (rects, k) = svg_heat_rects(&cat, HeatScale::Categorical);
        assert_eq!(k, 1, "uniform regions merge at full resolution ({} rectangles)", rects.len());
        let (png, svg) = (dir.join("one.png"), dir.join("one.svg"));
        draw_heat_grid("one panel", std::slice::from_ref(&cat), 1, &png, &svg).expect("draw one panel");
        let size = fs::metadata(&svg).expect("svg").len();
        assert!(size < 1_000_000, "one categorical 256 x 256 SVG is {size} bytes");

        // Worst case: four noisy 256 × 256 panels (no two neighbours alike) stay under 3 MB.
        let mut state = 99u64;
        let mut noise = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let noisy: Vec<f64> = (0..256 * 256).map(|_| noise()).collect();
        let mut panels = Vec::new();
        for (i, label) in ["a", "b"].iter().enumerate() {
            let mut p = heat_panel(
                &format!("noisy actions {i}"),
                256,
                HeatValues::Categorical { labels: actions() },
                sectors,
            );
            p.values = noisy.iter().map(|v| (v * 3.0).floor()).collect();
            panels.push(p);
            let mut q = heat_panel(
                &format!("noisy Q {i}"),
                256,
                HeatValues::Continuous { label: label.to_string() },
                |_, _| 0.0,
            );
            q.values = noisy.iter().rev().map(|v| 10.0 * v - 5.0).collect();
            panels.push(q);
        }
        let (png4, svg4) = (dir.join("four.png"), dir.join("four.svg"));
        draw_heat_grid("four noisy panels", &panels, 2, &png4, &svg4).expect("draw four panels");
        let size = fs::metadata(&svg4).expect("svg").len();
        assert!(size < 3_000_000, "four noisy 256 x 256 panels: SVG is {size} bytes");
        // A smooth continuous field is drawn coarser in the SVG but never in the PNG.
        let smooth = heat_panel("smooth", 256, HeatValues::Continuous { label: "q".into() }, |x, y| x * y);
        let (rects, k) = svg_heat_rects(&smooth, HeatScale::Continuous((0.0, 64.0)));
        assert!(k > 1 && rects.len() <= SVG_HEAT_MAX_RECTS, "k = {k}, {} rectangles", rects.len());
        cleanup(&dir);
    }

    fn interval_row(label: &str, point: f64, lo: f64, hi: f64, highlight: bool) -> IntervalRow {
        IntervalRow { label: label.to_string(), point, lo, hi, highlight }
    }

    #[test]
    fn draws_intervals() {
        let dir = scratch_dir("intervals");
        let (png, svg) = (dir.join("intervals.png"), dir.join("intervals.svg"));
        let title = "Ablation: final greedy success rate (IQM, 95% CI)";
        let plot = IntervalPlot {
            title: title.to_string(),
            x_label: "final greedy success rate".to_string(),
            rows: vec![
                interval_row("full agent (reference)", 0.86, 0.79, 0.92, true),
                interval_row("no target network", 0.71, 0.60, 0.80, false),
                interval_row("no replay buffer", 0.42, 0.30, 0.55, false),
                interval_row("without the distance-to-goal shaping term", 0.64, 0.48, 0.77, false),
                interval_row("epsilon-greedy, fixed ε = 0.1", 0.80, 0.66, f64::INFINITY, false),
                interval_row("tabular Q (no generalisation)", 0.23, f64::NAN, f64::NAN, false),
            ],
            reference: Some(0.86),
            x_range: None,
        };
        draw_intervals(&plot, &png, &svg).expect("draw intervals");
        check_outputs(&png, &svg, title);
        let svg_text = fs::read_to_string(&svg).expect("read svg");
        for text in ["full agent (reference)", "without the distance-to-goal shaping term"] {
            assert!(svg_text.contains(text), "SVG contains {text:?}");
        }

        // No rows: an empty titled figure.
        let empty =
            IntervalPlot { title: "empty".to_string(), rows: vec![], reference: None, ..plot.clone() };
        draw_intervals(&empty, &dir.join("empty.png"), &dir.join("empty.svg")).expect("draw empty intervals");
        assert!(fs::read_to_string(dir.join("empty.svg")).expect("read svg").contains("(no conditions)"));

        // A fixed range clips ends beyond it (drawn as arrows) and skips points and the reference
        // outside it; an overlong label is shortened.
        let clipped = IntervalPlot {
            x_range: Some((0.5, 1.0)),
            rows: vec![
                interval_row(&"a very long condition name ".repeat(6), 0.3, 0.2, 0.7, false),
                interval_row("", f64::NAN, f64::NEG_INFINITY, 0.6, true),
            ],
            reference: Some(f64::NAN),
            ..plot.clone()
        };
        draw_intervals(&clipped, &dir.join("clipped.png"), &dir.join("clipped.svg")).expect("draw clipped");

        // An invalid range is an error naming the file.
        let bad = IntervalPlot { x_range: Some((1.0, 1.0)), ..plot };
        let err = draw_intervals(&bad, &dir.join("bad.png"), &dir.join("bad.svg")).expect_err("empty range");
        assert!(err.to_string().contains("bad.png"));
        cleanup(&dir);
    }
}

// ---------------------------------------------------------------------------------------------
// Scatter of per-draw values (success against the crossing draw)
// ---------------------------------------------------------------------------------------------

/// One panel of [`draw_scatter_grid`]: points coloured by a value in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterPanel {
    pub title: String,
    /// `(x, y, value)`; non-finite points are skipped, values are clamped to [0, 1].
    pub points: Vec<(f64, f64, f64)>,
}

/// Panels side by side over shared axes, each point coloured on one [0, 1] scale (viridis).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterGrid {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// What the colour shows (the colour bar's label).
    pub value_label: String,
    pub panels: Vec<ScatterPanel>,
}

/// Pixels per scatter panel.
const SCATTER_PX: (u32, u32) = (460, 400);
const SCATTER_POINT: i32 = 5;

struct ScatterFigure<'a> {
    plot: &'a ScatterGrid,
    bar: ColourBarStrip,
}

impl ScatterGrid {
    fn range(&self, pick: impl Fn(&(f64, f64, f64)) -> f64) -> (f64, f64) {
        let values = self.panels.iter().flat_map(|p| p.points.iter().map(&pick));
        let (lo, hi) = finite_extent(values).unwrap_or((0.0, 1.0));
        let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
        (lo - pad, hi + pad)
    }
}

impl Figure for ScatterFigure<'_> {
    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let plot = self.plot;
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(&plot.title, bold_font(22.0)).map_err(e)?;
        let (_, h) = body.dim_in_pixel();
        let (grid, strip) = body.split_vertically(h - self.bar.height());
        let (xr, yr) = (plot.range(|p| p.0), plot.range(|p| p.1));
        let columns = plot.panels.len().max(1);
        for (panel, area) in plot.panels.iter().zip(grid.split_evenly((1, columns))) {
            let mut chart = ChartBuilder::on(&area)
                .caption(&panel.title, bold_font(PANEL_TITLE_FONT))
                .margin(10)
                .x_label_area_size(48)
                .y_label_area_size(64)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc(&plot.x_label)
                .y_desc(&plot.y_label)
                .x_labels(6)
                .y_labels(6)
                .x_label_formatter(&|v| format_tick(*v))
                .y_label_formatter(&|v| format_tick(*v))
                .label_style(font(14.0))
                .axis_desc_style(font(16.0))
                .light_line_style(GRID_LIGHT)
                .bold_line_style(GRID_BOLD)
                .draw()
                .map_err(e)?;
            let points =
                panel.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite());
            chart
                .draw_series(points.map(|&(x, y, v)| {
                    EmptyElement::at((x, y))
                        + Circle::new((0, 0), SCATTER_POINT, viridis(v.clamp(0.0, 1.0)).filled())
                        + Circle::new((0, 0), SCATTER_POINT, RGBColor(60, 60, 60).stroke_width(1))
                }))
                .map_err(e)?;
        }
        self.bar.draw(&strip, 0)?;
        root.present().map_err(e)
    }
}

/// Draws `plot` to `png` and `svg`.
pub fn draw_scatter_grid(plot: &ScatterGrid, png: &Path, svg: &Path) -> Result<()> {
    ensure_font()?;
    let columns = plot.panels.len().max(1) as u32;
    let width = columns * SCATTER_PX.0;
    let bar = ColourBarStrip::new(&[(plot.value_label.clone(), (0.0, 1.0))], width)?;
    let height = SCATTER_PX.1 + 40 + bar.height();
    render_both(&ScatterFigure { plot, bar }, png, svg, (width, height))
}
