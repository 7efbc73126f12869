//! Determinacy in the explorer: the nudges control and the hatch over
//! undetermined pixels, the measures panel (undetermined share, basin
//! entropies, the uncertainty exponent on demand), and the pinned map whose
//! changed pixels are drawn over the current one (protocol dependence, the
//! teaching demo: pin, change the damping, watch what moves).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use eframe::egui::{self, Color32, Rect, Stroke, pos2, vec2};

use super::ExplorerApp;
use super::panel_state::MeasureJob;
use crate::explore::background::{Task, TaskAnswer};
use crate::explore::view::BoxToScreen;
use crate::scene::Scene;
use crate::study::determinacy::Share;
use crate::study::diff::{DiffClass, DiffSide, MapDiff, diff_unchecked};
use crate::study::map::PixelRecord;
use crate::study::measures::{DEFAULT_BOX, basin_entropy, default_eps};

/// Most nudges the side panel offers.
const NUDGES_MAX: u32 = 8;
/// Directions per perturbation size of the explorer's alpha study.
const ALPHA_DIRECTIONS: usize = 4;

/// What a pinned map is called in the panel: its damping and preset.
fn scene_label(scene: &Scene) -> String {
    format!(
        "b_tilde {} {}",
        scene.protocol.b_tilde,
        scene.protocol.preset_name().unwrap_or("custom")
    )
}

fn diff_color(class: DiffClass) -> Color32 {
    let c = MapDiff::color(class);
    Color32::from_rgb(c[0], c[1], c[2])
}

impl ExplorerApp {
    /// The diff of the current map against the pinned one (`None`: nothing
    /// pinned, or another grid).
    pub fn pinned_diff(&self) -> Option<&MapDiff> {
        self.determinacy.diff.as_ref()
    }

    /// The side panel's determinacy section (edits `scene`).
    pub(super) fn determinacy_controls(&mut self, ui: &mut egui::Ui, scene: &mut Scene) {
        ui.separator();
        ui.label("Determinacy");
        ui.add(egui::Slider::new(&mut scene.slice.nudges, 0..=NUDGES_MAX).text("nudges per pixel"))
            .on_hover_text(
                "Run each pixel's start K more times, every coordinate moved by 1e-15 \
             (1e-6 in f32): a pixel is undetermined when they reach more than one \
             final configuration. Costs K + 1 times the work.",
            );
        ui.checkbox(&mut self.determinacy.hatch, "hatch undetermined pixels");
    }

    /// The current pixels as a diff sees them (unfinished: not compared).
    fn current_side(&self) -> DiffSide {
        let scene = self.session.scene();
        let w = scene.slice.width;
        let pixels: Vec<PixelRecord> = self
            .session
            .pixel_slots()
            .iter()
            .enumerate()
            .map(|(k, p)| {
                p.clone().unwrap_or_else(|| {
                    let (col, row) = (k as u32 % w, k as u32 / w);
                    PixelRecord {
                        col,
                        row,
                        start: scene.slice.pixel_start(col, row),
                        run: None,
                        outcome: crate::model::classify::Outcome::NotJammed,
                        n_rattlers: None,
                        determinacy: None,
                        filled: false,
                    }
                })
            })
            .collect();
        DiffSide::of_pixels(
            &scene_label(scene),
            scene,
            &pixels,
            self.session.precision(),
        )
    }

