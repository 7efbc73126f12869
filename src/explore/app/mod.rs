//! The eframe shell of the explorer: side panel of controls, the map in the
//! central panel, legend and pixel inspector on the right, the replay window.
//! All computing goes through [`Session`]; this folder only shows and edits.
//!
//! This file holds the app itself (start-up, the frame loop, the exit and
//! screenshot logic); each panel is a child module that adds its own
//! `impl ExplorerApp` block:
//! - `controls`: the side panel (scene, system, protocol, slice, view,
//!   files) and the status bar;
//! - `map_view`: the central map (zoom, pan, pointer to pixel, partner
//!   dragging);
//! - `legend`: the legend rows and their thumbnails;
//! - `inspector`: the pixel inspector and the rattler view;
//! - `replay_window`: the window that plays one pixel's trajectory
//!   (recorded by [`super::replay`]);
//! - `export`: PNG and CSV exports and the screenshot file;
//! - `series`: the protocol series (`basins continue`) and its play control.

mod controls;
mod determinacy;
mod export;
mod files;
mod inspector;
mod legend;
mod map_view;
mod panel_state;
mod protocol_fields;
mod replay_window;
mod series;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;
use web_time::Instant;

use eframe::egui;
use eframe::egui_wgpu::RenderState;

use super::background::ReplayJob;
use super::background::{TaskRunner, Threads};
use super::replay::Replay;
use super::session::{Executor, Session, Wake, Worker};

use super::options::{ExploreOptions, choose_engine};
use super::view::BoxToScreen;
use crate::backend::BackendChoice;
use crate::engine::Engine;
use crate::error::BasinsError;
use crate::gpu::{GpuContext, PaintedTexture, Painter};
use crate::model::Precision;
use crate::paint;
use crate::render;
use crate::scene::Scene;

pub use controls::{N_MAX_EXPLORE, RESOLUTION};
pub use map_view::{pan_window_by_pixels, zoom_window, zoom_window_by_three};
pub use panel_state::DEFAULT_SERIES;

pub use files::Files;
use files::save_color_image;
use panel_state::{DeterminacyView, Inspected, LegendRow};
use protocol_fields::ProtocolText;

/// Time between two repaints while refining, where the window is drawn by
/// a GPU: ten frames a second show the map growing.
const REPAINT_EVERY: Duration = Duration::from_millis(100);

/// The same where the window is drawn by a software rasteriser (lavapipe,
/// llvmpipe): one frame costs ~150-200 ms of CPU at 1280 x 820, taken from
/// the engine on the same cores. At four frames a second the window took
/// 41% of the CPU and the 128 x 128 Fig. 2 map twice as long as `basins
/// map`; input still repaints at once.
const REPAINT_EVERY_SOFTWARE: Duration = Duration::from_millis(1000);

/// The repaint interval for a window drawn on `render`'s adapter.
fn repaint_interval(render: Option<&RenderState>) -> Duration {
    match render.map(|r| r.adapter.get_info().device_type) {
        Some(eframe::wgpu::DeviceType::Cpu) => REPAINT_EVERY_SOFTWARE,
        // No wgpu state only in tests, which step frames themselves.
        Some(_) | None => REPAINT_EVERY,
    }
}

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

/// An executor for the map and the pixels per chunk that suit it.
pub struct ChosenExecutor {
    pub executor: Box<dyn Executor>,
    pub chunk: usize,
    /// Said in the window when the choice was not taken literally.
    pub note: Option<String>,
}

/// What a front end without threads or paths (the browser) brings to the
/// app: where chunks run, for a backend and precision (asked at start and
/// whenever either changes), and how files come and go.
pub struct FrontEnd {
    pub executors: Box<dyn Fn(BackendChoice, Precision) -> Result<ChosenExecutor, BasinsError>>,
    pub files: Box<dyn Files>,
    /// Where one-off jobs (replay, the uncertainty study) run: never on
    /// the page's own thread.
    pub tasks: Box<dyn TaskRunner>,
    /// Time between repaints while refining: a page cannot tell whether a
    /// GPU or a software rasteriser draws it, and the frames share the
    /// cores with the workers.
    pub repaint_every: Duration,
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
    wake: Wake,
    /// Time between repaints while refining (longer on a software adapter).
    repaint_every: Duration,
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
    frames_since_done: u32,
    started: Instant,
    shot: Shot,
    /// Partners of labels beyond the current N, kept for when N grows back.
    spare_partners: Vec<[f64; 2]>,
    determinacy: DeterminacyView,
    /// The browser's executors and files; `None` in a native window.
    front: Option<FrontEnd>,
    /// The protocol fields' text boxes while edited, and the last refusal.
    protocol_text: ProtocolText,
    series: panel_state::SeriesView,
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

