//! The eframe shell of the explorer: side panel of controls, the map in the
//! central panel, legend and pixel inspector on the right, the replay window.
//! All computing goes through [`Session`]; this file only shows and edits.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};
use eframe::egui_wgpu::RenderState;

use super::replay::{Replay, ReplayJob};
use super::session::Session;
use super::view::{self, BoxToScreen};
use super::{ExploreOptions, choose_engine};
use crate::engine::Engine;
use crate::error::BasinsError;
use crate::gpu::{GpuContext, PaintedTexture, Painter};
use crate::model::Precision;
use crate::model::classify::{Analysis, Outcome, analyze};
use crate::model::{Preset, Sizes, System};
use crate::paint::{self, ColorMode, CpuPainter};
use crate::render::{self, LegendKind};
use crate::scene::Scene;
use crate::study::map::PixelRecord;

/// Largest number of disks the explorer offers (the model allows more; the
/// drawings and the catalogue's permutations stay readable up to here).
pub const N_MAX_EXPLORE: usize = 16;
/// Resolution range of the side panel.
pub const RESOLUTION: std::ops::RangeInclusive<u32> = 2..=512;
/// Frames of a replay.
const REPLAY_FRAMES: usize = 300;
/// Seconds a replay takes to play from start to end.
const REPLAY_SECONDS: f32 = 6.0;
/// Minimum time between two repaints of the map texture while refining.
const REPAINT_EVERY: Duration = Duration::from_millis(100);

/// The map texture: painted on egui's wgpu device when there is one (a
/// registered native texture, never copied through the CPU), else painted
/// by the CPU twin into an egui-managed texture.
enum MapTexture {
    None,
    Managed(egui::TextureHandle),
    Native {
        id: egui::TextureId,
        _painted: PaintedTexture,
    },
}

impl MapTexture {
    fn id(&self) -> Option<egui::TextureId> {
        match self {
            MapTexture::None => None,
            MapTexture::Managed(h) => Some(h.id()),
            MapTexture::Native { id, .. } => Some(*id),
        }
    }
}

/// A legend line, rebuilt when the pixels change.
struct LegendRow {
    color: [u8; 4],
    text: String,
    /// A finished pixel's final state to draw as a thumbnail.
    thumb: Option<(Vec<f64>, f64, Analysis)>,
    /// The packing this row is (microstate and packing modes).
    packing: Option<usize>,
}

/// What the inspector shows of one pixel.
struct Inspected {
    pixel: (u32, u32),
    record: PixelRecord,
    analysis: Option<Analysis>,
}

/// Frame times: between two frames, and spent building the UI.
#[derive(Default)]
pub struct FrameStats {
    pub intervals_ms: Vec<f32>,
    pub ui_ms: Vec<f32>,
    last: Option<Instant>,
}

fn median_max(v: &[f32]) -> (f32, f32) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    (s[s.len() / 2], s[s.len() - 1])
}

impl FrameStats {
    /// One line for the report: median and max of both series.
    pub fn summary(&self) -> String {
        // The first frames open the window and compile pipelines: report them apart.
        let skip = 3.min(self.intervals_ms.len());
        let (im, ix) = median_max(&self.intervals_ms[skip..]);
        let (um, ux) = median_max(&self.ui_ms[skip.min(self.ui_ms.len())..]);
        let first: Vec<String> = self.intervals_ms[..skip]
            .iter()
            .map(|v| format!("{v:.0}"))
            .collect();
        format!(
            "frame-stats: {} frames; frame interval median {im:.1} ms, max {ix:.1} ms; ui build median {um:.2} ms, max {ux:.2} ms (first {skip} intervals, window start-up: {} ms)",
            self.intervals_ms.len(),
            first.join(", ")
        )
    }
}

/// Screenshot-and-quit mode (`--screenshot`): its progress.
enum Shot {
    Off,
    Waiting(PathBuf),
    Requested(Receiver<Result<(), String>>),
    Done,
}

