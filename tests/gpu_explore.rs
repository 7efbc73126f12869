use basins::engine::Batch;
use basins::engine::cpu::CpuEngine;
use basins::gpu::testing::{run_quiet, test_context};
use basins::gpu::{DeviceRequest, GpuEngine, GpuOptions, Precision};
use basins::model::{Preset, Protocol, Sizes, System};
use std::sync::Arc;

#[test]
#[ignore]
fn explore_f32() {
    let Some(ctx) = test_context(DeviceRequest { require_f64: true }) else {
        return;
    };
    let ctx = Arc::new(ctx);
    let system = System::new(3, Sizes::Mono).unwrap();
    let base = Preset::Preview.protocol();
    let mut initial = Vec::new();
    let w = 6;
    let h = 4;
    for r in 0..h {
        for c in 0..w {
            initial.extend_from_slice(&[
                (c as f64 + 0.5) / w as f64,
                1.0 - (r as f64 + 0.5) / h as f64,
                0.2,
                0.6,
                0.45,
                0.85,
            ]);
        }
    }
    let batch = Batch {
        system: &system,
        protocol: &base,
        initial: &initial,
    };
    let cpu = run_quiet(&CpuEngine::default(), &batch);
    let kt: Vec<f64> = std::env::var("KT")
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let vt: Vec<f64> = std::env::var("VT")
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    for &k_tol in &kt {
        for &v_tol in &vt {
            let protocol = Protocol {
                k_tol,
                v_tol,
                ..base
            };
            let batch = Batch {
                system: &system,
                protocol: &protocol,
                initial: &initial,
            };
            let gpu = GpuEngine::with_context(
                ctx.clone(),
                GpuOptions {
                    precision: Precision::F32,
                    ..Default::default()
                },
            )
            .unwrap();
            let t = std::time::Instant::now();
            let res = run_quiet(&gpu, &batch);
            let mut jam = 0;
            let mut close = 0;
            let mut md = 0u64;
            let mut dmax: f64 = 0.0;
            for (c, g) in cpu.iter().zip(&res) {
                let c = c.as_ref().unwrap();
                let g = g.as_ref().unwrap();
                md += g.md_steps;
                if g.status == basins::model::Status::Jammed {
                    jam += 1;
                }
                let d = c
                    .positions
                    .iter()
                    .zip(&g.positions)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if d < 1e-4 {
                    close += 1;
                    dmax = dmax.max(d);
                }
            }
            eprintln!(
                "k_tol {k_tol:e} v_tol {v_tol:e}: jammed {jam}/{} close(1e-4) {close} max d among close {dmax:e} md/traj {:e} time {:?}",
                res.len(),
                md as f64 / res.len() as f64,
                t.elapsed()
            );
        }
    }
}
