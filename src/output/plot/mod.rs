//! Plots (PNG and SVG, bundled font): the style and machinery every plot kind shares.
//!
//! Every plot is rendered twice from the same drawing code, once to a PNG bitmap and once to an
//! SVG, each written atomically through [`crate::atomic::write_with`]. Text uses DejaVu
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
//!
//! One file per plot kind: `curve.rs` (learning curves), `map.rs` (a trajectory map, with its
//! in-map label placement in `labels.rs` and the legend strip in `legend.rs`), `grid.rs` (a grid
//! of maps), `heat.rs` (a grid of heatmaps), `intervals.rs` (the interval plot), `scatter.rs`
//! (the scatter grid) and `colour_bar.rs` (viridis and its colour bars, shared by heatmaps and
//! scatters). This file holds what they share: fonts, palette and colours, the `Figure`
//! rendering to both files, small helpers, and [`PlotError`], the error every `draw_*` returns.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use crate::atomic::{self, FileError};

mod colour_bar;
mod curve;
mod grid;
mod heat;
mod intervals;
mod labels;
mod legend;
mod map;
mod scatter;

pub use curve::{draw_learning_curve, Band, LearningCurvePlot};
pub use grid::draw_trajectory_grid;
pub use heat::{draw_heat_grid, HeatPanel, HeatValues, CATEGORY_COLOURS};
pub use intervals::{draw_intervals, IntervalPlot, IntervalRow};
pub use map::{
    draw_trajectory, ClosestApproach, MoverTrack, PathEnd, PathLine, PathStyle, Shape, Snapshot,
    TrajectoryPlot,
};
pub use scatter::{draw_scatter_grid, ScatterGrid, ScatterPanel};

/// Why a plot was not written, naming the file. The PNG is written before the SVG, so an error
/// naming the SVG leaves the PNG in place; nothing is ever left half-written under a final name.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Registering the bundled font with plotters failed.
    #[error("registering the bundled DejaVu Sans font failed")]
    Font,
    /// The input cannot be laid out (e.g. no panels, an invalid arena size or x range, heat values
    /// that do not fit their grid); found before any file is written, and `file` is the PNG.
    #[error("drawing {file}: {message}")]
    Layout {
        /// The PNG that was to be drawn.
        file: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// plotters failed while drawing `file` (its temporary sibling is removed).
    #[error("drawing {file}: {message}")]
    Draw {
        /// The PNG or SVG being drawn.
        file: PathBuf,
        /// plotters' error, as text.
        message: String,
    },
    /// The drawn file could not be put in place: renaming its temporary sibling onto `file` failed
    /// (`source` says why).
    #[error(transparent)]
    Write(#[from] FileError),
}

impl PlotError {
    /// Turns a layout message into a [`PlotError::Layout`] naming `file`.
    fn layout(file: &Path) -> impl FnOnce(String) -> Self + '_ {
        move |message| PlotError::Layout { file: file.to_owned(), message }
    }
}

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

/// Registers DejaVu Sans (regular and bold) as `sans-serif`, once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// The house style of every chart's axes and grid: tick labels at `tick` px and axis
/// descriptions at `axis` px, one light grid line between bold ones, a thin black axis.
fn house_axes<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    tick: f64,
    axis: f64,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged,
    Y: Ranged,
    DB: DrawingBackend,
{
    mesh.label_style(font(tick))
        .axis_desc_style(font(axis))
        .max_light_lines(1)
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .axis_style(BLACK.stroke_width(1))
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
fn render_both(fig: &impl Figure, png: &Path, svg: &Path, size: (u32, u32)) -> Result<(), PlotError> {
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
) -> Result<(), PlotError> {
    ensure_font()?;
    write_figure(png, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        png_fig.render(root)
    })?;
    write_figure(svg, |tmp| {
        let root = SVGBackend::new(tmp, size).into_drawing_area();
        svg_fig.render(root)
    })
}

/// Writes `file` atomically, `draw` rendering it to the temporary sibling it is given: a drawing
/// error is a [`PlotError::Draw`], putting the file in place a [`PlotError::Write`].
fn write_figure(file: &Path, draw: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), PlotError> {
    atomic::write_with(file, |tmp| {
        draw(tmp).map_err(|message| PlotError::Draw { file: file.to_owned(), message })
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

/// `(min, max)` of the finite values, or `None` if there are none.
fn finite_extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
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

/// `text` shortened with a trailing `…` until its width in `f` is at most `max_px`, together
/// with that width.
fn fit_label(text: &str, f: &FontDesc<'_>, max_px: u32) -> Result<(String, u32), String> {
    let measure = |s: &str| f.box_size(s).map_err(|e| format!("measuring label {s:?}: {e}"));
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

/// Helpers shared by the tests of every plot kind.
#[cfg(test)]
mod test_util {
    use std::fs;
    use std::path::{Path, PathBuf};

    use super::atomic;
    use super::{PathEnd, PathLine, PathStyle, Shape, TrajectoryPlot};

    pub(super) fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("qavoid-plot-{name}-{}", std::process::id()));
        fs::create_dir_all(&dir).expect("create scratch dir");
        dir
    }

    /// Removes the scratch folder unless `QAVOID_KEEP_PLOTS` is set (to inspect the images).
    pub(super) fn cleanup(dir: &Path) {
        if std::env::var_os("QAVOID_KEEP_PLOTS").is_none() {
            let _ = fs::remove_dir_all(dir);
        }
    }

    pub(super) fn check_outputs(png: &Path, svg: &Path, title: &str) {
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

    /// The width and height stored in a PNG's IHDR chunk.
    pub(super) fn png_size(png: &Path) -> (u32, u32) {
        let bytes = fs::read(png).expect("read png");
        let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        (be(16), be(20))
    }

    /// A simple panel: a `w` × `h` arena with one obstacle and one learned path ending at `end`.
    pub(super) fn grid_panel(title: &str, w: f64, h: f64, end: PathEnd) -> TrajectoryPlot {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    use crate::output::plot::test_util::{cleanup, scratch_dir};

    #[test]
    fn write_errors_keep_their_kind_across_the_atomic_boundary() {
        let dir = scratch_dir("errors");
        let file = dir.join("figure.png");
        // A drawing error comes back as itself, and leaves no file.
        let err = write_figure(&file, |_| Err("no room for the axis".to_string())).expect_err("draw fails");
        assert!(matches!(&err, PlotError::Draw { file: f, .. } if *f == file), "{err:?}");
        assert_eq!(err.to_string(), format!("drawing {}: no room for the axis", file.display()));
        assert!(!file.exists() && !atomic::tmp_path(&file).exists());
        // Drawing nothing leaves no temporary file to flush and rename: a write error, with the
        // cause as its source.
        let err = write_figure(&file, |_| Ok(())).expect_err("the flush fails");
        let tmp = atomic::tmp_path(&file);
        assert!(matches!(&err, PlotError::Write(FileError::Io { path, .. }) if *path == tmp), "{err:?}");
        assert!(err.to_string().starts_with("syncing "), "{err}");
        assert!(std::error::Error::source(&err).is_some(), "the io::Error is kept as the source");
        // A drawing that writes its file succeeds.
        write_figure(&file, |tmp| fs::write(tmp, b"png").map_err(|e| e.to_string())).expect("writes");
        assert_eq!(fs::read(&file).expect("read"), b"png");
        cleanup(&dir);
    }
}
