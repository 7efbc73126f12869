//! Golden images: compare a rendered image with a committed PNG within a
//! tolerance; on failure write `-actual.png` and `-diff.png` beside the
//! reference; `BASINS_BLESS=1` writes the reference instead.

use std::path::{Path, PathBuf};

/// Environment variable that re-blesses golden images (`BASINS_BLESS=1`).
pub const BLESS_ENV: &str = "BASINS_BLESS";

/// A committed reference image under `tests/golden/`.
pub fn golden_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// Write `img` as compactly as PNG allows (references are committed): RGB
/// when it is opaque, best compression.
pub fn save_small(img: &image::RgbaImage, path: &Path) {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let encoder = PngEncoder::new_with_quality(file, CompressionType::Best, FilterType::Adaptive);
    let (w, h) = img.dimensions();
    if img.pixels().all(|p| p.0[3] == 255) {
        let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
        encoder
            .write_image(rgb.as_raw(), w, h, image::ExtendedColorType::Rgb8)
            .unwrap();
    } else {
        encoder
            .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgba8)
            .unwrap();
    }
}

/// Pixels of `img` that differ from `reference` by more than `max_diff` in
/// any channel, and a picture of them (red on transparent).
pub fn differing_pixels(
    img: &image::RgbaImage,
    reference: &image::RgbaImage,
    max_diff: u8,
) -> (usize, image::RgbaImage) {
    let mut diff = image::RgbaImage::new(img.width(), img.height());
    let mut bad = 0;
    for (x, y, p) in img.enumerate_pixels() {
        let q = reference.get_pixel(x, y);
        let d =
            p.0.iter()
                .zip(q.0)
                .map(|(a, b)| a.abs_diff(b))
                .max()
                .unwrap();
        if d > max_diff {
            bad += 1;
            diff.put_pixel(x, y, image::Rgba([255, 0, 0, 255]));
        }
    }
    (bad, diff)
}

/// Assert `img` matches the PNG at `golden`: at most `max_diff` per channel
/// on all but at most `max_bad` pixels, and the same dimensions.
///
/// # Panics
/// When they differ (after writing `<stem>-actual.png` and `<stem>-diff.png`
/// beside `golden`), or when `golden` cannot be read.
pub fn assert_golden(img: &image::RgbaImage, golden: &Path, max_diff: u8, max_bad: usize) {
    if std::env::var(BLESS_ENV).as_deref() == Ok("1") {
        save_small(img, golden);
        eprintln!("blessed {}", golden.display());
        return;
    }
    let reference = image::open(golden)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with {BLESS_ENV}=1)", golden.display()))
        .to_rgba8();
    let stem = golden.with_extension("");
    let actual = PathBuf::from(format!("{}-actual.png", stem.display()));
    if reference.dimensions() != img.dimensions() {
        img.save(&actual).unwrap();
        panic!(
            "{}: {:?} expected, {:?} drawn (see {})",
            golden.display(),
            reference.dimensions(),
            img.dimensions(),
            actual.display()
        );
    }
    let (bad, diff) = differing_pixels(img, &reference, max_diff);
    if bad > max_bad {
        img.save(&actual).unwrap();
        diff.save(format!("{}-diff.png", stem.display())).unwrap();
        panic!(
            "{}: {bad} pixels differ by more than {max_diff} (at most {max_bad} may; see {})",
            golden.display(),
            actual.display()
        );
    }
}