/// The explorer application.
pub struct ExplorerApp {
    pub session: Session,
    options: ExploreOptions,
    render: Option<RenderState>,
    gpu: Option<Arc<GpuContext>>,
    painter: Option<Painter>,
    texture: MapTexture,
    dirty: bool,
    last_paint: Option<Instant>,
    legend: Vec<LegendRow>,
    wake: Arc<dyn Fn() + Send + Sync>,
    /// The context the UI last ran in, for the worker's repaint requests.
    wake_ctx: Arc<std::sync::Mutex<Option<egui::Context>>>,
    /// The map's screen transform of the last frame.
    last_map: Option<BoxToScreen>,
    /// Partner being dragged and where it is now (box coordinates).
    drag: Option<(usize, [f64; 2])>,
    /// Pan in progress: the box point under the pointer when it started.
    pan: Option<[f64; 2]>,
    pan_offset: [f64; 2],
    inspected: Option<Inspected>,
    /// A hovered pixel that is not computed yet.
    pending_pixel: Option<(u32, u32)>,
    replay_job: Option<ReplayJob>,
    replay: Option<(Replay, f32, bool)>,
    /// Mark pixels whose final state has rattlers with a dot.
    pub dot_rattlers: bool,
    /// Packing whose rattler positions are drawn over its reference state.
    pub rattler_packing: Option<usize>,
    pub scene_path: String,
    pub png_path: String,
    pub csv_path: String,
    message: Option<(String, bool)>,
    pub stats: FrameStats,
    started: Instant,
    shot: Shot,
    /// Partners of labels beyond the current N, kept for when N grows back.
    spare_partners: Vec<[f64; 2]>,
}

