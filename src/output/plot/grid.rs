//! A grid of trajectory maps under one title: one scale for all panels, a small title over each
//! and one legend under the grid.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::legend::{Glyph, LegendLayout};
use super::map::{
    arena_size, draw_map_chart, legend_entries, ChartLayout, PathStyle, TrajectoryPlot, PANEL_MAP,
};
use super::{bold_font, ensure_font, fit_label, render_both, white_with_title, Figure, PlotError};

/// Height of a grid's figure title strip.
pub(super) const GRID_TITLE_H: u32 = 52;
/// Height of each panel's title strip.
pub(super) const PANEL_TITLE_H: u32 = 26;
/// Size of a panel title (bold).
pub(super) const PANEL_TITLE_FONT: f64 = 16.0;
/// Left and right margin of a grid, in pixels.
pub(super) const GRID_PAD: u32 = 8;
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
pub(super) struct GridLayout {
    pub(super) size: (u32, u32),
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
pub(super) fn grid_legend_entries<'a>(
    panels: impl IntoIterator<Item = &'a TrajectoryPlot>,
) -> Vec<(Glyph, String)> {
    let mut entries: Vec<(Glyph, String)> = Vec::new();
    for entry in panels.into_iter().flat_map(legend_entries) {
        if !entries.contains(&entry) {
            entries.push(entry);
        }
    }
    entries.sort_by_key(|(glyph, _)| glyph_rank(*glyph));
    entries
}

fn grid_layout(panels: &[TrajectoryPlot], columns: usize) -> Result<GridLayout, String> {
    if panels.is_empty() {
        return Err("trajectory grid: no panels to draw".to_string());
    }
    if columns == 0 {
        return Err("trajectory grid: columns must be at least 1".to_string());
    }
    let titled: Vec<(&str, &TrajectoryPlot)> = panels.iter().map(|p| (p.title.as_str(), p)).collect();
    grid_layout_with(&titled, columns, grid_legend_entries(panels))
}

/// The layout of a grid of `(panel title, map)` panels with the legend `entries`; `panels` must
/// not be empty and `columns` must be positive.
pub(super) fn grid_layout_with(
    panels: &[(&str, &TrajectoryPlot)],
    columns: usize,
    entries: Vec<(Glyph, String)>,
) -> Result<GridLayout, String> {
    let columns = columns.max(1).min(panels.len().max(1));
    let rows = panels.len().div_ceil(columns);
    let mut longest = 0.0_f64;
    for (i, (title, p)) in panels.iter().enumerate() {
        let (w, h) = arena_size(p).map_err(|e| format!("panel {i} ({title:?}): {e}"))?;
        longest = longest.max(w).max(h);
    }

    // One scale for all panels, chosen so the largest arena fills a cell.
    let extra = PANEL_MAP.margin_left + PANEL_MAP.y_label_area + PANEL_MAP.margin_right;
    let fit = ((GRID_MAX_WIDTH - 2 * GRID_PAD) / columns as u32).saturating_sub(extra);
    let map_px = GRID_MAP_PX.min(f64::from(fit)).max(GRID_MIN_MAP_PX);
    let px_per_m = map_px / longest;
    let charts: Vec<ChartLayout> = panels
        .iter()
        .map(|(_, p)| ChartLayout::new(p, px_per_m, PANEL_MAP))
        .collect::<Result<_, String>>()?;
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
pub(super) fn draw_grid<DB: DrawingBackend>(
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
///
/// [`draw_trajectory`]: super::draw_trajectory
pub fn draw_trajectory_grid(
    title: &str,
    panels: &[TrajectoryPlot],
    columns: usize,
    png: &Path,
    svg: &Path,
) -> Result<(), PlotError> {
    ensure_font()?;
    let layout = grid_layout(panels, columns).map_err(PlotError::layout(png))?;
    let size = layout.size;
    render_both(&GridFigure { title, plots: panels, layout }, png, svg, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    use crate::atomic;
    use crate::output::plot::map::PANEL_MAP;
    use crate::output::plot::test_util::{check_outputs, cleanup, grid_panel, png_size, scratch_dir};
    use crate::output::plot::{PathEnd, PathLine};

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
}
