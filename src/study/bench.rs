//! Throughput of the engines (`basins bench`): the scalar CPU engine, its
//! SIMD lanes and (when asked) the GPU engine at each precision and kernel
//! layout on the same starts, in one run (trajectories/s, MD steps/s and per
//! core, ratios to the scalar engine, agreement with it), and the ablation of the
//! GPU engine's optimisations. Data and a `Display` table for `basins bench`
//! and `scripts/gpu-check.sh`. Speed is measured here and in `benches/`,
//! never asserted in tests.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use web_time::Instant;

use serde::Serialize;

use crate::backend::{cpu_engine_with, gpu_engine};
use crate::engine::cpu::{CpuEngine, Lanes};
use crate::engine::lanes::LaneKind;
use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::gpu::shader::wide_lists;
use crate::gpu::{DeviceRequest, GpuContext, GpuEngine, GpuOptions, KernelLayout};
use crate::model::FinderOptions;
use crate::model::contact::NEIGHBOUR_LIST_MIN_N;
use crate::model::{F32Protocol, Precision, Protocol, RunResult, Status, System};
use crate::scene::Scene;

/// One engine's throughput on one batch.
#[derive(Clone, Debug, Serialize)]
pub struct Throughput {
    pub engine: String,
    pub trajectories: usize,
    pub md_steps: u64,
    pub seconds: f64,
    pub trajectories_per_s: f64,
    pub md_steps_per_s: f64,
}

impl Throughput {
    /// The rates of the finished runs of one batch that took `seconds`.
    pub fn of_runs(
        engine: String,
        runs: &[Option<crate::model::RunResult>],
        seconds: f64,
    ) -> Throughput {
        let seconds = seconds.max(1e-9);
        let done = runs.iter().flatten().count();
        let md_steps: u64 = runs.iter().flatten().map(|r| r.md_steps).sum();
        Throughput {
            engine,
            trajectories: done,
            md_steps,
            seconds,
            trajectories_per_s: done as f64 / seconds,
            md_steps_per_s: md_steps as f64 / seconds,
        }
    }
}

impl std::fmt::Display for Throughput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:<40} {:>6} traj  {:>9.3e} MD steps  {:>8.2} s  {:>9.2} traj/s  {:>9.3e} MD steps/s",
            self.engine,
            self.trajectories,
            self.md_steps as f64,
            self.seconds,
            self.trajectories_per_s,
            self.md_steps_per_s
        )
    }
}

/// `count` pixels spread evenly over the scene's slice, flattened.
pub fn sample_pixels(scene: &Scene, count: usize) -> Vec<f64> {
    let total = scene.slice.pixels();
    let count = count.clamp(1, total);
    (0..count)
        .flat_map(|k| {
            let pixel = k * total / count;
            let (col, row) = (
                (pixel % scene.slice.width as usize) as u32,
                (pixel / scene.slice.width as usize) as u32,
            );
            scene
                .slice
                .initial_condition(scene.slice.pixel_start(col, row))
        })
        .collect()
}

/// The slice's pixels, repeated until `count` starts (a full GPU batch).
pub fn tiled_pixels(scene: &Scene, count: usize) -> Vec<f64> {
    let one = sample_pixels(scene, scene.slice.pixels());
    one.iter()
        .copied()
        .cycle()
        .take(count * 2 * scene.system.n())
        .collect()
}

/// Time `engine` on `initial` (a flattened batch of the scene's system).
pub fn measure(
    engine: &dyn Engine,
    scene: &Scene,
    initial: &[f64],
) -> Result<Throughput, BasinsError> {
    let batch = Batch {
        system: &scene.system,
        protocol: &scene.protocol,
        initial,
    };
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let start = Instant::now();
    let runs = engine.run(&batch, &control)?;
    Ok(Throughput::of_runs(
        engine.describe(),
        &runs,
        start.elapsed().as_secs_f64(),
    ))
}

