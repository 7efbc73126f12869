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
//! - whenever `auto` does not take the GPU it says why in [`Selected::note`].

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
            Err(e) => cpu(Some(format!("backend auto: {e}; using the CPU engine"))),
        },
    }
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
