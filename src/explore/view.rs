//! Drawing helpers of the explorer: disk configurations to scale (backbone
//! blue, rattlers red, contacts black, as in the packing gallery), the map's
//! coordinate transform and its axes.

use eframe::egui::{self, Color32, Pos2, Rect, Stroke, pos2, vec2};

use crate::model::System;
use crate::model::classify::{Analysis, analyze, diameters};
use crate::model::contact::{Contact, Wall};
use crate::model::symmetry::Symmetry;

pub const BACKBONE: Color32 = Color32::from_rgb(90, 130, 215);
pub const RATTLER: Color32 = Color32::from_rgb(220, 80, 70);
pub const INK: Color32 = Color32::from_rgb(25, 25, 25);
pub const PARTNER: Color32 = Color32::from_rgb(255, 255, 255);

/// Box coordinates (`[x0, x1] x [y0, y1]`, y up) to a screen rectangle (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxToScreen {
    pub rect: Rect,
    pub window: [f64; 4],
}

impl BoxToScreen {
    pub fn to_screen(&self, x: f64, y: f64) -> Pos2 {
        let [x0, x1, y0, y1] = self.window;
        let u = ((x - x0) / (x1 - x0)) as f32;
        let v = ((y1 - y) / (y1 - y0)) as f32;
        pos2(
            self.rect.left() + u * self.rect.width(),
            self.rect.top() + v * self.rect.height(),
        )
    }
    pub fn to_box(&self, p: Pos2) -> [f64; 2] {
        let [x0, x1, y0, y1] = self.window;
        let u = ((p.x - self.rect.left()) / self.rect.width()) as f64;
        let v = ((p.y - self.rect.top()) / self.rect.height()) as f64;
        [x0 + u * (x1 - x0), y1 - v * (y1 - y0)]
    }
    /// Screen length of a box length along x.
    pub fn scale(&self) -> f32 {
        self.rect.width() / (self.window[1] - self.window[0]) as f32
    }
}

/// Tick spacing: 1, 2 or 5 times a power of ten, about `span / 5`.
pub fn tick_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// Axes in box coordinates below and left of the map.
pub fn draw_axes(painter: &egui::Painter, t: &BoxToScreen, color: Color32) {
    let [x0, x1, y0, y1] = t.window;
    let font = egui::FontId::monospace(10.0);
    let stroke = Stroke::new(1.0, color);
    for (lo, hi, horizontal) in [(x0, x1, true), (y0, y1, false)] {
        let step = tick_step(hi - lo);
        let mut v = (lo / step).ceil() * step;
        let digits = (-step.log10().floor()).max(0.0) as usize;
        while v <= hi + 1e-12 {
            let (p, q, anchor, text_pos) = if horizontal {
                let p = t.to_screen(v, y0);
                (
                    p,
                    p + vec2(0.0, 4.0),
                    egui::Align2::CENTER_TOP,
                    p + vec2(0.0, 5.0),
                )
            } else {
                let p = t.to_screen(x0, v);
                (
                    p,
                    p - vec2(4.0, 0.0),
                    egui::Align2::RIGHT_CENTER,
                    p - vec2(6.0, 0.0),
                )
            };
            painter.line_segment([p, q], stroke);
            painter.text(
                text_pos,
                anchor,
                format!("{v:.digits$}"),
                font.clone(),
                color,
            );
            v += step;
        }
    }
    painter.rect_stroke(t.rect, 0.0, stroke, egui::StrokeKind::Outside);
}

/// A final state drawn to scale in `rect` (the whole box): disks filled
/// (backbone blue, rattlers red), contacts as black lines.
pub fn draw_packing(
    painter: &egui::Painter,
    rect: Rect,
    system: &System,
    positions: &[f64],
    phi: f64,
) -> Analysis {
    let analysis = analyze(system, positions, phi);
    draw_state(painter, rect, system, positions, phi, &analysis);
    analysis
}

/// [`draw_packing`] with the analysis already made (it is cached by callers
/// that draw every frame).
pub fn draw_state(
    painter: &egui::Painter,
    rect: Rect,
    system: &System,
    positions: &[f64],
    phi: f64,
    analysis: &Analysis,
) {
    let t = BoxToScreen {
        rect,
        window: [0.0, 1.0, 0.0, 1.0],
    };
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    let sigma = diameters(system, phi);
    for i in 0..system.n() {
        let c = t.to_screen(positions[2 * i], positions[2 * i + 1]);
        let r = 0.5 * sigma[i] as f32 * t.scale();
        let fill = if analysis.rattler[i] {
            RATTLER
        } else {
            BACKBONE
        };
        painter.circle(c, r, fill, Stroke::new(1.0, INK));
    }
    draw_contacts(painter, &t, positions, analysis);
    painter.rect_stroke(rect, 0.0, Stroke::new(1.5, INK), egui::StrokeKind::Inside);
}