/// What to time.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Time the CPU engine on the first this many trajectories only (it is
    /// often 100x slower); `None`: all of them, `Some(0)`: skip the CPU.
    pub cpu_trajectories: Option<usize>,
    pub cpu_threads: Option<usize>,
    /// SIMD lane kinds to time beside the scalar engine (on the same
    /// trajectories; kinds this CPU lacks are skipped with a note).
    pub lanes: Vec<LaneKind>,
    /// GPU precisions to time, in this order (empty: no GPU rows).
    pub precisions: Vec<Precision>,
    /// Kernel layouts to time for each precision, in this order.
    pub layouts: Vec<KernelLayout>,
    /// Slots and dispatch budget of the GPU runs (precision and layout are
    /// overridden).
    pub gpu: GpuOptions,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            cpu_trajectories: None,
            cpu_threads: None,
            lanes: LaneKind::available(),
            precisions: vec![Precision::F64, Precision::F32],
            layouts: vec![KernelLayout::Thread, KernelLayout::Workgroup],
            gpu: GpuOptions::default(),
        }
    }
}

/// One engine's numbers.
#[derive(Clone, Debug, Serialize)]
pub struct EngineTiming {
    #[serde(flatten)]
    pub throughput: Throughput,
    pub jammed: usize,
    /// CPU rows: MD steps/s per core (threads used).
    pub md_steps_per_s_per_core: Option<f64>,
    /// Trajectories/s over the scalar CPU engine's (rows beside a scalar row).
    pub vs_cpu_trajectories: Option<f64>,
    /// MD steps/s over the CPU's.
    pub vs_cpu_md_steps: Option<f64>,
    /// On the trajectories both ran: (same status and final positions
    /// within the precision's tolerance, compared).
    pub agree_with_cpu: Option<(usize, usize)>,
}

/// The whole comparison.
#[derive(Clone, Debug, Serialize)]
pub struct GpuBench {
    pub system: String,
    pub protocol: String,
    pub adapter: Option<String>,
    /// CPU threads of the CPU rows.
    pub cores: usize,
    /// The scalar CPU engine: the reference every ratio is taken against.
    pub cpu: Option<EngineTiming>,
    /// The scalar engine without its neighbour list (N >= 16, where the
    /// reference row uses one), on the same trajectories: what the list
    /// buys, bitwise the same results.
    pub pair_loop: Option<EngineTiming>,
    /// The CPU engine in SIMD lanes, on the scalar row's trajectories.
    pub simd: Vec<EngineTiming>,
    pub gpu: Vec<EngineTiming>,
    /// Engines that could not run, and why.
    pub notes: Vec<String>,
}

impl GpuBench {
    /// Every timed row, in table order: the scalar reference, its pair loop,
    /// the SIMD lanes, the GPU rows.
    pub fn timings(&self) -> impl Iterator<Item = &EngineTiming> {
        self.cpu
            .iter()
            .chain(&self.pair_loop)
            .chain(&self.simd)
            .chain(&self.gpu)
    }
}

fn timing(engine: String, runs: &[Option<RunResult>], seconds: f64) -> EngineTiming {
    EngineTiming {
        throughput: Throughput::of_runs(engine, runs, seconds),
        jammed: runs
            .iter()
            .flatten()
            .filter(|r| r.status == Status::Jammed)
            .count(),
        md_steps_per_s_per_core: None,
        vs_cpu_trajectories: None,
        vs_cpu_md_steps: None,
        agree_with_cpu: None,
    }
}

impl EngineTiming {
    /// Fill the ratios against `reference` (the scalar CPU row).
    fn ratios_against(&mut self, reference: &EngineTiming) {
        let r = &reference.throughput;
        self.vs_cpu_trajectories =
            Some(self.throughput.trajectories_per_s / r.trajectories_per_s.max(1e-300));
        self.vs_cpu_md_steps = Some(self.throughput.md_steps_per_s / r.md_steps_per_s.max(1e-300));
    }
}

/// On the trajectories both ran: (same status and final positions within
/// `tol`, compared); `tol = 0` asks for bitwise equality, step counts included.
fn agreement(cpu: &[Option<RunResult>], gpu: &[Option<RunResult>], tol: f64) -> (usize, usize) {
    let mut same = 0;
    let mut compared = 0;
    for (c, g) in cpu.iter().zip(gpu) {
        if let (Some(c), Some(g)) = (c, g) {
            compared += 1;
            let dx = c
                .positions
                .iter()
                .zip(&g.positions)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let steps_too = tol > 0.0 || c.md_steps == g.md_steps;
            if c.status == g.status && dx <= tol && steps_too {
                same += 1;
            }
        }
    }
    (same, compared)
}

