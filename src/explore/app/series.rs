//! The series panel: the scene's map at several values of one protocol
//! field (`basins continue`), computed once as a background task (a thread,
//! or a Web Worker in the browser) and replayed instantly by a play
//! control: the movie's frames, one texture each.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;
use web_time::Instant;

use eframe::egui;

use super::ExplorerApp;
use super::panel_state::{Player, SeriesJob};
use crate::explore::background::{SeriesFrames, Task, TaskAnswer};
use crate::model::protocol::fields::FIELDS;
use crate::study::continuation::Vary;

/// How long a frame shows while playing (as `basins continue --movie`).
pub const FRAME_TIME: Duration = Duration::from_millis(1200);
/// Most values of a series the explorer computes and keeps as textures
/// (every frame is held in memory; `basins continue` has no such limit).
const MAX_EXPLORER_VALUES: usize = 32;
/// Frame pixels per map pixel: the map ~320 px across, so that a frame
/// fits beside the explorer's own map.
const FRAME_MAP_PIXELS: u32 = 320;

impl ExplorerApp {
    /// Start computing the series `vary` (`FIELD=V1,V2,...`) of the
    /// current scene; an earlier one still running is cancelled.
    pub fn start_series(&mut self, vary: &str) {
        let parsed = match Vary::parse(vary) {
            Ok(v) if v.values.len() > MAX_EXPLORER_VALUES => {
                self.series.error = Some(format!(
                    "{} values: the explorer plays at most {MAX_EXPLORER_VALUES} (basins continue runs more)",
                    v.values.len()
                ));
                return;
            }
            Ok(v) => v,
            Err(e) => {
                self.series.error = Some(e.to_string());
                return;
            }
        };
        if let Some(k) = FIELDS.iter().position(|f| f.name == parsed.field.name) {
            self.series.field = k;
        }
        self.series.values = parsed
            .values
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",");
        if let Some(job) = self.series.job.take() {
            job.cancel.store(true, Ordering::Relaxed);
        }
        let scene = self.session.scene().clone();
        let side = scene.slice.width.max(scene.slice.height).max(1);
        let total = parsed.values.len() * scene.slice.pixels() * (scene.slice.nudges as usize + 1);
        let cancel = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicUsize::new(0));
        let (tx, rx) = std::sync::mpsc::channel();
        let (counter, wake) = (Arc::clone(&done), Arc::clone(&self.wake.now));
        self.tasks().start(
            Task::Series {
                scene_toml: scene.to_toml(),
                vary: parsed.describe(),
                scale: (FRAME_MAP_PIXELS / side).max(1),
                threads: self.options.threads,
            },
            Arc::clone(&cancel),
            Arc::new(move |k: usize| {
                counter.fetch_add(k, Ordering::Relaxed);
            }),
            Box::new(move |answer| {
                let result = match answer {
                    TaskAnswer::Series(result) => result,
                    _ => Err("the series got another task's answer".into()),
                };
                let _ = tx.send(result);
                wake();
            }),
        );
        self.series.error = None;
        self.series.job = Some(SeriesJob {
            cancel,
            done,
            total,
            rx,
        });
    }

    /// `--series` and a link's `series=`: start once, at the first frame.
    pub(super) fn series_pending(&mut self) {
        if let Some(vary) = self.options.series.take() {
            self.start_series(&vary);
        }
        let finished = self.series.job.as_ref().and_then(|j| j.rx.try_recv().ok());
        if let Some(result) = finished {
            self.series.job = None;
            match result {
                Ok(frames) => self.series.player = Some(self.player_of(frames)),
                Err(e) => self.series.error = Some(e),
            }
        }
        if let Some(p) = self.series.player.as_mut()
            && p.playing
            && p.shown_at.elapsed() >= FRAME_TIME
        {
            p.current = (p.current + 1) % p.textures.len().max(1);
            p.shown_at = Instant::now();
        }
    }

    fn player_of(&self, frames: SeriesFrames) -> Player {
        let size = [frames.width as usize, frames.height as usize];
        let ctx = self.wake_ctx.lock().ok().and_then(|c| c.clone());
        let textures = match &ctx {
            Some(ctx) => frames
                .frames
                .iter()
                .enumerate()
                .map(|(k, rgba)| {
                    ctx.load_texture(
                        format!("basins-series-{k}"),
                        egui::ColorImage::from_rgba_unmultiplied(size, rgba),
                        egui::TextureOptions::LINEAR,
                    )
                })
                .collect(),
            None => Vec::new(),
        };
        Player {
            labels: frames.labels,
            tipping: frames.tipping,
            size,
            textures,
            rgba: frames.frames,
            current: 0,
            playing: true,
            shown_at: Instant::now(),
            open: true,
        }
    }

    /// The RGBA of frame `k` as computed (what the window shows).
    pub fn series_frame(&self, k: usize) -> Option<&[u8]> {
        self.series
            .player
            .as_ref()
            .and_then(|p| p.rgba.get(k))
            .map(Vec::as_slice)
    }

    /// Show frame `k` and stop playing (the slider, a test).
    pub fn series_show(&mut self, k: usize) {
        if let Some(p) = self.series.player.as_mut() {
            p.current = k.min(p.textures.len().saturating_sub(1));
            p.playing = false;
        }
    }

    /// The right panel's series section.
    pub(super) fn series_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Protocol series");
        ui.small("the map at several values of one protocol field, one catalogue");
        let mut start = None;
        egui::ComboBox::from_label("series field")
            .selected_text(FIELDS[self.series.field].name)
            .show_ui(ui, |ui| {
                for (k, f) in FIELDS.iter().enumerate() {
                    ui.selectable_value(&mut self.series.field, k, f.name);
                }
            });
        ui.horizontal(|ui| {
            let label = ui.label("values");
            ui.add(egui::TextEdit::singleline(&mut self.series.values).desired_width(170.0))
                .labelled_by(label.id);
        });
        let mut cancel = false;
        match &self.series.job {
            Some(job) => {
                cancel =
                    super::panel_state::progress_with_cancel(ui, &job.done, job.total, "series");
            }
            None => {
                if ui
                    .button("compute series")
                    .on_hover_text("values: comma-separated, or log:START:END:COUNT")
                    .clicked()
                {
                    start = Some(format!(
                        "{}={}",
                        FIELDS[self.series.field].name, self.series.values
                    ));
                }
            }
        }
        if cancel && let Some(job) = self.series.job.take() {
            job.cancel.store(true, Ordering::Relaxed);
        }
        if let Some(e) = &self.series.error {
            ui.colored_label(egui::Color32::from_rgb(200, 60, 50), e);
        }
        if let Some(p) = self.series.player.as_mut()
            && !p.open
            && ui.button("show the series").clicked()
        {
            p.open = true;
            p.shown_at = Instant::now();
        }
        if let Some(vary) = start {
            self.start_series(&vary);
        }
    }

    /// The window that plays the series.
    pub(super) fn series_window(&mut self, ctx: &egui::Context) {
        let Some(p) = self.series.player.as_mut() else {
            return;
        };
        if p.textures.is_empty() {
            return;
        }
        let mut open = p.open;
        egui::Window::new("Protocol series")
            .open(&mut open)
            .default_width(p.size[0] as f32 * 0.8)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    if ui
                        .button(if p.playing { "pause" } else { "play" })
                        .clicked()
                    {
                        p.playing = !p.playing;
                        p.shown_at = Instant::now();
                    }
                    let last = p.textures.len() - 1;
                    let mut k = p.current;
                    if ui
                        .add(egui::Slider::new(&mut k, 0..=last).show_value(false))
                        .changed()
                    {
                        p.current = k;
                        p.playing = false;
                    }
                    ui.label(&p.labels[p.current]);
                });
                let width = ui.available_width().min(p.size[0] as f32);
                let height = width * p.size[1] as f32 / p.size[0] as f32;
                ui.image((p.textures[p.current].id(), egui::vec2(width, height)));
                for line in &p.tipping {
                    ui.small(line);
                }
            });
        p.open = open;
        if !open {
            // Closed: nothing to play until it is shown again.
            p.playing = false;
        }
        if p.playing {
            ctx.request_repaint_after(FRAME_TIME.saturating_sub(p.shown_at.elapsed()));
        }
    }
}
