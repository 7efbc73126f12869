//! [`GpuEngine`]: the [`Engine`] of the GPU finder kernels.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::device::{DeviceRequest, GpuContext};
use super::finder::{
    FinderPipeline, RunShape, RunStats, default_steps_per_dispatch, wide_steps_per_dispatch,
};
use super::shader::{FinderSpec, KernelLayout, wide_workgroup};
use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::FinderOptions;
use crate::model::RunResult;
use crate::model::precision::{F32Protocol, Precision};

/// Options of the GPU engine. `GpuOptions::default()` is f64 with automatic sizing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpuOptions {
    /// Kernel precision. Default f64 (docs/model.md's protocol, same results as
    /// the CPU engine); f32 runs the [`F32Protocol`].
    pub precision: Precision,
    /// Same meaning as for the CPU engine (the exact contact-free shortcut).
    pub finder: FinderOptions,
    /// Trajectories in flight. Default: 65,536 on a GPU, 1,024 on a CPU
    /// adapter (lavapipe), never more than the batch. More slots hide more
    /// latency; each costs `(4N + 4)` reals of state.
    pub slots: Option<usize>,
    /// MD steps per slot and dispatch. Default
    /// [`super::finder::safe_steps_per_dispatch`] (631 for N = 3 in the thread layout, 67
    /// for N = 100 in the workgroup layout, 107 without its neighbour list). On a CPU adapter it is
    /// capped there, because lavapipe silently ends invocations after 65,535
    /// loop iterations; a real GPU takes any value (larger: fewer dispatches,
    /// longer ones).
    pub steps_per_dispatch: Option<u32>,
    /// Kernel layout: one invocation or one workgroup per trajectory.
    /// Default [`KernelLayout::Auto`] (by N, see [`KernelLayout::resolve`]).
    /// Slots of the workgroup layout default to 4,096 on a GPU (x up to 128
    /// invocations each) and 256 on a CPU adapter.
    pub layout: KernelLayout,
    /// Invocations per workgroup of the workgroup layout, a power of two up
    /// to 256. Default [`wide_workgroup`] (N rounded up to a power of two,
    /// 32 to 128). Smaller values stride several disks over each invocation
    /// (the tests use it to run that path at N <= 100).
    pub wide_workgroup: Option<u32>,
    /// Run the thread layout's kernel unspecialised (N, sizes, protocol and
    /// flags as run-time values; see [`FinderSpec::specialised`]). Only for
    /// measuring what specialisation buys (`basins bench --ablation`).
    pub unspecialised: bool,
    /// f32 only: finish every f32 end state in f64 on the CPU
    /// ([`crate::model::finish`]) and resolve saddles as f64 does, so that
    /// f32 maps classify as f64 ones (default). Off: the raw f32 kernel's
    /// results, for measuring what the finish buys.
    pub f64_finish: bool,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            precision: Precision::F64,
            finder: FinderOptions::default(),
            slots: None,
            steps_per_dispatch: None,
            layout: KernelLayout::Auto,
            wide_workgroup: None,
            unspecialised: false,
            f64_finish: true,
        }
    }
}

/// The GPU packing finder: one specialised pipeline per (system, protocol),
/// built on first use and kept.
pub struct GpuEngine {
    ctx: Arc<GpuContext>,
    options: GpuOptions,
    pipelines: Mutex<HashMap<String, Arc<FinderPipeline>>>,
    last_stats: Mutex<RunStats>,
}

impl std::fmt::Debug for GpuEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}

impl GpuEngine {
    /// Open a device (see [`super::device`] for the adapter choice) and an engine on it.
    pub fn new(options: GpuOptions) -> Result<GpuEngine, BasinsError> {
        let ctx = GpuContext::new(DeviceRequest {
            require_f64: options.precision == Precision::F64,
        })?;
        GpuEngine::with_context(Arc::new(ctx), options)
    }

