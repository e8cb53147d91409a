//! The viridis colour map and the colour bars that explain it, shared by the heat grid and the
//! scatter grid.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{fit_label, font};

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

/// Width of a colour bar's gradient, in pixels.
const COLOUR_BAR_W: u32 = 320;
/// Height of a colour bar's gradient, in pixels.
const COLOUR_BAR_H: u32 = 14;
/// Room left and right of a colour bar for its end tick labels.
const COLOUR_BAR_SIDE: u32 = 30;
/// Horizontal gap between colour bars in one row.
const COLOUR_BAR_GAP: u32 = 40;
/// Height of one colour bar block: label, gradient, ticks and tick labels.
pub(super) const COLOUR_BAR_BLOCK_H: u32 = 70;
/// Font size of a colour bar's label.
const COLOUR_BAR_LABEL_FONT: f64 = 15.0;
/// Font size of a colour bar's tick labels.
const COLOUR_BAR_TICK_FONT: f64 = 13.0;

/// The viridis colour at `t ∈ [0, 1]` (clamped), rounded to one of [`HEAT_LEVELS`] levels.
pub(super) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let t = (t * (HEAT_LEVELS - 1.0)).round() / (HEAT_LEVELS - 1.0);
    let k = VIRIDIS.iter().position(|&(at, _)| at >= t).unwrap_or(VIRIDIS.len() - 1).max(1);
    let ((t0, c0), (t1, c1)) = (VIRIDIS[k - 1], VIRIDIS[k]);
    let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2))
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
pub(super) struct ColourBar {
    /// The label, shortened with `…` to the block's width.
    label: String,
    range: (f64, f64),
    /// Left edge of the bar's block inside the strip, and its row.
    x: i32,
    row: u32,
}

/// The colour bars under a heat grid, in centred rows.
pub(super) struct ColourBarStrip {
    pub(super) bars: Vec<ColourBar>,
    rows: u32,
}

impl ColourBarStrip {
    /// Lays out one bar per `(label, range)` in rows at most `avail` pixels wide.
    pub(super) fn new(groups: &[(String, (f64, f64))], avail: u32) -> Result<Self, String> {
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
    pub(super) fn height(&self) -> u32 {
        if self.rows == 0 {
            0
        } else {
            self.rows * COLOUR_BAR_BLOCK_H + 8
        }
    }

    /// Draws the bars into `area`, starting `x0` pixels from its left edge.
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x0: i32,
    ) -> Result<(), String> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