    /// The app in a front end that brings its own executors and files (the
    /// browser, `web/`); the map is painted on the CPU.
    pub fn with_front_end(
        egui_ctx: &egui::Context,
        scene: Scene,
        options: ExploreOptions,
        front: FrontEnd,
    ) -> Result<ExplorerApp, BasinsError> {
        let chosen = (front.executors)(options.backend, options.precision)?;
        let mut app = ExplorerApp::build(
            scene,
            options,
            |_| chosen.executor,
            chosen.chunk,
            None,
            None,
        )?;
        app.repaint_every = front.repaint_every;
        app.front = Some(front);
        if let Some(note) = chosen.note {
            app.say(note, false);
        }
        app.set_context(egui_ctx);
        Ok(app)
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
        ExplorerApp::build(
            scene,
            options,
            |wake| Box::new(Worker::spawn(engine, wake.clone())),
            chunk,
            render,
            gpu,
        )
    }

    /// The app on the executor `executor` makes (given the app's wake).
    fn build(
        scene: Scene,
        options: ExploreOptions,
        executor: impl FnOnce(&Wake) -> Box<dyn Executor>,
        chunk: usize,
        render: Option<RenderState>,
        gpu: Option<Arc<GpuContext>>,
    ) -> Result<ExplorerApp, BasinsError> {
        let wake_ctx: Arc<std::sync::Mutex<Option<egui::Context>>> = Default::default();
        let slot = Arc::clone(&wake_ctx);
        // Chunks come back several times a second: repaint for them at the
        // repaint interval, so that drawing the window does not take a core
        // from the engine, unless the worker has run dry. Input repaints at
        // once.
        let repaint_every = repaint_interval(render.as_ref());
        let later_slot = Arc::clone(&slot);
        let wake = Wake {
            later: Arc::new(move || {
                if let Ok(ctx) = later_slot.lock()
                    && let Some(ctx) = ctx.as_ref()
                {
                    ctx.request_repaint_after(repaint_every);
                }
            }),
            now: Arc::new(move || {
                if let Ok(ctx) = slot.lock()
                    && let Some(ctx) = ctx.as_ref()
                {
                    ctx.request_repaint();
                }
            }),
        };
        let painter = match &gpu {
            Some(ctx) => Some(Painter::new(ctx)?),
            None => None,
        };
        let session = Session::with_executor(scene, executor(&wake), chunk, options.refine)?;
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
            repaint_every,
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
            frames_since_done: 0,
            started: Instant::now(),
            shot,
            spare_partners: Vec::new(),
            determinacy: Default::default(),
            front: None,
            protocol_text: Default::default(),
            series: Default::default(),
        };
        if let Some([c, r]) = replay {
            app.start_replay(c, r);
        }
        Ok(app)
    }

    /// Pin the map once it is finished and recompute at `b_tilde` (what
    /// `--compare-b-tilde` and a link's `compare=` ask for).
    pub fn compare_at(&mut self, b_tilde: f64) {
        self.options.compare_b_tilde = Some(b_tilde);
    }

    /// Compute the series `vary` (`FIELD=V1,V2,...`) of the scene at the
    /// first frame (what `--series` and a link's `series=` ask for).
    pub fn series_at(&mut self, vary: &str) {
        self.options.series = Some(vary.to_string());
    }

    /// Frames of the series computed so far (0 before one is done), and
    /// the frame shown.
    pub fn series_state(&self) -> (usize, Option<usize>) {
        (self.series.frames(), self.series.current())
    }

    /// Show `text` in the status bar (an error in red); front ends say what
    /// they could not do (a malformed link) here too.
    pub fn say(&mut self, text: impl Into<String>, error: bool) {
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
        match std::fs::read_to_string(path) {
            Ok(text) => self.open_scene_text(&path.display().to_string(), &text),
            Err(e) => self.say(BasinsError::io(path, e).to_string(), true),
        }
    }

    /// Open a scene from its text; `name` names it in messages (a path, or
    /// a browser's file name).
    pub fn open_scene_text(&mut self, name: &str, text: &str) {
        match Scene::parse(text, Path::new(name)) {
            Ok(scene) => {
                self.scene_path = name.to_string();
                self.apply_scene(scene);
                self.say(format!("opened {name}"), false);
            }
            Err(e) => self.say(e.to_string(), true),
        }
    }

    /// The status bar's message (what the app last said), and whether it is
    /// an error.
    pub fn status_message(&self) -> Option<(&str, bool)> {
        self.message.as_ref().map(|(t, e)| (t.as_str(), *e))
    }

    /// Where one-off jobs run: the front end's runner, else threads.
    pub(super) fn tasks(&self) -> &dyn TaskRunner {
        match &self.front {
            Some(front) => front.tasks.as_ref(),
            None => &Threads,
        }
    }

    /// The backend asked for (`auto` included).
    pub fn backend(&self) -> BackendChoice {
        self.options.backend
    }

    /// Ask the front end for the executor of the current backend and
    /// precision again (the browser, once `auto`'s measurement is in).
    pub fn reselect_engine(&mut self) {
        self.set_engine_choice(self.options.backend, self.options.precision);
    }

    fn set_precision(&mut self, precision: Precision) {
        self.set_engine_choice(self.options.backend, precision);
    }

    fn set_backend(&mut self, backend: BackendChoice) {
        self.set_engine_choice(backend, self.options.precision);
    }

    /// A new backend or precision: a new executor, and the map starts over.
    fn set_engine_choice(&mut self, backend: BackendChoice, precision: Precision) {
        let chosen = match &self.front {
            Some(front) => (front.executors)(backend, precision),
            None => choose_engine(backend, self.options.threads, precision, self.gpu.as_ref()).map(
                |chosen| ChosenExecutor {
                    executor: Box::new(Worker::spawn(chosen.engine, self.wake.clone())),
                    chunk: chosen.chunk,
                    note: chosen.note,
                },
            ),
        };
        match chosen {
            Ok(chosen) => {
                self.options.backend = backend;
                self.options.precision = precision;
                self.session.set_executor(chosen.executor, chosen.chunk);
                self.dirty = true;
                let note = chosen.note.map(|n| format!("; {n}")).unwrap_or_default();
                self.say(format!("engine: {}{note}", self.session.engine()), false);
            }
            Err(e) => self.say(e.to_string(), true),
        }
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
        self.determinacy_refresh();
        self.dirty = false;
        self.last_paint = Some(Instant::now());
    }

    fn poll(&mut self, ctx: &egui::Context) {
        if self.session.poll() {
            self.dirty = true;
            // A pixel waited for in the inspector may have arrived.
            if let Some((c, r)) = self.pending_pixel {
                self.inspect(c, r);
            }
        }
        self.determinacy_poll();
        self.compare_pending();
        self.series_pending();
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
        let repaint_due = self
            .last_paint
            .is_none_or(|t| t.elapsed() >= self.repaint_every)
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
        // Native drops name a path; a browser reads the file for the front end.
        let dropped = ui.ctx().input(|i| i.raw.dropped_files.last().cloned());
        if let Some(file) = dropped {
            match &self.front {
                Some(front) => front.files.dropped(file),
                None if !file.path().as_os_str().is_empty() => self.open_scene(file.path()),
                None => {}
            }
        }
        if let Some((name, text)) = self.front.as_ref().and_then(|f| f.files.opened()) {
            self.open_scene_text(&name, &text);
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
                    self.measures_ui(ui);
                    ui.separator();
                    self.series_ui(ui);
                    ui.separator();
                    self.inspector_ui(ui);
                    self.rattler_cloud_ui(ui);
                });
            });
        egui::Panel::bottom("basins-status").show(ui, |ui| self.status_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.map_ui(ui));
        self.replay_window(ui.ctx());
        self.series_window(ui.ctx());

        if self.options.frame_stats {
            // Measuring: repaint continuously, so that the intervals are the
            // cost of a frame rather than the wait for the next event.
            ui.ctx().request_repaint();
        } else if !self.session.progress().done
            || self.replay_job.is_some()
            || self.determinacy.busy()
            || self.series.busy()
        {
            ui.ctx().request_repaint_after(self.repaint_every);
        }
        self.frames_since_done = if self.session.progress().done && !self.dirty {
            self.frames_since_done.saturating_add(1)
        } else {
            0
        };
        self.stats.ui_ms.push(t0.elapsed().as_secs_f32() * 1e3);
        self.exit_logic(ui.ctx());
    }

    /// Frames drawn since the map was last finished and shown whole (0
    /// while it refines): what a screenshot waits for.
    pub fn frames_since_done(&self) -> u32 {
        self.frames_since_done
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
                // `--compare-b-tilde`: the shot is of the second map.
                let comparing = self.options.compare_b_tilde.is_some();
                // `--series`: the shot shows the series' window with its first frame.
                let series = self.options.series.is_some() || self.series.busy();
                let ready = self.session.progress().done
                    && !self.dirty
                    && !replaying
                    && !comparing
                    && !series;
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
                    ctx.request_repaint_after(self.repaint_every);
                }
            }
            Shot::Requested(rx) => match rx.try_recv() {
                Ok(result) => {
                    match result {
                        Ok(()) => eprintln!(
                            "screenshot saved ({} of {} pixels finished)\n{} frames drawn",
                            self.session.progress().finished,
                            self.session.progress().total,
                            self.stats.intervals_ms.len() + 1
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
}

impl eframe::App for ExplorerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    /// The page reaches the app through this (`web/`: `window.basins`).
    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }

    fn on_exit(&mut self) {
        if self.options.frame_stats {
            println!("{}", self.stats.summary());
        }
    }
}
