//! The one place that names both engines and chooses between them.
//!
//! Everything above (the studies, the CLI, the explorer) asks here for an
//! engine and a painter; nothing below (`engine`, `gpu`) knows that the other
//! exists. One rule decides `auto` for every caller:
//!
//! - f32 exists only on the GPU engine, so `auto` with f32 means the GPU;
//! - otherwise `auto` takes the GPU engine only on a hardware adapter with
//!   `SHADER_F64`: a software adapter (lavapipe) runs the kernels slower than
//!   the CPU engine on the same cores, and `auto` means "the fastest";
//! - on a hardware adapter without `SHADER_F64` (most integrated GPUs) `auto`
//!   times the GPU f32 engine (with its f64 finish) and the CPU engine on
//!   the same small batch and takes the faster, saying which and both rates;
//! - whenever `auto` does not take the GPU f64 engine it says why in
//!   [`Selected::note`].

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::engine::Engine;
use crate::engine::cpu::{CpuEngine, CpuLanes};
use crate::error::BasinsError;
use crate::gpu::{GpuContext, GpuEngine, GpuOptions, KernelLayout};
use crate::model::Precision;
use crate::paint::{CpuPainter, PixelPainter};

/// Which engine runs the trajectories.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// The GPU engine on a hardware adapter with what the precision needs,
    /// else the CPU engine (and say so).
    #[default]
    Auto,
    /// The CPU reference engine (rayon, f64).
    Cpu,
    /// The GPU engine; fails if no adapter is found.
    Gpu,
}

impl crate::Choice for BackendChoice {
    const ALL: &'static [Self] = &[BackendChoice::Auto, BackendChoice::Cpu, BackendChoice::Gpu];
    fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Cpu => "cpu",
            BackendChoice::Gpu => "gpu",
        }
    }
    fn help(self) -> &'static str {
        match self {
            BackendChoice::Auto => {
                "the GPU engine on a hardware adapter (f64, or f32 when asked), else the CPU engine"
            }
            BackendChoice::Cpu => "the CPU reference engine (rayon, f64)",
            BackendChoice::Gpu => "the GPU engine; fails if no adapter is found",
        }
    }
}

/// What the caller wants of an engine.
#[derive(Clone, Debug, Default)]
pub struct EngineRequest {
    pub backend: BackendChoice,
    /// CPU engine threads; `None`: rayon's global pool (every core).
    pub threads: Option<usize>,
    /// The CPU engine's SIMD lanes.
    pub lanes: CpuLanes,
    pub precision: Precision,
    /// The GPU engine's kernel layout (the CPU engine ignores it).
    pub layout: KernelLayout,
    /// A device to compute on instead of a new one (the explorer's window
    /// device, so that the map texture never leaves the GPU).
    pub device: Option<Arc<GpuContext>>,
}

/// An engine chosen for an [`EngineRequest`].
pub struct Selected {
    pub engine: Box<dyn Engine + Send>,
    /// Why the choice was not taken literally (auto falling back to the CPU).
    pub note: Option<String>,
    /// The GPU device when the GPU engine was chosen, to paint on it too.
    pub gpu: Option<Arc<GpuContext>>,
}

impl Selected {
    /// The painter that suits the engine: the GPU painter on the engine's
    /// device, else the CPU twin (the same bytes either way).
    pub fn painter(&self) -> &dyn PixelPainter {
        match &self.gpu {
            Some(ctx) => ctx.as_ref(),
            None => &CpuPainter,
        }
    }
}

