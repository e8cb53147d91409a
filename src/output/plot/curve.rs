//! The learning-curve figure: two stacked panels over a shared epoch axis (greedy success rate,
//! training collisions), each curve with its shaded band, and the legend in a column beside them.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    bold_font, finite, finite_extent, finite_runs, font, format_tick, house_axes, render_both, Figure,
    PlotError, PALETTE,
};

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
    house_axes(
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(10)
            .y_labels(6)
            .x_label_formatter(&|v| format_tick(*v))
            .y_label_formatter(&|v| format!("{v:.1}")),
        16.0,
        19.0,
    )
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
pub fn draw_learning_curve(plot: &LearningCurvePlot, png: &Path, svg: &Path) -> Result<(), PlotError> {
    render_both(plot, png, svg, (1000 + curve_legend_width(plot), 800))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::plot::test_util::{check_outputs, cleanup, scratch_dir};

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
}
