//! The replay window: one pixel's trajectory, recorded on a thread by
//! [`crate::explore::replay`], played back with a time slider.

use std::sync::Arc;

use eframe::egui::{self, Color32, Sense, Stroke, pos2, vec2};

use super::ExplorerApp;
use crate::explore::background::ReplayJob;
use crate::explore::background::Task;
use crate::explore::replay::Replay;
use crate::explore::view::{self, BoxToScreen};
use crate::model::classify::analyze;

/// Frames of a replay.
const REPLAY_FRAMES: usize = 300;
/// Seconds a replay takes to play from start to end.
const REPLAY_SECONDS: f32 = 6.0;

impl ExplorerApp {
    /// Start replaying pixel `(col, row)`: its trajectory recorded on a thread.
    pub fn start_replay(&mut self, col: u32, row: u32) {
        let scene = self.session.scene();
        if col >= scene.slice.width || row >= scene.slice.height {
            return;
        }
        let initial = scene
            .slice
            .initial_condition(scene.slice.pixel_start(col, row));
        self.replay = None;
        let task = Task::Replay {
            system: scene.system.clone(),
            protocol: scene.protocol,
            initial,
            frames: REPLAY_FRAMES,
        };
        self.replay_job = Some(ReplayJob::spawn(
            (col, row),
            task,
            self.tasks(),
            Arc::clone(&self.wake.now),
        ));
    }

    /// The replay window's content, when one is ready: frames and position.
    pub fn replay(&self) -> Option<&Replay> {
        self.replay.as_ref().map(|r| &r.0)
    }

    /// Wait for the replay in flight (tests; the UI polls instead).
    pub fn wait_replay(&mut self) -> Option<&Replay> {
        if let Some(job) = self.replay_job.take() {
            self.replay = job.wait().map(|r| (r, 0.0, true));
        }
        self.replay()
    }

    pub(super) fn replay_window(&mut self, ctx: &egui::Context) {
        if let Some(job) = &self.replay_job {
            let (c, r) = job.pixel;
            egui::Window::new("Replay")
                .default_pos(pos2(300.0, 80.0))
                .show(ctx, |ui| {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.label(format!("recording the trajectory of pixel ({c}, {r})..."));
                    });
                });
            return;
        }
        let Some((replay, t, playing)) = &mut self.replay else {
            return;
        };
        let mut open = true;
        let dt = ctx.input(|i| i.stable_dt).min(0.1);
        let last = (replay.frames.len() - 1) as f32;
        if *playing {
            *t = (*t + dt * last / REPLAY_SECONDS).min(last);
            if *t >= last {
                *playing = false;
            }
            ctx.request_repaint();
        }
        let free = self.session.scene().slice.free;
        egui::Window::new("Replay")
            .open(&mut open)
            .default_pos(pos2(300.0, 80.0))
            .show(ctx, |ui| {
                let frame = &replay.frames[(*t as usize).min(replay.frames.len() - 1)];
                ui.horizontal(|ui| {
                    let label = if *playing { "pause" } else { "play" };
                    if ui.button(label).clicked() {
                        if !*playing && *t >= last {
                            *t = 0.0;
                        }
                        *playing = !*playing;
                    }
                    ui.add(
                        egui::Slider::new(t, 0.0..=last)
                            .text("time")
                            .show_value(false),
                    );
                });
                ui.label(format!(
                    "phi {:.6}   MD step {:.3e} of {:.3e}   {}",
                    frame.phi,
                    frame.md_steps as f64,
                    replay.result.md_steps as f64,
                    replay.result.status
                ));
                let (rect, _) = ui.allocate_exact_size(vec2(320.0, 320.0), Sense::hover());
                let a = analyze(&replay.system, &frame.positions, frame.phi.max(0.0));
                view::draw_state(
                    &ui.painter_at(rect),
                    rect,
                    &replay.system,
                    &frame.positions,
                    frame.phi.max(0.0),
                    &a,
                );
                // Mark the free disk.
                let tr = BoxToScreen {
                    rect,
                    window: [0.0, 1.0, 0.0, 1.0],
                };
                let c = tr.to_screen(frame.positions[2 * free], frame.positions[2 * free + 1]);
                ui.painter()
                    .circle_stroke(c, 3.0, Stroke::new(2.0, Color32::YELLOW));
            });
        if !open {
            self.replay = None;
        }
    }
}