    /// Recompute the measures and the diff from the finished pixels (on
    /// every texture refresh).
    pub(super) fn determinacy_refresh(&mut self) {
        let scene = self.session.scene();
        let labels: Vec<Option<u64>> = self
            .session
            .pixel_slots()
            .iter()
            .map(|p| p.as_ref().map(|p| p.outcome.key()))
            .collect();
        self.determinacy.entropy = Some(basin_entropy(
            &labels,
            scene.slice.width,
            scene.slice.height,
            DEFAULT_BOX,
        ));
        let judged: Vec<bool> = self
            .session
            .finished_pixels()
            .filter_map(|p| p.determinacy.map(|d| d.determined()))
            .collect();
        self.determinacy.undetermined = (scene.slice.nudges > 0)
            .then(|| Share::of(judged.iter().filter(|d| !**d).count(), judged.len()));
        // The comparison classifies every pixel's final state: done once the
        // map is finished, not on every repaint while it refines.
        self.determinacy.diff = match &self.determinacy.pinned {
            Some((pinned, _)) if self.session.progress().done => {
                let current = self.current_side();
                let same_grid =
                    pinned.width == current.width
                        && pinned.height == current.height
                        && pinned.system == current.system
                        && pinned.starts.iter().zip(&current.starts).all(|(a, b)| {
                            (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
                        });
                same_grid.then(|| diff_unchecked(pinned, &current))
            }
            _ => None,
        };
    }

    /// Pin the current map (what the "pin this map" button does).
    pub fn pin(&mut self) {
        let side = self.current_side();
        let label = side.name.clone();
        self.determinacy.pinned = Some((side, label));
        self.dirty = true;
    }

    /// `--compare-b-tilde`: once the first map is done, pin it and move to
    /// the other damping.
    pub(super) fn compare_pending(&mut self) {
        if let Some(b) = self.options.compare_b_tilde
            && self.session.progress().done
        {
            self.pin();
            let mut scene = self.session.scene().clone();
            scene.protocol.b_tilde = b;
            self.apply_scene(scene);
            self.options.compare_b_tilde = None;
        }
    }

    /// Take in a finished alpha study.
    pub(super) fn determinacy_poll(&mut self) {
        if let Some(job) = &self.determinacy.job
            && let Ok(result) = job.rx.try_recv()
        {
            self.determinacy.measured = Some(result);
            self.determinacy.job = None;
        }
    }

    fn start_alpha(&mut self) {
        let scene = self.session.scene().clone();
        let eps = default_eps(scene.slice.pixel_side());
        let total =
            scene.slice.pixels() * (scene.slice.nudges as usize + 1 + eps.len() * ALPHA_DIRECTIONS);
        let cancel = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicUsize::new(0));
        let (tx, rx) = std::sync::mpsc::channel();
        let (flag, counter, wake) = (
            Arc::clone(&cancel),
            Arc::clone(&done),
            Arc::clone(&self.wake.now),
        );
        let task = Task::Uncertainty {
            scene_toml: scene.to_toml(),
            eps,
            directions: ALPHA_DIRECTIONS,
            box_side: DEFAULT_BOX,
            threads: self.options.threads,
        };
        self.tasks().start(
            task,
            flag,
            Arc::new(move |k: usize| {
                counter.fetch_add(k, Ordering::Relaxed);
            }),
            Box::new(move |answer| {
                let result = match answer {
                    TaskAnswer::Uncertainty(result) => result,
                    TaskAnswer::Replay(_) | TaskAnswer::Series(_) => {
                        Err("the uncertainty study got another task's answer".into())
                    }
                };
                let _ = tx.send(result);
                wake();
            }),
        );
        self.determinacy.job = Some(MeasureJob {
            cancel,
            done,
            total,
            rx,
        });
        self.determinacy.measured = None;
    }

    /// The right panel's measures and diff section.
    pub(super) fn measures_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Basin measures");
        let d = &self.determinacy;
        match d.undetermined {
            Some(u) => {
                ui.label(format!("undetermined: {u}"));
            }
            None => {
                ui.small("undetermined: set nudges per pixel to measure");
            }
        }
        if let Some(e) = &d.entropy {
            ui.label(format!(
                "boundary boxes {:.1}% ({} of {}, {} px), S_b = {:.3}, S_bb = {:.3}{}",
                100.0 * e.boundary_fraction,
                e.boundary_boxes,
                e.boxes,
                e.box_side,
                e.s_b,
                e.s_bb,
                if e.fractal_by_log2() { " > ln 2" } else { "" }
            ));
        }
        let mut start = false;
        let mut cancel = false;
        match (&d.job, &d.measured) {
            (Some(job), _) => {
                cancel = super::panel_state::progress_with_cancel(
                    ui,
                    &job.done,
                    job.total,
                    "uncertainty exponent",
                );
            }
            (None, measured) => {
                if let Some(Ok(r)) = measured {
                    match r.fit {
                        Some(f) => ui.label(format!(
                            "alpha = {:.3} +- {:.3} ({} sizes, {:.0} s)",
                            f.alpha, f.alpha_se, f.points_used, r.elapsed_s
                        )),
                        None => ui.label("alpha: no size left a start uncertain"),
                    };
                    for p in &r.points {
                        ui.small(format!(
                            "eps {:.0e}: {:.2}% uncertain",
                            p.eps,
                            100.0 * p.uncertain.fraction
                        ));
                    }
                } else if let Some(Err(e)) = measured {
                    ui.colored_label(Color32::RED, e);
                }
                start = ui
                    .button("measure alpha")
                    .on_hover_text(
                        "The uncertainty exponent of this slice: every pixel again with the \
                         free disk moved by 1e-15 ... one pixel in 4 directions (CPU, background).",
                    )
                    .clicked();
            }
        }
        if start {
            self.start_alpha();
        }
        if cancel {
            self.determinacy.job = None;
        }

