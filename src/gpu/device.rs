//! The headless wgpu device shared by the finder kernels and the painter.
//!
//! Adapter choice honours wgpu's usual environment variables:
//! `WGPU_BACKEND` (a comma list such as `vulkan` or `gl`; default: the primary
//! backends Vulkan, Metal, DX12) and `WGPU_ADAPTER_NAME` (a case-insensitive
//! substring of the adapter name, e.g. `llvmpipe` or `nvidia`). Without a name
//! the most capable adapter wins: one with `SHADER_F64` when f64 is wanted,
//! then discrete over integrated over virtual over CPU.
//!
//! wgpu's own `initialize_adapter_from_env` panics when the name matches
//! nothing; this module reports that as [`BasinsError::Gpu`] instead.

use std::sync::{Arc, Mutex};

use crate::error::BasinsError;

/// Whether `BASINS_GPU_WITHOUT_F64` (set, not `0`) asks to treat every
/// adapter as one without `SHADER_F64`: what a laptop's integrated GPU
/// gets, tried on a workstation (and in the test of `auto`'s choice).
pub fn f64_hidden() -> bool {
    std::env::var_os("BASINS_GPU_WITHOUT_F64").is_some_and(|v| v != "0")
}

/// What the caller needs from the adapter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeviceRequest {
    /// Refuse adapters without `SHADER_F64` (needed by the f64 finder).
    pub require_f64: bool,
}

/// A device, its queue and what was learnt about the adapter.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    /// Errors wgpu raised outside an error scope; wgpu's default handler
    /// panics, so they are collected here and turned into `BasinsError::Gpu`.
    errors: Arc<Mutex<Vec<String>>>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.describe())
            .finish()
    }
}

/// An error with its chain of causes: wgpu's `Display` alone says only
/// "Validation Error", the cause says what was invalid.
pub fn with_sources(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let line = c.to_string();
        if !text.contains(&line) {
            text.push_str(": ");
            text.push_str(&line);
        }
        cause = c.source();
    }
    text
}

fn gpu_err(msg: impl Into<String>) -> BasinsError {
    BasinsError::Gpu(msg.into())
}

/// Adapter name, backend and device type, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    // A browser may keep the name to itself.
    let name = if info.name.is_empty() {
        "an unnamed adapter"
    } else {
        &info.name
    };
    format!("{name} ({:?}, {:?})", info.backend, info.device_type)
}

fn type_rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 4,
        wgpu::DeviceType::IntegratedGpu => 3,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 1,
        wgpu::DeviceType::Other => 0,
    }
}

fn backends_from_env() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

/// All adapters of the backends `WGPU_BACKEND` allows.
fn adapters() -> Vec<wgpu::Adapter> {
    let backends = backends_from_env();
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    pollster::block_on(instance.enumerate_adapters(backends))
}

/// The adapter the environment and `request` select.
fn choose_adapter(request: DeviceRequest) -> Result<wgpu::Adapter, BasinsError> {
    let all = adapters();
    if all.is_empty() {
        return Err(gpu_err(format!(
            "no GPU adapter found (backends {:?}; set WGPU_BACKEND, or install a Vulkan driver such as lavapipe: mesa-vulkan-drivers)",
            backends_from_env()
        )));
    }
    let names: Vec<String> = all
        .iter()
        .map(|a| describe_adapter(&a.get_info()))
        .collect();
    let has_f64 =
        |a: &wgpu::Adapter| !f64_hidden() && a.features().contains(wgpu::Features::SHADER_F64);
    if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
        let wanted_lc = wanted.to_lowercase();
        let Some(adapter) = all
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc))
        else {
            return Err(gpu_err(format!(
                "WGPU_ADAPTER_NAME={wanted:?} matches no adapter; found: {}",
                names.join("; ")
            )));
        };
        if request.require_f64 && !has_f64(&adapter) {
            return Err(gpu_err(format!(
                "f64 precision requested but adapter {} (chosen by WGPU_ADAPTER_NAME) lacks SHADER_F64; use --precision f32",
                describe_adapter(&adapter.get_info())
            )));
        }
        return Ok(adapter);
    }
    let best = all
        .into_iter()
        .filter(|a| !request.require_f64 || has_f64(a))
        .max_by_key(|a| (has_f64(a), type_rank(a.get_info().device_type)));
    best.ok_or_else(|| {
        gpu_err(format!(
            "f64 precision requested but no adapter has SHADER_F64; found: {}; use --precision f32",
            names.join("; ")
        ))
    })
}

impl GpuContext {
    /// Open a device on the adapter the environment selects.
    pub fn new(request: DeviceRequest) -> Result<GpuContext, BasinsError> {
        let adapter = choose_adapter(request)?;
        let info = adapter.get_info();
        // Enable f64 whenever the adapter has it, so one context serves both
        // precisions (and a future explorer sharing the device).
        let features = if f64_hidden() {
            wgpu::Features::empty()
        } else {
            adapter.features() & wgpu::Features::SHADER_F64
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("basins"),
            required_features: features,
            // The adapter's own limits: big storage buffers and textures.
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| {
            gpu_err(format!(
                "cannot open a device on {}: {e}",
                describe_adapter(&info)
            ))
        })?;
        Ok(GpuContext::from_device(adapter, device, queue))
    }

