//! Start-up of the page and `window.basins`, the contract that tests and
//! outside scripts rely on (README, "The web explorer"):
//! - `basins.state()`: `{finished, computed, filled, total, backend, error}`:
//!   `finished` true once every pixel is known; `computed` pixels run,
//!   `filled` pixels filled by boundary refinement, `total` pixels; `backend`
//!   the engine's description; `error` the session's error or `null`;
//! - `basins.csv()`: the CSV `basins map --data` writes for the map shown
//!   (pixels not yet run as `not-run`, as after Ctrl-C);
//! - `basins.link()`: a link (the page's address with `#scene=`) that
//!   restores the current scene exactly; `basins.sceneToml()` its text;
//! - `basins.message()`: why the page's link was refused (the scene parser's
//!   own message), or `null`.

use std::cell::RefCell;

use basins::backend::BackendChoice;
use basins::error::BasinsError;
use basins::explore::ExploreOptions;
use basins::explore::app::{ChosenExecutor, ExplorerApp, FrontEnd};
use basins::model::Precision;
use basins::scene::Scene;
use eframe::egui;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use crate::files::BrowserFiles;
use crate::link::{fragment_of, parse_fragment, scene_of};
use crate::pool::{WEB_CHUNK, WorkerPool};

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
    static RUNNER: RefCell<Option<eframe::WebRunner>> = const { RefCell::new(None) };
    static LINK_MESSAGE: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn window() -> Result<web_sys::Window, JsValue> {
    web_sys::window().ok_or_else(|| JsValue::from_str("no window"))
}

/// Workers for the map: `?workers=K` in the address, else one per logical
/// core the browser reports.
fn worker_count(window: &web_sys::Window) -> usize {
    let asked = window
        .location()
        .search()
        .ok()
        .and_then(|s| web_sys::UrlSearchParams::new_with_str(&s).ok())
        .and_then(|p| p.get("workers"))
        .and_then(|w| w.parse::<usize>().ok());
    let cores = window.navigator().hardware_concurrency() as usize;
    asked.unwrap_or(cores).clamp(1, MAX_WORKERS)
}

/// The executor for a backend and precision. The browser computes on the
/// CPU engine (f64) in Web Workers; the GPU engine does not run here yet.
fn executor_for(
    backend: BackendChoice,
    precision: Precision,
    workers: usize,
    ctx: &egui::Context,
) -> Result<ChosenExecutor, BasinsError> {
    if backend == BackendChoice::Gpu || precision == Precision::F32 {
        return Err(BasinsError::invalid(
            "the GPU engine (and with it f32) does not run in the browser build yet: \
             choose backend cpu or auto, precision f64",
        ));
    }
    let note = (backend == BackendChoice::Auto)
        .then(|| "auto: the CPU engine in Web Workers (no GPU engine in the browser)".to_string());
    Ok(ChosenExecutor {
        executor: Box::new(WorkerPool::new(workers, WORKER_SCRIPT, ctx, REPAINT_EVERY)?),
        chunk: WEB_CHUNK,
        note,
    })
}

/// The scene and comparison a fragment asks for; a refused link gives the
/// paper's scene and the reason.
fn scene_from_fragment(hash: &str) -> (Scene, Option<f64>, Option<String>) {
    let link = match parse_fragment(hash) {
        Ok(link) => link,
        Err(e) => return (Scene::paper(), None, Some(e)),
    };
    match link.scene_text.as_deref().map(scene_of) {
        None => (Scene::paper(), link.compare_b_tilde, None),
        Some(Ok(scene)) => (scene, link.compare_b_tilde, None),
        Some(Err(e)) => (Scene::paper(), None, Some(format!("link refused: {e}"))),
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

/// Run `f` on the app, if it is running.
fn with_app<T>(f: impl FnOnce(&mut ExplorerApp) -> T) -> Option<T> {
    RUNNER.with(|r| {
        let runner = r.borrow();
        let runner = runner.as_ref()?;
        let mut app = runner.app_mut::<ExplorerApp>()?;
        Some(f(&mut app))
    })
}

/// Start the explorer on the canvas `canvas_id`, with the scene of the
/// page's link (or the paper's Fig. 2 slice).
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    console_error_panic_hook::set_once();
    let window = window()?;
    let document = window
        .document()
        .ok_or_else(|| JsValue::from_str("no document"))?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id(&canvas_id)
        .ok_or_else(|| JsValue::from_str(&format!("no element #{canvas_id}")))?
        .dyn_into()?;
    let (scene, compare, message) = scene_from_fragment(&window.location().hash()?);
    show_link_message(message.as_deref());
    let workers = worker_count(&window);
    let runner = eframe::WebRunner::new();
    runner
        .start(
            canvas,
            eframe::WebOptions::default(),
            Box::new(move |cc| {
                let ctx = cc.egui_ctx.clone();
                let front = FrontEnd {
                    executors: Box::new(move |backend, precision| {
                        executor_for(backend, precision, workers, &ctx)
                    }),
                    files: Box::new(BrowserFiles::new(&cc.egui_ctx)),
                    repaint_every: REPAINT_EVERY,
                };
                let mut app = ExplorerApp::with_front_end(
                    &cc.egui_ctx,
                    scene,
                    ExploreOptions::default(),
                    front,
                )
                .map_err(|e| e.to_string())?;
                if let Some(m) = message {
                    app.say(m, true);
                }
                if let Some(b) = compare {
                    app.compare_at(b);
                }
                Ok(Box::new(app))
            }),
        )
        .await?;
    RUNNER.with(|r| *r.borrow_mut() = Some(runner));
    install_api(&window)?;
    // A lesson link clicked on the page changes only the fragment.
    let on_hash = Closure::<dyn FnMut()>::new(|| {
        let Some(hash) = web_sys::window().and_then(|w| w.location().hash().ok()) else {
            return;
        };
        let (scene, compare, message) = scene_from_fragment(&hash);
        show_link_message(message.as_deref());
        with_app(|app| {
            match &message {
                Some(m) => app.say(m.clone(), true),
                None => app.apply_scene(scene),
            }
            if let Some(b) = compare {
                app.compare_at(b);
            }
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
    let message = Closure::<dyn Fn() -> JsValue>::new(|| {
        LINK_MESSAGE.with(|m| {
            m.borrow()
                .as_deref()
                .map_or(JsValue::NULL, JsValue::from_str)
        })
    });
    set(&api, "state", state.as_ref())?;
    set(&api, "csv", csv.as_ref())?;
    set(&api, "sceneToml", scene_toml.as_ref())?;
    set(&api, "link", link.as_ref())?;
    set(&api, "message", message.as_ref())?;
    // The page lives as long as these.
    state.forget();
    csv.forget();
    scene_toml.forget();
    link.forget();
    message.forget();
    set(window, "basins", &api)
}
