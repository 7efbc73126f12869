//! Anti-aliased disks, rings and segments straight into an RGB buffer: the
//! figure's map and thumbnails need shapes at fractional positions and
//! sizes (a disk to scale), which plotters' integer circles round away.

/// An RGB8 buffer, row 0 at the top; drawing outside it is dropped.
pub struct Canvas<'a> {
    pub rgb: &'a mut [u8],
    pub width: u32,
    pub height: u32,
}

impl Canvas<'_> {
    /// Blend `color` over pixel `(x, y)` with coverage `alpha` in `[0, 1]`.
    pub fn blend(&mut self, x: i64, y: i64, color: [u8; 3], alpha: f64) {
        if alpha <= 0.0 || x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let a = alpha.min(1.0);
        let i = 3 * (y as usize * self.width as usize + x as usize);
        for (c, &v) in self.rgb[i..i + 3].iter_mut().zip(&color) {
            *c = (*c as f64 * (1.0 - a) + v as f64 * a).round() as u8;
        }
    }

    /// Cover every pixel of the box `[lo, hi]` (pixel coordinates, clipped)
    /// with `coverage(pixel centre)`.
    fn shade(
        &mut self,
        lo: [f64; 2],
        hi: [f64; 2],
        color: [u8; 3],
        coverage: impl Fn(f64, f64) -> f64,
    ) {
        let x_lo = lo[0].floor().max(0.0) as i64;
        let y_lo = lo[1].floor().max(0.0) as i64;
        let x_hi = hi[0].ceil().min(self.width as f64) as i64;
        let y_hi = hi[1].ceil().min(self.height as f64) as i64;
        for y in y_lo..y_hi {
            for x in x_lo..x_hi {
                let a = coverage(x as f64 + 0.5, y as f64 + 0.5);
                self.blend(x, y, color, a);
            }
        }
    }

    /// A filled disk of radius `r` (pixels) centred at `c` (pixel coordinates,
    /// a pixel's centre at `+0.5`).
    pub fn disk(&mut self, c: [f64; 2], r: f64, color: [u8; 3]) {
        let pad = r + 1.0;
        self.shade(
            [c[0] - pad, c[1] - pad],
            [c[0] + pad, c[1] + pad],
            color,
            |x, y| (r + 0.5 - (x - c[0]).hypot(y - c[1])).clamp(0.0, 1.0),
        );
    }

    /// The outline of the ellipse with semi-axes `rx`, `ry` about `c`, a line
    /// `width` pixels wide centred on it (a circle when `rx == ry`).
    pub fn ring(&mut self, c: [f64; 2], rx: f64, ry: f64, width: f64, color: [u8; 3]) {
        let pad = 0.5 * width + 1.0;
        let (ax, ay) = (rx + pad, ry + pad);
        self.shade(
            [c[0] - ax, c[1] - ay],
            [c[0] + ax, c[1] + ay],
            color,
            |x, y| {
                let (u, v) = (x - c[0], y - c[1]);
                // Distance to the ellipse to first order: f / |grad f|.
                let f = (u / rx).powi(2) + (v / ry).powi(2) - 1.0;
                let grad = 2.0 * ((u / (rx * rx)).powi(2) + (v / (ry * ry)).powi(2)).sqrt();
                let d = if grad > 0.0 { f / grad } else { rx.min(ry) };
                (0.5 * width + 0.5 - d.abs()).clamp(0.0, 1.0)
            },
        );
    }

    /// A straight line from `a` to `b`, `width` pixels wide, round ends.
    pub fn segment(&mut self, a: [f64; 2], b: [f64; 2], width: f64, color: [u8; 3]) {
        let pad = 0.5 * width + 1.0;
        let lo = [a[0].min(b[0]) - pad, a[1].min(b[1]) - pad];
        let hi = [a[0].max(b[0]) + pad, a[1].max(b[1]) + pad];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        self.shade(lo, hi, color, |x, y| {
            let t = if len2 > 0.0 {
                (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (x - a[0] - t * dx).hypot(y - a[1] - t * dy);
            (0.5 * width + 0.5 - d).clamp(0.0, 1.0)
        });
    }

    /// A filled axis-aligned rectangle of whole pixels, clipped.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3]) {
        for py in y..y + h {
            for px in x..x + w {
                self.blend(px, py, color, 1.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disk_covers_its_area_and_stays_inside_the_buffer() {
        let (w, h) = (40u32, 30u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: w,
            height: h,
        };
        // Half of it lies beyond the left edge: clipped, no panic.
        canvas.disk([0.0, 15.0], 10.0, [0, 0, 0]);
        let ink: f64 = rgb.chunks(3).map(|p| (255 - p[0]) as f64 / 255.0).sum();
        let half_area = 0.5 * std::f64::consts::PI * 100.0;
        assert!(
            (ink - half_area).abs() < 0.02 * half_area,
            "{ink} vs {half_area}"
        );
    }

    #[test]
    fn a_ring_is_hollow() {
        let (w, h) = (41u32, 41u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        let mut canvas = Canvas {
            rgb: &mut rgb,
            width: w,
            height: h,
        };
        canvas.ring([20.5, 20.5], 15.0, 15.0, 1.0, [0, 0, 0]);
        let at = |x: usize, y: usize| rgb[3 * (y * w as usize + x)];
        assert_eq!(at(20, 20), 255, "centre stays white");
        assert!(at(35, 20) < 60, "the ring passes through (35.5, 20.5)");
        let ink: f64 = rgb.chunks(3).map(|p| (255 - p[0]) as f64 / 255.0).sum();
        let length = 2.0 * std::f64::consts::PI * 15.0;
        assert!((ink - length).abs() < 0.05 * length, "{ink} vs {length}");
    }
}
