//! A final state drawn small and to scale, as the explorer's legend does
//! (src/explore/view.rs): the unit box, backbone disks blue, rattlers red,
//! contacts as black lines.

use super::raster::Canvas;
use crate::model::System;
use crate::model::classify::{analyze, diameters};
use crate::model::contact::{Contact, Wall};

pub const BACKBONE: [u8; 3] = [90, 130, 215];
pub const RATTLER: [u8; 3] = [220, 80, 70];
pub const INK: [u8; 3] = [25, 25, 25];

/// What a thumbnail shows, in unit-box coordinates (y up).
#[derive(Clone, Debug, PartialEq)]
pub struct Thumbnail {
    /// `(centre, diameter, rattler)` per disk.
    pub disks: Vec<([f64; 2], f64, bool)>,
    /// Contact lines, disk to disk or disk to wall.
    pub contacts: Vec<[[f64; 2]; 2]>,
}

impl Thumbnail {
    /// The final state `positions` at packing fraction `phi` (its `phi_J`).
    pub fn of_state(system: &System, positions: &[f64], phi: f64) -> Thumbnail {
        let analysis = analyze(system, positions, phi);
        let sigma = diameters(system, phi);
        let at = |i: usize| [positions[2 * i], positions[2 * i + 1]];
        let disks = (0..system.n())
            .map(|i| (at(i), sigma[i], analysis.rattler[i]))
            .collect();
        let contacts = analysis
            .contacts
            .iter()
            .map(|c| match *c {
                Contact::Pair { i, j } => [at(i), at(j)],
                Contact::Wall { i, wall } => {
                    let [u, v] = at(i);
                    let touch = match wall {
                        Wall::Left => [0.0, v],
                        Wall::Right => [1.0, v],
                        Wall::Bottom => [u, 0.0],
                        Wall::Top => [u, 1.0],
                    };
                    [[u, v], touch]
                }
            })
            .collect();
        Thumbnail { disks, contacts }
    }

    /// Draw into the `side x side` pixel square with top-left `(x, y)`.
    pub fn draw(&self, canvas: &mut Canvas<'_>, x: i64, y: i64, side: u32) {
        let s = side as f64;
        let to_px = |p: [f64; 2]| [x as f64 + p[0] * s, y as f64 + (1.0 - p[1]) * s];
        canvas.fill_rect(x, y, side as i64, side as i64, [255, 255, 255]);
        for &(c, d, rattler) in &self.disks {
            let r = 0.5 * d * s;
            canvas.disk(to_px(c), r, if rattler { RATTLER } else { BACKBONE });
            let edge = (r - 0.5).max(0.5);
            canvas.ring(to_px(c), edge, edge, 1.0, INK);
        }
        for [a, b] in &self.contacts {
            canvas.segment(to_px(*a), to_px(*b), 1.0, INK);
        }
        // The box's walls, drawn last so that disks touching them stay inside.
        let side = side as i64;
        canvas.fill_rect(x, y, side, 1, INK);
        canvas.fill_rect(x, y + side - 1, side, 1, INK);
        canvas.fill_rect(x, y, 1, side, INK);
        canvas.fill_rect(x + side - 1, y, 1, side, INK);
    }
}
