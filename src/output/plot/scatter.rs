//! A grid of scatter panels over shared axes, each point coloured by a value in [0, 1] on one
//! viridis colour bar (e.g. success against the crossing draw).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::colour_bar::{viridis, ColourBarStrip};
use super::grid::PANEL_TITLE_FONT;
use super::{
    bold_font, ensure_font, finite_extent, font, format_tick, render_both, Figure, PlotError, GRID_BOLD,
    GRID_LIGHT,
};

/// One panel of [`draw_scatter_grid`]: points coloured by a value in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterPanel {
    /// The panel's title, above it.
    pub title: String,
    /// `(x, y, value)`; non-finite points are skipped, values are clamped to [0, 1].
    pub points: Vec<(f64, f64, f64)>,
}

/// Panels side by side over shared axes, each point coloured on one [0, 1] scale (viridis).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterGrid {
    /// The figure's title, above the panels.
    pub title: String,
    /// The x axis label (the same on every panel).
    pub x_label: String,
    /// The y axis label (the same on every panel).
    pub y_label: String,
    /// What the colour shows (the colour bar's label).
    pub value_label: String,
    /// The panels, left to right.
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
pub fn draw_scatter_grid(plot: &ScatterGrid, png: &Path, svg: &Path) -> Result<(), PlotError> {
    ensure_font()?;
    let columns = plot.panels.len().max(1) as u32;
    let width = columns * SCATTER_PX.0;
    let bar = ColourBarStrip::new(&[(plot.value_label.clone(), (0.0, 1.0))], width)
        .map_err(PlotError::layout(png))?;
    let height = SCATTER_PX.1 + 40 + bar.height();
    render_both(&ScatterFigure { plot, bar }, png, svg, (width, height))
}