        ui.separator();
        ui.heading("Compare with a pinned map");
        let done = self.session.progress().done;
        ui.horizontal(|ui| {
            if ui
                .add_enabled(done, egui::Button::new("pin this map"))
                .on_hover_text("Keep this map; change damping or preset and see which pixels move.")
                .clicked()
            {
                self.pin();
            }
            if self.determinacy.pinned.is_some() && ui.button("unpin").clicked() {
                self.determinacy.pinned = None;
                self.determinacy.diff = None;
            }
        });
        if let Some((_, label)) = &self.determinacy.pinned {
            ui.small(format!(
                "pinned: {label}; now: {}",
                scene_label(self.session.scene())
            ));
            match &self.determinacy.diff {
                None if !done => {
                    ui.small("the changed pixels show once the map is finished");
                }
                None => {
                    ui.small("another grid: pin again to compare");
                }
                Some(diff) => {
                    ui.label(format!("changed: {}", diff.changed));
                    for (class, share) in [
                        (DiffClass::ChangedDetermined, diff.changed_determined),
                        (DiffClass::ChangedUndetermined, diff.changed_undetermined),
                        (DiffClass::ChangedUnknown, diff.changed_unknown),
                    ] {
                        if share.count > 0 {
                            ui.horizontal(|ui| {
                                let (rect, _) =
                                    ui.allocate_exact_size(vec2(12.0, 12.0), egui::Sense::hover());
                                ui.painter().rect_stroke(
                                    rect,
                                    0.0,
                                    Stroke::new(2.0, diff_color(class)),
                                    egui::StrokeKind::Inside,
                                );
                                ui.small(format!(
                                    "{}: {:.1}%",
                                    MapDiff::describe(class),
                                    100.0 * share.fraction
                                ));
                            });
                        }
                    }
                }
            }
        }
    }

    /// Hatch and diff outlines over the map.
    pub(super) fn determinacy_overlay(&self, painter: &egui::Painter, t: &BoxToScreen) {
        let scene = self.session.scene();
        let (w, h) = (scene.slice.width, scene.slice.height);
        let [x0, x1, y0, y1] = scene.slice.window;
        let cell = |k: usize| {
            let (col, row) = ((k as u32 % w) as f64, (k as u32 / w) as f64);
            let a = t.to_screen(
                x0 + col / w as f64 * (x1 - x0),
                y1 - row / h as f64 * (y1 - y0),
            );
            let b = t.to_screen(
                x0 + (col + 1.0) / w as f64 * (x1 - x0),
                y1 - (row + 1.0) / h as f64 * (y1 - y0),
            );
            Rect::from_two_pos(a, b)
        };
        if self.determinacy.hatch {
            let ink = Stroke::new(1.2, Color32::from_black_alpha(200));
            for (k, p) in self.session.pixel_slots().iter().enumerate() {
                if p.as_ref()
                    .and_then(|p| p.determinacy)
                    .is_some_and(|d| !d.determined())
                {
                    let r = cell(k);
                    painter.line_segment([r.left_bottom(), r.right_top()], ink);
                    if r.width() >= 8.0 {
                        let m = r.center();
                        painter.line_segment([pos2(r.left(), m.y), pos2(m.x, r.top())], ink);
                        painter.line_segment([pos2(m.x, r.bottom()), pos2(r.right(), m.y)], ink);
                    }
                }
            }
        }
        if let Some(diff) = &self.determinacy.diff {
            for (k, &class) in diff.classes.iter().enumerate() {
                if matches!(
                    class,
                    DiffClass::ChangedDetermined
                        | DiffClass::ChangedUndetermined
                        | DiffClass::ChangedUnknown
                ) {
                    let r = cell(k);
                    let width = (r.width() * 0.18).clamp(1.0, 3.0);
                    // A dark rim under the colour: red on a red basin still shows.
                    painter.rect_stroke(
                        r,
                        0.0,
                        Stroke::new(width + 2.0, Color32::from_black_alpha(220)),
                        egui::StrokeKind::Inside,
                    );
                    painter.rect_stroke(
                        r.shrink(1.0),
                        0.0,
                        Stroke::new(width, diff_color(class)),
                        egui::StrokeKind::Inside,
                    );
                }
            }
        }
    }
}
