//! The legend strip under a map or a grid of maps: entries (a drawn sample and its text) wrapped
//! into centred rows.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::map::{path_shape_style, PathStyle};
use super::{
    font, COLLISION_RED, GOAL_GREEN, LEARNED_BLUE, MOVER_FILL_ALPHA, MOVER_PURPLE, OBSTACLE_GREY,
    TIMEOUT_GREY,
};

/// What a legend entry's sample looks like.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Glyph {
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

/// Legend entries laid out in centred rows.
pub(super) struct LegendLayout {
    rows: Vec<LegendRow>,
    row_h: u32,
}

impl LegendLayout {
    /// Wraps `entries` into rows at most `avail` pixels wide, each row centred.
    pub(super) fn new(entries: Vec<(Glyph, String)>, avail: i32) -> Result<Self, String> {
        let f = font(LEGEND_FONT);
        let mut rows: Vec<LegendRow> = Vec::new();
        let mut row = LegendRow { items: Vec::new() };
        let mut x = 0;
        for (glyph, text) in entries {
            let (tw, _) = f.box_size(&text).map_err(|e| format!("measuring legend text {text:?}: {e}"))?;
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
    pub(super) fn height(&self) -> u32 {
        if self.rows.is_empty() {
            6
        } else {
            self.rows.len() as u32 * self.row_h + 14
        }
    }

    /// Draws the rows into `area`, starting `x0` pixels from its left edge.
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x0: i32,
    ) -> Result<(), String> {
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
