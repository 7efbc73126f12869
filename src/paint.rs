//! Colouring basin maps: the palette of Fig. 2 and the pixel painter.
//!
//! [`paint_pixels`] is the CPU twin of `shaders/paint.wgsl`: both read the same
//! [`PixelField`] and [`Palette`] and must produce the same bytes.

use serde::{Deserialize, Serialize};

use crate::error::BasinsError;

/// What a pixel's colour shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorMode {
    /// Fig. 2: hue by polarization (a hue family per distinct packing),
    /// saturation by permutation.
    #[default]
    Microstate,
    /// One colour per distinct packing.
    Packing,
    /// `phi_J` on a colour ramp.
    Phi,
    /// MD steps (the cost of the pixel) on a logarithmic colour ramp.
    Steps,
    /// Number of rattlers of the final packing (categorical).
    Rattlers,
}

impl ColorMode {
    pub fn is_scalar(self) -> bool {
        matches!(self, ColorMode::Phi | ColorMode::Steps)
    }
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Microstate => "microstate",
            ColorMode::Packing => "packing",
            ColorMode::Phi => "phi",
            ColorMode::Steps => "steps",
            ColorMode::Rattlers => "rattlers",
        }
    }
}

impl crate::Choice for ColorMode {
    const ALL: &'static [Self] = &[
        ColorMode::Microstate,
        ColorMode::Packing,
        ColorMode::Phi,
        ColorMode::Steps,
        ColorMode::Rattlers,
    ];
    fn name(self) -> &'static str {
        ColorMode::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            ColorMode::Microstate => "Fig. 2: hue by polarization, saturation by permutation",
            ColorMode::Packing => "one colour per distinct packing",
            ColorMode::Phi => "phi_J on a colour ramp",
            ColorMode::Steps => "MD steps on a logarithmic ramp",
            ColorMode::Rattlers => "number of rattlers of the final packing",
        }
    }
}

/// Entries of every palette before the categories.
pub const LABEL_NOT_RUN: u32 = 0;
pub const LABEL_FAILED: u32 = 1;
pub const LABEL_UNSTABLE: u32 = 2;
/// First palette entry of the categories (microstates, packings, ...).
pub const LABEL_FIRST_CATEGORY: u32 = 3;
/// Label of a pixel whose colour comes from its value on the ramp.
pub const LABEL_SCALAR: u32 = u32::MAX;
/// Entries of the scalar ramp, stored after the categories.
pub const RAMP_LEN: usize = 256;

pub const COLOR_NOT_RUN: [u8; 4] = [0, 0, 0, 0];
/// Neutral dark grey: the run failed (relax-failed, stalled, overflow, non-finite).
pub const COLOR_FAILED: [u8; 4] = [64, 64, 64, 255];
/// Neutral light grey: jammed on a saddle (unstable state).
pub const COLOR_UNSTABLE: [u8; 4] = [176, 176, 176, 255];

/// Something that paints a [`PixelField`] into RGBA8 rows (row 0 at the
/// top): [`CpuPainter`] here, the GPU painter in [`crate::gpu::paint`]. Both
/// give the same bytes (tested).
pub trait PixelPainter {
    fn paint(&self, field: &PixelField, palette: &Palette) -> Result<Vec<u8>, BasinsError>;
}

/// The CPU twin of `shaders/paint.wgsl` as a [`PixelPainter`].
pub struct CpuPainter;

impl PixelPainter for CpuPainter {
    fn paint(&self, field: &PixelField, palette: &Palette) -> Result<Vec<u8>, BasinsError> {
        Ok(paint_pixels(field, palette))
    }
}

/// Per-pixel input of the painter, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelField {
    pub width: u32,
    pub height: u32,
    /// Palette entry per pixel, or [`LABEL_SCALAR`] to use `values`.
    pub labels: Vec<u32>,
    /// Scalar per pixel (only read where the label is [`LABEL_SCALAR`]).
    pub values: Vec<f32>,
    /// Values mapped to the ends of the ramp.
    pub range: [f32; 2],
}

/// Colours: special entries, then categories, then the scalar ramp.
#[derive(Clone, Debug, PartialEq)]
pub struct Palette {
    pub colors: Vec<[u8; 4]>,
    /// Index of the first ramp entry.
    pub ramp_offset: u32,
}

