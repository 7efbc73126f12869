//! `basins bench`: engine throughput side by side.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::*;
use basins::engine::cpu::{CpuLanes, Lanes};
use basins::engine::lanes::LaneKind;
use basins::gpu::KernelLayout;
use basins::model::Precision;
use basins::model::sampling::random_starts;
use basins::model::{Sizes, System};
use basins::scene::Scene;
use basins::study::bench::sample_pixels;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene whose slice is timed; without one, the paper's Fig. 2 slice.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// Trajectories to time (pixels taken evenly across the slice).
    #[arg(long, default_value_t = 64)]
    pub trajectories: usize,
    /// CPU threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// SIMD lane kinds timed beside the scalar engine (comma-separated:
    /// avx, sse2, portable; default every kind this CPU has).
    #[arg(long, value_parser = choice::<CpuLanes>(), value_delimiter = ',')]
    pub lanes: Vec<CpuLanes>,
    /// Also time the GPU engine (f64 and f32) on `--gpu-trajectories` pixels,
    /// with the CPU on `--trajectories`, and print the ratios.
    #[arg(long)]
    pub gpu: bool,
    /// Trajectories for the GPU runs (the slice is tiled to reach the count).
    #[arg(long, default_value_t = 4096)]
    pub gpu_trajectories: usize,
    /// GPU kernel layouts to time (comma-separated): thread, workgroup.
    #[arg(long, value_parser = choice::<KernelLayout>(), value_delimiter = ',', default_value = "thread,workgroup")]
    pub gpu_layouts: Vec<KernelLayout>,
    /// GPU precisions to time (comma-separated): f64, f32.
    #[arg(long, value_parser = choice::<Precision>(), value_delimiter = ',', default_value = "f64,f32")]
    pub precisions: Vec<Precision>,
    /// Time N disks from uniform random starts (census streams of
    /// `--seed`) instead of the scene's slice (`--trajectories` of them, or
    /// `--gpu-trajectories` with `--gpu`), e.g. `--n 100 --sizes bi`
    /// with a bounded protocol (`--dphi 5e-2 --k-tol 1e-12 --v-tol 1e-8
    /// --max-relax-steps 1500`, docs/gpu.md). Several (`--n 16,32,64,100`):
    /// one table of the engines over N.
    #[arg(long, value_delimiter = ',')]
    pub n: Vec<usize>,
    /// Size classes of `--n`.
    #[arg(long, default_value = "bi")]
    pub sizes: Sizes,
    /// Seed of the `--n` starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Ablation of "simulate only what the scene needs": CPU and GPU f64 with and
    /// without the no-contact shortcut, the GPU without its work queue and
    /// with an unspecialised kernel, on --trajectories pixels of the slice.
    #[arg(long)]
    pub ablation: bool,
    /// GPU slots for --ablation (the no-queue variant runs chunks of this many).
    #[arg(long, default_value_t = 16)]
    pub slots: usize,
}

/// `--lanes` as lane kinds; none named: every kind this CPU has.
fn lane_kinds(named: &[CpuLanes]) -> Result<Vec<LaneKind>> {
    if named.is_empty() {
        return Ok(LaneKind::available());
    }
    let mut kinds = Vec::new();
    for lanes in named {
        match lanes.resolve()? {
            Lanes::Simd(kind) => kinds.push(kind),
            Lanes::Scalar => {} // the scalar row is always there
        }
    }
    Ok(kinds)
}

pub fn run_bench(args: BenchArgs) -> Result<()> {
    use basins::study::bench::{BenchOptions, ablation, bench, scaling, tiled_pixels};
    let mut scene = Scene::load_or_paper(args.scene.as_deref())?;
    scene.protocol = args.protocol.apply(scene.protocol)?;
    let options = BenchOptions {
        cpu_trajectories: Some(args.trajectories),
        cpu_threads: args.threads,
        lanes: lane_kinds(&args.lanes)?,
        precisions: args.precisions.clone(),
        layouts: args.gpu_layouts.clone(),
        ..Default::default()
    };
    if !args.n.is_empty() {
        let (count, options) = if args.gpu {
            (args.gpu_trajectories, options)
        } else {
            let cpu_only = BenchOptions {
                precisions: Vec::new(),
                ..options
            };
            (args.trajectories, cpu_only)
        };
        let starts = |n| random_starts(n, args.seed, 0..count.max(1) as u64);
        if let [n] = args.n[..] {
            let system = System::new(n, args.sizes)?;
            println!("{}", bench(&system, &scene.protocol, &starts(n), &options)?);
        } else {
            let table = scaling(
                &args.n,
                args.sizes,
                &scene.protocol,
                &options,
                &starts,
                &|n| eprintln!("timing N = {n} ..."),
            )?;
            println!("{table}");
        }
        return Ok(());
    }
    if args.ablation {
        let initial = sample_pixels(&scene, args.trajectories);
        let table = ablation(
            &scene.system,
            &scene.protocol,
            &initial,
            args.threads,
            args.slots.max(1),
        )?;
        print!("{table}");
        return Ok(());
    }
    if !args.gpu {
        // The scalar engine and every SIMD lane kind on the same pixels.
        let initial = sample_pixels(&scene, args.trajectories);
        let cpu_only = BenchOptions {
            precisions: Vec::new(),
            ..options
        };
        println!(
            "{}",
            bench(&scene.system, &scene.protocol, &initial, &cpu_only)?
        );
        return Ok(());
    }
    let initial = tiled_pixels(&scene, args.gpu_trajectories.max(1));
    let report = bench(&scene.system, &scene.protocol, &initial, &options)?;
    println!("protocol: {}", scene.protocol.describe());
    println!("{report}");
    Ok(())
}
