//! `gpu::bench::bench`: a small run that checks the report (in every test
//! run), and the large benchmark of `scripts/gpu-check.sh` (ignored; run with
//! `--ignored`, sized by environment variables).

use basins::gpu::Precision;
use basins::gpu::bench::{BenchOptions, bench};
use basins::gpu::testing::{REQUIRE_GPU_ENV, test_context};
use basins::model::{Preset, Protocol, Sizes, System};

/// The paper's slice on a `side x side` grid: disk 0 free, disks 1 and 2 at
/// (0.2, 0.6) and (0.45, 0.85); pixel centres, row 0 at the top.
fn paper_slice(side: usize) -> Vec<f64> {
    let mut initial = Vec::with_capacity(6 * side * side);
    for row in 0..side {
        for col in 0..side {
            let x = (col as f64 + 0.5) / side as f64;
            let y = 1.0 - (row as f64 + 0.5) / side as f64;
            initial.extend_from_slice(&[x, y, 0.2, 0.6, 0.45, 0.85]);
        }
    }
    initial
}

#[test]
fn bench_reports_cpu_and_both_precisions() {
    if test_context(Default::default()).is_none() {
        return;
    }
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Protocol {
        dphi: 1e-2,
        k_tol: 1e-16,
        v_tol: 1e-12,
        ..Protocol::default()
    };
    let initial = paper_slice(3);
    let report = bench(&system, &protocol, &initial, &BenchOptions::default()).expect("bench");
    eprintln!("{report}");
    let cpu = report.cpu.as_ref().expect("a CPU row");
    assert_eq!(cpu.throughput.trajectories, 9);
    assert!(report.adapter.is_some());
    let precisions: Vec<bool> = report
        .gpu
        .iter()
        .map(|t| t.throughput.engine.contains("f64"))
        .collect();
    assert_eq!(report.gpu.len() + report.notes.len(), 2, "{report}");
    if precisions.first() == Some(&true) {
        let f64_row = &report.gpu[0];
        assert_eq!(f64_row.agree_with_cpu, Some((9, 9)), "{report}");
        assert_eq!(
            f64_row.throughput.md_steps, cpu.throughput.md_steps,
            "{report}"
        );
        assert!(f64_row.vs_cpu_trajectories.unwrap() > 0.0);
    }
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `BASINS_BENCH_SIDE` (grid side, default 256: 65,536 trajectories),
/// `BASINS_BENCH_CPU` (CPU subset, default 512), `BASINS_BENCH_PRESET`
/// (preview, fast or reference; default preview), `BASINS_BENCH_PRECISION`
/// (f64, f32 or both; default both).
#[test]
#[ignore]
fn bench_large() {
    if test_context(Default::default()).is_none() {
        assert_ne!(std::env::var(REQUIRE_GPU_ENV).as_deref(), Ok("1"));
        return;
    }
    let side = env_usize("BASINS_BENCH_SIDE", 256);
    let preset = match std::env::var("BASINS_BENCH_PRESET").as_deref() {
        Ok("fast") => Preset::Fast,
        Ok("reference") => Preset::Reference,
        _ => Preset::Preview,
    };
    let precisions = match std::env::var("BASINS_BENCH_PRECISION").as_deref() {
        Ok("f64") => vec![Precision::F64],
        Ok("f32") => vec![Precision::F32],
        _ => vec![Precision::F64, Precision::F32],
    };
    let system = System::new(3, Sizes::Mono).unwrap();
    let initial = paper_slice(side);
    let options = BenchOptions {
        cpu_trajectories: Some(env_usize("BASINS_BENCH_CPU", 512)),
        precisions,
        ..BenchOptions::default()
    };
    let report = bench(&system, &preset.protocol(), &initial, &options).expect("bench");
    println!("{report}");
    if let Ok(path) = std::env::var("BASINS_BENCH_JSON") {
        std::fs::write(&path, serde_json::to_string_pretty(&report).unwrap())
            .expect("write bench JSON");
    }
    for t in &report.gpu {
        assert_eq!(t.throughput.trajectories, side * side, "{report}");
    }
}
