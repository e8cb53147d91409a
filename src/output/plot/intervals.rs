//! The interval ("forest") plot: one row per condition with its point estimate and interval,
//! as rliable draws final performance in an ablation study.

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    bold_font, ensure_font, finite_extent, fit_label, font, format_tick, house_axes, render_both,
    white_with_title, Figure, PlotError, PALETTE, TIMEOUT_GREY,
};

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

/// The x range of the data (finite points, interval ends and reference) padded by 5 % per side.
fn interval_x_range(plot: &IntervalPlot) -> Result<(f64, f64), String> {
    if let Some((lo, hi)) = plot.x_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!("interval plot: invalid x range {lo} .. {hi}"));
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

fn interval_layout(plot: &IntervalPlot) -> Result<IntervalLayout, String> {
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
    house_axes(
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .x_desc(plot.x_label.as_str())
            .x_labels(10)
            .x_label_formatter(&|v| format_tick(*v)),
        16.0,
        19.0,
    )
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
pub fn draw_intervals(plot: &IntervalPlot, png: &Path, svg: &Path) -> Result<(), PlotError> {
    ensure_font()?;
    let layout = interval_layout(plot).map_err(PlotError::layout(png))?;
    let size = layout.size;
    render_both(&IntervalFigure { plot, layout }, png, svg, size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    use crate::output::plot::test_util::{check_outputs, cleanup, scratch_dir};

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
