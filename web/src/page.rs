//! Start-up of the page and `window.basins`, the contract that tests and
//! outside scripts rely on (docs/web.md, docs/explorer.md):
//! - `basins.state()`: `{finished, computed, filled, total, backend, error,
//!   status}`: `finished` true once every pixel is known; `computed` pixels
//!   run, `filled` pixels filled by boundary refinement, `total` pixels;
//!   `backend` the engine's description; `error` the session's error or
//!   `null`; `status` the status bar's last message (`auto`'s choice) or
//!   `null`; `drawn` frames drawn since the map finished (0 while it refines);
//! - `basins.csv()`: the CSV `basins map --data` writes for the map shown
//!   (pixels not yet run as `not-run`, as after Ctrl-C);
//! - `basins.link()`: a link (the page's address with `#scene=`) that
//!   restores the current scene exactly; `basins.sceneToml()` its text;
//! - `basins.message()`: why the page's link was refused (the scene parser's
//!   own message), or `null`;
//! - `basins.replay(col, row)`: replay a pixel (a task of the workers);
//!   `state().replayFrames` its frames once recorded (else `null`);
//! - `basins.png()`: the map figure as PNG bytes (a `Uint8Array`; what
//!   *download PNG* saves), or an exception naming what failed.

use std::cell::RefCell;

use basins::Choice;
use basins::backend::{AdapterFacts, BackendChoice, Rates, Route, route};
use basins::error::BasinsError;
use basins::explore::ExploreOptions;
use basins::explore::app::{ChosenExecutor, ExplorerApp, FrontEnd};
use basins::model::Precision;
use basins::scene::Scene;
use eframe::egui;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use std::rc::Rc;

use basins::gpu::GpuEngine;

use crate::files::BrowserFiles;
use crate::gpu::{GpuExecutor, f32_engine, gpu_chunk, open_webgpu, race};
use crate::link::{fragment_of, lesson_fragment, parse_fragment, scene_of};
use crate::pool::{CpuExecutor, Inbox, WorkerPool, WorkerTasks};

/// The worker script, beside the page (`scripts/web.sh build` puts it there).
const WORKER_SCRIPT: &str = "./worker.js";

/// Repaints while the map refines. Headless Chromium draws WebGL with
/// SwiftShader on the CPU, and at egui's native 10 frames a second the
/// page's frames took the cores from the two workers: the 64 x 64 `quick`
/// Fig. 2 map took 54.5 s against 5.8 s for `basins map` (docs/web.md).
/// Input still repaints at once.
const REPAINT_EVERY: std::time::Duration = std::time::Duration::from_millis(1000);

/// At most this many Web Workers, whatever the browser reports.
const MAX_WORKERS: usize = 16;

