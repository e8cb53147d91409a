//! A grid of heatmaps over arenas (e.g. a Q-network's greedy action or max_a Q): each panel's
//! raster under its map, categories in the legend, continuous values on viridis colour bars.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::colour_bar::{viridis, ColourBarStrip};
use super::grid::{draw_grid, grid_layout_with, grid_legend_entries, GridLayout, GRID_PAD};
use super::legend::Glyph;
use super::map::{draw_map_chart, TrajectoryPlot};
use super::{ensure_font, finite_extent, render_pair, Figure, PlotError};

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
    /// and snapshots, exactly as in a [`draw_trajectory_grid`](super::draw_trajectory_grid) panel).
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

/// In the SVG, each panel's raster is drawn with at most this many rectangles (see
/// [`draw_heat_grid`]).
const SVG_HEAT_MAX_RECTS: usize = 4096;

/// One filled rectangle of a heat raster, in arena coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct HeatRect {
    pub(super) from: (f64, f64),
    pub(super) to: (f64, f64),
    pub(super) colour: RGBColor,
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
fn check_heat_panel(panel: &HeatPanel) -> Result<(), String> {
    let (nx, ny) = (panel.nx, panel.ny);
    if nx == 0 || ny == 0 {
        return Err(format!("empty cell grid {nx} x {ny}"));
    }
    let cells = nx.checked_mul(ny).ok_or_else(|| format!("cell grid {nx} x {ny} too large"))?;
    if panel.values.len() != cells {
        return Err(format!("{} values for a {nx} x {ny} cell grid (expected {cells})", panel.values.len()));
    }
    if let HeatValues::Categorical { labels } = &panel.kind {
        if labels.len() > CATEGORY_COLOURS.len() {
            return Err(format!(
                "{} categories but only {} category colours",
                labels.len(),
                CATEGORY_COLOURS.len()
            ));
        }
        let index = |v: f64| v.fract() == 0.0 && v >= 0.0 && v < labels.len() as f64;
        if let Some(&v) = panel.values.iter().find(|&&v| v.is_finite() && !index(v)) {
            return Err(format!("value {v} is not a category index (0..{})", labels.len()));
        }
    }
    Ok(())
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

fn heat_layout(panels: &[HeatPanel], columns: usize) -> Result<HeatLayout, String> {
    if panels.is_empty() {
        return Err("heat grid: no panels to draw".to_string());
    }
    if columns == 0 {
        return Err("heat grid: columns must be at least 1".to_string());
    }
    let mut categories: Option<&[String]> = None;
    for (i, p) in panels.iter().enumerate() {
        check_heat_panel(p).map_err(|e| format!("heat grid: panel {i} ({:?}): {e}", p.title))?;
        if let HeatValues::Categorical { labels } = &p.kind {
            match categories {
                None => categories = Some(labels),
                Some(first) if first != labels.as_slice() => {
                    return Err(format!(
                        "heat grid: panel {i} ({:?}): categories {labels:?} differ from {first:?} of an \
                         earlier panel (one legend explains all categorical panels)",
                        p.title
                    ))
                }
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
///
/// [`draw_trajectory_grid`]: super::draw_trajectory_grid
pub fn draw_heat_grid(
    title: &str,
    panels: &[HeatPanel],
    columns: usize,
    png: &Path,
    svg: &Path,
) -> Result<(), PlotError> {
    ensure_font()?;
    let layout = heat_layout(panels, columns).map_err(PlotError::layout(png))?;
    let png_rasters = panels.iter().zip(&layout.scales).map(|(p, &s)| heat_rects(p, s, 1)).collect();
    let svg_rasters = panels.iter().zip(&layout.scales).map(|(p, &s)| svg_heat_rects(p, s).0).collect();
    let png_fig = HeatFigure { title, panels, layout: &layout, rasters: png_rasters };
    let svg_fig = HeatFigure { title, panels, layout: &layout, rasters: svg_rasters };
    render_pair(&png_fig, &svg_fig, png, svg, layout.size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    use crate::atomic;
    use crate::output::plot::colour_bar::COLOUR_BAR_BLOCK_H;
    use crate::output::plot::grid::{GRID_TITLE_H, PANEL_TITLE_H};
    use crate::output::plot::map::PANEL_MAP;
    use crate::output::plot::test_util::{check_outputs, cleanup, grid_panel, png_size, scratch_dir};
    use crate::output::plot::PathEnd;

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

    #[test]
    fn continuous_value_range() {
        assert_eq!(value_range([f64::NAN].iter()), (0.0, 1.0));
        assert_eq!(value_range([3.0, 3.0].iter()), (2.5, 3.5));
        assert_eq!(value_range([f64::INFINITY, -1.0, 2.0].iter()), (-1.0, 2.0));
    }
}