/// Pick the engine for `request` (see the module doc for the rule).
pub fn select(request: &EngineRequest) -> Result<Selected, BasinsError> {
    let precision = request.precision;
    let cpu = |note: Option<String>| -> Result<Selected, BasinsError> {
        if precision == Precision::F32 {
            return Err(BasinsError::invalid(
                "the CPU engine runs in f64 only: use the GPU backend for f32",
            ));
        }
        Ok(Selected {
            engine: Box::new(CpuEngine {
                lanes: request.lanes.resolve()?,
                ..cpu_engine(request.threads)
            }),
            note,
            gpu: None,
        })
    };
    let gpu = || -> Result<(GpuEngine, Arc<GpuContext>), BasinsError> {
        let options = GpuOptions {
            precision,
            layout: request.layout,
            ..Default::default()
        };
        let engine = match &request.device {
            Some(ctx) => GpuEngine::with_context(Arc::clone(ctx), options)?,
            None => GpuEngine::new(options)?,
        };
        let context = engine.context().clone();
        Ok((engine, context))
    };
    let take = |(engine, context): (GpuEngine, Arc<GpuContext>), note| Selected {
        engine: Box::new(engine),
        note,
        gpu: Some(context),
    };
    match request.backend {
        BackendChoice::Cpu => cpu(None),
        BackendChoice::Gpu => Ok(take(gpu()?, None)),
        BackendChoice::Auto if precision == Precision::F32 => Ok(take(
            gpu().map_err(|e| {
                BasinsError::Gpu(format!(
                    "f32 runs on the GPU engine only, and it cannot run: {e}"
                ))
            })?,
            None,
        )),
        BackendChoice::Auto => match gpu() {
            Ok((_, ctx)) if ctx.is_cpu() => cpu(Some(format!(
                "backend auto: the only adapter is a software one ({}); using the CPU engine, which is faster here (--backend gpu forces it)",
                ctx.describe()
            ))),
            Ok(chosen) => Ok(take(chosen, None)),
            Err(e) => {
                // An adapter without f64 may still run f32 faster than the
                // CPU runs f64: measure, never assume.
                let options = GpuOptions {
                    precision: Precision::F32,
                    layout: request.layout,
                    ..Default::default()
                };
                let Ok(f32_engine) = gpu_engine(request.device.as_ref(), options) else {
                    return cpu(Some(format!("backend auto: {e}; using the CPU engine")));
                };
                let context = f32_engine.context().clone();
                let cpu_selected = cpu(None)?;
                let race = calibrate(f32_engine, cpu_selected.engine)?;
                let adapter = context.describe();
                let rates = format!(
                    "GPU f32 + f64 finish {:.1} traj/s, CPU engine {:.1} traj/s on {} N = {} quick starts",
                    race.gpu_per_s, race.cpu_per_s, CALIBRATION_STARTS, CALIBRATION_N
                );
                if race.gpu_per_s > race.cpu_per_s {
                    Ok(Selected {
                        engine: race.gpu,
                        note: Some(format!(
                            "backend auto: {adapter} has no SHADER_F64; using its f32 engine with the f64 finish, faster here ({rates}; --backend cpu forces the CPU)"
                        )),
                        gpu: Some(context),
                    })
                } else {
                    Ok(Selected {
                        engine: race.cpu,
                        note: Some(format!(
                            "backend auto: {adapter} has no SHADER_F64 and its f32 engine is slower than the CPU engine here ({rates}); using the CPU engine (--backend gpu --precision f32 forces the GPU)"
                        )),
                        gpu: None,
                    })
                }
            }
        },
    }
}

/// Starts of the calibration that decides `auto` on an adapter without f64.
pub const CALIBRATION_STARTS: usize = 64;
/// Disks of the calibration's starts.
pub const CALIBRATION_N: usize = 3;

/// Both engines after a calibration, with their rates.
struct Race {
    gpu: Box<dyn Engine + Send>,
    cpu: Box<dyn Engine + Send>,
    gpu_per_s: f64,
    cpu_per_s: f64,
}

/// Time both engines on the same [`CALIBRATION_STARTS`] uniform random
/// starts of N = [`CALIBRATION_N`] mono disks under `quick` (a fraction of
/// a second on a CPU core): whole trajectories, the GPU's kernel build and
/// f64 finish included, since a real run pays them too.
fn calibrate(gpu: GpuEngine, cpu: Box<dyn Engine + Send>) -> Result<Race, BasinsError> {
    use crate::engine::{Batch, Control};
    use crate::model::{Preset, Sizes, System};
    let system = System::new(CALIBRATION_N, Sizes::Mono)?;
    let protocol = Preset::Quick.protocol();
    let initial =
        crate::model::sampling::random_starts(CALIBRATION_N, 1, 0..CALIBRATION_STARTS as u64);
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let rate = |engine: &dyn Engine| -> Result<f64, BasinsError> {
        let t = web_time::Instant::now();
        engine.run(&batch, &control)?;
        Ok(CALIBRATION_STARTS as f64 / t.elapsed().as_secs_f64().max(1e-9))
    };
    let gpu_per_s = rate(&gpu)?;
    let cpu_per_s = rate(cpu.as_ref())?;
    Ok(Race {
        gpu: Box::new(gpu),
        cpu,
        gpu_per_s,
        cpu_per_s,
    })
}

/// The CPU reference engine on `threads` threads (`None`: every core).
pub fn cpu_engine(threads: Option<usize>) -> CpuEngine {
    CpuEngine {
        threads,
        ..Default::default()
    }
}

/// The GPU engine with explicit options on `device` (a new device when
/// `None`): for comparisons that name the kernel variant themselves (bench).
pub fn gpu_engine(
    device: Option<&Arc<GpuContext>>,
    options: GpuOptions,
) -> Result<GpuEngine, BasinsError> {
    match device {
        Some(ctx) => GpuEngine::with_context(Arc::clone(ctx), options),
        None => GpuEngine::new(options),
    }
}

/// [`cpu_engine`] with explicit finder options (the ablation's variants).
pub fn cpu_engine_with(options: crate::model::FinderOptions, threads: Option<usize>) -> CpuEngine {
    CpuEngine {
        options,
        threads,
        ..Default::default()
    }
}
