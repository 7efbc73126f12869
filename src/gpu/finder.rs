//! The finder pipeline and the work queue that feeds it.
//!
//! Work queue (refill on the GPU, bookkeeping on the host):
//! - `slots` trajectories run at once, one invocation each. A dispatch
//!   advances every slot by at most `steps_per_dispatch` MD steps, so one
//!   dispatch lasts milliseconds whatever the protocol.
//! - Initial conditions wait in an *inbox* ring on the GPU. A slot whose
//!   trajectory ends writes its record into the *out* ring (an atomic
//!   counter gives the place) and claims the next inbox entry with another
//!   atomic counter, in the same invocation: a slow saddle trajectory holds
//!   only its own slot.
//! - Between dispatch rounds the host reads the 32-byte control block,
//!   drains the out ring (only the records written), tops up the inbox with
//!   as many new entries as were claimed, reports progress and checks
//!   cancellation.
//!
//! A round is `dispatches` back-to-back dispatches, doubled while rounds are
//! short (to amortise the round trip) and halved when they get long or the
//! inbox runs dry.

use std::time::Duration;
use web_time::Instant;

use super::device::GpuContext;
use super::layout::{FinderControl, FinderParams, OutMeta, SlotMeta};
use super::shader::{FinderSpec, KernelLayout};
use crate::engine::{Batch, Control};
use crate::error::BasinsError;
use crate::model::precision::Precision;
use crate::model::{RunResult, Status};

fn gpu_err(msg: impl Into<String>) -> BasinsError {
    BasinsError::Gpu(msg.into())
}

/// Lavapipe (and llvmpipe) end an invocation silently after 65,535 loop
/// iterations in total; the per-dispatch budget keeps every invocation below
/// this many, with margin.
pub const LOOP_ITERATION_BUDGET: usize = 60_000;

/// Worst-case loop iterations of one MD step of the kernel for `n` disks:
/// the relaxation step (two kicks of 2N, forces), plus everything that can
/// happen at most once per step (energy, the bisection's 2 x 2N loops, a new
/// relaxation's set_scale and forces, the shortcut's contact-free scale,
/// and with `Protocol::escape` a kick of 2N and a second forces).
/// `p = N + N(N-1)/2` counts the iterations of one pair loop nest. The escape
/// terms are counted whether or not a scene kicks: one model, always safe.
pub fn loop_iterations_per_step(n: usize) -> usize {
    let p = n + n * (n - 1) / 2;
    5 * p + 19 * n + 8
}

/// MD steps per slot and dispatch that keep an invocation under
/// [`LOOP_ITERATION_BUDGET`] (at least 1): 631 for N = 3, 60 for N = 16.
pub fn default_steps_per_dispatch(n: usize) -> u32 {
    let p = n + n * (n - 1) / 2;
    // Once per dispatch and trajectory: load/store, start (and its escape
    // seed, 2N), record, forces.
    let fixed = 11 * n + p;
    let steps = LOOP_ITERATION_BUDGET.saturating_sub(fixed) / loop_iterations_per_step(n);
    steps.clamp(1, 1 << 16) as u32
}

/// Worst-case loop iterations of one `forces()` of the wide kernel per
/// invocation: the owned disks' j-loops (`d (n + 1)`); with the neighbour
/// list also the coverage test (d, an any) and a rebuild (another
/// `d (n + 1)`), and the forces counted as the full loop an overflowing
/// disk falls back to.
fn wide_forces_iterations(n: usize, wg: u32, listed: bool) -> usize {
    let d = n.div_ceil(wg as usize);
    let levels = wg.max(1).ilog2() as usize;
    let pair_loops = d * (n + 1);
    if listed {
        2 * pair_loops + d + levels
    } else {
        pair_loops
    }
}

