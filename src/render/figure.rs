//! The PNG of a basin map: the painted pixels (nearest neighbour, one map
//! pixel = `scale x scale` PNG pixels) inside axes in box coordinates, the
//! partners drawn to scale at their starts, a title and a legend with a
//! thumbnail of a final state beside every microstate or packing. Text is
//! one embedded font ([`text`]), so the figure is the same bytes on every
//! machine and in a browser; every text is measured, so titles wrap instead
//! of clipping. Lines and boxes are plotters'.

pub mod raster;
pub mod text;
pub mod thumbnail;

use image::RgbaImage;
use plotters::prelude::*;

use super::legend::{LegendEntry, paint_input};
use crate::error::BasinsError;
use crate::model::Precision;
use crate::model::classify::{Outcome, diameters};
use crate::paint::PixelPainter;
use crate::scene::Scene;
use crate::study::budget::error_budget;
use crate::study::map::{BasinMap, PixelRecord};
use raster::Canvas;
use text::{Across, Down};
pub use thumbnail::Thumbnail;

const TITLE_SIZE: f64 = 17.0;
const TEXT_SIZE: f64 = 14.0;
/// Tick and partner labels: digits only, which render at any size.
const TICK_SIZE: f64 = 12.0;
const MARGIN: i32 = 12;
const TICK_LEN: i32 = 4;
/// Side of a legend thumbnail and of a colour swatch, in pixels.
const THUMB: i32 = 40;
const SWATCH: i32 = 14;
/// Blank between legend columns and between a legend's parts.
const GAP: i32 = 8;
/// At most this many legend columns; past that the legend grows downward.
const LEGEND_MAX_COLUMNS: usize = 4;
/// Default size of the map's longer side, in pixels.
pub const DEFAULT_MAP_PIXELS: u32 = 512;

const INK: RGBColor = RGBColor(25, 25, 25);
const FRAME: RGBColor = RGBColor(90, 90, 90);

fn drawing<E: std::fmt::Display>(e: E) -> BasinsError {
    BasinsError::Format(format!("drawing the map figure: {e}"))
}

/// A partner (fixed disk) at its start, in box coordinates; `diameter` in
/// box units, `None` when no jamming fraction is known to size it.
#[derive(Clone, Debug, PartialEq)]
pub struct Partner {
    pub label: usize,
    pub centre: [f64; 2],
    pub diameter: Option<f64>,
}

/// A legend entry and, for a microstate or packing, its example pixel's
/// final state.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendRow {
    pub entry: LegendEntry,
    pub thumbnail: Option<Thumbnail>,
}

/// Everything [`compose`] draws.
pub struct FigureParts<'a> {
    /// `width x height` RGBA pixels, row 0 at the top (alpha 0: not run).
    pub rgba: &'a [u8],
    /// Pixels to hatch (undetermined ones), row-major; empty: none.
    pub hatch: &'a [bool],
    /// Pixels to lighten (filled, not run), row-major; empty: none.
    pub lighten: &'a [bool],
    pub width: u32,
    pub height: u32,
    /// PNG pixels per map pixel along each side.
    pub scale: u32,
    /// `[x0, x1, y0, y1]`: the box coordinates the map spans (y up).
    pub window: [f64; 4],
    pub partners: &'a [Partner],
    /// Lines above the figure; the first is set larger.
    pub title: &'a [String],
    pub legend: &'a [LegendRow],
    /// Lines under the figure.
    pub caption: &'a [String],
}

/// The partners of `scene` at their starts, sized at packing fraction `phi`.
pub fn partners(scene: &Scene, phi: Option<f64>) -> Vec<Partner> {
    let sigma = phi.map(|phi| diameters(&scene.system, phi));
    (0..scene.system.n())
        .filter(|&label| label != scene.slice.free)
        .zip(&scene.slice.partners)
        .map(|(label, &centre)| Partner {
            label,
            centre,
            diameter: sigma.as_ref().map(|s| s[label]),
        })
        .collect()
}