/// Time the CPU engine and the GPU engine at each precision on `initial`
/// (flattened, `2N` per trajectory). GPU engines that cannot run (no
/// adapter, no f64) become notes, not errors; the pipeline is compiled
/// before the clock starts.
pub fn bench(
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    options: &BenchOptions,
) -> Result<GpuBench, BasinsError> {
    protocol.validate()?;
    let w = 2 * system.n();
    if initial.is_empty() || initial.len() % w != 0 {
        return Err(BasinsError::invalid(format!(
            "bench needs whole initial conditions of {w} coordinates, got {}",
            initial.len()
        )));
    }
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let mut report = GpuBench {
        system: format!("N = {} {}", system.n(), system.sizes()),
        protocol: protocol.describe(),
        adapter: None,
        cores: 1,
        cpu: None,
        pair_loop: None,
        simd: Vec::new(),
        gpu: Vec::new(),
        notes: Vec::new(),
    };

    let cpu_runs = bench_cpu(system, protocol, initial, options, &control, &mut report)?;
    if !options.precisions.is_empty() {
        bench_gpu(
            system,
            protocol,
            initial,
            options,
            &control,
            &cpu_runs,
            &mut report,
        );
    }
    Ok(report)
}

/// The scalar CPU engine, its pair loop where it lists neighbours, and the
/// SIMD lanes asked for, on the first `cpu_trajectories` starts: their
/// timings in `report`; the scalar runs, for the agreement columns.
fn bench_cpu(
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    options: &BenchOptions,
    control: &Control<'_>,
    report: &mut GpuBench,
) -> Result<Vec<Option<RunResult>>, BasinsError> {
    let w = 2 * system.n();
    let total = initial.len() / w;
    let cpu_count = options.cpu_trajectories.unwrap_or(total).min(total);
    let cores = options
        .cpu_threads
        .unwrap_or_else(rayon::current_num_threads);
    report.cores = cores;
    let mut cpu_runs = Vec::new();
    if cpu_count > 0 {
        let batch = Batch {
            system,
            protocol,
            initial: &initial[..cpu_count * w],
        };
        let listed = system.n() >= NEIGHBOUR_LIST_MIN_N;
        let timed = |engine: &CpuEngine| -> Result<_, BasinsError> {
            let start = Instant::now();
            let runs = engine.run(&batch, control)?;
            let mut describe = engine.describe();
            if listed {
                describe += match (engine.lanes, engine.options.neighbour_list) {
                    (_, false) => ", pair loop",
                    (Lanes::Scalar, true) => ", neighbour list",
                    (Lanes::Simd(_), true) => ", listed pairs in lanes",
                };
            }
            let mut t = timing(describe, &runs, start.elapsed().as_secs_f64());
            t.md_steps_per_s_per_core = Some(t.throughput.md_steps_per_s / cores as f64);
            Ok((t, runs))
        };
        let (scalar, runs) = timed(&CpuEngine::scalar(options.cpu_threads))?;
        report.cpu = Some(scalar);
        cpu_runs = runs;
        if listed {
            let pair_loop = CpuEngine {
                options: FinderOptions {
                    neighbour_list: false,
                    ..FinderOptions::default()
                },
                ..CpuEngine::scalar(options.cpu_threads)
            };
            let (mut t, runs) = timed(&pair_loop)?;
            t.agree_with_cpu = Some(agreement(&cpu_runs, &runs, 0.0));
            report.pair_loop = Some(t);
        }
        for &kind in &options.lanes {
            let engine = CpuEngine {
                lanes: Lanes::Simd(kind),
                ..CpuEngine::scalar(options.cpu_threads)
            };
            if engine.lanes_for(system.n()) != Lanes::Simd(kind) {
                report.notes.push(format!(
                    "cpu {}: not run (this CPU lacks it, or N = {} takes the scalar path)",
                    kind.name(),
                    system.n()
                ));
                continue;
            }
            let (mut t, runs) = timed(&engine)?;
            t.agree_with_cpu = Some(agreement(&cpu_runs, &runs, 0.0));
            report.simd.push(t);
        }
        let scalar = report.cpu.clone().unwrap();
        for t in report.pair_loop.iter_mut().chain(&mut report.simd) {
            t.ratios_against(&scalar);
        }
    }
    Ok(cpu_runs)
}