/// Worst-case loop iterations of one MD step of the wide kernel
/// (`shaders/finder_wide.wgsl`) for `n` disks in workgroups of `wg`, per
/// invocation: `d = ceil(n / wg)` owned disks, each with a j-loop of `n`
/// (forces, energy, contact-free scale) and `log2(wg)` levels per tree
/// reduction. A relaxation step: drift (d), forces, kick (d), a sum; plus
/// what can happen at most once per step: energy (a sum), the bisection (d,
/// an any), a new relaxation's forces (an any), the shortcut's contact-free
/// scale (a min), and with `Protocol::escape` a kick (2d) and a second
/// forces (counted always, as in the thread layout). `listed`: the kernel
/// runs the neighbour list ([`FinderSpec::listed`]).
pub fn wide_loop_iterations_per_step(n: usize, wg: u32, listed: bool) -> usize {
    let d = n.div_ceil(wg as usize);
    let levels = wg.max(1).ilog2() as usize;
    let pair_loops = d * (n + 1);
    2 * pair_loops + 3 * wide_forces_iterations(n, wg, listed) + 6 * d + 5 * levels + 8
}

/// [`default_steps_per_dispatch`] of the wide kernel: 1,016 for N = 3
/// (workgroups of 32), 107 for N = 100 (128), 67 with the neighbour list.
pub fn wide_steps_per_dispatch(n: usize, wg: u32, listed: bool) -> u32 {
    let d = n.div_ceil(wg as usize);
    let levels = wg.max(1).ilog2() as usize;
    // Once per dispatch and trajectory: load/store, start, record, forces,
    // the claim and record places, the escape seed (a loop of 2n).
    let fixed = wide_forces_iterations(n, wg, listed) + 9 * d + 2 * levels + 16 + 2 * n;
    let steps =
        LOOP_ITERATION_BUDGET.saturating_sub(fixed) / wide_loop_iterations_per_step(n, wg, listed);
    steps.clamp(1, 1 << 16) as u32
}

/// The lavapipe-safe MD steps per dispatch of `spec`'s kernel.
pub fn safe_steps_per_dispatch(spec: &FinderSpec) -> u32 {
    match spec.layout {
        KernelLayout::Workgroup => wide_steps_per_dispatch(spec.n, spec.workgroup, spec.listed()),
        _ => default_steps_per_dispatch(spec.n),
    }
}