/// The jamming fraction the partners are drawn at, with what it is: the
/// mean `phi_J` of the map's stable pixels, else the catalogue's first
/// packing's, else none.
pub fn partner_phi(map: &BasinMap) -> Option<(f64, &'static str)> {
    let stable: Vec<f64> = map
        .pixels
        .iter()
        .filter(|p| matches!(p.outcome, Outcome::Stable { .. }))
        .filter_map(|p| p.run.as_ref().map(|r| r.phi))
        .collect();
    if !stable.is_empty() {
        let mean = stable.iter().sum::<f64>() / stable.len() as f64;
        return Some((mean, "the mean phi_J of the stable pixels"));
    }
    map.catalogue
        .packings
        .first()
        .map(|p| (p.phi_j, "phi_J of the catalogue's first packing"))
}

/// Legend rows of `legend` (built from `pixels`), with thumbnails of the
/// example pixels of microstate and packing entries.
pub fn legend_rows(
    scene: &Scene,
    pixels: &[PixelRecord],
    legend: Vec<LegendEntry>,
) -> Vec<LegendRow> {
    legend
        .into_iter()
        .map(|entry| {
            let thumbnail = match entry.kind {
                super::LegendKind::Microstate { .. } | super::LegendKind::Packing(_) => entry
                    .example
                    .and_then(|i| pixels[i].run.as_ref())
                    .map(|r| Thumbnail::of_state(&scene.system, &r.positions, r.phi)),
                _ => None,
            };
            LegendRow { entry, thumbnail }
        })
        .collect()
}

/// Tick spacing: 1, 2 or 5 times a power of ten, about `span / 5` (as the
/// explorer's axes).
fn tick_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// The next round spacing after `step` (1 -> 2 -> 5 -> 10).
fn next_step(step: f64) -> f64 {
    let p = 10f64.powf(step.log10().floor());
    let m = (step / p).round();
    if m < 2.0 {
        2.0 * p
    } else if m < 5.0 {
        5.0 * p
    } else {
        10.0 * p
    }
}

/// Multiples of `step` in `[lo, hi]` with their labels.
fn ticks_every(lo: f64, hi: f64, step: f64) -> Vec<(f64, String)> {
    let digits = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (v, format!("{:.digits$}", if v == 0.0 { 0.0 } else { v }))
        })
        .collect()
}

/// Ticks for an axis `pixels` long, thinned until neighbours are at least
/// `min_spacing(ticks)` pixels apart (labels never overlap on small maps).
fn fitting_ticks(
    lo: f64,
    hi: f64,
    pixels: i32,
    min_spacing: impl Fn(&[(f64, String)]) -> Result<i32, BasinsError>,
) -> Result<Vec<(f64, String)>, BasinsError> {
    let mut step = tick_step(hi - lo);
    loop {
        let t = ticks_every(lo, hi, step);
        let spacing = step / (hi - lo) * pixels as f64;
        if t.len() <= 1 || spacing >= min_spacing(&t)? as f64 {
            return Ok(t);
        }
        step = next_step(step);
    }
}

fn text_width(text: &str, size: f64) -> Result<i32, BasinsError> {
    text::width(text, size)
}

/// A text to draw once plotters' lines are down: (text, anchor point,
/// size, which point of the text the anchor is).
struct Label {
    text: String,
    at: (i32, i32),
    size: f64,
    anchor: (Across, Down),
}

impl Label {
    fn new(text: impl Into<String>, at: (i32, i32), size: f64, anchor: (Across, Down)) -> Label {
        Label {
            text: text.into(),
            at,
            size,
            anchor,
        }
    }
}

/// Height of a line of text of `size`, with its leading.
fn line_height(size: f64) -> i32 {
    (size * 1.3).ceil() as i32
}