    /// A context on a device opened elsewhere (the explorer's window, whose
    /// egui renderer shares it), so that computing and painting need no copy.
    /// The device should have `SHADER_F64` for the f64 kernels.
    pub fn from_device(adapter: wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Self {
        let info = adapter.get_info();
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut list) = sink.lock() {
                list.push(with_sources(&e));
            }
        }));
        // A lost device (driver reset, GPU removed, a timeout) becomes an
        // error of the next check, naming the device, instead of results
        // read from a dead queue.
        let sink = Arc::clone(&errors);
        let name = describe_adapter(&info);
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut list) = sink.lock() {
                list.insert(0, format!("device lost ({reason:?}) on {name}: {message}"));
            }
        });
        GpuContext {
            adapter,
            device,
            queue,
            info,
            errors,
        }
    }

    /// Adapter name, backend and device type.
    pub fn describe(&self) -> String {
        describe_adapter(&self.info)
    }

    pub fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Whether f64 kernels can run on this device.
    pub fn has_f64(&self) -> bool {
        !f64_hidden() && self.device.features().contains(wgpu::Features::SHADER_F64)
    }

    /// A software rasteriser (lavapipe, llvmpipe, WARP): slow, and lavapipe
    /// caps every invocation at 65,535 loop iterations.
    pub fn is_cpu(&self) -> bool {
        // A browser reports only whether its adapter is a fallback one, and
        // not every browser marks SwiftShader so: the name says it too.
        let name = self.info.name.to_lowercase();
        self.info.device_type == wgpu::DeviceType::Cpu
            || ["swiftshader", "llvmpipe", "lavapipe", "basic render driver"]
                .iter()
                .any(|soft| name.contains(soft))
    }

    /// The first error wgpu raised since the last check, as `BasinsError::Gpu`.
    pub fn check(&self) -> Result<(), BasinsError> {
        let mut list = self
            .errors
            .lock()
            .map_err(|_| gpu_err("error sink poisoned"))?;
        if list.is_empty() {
            return Ok(());
        }
        let all = std::mem::take(&mut *list);
        Err(gpu_err(all.join("; ")))
    }

    /// Block until the queue is idle.
    pub fn wait(&self) -> Result<(), BasinsError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err(format!("device poll failed: {e}")))?;
        self.check()
    }

    /// Copy `size` bytes of `buffer` from `offset` back to the host (the
    /// buffer needs `COPY_SRC`; `offset` and `size` multiples of 4).
    pub fn read_buffer(
        &self,
        buffer: &wgpu::Buffer,
        offset: u64,
        size: u64,
    ) -> Result<Vec<u8>, BasinsError> {
        if size == 0 {
            return Ok(Vec::new());
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("basins::readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("basins::readback"),
            });
        encoder.copy_buffer_to_buffer(buffer, offset, &staging, 0, size);
        self.queue.submit([encoder.finish()]);
        self.map_read(&staging, size)
    }

    /// Map a `MAP_READ` buffer (after its copy was submitted) and copy it out.
    pub fn map_read(&self, staging: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, BasinsError> {
        pollster::block_on(self.map_read_async(staging, size))
    }

    /// [`Self::map_read`] without blocking: natively the device is polled
    /// until the map is done; in a browser (WebGPU) the page's event loop
    /// completes the map, and the future waits for it.
    pub async fn map_read_async(
        &self,
        staging: &wgpu::Buffer,
        size: u64,
    ) -> Result<Vec<u8>, BasinsError> {
        let (tx, rx) = futures_channel::oneshot::channel();
        staging.map_async(wgpu::MapMode::Read, 0..size, move |r| {
            let _ = tx.send(r);
        });
        #[cfg(not(target_arch = "wasm32"))]
        self.wait()?;
        match rx.await {
            Ok(Ok(())) => {}
            // The device's own errors say why (a lost device, a validation error).
            Ok(Err(e)) => {
                self.check()?;
                return Err(gpu_err(format!("buffer map failed: {e}")));
            }
            Err(_) => return Err(gpu_err("buffer map callback never ran")),
        }
        self.check()?;
        let bytes = staging
            .get_mapped_range(0..size)
            .map_err(|e| gpu_err(format!("mapped range: {e}")))?
            .to_vec();
        staging.unmap();
        Ok(bytes)
    }
}

/// Whether a GPU adapter is present: its description, or why not. For
/// `--backend auto`: fall back to the CPU engine on `Err` and say why.
pub fn gpu_available(request: DeviceRequest) -> Result<String, BasinsError> {
    choose_adapter(request).map(|a| describe_adapter(&a.get_info()))
}
