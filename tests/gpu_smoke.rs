use basins::engine::Batch;
use basins::engine::cpu::CpuEngine;
use basins::gpu::testing::{run_quiet, test_context};
use basins::gpu::{DeviceRequest, GpuEngine, GpuOptions, Precision};
use basins::model::{Preset, Sizes, System};
use std::sync::Arc;

#[test]
fn smoke() {
    let Some(ctx) = test_context(DeviceRequest { require_f64: true }) else {
        return;
    };
    let ctx = Arc::new(ctx);
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Preset::Preview.protocol();
    let initial = vec![
        0.7, 0.3, 0.2, 0.6, 0.45, 0.85, 0.2, 0.6, 0.2, 0.6, 0.45, 0.85, 0.0, 0.0, 0.2, 0.6, 0.45,
        0.85,
    ];
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let t = std::time::Instant::now();
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    eprintln!("cpu {:?}", t.elapsed());
    for precision in [Precision::F64, Precision::F32] {
        let gpu = GpuEngine::with_context(
            ctx.clone(),
            GpuOptions {
                precision,
                ..Default::default()
            },
        )
        .unwrap();
        let t = std::time::Instant::now();
        let res = gpu
            .try_run(
                &batch,
                &basins::engine::Control {
                    progress: &|_| {},
                    cancel: &std::sync::atomic::AtomicBool::new(false),
                },
            )
            .unwrap();
        eprintln!("{precision} {:?} {:?}", t.elapsed(), gpu.last_stats());
        for (c, g) in cpu.iter().zip(&res) {
            let c = c.as_ref().unwrap();
            let g = g.as_ref().unwrap();
            let d = c
                .positions
                .iter()
                .zip(&g.positions)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "cpu {} md {} comp {} phi {} v {:e} | gpu {} md {} comp {} phi {} v {:e} | dx {d:e}",
                c.status,
                c.md_steps,
                c.compression_steps,
                c.phi,
                c.v_per_n,
                g.status,
                g.md_steps,
                g.compression_steps,
                g.phi,
                g.v_per_n
            );
        }
    }
}
