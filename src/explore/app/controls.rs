//! The side panel of controls (scene, system, protocol, slice, view, files)
//! and the status bar under the map.

use std::path::PathBuf;

use eframe::egui::{self, Color32};

use super::ExplorerApp;
use super::map_view::{zoom_window, zoom_window_by_three};
use crate::Choice;
use crate::backend::BackendChoice;
use crate::model::{Precision, Preset, Sizes, System};
use crate::paint::ColorMode;
use crate::scene::Scene;
use crate::study::refine::Refine;

/// Largest number of disks the explorer offers (the model allows more; the
/// drawings and the catalogue's permutations stay readable up to here).
pub const N_MAX_EXPLORE: usize = 16;
/// Resolution range of the side panel.
pub const RESOLUTION: std::ops::RangeInclusive<u32> = 2..=512;

impl ExplorerApp {
    pub(super) fn controls(&mut self, ui: &mut egui::Ui) {
        let mut scene = self.session.scene().clone();
        ui.heading("Scene");
        ui.horizontal(|ui| {
            let label = ui.label("title");
            ui.text_edit_singleline(&mut scene.title)
                .labelled_by(label.id);
        });

        ui.separator();
        ui.label("System");
        let mut n = scene.system.n();
        let mut sizes = scene.system.sizes();
        ui.add(egui::Slider::new(&mut n, 2..=N_MAX_EXPLORE).text("N disks"));
        ui.horizontal(|ui| {
            ui.label("sizes");
            ui.radio_value(&mut sizes, Sizes::Mono, "mono");
            ui.radio_value(&mut sizes, Sizes::Bi, "bi (1:1.4)");
        });
        if n != scene.system.n() || sizes != scene.system.sizes() {
            self.resize_system(&mut scene, n, sizes);
        }
        let mut free = scene.slice.free;
        ui.add(egui::Slider::new(&mut free, 0..=scene.system.n() - 1).text("free label"));
        scene.slice.free = free.min(scene.system.n() - 1);

        ui.separator();
        ui.label("Protocol");
        ui.add(
            egui::Slider::new(&mut scene.protocol.b_tilde, 0.01..=10.0)
                .logarithmic(true)
                .text("b_tilde (damping)"),
        );
        let current = scene.protocol.preset_name().unwrap_or("custom");
        egui::ComboBox::from_label("preset")
            .selected_text(current)
            .show_ui(ui, |ui| {
                let mut pick = |ui: &mut egui::Ui, preset: Preset| {
                    if ui
                        .selectable_label(current == preset.name(), preset.name())
                        .on_hover_text(preset.help())
                        .clicked()
                    {
                        // b_tilde is the physics under study: a preset keeps it.
                        let b = scene.protocol.b_tilde;
                        scene.protocol = preset.protocol();
                        scene.protocol.b_tilde = b;
                    }
                };
                for preset in Preset::PRIMARY {
                    pick(ui, preset);
                }
                ui.separator();
                ui.label("more (docs/model.md, \"Presets\")");
                for &preset in Preset::ALL.iter().filter(|p| !p.primary()) {
                    pick(ui, preset);
                }
            });
        egui::CollapsingHeader::new("protocol fields")
            .id_salt("protocol fields")
            .show(ui, |ui| self.protocol_text.show(ui, &mut scene.protocol));
        let mut precision = self.options.precision;
        egui::ComboBox::from_label("precision")
            .selected_text(precision.name())
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut precision, Precision::F64, "f64 (docs/model.md)");
                ui.selectable_value(&mut precision, Precision::F32, "f32 (GPU only)");
            });
        if precision != self.options.precision {
            self.set_precision(precision);
        }
        let mut backend = self.options.backend;
        egui::ComboBox::from_label("backend")
            .selected_text(backend.name())
            .show_ui(ui, |ui| {
                for &choice in BackendChoice::ALL {
                    ui.selectable_value(&mut backend, choice, choice.name())
                        .on_hover_text(choice.help());
                }
            });
        if backend != self.options.backend {
            self.set_backend(backend);
        }
        let mut boundary = self.session.refine() == Refine::Boundary;
        if ui
            .checkbox(&mut boundary, "boundary refinement")
            .on_hover_text(
                "compute tile borders and fill a tile whose border reaches one final \
                 configuration (an island inside a tile is missed); off: every pixel",
            )
            .changed()
        {
            let refine = if boundary {
                Refine::Boundary
            } else {
                Refine::Full
            };
            self.options.refine = refine;
            self.session.set_refine(refine);
        }

        ui.separator();
        ui.label("Slice");
        let mut res = scene.slice.width.max(scene.slice.height);
        ui.add(
            egui::Slider::new(&mut res, RESOLUTION)
                .logarithmic(true)
                .text("resolution"),
        );
        if res != scene.slice.width.max(scene.slice.height) {
            scene.slice.width = res;
            scene.slice.height = res;
        }
        let w = scene.slice.window;
        ui.label(format!(
            "window x [{:.4}, {:.4}]  y [{:.4}, {:.4}]",
            w[0], w[1], w[2], w[3]
        ));
        ui.horizontal(|ui| {
            // By 3 on the pixel grid, so that a third of each side's pixels
            // are reused; past the box, the plain zoom.
            let (cols, rows) = (scene.slice.width, scene.slice.height);
            if ui.button("zoom in x3").clicked() {
                scene.slice.window = zoom_window_by_three(w, center_of(w), cols, rows, true)
                    .unwrap_or_else(|| zoom_window(w, center_of(w), 1.0 / 3.0));
            }
            if ui.button("zoom out x3").clicked() {
                scene.slice.window = zoom_window_by_three(w, center_of(w), cols, rows, false)
                    .unwrap_or_else(|| zoom_window(w, center_of(w), 3.0));
            }
            if ui.button("whole box").clicked() {
                scene.slice.window = [0.0, 1.0, 0.0, 1.0];
            }
        });
        egui::CollapsingHeader::new("partner starts")
            .default_open(false)
            .show(ui, |ui| {
                let labels: Vec<usize> = (0..scene.system.n())
                    .filter(|&l| l != scene.slice.free)
                    .collect();
                for (k, p) in scene.slice.partners.iter_mut().enumerate() {
                    ui.horizontal(|ui| {
                        ui.label(format!("disk {}", labels[k]));
                        ui.add(
                            egui::DragValue::new(&mut p[0])
                                .range(0.0..=1.0)
                                .speed(0.002),
                        );
                        ui.add(
                            egui::DragValue::new(&mut p[1])
                                .range(0.0..=1.0)
                                .speed(0.002),
                        );
                    });
                }
            });

        self.determinacy_controls(ui, &mut scene);

        ui.separator();
        ui.label("View");
        egui::ComboBox::from_label("colour")
            .selected_text(color_name(scene.view.color))
            .show_ui(ui, |ui| {
                for &mode in ColorMode::ALL {
                    ui.selectable_value(&mut scene.view.color, mode, color_name(mode));
                }
            });
        ui.checkbox(
            &mut scene.view.mark_rattlers,
            "darken packings with rattlers",
        );
        ui.checkbox(
            &mut self.dot_rattlers,
            "dot pixels whose state has rattlers",
        );
        let with_rattlers: Vec<usize> = self
            .session
            .catalogue()
            .packings
            .iter()
            .enumerate()
            .filter(|(_, p)| p.n_rattlers > 0)
            .map(|(k, _)| k)
            .collect();
        egui::ComboBox::from_label("rattler positions of")
            .selected_text(match self.rattler_packing {
                Some(k) => format!("packing {k}"),
                None => "none".into(),
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut self.rattler_packing, None, "none");
                for k in with_rattlers {
                    ui.selectable_value(&mut self.rattler_packing, Some(k), format!("packing {k}"));
                }
            });

        ui.separator();
        ui.label("Files");
        let mut open = None;
        if self.front.is_some() {
            self.files_as_downloads(ui, &scene);
        } else {
            open = self.files_as_paths(ui, &scene);
        }
        if !self.session.progress().done {
            ui.small("exports before the map is finished show the rest as 'not run'");
        }
        self.apply_scene(scene);
        if let Some(path) = open {
            self.open_scene(&path);
        }
    }

    /// The Files panel of a native window: paths typed in, written at once.
    fn files_as_paths(&mut self, ui: &mut egui::Ui, scene: &Scene) -> Option<PathBuf> {
        ui.horizontal(|ui| {
            let label = ui.label("scene");
            ui.text_edit_singleline(&mut self.scene_path)
                .labelled_by(label.id);
        });
        let mut open = None;
        ui.horizontal(|ui| {
            if ui.button("save scene").clicked() {
                let path = PathBuf::from(&self.scene_path);
                match scene.save(&path) {
                    Ok(()) => self.say(format!("saved {}", path.display()), false),
                    Err(e) => self.say(e.to_string(), true),
                }
            }
            if ui.button("load scene").clicked() {
                open = Some(PathBuf::from(&self.scene_path));
            }
        });
        ui.small("or drop a scene file on the window");
        ui.horizontal(|ui| {
            let label = ui.label("PNG");
            ui.text_edit_singleline(&mut self.png_path)
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            let label = ui.label("CSV");
            ui.text_edit_singleline(&mut self.csv_path)
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            if ui.button("export PNG").clicked() {
                let path = PathBuf::from(&self.png_path);
                match self.export_png(&path) {
                    Ok(()) => self.say(format!("wrote {}", path.display()), false),
                    Err(e) => self.say(e.to_string(), true),
                }
            }
            if ui.button("export CSV").clicked() {
                let path = PathBuf::from(&self.csv_path);
                match self.export_csv(&path) {
                    Ok(()) => self.say(format!("wrote {}", path.display()), false),
                    Err(e) => self.say(e.to_string(), true),
                }
            }
        });
        open
    }

    /// The Files panel in a browser: downloads and a file picker.
    fn files_as_downloads(&mut self, ui: &mut egui::Ui, scene: &Scene) {
        let Some(front) = &self.front else { return };
        let mut result = None;
        ui.horizontal(|ui| {
            if ui.button("download scene").clicked() {
                result = Some(front.files.save("scene.toml", scene.to_toml().into_bytes()));
            }
            if ui.button("open scene").clicked() {
                front.files.choose();
            }
        });
        ui.small("or drop a scene file on the page");
        ui.horizontal(|ui| {
            if ui
                .button("download PNG")
                .on_hover_text("the map's pixels in basins map's colours, without its captions")
                .clicked()
            {
                result = Some(
                    self.map_png()
                        .and_then(|png| front.files.save("basins-map.png", png)),
                );
            }
            if ui.button("download CSV").clicked() {
                result = Some(
                    front
                        .files
                        .save("basins-map.csv", self.map_csv().into_bytes()),
                );
            }
        });
        if let Some(Err(e)) = result {
            self.say(e.to_string(), true);
        }
    }

    /// New N or size classes: keep the partners that still exist, bring back
    /// or invent the others (spread over the box, away from the others).
    fn resize_system(&mut self, scene: &mut Scene, n: usize, sizes: Sizes) {
        let Ok(system) = System::new(n, sizes) else {
            return;
        };
        let partners = &mut scene.slice.partners;
        while partners.len() > n - 1 {
            let p = partners.pop().expect("non-empty");
            self.spare_partners.push(p);
        }
        let mut k = 0u32;
        while partners.len() < n - 1 {
            let p = self.spare_partners.pop().unwrap_or_else(|| {
                // A low-discrepancy point (R2 sequence), unlike any partner.
                k += 1;
                let i = (partners.len() as u32 + k) as f64;
                [
                    0.1 + 0.8 * (0.5 + i * 0.754_877_666).fract(),
                    0.1 + 0.8 * (0.5 + i * 0.569_840_291).fract(),
                ]
            });
            partners.push(p);
        }
        scene.system = system;
        scene.slice.free = scene.slice.free.min(n - 1);
    }

    pub(super) fn status_ui(&mut self, ui: &mut egui::Ui) {
        let p = self.session.progress();
        ui.horizontal(|ui| {
            let fraction = p.finished as f32 / p.total.max(1) as f32;
            let pass = if p.done {
                match self.session.elapsed() {
                    Some(t) => format!("done in {:.1} s", t.as_secs_f64()),
                    None => "done".into(),
                }
            } else if p.block > 1 {
                format!("pass {}x{} px blocks", p.block, p.block)
            } else {
                "full resolution".into()
            };
            ui.add(
                egui::ProgressBar::new(fraction)
                    .desired_width(260.0)
                    .text(format!("{}/{} pixels, {pass}", p.finished, p.total)),
            );
            if p.computed < p.finished {
                ui.label(format!(
                    "{} computed ({:.0}%), {} filled from tile borders",
                    p.computed,
                    100.0 * p.computed as f64 / p.total.max(1) as f64,
                    p.finished - p.computed
                ));
            }
            let reused = self.session.reused();
            if reused > 0 {
                ui.label(format!("{reused} reused after the pan or zoom"));
            }
            if p.deferred > 0 && !p.done {
                ui.label(format!("{} in uniform tiles wait", p.deferred));
            }
            ui.label(format!("engine: {}", self.session.engine()));
            if let Some(e) = self.session.error() {
                ui.colored_label(Color32::RED, format!("engine error: {e}"));
            }
            if let Some((text, error)) = &self.message {
                let color = if *error {
                    Color32::RED
                } else {
                    ui.visuals().text_color()
                };
                ui.colored_label(color, text);
            }
        });
    }
}

/// The colour modes as the side panel names them (longer than `--color`'s).
fn color_name(mode: ColorMode) -> &'static str {
    match mode {
        ColorMode::Microstate => "microstate (Fig. 2)",
        ColorMode::Packing => "distinct packing",
        ColorMode::Phi => "phi_J",
        ColorMode::Steps => "MD steps (cost)",
        ColorMode::Rattlers => "number of rattlers",
    }
}

/// The middle of window `w`: the fixed point of the zoom buttons.
fn center_of(w: [f64; 4]) -> [f64; 2] {
    [0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])]
}