    /// An engine on an existing device (shared with the painter or a UI).
    pub fn with_context(
        ctx: Arc<GpuContext>,
        options: GpuOptions,
    ) -> Result<GpuEngine, BasinsError> {
        if options.precision == Precision::F64 && !ctx.has_f64() {
            return Err(BasinsError::Gpu(format!(
                "f64 precision requested but adapter {} lacks SHADER_F64; use --precision f32",
                ctx.describe()
            )));
        }
        if let Some(wg) = options.wide_workgroup
            && !(wg.is_power_of_two() && wg <= 256)
        {
            return Err(BasinsError::invalid(format!(
                "the workgroup layout's workgroup size must be a power of two up to 256, not {wg}"
            )));
        }
        if options.slots == Some(0) || options.steps_per_dispatch == Some(0) {
            return Err(BasinsError::invalid(
                "GPU slots and steps per dispatch must be at least 1",
            ));
        }
        Ok(GpuEngine {
            ctx,
            options,
            pipelines: Mutex::new(HashMap::new()),
            last_stats: Mutex::new(RunStats::default()),
        })
    }

    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }
    pub fn options(&self) -> &GpuOptions {
        &self.options
    }

    /// The layout a batch of `n`-disk trajectories runs with (both kernels
    /// implement every protocol option).
    pub fn layout(&self, n: usize) -> KernelLayout {
        self.options.layout.resolve(n)
    }

    /// Invocations per workgroup of the workgroup layout for `n` disks.
    pub fn wide_workgroup(&self, n: usize) -> u32 {
        self.options
            .wide_workgroup
            .unwrap_or_else(|| wide_workgroup(n))
    }

    /// The shape a batch of `n`-disk trajectories runs with.
    pub fn shape(&self, n: usize, batch_len: usize) -> RunShape {
        self.shape_in(self.layout(n), n, batch_len)
    }

    fn shape_in(&self, layout: KernelLayout, n: usize, batch_len: usize) -> RunShape {
        let safe = match layout {
            KernelLayout::Workgroup => {
                let listed = super::shader::wide_lists(n, self.options.finder);
                wide_steps_per_dispatch(n, self.wide_workgroup(n), listed)
            }
            _ => default_steps_per_dispatch(n),
        };
        let steps = match self.options.steps_per_dispatch {
            Some(s) if self.ctx.is_cpu() => s.min(safe),
            Some(s) => s,
            None => safe,
        };
        let default_slots = match (layout, self.ctx.is_cpu()) {
            // A workgroup per slot: 4,096 x 128 invocations fill any GPU,
            // and the count stays within one dispatch dimension (65,535).
            (KernelLayout::Workgroup, false) => 4096,
            (KernelLayout::Workgroup, true) => 256,
            (_, true) => 1024,
            (_, false) => 65_536,
        };
        RunShape {
            slots: self
                .options
                .slots
                .unwrap_or(default_slots)
                .clamp(1, batch_len.max(1)),
            steps_per_dispatch: steps,
        }
    }

    /// The kernel specialisation of a batch on this engine's device.
    pub fn spec(
        &self,
        system: &crate::model::System,
        protocol: &crate::model::Protocol,
    ) -> FinderSpec {
        let mut spec = FinderSpec::new(
            system,
            protocol,
            self.options.precision,
            self.options.finder,
        )
        .with_layout(self.layout(system.n()));
        if spec.layout == KernelLayout::Workgroup {
            spec.workgroup = self.wide_workgroup(spec.n);
        }
        spec.specialised = !self.options.unspecialised;
        spec
    }

    fn pipeline(&self, spec: FinderSpec) -> Result<Arc<FinderPipeline>, BasinsError> {
        pollster::block_on(self.pipeline_async(spec))
    }

    async fn pipeline_async(&self, spec: FinderSpec) -> Result<Arc<FinderPipeline>, BasinsError> {
        let key = spec.prelude();
        let cached = self
            .pipelines
            .lock()
            .map_err(|_| BasinsError::Gpu("pipeline cache poisoned".into()))?
            .get(&key)
            .cloned();
        if let Some(p) = cached {
            return Ok(p);
        }
        let pipeline = Arc::new(FinderPipeline::new_async(&self.ctx, spec).await?);
        self.pipelines
            .lock()
            .map_err(|_| BasinsError::Gpu("pipeline cache poisoned".into()))?
            .insert(key, Arc::clone(&pipeline));
        Ok(pipeline)
    }

    /// Build (and cache) the pipeline of `system` and `protocol` now, e.g.
    /// before a timed run; `try_run` does it on first use otherwise.
    pub fn prepare(
        &self,
        system: &crate::model::System,
        protocol: &crate::model::Protocol,
    ) -> Result<(), BasinsError> {
        protocol.validate()?;
        self.pipeline(self.spec(system, protocol)).map(|_| ())
    }

    /// [`Engine::run`] for callers holding a `GpuEngine`.
    pub fn try_run(
        &self,
        batch: &Batch,
        control: &Control,
    ) -> Result<Vec<Option<RunResult>>, BasinsError> {
        let mut results = pollster::block_on(self.run_on_device(batch, control))?;
        if self.needs_cpu_pass(batch.protocol) {
            // The CPU post-passes on every core (model::finish).
            use rayon::prelude::*;
            results.par_iter_mut().enumerate().for_each(|(k, r)| {
                if control.cancelled() {
                    // Not finished: a raw f32 end state is no result.
                    *r = None;
                    return;
                }
                if let Some(run) = r.take() {
                    *r = Some(self.cpu_pass(batch, batch.initial_of(k), run));
                }
            });
        }
        Ok(results)
    }

    /// The device's half of [`Self::try_run`], as a future (a browser awaits
    /// it; natively it never waits): the kernel's end states, before the
    /// CPU post-passes of [`Self::cpu_pass`].
    pub async fn run_on_device(
        &self,
        batch: &Batch<'_>,
        control: &Control<'_>,
    ) -> Result<Vec<Option<RunResult>>, BasinsError> {
        batch.protocol.validate()?;
        let layout = self.layout(batch.system.n());
        let spec = self.spec(batch.system, batch.protocol);
        debug_assert_eq!(spec.layout, layout);
        let pipeline = self.pipeline_async(spec).await?;
        let shape = self.shape_in(layout, batch.system.n(), batch.len());
        let (results, stats) = pipeline.run_async(&self.ctx, batch, control, shape).await?;
        if let Ok(mut s) = self.last_stats.lock() {
            *s = stats;
        }
        Ok(results)
    }

    /// Whether the end states of `protocol` on this engine need
    /// [`Self::cpu_pass`]: the f64 finish of f32, or saddle resolution.
    pub fn needs_cpu_pass(&self, protocol: &crate::model::Protocol) -> bool {
        self.finishes_in_f64()
            || (protocol.saddle_retries > 0 && self.options.precision == Precision::F64)
    }

    /// The CPU half of one trajectory from `initial` ([`finish_on_cpu`]
    /// with this engine's options).
    pub fn cpu_pass(&self, batch: &Batch, initial: &[f64], run: RunResult) -> RunResult {
        finish_on_cpu(
            batch.system,
            batch.protocol,
            self.options.finder,
            self.finishes_in_f64(),
            initial,
            run,
        )
    }

    /// Whether f32 end states are finished in f64 ([`GpuOptions::f64_finish`]).
    pub fn finishes_in_f64(&self) -> bool {
        self.options.precision == Precision::F32 && self.options.f64_finish
    }

    /// Dispatch counts and wall time of the last successful run.
    pub fn last_stats(&self) -> RunStats {
        self.last_stats.lock().map(|s| *s).unwrap_or_default()
    }

    /// The protocol line of a run at this engine's precision.
    pub fn describe_protocol(&self, protocol: &crate::model::Protocol) -> String {
        match self.options.precision {
            Precision::F64 => protocol.describe(),
            Precision::F32 => F32Protocol::from_protocol(protocol).describe(),
        }
    }
}

