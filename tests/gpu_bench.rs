//! `gpu::bench::bench`: a small run that checks the report (in every test
//! run), and the large benchmark of `scripts/gpu-check.sh` (ignored; run with
//! `--ignored`, sized by environment variables).

mod common;

use basins::gpu::KernelLayout;
use basins::model::Precision;
use basins::model::sampling::random_starts;
use basins::model::{Preset, Protocol, Sizes, System};
use basins::study::bench::{BenchOptions, bench};
use common::protocols::{bounded, coarse};
use common::slice::paper_slice;
use common::{gpu_required, test_context};

#[test]
fn bench_reports_cpu_and_both_precisions_in_both_layouts() {
    if test_context(Default::default()).is_none() {
        return;
    }
    let system = System::new(3, Sizes::Mono).unwrap();
    // `coarse` without its relaxation cap (the default's).
    let protocol = Protocol {
        max_relax_steps: Protocol::default().max_relax_steps,
        ..coarse()
    };
    let initial = paper_slice(3, 3);
    let thread = BenchOptions {
        layouts: vec![KernelLayout::Thread],
        ..BenchOptions::default()
    };
    let report = bench(&system, &protocol, &initial, &thread).expect("bench");
    eprintln!("{report}");
    let cpu = report.cpu.as_ref().expect("a CPU row");
    assert_eq!(cpu.throughput.trajectories, 9);
    assert!(report.adapter.is_some());
    assert_eq!(report.gpu.len() + report.notes.len(), 2, "{report}");
    if let Some(f64_row) = report
        .gpu
        .first()
        .filter(|t| t.throughput.engine.contains("f64"))
    {
        assert_eq!(f64_row.agree_with_cpu, Some((9, 9)), "{report}");
        assert_eq!(
            f64_row.throughput.md_steps, cpu.throughput.md_steps,
            "{report}"
        );
        assert!(f64_row.vs_cpu_trajectories.unwrap() > 0.0);
    }
    // The workgroup layout on one pixel only: on lavapipe it runs N = 3
    // ~50x slower than the thread layout (32 invocations for 3 disks).
    let wide = BenchOptions {
        precisions: vec![Precision::F64],
        layouts: vec![KernelLayout::Workgroup],
        ..BenchOptions::default()
    };
    let report = bench(&system, &protocol, &initial[..6], &wide).expect("bench");
    eprintln!("{report}");
    let cpu = report.cpu.as_ref().expect("a CPU row");
    let row = report.gpu.first().expect("a workgroup-layout row");
    assert!(
        row.throughput.engine.contains("workgroup layout"),
        "{report}"
    );
    assert_eq!(row.agree_with_cpu, Some((1, 1)), "{report}");
    assert_eq!(row.throughput.md_steps, cpu.throughput.md_steps, "{report}");
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `BASINS_BENCH_SIDE` (grid side, default 256: 65,536 trajectories),
/// `BASINS_BENCH_CPU` (CPU subset, default 512), `BASINS_BENCH_PRESET`
/// (preview, fast, reference or bounded; default preview), `BASINS_BENCH_MAX_RELAX`
/// (overrides the preset's relaxation cap), `BASINS_BENCH_PRECISION`
/// (f64, f32 or both; default both), `BASINS_BENCH_LAYOUT` (thread,
/// workgroup or both; default both), `BASINS_BENCH_N` (unset: the paper's
/// N = 3 slice; set: that many bidisperse disks from `side x side` uniform
/// random starts, e.g. 100 with side 16 and a bounded preset).
#[test]
#[ignore]
fn bench_large() {
    if test_context(Default::default()).is_none() {
        assert!(!gpu_required());
        return;
    }
    let side = env_usize("BASINS_BENCH_SIDE", 256);
    let mut protocol = match std::env::var("BASINS_BENCH_PRESET").as_deref() {
        Ok("fast") => Preset::Fast.protocol(),
        Ok("reference") => Preset::Reference.protocol(),
        // Large-N rates in seconds, not physics (the N = 100 protocol of
        // tests/gpu_wide.rs).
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
            System::new(n, Sizes::Bi).unwrap(),
            random_starts(n, 1, 0..(side * side) as u64),
        ),
        None => (
            System::new(3, Sizes::Mono).unwrap(),
            paper_slice(side as u32, side as u32),
        ),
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
    let report = bench(&system, &protocol, &initial, &options).expect("bench");
    println!("{report}");
    if let Ok(path) = std::env::var("BASINS_BENCH_JSON") {
        std::fs::write(&path, serde_json::to_string_pretty(&report).unwrap())
            .expect("write bench JSON");
    }
    for t in &report.gpu {
        assert_eq!(t.throughput.trajectories, side * side, "{report}");
    }
}