/// Every GPU precision and layout asked for (and the workgroup layout's
/// pair loop beside its neighbour list), timed into `report`; a GPU or
/// setting that cannot run leaves a note.
fn bench_gpu(
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    options: &BenchOptions,
    control: &Control<'_>,
    cpu_runs: &[Option<RunResult>],
    report: &mut GpuBench,
) {
    let ctx = match GpuContext::new(DeviceRequest { require_f64: false }) {
        Ok(ctx) => Arc::new(ctx),
        Err(e) => {
            report.notes.push(e.to_string());
            return;
        }
    };
    report.adapter = Some(ctx.describe());
    let batch = Batch {
        system,
        protocol,
        initial,
    };
    let runs_of = |precision: Precision, layout: KernelLayout, neighbour_list: bool| {
        let what = format!("gpu {precision} {layout}");
        let engine = gpu_engine(
            Some(&ctx),
            GpuOptions {
                precision,
                layout,
                finder: FinderOptions {
                    neighbour_list,
                    ..options.gpu.finder
                },
                ..options.gpu
            },
        )
        .map_err(|e| format!("{what}: {e}"))?;
        engine
            .prepare(system, protocol)
            .map_err(|e| format!("{what}: {e}"))?;
        let start = Instant::now();
        let runs = engine
            .try_run(&batch, control)
            .map_err(|e| format!("{what}: {e}"))?;
        Ok::<_, String>((engine.describe(), runs, start.elapsed().as_secs_f64()))
    };
    // From N = 32 the workgroup layout runs its neighbour list; its pair
    // loop is timed beside it (the same results bit for bit, checked).
    let listed = wide_lists(system.n(), options.gpu.finder);
    let combos = options.precisions.iter().flat_map(|&p| {
        options.layouts.iter().flat_map(move |&l| {
            let variants: &[bool] = match (l.resolve(system.n()), listed) {
                (KernelLayout::Workgroup, true) => &[true, false],
                _ => &[false],
            };
            variants.iter().map(move |&list| (p, l, list))
        })
    });
    let mut listed_runs: Option<Vec<Option<RunResult>>> = None;
    for (precision, layout, list) in combos {
        let (mut describe, runs, seconds) = match runs_of(precision, layout, list) {
            Ok(r) => r,
            Err(note) => {
                report.notes.push(note);
                continue;
            }
        };
        if listed && layout.resolve(system.n()) == KernelLayout::Workgroup {
            describe += if list {
                ", neighbour list"
            } else {
                ", pair loop"
            };
            match (&listed_runs, list) {
                (_, true) => listed_runs = Some(runs.clone()),
                (Some(list_runs), false) => {
                    let (same, of) = agreement(list_runs, &runs, 0.0);
                    report.notes.push(format!(
                        "{describe}: bit for bit the neighbour list's on {same} of {of} (steps included)"
                    ));
                }
                (None, false) => {}
            }
        }
        let mut t = timing(describe, &runs, seconds);
        if let Some(cpu) = &report.cpu {
            t.ratios_against(cpu);
            // f64: both layouts sum each force in the CPU's order (the
            // workgroup layout's K and V differ in the last bits only).
            let tol = match precision {
                Precision::F64 => 1e-9,
                Precision::F32 => F32Protocol::POSITION_TOL,
            };
            t.agree_with_cpu = Some(agreement(cpu_runs, &runs[..cpu_runs.len()], tol));
        }
        report.gpu.push(t);
    }
}

/// One row of [`ablation`]: what was switched off, and its timing.
#[derive(Clone, Debug, Serialize)]
pub struct AblationRow {
    pub variant: String,
    #[serde(flatten)]
    pub timing: EngineTiming,
}