thread_local! {
    /// The page's start-up, for `basins.timeline()`: what happened when,
    /// in ms since the navigation began.
    static TIMELINE: RefCell<Vec<(&'static str, f64)>> = const { RefCell::new(Vec::new()) };
    static RUNNER: RefCell<Option<eframe::WebRunner>> = const { RefCell::new(None) };
    static LINK_MESSAGE: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Note in the timeline that `what` just happened.
fn mark(what: &'static str) {
    let now = web_sys::window()
        .and_then(|w| w.performance())
        .map_or(f64::NAN, |p| p.now());
    TIMELINE.with(|t| t.borrow_mut().push((what, now)));
}

fn window() -> Result<web_sys::Window, JsValue> {
    web_sys::window().ok_or_else(|| JsValue::from_str("no window"))
}

/// The address's `?key=value`, if any.
fn address_param(window: &web_sys::Window, key: &str) -> Option<String> {
    window
        .location()
        .search()
        .ok()
        .and_then(|s| web_sys::UrlSearchParams::new_with_str(&s).ok())
        .and_then(|p| p.get(key))
}

/// Workers for the map: `?workers=K` in the address, else one per logical
/// core the browser reports.
fn worker_count(window: &web_sys::Window) -> usize {
    let asked = address_param(window, "workers").and_then(|w| w.parse::<usize>().ok());
    let cores = window.navigator().hardware_concurrency() as usize;
    asked.unwrap_or(cores).clamp(1, MAX_WORKERS)
}

/// What the page computes on: the Web Workers, and WebGPU where the browser
/// has it (with `auto`'s measurement of both).
#[derive(Clone)]
struct Engines {
    pool: WorkerPool,
    gpu: Result<Rc<GpuEngine>, String>,
    /// `auto`'s measurement, started in the background the first time
    /// `auto` is asked for.
    race: Rc<RefCell<Option<Result<Rates, String>>>>,
    race_started: Rc<std::cell::Cell<bool>>,
    /// `?measure=1` in the address: `auto` measures even a software adapter.
    force_measure: bool,
    inbox_ctx: egui::Context,
}

impl Engines {
    fn inbox(&self) -> Inbox {
        Inbox::new(&self.inbox_ctx, REPAINT_EVERY)
    }

    fn cpu(&self, note: Option<String>) -> ChosenExecutor {
        ChosenExecutor {
            executor: Box::new(CpuExecutor::new(self.pool.clone(), self.inbox())),
            chunk: basins::explore::chunk_pixels(basins::explore::ChunkPlace::WebWorker),
            note,
        }
    }

    fn gpu(&self, engine: &Rc<GpuEngine>, note: Option<String>) -> ChosenExecutor {
        ChosenExecutor {
            executor: Box::new(GpuExecutor::new(
                Rc::clone(engine),
                self.pool.clone(),
                self.inbox(),
            )),
            chunk: gpu_chunk(engine),
            note,
        }
    }

    /// The executor for a backend and precision: the library's one rule
    /// ([`route`]) with WebGPU as the adapter (which has no f64), so a
    /// software adapter (SwiftShader) sends `auto` straight to the workers
    /// and only a hardware adapter is measured.
    fn executor_for(
        &self,
        backend: BackendChoice,
        precision: Precision,
    ) -> Result<ChosenExecutor, BasinsError> {
        let adapter = || match &self.gpu {
            Ok(engine) => Ok(AdapterFacts {
                // `?measure=1`: treat it as the hardware adapter without
                // f64 that it stands in for (tests on SwiftShader).
                software: engine.context().is_cpu() && !self.force_measure,
                ..AdapterFacts::of(engine.context())
            }),
            Err(e) => Err(e.clone()),
        };
        let engine = || {
            self.gpu
                .as_ref()
                .map_err(|e| BasinsError::Gpu(e.clone()))
                .map(Rc::clone)
        };
        match route(backend, precision, adapter)? {
            Route::Cpu { note } => Ok(self.cpu(note)),
            Route::Gpu { note, .. } => Ok(self.gpu(&engine()?, note)),
            Route::Measure { adapter } => {
                let engine = engine()?;
                if !self.race_started.replace(true) {
                    start_race(
                        Rc::clone(&engine),
                        adapter.clone(),
                        self.pool.clone(),
                        Rc::clone(&self.race),
                    );
                }
                Ok(match &*self.race.borrow() {
                    None => self.cpu(Some(format!(
                        "backend auto: the CPU engine while {adapter} is measured against it"
                    ))),
                    Some(Err(e)) => {
                        self.cpu(Some(format!("backend auto: {e}; using the CPU engine")))
                    }
                    Some(Ok(rates)) => match rates.route(&adapter) {
                        Route::Gpu { note, .. } => self.gpu(&engine, note),
                        Route::Cpu { note } => self.cpu(note),
                        Route::Measure { .. } => self.cpu(None),
                    },
                })
            }
        }
    }
}

/// WebGPU's f32 engine, or why there is none.
async fn open_gpu() -> Result<Rc<GpuEngine>, String> {
    let ctx = open_webgpu().await.map_err(|e| e.to_string())?;
    f32_engine(&ctx).map(Rc::new).map_err(|e| e.to_string())
}

/// Measure WebGPU against the workers; once known, an `auto` page takes the
/// faster (the map starts over on it).
fn start_race(
    engine: Rc<GpuEngine>,
    adapter: String,
    pool: WorkerPool,
    slot: Rc<RefCell<Option<Result<Rates, String>>>>,
) {
    wasm_bindgen_futures::spawn_local(async move {
        let result = race(&engine, &pool)
            .await
            .map_err(|e| format!("WebGPU failed its calibration run: {e}"));
        let (gpu_wins, said) = match &result {
            Ok(rates) => match rates.route(&adapter) {
                Route::Gpu { .. } => (true, None),
                Route::Cpu { note } => (false, note),
                Route::Measure { .. } => (false, None),
            },
            Err(e) => {
                web_sys::console::log_1(&format!("basins: {e}").into());
                (
                    false,
                    Some(format!("backend auto: {e}; the CPU engine stays")),
                )
            }
        };
        *slot.borrow_mut() = Some(result);
        with_app(|app| {
            if app.backend() != BackendChoice::Auto {
                return;
            }
            // Only a win moves the map (it starts over on the GPU).
            if gpu_wins {
                app.reselect_engine();
            } else if let Some(said) = said {
                app.say(said, false);
            }
        });
    });
}

/// `?backend=cpu|gpu|auto` in the address (default auto).
fn backend_asked(window: &web_sys::Window) -> Result<BackendChoice, String> {
    match address_param(window, "backend").as_deref() {
        None => Ok(BackendChoice::Auto),
        Some(name) => BackendChoice::from_name(name).ok_or_else(|| {
            format!(
                "the address asks for backend {name:?}: expected one of {}",
                BackendChoice::names()
            )
        }),
    }
}

/// The scene and comparison a fragment asks for; a refused link gives the
/// paper's scene and the reason.
fn scene_from_fragment(hash: &str) -> Opened {
    let link = match parse_fragment(hash) {
        Ok(link) => link,
        Err(e) => return Opened::refused(e),
    };
    match link.scene_text.as_deref().map(scene_of) {
        None => Opened::of(Scene::paper(), link),
        Some(Ok(scene)) => Opened::of(scene, link),
        Some(Err(e)) => Opened::refused(format!("link refused: {e}")),
    }
}

/// What a link opens: a scene, what to do with it once open, or why the
/// link was refused (the paper's scene then).
struct Opened {
    scene: Scene,
    compare: Option<f64>,
    series: Option<String>,
    message: Option<String>,
}

impl Opened {
    fn of(scene: Scene, link: crate::link::Link) -> Opened {
        Opened {
            scene,
            compare: link.compare_b_tilde,
            series: link.series,
            message: None,
        }
    }

    fn refused(message: String) -> Opened {
        Opened {
            scene: Scene::paper(),
            compare: None,
            series: None,
            message: Some(message),
        }
    }

    /// The scripted steps of the link, once the app shows its scene.
    fn script(&self, app: &mut ExplorerApp) {
        if let Some(b) = self.compare {
            app.compare_at(b);
        }
        if let Some(vary) = &self.series {
            app.series_at(vary);
        }
    }
}

/// Say why a link was refused: in the app's status bar and in the page's
/// `#basins-message` element.
fn show_link_message(message: Option<&str>) {
    LINK_MESSAGE.with(|m| *m.borrow_mut() = message.map(str::to_string));
    if let Some(el) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("basins-message"))
    {
        el.set_text_content(message);
    }
}

/// The library's lessons as links in the page's `#basins-lessons`.
fn show_lessons(document: &web_sys::Document) -> Result<(), JsValue> {
    let Some(list) = document.get_element_by_id("basins-lessons") else {
        return Ok(());
    };
    for (k, lesson) in basins::scene::LESSONS.iter().enumerate() {
        if k > 0 {
            list.append_with_str_1(" · ")?;
        }
        let a = document.create_element("a")?;
        a.set_attribute("href", &lesson_fragment(lesson))?;
        a.set_attribute("title", &format!("assets/{}", lesson.file))?;
        a.set_text_content(Some(lesson.title));
        list.append_with_node_1(&a)?;
    }
    Ok(())
}

/// Run `f` on the app, if it is running.
fn with_app<T>(f: impl FnOnce(&mut ExplorerApp) -> T) -> Option<T> {
    RUNNER.with(|r| {
        let runner = r.borrow();
        let runner = runner.as_ref()?;
        let mut app = runner.app_mut::<ExplorerApp>()?;
        Some(f(&mut app))
    })
}

/// The window draws with WebGL2, and WebGPU only computes: headless
/// Chromium's GPU process (SwiftShader) crashed creating the WebGPU canvas's
/// swap chain ("Could not find SharedImageBackingFactory ...
/// WebgpuSwapChainTexture"), which lost every WebGPU device of the page,
/// the engine's included, and left screenshots blank. egui needs little of
/// a GPU to draw.
fn web_options() -> eframe::WebOptions {
    let mut options = eframe::WebOptions::default();
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(setup) = &mut options.wgpu_options.wgpu_setup {
        setup.instance_descriptor.backends = wgpu::Backends::GL;
    }
    options
}

/// Start the explorer on the canvas `canvas_id`, with the scene of the
/// page's link (or the paper's Fig. 2 slice).
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    console_error_panic_hook::set_once();
    mark("module compiled and instantiated");
    let window = window()?;
    let document = window
        .document()
        .ok_or_else(|| JsValue::from_str("no document"))?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id(&canvas_id)
        .ok_or_else(|| JsValue::from_str(&format!("no element #{canvas_id}")))?
        .dyn_into()?;
    show_lessons(&document)?;
    let mut opened = scene_from_fragment(&window.location().hash()?);
    let backend = backend_asked(&window).unwrap_or_else(|e| {
        opened.message.get_or_insert(e);
        BackendChoice::Auto
    });
    show_link_message(opened.message.as_deref());
    let force_measure = address_param(&window, "measure").as_deref() == Some("1");
    let pool = WorkerPool::new(worker_count(&window), WORKER_SCRIPT)
        .map_err(|e| JsValue::from_str(&e.to_string()))?;
    mark("workers started");
    let gpu = open_gpu().await;
    mark("WebGPU asked for");
    if let Err(e) = &gpu {
        web_sys::console::log_1(&format!("basins: {e}").into());
    }

    let options = ExploreOptions {
        backend,
        // WebGPU has no f64: asking for the GPU asks for its f32 kernel.
        precision: match backend {
            BackendChoice::Gpu => Precision::F32,
            _ => Precision::F64,
        },
        ..ExploreOptions::default()
    };
    let runner = eframe::WebRunner::new();
    runner
        .start(
            canvas,
            web_options(),
            Box::new(move |cc| {
                let task_pool = pool.clone();
                let engines = Engines {
                    pool,
                    gpu,
                    race: Rc::default(),
                    race_started: Rc::default(),
                    force_measure,
                    inbox_ctx: cc.egui_ctx.clone(),
                };
                let front = FrontEnd {
                    executors: Box::new(move |backend, precision| {
                        engines.executor_for(backend, precision)
                    }),
                    files: Box::new(BrowserFiles::new(&cc.egui_ctx)),
                    tasks: Box::new(WorkerTasks { pool: task_pool }),
                    repaint_every: REPAINT_EVERY,
                };
                let mut app =
                    ExplorerApp::with_front_end(&cc.egui_ctx, opened.scene.clone(), options, front)
                        .map_err(|e| e.to_string())?;
                if let Some(m) = &opened.message {
                    app.say(m.clone(), true);
                }
                opened.script(&mut app);
                Ok(Box::new(app))
            }),
        )
        .await?;
    RUNNER.with(|r| *r.borrow_mut() = Some(runner));
    mark("explorer running");
    install_api(&window)?;
    // A lesson link clicked on the page changes only the fragment.
    let on_hash = Closure::<dyn FnMut()>::new(|| {
        let Some(hash) = web_sys::window().and_then(|w| w.location().hash().ok()) else {
            return;
        };
        let opened = scene_from_fragment(&hash);
        show_link_message(opened.message.as_deref());
        with_app(|app| {
            match &opened.message {
                Some(m) => app.say(m.clone(), true),
                None => app.apply_scene(opened.scene.clone()),
            }
            opened.script(app);
        });
    });
    window.add_event_listener_with_callback("hashchange", on_hash.as_ref().unchecked_ref())?;
    on_hash.forget();
    Ok(())
}

