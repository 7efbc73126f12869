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
//!
//! The rule itself is [`route`], a pure function of the backend, the
//! precision and what is known of the adapter, so that a front end with
//! engines of its own (the browser page, whose WebGPU and Web Workers are
//! not `Engine`s here) follows it too, with the same
//! [`calibration_batch`] and [`Rates`].

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::engine::Engine;
use crate::engine::cpu::{CpuEngine, CpuLanes};
use crate::error::BasinsError;
use crate::gpu::{DeviceRequest, GpuContext, GpuEngine, GpuOptions, KernelLayout};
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

/// What a chooser knows of the adapter it could compute on: the native
/// adapter wgpu picks, or a browser's WebGPU adapter (which has no f64).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterFacts {
    /// Name, backend and device type, for notes.
    pub describe: String,
    /// A software rasteriser (lavapipe, SwiftShader): the CPU engine on the
    /// same cores is faster.
    pub software: bool,
    /// Whether the f64 kernels can run.
    pub f64: bool,
}

impl AdapterFacts {
    pub fn of(ctx: &GpuContext) -> AdapterFacts {
        AdapterFacts {
            describe: ctx.describe(),
            software: ctx.is_cpu(),
            f64: ctx.has_f64(),
        }
    }
}

/// Where a backend and precision send the work: [`route`]'s answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Route {
    /// The CPU engine (f64); the note says why when `auto` chose it.
    Cpu { note: Option<String> },
    /// The GPU engine at `precision`.
    Gpu {
        precision: Precision,
        note: Option<String>,
    },
    /// A hardware adapter without f64: time its f32 engine (with the f64
    /// finish) against the CPU engine on [`calibration_batch`] and take
    /// the faster ([`Rates::route`]).
    Measure { adapter: String },
}

/// The one rule (see the module doc) for every front end: the CLI, the
/// explorer and the browser page. `adapter` is asked only when the rule
/// needs it (so `cpu` never opens a GPU device); its error says why there
/// is none.
pub fn route(
    backend: BackendChoice,
    precision: Precision,
    adapter: impl FnOnce() -> Result<AdapterFacts, String>,
) -> Result<Route, BasinsError> {
    let f64_refused = |facts: &AdapterFacts| {
        BasinsError::Gpu(format!(
            "f64 precision requested but adapter {} lacks SHADER_F64; use precision f32 (the f32 kernel with the f64 finish)",
            facts.describe
        ))
    };
    match backend {
        BackendChoice::Cpu if precision == Precision::F32 => Err(BasinsError::invalid(
            "the CPU engine runs in f64 only: use the GPU backend for f32",
        )),
        BackendChoice::Cpu => Ok(Route::Cpu { note: None }),
        BackendChoice::Gpu => {
            let facts = adapter().map_err(BasinsError::Gpu)?;
            if precision == Precision::F64 && !facts.f64 {
                return Err(f64_refused(&facts));
            }
            Ok(Route::Gpu {
                precision,
                note: None,
            })
        }
        BackendChoice::Auto if precision == Precision::F32 => {
            adapter().map_err(|e| {
                BasinsError::Gpu(format!(
                    "f32 runs on the GPU engine only, and it cannot run: {e}"
                ))
            })?;
            Ok(Route::Gpu {
                precision,
                note: None,
            })
        }
        BackendChoice::Auto => Ok(match adapter() {
            Err(e) => Route::Cpu {
                note: Some(format!("backend auto: {e}; using the CPU engine")),
            },
            Ok(facts) if facts.software => Route::Cpu {
                note: Some(format!(
                    "backend auto: the only adapter is a software one ({}); using the CPU engine, which is faster here (backend gpu forces it)",
                    facts.describe
                )),
            },
            Ok(facts) if facts.f64 => Route::Gpu {
                precision,
                note: None,
            },
            Ok(facts) => Route::Measure {
                adapter: facts.describe,
            },
        }),
    }
}

