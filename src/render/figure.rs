//! The PNG of a basin map: the painted pixels scaled up, the partners' starts
//! marked, a title and a legend that names every colour.

use font8x8::UnicodeFonts;
use image::{Rgba, RgbaImage};

use super::legend::{LegendEntry, paint_input, partner_marks};
use crate::error::BasinsError;
use crate::model::Precision;
use crate::paint::PixelPainter;
use crate::study::budget::error_budget;
use crate::study::map::BasinMap;

const BACKGROUND: Rgba<u8> = Rgba([255, 255, 255, 255]);
const INK: Rgba<u8> = Rgba([20, 20, 20, 255]);
const LINE: u32 = 14;
const MARGIN: u32 = 10;

/// Draw `text` with the 8x8 bitmap font, top-left at `(x, y)`.
pub fn draw_text(img: &mut RgbaImage, x: u32, y: u32, text: &str, color: Rgba<u8>) {
    for (k, ch) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::LATIN_FONTS.get(ch))
            .unwrap_or([0; 8]);
        for (gy, bits) in glyph.iter().enumerate() {
            for gx in 0..8 {
                if bits & (1 << gx) != 0 {
                    let (px, py) = (x + 8 * k as u32 + gx, y + gy as u32);
                    if px < img.width() && py < img.height() {
                        img.put_pixel(px, py, color);
                    }
                }
            }
        }
    }
}

fn fill(img: &mut RgbaImage, x: u32, y: u32, w: u32, h: u32, color: Rgba<u8>) {
    for py in y..(y + h).min(img.height()) {
        for px in x..(x + w).min(img.width()) {
            img.put_pixel(px, py, color);
        }
    }
}

/// A figure: `rgba` (`width x height` pixels, row 0 at the top) scaled by
/// `scale`, `marks` (pixel coordinates in the unscaled map, fractional) drawn
/// as crosses, `title` above, `legend` to the right.
pub fn compose(
    rgba: &[u8],
    width: u32,
    height: u32,
    scale: u32,
    marks: &[[f64; 2]],
    title: &[String],
    legend: &[LegendEntry],
) -> RgbaImage {
    let map_w = width * scale;
    let map_h = height * scale;
    let legend_w = legend
        .iter()
        .map(|e| e.text.chars().count() as u32 * 8 + 22)
        .max()
        .unwrap_or(0);
    let title_w = title
        .iter()
        .map(|t| t.chars().count() as u32 * 8)
        .max()
        .unwrap_or(0);
    let top = MARGIN + title.len() as u32 * LINE + 4;
    let total_w = (MARGIN + map_w + MARGIN + legend_w + MARGIN).max(title_w + 2 * MARGIN);
    let total_h = top + map_h.max(legend.len() as u32 * LINE) + MARGIN;
    let mut img = RgbaImage::from_pixel(total_w, total_h, BACKGROUND);
    for (k, line) in title.iter().enumerate() {
        draw_text(&mut img, MARGIN, MARGIN + k as u32 * LINE, line, INK);
    }
    for y in 0..map_h {
        for x in 0..map_w {
            let i = (((y / scale) * width + x / scale) * 4) as usize;
            let c = [rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]];
            // Transparent "not run" pixels show as a light checker.
            let c = if c[3] == 0 {
                if ((x / 4) + (y / 4)) % 2 == 0 {
                    [235, 235, 235, 255]
                } else {
                    [250, 250, 250, 255]
                }
            } else {
                c
            };
            img.put_pixel(MARGIN + x, top + y, Rgba(c));
        }
    }
    // Frame around the map.
    fill(&mut img, MARGIN - 1, top - 1, map_w + 2, 1, INK);
    fill(&mut img, MARGIN - 1, top + map_h, map_w + 2, 1, INK);
    fill(&mut img, MARGIN - 1, top - 1, 1, map_h + 2, INK);
    fill(&mut img, MARGIN + map_w, top - 1, 1, map_h + 2, INK);
    let arm = (scale * 2).clamp(4, 10) as i64;
    for m in marks {
        let cx = MARGIN as i64 + (m[0] * scale as f64) as i64;
        let cy = top as i64 + (m[1] * scale as f64) as i64;
        for d in -arm..=arm {
            for (px, py) in [(cx + d, cy), (cx, cy + d)] {
                let inside = px >= MARGIN as i64
                    && py >= top as i64
                    && px < (MARGIN + map_w) as i64
                    && py < (top + map_h) as i64;
                if inside {
                    img.put_pixel(px as u32, py as u32, INK);
                }
            }
        }
    }
    let lx = MARGIN + map_w + MARGIN;
    for (k, entry) in legend.iter().enumerate() {
        let y = top + k as u32 * LINE;
        fill(&mut img, lx, y, 12, 10, INK);
        let c = if entry.color[3] == 0 {
            [240, 240, 240, 255]
        } else {
            entry.color
        };
        fill(&mut img, lx + 1, y + 1, 10, 8, Rgba(c));
        draw_text(&mut img, lx + 18, y + 1, &entry.text, INK);
    }
    img
}

/// The PNG figure of `basins map`: the map painted in the scene's colour
/// mode by `painter` (the GPU painter or the CPU twin: the same bytes),
/// scaled by `scale` (default: fills ~512 px), partners marked, a title and
/// the legend. The explorer's export calls this too.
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
    let scale = scale.unwrap_or_else(|| (512 / scene.slice.width.max(scene.slice.height)).max(1));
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
            "colour: {} | {} microstates, {} packings, {} unstable, {} failed",
            scene.view.color.name(),
            summary.microstates,
            summary.packings,
            summary.unstable,
            summary.failed
        ),
        error_budget(&scene.protocol, precision),
    ];
    Ok(compose(
        &rgba,
        scene.slice.width,
        scene.slice.height,
        scale,
        &partner_marks(scene),
        &title,
        &legend,
    ))
}
