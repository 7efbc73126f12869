//! `basins explore`: an interactive egui window over the engines.
//!
//! - [`session`]: the refinement scheduler, the compute worker and the pixels
//!   of one scene; knows nothing of egui (unit-tested without a window).
//! - [`replay`]: one pixel's trajectory recorded on the CPU finder.
//! - [`app`]: the eframe shell, one file per panel (controls, map, legend,
//!   inspector, replay window, exports).
//! - [`view`]: drawing helpers (configurations to scale, axes).
//!
//! When egui renders with wgpu the explorer builds a [`GpuContext`] on egui's
//! own device: the GPU engine computes there and the painter writes the map
//! texture there, which egui samples directly (no copy through the CPU).

pub mod app;
pub mod background;
pub mod replay;
pub mod session;
pub mod view;

use std::path::PathBuf;
use std::sync::Arc;

pub use app::ExplorerApp;

use crate::backend::{BackendChoice, EngineRequest};
use crate::engine::Engine;
use crate::error::BasinsError;
use crate::gpu::GpuContext;
use crate::model::Precision;
#[cfg(not(target_arch = "wasm32"))]
use crate::scene::Scene;
use crate::study::refine::Refine;

/// How the explorer runs (the flags of `basins explore`).
#[derive(Clone, Debug)]
pub struct ExploreOptions {
    pub backend: BackendChoice,
    pub threads: Option<usize>,
    pub precision: Precision,
    /// Save a screenshot of the window here once the map is finished (or
    /// `exit_after` has passed), then quit.
    pub screenshot: Option<PathBuf>,
    /// Quit after this many seconds.
    pub exit_after: Option<f64>,
    /// Print frame-time statistics at exit.
    pub frame_stats: bool,
    /// Start with the pixels whose final state has rattlers dotted.
    pub dot_rattlers: bool,
    /// Start with the rattler view on: the first packing found that has
    /// rattlers is shown with the rattler positions of all its pixels.
    pub rattler_view: bool,
    /// Start by replaying this pixel (column, row).
    pub replay: Option<[u32; 2]>,
    /// Once the first map is finished, pin it and recompute at this damping:
    /// the changed pixels show over the new map (a scripted "pin, change
    /// the damping").
    pub compare_b_tilde: Option<f64>,
    /// Full or boundary-only refinement (the explorer's default: boundary).
    pub refine: Refine,
}

impl Default for ExploreOptions {
    fn default() -> Self {
        ExploreOptions {
            backend: BackendChoice::default(),
            threads: None,
            precision: Precision::default(),
            screenshot: None,
            exit_after: None,
            frame_stats: false,
            dot_rattlers: false,
            rattler_view: false,
            replay: None,
            compare_b_tilde: None,
            refine: Refine::Boundary,
        }
    }
}

/// An engine for the explorer's worker, the pixels per chunk that suit it,
/// and a note when the backend choice was not taken literally.
pub struct ChosenEngine {
    pub engine: Box<dyn Engine + Send>,
    pub chunk: usize,
    pub note: Option<String>,
}

/// Chunk size of the CPU engine: 256 pixels per thread. Each chunk is one
/// engine batch, and a batch ends with lanes idle while its last
/// trajectories finish; at 64 per thread those tails made the 128 x 128
/// Fig. 2 map take 1.3x as long as `basins map`. An edit cancels a chunk
/// at once, so the size only sets how often results stream back (about
/// once a second for N = 3 under `quick` on two cores).
fn cpu_chunk(threads: usize) -> usize {
    256 * threads.max(1)
}

/// CPU engine threads when none are asked for: every core. The window
/// stays responsive anyway: the engine's threads run at the OS's normal
/// priority in chunks of a few pixels per thread, and the UI thread needs
/// a few ms per frame (frame times with compute on every core:
/// `basins explore --frame-stats`, docs/explorer.md).
pub fn default_cpu_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The explorer's engine: [`crate::backend::select`]'s one rule on egui's
/// device (`shared`, when the window renders with wgpu), with the CPU
/// engine on every core, and the chunk size that suits the engine.
pub fn choose_engine(
    backend: BackendChoice,
    threads: Option<usize>,
    precision: Precision,
    shared: Option<&Arc<GpuContext>>,
) -> Result<ChosenEngine, BasinsError> {
    let threads = threads.unwrap_or_else(default_cpu_threads);
    let selected = crate::backend::select(&EngineRequest {
        backend,
        threads: Some(threads),
        precision,
        device: shared.cloned(),
        ..Default::default()
    })?;
    let chunk = match &selected.gpu {
        None => cpu_chunk(threads),
        Some(ctx) if ctx.is_cpu() => 256,
        Some(_) => 16_384,
    };
    Ok(ChosenEngine {
        engine: selected.engine,
        chunk,
        note: selected.note,
    })
}

/// The device descriptor the explorer asks eframe for: egui's defaults plus
/// `SHADER_F64` and the adapter's own buffer limits, so that the finder
/// kernels can run on the same device.
#[cfg(not(target_arch = "wasm32"))]
fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    let limits = adapter.limits();
    wgpu::DeviceDescriptor {
        label: Some("basins explore (egui + engine)"),
        required_features: adapter.features() & wgpu::Features::SHADER_F64,
        required_limits: wgpu::Limits {
            max_texture_dimension_2d: limits.max_texture_dimension_2d.max(8192),
            ..limits
        },
        ..Default::default()
    }
}

/// Open the explorer window on `scene` and run until it is closed (the
/// browser's entry point is `web/`'s `start`).
#[cfg(not(target_arch = "wasm32"))]
pub fn run(scene: Scene, options: ExploreOptions) -> Result<(), BasinsError> {
    use eframe::egui_wgpu::{WgpuSetup, WgpuSetupCreateNew};
    scene.check()?;
    let mut native = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_title(format!("basins explore: {}", scene.title))
            .with_inner_size([1280.0, 820.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    native.wgpu_options.wgpu_setup = WgpuSetup::CreateNew(WgpuSetupCreateNew {
        device_descriptor: Arc::new(device_descriptor),
        ..WgpuSetupCreateNew::without_display_handle()
    });
    let result: Arc<std::sync::Mutex<Option<BasinsError>>> = Default::default();
    let failure = Arc::clone(&result);
    eframe::run_native(
        "basins explore",
        native,
        Box::new(move |cc| match ExplorerApp::new(cc, scene, options) {
            Ok(app) => Ok(Box::new(app)),
            Err(e) => {
                let msg = e.to_string();
                if let Ok(mut slot) = failure.lock() {
                    *slot = Some(e);
                }
                Err(msg.into())
            }
        }),
    )
    .map_err(|e| {
        result
            .lock()
            .ok()
            .and_then(|mut r| r.take())
            .unwrap_or_else(|| BasinsError::invalid(format!("cannot open the window: {e}")))
    })
}
