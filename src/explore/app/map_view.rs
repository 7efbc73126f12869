//! The central map: the texture with axes and partner marks, zoom with the
//! wheel, pan and partner dragging with the pointer, hover to inspect and
//! click to replay a pixel.

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};

use super::ExplorerApp;
use crate::explore::view::{self, BoxToScreen};
use crate::model::classify::Outcome;

impl ExplorerApp {
    /// Where partner `k` is drawn on screen (last frame), if it is in view.
    pub fn partner_screen_pos(&self, k: usize) -> Option<Pos2> {
        let t = self.last_map?;
        let p = self.session.scene().slice.partners.get(k)?;
        let q = t.to_screen(p[0], p[1]);
        t.rect.contains(q).then_some(q)
    }

    /// Screen position of box point `p` on the map (last frame).
    pub fn box_to_screen(&self, p: [f64; 2]) -> Option<Pos2> {
        self.last_map.map(|t| t.to_screen(p[0], p[1]))
    }

    /// The map rectangle for the window's aspect in the space `avail`,
    /// leaving room for the axes.
    fn map_rect(&self, avail: Rect) -> Rect {
        let w = self.session.scene().slice.window;
        let aspect = ((w[1] - w[0]) / (w[3] - w[2])) as f32;
        let room = avail.shrink2(vec2(24.0, 14.0));
        let room = Rect::from_min_max(room.min + vec2(24.0, 0.0), room.max - vec2(0.0, 14.0));
        let (mut width, mut height) = (room.width(), room.width() / aspect);
        if height > room.height() {
            height = room.height();
            width = height * aspect;
        }
        Rect::from_center_size(room.center(), vec2(width.max(16.0), height.max(16.0)))
    }

