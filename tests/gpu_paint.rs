//! The GPU painter against `crate::paint::paint_pixels`, byte for byte, and
//! the readback helper's row padding.

mod common;

use basins::gpu::paint::{Painter, read_texture_rgba8};
use basins::gpu::{DeviceRequest, paint_on_gpu};
use basins::paint::{
    LABEL_FAILED, LABEL_FIRST_CATEGORY, LABEL_NOT_RUN, LABEL_SCALAR, LABEL_UNSTABLE, PixelField,
    microstate_color, paint_pixels, palette_with,
};
use common::test_context;

/// A `width x height` field cycling through every label kind and a spread
/// of scalar values: inside the range, on bin edges, at and beyond both
/// ends, infinities and NaN.
fn field(width: u32, height: u32, range: [f32; 2], categories: u32) -> PixelField {
    let specials = [
        range[0],
        range[1],
        range[0] - 1.0,
        range[1] + 1.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -0.0,
        // Bin edges: t * 256 an integer.
        range[0] + (range[1] - range[0]) * (17.0 / 256.0),
        range[0] + (range[1] - range[0]) * (255.0 / 256.0),
    ];
    let pixels = (width * height) as usize;
    let mut labels = Vec::with_capacity(pixels);
    let mut values = Vec::with_capacity(pixels);
    for k in 0..pixels {
        let label = match k % 7 {
            0 => LABEL_NOT_RUN,
            1 => LABEL_FAILED,
            2 => LABEL_UNSTABLE,
            3 => LABEL_FIRST_CATEGORY + (k as u32 / 7) % categories,
            _ => LABEL_SCALAR,
        };
        let value = if k % 11 < specials.len() && k % 3 == 0 {
            specials[k % 11]
        } else {
            // A smooth sweep slightly wider than the range.
            let t = (k as f32 * 0.618_034).fract() * 1.2 - 0.1;
            range[0] + t * (range[1] - range[0])
        };
        labels.push(label);
        values.push(value);
    }
    PixelField {
        width,
        height,
        labels,
        values,
        range,
    }
}

fn categories(n: u32) -> Vec<[u8; 4]> {
    (0..n as usize)
        .map(|k| microstate_color(0, 1, k % 4, 4, k / 4, 6))
        .collect()
}

#[test]
fn gpu_paint_equals_cpu_paint_byte_for_byte() {
    let Some(ctx) = test_context(DeviceRequest::default()) else {
        return;
    };
    let cats = 24;
    let palette = palette_with(&categories(cats));
    // 37 columns: rows of 148 bytes, padded to 256 on the device; 64 columns:
    // exactly 256; a zero-width range; a log-step-like range.
    let cases = [
        (37, 23, [0.55f32, 0.62]),
        (64, 4, [0.0, 1.0]),
        (5, 3, [2.0, 2.0]),
        (33, 9, [3.0, 7.5]),
    ];
    for (w, h, range) in cases {
        let f = field(w, h, range, cats);
        let cpu = paint_pixels(&f, &palette);
        let gpu = paint_on_gpu(&ctx, &f, &palette).expect("GPU painting");
        assert_eq!(gpu.len(), cpu.len(), "{w}x{h}: byte count");
        let bad: Vec<usize> = (0..cpu.len() / 4)
            .filter(|&p| cpu[4 * p..4 * p + 4] != gpu[4 * p..4 * p + 4])
            .collect();
        assert!(
            bad.is_empty(),
            "{w}x{h} range {range:?}: {} pixels differ, first at {} (label {}, value {}): cpu {:?} gpu {:?}",
            bad.len(),
            bad[0],
            f.labels[bad[0]],
            f.values[bad[0]],
            &cpu[4 * bad[0]..4 * bad[0] + 4],
            &gpu[4 * bad[0]..4 * bad[0] + 4]
        );
    }
}

#[test]
fn painter_is_reused_and_texture_stays_readable() {
    let Some(ctx) = test_context(DeviceRequest::default()) else {
        return;
    };
    let palette = palette_with(&categories(3));
    let painter = Painter::new(&ctx).expect("painter");
    let a = field(9, 9, [0.0, 1.0], 3);
    let b = field(16, 2, [0.0, 1.0], 3);
    let ta = painter.paint(&ctx, &a, &palette).expect("first");
    let tb = painter.paint(&ctx, &b, &palette).expect("second");
    assert_eq!((tb.width, tb.height), (16, 2));
    assert_eq!(
        read_texture_rgba8(&ctx, &ta.texture).unwrap(),
        paint_pixels(&a, &palette)
    );
    assert_eq!(
        read_texture_rgba8(&ctx, &tb.texture).unwrap(),
        paint_pixels(&b, &palette)
    );
}

#[test]
fn bad_fields_are_refused_not_panicked() {
    let Some(ctx) = test_context(DeviceRequest::default()) else {
        return;
    };
    let palette = palette_with(&categories(2));
    let mut f = field(4, 4, [0.0, 1.0], 2);
    f.labels[5] = palette.colors.len() as u32;
    let err = paint_on_gpu(&ctx, &f, &palette).unwrap_err().to_string();
    assert!(err.contains("past the palette"), "{err}");
    let mut f = field(4, 4, [0.0, 1.0], 2);
    f.values.pop();
    assert!(paint_on_gpu(&ctx, &f, &palette).is_err());
    let empty = PixelField {
        width: 0,
        height: 0,
        labels: vec![],
        values: vec![],
        range: [0.0, 1.0],
    };
    assert!(paint_on_gpu(&ctx, &empty, &palette).is_err());
}
