//! Batches of packing-finder trajectories on a backend (the CPU reference or
//! the GPU engine), with progress and cancellation.

pub mod cpu;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::model::{Protocol, RunResult, System};

/// Which engine runs the trajectories.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// The GPU engine if an adapter is found, else the CPU engine (and say so).
    #[default]
    Auto,
    /// The CPU reference engine (rayon, f64).
    Cpu,
    /// The GPU engine; fails if no adapter is found.
    Gpu,
}

/// A batch of initial conditions, `2N` coordinates each, flattened.
#[derive(Clone, Debug)]
pub struct Batch<'a> {
    pub system: &'a System,
    pub protocol: &'a Protocol,
    pub initial: &'a [f64],
}

impl Batch<'_> {
    pub fn len(&self) -> usize {
        self.initial.len() / (2 * self.system.n())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn initial_of(&self, k: usize) -> &[f64] {
        let w = 2 * self.system.n();
        &self.initial[k * w..(k + 1) * w]
    }
}

/// Progress reports and cancellation shared between an engine and its caller.
pub struct Control<'a> {
    /// Called with the number of trajectories just finished.
    pub progress: &'a (dyn Fn(usize) + Sync),
    /// Set to stop early; unfinished trajectories come back as `None`.
    pub cancel: &'a AtomicBool,
}

impl Control<'_> {
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// An engine that runs batches; results come back in batch order.
pub trait Engine {
    /// A name for reports ("cpu (rayon, 2 threads, f64)", the adapter's name).
    fn describe(&self) -> String;
    /// Run a batch; `None` marks a trajectory left unfinished by a cancel. An
    /// engine that cannot run (a lost device, a refused pipeline) says so here.
    fn run(&self, batch: &Batch, control: &Control) -> crate::Result<Vec<Option<RunResult>>>;
}

/// An engine chosen for a [`BackendChoice`], with a note for the user when the
/// choice was not taken literally (auto falling back to the CPU).
pub struct Selected {
    pub engine: Box<dyn Engine>,
    pub note: Option<String>,
    /// The GPU device when the GPU engine was chosen, to paint on it too.
    pub gpu: Option<std::sync::Arc<crate::gpu::GpuContext>>,
}

/// Pick the engine for `choice`: `gpu` fails without an adapter, `auto` falls
/// back to the CPU engine and says so. `precision` applies to the GPU engine
/// (the CPU engine is always f64; asking it for f32 is refused).
pub fn select(
    choice: BackendChoice,
    threads: Option<usize>,
    precision: crate::gpu::Precision,
) -> crate::Result<Selected> {
    select_with_layout(choice, threads, precision, crate::gpu::KernelLayout::Auto)
}

/// [`select`] with the GPU engine's kernel layout (`--gpu-layout`; the CPU
/// engine ignores it).
pub fn select_with_layout(
    choice: BackendChoice,
    threads: Option<usize>,
    precision: crate::gpu::Precision,
    layout: crate::gpu::KernelLayout,
) -> crate::Result<Selected> {
    use crate::gpu::{GpuEngine, GpuOptions, Precision};
    let gpu = || -> crate::Result<Selected> {
        let engine = GpuEngine::new(GpuOptions {
            precision,
            layout,
            ..Default::default()
        })?;
        let context = engine.context().clone();
        Ok(Selected {
            engine: Box::new(engine),
            note: None,
            gpu: Some(context),
        })
    };
    if choice == BackendChoice::Cpu && precision == Precision::F32 {
        return Err(crate::BasinsError::invalid(
            "the CPU engine runs in f64 only: use --backend gpu for --precision f32",
        ));
    }
    let cpu = || {
        Box::new(cpu::CpuEngine {
            threads,
            ..Default::default()
        }) as Box<dyn Engine>
    };
    match choice {
        BackendChoice::Cpu => Ok(Selected {
            engine: cpu(),
            note: None,
            gpu: None,
        }),
        BackendChoice::Gpu => gpu(),
        BackendChoice::Auto => match gpu() {
            // A software adapter (lavapipe) is slower than the CPU engine on
            // the same cores: auto means "the fastest", so it is skipped.
            Ok(selected) if selected.gpu.as_ref().is_some_and(|ctx| ctx.is_cpu()) => Ok(Selected {
                engine: cpu(),
                note: Some(format!(
                    "backend auto: the only adapter is a software one ({}); using the CPU engine, which is faster here (--backend gpu forces it)",
                    selected.engine.describe()
                )),
                gpu: None,
            }),
            Ok(selected) => Ok(selected),
            Err(e) => Ok(Selected {
                engine: cpu(),
                note: Some(format!("backend auto: {e}; using the CPU engine")),
                gpu: None,
            }),
        },
    }
}
