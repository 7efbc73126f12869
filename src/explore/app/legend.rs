//! The legend panel: the map's own legend over the finished pixels, with a
//! clickable thumbnail of a final state beside each microstate or packing.

use eframe::egui::{self, Color32, Sense, Stroke, vec2};

use super::ExplorerApp;
use super::panel_state::LegendRow;
use crate::explore::view;
use crate::model::classify::analyze;
use crate::render::{self, LegendKind};
use crate::scene::Scene;
use crate::study::map::PixelRecord;

impl ExplorerApp {
    /// Legend rows: the map's own legend over the finished pixels, with a
    /// thumbnail of a final state beside each microstate or packing.
    pub(super) fn legend_rows(&self, scene: &Scene) -> Vec<LegendRow> {
        let finished: Vec<PixelRecord> = self.session.finished_pixels().cloned().collect();
        let (_, _, legend) =
            render::paint_input(scene, self.session.catalogue(), &finished, scene.view.color);
        let system = &scene.system;
        // The hatch is an overlay, not a colour: its line comes last.
        let judged: Vec<bool> = finished
            .iter()
            .filter_map(|p| p.determinacy.map(|d| d.determined()))
            .collect();
        let hatch = (scene.slice.nudges > 0).then(|| {
            let k = judged.iter().filter(|d| !**d).count();
            LegendRow {
                color: render::legend::HATCH_INK,
                text: render::legend::hatch_text(k, judged.len()),
                thumb: None,
                packing: None,
            }
        });
        legend
            .into_iter()
            .map(|entry| {
                let (thumb, packing) = match entry.kind {
                    LegendKind::Microstate { packing, .. } | LegendKind::Packing(packing) => {
                        let thumb = entry
                            .example
                            .and_then(|i| finished[i].run.as_ref())
                            .map(|r| {
                                (
                                    r.positions.clone(),
                                    r.phi,
                                    analyze(system, &r.positions, r.phi),
                                )
                            });
                        (thumb, Some(packing))
                    }
                    _ => (None, None),
                };
                LegendRow {
                    color: entry.color,
                    text: entry.text,
                    thumb,
                    packing,
                }
            })
            .chain(hatch)
            .collect()
    }

    pub(super) fn legend_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Legend");
        let p = self.session.progress();
        ui.small(format!(
            "{} microstates, {} packings seen; shares of the {} finished pixels",
            self.session.catalogue().microstates.len(),
            self.session.catalogue().packings.len(),
            p.finished
        ));
        let system = self.session.scene().system.clone();
        let mut pick = None;
        for row in &self.legend {
            ui.horizontal(|ui| {
                let (rect, _) = ui.allocate_exact_size(vec2(14.0, 14.0), Sense::hover());
                let c = row.color;
                let fill = if c[3] == 0 {
                    Color32::from_gray(240)
                } else {
                    Color32::from_rgb(c[0], c[1], c[2])
                };
                ui.painter().rect_filled(rect, 2.0, fill);
                ui.painter().rect_stroke(
                    rect,
                    2.0,
                    Stroke::new(1.0, Color32::DARK_GRAY),
                    egui::StrokeKind::Inside,
                );
                if let Some((positions, phi, analysis)) = &row.thumb {
                    let (rect, response) = ui.allocate_exact_size(vec2(34.0, 34.0), Sense::click());
                    view::draw_state(
                        &ui.painter_at(rect),
                        rect,
                        &system,
                        positions,
                        *phi,
                        analysis,
                    );
                    if response.clicked() {
                        pick = row.packing;
                    }
                }
                ui.label(&row.text);
            });
        }
        if let Some(k) = pick
            && self.session.catalogue().packings[k].n_rattlers > 0
        {
            self.rattler_packing = Some(k);
        }
    }
}