impl Engine for GpuEngine {
    fn describe(&self) -> String {
        let layout = match self.options.layout {
            KernelLayout::Auto => "auto layout".to_string(),
            l => format!("{l} layout"),
        };
        let unspecialised = if self.options.unspecialised {
            ", unspecialised"
        } else {
            ""
        };
        let precision = if self.finishes_in_f64() {
            "f32 + f64 finish".to_string()
        } else {
            self.options.precision.to_string()
        };
        format!(
            "gpu ({}, {precision}, {layout}{unspecialised})",
            self.ctx.describe(),
        )
    }

    fn precision(&self) -> Precision {
        self.options.precision
    }

    fn run(&self, batch: &Batch, control: &Control) -> Result<Vec<Option<RunResult>>, BasinsError> {
        self.try_run(batch, control)
    }
}

/// The CPU post-passes of one GPU end state from `initial`: with
/// `f64_finish` the f32 end state's finish ([`crate::model::finish`]), then
/// saddle resolution ([`crate::model::saddle`], the function the CPU engine
/// calls, so f64 results stay equal), and an f32 run that still ends in a
/// saddle runs again in f64 from its start. A browser runs this in its Web
/// Workers, the native engine on every core.
pub fn finish_on_cpu(
    system: &crate::model::System,
    protocol: &crate::model::Protocol,
    options: crate::model::FinderOptions,
    f64_finish: bool,
    initial: &[f64],
    mut run: RunResult,
) -> RunResult {
    if f64_finish {
        run = crate::model::finish::f64_finish(system, protocol, options, initial, run);
    }
    let mut run = crate::model::saddle::resolve(system, protocol, options, initial, run);
    if f64_finish && is_saddle(system, &run) {
        run = f64_from_start(system, protocol, options, initial, run);
    }
    run
}

/// Whether `run` ended jammed in a state that is not mechanically stable.
fn is_saddle(system: &crate::model::System, run: &RunResult) -> bool {
    run.status == crate::model::Status::Jammed
        && !crate::model::classify::analyze(system, &run.positions, run.phi).stable
}

/// The whole trajectory again in f64 on the CPU, from the start, with its
/// saddle resolution: for an f32 compression that ended in a saddle the
/// finish and the resolution cannot leave (a straight row of disks spanning
/// the box has an empty backbone, so no unstable mode to follow), which the
/// f64 trajectory from the same start never reaches. Its steps add to the
/// f32 run's: the cost is reported, not hidden.
fn f64_from_start(
    system: &crate::model::System,
    protocol: &crate::model::Protocol,
    options: crate::model::FinderOptions,
    initial: &[f64],
    f32_run: RunResult,
) -> RunResult {
    let mut finder = crate::model::finder::Finder::with_options(system, protocol, initial, options);
    finder.advance(u64::MAX);
    let run = crate::model::saddle::resolve(system, protocol, options, initial, finder.result());
    RunResult {
        compression_steps: f32_run.compression_steps + run.compression_steps,
        md_steps: f32_run.md_steps + run.md_steps,
        ..run
    }
}