/// Break `text` into lines at most `max_w` pixels wide: between " | "
/// separated parts first, then between words. A single word wider than
/// `max_w` stays whole; the caller widens the canvas to it.
fn wrap(text: &str, size: f64, max_w: i32) -> Result<Vec<String>, BasinsError> {
    let mut lines = Vec::new();
    let mut line = String::new();
    let mut push = |line: &mut String, piece: &str, sep: &str| -> Result<(), BasinsError> {
        let joined = if line.is_empty() {
            piece.to_string()
        } else {
            format!("{line}{sep}{piece}")
        };
        if line.is_empty() || text_width(&joined, size)? <= max_w {
            *line = joined;
        } else {
            lines.push(std::mem::replace(line, piece.to_string()));
        }
        Ok(())
    };
    for part in text.split(" | ") {
        if text_width(part, size)? <= max_w {
            push(&mut line, part, " | ")?;
        } else {
            for (k, word) in part.split(' ').enumerate() {
                push(&mut line, word, if k == 0 { " | " } else { " " })?;
            }
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    Ok(lines)
}

/// A title or caption line after wrapping: its text and size.
struct Line {
    text: String,
    size: f64,
}

/// Wrap `texts` (the first at `first_size`, the rest at `rest_size`) to
/// `max_w`; returns the lines and the widest line's width.
fn wrap_all(
    texts: &[String],
    first_size: f64,
    rest_size: f64,
    max_w: i32,
) -> Result<(Vec<Line>, i32), BasinsError> {
    let mut lines = Vec::new();
    let mut widest = 0;
    for (k, t) in texts.iter().enumerate() {
        let size = if k == 0 { first_size } else { rest_size };
        for text in wrap(t, size, max_w)? {
            widest = widest.max(text_width(&text, size)?);
            lines.push(Line { text, size });
        }
    }
    Ok((lines, widest))
}

fn block_height(lines: &[Line]) -> i32 {
    lines.iter().map(|l| line_height(l.size)).sum()
}

/// The figure of `parts`: title, the map in its axes with the partners,
/// the legend to the right, the caption below.
///
/// # Errors
/// [`BasinsError::Format`] when a font cannot be loaded or text not drawn.
pub fn compose(parts: &FigureParts<'_>) -> Result<RgbaImage, BasinsError> {
    let map_w = (parts.width * parts.scale) as i32;
    let map_h = (parts.height * parts.scale) as i32;
    let [x0, x1, y0, y1] = parts.window;

    // Axes: tick labels under and left of the map, axis names beyond them.
    let tick_h = line_height(TICK_SIZE);
    let x_ticks = fitting_ticks(x0, x1, map_w, |t| {
        t.iter()
            .map(|(_, l)| text_width(l, TICK_SIZE))
            .try_fold(0, |m, w| w.map(|w| m.max(w + GAP)))
    })?;
    let y_ticks = fitting_ticks(y0, y1, map_h, |_| Ok(tick_h))?;
    let text_h = line_height(TEXT_SIZE);
    let y_label_w = y_ticks
        .iter()
        .map(|(_, t)| text_width(t, TICK_SIZE))
        .try_fold(0, |m, w| w.map(|w| m.max(w)))?;
    let x_label_w = |k: usize| -> Result<i32, BasinsError> {
        x_ticks
            .get(k)
            .map_or(Ok(0), |(_, t)| text_width(t, TICK_SIZE))
    };
    let y_name_w = text_width("y", TEXT_SIZE)?;
    let left_axis = (TICK_LEN + 3 + y_label_w + GAP + y_name_w + 2).max(x_label_w(0)? / 2 + 2);
    let bottom_axis = TICK_LEN + 3 + tick_h + 2 + text_h;
    let right_overhang = x_label_w(x_ticks.len().saturating_sub(1))? / 2;

    // Legend: rows of [thumbnail] swatch text, in columns beside the map.
    let with_thumbs = parts.legend.iter().any(|r| r.thumbnail.is_some());
    let row_h = if with_thumbs { THUMB + 4 } else { SWATCH + 6 }.max(text_h);
    let thumb_col = if with_thumbs { THUMB + GAP } else { 0 };
    let text_x = thumb_col + SWATCH + GAP;
    let legend_text_w = parts
        .legend
        .iter()
        .map(|r| text_width(&r.entry.text, TEXT_SIZE))
        .try_fold(0, |m, w| w.map(|w| m.max(w)))?;
    let column_w = text_x + legend_text_w;
    let n_rows = parts.legend.len();
    let rows_fit = (((map_h + bottom_axis) / row_h) as usize).max(6);
    let columns = n_rows.div_ceil(rows_fit).clamp(1, LEGEND_MAX_COLUMNS);
    let rows_per_column = n_rows.div_ceil(columns);
    let (legend_w, legend_h) = if n_rows == 0 {
        (0, 0)
    } else {
        (
            columns as i32 * column_w + (columns as i32 - 1) * 2 * GAP,
            rows_per_column as i32 * row_h,
        )
    };
    let legend_gap = if n_rows == 0 { 0 } else { 3 * GAP };
    let content_w = left_axis
        + map_w
        + (right_overhang + 2).max(legend_gap)
        + legend_w.max(if n_rows == 0 { 0 } else { legend_gap });

    // Title and caption wrap to the content's width (at least a readable
    // line); a word wider than that widens the canvas instead of clipping.
    let wrap_w = content_w.max(420);
    let (title, title_w) = wrap_all(parts.title, TITLE_SIZE, TEXT_SIZE, wrap_w)?;
    let (caption, caption_w) = wrap_all(parts.caption, TEXT_SIZE, TEXT_SIZE, wrap_w)?;
    let inner_w = content_w.max(title_w).max(caption_w);
    let title_h = block_height(&title);

    let map_left = MARGIN + left_axis;
    // The top tick label is centred on the map's top edge: leave half a line.
    let map_top = MARGIN + title_h + if title.is_empty() { 0 } else { GAP } + tick_h / 2;
    let body_h = (map_h + bottom_axis).max(legend_h);
    let caption_top = map_top + body_h + if caption.is_empty() { 0 } else { GAP };
    let total_w = (inner_w + 2 * MARGIN) as u32;
    let total_h = (caption_top + block_height(&caption) + MARGIN) as u32;
    let legend_left = map_left + map_w + (right_overhang + 2).max(legend_gap);

    let mut rgb = vec![255u8; total_w as usize * total_h as usize * 3];
    {
        // Pixels first (map, partner rings, thumbnails), text and lines on top.
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: total_w,
            height: total_h,
        };
        draw_map(&mut canvas, parts, map_left, map_top)?;
        for (k, row) in parts.legend.iter().enumerate() {
            if let Some(thumb) = &row.thumbnail {
                let (x, y) = legend_cell(k, rows_per_column, legend_left, map_top, column_w, row_h);
                thumb.draw(
                    &mut canvas,
                    x as i64,
                    (y + (row_h - THUMB) / 2) as i64,
                    THUMB as u32,
                );
            }
        }
    }
    let mut labels = Vec::new();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (total_w, total_h)).into_drawing_area();
        // Lines of text stacked down from `top` at the left margin.
        let block = |labels: &mut Vec<Label>, lines: &[Line], top: i32| {
            let mut y = top;
            for line in lines {
                labels.push(Label::new(
                    line.text.clone(),
                    (MARGIN, y),
                    line.size,
                    (Across::Left, Down::Top),
                ));
                y += line_height(line.size);
            }
        };
        block(&mut labels, &title, MARGIN);

        // Frame just outside the map's pixels; ticks outward from it.
        let (left, top) = (map_left - 1, map_top - 1);
        let (right, bottom) = (map_left + map_w, map_top + map_h);
        root.draw(&Rectangle::new(
            [(left, top), (right, bottom)],
            FRAME.stroke_width(1),
        ))
        .map_err(drawing)?;
        for (v, label) in &x_ticks {
            let px = map_left + ((v - x0) / (x1 - x0) * map_w as f64).round() as i32;
            let px = px.clamp(left, right);
            let px = if px == map_left { left } else { px };
            root.draw(&PathElement::new(
                vec![(px, bottom), (px, bottom + TICK_LEN)],
                INK,
            ))
            .map_err(drawing)?;
            labels.push(Label::new(
                label.clone(),
                (px, bottom + TICK_LEN + 3),
                TICK_SIZE,
                (Across::Center, Down::Top),
            ));
        }
        for (v, label) in &y_ticks {
            let py = map_top + ((y1 - v) / (y1 - y0) * map_h as f64).round() as i32;
            let py = py.clamp(top, bottom);
            let py = if py == map_top { top } else { py };
            root.draw(&PathElement::new(
                vec![(left - TICK_LEN, py), (left, py)],
                INK,
            ))
            .map_err(drawing)?;
            labels.push(Label::new(
                label.clone(),
                (left - TICK_LEN - 3, py),
                TICK_SIZE,
                (Across::Right, Down::Center),
            ));
        }
        labels.push(Label::new(
            "x",
            (map_left + map_w / 2, bottom + TICK_LEN + 3 + tick_h + 2),
            TEXT_SIZE,
            (Across::Center, Down::Top),
        ));
        labels.push(Label::new(
            "y",
            (left - TICK_LEN - 3 - y_label_w - GAP, map_top + map_h / 2),
            TEXT_SIZE,
            (Across::Right, Down::Center),
        ));

        draw_partner_labels(&root, &mut labels, parts, map_left, map_top)?;

        for (k, row) in parts.legend.iter().enumerate() {
            let (x, y) = legend_cell(k, rows_per_column, legend_left, map_top, column_w, row_h);
            let mid = y + row_h / 2;
            let sx = x + thumb_col;
            let c = row.entry.color;
            let fill = if c[3] == 0 {
                RGBColor(240, 240, 240)
            } else {
                RGBColor(c[0], c[1], c[2])
            };
            let corners = [
                (sx, mid - SWATCH / 2),
                (sx + SWATCH - 1, mid + SWATCH / 2 - 1),
            ];
            root.draw(&Rectangle::new(corners, fill.filled()))
                .map_err(drawing)?;
            root.draw(&Rectangle::new(corners, FRAME.stroke_width(1)))
                .map_err(drawing)?;
            labels.push(Label::new(
                row.entry.text.clone(),
                (x + text_x, mid),
                TEXT_SIZE,
                (Across::Left, Down::Center),
            ));
        }

        block(&mut labels, &caption, caption_top);
        root.present().map_err(drawing)?;
    }
    let mut canvas = Canvas {
        rgb: &mut rgb,
        width: total_w,
        height: total_h,
    };
    for label in &labels {
        text::draw(
            &mut canvas,
            &label.text,
            label.at,
            label.size,
            label.anchor,
            [INK.0, INK.1, INK.2],
        )?;
    }
    let rgba = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    Ok(RgbaImage::from_raw(total_w, total_h, rgba).expect("buffer of the image's size"))
}