    pub(super) fn map_ui(&mut self, ui: &mut egui::Ui) {
        let avail = ui.available_rect_before_wrap();
        let rect = self.map_rect(avail);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        let scene = self.session.scene().clone();
        let mut window = scene.slice.window;
        // While panning, show the old texture shifted.
        let shown_window = [
            window[0] - self.pan_offset[0],
            window[1] - self.pan_offset[0],
            window[2] - self.pan_offset[1],
            window[3] - self.pan_offset[1],
        ];
        let t = BoxToScreen {
            rect,
            window: shown_window,
        };
        let painter = ui.painter_at(avail);
        painter.rect_filled(rect, 0.0, Color32::from_gray(235));
        if let Some(id) = self.texture.id() {
            let img_rect = Rect::from_min_max(
                t.to_screen(window[0], window[3]),
                t.to_screen(window[1], window[2]),
            );
            ui.painter_at(rect).image(
                id,
                img_rect,
                Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        let (w, h) = (scene.slice.width, scene.slice.height);
        let px = rect.width() / w as f32;
        if self.dot_rattlers && px >= 4.0 {
            for p in self.session.finished_pixels() {
                // Packings only: a saddle state's "rattlers" belong to no packing.
                if matches!(p.outcome, Outcome::Stable { .. }) && p.n_rattlers.unwrap_or(0) > 0 {
                    let c = t.to_screen(p.start[0], p.start[1]);
                    painter.circle_filled(c, (px * 0.18).min(3.0), Color32::BLACK);
                }
            }
        }
        self.determinacy_overlay(&painter, &t);
        view::draw_axes(&painter, &t, ui.visuals().text_color());
        self.last_map = Some(BoxToScreen { rect, window });

        // Partners: drawn at their starts, draggable.
        let pointer = response.interact_pointer_pos().or(response.hover_pos());
        let partner_screen: Vec<Pos2> = scene
            .slice
            .partners
            .iter()
            .map(|p| t.to_screen(p[0], p[1]))
            .collect();
        let press = ui.ctx().input(|i| i.pointer.press_origin());
        if response.drag_started_by(egui::PointerButton::Primary)
            && let Some(pos) = press.or(pointer)
        {
            let near = partner_screen
                .iter()
                .enumerate()
                .map(|(k, q)| (k, q.distance(pos)))
                .filter(|(_, d)| *d < 12.0)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match near {
                Some((k, _)) => self.drag = Some((k, scene.slice.partners[k])),
                None => self.pan = Some(t.to_box(pos)),
            }
        }
        if response.dragged()
            && let Some(pos) = pointer
        {
            if let Some((k, _)) = self.drag {
                let b = t.to_box(pos);
                self.drag = Some((k, [b[0].clamp(0.0, 1.0), b[1].clamp(0.0, 1.0)]));
            } else if let Some(start) = self.pan {
                let b = BoxToScreen { rect, window }.to_box(pos);
                self.pan_offset = [b[0] - start[0], b[1] - start[1]];
            }
        }
        if response.drag_stopped() {
            let mut edited = scene.clone();
            if let Some((k, p)) = self.drag.take() {
                edited.slice.partners[k] = p;
            }
            if self.pan.take().is_some() {
                // Whole pixels, so that the pixels still in view are reused.
                window = pan_window_by_pixels(window, self.pan_offset, w, h);
                edited.slice.window = window;
                self.pan_offset = [0.0, 0.0];
            }
            self.apply_scene(edited);
        }
        let labels: Vec<usize> = (0..scene.system.n())
            .filter(|&l| l != scene.slice.free)
            .collect();
        for (k, q) in partner_screen.iter().enumerate() {
            let q = match self.drag {
                Some((d, p)) if d == k => t.to_screen(p[0], p[1]),
                _ => *q,
            };
            if !rect.expand(1.0).contains(q) {
                continue;
            }
            painter.circle(q, 7.0, view::PARTNER, Stroke::new(1.5, view::INK));
            painter.text(
                q,
                egui::Align2::CENTER_CENTER,
                labels[k].to_string(),
                egui::FontId::monospace(10.0),
                view::INK,
            );
        }

        // Zoom with the wheel about the pointer: recompute the window at
        // full resolution.
        if response.hovered() {
            let scroll = ui.ctx().input(|i| i.smooth_scroll_delta.y);
            if scroll.abs() > 0.5
                && let Some(pos) = response.hover_pos()
            {
                let factor = (-scroll as f64 * 0.004).exp();
                let mut edited = scene.clone();
                edited.slice.window = zoom_window(window, t.to_box(pos), factor);
                self.apply_scene(edited);
            }
        }

        // Hover: inspect the pixel; click: replay it.
        let hover_pixel = response.hover_pos().and_then(|pos| pixel_at(&t, w, h, pos));
        if let Some((col, row)) = hover_pixel
            && self.drag.is_none()
            && self.pan.is_none()
        {
            self.inspect(col, row);
            let cell = Rect::from_min_size(
                t.to_screen(
                    window[0] + col as f64 / w as f64 * (window[1] - window[0]),
                    window[3] - row as f64 / h as f64 * (window[3] - window[2]),
                ),
                vec2(px, rect.height() / h as f32),
            );
            painter.rect_stroke(
                cell,
                0.0,
                Stroke::new(1.0, Color32::BLACK),
                egui::StrokeKind::Outside,
            );
        }
        if response.clicked()
            && let Some((col, row)) = hover_pixel.or_else(|| {
                response
                    .interact_pointer_pos()
                    .and_then(|pos| pixel_at(&t, w, h, pos))
            })
        {
            self.start_replay(col, row);
        }
    }
}

/// Smallest window side: far below any basin feature, far above rounding.
const MIN_SPAN: f64 = 1e-6;

/// Scale window `w` by `factor` about the box point `at`, kept inside the box.
pub fn zoom_window(w: [f64; 4], at: [f64; 2], factor: f64) -> [f64; 4] {
    let span = |lo: f64, hi: f64, c: f64| -> (f64, f64) {
        let size = ((hi - lo) * factor).clamp(MIN_SPAN, 1.0);
        let f = ((c - lo) / (hi - lo)).clamp(0.0, 1.0);
        let mut a = c - f * size;
        a = a.clamp(0.0, 1.0 - size);
        (a, (a + size).min(1.0))
    };
    let (x0, x1) = span(w[0], w[1], at[0]);
    let (y0, y1) = span(w[2], w[3], at[1]);
    [x0, x1, y0, y1]
}

/// The grid's pitch along one axis: `(lo, hi)` cut into `n` pixels.
fn pitch(lo: f64, hi: f64, n: u32) -> f64 {
    (hi - lo) / f64::from(n.max(1))
}

/// Shift window `w` by the whole number of pixels of its `cols x rows` grid
/// nearest to `-offset`, inside the box: the new grid's starts are starts
/// of the old one (to rounding), so the session reuses those pixels.
pub fn pan_window_by_pixels(w: [f64; 4], offset: [f64; 2], cols: u32, rows: u32) -> [f64; 4] {
    let shift = |lo: f64, hi: f64, d: f64, n: u32| -> (f64, f64) {
        let p = pitch(lo, hi, n);
        let size = hi - lo;
        // Whole pixels that keep the window inside [0, 1].
        let most = (lo / p + 1e-9).floor();
        let least = ((hi - 1.0) / p - 1e-9).ceil();
        let k = (d / p).round().clamp(least.min(0.0), most.max(0.0));
        let a = lo - k * p;
        (a, a + size)
    };
    let (x0, x1) = shift(w[0], w[1], offset[0], cols);
    let (y0, y1) = shift(w[2], w[3], offset[1], rows);
    [x0, x1, y0, y1]
}

/// Zoom window `w` in or out by 3 about the box point `at`, keeping its
/// `cols x rows` grid nested: zoomed in, every third pixel of the new grid
/// (columns and rows `3k + 1`) starts where an old pixel did; zoomed out,
/// every old pixel whose column and row are `3k + 1` of the new grid's
/// cells is one. The session reuses those. `None` where the box leaves no
/// room for a nested window (zooming out past the box).
pub fn zoom_window_by_three(
    w: [f64; 4],
    at: [f64; 2],
    cols: u32,
    rows: u32,
    zoom_in: bool,
) -> Option<[f64; 4]> {
    let span = |lo: f64, hi: f64, c: f64, n: u32| -> Option<(f64, f64)> {
        let p = pitch(lo, hi, n);
        let size = hi - lo;
        let new = if zoom_in { size / 3.0 } else { 3.0 * size };
        if !(MIN_SPAN..=1.0).contains(&new) {
            return None;
        }
        // The new low edge is the old one moved by whole old pixels `a`,
        // as close to centring `c` as the box allows.
        let wanted = ((c - 0.5 * new - lo) / p).round();
        let least = (-lo / p - 1e-9).ceil();
        let most = ((1.0 - new - lo) / p + 1e-9).floor();
        if least > most {
            return None;
        }
        let a = lo + wanted.clamp(least, most) * p;
        Some((a, a + new))
    };
    let (x0, x1) = span(w[0], w[1], at[0], cols)?;
    let (y0, y1) = span(w[2], w[3], at[1], rows)?;
    Some([x0, x1, y0, y1])
}

/// The pixel under screen point `pos`.
fn pixel_at(t: &BoxToScreen, w: u32, h: u32, pos: Pos2) -> Option<(u32, u32)> {
    if !t.rect.contains(pos) {
        return None;
    }
    let u = (pos.x - t.rect.left()) / t.rect.width();
    let v = (pos.y - t.rect.top()) / t.rect.height();
    let col = ((u * w as f32) as u32).min(w - 1);
    let row = ((v * h as f32) as u32).min(h - 1);
    Some((col, row))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoom_keeps_the_point_under_the_pointer_and_stays_in_the_box() {
        let w = zoom_window([0.0, 1.0, 0.0, 1.0], [0.25, 0.75], 0.5);
        assert_eq!(w, [0.125, 0.625, 0.375, 0.875]);
        // Zooming out past the box clamps to it.
        assert_eq!(zoom_window(w, [0.5, 0.5], 10.0), [0.0, 1.0, 0.0, 1.0]);
        // Near a wall the window slides inside.
        let w = zoom_window([0.0, 0.1, 0.0, 0.1], [0.0, 0.0], 2.0);
        assert_eq!(w, [0.0, 0.2, 0.0, 0.2]);
    }

    /// The starts of a `n x n` grid on `w` (as `Slice::pixel_start`).
    fn starts(w: [f64; 4], n: u32) -> Vec<[f64; 2]> {
        let mut slice = crate::scene::Scene::paper().slice;
        slice.window = w;
        slice.width = n;
        slice.height = n;
        (0..n * n)
            .map(|k| slice.pixel_start(k % n, k / n))
            .collect()
    }

    /// How many starts of `b` are starts of `a`, to 1e-9 of `a`'s pitch.
    fn shared(a: [f64; 4], b: [f64; 4], n: u32) -> usize {
        let tol = 1e-9 * (a[1] - a[0]) / f64::from(n);
        let old = starts(a, n);
        starts(b, n)
            .iter()
            .filter(|s| {
                old.iter()
                    .any(|o| (o[0] - s[0]).abs() <= tol && (o[1] - s[1]).abs() <= tol)
            })
            .count()
    }

    #[test]
    fn whole_pixel_pans_and_zooms_by_three_keep_the_grid_nested() {
        let n = 12;
        let w = [0.25, 0.5, 0.4, 0.65];
        // A drag of 2.4 pixels right and 1.2 up moves by 2 and 1.
        let p = 0.25 / 12.0;
        let panned = pan_window_by_pixels(w, [2.4 * p, -1.2 * p], n, n);
        assert!((panned[0] - (0.25 - 2.0 * p)).abs() < 1e-15, "{panned:?}");
        assert_eq!(shared(w, panned, n), 10 * 11);
        // In by 3: the 4 x 4 new pixels at columns and rows 3k + 1.
        let inside = zoom_window_by_three(w, [0.37, 0.5], n, n, true).unwrap();
        assert!((inside[1] - inside[0] - 0.25 / 3.0).abs() < 1e-15);
        assert_eq!(shared(w, inside, n), 16);
        // Out by 3: the old grid's 4 x 4 pixels at 3k + 1 of the new cells.
        let outside = zoom_window_by_three(w, [0.37, 0.5], n, n, false).unwrap();
        assert!(outside[0] >= 0.0 && outside[1] <= 1.0);
        assert_eq!(shared(w, outside, n), 16);
        // The whole box cannot zoom out; a window at the wall slides by whole pixels.
        assert_eq!(
            zoom_window_by_three([0.0, 1.0, 0.0, 1.0], [0.5, 0.5], n, n, false),
            None
        );
        let at_wall = pan_window_by_pixels([0.0, 0.5, 0.0, 0.5], [0.3, 0.0], n, n);
        assert_eq!(at_wall, [0.0, 0.5, 0.0, 0.5]);
    }
}
