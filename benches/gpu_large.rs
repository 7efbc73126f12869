//! The large GPU benchmark of `scripts/gpu-check.sh`: CPU against GPU f64
//! and f32, in the thread and the workgroup layout, on many trajectories.
//! `cargo bench --bench gpu_large`, sized by environment variables:
//! `BASINS_BENCH_SIDE` (grid side, default 256: 65,536 trajectories),
//! `BASINS_BENCH_CPU` (CPU subset, default 512), `BASINS_BENCH_PRESET`
//! (preview, fast, reference or bounded; default preview),
//! `BASINS_BENCH_MAX_RELAX` (overrides the preset's relaxation cap),
//! `BASINS_BENCH_PRECISION` (f64, f32 or both; default both),
//! `BASINS_BENCH_LAYOUT` (thread, workgroup or both; default both),
//! `BASINS_BENCH_N` (unset: the paper's N = 3 slice; set: that many
//! bidisperse disks from `side x side` uniform random starts, e.g. 100 with
//! side 16 and `bounded`), `BASINS_BENCH_JSON` (also write the report).

use basins::gpu::KernelLayout;
use basins::model::sampling::random_starts;
use basins::model::{Precision, Preset, Sizes, System};
use basins::scene::Scene;
use basins::study::bench::{BenchOptions, bench};

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

// The named test protocols, one definition: `bounded` is the N = 100
// protocol of tests/gpu_wide.rs (large-N rates in seconds, not physics).
#[path = "../tests/common/protocols.rs"]
#[allow(dead_code)] // the benchmark uses one of them
mod protocols;
use protocols::bounded;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let side = env_usize("BASINS_BENCH_SIDE", 256);
    let mut protocol = match std::env::var("BASINS_BENCH_PRESET").as_deref() {
        Ok("fast") => Preset::Fast.protocol(),
        Ok("reference") => Preset::Reference.protocol(),
        Ok("bounded") => bounded(),
        _ => Preset::Preview.protocol(),
    };
    let precisions = match std::env::var("BASINS_BENCH_PRECISION").as_deref() {
        Ok("f64") => vec![Precision::F64],
        Ok("f32") => vec![Precision::F32],
        _ => vec![Precision::F64, Precision::F32],
    };
    let layouts = match std::env::var("BASINS_BENCH_LAYOUT").as_deref() {
        Ok("thread") => vec![KernelLayout::Thread],
        Ok("workgroup") => vec![KernelLayout::Workgroup],
        _ => vec![KernelLayout::Thread, KernelLayout::Workgroup],
    };
    let (system, initial) = match std::env::var("BASINS_BENCH_N")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        Some(n) => (
            System::new(n, Sizes::Bi)?,
            random_starts(n, 1, 0..(side * side) as u64),
        ),
        None => {
            let mut scene = Scene::paper();
            scene.slice.width = side as u32;
            scene.slice.height = side as u32;
            (scene.system.clone(), scene.slice.initial_conditions())
        }
    };
    if let Some(cap) = std::env::var("BASINS_BENCH_MAX_RELAX")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        protocol.max_relax_steps = cap;
    }
    let options = BenchOptions {
        cpu_trajectories: Some(env_usize("BASINS_BENCH_CPU", 512)),
        precisions,
        layouts,
        ..BenchOptions::default()
    };
    // No adapter is an error here: a benchmark that cannot run says so.
    let report = bench(&system, &protocol, &initial, &options)?;
    if report.gpu.is_empty() {
        return Err(format!("no GPU adapter ran the benchmark:\n{report}").into());
    }
    println!("{report}");
    if let Ok(path) = std::env::var("BASINS_BENCH_JSON") {
        std::fs::write(&path, serde_json::to_string_pretty(&report)?)?;
    }
    Ok(())
}