/// Top-left of legend row `k` (columns fill top to bottom).
fn legend_cell(
    k: usize,
    per_column: usize,
    left: i32,
    top: i32,
    column_w: i32,
    row_h: i32,
) -> (i32, i32) {
    let (col, row) = ((k / per_column) as i32, (k % per_column) as i32);
    (left + col * (column_w + 2 * GAP), top + row * row_h)
}

/// Map pixel coordinates (fractional, y down) of box point `p`.
fn map_point(parts: &FigureParts<'_>, p: [f64; 2]) -> [f64; 2] {
    let [x0, x1, y0, y1] = parts.window;
    let s = parts.scale as f64;
    [
        (p[0] - x0) / (x1 - x0) * parts.width as f64 * s,
        (y1 - p[1]) / (y1 - y0) * parts.height as f64 * s,
    ]
}

/// The map's pixels, exactly (nearest neighbour), and the partners' rings
/// to scale, clipped to the map.
fn draw_map(
    canvas: &mut Canvas<'_>,
    parts: &FigureParts<'_>,
    left: i32,
    top: i32,
) -> Result<(), BasinsError> {
    let (w, h, s) = (parts.width, parts.height, parts.scale);
    if parts.rgba.len() != (w * h * 4) as usize {
        return Err(BasinsError::Format(format!(
            "map figure: {} bytes of pixels for a {w} x {h} map",
            parts.rgba.len()
        )));
    }
    let mut map = vec![0u8; (w * s * h * s * 3) as usize];
    for y in 0..h * s {
        for x in 0..w * s {
            let i = (((y / s) * w + x / s) * 4) as usize;
            let c = &parts.rgba[i..i + 4];
            // Transparent "not run" pixels show as a light checker.
            let c = if c[3] == 0 {
                let v = if ((x / 4) + (y / 4)) % 2 == 0 {
                    235
                } else {
                    250
                };
                [v, v, v]
            } else {
                [c[0], c[1], c[2]]
            };
            let k = ((y / s) * w + x / s) as usize;
            let c = if parts.hatch.get(k) == Some(&true) {
                hatched(c, x, y, s)
            } else {
                c
            };
            // Filled pixels: halfway to white, so the computed ones stand out.
            let c = if parts.lighten.get(k) == Some(&true) {
                c.map(|v| ((v as u16 + 255) / 2) as u8)
            } else {
                c
            };
            let o = ((y * w * s + x) * 3) as usize;
            map[o..o + 3].copy_from_slice(&c);
        }
    }
    {
        let mut on_map = Canvas {
            rgb: &mut map,
            width: w * s,
            height: h * s,
        };
        let [x0, x1, y0, y1] = parts.window;
        for p in parts.partners {
            let c = map_point(parts, p.centre);
            if let Some(d) = p.diameter {
                // Box lengths to pixels along each axis (a non-square window
                // on a square grid draws the disk as an ellipse, to scale).
                let rx = 0.5 * d / (x1 - x0) * (w * s) as f64;
                let ry = 0.5 * d / (y1 - y0) * (h * s) as f64;
                on_map.ring(c, rx, ry, 3.5, [255, 255, 255]);
                on_map.ring(c, rx, ry, 1.5, thumbnail::INK);
            }
            on_map.disk(c, 3.5, [255, 255, 255]);
            on_map.disk(c, 2.5, thumbnail::INK);
        }
    }
    let row_bytes = (w * s * 3) as usize;
    for (y, row) in map.chunks_exact(row_bytes).enumerate() {
        let o = (((top as usize + y) * canvas.width as usize) + left as usize) * 3;
        canvas.rgb[o..o + row_bytes].copy_from_slice(row);
    }
    Ok(())
}