/// Pick the engine for `request` (see the module doc for the rule).
pub fn select(request: &EngineRequest) -> Result<Selected, BasinsError> {
    let cpu = |note: Option<String>| -> Result<Selected, BasinsError> {
        Ok(Selected {
            engine: Box::new(CpuEngine {
                lanes: request.lanes.resolve()?,
                ..cpu_engine(request.threads)
            }),
            note,
            gpu: None,
        })
    };
    let mut opened: Option<Arc<GpuContext>> = None;
    let route = route(request.backend, request.precision, || {
        let ctx = match &request.device {
            Some(ctx) => Arc::clone(ctx),
            None => Arc::new(GpuContext::new(DeviceRequest::default()).map_err(|e| e.to_string())?),
        };
        let facts = AdapterFacts::of(&ctx);
        opened = Some(ctx);
        Ok(facts)
    })?;
    let gpu_at = |precision: Precision, context: &Arc<GpuContext>| {
        GpuEngine::with_context(
            Arc::clone(context),
            GpuOptions {
                precision,
                layout: request.layout,
                ..Default::default()
            },
        )
    };
    let context = || opened.clone().expect("the route opened an adapter");
    match route {
        Route::Cpu { note } => cpu(note),
        Route::Gpu { precision, note } => {
            let context = context();
            Ok(Selected {
                engine: Box::new(gpu_at(precision, &context)?),
                note,
                gpu: Some(context),
            })
        }
        Route::Measure { adapter } => {
            let context = context();
            let f32_engine = match gpu_at(Precision::F32, &context) {
                Ok(engine) => engine,
                Err(e) => return cpu(Some(format!("backend auto: {e}; using the CPU engine"))),
            };
            let cpu_selected = cpu(None)?;
            let rates = calibrate(&f32_engine, cpu_selected.engine.as_ref())?;
            match rates.route(&adapter) {
                Route::Gpu { note, .. } => Ok(Selected {
                    engine: Box::new(f32_engine),
                    note,
                    gpu: Some(context),
                }),
                measured => Ok(Selected {
                    note: match measured {
                        Route::Cpu { note } => note,
                        _ => None,
                    },
                    ..cpu_selected
                }),
            }
        }
    }
}

/// Starts of the calibration that decides `auto` on an adapter without f64.
pub const CALIBRATION_STARTS: usize = 64;
/// Disks of the calibration's starts.
pub const CALIBRATION_N: usize = 3;

/// The calibration's batch: [`CALIBRATION_STARTS`] uniform random starts
/// of N = [`CALIBRATION_N`] mono disks under `quick` (a fraction of a
/// second on a CPU core), the same for every front end.
pub struct CalibrationBatch {
    pub system: crate::model::System,
    pub protocol: crate::model::Protocol,
    /// `2N` coordinates per start, flattened.
    pub initial: Vec<f64>,
}

pub fn calibration_batch() -> CalibrationBatch {
    use crate::model::{Preset, Sizes, System};
    CalibrationBatch {
        system: System::new(CALIBRATION_N, Sizes::Mono).expect("N = 3 mono is a valid system"),
        protocol: Preset::Quick.protocol(),
        initial: crate::model::sampling::random_starts(
            CALIBRATION_N,
            1,
            0..CALIBRATION_STARTS as u64,
        ),
    }
}

/// Both engines' rates on the [`calibration_batch`], whole trajectories:
/// the GPU's kernel build and f64 finish included, since a real run pays
/// them too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    pub gpu_per_s: f64,
    pub cpu_per_s: f64,
}

impl Rates {
    pub fn gpu_wins(&self) -> bool {
        self.gpu_per_s > self.cpu_per_s
    }

    pub fn describe(&self) -> String {
        format!(
            "GPU f32 + f64 finish {:.1} traj/s, CPU engine {:.1} traj/s on {} N = {} quick starts",
            self.gpu_per_s, self.cpu_per_s, CALIBRATION_STARTS, CALIBRATION_N
        )
    }

    /// The engine the measurement chooses on `adapter`, and the note that says why.
    pub fn route(&self, adapter: &str) -> Route {
        let rates = self.describe();
        if self.gpu_wins() {
            Route::Gpu {
                precision: Precision::F32,
                note: Some(format!(
                    "backend auto: {adapter} has no SHADER_F64; using its f32 engine with the f64 finish, faster here ({rates}; backend cpu forces the CPU)"
                )),
            }
        } else {
            Route::Cpu {
                note: Some(format!(
                    "backend auto: {adapter} has no SHADER_F64 and its f32 engine is slower than the CPU engine here ({rates}); using the CPU engine (backend gpu, precision f32 forces the GPU)"
                )),
            }
        }
    }
}

