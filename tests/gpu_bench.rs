//! `gpu::bench::bench`: small runs that check the report. The large
//! benchmark of `scripts/gpu-check.sh` is `benches/gpu_large.rs`.

mod common;

use basins::gpu::KernelLayout;
use basins::model::Precision;
use basins::model::{Protocol, Sizes, System};
use basins::study::bench::{BenchOptions, bench};
use common::protocols::coarse;
use common::slice::paper_slice;
use common::test_context;

#[test]
fn bench_reports_cpu_and_both_precisions_in_both_layouts() {
    if test_context(Default::default()).is_none() {
        return;
    }
    let system = System::new(3, Sizes::Mono).unwrap();
    // `coarse` without its relaxation cap (the default's).
    let protocol = Protocol {
        max_relax_steps: Protocol::reference().max_relax_steps,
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

/// `basins bench --n 8,16`: one table over N, the SIMD lanes bitwise the
/// scalar engine where they run (N <= 15; portable lanes run on any CPU) and
/// the wide kernel within f64's tolerance of it with the same MD steps.
#[test]
fn scaling_table_has_every_engine_at_every_n() {
    use basins::model::sampling::random_starts;
    use basins::study::bench::scaling;
    use common::protocols::bounded;
    if test_context(Default::default()).is_none() {
        return;
    }
    let options = BenchOptions {
        precisions: vec![Precision::F64],
        layouts: vec![KernelLayout::Workgroup],
        ..BenchOptions::default()
    };
    let table = scaling(
        &[8, 16],
        Sizes::Bi,
        &bounded(),
        &options,
        &|n| random_starts(n, 1, 0..2),
        &|_| {},
    )
    .expect("scaling");
    let text = table.to_string();
    eprintln!("{text}");
    assert_eq!(table.rows.len(), 2);
    for row in &table.rows {
        let cpu = row.bench.cpu.as_ref().expect("a scalar row");
        assert_eq!(cpu.throughput.trajectories, 2, "{text}");
        // A trajectory per lane up to N = 15, one trajectory's listed pairs
        // in the lanes from 16: bitwise the scalar engine either way.
        assert!(!row.bench.simd.is_empty(), "{text}");
        for simd in &row.bench.simd {
            assert_eq!(simd.agree_with_cpu, Some((2, 2)), "{text}");
            assert_eq!(
                simd.throughput.engine.contains("listed pairs in lanes"),
                row.n >= 16,
                "{text}"
            );
        }
        // From N = 16 the reference runs on its neighbour list; the pair
        // loop beside it must be bitwise the same.
        assert_eq!(row.bench.pair_loop.is_some(), row.n >= 16, "{text}");
        if let Some(pair_loop) = &row.bench.pair_loop {
            assert_eq!(pair_loop.agree_with_cpu, Some((2, 2)), "{text}");
            assert_eq!(
                pair_loop.throughput.md_steps, cpu.throughput.md_steps,
                "{text}"
            );
        }
        let wide = row.bench.gpu.first().expect("a wide-kernel row");
        assert_eq!(wide.agree_with_cpu, Some((2, 2)), "{text}");
        assert_eq!(wide.throughput.md_steps, cpu.throughput.md_steps, "{text}");
        assert!(text.contains(&format!("{:>4} {}", row.n, cpu.throughput.engine)));
    }
}