/// One specialised finder pipeline (label `basins::finder`).
pub struct FinderPipeline {
    pub spec: FinderSpec,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl FinderPipeline {
    pub fn new(ctx: &GpuContext, spec: FinderSpec) -> Result<FinderPipeline, BasinsError> {
        pollster::block_on(Self::new_async(ctx, spec))
    }

    /// [`Self::new`] without blocking on the validation scope (a browser
    /// answers it from its event loop).
    pub async fn new_async(
        ctx: &GpuContext,
        spec: FinderSpec,
    ) -> Result<FinderPipeline, BasinsError> {
        if spec.precision == Precision::F64 && !ctx.has_f64() {
            return Err(gpu_err(format!(
                "the f64 finder needs SHADER_F64, which {} lacks; use f32",
                ctx.describe()
            )));
        }
        if spec.layout == KernelLayout::Workgroup {
            let limits = ctx.device.limits();
            let wg = spec.workgroup;
            if wg > limits.max_compute_invocations_per_workgroup
                || wg > limits.max_compute_workgroup_size_x
            {
                return Err(gpu_err(format!(
                    "the workgroup finder layout needs {wg} invocations per workgroup for N = {}, {} allows {}; use --gpu-layout thread",
                    spec.n,
                    ctx.describe(),
                    limits
                        .max_compute_invocations_per_workgroup
                        .min(limits.max_compute_workgroup_size_x)
                )));
            }
            let bytes = spec.workgroup_storage();
            if bytes > limits.max_compute_workgroup_storage_size as usize {
                return Err(gpu_err(format!(
                    "the workgroup finder layout needs {bytes} bytes of workgroup memory for N = {} ({}), {} allows {}; use --gpu-layout thread",
                    spec.n,
                    spec.precision,
                    ctx.describe(),
                    limits.max_compute_workgroup_storage_size
                )));
            }
        }
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // SAFETY: every loop of the finder is bounded (constant trip counts,
        // or the per-dispatch MD-step budget; see `advance`), so wgpu's
        // injected loop counters only cost speed: they hide the constant
        // trip counts from the driver, which then cannot unroll the 2N
        // loops and keeps x, v, f in scratch memory. Bounds checks stay on.
        let module = unsafe {
            device.create_shader_module_trusted(
                wgpu::ShaderModuleDescriptor {
                    label: Some(match spec.layout {
                        KernelLayout::Workgroup => "basins::finder_wide",
                        _ => "basins::finder",
                    }),
                    source: wgpu::ShaderSource::Wgsl(spec.source().into()),
                },
                wgpu::ShaderRuntimeChecks {
                    bounds_checks: true,
                    force_loop_bounding: false,
                    ..wgpu::ShaderRuntimeChecks::checked()
                },
            )
        };
        let uniform = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("basins::finder"),
            entries: &[
                uniform,
                storage_entry(1, false),
                storage_entry(2, false),
                storage_entry(3, false),
                storage_entry(4, true),
                storage_entry(5, false),
                storage_entry(6, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("basins::finder"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("basins::finder::find"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("find"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = scope.pop().await {
            return Err(gpu_err(format!(
                "finder pipeline (N = {}, {}, {} layout): {}",
                spec.n,
                spec.precision,
                spec.layout,
                super::device::with_sources(&e)
            )));
        }
        ctx.check()?;
        Ok(FinderPipeline {
            spec,
            layout,
            pipeline,
        })
    }
}

/// How a run is laid out on the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunShape {
    /// Trajectories in flight.
    pub slots: usize,
    /// MD steps per slot and dispatch.
    pub steps_per_dispatch: u32,
}

/// What a run did, for benchmarks and reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    pub dispatches: u64,
    pub rounds: u64,
    pub wall: Duration,
}

struct Buffers {
    params: wgpu::Buffer,
    control: wgpu::Buffer,
    slot_meta: wgpu::Buffer,
    // Bound in `bind_group`; never touched by the host (state stays on the device).
    _slot_real: wgpu::Buffer,
    inbox: wgpu::Buffer,
    out_meta: wgpu::Buffer,
    out_real: wgpu::Buffer,
    control_staging: wgpu::Buffer,
    out_meta_staging: wgpu::Buffer,
    out_real_staging: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

fn storage(ctx: &GpuContext, label: &str, size: usize, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | extra,
        mapped_at_creation: false,
    })
}

fn staging(ctx: &GpuContext, label: &str, size: usize) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl FinderPipeline {
    fn buffers(
        &self,
        ctx: &GpuContext,
        slots: usize,
        inbox_capacity: usize,
        out_capacity: usize,
    ) -> Buffers {
        let spec = &self.spec;
        let rs = spec.real_size();
        let copy_src = wgpu::BufferUsages::COPY_SRC;
        let params = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("basins::finder::params"),
            size: std::mem::size_of::<FinderParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let control = storage(
            ctx,
            "basins::finder::control",
            std::mem::size_of::<FinderControl>(),
            copy_src,
        );
        let slot_meta = storage(
            ctx,
            "basins::finder::slot_meta",
            slots * std::mem::size_of::<SlotMeta>(),
            copy_src,
        );
        let slot_real = storage(
            ctx,
            "basins::finder::slot_real",
            slots * spec.slot_reals() * rs,
            copy_src,
        );
        let inbox = storage(
            ctx,
            "basins::finder::inbox",
            inbox_capacity * 2 * spec.n * rs,
            copy_src,
        );
        let out_meta_size = out_capacity * std::mem::size_of::<OutMeta>();
        let out_real_size = out_capacity * spec.out_reals() * rs;
        let out_meta = storage(ctx, "basins::finder::out_meta", out_meta_size, copy_src);
        let out_real = storage(ctx, "basins::finder::out_real", out_real_size, copy_src);
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("basins::finder"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: control.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: slot_meta.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: slot_real.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: inbox.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: out_meta.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: out_real.as_entire_binding(),
                },
            ],
        });
        Buffers {
            params,
            control,
            slot_meta,
            _slot_real: slot_real,
            inbox,
            out_meta,
            out_real,
            control_staging: staging(
                ctx,
                "basins::finder::control_staging",
                std::mem::size_of::<FinderControl>(),
            ),
            out_meta_staging: staging(ctx, "basins::finder::out_meta_staging", out_meta_size),
            out_real_staging: staging(ctx, "basins::finder::out_real_staging", out_real_size),
            bind_group,
        }
    }