/// "Simulate only what the scene needs", switched off one piece at a time on
/// the same starts: the CPU engine with and without the no-contact shortcut,
/// then the GPU f64 engine as shipped, without the shortcut (`SHORTCUT =
/// false` in the prelude), and without the work queue (the batch cut into
/// chunks of `slots` starts, one trajectory per slot, each chunk waiting for
/// its slowest), and unspecialised (N, sizes, protocol and flags read at run
/// time, [`crate::gpu::shader::FinderSpec::specialised`]). The GPU rows run
/// the thread layout, the only one with an unspecialised twin. Ratios are
/// against the first CPU row.
pub fn ablation(
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    cpu_threads: Option<usize>,
    slots: usize,
) -> Result<Ablation, BasinsError> {
    protocol.validate()?;
    let w = 2 * system.n();
    if initial.is_empty() || initial.len() % w != 0 {
        return Err(BasinsError::invalid(
            "ablation needs whole initial conditions",
        ));
    }
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let batch = Batch {
        system,
        protocol,
        initial,
    };
    let mut rows: Vec<AblationRow> = vec![];
    let mut notes = vec![];
    let push = push_ablation_row;
    for (variant, shortcut) in [("cpu", true), ("cpu, no shortcut", false)] {
        let engine = cpu_engine_with(
            crate::model::FinderOptions {
                no_contact_shortcut: shortcut,
                ..Default::default()
            },
            cpu_threads,
        );
        let start = Instant::now();
        let runs = engine.run(&batch, &control)?;
        push(
            variant,
            timing(engine.describe(), &runs, start.elapsed().as_secs_f64()),
            &mut rows,
        );
    }
    let ctx = match GpuContext::new(DeviceRequest { require_f64: true }) {
        Ok(ctx) => Arc::new(ctx),
        Err(e) => {
            notes.push(format!("GPU rows skipped: {e}"));
            return Ok(Ablation::new(protocol, rows, notes));
        }
    };
    for (variant, shortcut, queue, specialised) in [
        ("gpu f64", true, true, true),
        ("gpu f64, no shortcut", false, true, true),
        ("gpu f64, no work queue", true, false, true),
        ("gpu f64, unspecialised kernel", true, true, false),
    ] {
        let mut options = GpuOptions {
            precision: Precision::F64,
            slots: Some(slots),
            layout: KernelLayout::Thread,
            unspecialised: !specialised,
            ..Default::default()
        };
        options.finder.no_contact_shortcut = shortcut;
        let engine = gpu_engine(Some(&ctx), options)?;
        engine.prepare(system, protocol)?;
        let start = Instant::now();
        let runs = if queue {
            engine.try_run(&batch, &control)?
        } else {
            run_without_queue(&engine, &batch, slots, &control)?
        };
        push(
            variant,
            timing(engine.describe(), &runs, start.elapsed().as_secs_f64()),
            &mut rows,
        );
    }
    Ok(Ablation::new(protocol, rows, notes))
}

/// A row of the ablation, with its throughput against the first row's.
fn push_ablation_row(variant: &str, t: EngineTiming, rows: &mut Vec<AblationRow>) {
    let mut t = t;
    if let Some(first) = rows.first() {
        let base = &first.timing.throughput;
        t.vs_cpu_trajectories =
            Some(t.throughput.trajectories_per_s / base.trajectories_per_s.max(1e-300));
        t.vs_cpu_md_steps = Some(t.throughput.md_steps_per_s / base.md_steps_per_s.max(1e-300));
    }
    rows.push(AblationRow {
        variant: variant.into(),
        timing: t,
    });
}

/// The batch run as one dispatch per `slots` starts: the GPU engine
/// without its work queue.
fn run_without_queue(
    engine: &GpuEngine,
    batch: &Batch,
    slots: usize,
    control: &Control<'_>,
) -> Result<Vec<Option<RunResult>>, BasinsError> {
    let w = 2 * batch.system.n();
    let mut all = Vec::with_capacity(batch.initial.len() / w);
    for chunk in batch.initial.chunks(slots * w) {
        let b = Batch {
            system: batch.system,
            protocol: batch.protocol,
            initial: chunk,
        };
        all.extend(engine.try_run(&b, control)?);
    }
    Ok(all)
}

