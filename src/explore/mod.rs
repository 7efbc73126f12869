//! `basins explore`: an interactive egui window over the engines.
//!
//! - [`session`]: the refinement scheduler, the compute worker and the pixels
//!   of one scene; knows nothing of egui (unit-tested without a window).
//! - [`replay`]: one pixel's trajectory recorded on the CPU finder.
//! - [`app`]: the eframe shell, one file per panel (controls, map, legend,
//!   inspector, replay window, exports).
//! - [`view`]: drawing helpers (configurations to scale, axes).
//! - [`options`]: the flags of `basins explore` and the engine they choose.
//!
//! When egui renders with wgpu the explorer builds a [`GpuContext`] on egui's
//! own device: the GPU engine computes there and the painter writes the map
//! texture there, which egui samples directly (no copy through the CPU).

pub mod app;
pub mod background;
pub mod options;
pub mod replay;
pub mod session;
pub mod view;

#[cfg(not(target_arch = "wasm32"))]
use std::sync::Arc;

pub use app::ExplorerApp;
pub use options::{
    ChosenEngine, ChunkPlace, ExploreOptions, choose_engine, chunk_pixels, default_cpu_threads,
};

#[cfg(not(target_arch = "wasm32"))]
use crate::error::BasinsError;
#[cfg(not(target_arch = "wasm32"))]
use crate::scene::Scene;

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