/// The colour `c` of PNG pixel `(x, y)` of an undetermined map pixel:
/// dark diagonal stripes (continuous across neighbours) where a map pixel
/// is at least 3 PNG pixels wide, else darkened as a whole.
fn hatched(c: [u8; 3], x: u32, y: u32, scale: u32) -> [u8; 3] {
    let dark = |c: [u8; 3], k: f32| c.map(|v| (v as f32 * k) as u8);
    if scale < 3 {
        dark(c, 0.45)
    } else if (x + y) % 4 == 0 {
        [20, 20, 20]
    } else {
        c
    }
}

/// The legend line of the hatch: the share of undetermined pixels.
pub fn hatch_legend(summary: &crate::study::map::MapSummary) -> Option<LegendRow> {
    let share = summary.undetermined?;
    Some(LegendRow {
        entry: LegendEntry {
            color: super::legend::HATCH_INK,
            text: super::legend::hatch_text(share.count, share.of),
            kind: super::LegendKind::Undetermined,
            example: None,
        },
        thumbnail: None,
    })
}

/// Each partner's label beside its centre, on a white patch, inside the map.
fn draw_partner_labels(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    labels: &mut Vec<Label>,
    parts: &FigureParts<'_>,
    left: i32,
    top: i32,
) -> Result<(), BasinsError> {
    let (map_w, map_h) = (
        (parts.width * parts.scale) as i32,
        (parts.height * parts.scale) as i32,
    );
    for p in parts.partners {
        let [cx, cy] = map_point(parts, p.centre);
        let (cx, cy) = (cx.round() as i32, cy.round() as i32);
        if !(0..map_w).contains(&cx) || !(0..map_h).contains(&cy) {
            continue;
        }
        let text = p.label.to_string();
        let w = text_width(&text, TICK_SIZE)? + 4;
        let h = line_height(TICK_SIZE) - 2;
        // Up and to the right of the centre, flipped where the map ends.
        let x = if cx + 5 + w <= map_w {
            cx + 5
        } else {
            cx - 5 - w
        };
        let y = if cy - 5 - h >= 0 { cy - 5 - h } else { cy + 5 };
        let (x, y) = (left + x, top + y);
        root.draw(&Rectangle::new(
            [(x, y), (x + w - 1, y + h - 1)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(drawing)?;
        labels.push(Label::new(
            text,
            (x + w / 2, y + h / 2),
            TICK_SIZE,
            (Across::Center, Down::Center),
        ));
    }
    Ok(())
}

/// The PNG figure of `basins map`: the map painted in the scene's colour
/// mode by `painter` (the GPU painter or the CPU twin: the same bytes),
/// scaled by `scale` (default: the longer side fills ~512 px), in axes, the
/// partners to scale, a title, the legend with thumbnails and a caption.
/// The explorer's export calls this too.
pub fn map_figure(
    map: &BasinMap,
    painter: &dyn PixelPainter,
    scale: Option<u32>,
    precision: Precision,
) -> Result<RgbaImage, BasinsError> {
    let scene = &map.scene;
    let summary = map.summary();
    let (field, palette, legend) =
        paint_input(scene, &map.catalogue, &map.pixels, scene.view.color);
    let rgba = painter.paint(&field, &palette)?;
    let scale = scale
        .unwrap_or_else(|| DEFAULT_MAP_PIXELS / scene.slice.width.max(scene.slice.height))
        .max(1);
    let title = vec![
        scene.title.clone(),
        format!(
            "N={} {} free={} {}x{} b_tilde={} {} | {}",
            scene.system.n(),
            scene.system.sizes(),
            scene.slice.free,
            scene.slice.width,
            scene.slice.height,
            scene.protocol.b_tilde,
            scene.protocol.preset_name().unwrap_or("custom"),
            map.engine
        ),
        format!(
            "colour: {} | {} microstates, {} packings, {} unstable, {} failed{}",
            scene.view.color.name(),
            summary.microstates,
            summary.packings,
            summary.unstable,
            summary.failed,
            match summary.undetermined {
                Some(u) => format!(", {} undetermined", u.count),
                None => String::new(),
            }
        ),
        error_budget(&scene.protocol, precision),
    ];
    let phi = partner_phi(map);
    let partners = partners(scene, phi.map(|(phi, _)| phi));
    let mut legend = legend_rows(scene, &map.pixels, legend);
    legend.extend(hatch_legend(&summary));
    let hatch: Vec<bool> = map
        .pixels
        .iter()
        .map(|p| p.determinacy.is_some_and(|d| !d.determined()))
        .collect();
    let mut caption = vec![match phi {
        Some((phi, what)) => format!(
            "Axes: the free disk's start (label {}). Rings: the partners' starts (numbered by label), \
             their diameters at phi = {phi:.4}, {what}.",
            scene.slice.free
        ),
        None => format!(
            "Axes: the free disk's start (label {}). Dots: the partners' starts (numbered by label); \
             no packing was found to size them.",
            scene.slice.free
        ),
    }];
    if legend.iter().any(|r| r.thumbnail.is_some()) {
        caption.push(
            "Thumbnails: a final state of that colour in the unit box, to scale: \
             backbone blue, rattlers red, contacts black."
                .into(),
        );
    }
    if let Some(u) = summary.undetermined {
        caption.push(format!(
            "Hatched: undetermined pixels, whose {} nudged starts (every coordinate moved by {:e}) \
             reach more than one final configuration: {u}.",
            scene.slice.nudges,
            crate::model::nudge::floor_eps(map.precision)
        ));
    }
    let lighten: Vec<bool> = if scene.view.show_filled {
        map.pixels.iter().map(|p| p.filled).collect()
    } else {
        Vec::new()
    };
    if summary.computed < summary.finished {
        caption.push(format!(
            "Boundary refinement: {} of {} pixels run ({:.1}%), the rest filled from their tile's border{}.",
            summary.computed,
            summary.finished,
            100.0 * summary.computed as f64 / summary.finished.max(1) as f64,
            if scene.view.show_filled {
                " (lightened)"
            } else {
                ""
            }
        ));
    }
    compose(&FigureParts {
        rgba: &rgba,
        hatch: &hatch,
        lighten: &lighten,
        width: scene.slice.width,
        height: scene.slice.height,
        scale,
        window: scene.slice.window,
        partners: &partners,
        title: &title,
        legend: &legend,
        caption: &caption,
    })
}

/// The PNG of a diff: every pixel in its class's colour, in axes spanning
/// the slice's window (from the pixel starts), the shares in the legend.
pub fn diff_figure(
    diff: &crate::study::diff::MapDiff,
    starts: &[[f64; 2]],
    scale: Option<u32>,
) -> Result<RgbaImage, BasinsError> {
    use crate::study::diff::{DiffClass, MapDiff};
    let (w, h) = (diff.width, diff.height);
    let at = |k: usize| starts[k];
    // Pixel centres are at (col + 0.5) / w of the window.
    let (first, last) = (at(0), at(starts.len() - 1));
    let dx = if w > 1 {
        (last[0] - first[0]) / (w - 1) as f64
    } else {
        0.0
    };
    let dy = if h > 1 {
        (first[1] - last[1]) / (h - 1) as f64
    } else {
        0.0
    };
    let (dx, dy) = (
        if dx > 0.0 { dx } else { 1.0 / w as f64 },
        if dy > 0.0 { dy } else { 1.0 / h as f64 },
    );
    let window = [
        first[0] - 0.5 * dx,
        last[0] + 0.5 * dx,
        last[1] - 0.5 * dy,
        first[1] + 0.5 * dy,
    ];
    let scale = scale
        .unwrap_or_else(|| DEFAULT_MAP_PIXELS / w.max(h))
        .max(1);
    let classes = [
        (DiffClass::Unchanged, diff.unchanged),
        (DiffClass::ChangedDetermined, diff.changed_determined),
        (DiffClass::ChangedUndetermined, diff.changed_undetermined),
        (DiffClass::ChangedUnknown, diff.changed_unknown),
    ];
    let legend: Vec<LegendRow> = classes
        .iter()
        .filter(|(_, share)| share.count > 0)
        .map(|&(class, share)| LegendRow {
            entry: LegendEntry {
                color: MapDiff::color(class),
                text: format!(
                    "{}  {:.1}%",
                    MapDiff::describe(class),
                    100.0 * share.fraction
                ),
                kind: super::LegendKind::Diff(class),
                example: None,
            },
            thumbnail: None,
        })
        .collect();
    let title = vec![
        "diff of two maps of one slice".to_string(),
        format!("A: {}", diff.a),
        format!("B: {}", diff.b),
        format!(
            "{} compared: {:.1}% changed, {:.1}% where both are determined",
            diff.compared,
            100.0 * diff.changed.fraction,
            100.0 * diff.changed_determined.fraction
        ),
    ];
    let caption = vec![
        "Pixels compared by final configuration (backbone positions), not by packing numbers. \
         Axes: the free disk's start."
            .to_string(),
    ];
    compose(&FigureParts {
        rgba: &diff.rgba(),
        hatch: &[],
        lighten: &[],
        width: w,
        height: h,
        scale,
        window,
        partners: &[],
        title: &title,
        legend: &legend,
        caption: &caption,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers_inside_the_window() {
        let t = ticks_every(0.0, 1.0, tick_step(1.0));
        let values: Vec<&str> = t.iter().map(|(_, s)| s.as_str()).collect();
        assert_eq!(values, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = ticks_every(0.13, 0.31, tick_step(0.31 - 0.13));
        let values: Vec<&str> = t.iter().map(|(_, s)| s.as_str()).collect();
        assert_eq!(values, ["0.15", "0.20", "0.25", "0.30"]);
        assert_eq!(next_step(0.2), 0.5);
        assert_eq!(next_step(0.5), 1.0);
        // On a 64 px axis, labels about 20 px wide plus a gap: every 0.5.
        let t = fitting_ticks(0.0, 1.0, 64, |_| Ok(28)).unwrap();
        let values: Vec<&str> = t.iter().map(|(_, s)| s.as_str()).collect();
        assert_eq!(values, ["0.0", "0.5", "1.0"]);
    }

    #[test]
    fn wrapping_keeps_every_word_and_fits() {
        let text = "a long title | with parts | and more parts that go on and on";
        let lines = wrap(text, TEXT_SIZE, 120).unwrap();
        assert!(lines.len() > 2, "{lines:?}");
        for l in &lines {
            assert!(text_width(l, TEXT_SIZE).unwrap() <= 120, "{l}");
        }
        let words = |s: &str| {
            s.split([' ', '|'])
                .filter(|w| !w.is_empty())
                .collect::<Vec<_>>()
                .join(" ")
        };
        assert_eq!(words(&lines.join(" ")), words(text));
        assert_eq!(wrap("short", TEXT_SIZE, 500).unwrap(), ["short"]);
    }
}