    /// Write batch entries `[from, to)` into the inbox ring.
    fn upload(
        &self,
        ctx: &GpuContext,
        buffers: &Buffers,
        batch: &Batch,
        from: usize,
        to: usize,
        capacity: usize,
    ) {
        let w = 2 * self.spec.n;
        let rs = self.spec.real_size();
        let mut k = from;
        while k < to {
            // Contiguous up to the end of the ring.
            let ring = k % capacity;
            let end = to.min(k + (capacity - ring));
            let coords = &batch.initial[k * w..end * w];
            let offset = (ring * w * rs) as u64;
            match self.spec.precision {
                Precision::F64 => {
                    ctx.queue
                        .write_buffer(&buffers.inbox, offset, bytemuck::cast_slice(coords))
                }
                Precision::F32 => {
                    let narrow: Vec<f32> = coords.iter().map(|&c| c as f32).collect();
                    ctx.queue
                        .write_buffer(&buffers.inbox, offset, bytemuck::cast_slice(&narrow));
                }
            }
            k = end;
        }
    }

    /// Read `count` records of the out ring.
    async fn drain(
        &self,
        ctx: &GpuContext,
        buffers: &Buffers,
        count: usize,
    ) -> Result<Vec<(OutMeta, Vec<f64>)>, BasinsError> {
        let meta_size = (count * std::mem::size_of::<OutMeta>()) as u64;
        let reals = self.spec.out_reals();
        let real_size = (count * reals * self.spec.real_size()) as u64;
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("basins::finder::drain"),
            });
        encoder.copy_buffer_to_buffer(
            &buffers.out_meta,
            0,
            &buffers.out_meta_staging,
            0,
            meta_size,
        );
        encoder.copy_buffer_to_buffer(
            &buffers.out_real,
            0,
            &buffers.out_real_staging,
            0,
            real_size,
        );
        ctx.queue.submit([encoder.finish()]);
        let meta_bytes = ctx
            .map_read_async(&buffers.out_meta_staging, meta_size)
            .await?;
        let real_bytes = ctx
            .map_read_async(&buffers.out_real_staging, real_size)
            .await?;
        let metas: Vec<OutMeta> = bytemuck::pod_collect_to_vec(&meta_bytes);
        let values: Vec<f64> = match self.spec.precision {
            Precision::F64 => bytemuck::pod_collect_to_vec(&real_bytes),
            Precision::F32 => bytemuck::pod_collect_to_vec::<u8, f32>(&real_bytes)
                .into_iter()
                .map(f64::from)
                .collect(),
        };
        Ok(metas
            .into_iter()
            .enumerate()
            .map(|(k, m)| (m, values[k * reals..(k + 1) * reals].to_vec()))
            .collect())
    }

    /// Run `batch` to the end (or until cancelled); results in batch order,
    /// `None` for trajectories not finished when cancelled.
    pub fn run(
        &self,
        ctx: &GpuContext,
        batch: &Batch,
        control: &Control,
        shape: RunShape,
    ) -> Result<(Vec<Option<RunResult>>, RunStats), BasinsError> {
        pollster::block_on(self.run_async(ctx, batch, control, shape))
    }

    /// [`Self::run`] as a future: every readback is awaited, so that a
    /// browser's event loop runs between the rounds (natively the device
    /// is polled and the future never waits).
    pub async fn run_async(
        &self,
        ctx: &GpuContext,
        batch: &Batch<'_>,
        control: &Control<'_>,
        shape: RunShape,
    ) -> Result<(Vec<Option<RunResult>>, RunStats), BasinsError> {
        let start = Instant::now();
        let spec = &self.spec;
        if batch.system.n() != spec.n {
            return Err(gpu_err(format!(
                "pipeline is specialised for N = {} but the batch has N = {}",
                spec.n,
                batch.system.n()
            )));
        }
        let total = batch.len();
        let mut results: Vec<Option<RunResult>> = vec![None; total];
        let mut stats = RunStats::default();
        if total == 0 {
            return Ok((results, stats));
        }
        if total >= u32::MAX as usize / 2 {
            return Err(gpu_err(format!(
                "batch of {total} trajectories is too large for one GPU run"
            )));
        }
        let slots = shape.slots.clamp(1, total);
        let inbox_capacity = (2 * slots).max(64);
        // Records per round: every trajectory in a slot at the start plus
        // every one claimed during the round (at most the inbox).
        let out_capacity = slots + inbox_capacity;
        let limit = ctx.device.limits().max_storage_buffer_binding_size as usize;
        let biggest = (slots * spec.slot_reals() * spec.real_size())
            .max(out_capacity * spec.out_reals() * spec.real_size())
            .max(out_capacity * std::mem::size_of::<OutMeta>());
        if biggest > limit {
            return Err(gpu_err(format!(
                "{slots} slots need a {biggest}-byte storage buffer; the device allows {limit}: use fewer slots"
            )));
        }
        let buffers = self.buffers(ctx, slots, inbox_capacity, out_capacity);
        let params = FinderParams {
            slots: slots as u32,
            steps_per_dispatch: shape.steps_per_dispatch.max(1),
            inbox_capacity: inbox_capacity as u32,
            out_capacity: out_capacity as u32,
            ..Default::default()
        };
        ctx.queue
            .write_buffer(&buffers.params, 0, bytemuck::bytes_of(&params));
        ctx.queue.write_buffer(
            &buffers.slot_meta,
            0,
            bytemuck::cast_slice(&vec![SlotMeta::EMPTY; slots]),
        );
        let mut uploaded = total.min(inbox_capacity);
        self.upload(ctx, &buffers, batch, 0, uploaded, inbox_capacity);
        let mut claimed = 0usize;
        let mut received = 0usize;
        let mut dispatches: u32 = 1;
        // Thread layout: one invocation per slot; workgroup layout: one
        // workgroup per slot, within the dispatch limit of one dimension.
        let workgroups = match spec.layout {
            KernelLayout::Workgroup => {
                let max = ctx.device.limits().max_compute_workgroups_per_dimension as usize;
                if slots > max {
                    return Err(gpu_err(format!(
                        "{slots} slots in the workgroup layout need {slots} workgroups per dispatch; the device allows {max}: use fewer slots"
                    )));
                }
                slots as u32
            }
            _ => slots.div_ceil(spec.workgroup as usize) as u32,
        };
        while received < total {
            if control.cancelled() {
                break;
            }
            let round_start = Instant::now();
            let reset = FinderControl {
                claim_base: claimed as u32,
                claim_limit: uploaded as u32,
                ..Default::default()
            };
            ctx.queue
                .write_buffer(&buffers.control, 0, bytemuck::bytes_of(&reset));
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("basins::finder::round"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("basins::finder::find"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &buffers.bind_group, &[]);
                for _ in 0..dispatches {
                    pass.dispatch_workgroups(workgroups, 1, 1);
                }
            }
            let control_size = std::mem::size_of::<FinderControl>() as u64;
            encoder.copy_buffer_to_buffer(
                &buffers.control,
                0,
                &buffers.control_staging,
                0,
                control_size,
            );
            ctx.queue.submit([encoder.finish()]);
            let bytes = ctx
                .map_read_async(&buffers.control_staging, control_size)
                .await?;
            let counters: FinderControl = bytemuck::pod_read_unaligned(&bytes);
            stats.dispatches += u64::from(dispatches);
            stats.rounds += 1;
            let finished = counters.finished as usize;
            if finished > out_capacity {
                return Err(gpu_err(format!(
                    "out ring overflow: {finished} records for a capacity of {out_capacity}"
                )));
            }
            let available = uploaded - claimed;
            let consumed = (counters.claimed as usize).min(available);
            claimed += consumed;
            if finished > 0 {
                for (meta, reals) in self.drain(ctx, &buffers, finished).await? {
                    let id = meta.id as usize;
                    if id >= total || results[id].is_some() {
                        return Err(gpu_err(format!(
                            "kernel returned trajectory {id} twice or out of range"
                        )));
                    }
                    let status = Status::from_code(meta.status).ok_or_else(|| {
                        gpu_err(format!(
                            "kernel returned unknown status code {}",
                            meta.status
                        ))
                    })?;
                    let n2 = 2 * spec.n;
                    results[id] = Some(RunResult {
                        status,
                        positions: reals[..n2].to_vec(),
                        phi: reals[n2],
                        v_per_n: reals[n2 + 1],
                        compression_steps: meta.compression_steps(),
                        md_steps: meta.md_steps(),
                        // The kernels run no tallied effect; the CPU
                        // post-passes add theirs.
                        effects: Default::default(),
                    });
                }
                received += finished;
                (control.progress)(finished);
            }
            if counters.live == 0 && consumed == 0 && finished == 0 && received < total {
                return Err(gpu_err(format!(
                    "the finder made no progress ({received} of {total} done, nothing running)"
                )));
            }
            let next = total.min(claimed + inbox_capacity);
            if next > uploaded {
                self.upload(ctx, &buffers, batch, uploaded, next, inbox_capacity);
                uploaded = next;
            }
            // Round length: aim for 10-100 ms between host checks.
            let took = round_start.elapsed();
            let ran_dry = consumed == available && uploaded < total;
            if ran_dry || took > Duration::from_millis(100) {
                dispatches = (dispatches / 2).max(1);
            } else if took < Duration::from_millis(10) {
                dispatches = (dispatches * 2).min(256);
            }
        }
        stats.wall = start.elapsed();
        Ok((results, stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_budgets_stay_under_lavapipes_loop_cap() {
        assert_eq!(default_steps_per_dispatch(3), 631);
        assert_eq!(wide_steps_per_dispatch(3, 32, false), 1016);
        assert_eq!(wide_steps_per_dispatch(100, 128, false), 107);
        assert_eq!(wide_steps_per_dispatch(100, 128, true), 67);
        // The thread layout at N = 100 gets 1 step per dispatch: why the
        // workgroup layout exists on lavapipe too.
        assert_eq!(default_steps_per_dispatch(100), 1);
        for (n, wg) in [(2, 32), (16, 32), (16, 4), (100, 128), (100, 32), (100, 1)] {
            for listed in [false, true] {
                let steps = wide_steps_per_dispatch(n, wg, listed) as usize;
                assert!(steps >= 1);
                let d = n.div_ceil(wg as usize);
                let levels = wg.ilog2() as usize;
                let forces =
                    d * (n + 1) * if listed { 2 } else { 1 } + if listed { d + levels } else { 0 };
                let fixed = forces + 9 * d + 2 * levels + 16 + 2 * n;
                assert!(
                    steps == 1
                        || fixed + steps * wide_loop_iterations_per_step(n, wg, listed)
                            <= LOOP_ITERATION_BUDGET,
                    "N = {n}, workgroup {wg}, listed {listed}: {steps} steps"
                );
            }
        }
    }
}
