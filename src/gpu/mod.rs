//! The GPU engine (wgpu): packing-finder kernels and the pixel painter.
//! Knows the model (the CPU twin it mirrors) and the engine trait it
//! implements; never the CPU engine, scenes, studies or windows.
//!
//! - [`device`]: the headless device, adapter choice (`WGPU_BACKEND`,
//!   `WGPU_ADAPTER_NAME`), feature detection.
//! - [`shader`]: WGSL sources (`shaders/`) and their specialisation.
//! - [`finder`]: the finder pipeline and its GPU work queue.
//! - [`engine`]: [`GpuEngine`], the [`crate::engine::Engine`] over them.
//! - [`paint`]: the painter and the texture readback helper.

pub mod device;
pub mod engine;
pub mod finder;
pub mod layout;
pub mod paint;
pub mod shader;

pub use device::{DeviceRequest, GpuContext, gpu_available};
pub use engine::{GpuEngine, GpuOptions};
pub use paint::{PaintedTexture, Painter, paint_on_gpu, read_texture_rgba8};
pub use shader::KernelLayout;
