//! The map figure's text: DejaVu Sans, embedded (`assets/fonts`), laid out
//! and rasterised by `ab_glyph` straight into the figure's RGB buffer.
//!
//! Why not plotters' text: it asks the system for a font (fontconfig), so a
//! figure depends on the fonts a machine has, and in a browser it draws no
//! text into a bitmap at all (it panicked). One embedded font and a
//! rasteriser in plain f32 arithmetic (IEEE, no fused multiply-add on either
//! target) make `basins map`'s PNG and the web page's download the same
//! bytes. The paper's plots ([`crate::plots`]) stay on plotters' charts.

use std::sync::LazyLock;

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};

use super::raster::Canvas;
use crate::error::BasinsError;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

static FONT: LazyLock<Result<FontRef<'static>, String>> = LazyLock::new(|| {
    FontRef::try_from_slice(FONT_BYTES).map_err(|e| format!("the embedded font: {e}"))
});

fn font() -> Result<&'static FontRef<'static>, BasinsError> {
    FONT.as_ref().map_err(|e| BasinsError::Format(e.clone()))
}

/// Where a text's anchor point lies on it, across.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Across {
    Left,
    Center,
    Right,
}

/// Where a text's anchor point lies on it, down: the top of its line
/// (the font's ascent) or the middle of ascent and descent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Down {
    Top,
    Center,
}

/// `ab_glyph`'s scale for an em of `size` pixels (its `PxScale` is the
/// ascent-to-descent height, as font-kit's sizes are not).
fn scale_for(font: &FontRef<'_>, size: f64) -> PxScale {
    let em = font.units_per_em().unwrap_or(2048.0);
    PxScale::from(size as f32 * font.height_unscaled() / em)
}

/// The glyphs of `text` on a baseline at y = 0 from x = 0, kerned, and the
/// advance of the whole line.
fn layout(font: &FontRef<'_>, text: &str, size: f64) -> (Vec<Glyph>, f32) {
    let scale = scale_for(font, size);
    let scaled = font.as_scaled(scale);
    let mut glyphs = Vec::with_capacity(text.len());
    let mut caret = 0.0f32;
    let mut previous = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(scale, point(caret, 0.0)));
        caret += scaled.h_advance(id);
        previous = Some(id);
    }
    (glyphs, caret)
}

/// Width of `text` at `size` (em in pixels), whole pixels.
pub fn width(text: &str, size: f64) -> Result<i32, BasinsError> {
    Ok(layout(font()?, text, size).1.ceil() as i32)
}

/// Draw `text` at `size` in `color` with its anchor (`across`, `down`) at
/// `at`, anti-aliased over what the canvas holds.
pub fn draw(
    canvas: &mut Canvas<'_>,
    text: &str,
    at: (i32, i32),
    size: f64,
    (across, down): (Across, Down),
    color: [u8; 3],
) -> Result<(), BasinsError> {
    let font = font()?;
    let scaled = font.as_scaled(scale_for(font, size));
    let (glyphs, advance) = layout(font, text, size);
    let width = advance.ceil();
    let left = at.0 as f32
        - match across {
            Across::Left => 0.0,
            Across::Center => (width / 2.0).floor(),
            Across::Right => width,
        };
    let baseline = at.1 as f32
        + match down {
            Down::Top => scaled.ascent().ceil(),
            // descent is negative: the middle of the line's ink band.
            Down::Center => ((scaled.ascent() + scaled.descent()) / 2.0).round(),
        };
    for mut glyph in glyphs {
        // `left` and `baseline` are whole pixels: the same text is the same
        // ink wherever it is drawn.
        glyph.position = point(left + glyph.position.x, baseline);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue; // a space
        };
        let bounds = outline.px_bounds();
        let (x0, y0) = (bounds.min.x as i64, bounds.min.y as i64);
        outline.draw(|x, y, coverage| {
            canvas.blend(x0 + x as i64, y0 + y as i64, color, f64::from(coverage));
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ink(text: &str, size: f64, anchor: (Across, Down)) -> (Vec<u8>, u32, u32) {
        ink_at(text, (100, 30), size, anchor)
    }

    /// `text` drawn black at `origin` on a white 200 x 60 canvas.
    fn ink_at(
        text: &str,
        origin: (i32, i32),
        size: f64,
        anchor: (Across, Down),
    ) -> (Vec<u8>, u32, u32) {
        let (w, h) = (200u32, 60u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: w,
            height: h,
        };
        draw(&mut canvas, text, origin, size, anchor, [0, 0, 0]).unwrap();
        (rgb, w, h)
    }

    /// Columns and rows that hold ink: (first, last) of each.
    fn ink_box(rgb: &[u8], w: u32, h: u32) -> Option<((u32, u32), (u32, u32))> {
        let mut b: Option<((u32, u32), (u32, u32))> = None;
        for y in 0..h {
            for x in 0..w {
                if rgb[(3 * (y * w + x)) as usize] < 128 {
                    let ((x0, x1), (y0, y1)) = b.unwrap_or(((x, x), (y, y)));
                    b = Some(((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))));
                }
            }
        }
        b
    }

    #[test]
    fn widths_grow_with_text_and_size_and_kerning_applies() {
        let a = width("basins", 14.0).unwrap();
        assert!(a > 30 && a < 60, "{a}");
        assert!(width("basins map", 14.0).unwrap() > a);
        assert!(width("basins", 28.0).unwrap() >= 2 * a - 2);
        assert_eq!(width("", 14.0).unwrap(), 0);
        // DejaVu Sans kerns "AV": narrower than its letters apart.
        assert!(width("AV", 20.0).unwrap() < width("A", 20.0).unwrap() + width("V", 20.0).unwrap());
    }

    #[test]
    fn anchors_put_the_ink_where_they_say() {
        let (rgb, w, h) = ink("x = 0.5", 14.0, (Across::Left, Down::Top));
        let ((x0, x1), (y0, _)) = ink_box(&rgb, w, h).expect("ink");
        assert!((100..=102).contains(&x0), "{x0}");
        assert!(x1 > 120, "{x1}");
        assert!((30..40).contains(&y0), "{y0}");
        let (rgb, w, h) = ink("x = 0.5", 14.0, (Across::Right, Down::Center));
        let ((_, x1), (y0, y1)) = ink_box(&rgb, w, h).expect("ink");
        assert!((96..=100).contains(&x1), "{x1}");
        assert!(y0 < 30 && y1 > 26, "{y0}..{y1}");
        let (rgb, w, h) = ink("mmmm", 14.0, (Across::Center, Down::Center));
        let ((x0, x1), _) = ink_box(&rgb, w, h).expect("ink");
        assert!(((x0 + x1) as i32 / 2 - 100).abs() <= 2, "{x0}..{x1}");
    }

    #[test]
    fn the_same_text_is_the_same_pixels_anywhere_and_every_time() {
        let (a, w, _) = ink("Fig. 2", 17.0, (Across::Left, Down::Top));
        let (b, _, _) = ink("Fig. 2", 17.0, (Across::Left, Down::Top));
        assert_eq!(a, b);
        // Moved by whole pixels: the same ink, moved.
        let (rgb, _, _) = ink_at("Fig. 2", (103, 31), 17.0, (Across::Left, Down::Top));
        for y in 0..50u32 {
            for x in 0..190u32 {
                let i = (3 * (y * w + x)) as usize;
                let j = (3 * ((y + 1) * w + x + 3)) as usize;
                assert_eq!(a[i], rgb[j], "pixel ({x}, {y})");
            }
        }
    }
}