fn set(object: &js_sys::Object, key: &str, value: &JsValue) -> Result<(), JsValue> {
    js_sys::Reflect::set(object, &JsValue::from_str(key), value).map(|_| ())
}

/// `window.basins`: see the module's documentation.
fn install_api(window: &web_sys::Window) -> Result<(), JsValue> {
    let api = js_sys::Object::new();
    let state = Closure::<dyn Fn() -> JsValue>::new(|| {
        let out = js_sys::Object::new();
        let filled_in = with_app(|app| {
            let p = app.session.progress();
            let _ = set(&out, "finished", &p.done.into());
            let _ = set(&out, "computed", &(p.computed as f64).into());
            let _ = set(&out, "filled", &((p.finished - p.computed) as f64).into());
            let _ = set(&out, "total", &(p.total as f64).into());
            let _ = set(&out, "backend", &app.session.engine().into());
            let error = app.session.error().map_or(JsValue::NULL, JsValue::from_str);
            let _ = set(&out, "error", &error);
            let said = app
                .status_message()
                .map_or(JsValue::NULL, |(text, _)| JsValue::from_str(text));
            let _ = set(&out, "status", &said);
            let _ = set(&out, "drawn", &app.frames_since_done().into());
            let frames = app
                .replay()
                .map_or(JsValue::NULL, |r| (r.frames.len() as f64).into());
            let _ = set(&out, "replayFrames", &frames);
            let (series_frames, series_shown) = app.series_state();
            let _ = set(&out, "seriesFrames", &(series_frames as f64).into());
            let shown = series_shown.map_or(JsValue::NULL, |k| (k as f64).into());
            let _ = set(&out, "seriesShown", &shown);
            // The page thread's own work: frames built and the ms they took
            // (egui's layout and the session; drawing comes after).
            let _ = set(&out, "frames", &(app.stats.ui_ms.len() as f64).into());
            let ui_ms: f32 = app.stats.ui_ms.iter().sum();
            let _ = set(&out, "uiMs", &f64::from(ui_ms).into());
        });
        if filled_in.is_none() {
            let _ = set(&out, "finished", &false.into());
            let _ = set(&out, "error", &"the explorer is not running".into());
        }
        out.into()
    });
    let csv = Closure::<dyn Fn() -> JsValue>::new(|| {
        with_app(|app| JsValue::from_str(&app.map_csv())).unwrap_or(JsValue::NULL)
    });
    let scene_toml = Closure::<dyn Fn() -> JsValue>::new(|| {
        with_app(|app| JsValue::from_str(&app.session.scene().to_toml())).unwrap_or(JsValue::NULL)
    });
    let link = Closure::<dyn Fn() -> JsValue>::new(|| {
        let base = web_sys::window()
            .and_then(|w| w.location().href().ok())
            .map(|h| h.split('#').next().unwrap_or_default().to_string())
            .unwrap_or_default();
        with_app(|app| JsValue::from_str(&format!("{base}{}", fragment_of(app.session.scene()))))
            .unwrap_or(JsValue::NULL)
    });
    let png = Closure::<dyn Fn() -> Result<JsValue, JsValue>>::new(|| {
        match with_app(|app| app.map_png()) {
            Some(Ok(bytes)) => Ok(js_sys::Uint8Array::from(bytes.as_slice()).into()),
            Some(Err(e)) => Err(JsValue::from_str(&e.to_string())),
            None => Err(JsValue::from_str("the explorer is not running")),
        }
    });
    let message = Closure::<dyn Fn() -> JsValue>::new(|| {
        LINK_MESSAGE.with(|m| {
            m.borrow()
                .as_deref()
                .map_or(JsValue::NULL, JsValue::from_str)
        })
    });
    // The CPU engine's lanes in this browser, each operation checked bitwise
    // against the scalar one here (what `cargo test` checks natively).
    let lanes = Closure::<dyn Fn() -> JsValue>::new(|| {
        let out = js_sys::Object::new();
        let kind = basins::engine::lanes::LaneKind::detect();
        let _ = set(&out, "kind", &kind.name().into());
        let verdict = kind.verify().err().map_or(JsValue::NULL, JsValue::from);
        let _ = set(&out, "error", &verdict);
        out.into()
    });
    let timeline = Closure::<dyn Fn() -> JsValue>::new(|| {
        let out = js_sys::Array::new();
        TIMELINE.with(|t| {
            for (what, ms) in t.borrow().iter() {
                out.push(&js_sys::Array::of2(
                    &JsValue::from_str(what),
                    &JsValue::from(*ms),
                ));
            }
        });
        out.into()
    });
    set(&api, "timeline", timeline.as_ref())?;
    timeline.forget();
    // Every job the workers ran: [worker, kind, pixels, sent ms, answered ms].
    let spans = Closure::<dyn Fn() -> JsValue>::new(|| {
        let out = js_sys::Array::new();
        for span in crate::pool::spans() {
            let row = js_sys::Array::new();
            row.push(&JsValue::from(span.worker as f64));
            row.push(&JsValue::from_str(span.kind));
            row.push(&JsValue::from(span.pixels as f64));
            row.push(&JsValue::from(span.sent_ms));
            row.push(&JsValue::from(span.answered_ms));
            out.push(&row);
        }
        out.into()
    });
    set(&api, "workerSpans", spans.as_ref())?;
    spans.forget();
    // Replay pixel (col, row), as a click on the map does: a task of the
    // workers; `state().replayFrames` once it is recorded.
    let replay = Closure::<dyn Fn(u32, u32)>::new(|col, row| {
        with_app(|app| app.start_replay(col, row));
    });
    set(&api, "replay", replay.as_ref())?;
    replay.forget();
    set(&api, "state", state.as_ref())?;
    set(&api, "lanes", lanes.as_ref())?;
    set(&api, "csv", csv.as_ref())?;
    set(&api, "sceneToml", scene_toml.as_ref())?;
    set(&api, "link", link.as_ref())?;
    set(&api, "message", message.as_ref())?;
    set(&api, "png", png.as_ref())?;
    // The page lives as long as these.
    state.forget();
    csv.forget();
    scene_toml.forget();
    link.forget();
    message.forget();
    png.forget();
    lanes.forget();
    set(window, "basins", &api)
}