impl std::fmt::Display for GpuBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "system:   {}", self.system)?;
        writeln!(f, "protocol: {}", self.protocol)?;
        writeln!(f, "adapter:  {}", self.adapter.as_deref().unwrap_or("none"))?;
        let header = [
            "engine",
            "traj",
            "jammed",
            "seconds",
            "traj/s",
            "MD/s",
            "MD/s/core",
            "x scalar",
            "x scalar",
            "same as scalar",
        ];
        let under = ["", "", "", "", "", "", "", "(traj/s)", "(MD/s)", ""];
        for cells in [header, under] {
            writeln!(
                f,
                "{:<58} {:>6} {:>6} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>14}",
                cells[0],
                cells[1],
                cells[2],
                cells[3],
                cells[4],
                cells[5],
                cells[6],
                cells[7],
                cells[8],
                cells[9]
            )?;
        }
        let row = |f: &mut std::fmt::Formatter<'_>, t: &EngineTiming| {
            let ratio = |r: Option<f64>| r.map(|r| format!("{r:.2}")).unwrap_or_else(|| "-".into());
            let agree = t
                .agree_with_cpu
                .map(|(a, n)| format!("{a}/{n}"))
                .unwrap_or_else(|| "-".into());
            let per_core = t
                .md_steps_per_s_per_core
                .map(|r| format!("{r:.3e}"))
                .unwrap_or_else(|| "-".into());
            writeln!(
                f,
                "{:<58} {:>6} {:>6} {:>8.3} {:>9.2} {:>9.3e} {:>9} {:>8} {:>8} {:>14}",
                t.throughput.engine,
                t.throughput.trajectories,
                t.jammed,
                t.throughput.seconds,
                t.throughput.trajectories_per_s,
                t.throughput.md_steps_per_s,
                per_core,
                ratio(t.vs_cpu_trajectories),
                ratio(t.vs_cpu_md_steps),
                agree
            )
        };
        for t in self.timings() {
            row(f, t)?;
        }
        if let (Some(cpu), Some(g)) = (&self.cpu, self.gpu.first())
            && cpu.throughput.trajectories != g.throughput.trajectories
        {
            writeln!(
                f,
                "(the CPU rows ran the first {} of the {} trajectories; ratios compare rates)",
                cpu.throughput.trajectories, g.throughput.trajectories
            )?;
        }
        if !self.simd.is_empty() || self.pair_loop.is_some() {
            writeln!(
                f,
                "(\"same as scalar\": SIMD and pair-loop rows bit for bit, steps included; GPU rows within the precision's tolerance)"
            )?;
        }
        for note in &self.notes {
            writeln!(f, "note: {note}")?;
        }
        Ok(())
    }
}

/// One `basins bench --n` row set: the engines at one N.
#[derive(Clone, Debug, Serialize)]
pub struct ScalingRow {
    pub n: usize,
    pub bench: GpuBench,
}

/// The engines over N (`basins bench --n 16,32,64,100`): the same protocol,
/// engines and options at every N, on each N's census starts.
#[derive(Clone, Debug, Serialize)]
pub struct Scaling {
    pub protocol: String,
    pub rows: Vec<ScalingRow>,
}

/// [`bench`] at each N of `ns` on `starts(n)` (flattened initial conditions
/// of N disks); `progress` hears each N before it runs.
pub fn scaling(
    ns: &[usize],
    sizes: crate::model::Sizes,
    protocol: &Protocol,
    options: &BenchOptions,
    starts: &dyn Fn(usize) -> Vec<f64>,
    progress: &dyn Fn(usize),
) -> Result<Scaling, BasinsError> {
    protocol.validate()?;
    let mut rows = Vec::new();
    for &n in ns {
        let system = System::new(n, sizes)?;
        progress(n);
        // Lane kinds that take the scalar path at this N would only add a
        // note per row.
        let lanes = options
            .lanes
            .iter()
            .copied()
            .filter(|&kind| {
                let engine = CpuEngine {
                    lanes: Lanes::Simd(kind),
                    ..CpuEngine::scalar(options.cpu_threads)
                };
                engine.lanes_for(n) == Lanes::Simd(kind)
            })
            .collect();
        let at_n = BenchOptions {
            lanes,
            ..options.clone()
        };
        let bench = bench(&system, protocol, &starts(n), &at_n)?;
        rows.push(ScalingRow { n, bench });
    }
    Ok(Scaling {
        protocol: protocol.describe(),
        rows,
    })
}

