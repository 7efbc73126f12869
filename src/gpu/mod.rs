//! The GPU engine (wgpu): packing-finder kernels and the pixel painter.
//!
//! - [`device`]: the headless device, adapter choice (`WGPU_BACKEND`,
//!   `WGPU_ADAPTER_NAME`), feature detection.
//! - [`shader`]: WGSL sources (`shaders/`) and their specialisation.
//! - [`finder`]: the finder pipeline and its GPU work queue.
//! - [`engine`]: [`GpuEngine`], the [`crate::engine::Engine`] over them.
//! - [`paint`]: the painter and the texture readback helper.
//! - [`bench`]: CPU vs GPU f64 vs GPU f32 timings.

pub mod bench;
pub mod device;
pub mod engine;
pub mod finder;
pub mod layout;
pub mod paint;
pub mod precision;
pub mod shader;
#[doc(hidden)]
pub mod testing;

pub use device::{DeviceRequest, GpuContext, gpu_available};
pub use engine::{GpuEngine, GpuOptions};
pub use paint::{PaintedTexture, Painter, paint_on_gpu, read_texture_rgba8};
pub use precision::{F32Protocol, Precision};
pub use shader::KernelLayout;

use crate::engine::Engine;
use crate::error::BasinsError;

/// The engine of `--backend gpu` / `auto`: the GPU engine in f64 on the
/// adapter the environment selects. An adapter without `SHADER_F64` is an
/// error here (f32 changes the protocol, so it is never chosen silently);
/// ask for [`Precision::F32`] through [`GpuEngine::new`] explicitly.
pub fn default_engine() -> Result<Box<dyn Engine>, BasinsError> {
    Ok(Box::new(GpuEngine::new(GpuOptions::default())?))
}