impl ExplorerApp {
    /// The app as eframe creates it: on egui's wgpu device when there is one.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        scene: Scene,
        options: ExploreOptions,
    ) -> Result<ExplorerApp, BasinsError> {
        let render = cc.wgpu_render_state.clone();
        let gpu = render.as_ref().map(|r| {
            Arc::new(GpuContext::from_device(
                r.adapter.clone(),
                r.device.clone(),
                r.queue.clone(),
            ))
        });
        let chosen = choose_engine(
            options.backend,
            options.threads,
            options.precision,
            gpu.as_ref(),
        )?;
        if let Some(note) = &chosen.note {
            eprintln!("{note}");
        }
        if let Some(ctx) = &gpu {
            eprintln!("window and painter on {}", ctx.describe());
        }
        eprintln!("engine: {}", chosen.engine.describe());
        let app =
            ExplorerApp::with_engine(scene, options, chosen.engine, chosen.chunk, render, gpu)?;
        app.set_context(&cc.egui_ctx);
        Ok(app)
    }

    /// Route the worker's "something finished" to `ctx` (done on every frame too).
    fn set_context(&self, ctx: &egui::Context) {
        if let Ok(mut slot) = self.wake_ctx.lock()
            && slot.is_none()
        {
            *slot = Some(ctx.clone());
        }
    }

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

    /// The app on a given engine (tests pass a recording one), with or
    /// without egui's wgpu render state.
    pub fn with_engine(
        scene: Scene,
        options: ExploreOptions,
        engine: Box<dyn Engine + Send>,
        chunk: usize,
        render: Option<RenderState>,
        gpu: Option<Arc<GpuContext>>,
    ) -> Result<ExplorerApp, BasinsError> {
        let wake_ctx: Arc<std::sync::Mutex<Option<egui::Context>>> = Default::default();
        let slot = Arc::clone(&wake_ctx);
        let wake: Arc<dyn Fn() + Send + Sync> = Arc::new(move || {
            if let Ok(ctx) = slot.lock()
                && let Some(ctx) = ctx.as_ref()
            {
                ctx.request_repaint();
            }
        });
        let painter = match &gpu {
            Some(ctx) => Some(Painter::new(ctx)?),
            None => None,
        };
        let session = Session::new(scene, engine, chunk, Arc::clone(&wake))?;
        let shot = match &options.screenshot {
            Some(p) => Shot::Waiting(p.clone()),
            None => Shot::Off,
        };
        let dot_rattlers = options.dot_rattlers;
        let replay = options.replay;
        let mut app = ExplorerApp {
            session,
            options,
            render,
            gpu,
            painter,
            texture: MapTexture::None,
            dirty: true,
            last_paint: None,
            legend: Vec::new(),
            wake,
            wake_ctx,
            last_map: None,
            drag: None,
            pan: None,
            pan_offset: [0.0, 0.0],
            inspected: None,
            pending_pixel: None,
            replay_job: None,
            replay: None,
            dot_rattlers,
            rattler_packing: None,
            scene_path: "scene.toml".into(),
            png_path: "explore.png".into(),
            csv_path: "explore.csv".into(),
            message: None,
            stats: FrameStats::default(),
            started: Instant::now(),
            shot,
            spare_partners: Vec::new(),
        };
        if let Some([c, r]) = replay {
            app.start_replay(c, r);
        }
        Ok(app)
    }

    fn say(&mut self, text: impl Into<String>, error: bool) {
        let text = text.into();
        if error {
            eprintln!("explore: {text}");
        }
        self.message = Some((text, error));
    }

    /// Push an edited scene to the session (refused edits leave it as it was).
    pub fn apply_scene(&mut self, scene: Scene) {
        if scene == *self.session.scene() {
            return;
        }
        match self.session.set_scene(scene) {
            Ok(recomputed) => {
                self.dirty = true;
                if recomputed {
                    self.inspected = None;
                    self.rattler_packing = None;
                }
            }
            Err(e) => self.say(e.to_string(), true),
        }
    }

    /// Open a scene file (the load button, a file dropped on the window).
    pub fn open_scene(&mut self, path: &Path) {
        match Scene::load(path) {
            Ok(scene) => {
                self.scene_path = path.display().to_string();
                self.apply_scene(scene);
                self.say(format!("opened {}", path.display()), false);
            }
            Err(e) => self.say(e.to_string(), true),
        }
    }

    fn set_precision(&mut self, precision: Precision) {
        match choose_engine(
            self.options.backend,
            self.options.threads,
            precision,
            self.gpu.as_ref(),
        ) {
            Ok(chosen) => {
                self.options.precision = precision;
                self.session
                    .set_engine(chosen.engine, chosen.chunk, Arc::clone(&self.wake));
                self.dirty = true;
                self.say(format!("engine: {}", self.session.engine()), false);
            }
            Err(e) => self.say(e.to_string(), true),
        }
    }

    /// Export the map as `basins map` would write it (PNG) and its CSV.
    pub fn export_png(&mut self, path: &Path) -> Result<(), BasinsError> {
        let map = self.session.map_for_export();
        let img = render::figure::map_figure(&map, &CpuPainter, None, self.options.precision)?;
        img.save(path)
            .map_err(|e| BasinsError::invalid(format!("writing {}: {e}", path.display())))
    }

    pub fn export_csv(&mut self, path: &Path) -> Result<(), BasinsError> {
        let map = self.session.map_for_export();
        map.write_csv_with_header(path, &map.provenance(self.options.precision))
    }

    /// Rebuild the texture and the legend from the session's pixels.
    fn refresh(&mut self, egui_ctx: &egui::Context) {
        let scene = self.session.scene().clone();
        let shown = self.session.display_pixels();
        let (field, palette, _) =
            render::paint_input(&scene, self.session.catalogue(), &shown, scene.view.color);
        let mut painted_on_gpu = false;
        if let (Some(ctx), Some(painter), Some(render)) = (&self.gpu, &self.painter, &self.render) {
            match painter.paint(ctx, &field, &palette) {
                Ok(painted) => {
                    let mut renderer = render.renderer.write();
                    let id = match &self.texture {
                        MapTexture::Native { id, .. } => {
                            renderer.update_egui_texture_from_wgpu_texture(
                                &render.device,
                                &painted.view,
                                wgpu::FilterMode::Nearest,
                                *id,
                            );
                            *id
                        }
                        _ => renderer.register_native_texture(
                            &render.device,
                            &painted.view,
                            wgpu::FilterMode::Nearest,
                        ),
                    };
                    drop(renderer);
                    self.texture = MapTexture::Native {
                        id,
                        _painted: painted,
                    };
                    painted_on_gpu = true;
                }
                Err(e) => self.say(format!("GPU painter: {e}; painting on the CPU"), true),
            }
        }
        if !painted_on_gpu {
            let rgba = paint::paint_pixels(&field, &palette);
            let image = egui::ColorImage::from_rgba_unmultiplied(
                [field.width as usize, field.height as usize],
                &rgba,
            );
            match &mut self.texture {
                MapTexture::Managed(handle) => handle.set(image, egui::TextureOptions::NEAREST),
                _ => {
                    self.texture = MapTexture::Managed(egui_ctx.load_texture(
                        "basins-map",
                        image,
                        egui::TextureOptions::NEAREST,
                    ))
                }
            }
        }
        self.legend = self.legend_rows(&scene);
        self.dirty = false;
        self.last_paint = Some(Instant::now());
    }

    /// Legend rows: the map's own legend over the finished pixels, with a
    /// thumbnail of a final state beside each microstate or packing.
    fn legend_rows(&self, scene: &Scene) -> Vec<LegendRow> {
        let finished: Vec<PixelRecord> = self.session.finished_pixels().cloned().collect();
        let (_, _, legend) =
            render::paint_input(scene, self.session.catalogue(), &finished, scene.view.color);
        let system = &scene.system;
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
            .collect()
    }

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
        self.replay_job = Some(ReplayJob::spawn(
            (col, row),
            scene.system.clone(),
            scene.protocol,
            initial,
            REPLAY_FRAMES,
            Arc::clone(&self.wake),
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

    fn poll(&mut self, ctx: &egui::Context) {
        if self.session.poll() {
            self.dirty = true;
            // A pixel waited for in the inspector may have arrived.
            if let Some((c, r)) = self.pending_pixel {
                self.inspect(c, r);
            }
        }
        if let Some(job) = &self.replay_job
            && let Some(result) = job.take()
        {
            self.replay = result.map(|r| (r, 0.0, true));
            self.replay_job = None;
        }
        if self.options.rattler_view && self.rattler_packing.is_none() {
            self.rattler_packing = self
                .session
                .catalogue()
                .packings
                .iter()
                .position(|p| p.n_rattlers > 0);
        }
        let repaint_due = self.last_paint.is_none_or(|t| t.elapsed() >= REPAINT_EVERY)
            || self.session.progress().done;
        if self.dirty && repaint_due {
            self.refresh(ctx);
        }
    }

    /// The whole UI; `eframe::App::ui` calls it, and so do the kittest tests.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        if let Some(last) = self.stats.last {
            self.stats
                .intervals_ms
                .push(last.elapsed().as_secs_f32() * 1e3);
        }
        self.stats.last = Some(t0);
        self.set_context(ui.ctx());
        let ctx = ui.ctx().clone();
        self.poll(&ctx);
        let dropped: Vec<PathBuf> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if let Some(path) = dropped.last() {
            self.open_scene(path);
        }

        egui::Panel::left("basins-controls")
            .resizable(true)
            .default_size(270.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
        egui::Panel::right("basins-legend")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.legend_ui(ui);
                    ui.separator();
                    self.inspector_ui(ui);
                    self.rattler_cloud_ui(ui);
                });
            });
        egui::Panel::bottom("basins-status").show(ui, |ui| self.status_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.map_ui(ui));
        self.replay_window(ui.ctx());

        if self.options.frame_stats {
            // Measuring: repaint continuously, so that the intervals are the
            // cost of a frame rather than the wait for the next event.
            ui.ctx().request_repaint();
        } else if !self.session.progress().done || self.replay_job.is_some() {
            ui.ctx().request_repaint_after(REPAINT_EVERY);
        }
        self.stats.ui_ms.push(t0.elapsed().as_secs_f32() * 1e3);
        self.exit_logic(ui.ctx());
    }

    fn exit_logic(&mut self, ctx: &egui::Context) {
        let elapsed = self.started.elapsed().as_secs_f64();
        let time_up = self.options.exit_after.is_some_and(|t| elapsed >= t);
        match std::mem::replace(&mut self.shot, Shot::Off) {
            Shot::Off => {
                if time_up {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            Shot::Waiting(path) => {
                // Shoot once the map is complete and painted (a few frames
                // later, so that the texture is on screen), or when time is up.
                let replaying =
                    self.replay_job.is_some() || self.replay.as_ref().is_some_and(|r| r.2);
                let ready = self.session.progress().done && !self.dirty && !replaying;
                if (ready && self.stats.intervals_ms.len() > 5) || time_up {
                    let (tx, rx) = channel();
                    let ctx2 = ctx.clone();
                    ctx.request_screenshot(move |image| {
                        let result = save_color_image(&image, &path);
                        let _ = tx.send(result);
                        ctx2.request_repaint();
                    });
                    self.shot = Shot::Requested(rx);
                } else {
                    self.shot = Shot::Waiting(path);
                    ctx.request_repaint_after(Duration::from_millis(50));
                }
            }
            Shot::Requested(rx) => match rx.try_recv() {
                Ok(result) => {
                    match result {
                        Ok(()) => eprintln!(
                            "screenshot saved ({} of {} pixels finished)",
                            self.session.progress().finished,
                            self.session.progress().total
                        ),
                        Err(e) => eprintln!("screenshot failed: {e}"),
                    }
                    self.shot = Shot::Done;
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
                Err(_) => {
                    self.shot = Shot::Requested(rx);
                    ctx.request_repaint_after(Duration::from_millis(20));
                }
            },
            Shot::Done => self.shot = Shot::Done,
        }
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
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
                for preset in [
                    Preset::Reference,
                    Preset::Fast,
                    Preset::Escape,
                    Preset::Quick,
                    Preset::Survey,
                    Preset::Preview,
                ] {
                    if ui
                        .selectable_label(current == preset.name(), preset.name())
                        .clicked()
                    {
                        // b_tilde is the physics under study: a preset keeps it.
                        let b = scene.protocol.b_tilde;
                        scene.protocol = preset.protocol();
                        scene.protocol.b_tilde = b;
                    }
                }
            });
        let mut precision = self.options.precision;
        egui::ComboBox::from_label("precision")
            .selected_text(precision.name())
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut precision, Precision::F64, "f64 (MODEL.md)");
                ui.selectable_value(&mut precision, Precision::F32, "f32 (GPU only)");
            });
        if precision != self.options.precision {
            self.set_precision(precision);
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
            if ui.button("zoom in").clicked() {
                scene.slice.window = zoom_window(w, center_of(w), 0.5);
            }
            if ui.button("zoom out").clicked() {
                scene.slice.window = zoom_window(w, center_of(w), 2.0);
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

        ui.separator();
        ui.label("View");
        egui::ComboBox::from_label("colour")
            .selected_text(color_name(scene.view.color))
            .show_ui(ui, |ui| {
                for mode in [
                    ColorMode::Microstate,
                    ColorMode::Packing,
                    ColorMode::Phi,
                    ColorMode::Steps,
                    ColorMode::Rattlers,
                ] {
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
        if !self.session.progress().done {
            ui.small("exports before the map is finished show the rest as 'not run'");
        }
        self.apply_scene(scene);
        if let Some(path) = open {
            self.open_scene(&path);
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

    fn status_ui(&mut self, ui: &mut egui::Ui) {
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

    fn map_ui(&mut self, ui: &mut egui::Ui) {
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
                window = pan_window(window, self.pan_offset);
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

    fn legend_ui(&mut self, ui: &mut egui::Ui) {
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
                    draw_state(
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

    fn inspector_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Pixel");
        let Some(ins) = &self.inspected else {
            match self.pending_pixel {
                Some((c, r)) => ui.label(format!(
                    "pixel ({c}, {r}) is not computed yet (its colour comes from a coarser pass)"
                )),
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
                    draw_state(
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
    fn rattler_cloud_ui(&mut self, ui: &mut egui::Ui) {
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

    fn replay_window(&mut self, ctx: &egui::Context) {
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
                draw_state(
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

/// A final state with a precomputed analysis (legend thumbnails, inspector).
fn draw_state(
    painter: &egui::Painter,
    rect: Rect,
    system: &System,
    positions: &[f64],
    phi: f64,
    analysis: &Analysis,
) {
    view::draw_state(painter, rect, system, positions, phi, analysis);
}

fn color_name(mode: ColorMode) -> &'static str {
    match mode {
        ColorMode::Microstate => "microstate (Fig. 2)",
        ColorMode::Packing => "distinct packing",
        ColorMode::Phi => "phi_J",
        ColorMode::Steps => "MD steps (cost)",
        ColorMode::Rattlers => "number of rattlers",
    }
}

fn center_of(w: [f64; 4]) -> [f64; 2] {
    [0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])]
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

/// Shift window `w` by `-offset` (the content follows the pointer), inside the box.
pub fn pan_window(w: [f64; 4], offset: [f64; 2]) -> [f64; 4] {
    let shift = |lo: f64, hi: f64, d: f64| -> (f64, f64) {
        let size = hi - lo;
        let a = (lo - d).clamp(0.0, 1.0 - size);
        (a, a + size)
    };
    let (x0, x1) = shift(w[0], w[1], offset[0]);
    let (y0, y1) = shift(w[2], w[3], offset[1]);
    [x0, x1, y0, y1]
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

fn save_color_image(image: &egui::ColorImage, path: &Path) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| c.to_srgba_unmultiplied())
        .collect();
    let img = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| "screenshot has the wrong size".to_string())?;
    img.save(path)
        .map_err(|e| format!("writing {}: {e}", path.display()))
}

impl eframe::App for ExplorerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn on_exit(&mut self) {
        if self.options.frame_stats {
            println!("{}", self.stats.summary());
        }
    }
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

    #[test]
    fn pan_moves_the_content_with_the_pointer_inside_the_box() {
        let w = pan_window([0.2, 0.4, 0.2, 0.4], [0.1, -0.1]);
        assert!((w[0] - 0.1).abs() < 1e-12 && (w[2] - 0.3).abs() < 1e-12);
        assert_eq!(
            pan_window([0.0, 0.5, 0.5, 1.0], [0.3, -0.3]),
            [0.0, 0.5, 0.5, 1.0]
        );
    }
}