/// Time both engines on the [`calibration_batch`].
pub fn calibrate(gpu: &GpuEngine, cpu: &dyn Engine) -> Result<Rates, BasinsError> {
    use crate::engine::{Batch, Control};
    let CalibrationBatch {
        system,
        protocol,
        initial,
    } = calibration_batch();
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
    Ok(Rates {
        gpu_per_s: rate(gpu)?,
        cpu_per_s: rate(cpu)?,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn adapter(software: bool, f64: bool) -> impl FnOnce() -> Result<AdapterFacts, String> {
        move || {
            Ok(AdapterFacts {
                describe: "test adapter".into(),
                software,
                f64,
            })
        }
    }

    fn never() -> Result<AdapterFacts, String> {
        panic!("the CPU backend must not open an adapter")
    }

    #[test]
    fn the_rule_for_every_backend_precision_and_adapter() {
        use BackendChoice::*;
        use Precision::*;
        let is_cpu = |r: &Result<Route, BasinsError>| matches!(r, Ok(Route::Cpu { .. }));
        let is_gpu = |r: &Result<Route, BasinsError>, p: Precision| matches!(r, Ok(Route::Gpu { precision, .. }) if *precision == p);
        assert_eq!(route(Cpu, F64, never).unwrap(), Route::Cpu { note: None });
        assert!(
            route(Cpu, F32, never)
                .unwrap_err()
                .to_string()
                .contains("f64 only")
        );
        // `gpu` is literal, and refuses f64 where the adapter has none.
        assert!(is_gpu(&route(Gpu, F64, adapter(true, true)), F64));
        assert!(is_gpu(&route(Gpu, F32, adapter(true, false)), F32));
        let e = route(Gpu, F64, adapter(false, false)).unwrap_err();
        assert!(e.to_string().contains("SHADER_F64"), "{e}");
        assert!(route(Gpu, F64, || Err("no adapter".into())).is_err());
        // `auto`: f32 means the GPU, even a software one.
        assert!(is_gpu(&route(Auto, F32, adapter(true, false)), F32));
        assert!(route(Auto, F32, || Err("no adapter".into())).is_err());
        // f64: a hardware adapter with f64 computes; a software one never
        // does, with or without f64 (lavapipe, SwiftShader); a hardware one
        // without f64 is measured; no adapter is the CPU, saying why.
        assert!(is_gpu(&route(Auto, F64, adapter(false, true)), F64));
        for f64 in [true, false] {
            let r = route(Auto, F64, adapter(true, f64));
            assert!(is_cpu(&r), "{r:?}");
            let Ok(Route::Cpu { note: Some(note) }) = r else {
                unreachable!()
            };
            assert!(note.contains("software"), "{note}");
        }
        assert_eq!(
            route(Auto, F64, adapter(false, false)).unwrap(),
            Route::Measure {
                adapter: "test adapter".into()
            }
        );
        let r = route(Auto, F64, || Err("no adapter here".into())).unwrap();
        assert!(matches!(&r, Route::Cpu { note: Some(n) } if n.contains("no adapter here")));
    }

    #[test]
    fn a_measurement_takes_the_faster_engine() {
        let gpu = Rates {
            gpu_per_s: 20.0,
            cpu_per_s: 10.0,
        };
        assert!(matches!(
            gpu.route("a"),
            Route::Gpu {
                precision: Precision::F32,
                note: Some(_)
            }
        ));
        let cpu = Rates {
            gpu_per_s: 10.0,
            cpu_per_s: 10.0,
        };
        assert!(
            matches!(cpu.route("a"), Route::Cpu { note: Some(n) } if n.contains("10.0 traj/s"))
        );
    }

    #[test]
    fn the_calibration_batch_is_what_its_constants_say() {
        let batch = calibration_batch();
        assert_eq!(batch.system.n(), CALIBRATION_N);
        assert_eq!(batch.initial.len(), CALIBRATION_STARTS * 2 * CALIBRATION_N);
        assert!(batch.initial.iter().all(|x| (0.0..1.0).contains(x)));
    }
}