/// The colour of one pixel; the exact arithmetic the shader repeats.
#[inline]
pub fn paint_pixel(label: u32, value: f32, range: [f32; 2], palette: &Palette) -> [u8; 4] {
    if label != LABEL_SCALAR {
        return palette.colors[label as usize];
    }
    let span = range[1] - range[0];
    let t = if span > 0.0 {
        (value - range[0]) / span
    } else {
        0.0
    };
    let t = t.clamp(0.0, 1.0);
    let index = ((t * RAMP_LEN as f32) as u32).min(RAMP_LEN as u32 - 1);
    palette.colors[(palette.ramp_offset + index) as usize]
}

/// Paint every pixel (RGBA8, row-major, row 0 at the top).
pub fn paint_pixels(field: &PixelField, palette: &Palette) -> Vec<u8> {
    field
        .labels
        .iter()
        .zip(&field.values)
        .flat_map(|(&label, &value)| paint_pixel(label, value, field.range, palette))
        .collect()
}

/// HSV (all in 0..1) to RGBA8.
pub fn hsv(h: f64, s: f64, v: f64) -> [u8; 4] {
    let h = (h.rem_euclid(1.0)) * 6.0;
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let byte = |u: f64| ((u + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [byte(r), byte(g), byte(b), 255]
}

/// The scalar ramp: a perceptually ordered dark-blue to yellow ramp
/// (viridis-like, built from a few anchors).
pub fn ramp() -> Vec<[u8; 4]> {
    const ANCHORS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    (0..RAMP_LEN)
        .map(|k| {
            let t = k as f64 / (RAMP_LEN - 1) as f64 * (ANCHORS.len() - 1) as f64;
            let i = (t.floor() as usize).min(ANCHORS.len() - 2);
            let f = t - i as f64;
            let c = |ch: usize| (ANCHORS[i][ch] * (1.0 - f) + ANCHORS[i + 1][ch] * f).round() as u8;
            [c(0), c(1), c(2), 255]
        })
        .collect()
}

/// Colour of microstate (packing `p` of `n_packings`, polarization `pol` of
/// `n_pol`, permutation `perm` of `n_perm`): Fig. 2's scheme. With one packing
/// the polarizations share the hue circle; with several, each packing owns a
/// band of hues (its family) and its polarizations split the band.
pub fn microstate_color(
    p: usize,
    n_packings: usize,
    pol: usize,
    n_pol: usize,
    perm: usize,
    n_perm: usize,
) -> [u8; 4] {
    let n_packings = n_packings.max(1);
    let n_pol = n_pol.max(1);
    let band = 1.0 / n_packings as f64;
    let width = if n_packings == 1 { 1.0 } else { 0.75 };
    let hue = (p as f64 + width * (pol as f64 / n_pol as f64)) * band;
    // Saturation from 1 down to 0.25 across the permutations; odd permutations
    // one step darker so neighbouring columns of Fig. 2(c) stay apart.
    let sat = if n_perm <= 1 {
        1.0
    } else {
        1.0 - 0.75 * (perm.min(n_perm - 1) as f64 / (n_perm - 1) as f64)
    };
    let base = if n_packings > 1 && p % 2 == 1 {
        0.8
    } else {
        0.95
    };
    let value = base - 0.12 * (perm % 2) as f64;
    hsv(hue, sat, value)
}

/// Colour of distinct packing `p`; golden-ratio hue steps keep any number of
/// packings apart without knowing how many there are.
pub fn packing_color(p: usize) -> [u8; 4] {
    let hue = (p as f64 * 0.618_033_988_75) % 1.0;
    hsv(hue, 0.75, if p % 2 == 0 { 0.95 } else { 0.75 })
}

/// The three special entries every palette starts with.
pub fn special_colors() -> [[u8; 4]; 3] {
    [COLOR_NOT_RUN, COLOR_FAILED, COLOR_UNSTABLE]
}

/// A palette of the given categories followed by the ramp.
pub fn palette_with(categories: &[[u8; 4]]) -> Palette {
    let mut colors: Vec<[u8; 4]> = special_colors().to_vec();
    colors.extend_from_slice(categories);
    let ramp_offset = colors.len() as u32;
    colors.extend(ramp());
    Palette {
        colors,
        ramp_offset,
    }
}
