//! The pixel inspector (what the hovered pixel started from and reached) and
//! the rattler view (one packing's rattler positions over all its pixels).

use eframe::egui::{self, Sense, vec2};

use super::ExplorerApp;
use super::panel_state::Inspected;
use crate::explore::view;
use crate::model::classify::{Outcome, analyze};

impl ExplorerApp {
    /// Point the inspector at pixel `(col, row)` (shown or predicted).
    pub fn inspect(&mut self, col: u32, row: u32) {
        if let Some(i) = &self.inspected
            && i.pixel == (col, row)
            && i.record.run.is_some()
        {
            return;
        }
        let system = self.session.scene().system.clone();
        let Some(record) = self.session.pixel(col, row).cloned() else {
            self.pending_pixel = Some((col, row));
            self.inspected = None;
            return;
        };
        self.pending_pixel = None;
        let analysis = record
            .run
            .as_ref()
            .map(|r| analyze(&system, &r.positions, r.phi));
        self.inspected = Some(Inspected {
            pixel: (col, row),
            record,
            analysis,
        });
    }

    pub(super) fn inspector_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Pixel");
        let Some(ins) = &self.inspected else {
            match self.pending_pixel {
                Some((c, r)) => match self.session.filled_from(c, r) {
                    Some((sc, sr)) => ui.label(format!(
                        "pixel ({c}, {r}) is filled from pixel ({sc}, {sr}), not computed: \
                         every border pixel of its tile reached one final configuration"
                    )),
                    None => ui.label(format!(
                        "pixel ({c}, {r}) is not computed yet (its colour comes from a coarser pass)"
                    )),
                },
                None => {
                    ui.small("hover the map to inspect a pixel; click to replay its trajectory")
                }
            };
            return;
        };
        let scene = self.session.scene();
        let r = &ins.record;
        ui.label(format!(
            "pixel ({}, {}): free disk {} starts at ({:.4}, {:.4})",
            ins.pixel.0, ins.pixel.1, scene.slice.free, r.start[0], r.start[1]
        ));
        let Some(run) = &r.run else {
            ui.label("not computed yet");
            return;
        };
        let what = match r.outcome {
            Outcome::Stable { microstate: m, id } => format!(
                "microstate {id}: packing {} polarization {} permutation {}",
                m.packing, m.polarization, m.permutation
            ),
            Outcome::Unstable => "unstable (saddle) state".into(),
            Outcome::NotJammed => format!("failed: {}", run.status),
        };
        ui.label(what);
        ui.label(format!(
            "phi_J {:.7}   cost {:.3e} MD steps, {} compressions   rattlers {}",
            run.phi,
            run.md_steps as f64,
            run.compression_steps,
            r.n_rattlers.map_or("-".into(), |k| k.to_string())
        ));
        let initial = scene.slice.initial_condition(r.start);
        ui.horizontal(|ui| {
            let size = vec2(130.0, 130.0);
            ui.vertical(|ui| {
                ui.small("initial (sizes at phi_J)");
                let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
                view::draw_initial(
                    &ui.painter_at(rect),
                    rect,
                    &scene.system,
                    &initial,
                    run.phi,
                    scene.slice.free,
                );
            });
            ui.vertical(|ui| {
                ui.small("final packing");
                let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
                if let Some(a) = &ins.analysis {
                    view::draw_state(
                        &ui.painter_at(rect),
                        rect,
                        &scene.system,
                        &run.positions,
                        run.phi,
                        a,
                    );
                }
            });
        });
    }

    /// The rattler view: the chosen packing's reference state with the final
    /// rattler positions of every pixel that reached it, brought back to the
    /// reference's frame by the inverse of their polarization's symmetry.
    pub(super) fn rattler_cloud_ui(&mut self, ui: &mut egui::Ui) {
        let Some(k) = self.rattler_packing else {
            return;
        };
        let catalogue = self.session.catalogue();
        let Some(packing) = catalogue.packings.get(k) else {
            return;
        };
        let system = self.session.scene().system.clone();
        let mut cloud = Vec::new();
        let mut runs = 0;
        for p in self.session.finished_pixels() {
            let (Outcome::Stable { microstate: m, .. }, Some(run)) = (p.outcome, &p.run) else {
                continue;
            };
            if m.packing != k {
                continue;
            }
            let Some(sym) = packing
                .polarizations
                .get(m.polarization)
                .and_then(|pol| pol.symmetry)
            else {
                continue;
            };
            let back = view::inverse(sym);
            let analysis = analyze(&system, &run.positions, run.phi);
            runs += 1;
            for (i, &rattler) in analysis.rattler.iter().enumerate() {
                if rattler {
                    let (x, y) = back.apply(run.positions[2 * i], run.positions[2 * i + 1]);
                    cloud.push((i, [x, y]));
                }
            }
        }
        ui.separator();
        ui.heading(format!("Rattlers of packing {k}"));
        ui.small(format!(
            "{} rattler positions from {runs} pixels, over the reference state",
            cloud.len()
        ));
        let (rect, _) = ui.allocate_exact_size(vec2(240.0, 240.0), Sense::hover());
        view::draw_rattler_cloud(
            &ui.painter_at(rect),
            rect,
            &system,
            &packing.reference,
            packing.phi_j,
            &cloud,
        );
    }
}