impl std::fmt::Display for Scaling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "protocol: {}", self.protocol)?;
        if let Some(adapter) = self.rows.iter().find_map(|r| r.bench.adapter.as_deref()) {
            writeln!(f, "adapter:  {adapter}")?;
        }
        let width = self
            .rows
            .iter()
            .flat_map(|r| r.bench.timings())
            .map(|t| t.throughput.engine.len())
            .max()
            .unwrap_or(0);
        writeln!(
            f,
            "{:>4} {:<width$} {:>6} {:>8} {:>9} {:>9} {:>8} {:>14}",
            "N", "engine", "traj", "seconds", "MD/s", "MD/s/core", "x scalar", "same as scalar"
        )?;
        for row in &self.rows {
            let b = &row.bench;
            for t in b.timings() {
                let or_dash = |s: Option<String>| s.unwrap_or_else(|| "-".into());
                writeln!(
                    f,
                    "{:>4} {:<width$} {:>6} {:>8.3} {:>9.3e} {:>9} {:>8} {:>14}",
                    row.n,
                    t.throughput.engine,
                    t.throughput.trajectories,
                    t.throughput.seconds,
                    t.throughput.md_steps_per_s,
                    or_dash(t.md_steps_per_s_per_core.map(|r| format!("{r:.3e}"))),
                    or_dash(t.vs_cpu_md_steps.map(|r| format!("{r:.2}"))),
                    or_dash(t.agree_with_cpu.map(|(a, n)| format!("{a}/{n}"))),
                )?;
            }
            for note in &b.notes {
                writeln!(f, "{:>4} note: {note}", row.n)?;
            }
        }
        writeln!(
            f,
            "(\"x scalar\": MD steps/s over the scalar CPU row of the same N; \"same as scalar\": SIMD and pair loop bit for bit, GPU within the precision's tolerance)"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_batches_are_refused() {
        let system = System::new(3, crate::model::Sizes::Mono).unwrap();
        let p = Protocol::reference();
        assert!(bench(&system, &p, &[0.5; 5], &BenchOptions::default()).is_err());
        assert!(bench(&system, &p, &[], &BenchOptions::default()).is_err());
    }

    #[test]
    fn table_names_every_engine() {
        let t = timing("cpu (x)".into(), &[], 1.0);
        let report = GpuBench {
            system: "N = 3 mono".into(),
            protocol: "p".into(),
            adapter: None,
            cores: 2,
            cpu: Some(t.clone()),
            pair_loop: None,
            simd: vec![],
            gpu: vec![EngineTiming {
                throughput: Throughput {
                    engine: "gpu (y, f64)".into(),
                    ..t.throughput.clone()
                },
                vs_cpu_trajectories: Some(3.0),
                agree_with_cpu: Some((2, 2)),
                ..t
            }],
            notes: vec!["no f32".into()],
        };
        let s = report.to_string();
        assert!(
            s.contains("cpu (x)")
                && s.contains("gpu (y, f64)")
                && s.contains("3.00")
                && s.contains("2/2")
        );
        assert!(s.contains("note: no f32"), "{s}");
    }
}

/// The ablation table: each variant's throughput against the first row's.
#[derive(Clone, Debug, Serialize)]
pub struct Ablation {
    pub protocol: String,
    pub rows: Vec<AblationRow>,
    /// Variants that could not run, and why.
    pub notes: Vec<String>,
}

impl Ablation {
    fn new(protocol: &Protocol, rows: Vec<AblationRow>, notes: Vec<String>) -> Ablation {
        Ablation {
            protocol: protocol.describe(),
            rows,
            notes,
        }
    }
}

impl std::fmt::Display for Ablation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "protocol: {}", self.protocol)?;
        writeln!(
            f,
            "{:<24} {:<44} {:>6} {:>9} {:>9} {:>10} {:>9} {:>8}",
            "variant", "engine", "traj", "MD steps", "seconds", "traj/s", "MD/s", "x first"
        )?;
        for r in &self.rows {
            let t = &r.timing.throughput;
            writeln!(
                f,
                "{:<24} {:<44} {:>6} {:>9.3e} {:>9.2} {:>10.3} {:>9.3e} {:>8}",
                r.variant,
                t.engine,
                t.trajectories,
                t.md_steps as f64,
                t.seconds,
                t.trajectories_per_s,
                t.md_steps_per_s,
                r.timing
                    .vs_cpu_trajectories
                    .map(|x| format!("{x:.2}"))
                    .unwrap_or_else(|| "1".into())
            )?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        Ok(())
    }
}