fn draw_contacts(painter: &egui::Painter, t: &BoxToScreen, x: &[f64], analysis: &Analysis) {
    for c in &analysis.contacts {
        let (a, b) = match *c {
            Contact::Pair { i, j } => (
                t.to_screen(x[2 * i], x[2 * i + 1]),
                t.to_screen(x[2 * j], x[2 * j + 1]),
            ),
            Contact::Wall { i, wall } => {
                let (u, v) = (x[2 * i], x[2 * i + 1]);
                let touch = match wall {
                    Wall::Left => (0.0, v),
                    Wall::Right => (1.0, v),
                    Wall::Bottom => (u, 0.0),
                    Wall::Top => (u, 1.0),
                };
                (t.to_screen(u, v), t.to_screen(touch.0, touch.1))
            }
        };
        painter.line_segment([a, b], Stroke::new(1.0, INK));
    }
}

/// An initial configuration: the disks' centres, outlined at the size they
/// will have at `phi` (at `phi = 0` they have none), the free disk marked.
pub fn draw_initial(
    painter: &egui::Painter,
    rect: Rect,
    system: &System,
    positions: &[f64],
    phi: f64,
    free: usize,
) {
    let t = BoxToScreen {
        rect,
        window: [0.0, 1.0, 0.0, 1.0],
    };
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    let sigma = diameters(system, phi);
    for i in 0..system.n() {
        let c = t.to_screen(positions[2 * i], positions[2 * i + 1]);
        let r = 0.5 * sigma[i] as f32 * t.scale();
        let color = if i == free { RATTLER } else { BACKBONE };
        painter.circle_stroke(c, r, Stroke::new(1.0, color));
        painter.circle_filled(c, 2.5, color);
    }
    painter.rect_stroke(rect, 0.0, Stroke::new(1.5, INK), egui::StrokeKind::Inside);
}

/// The symmetry that undoes `s` (rotations by 90 degrees pair up, the rest
/// are their own inverses).
pub fn inverse(s: Symmetry) -> Symmetry {
    match s {
        Symmetry::Rot90 => Symmetry::Rot270,
        Symmetry::Rot270 => Symmetry::Rot90,
        other => other,
    }
}

/// Draw a packing's reference state and, on top, rattler positions given in
/// the reference frame (the paper's figure of rattler positions over many runs).
pub fn draw_rattler_cloud(
    painter: &egui::Painter,
    rect: Rect,
    system: &System,
    reference: &[f64],
    phi: f64,
    rattlers: &[(usize, [f64; 2])],
) {
    let analysis = draw_packing(painter, rect, system, reference, phi);
    let t = BoxToScreen {
        rect,
        window: [0.0, 1.0, 0.0, 1.0],
    };
    let sigma = diameters(system, phi);
    // The reference's own rattlers are drawn faintly: the cloud is what matters.
    for i in 0..system.n() {
        if analysis.rattler[i] {
            let c = t.to_screen(reference[2 * i], reference[2 * i + 1]);
            let r = 0.5 * sigma[i] as f32 * t.scale();
            painter.circle_filled(c, r, Color32::from_rgba_unmultiplied(255, 255, 255, 200));
            painter.circle_stroke(c, r, Stroke::new(1.0, Color32::LIGHT_GRAY));
        }
    }
    for &(label, p) in rattlers {
        let c = t.to_screen(p[0], p[1]);
        let r = 0.5 * sigma[label] as f32 * t.scale();
        painter.circle_stroke(c, r, Stroke::new(1.0, RATTLER.gamma_multiply(0.6)));
        painter.circle_filled(c, 1.5, RATTLER);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_and_screen_round_trip() {
        let t = BoxToScreen {
            rect: Rect::from_min_size(pos2(10.0, 20.0), vec2(200.0, 100.0)),
            window: [0.25, 0.75, 0.0, 0.5],
        };
        assert_eq!(t.to_screen(0.25, 0.5), pos2(10.0, 20.0));
        assert_eq!(t.to_screen(0.75, 0.0), pos2(210.0, 120.0));
        let b = t.to_box(pos2(110.0, 70.0));
        assert!((b[0] - 0.5).abs() < 1e-6 && (b[1] - 0.25).abs() < 1e-6);
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(tick_step(1.0), 0.2);
        assert_eq!(tick_step(0.1), 0.02);
        assert!((tick_step(0.03) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn inverse_undoes_every_symmetry() {
        for s in Symmetry::ALL {
            let (x, y) = s.apply(0.1, 0.3);
            let (u, v) = inverse(s).apply(x, y);
            assert!((u - 0.1).abs() < 1e-15 && (v - 0.3).abs() < 1e-15, "{s:?}");
        }
    }
}
