//! `--backend auto` on an adapter without `SHADER_F64`: it times the GPU
//! f32 engine against the CPU engine and takes the faster, saying which and
//! why. Here lavapipe stands in for a laptop GPU (`BASINS_GPU_WITHOUT_F64`
//! hides its f64), and its f32 kernels run on the same two cores as the CPU
//! engine, so the CPU must win by the measurement, not by a rule about
//! software adapters. Its own test binary: the variable is process-wide.

use basins::backend::{BackendChoice, EngineRequest, select};
use basins::gpu::DeviceRequest;
use basins::model::Precision;

mod common;

#[test]
fn auto_without_f64_measures_both_engines_and_takes_the_faster() {
    // SAFETY: the only test of this binary, set before any thread reads it.
    unsafe { std::env::set_var("BASINS_GPU_WITHOUT_F64", "1") };
    // Any adapter (BASINS_REQUIRE_GPU=1 makes none a failure).
    let Some(ctx) = common::test_context(DeviceRequest::default()) else {
        return;
    };
    assert!(!ctx.has_f64(), "BASINS_GPU_WITHOUT_F64 hides f64");
    drop(ctx);
    let f32_gpu = select(&EngineRequest {
        backend: BackendChoice::Gpu,
        precision: Precision::F64,
        ..Default::default()
    });
    let refusal = f32_gpu
        .err()
        .expect("f64 must be refused without SHADER_F64");
    assert!(refusal.to_string().contains("SHADER_F64"), "{refusal}");
    let chosen = select(&EngineRequest {
        backend: BackendChoice::Auto,
        precision: Precision::F64,
        ..Default::default()
    })
    .expect("auto always finds an engine");
    let note = chosen.note.expect("auto says why");
    eprintln!("{note}");
    assert!(note.contains("no SHADER_F64"), "{note}");
    let rate = |label: &str| -> f64 {
        let at = note
            .find(label)
            .unwrap_or_else(|| panic!("{label} in {note}"));
        note[at + label.len()..]
            .split_whitespace()
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("a rate after {label} in {note}"))
    };
    let (gpu, cpu) = (rate("GPU f32 + f64 finish "), rate(", CPU engine "));
    assert!(gpu > 0.0 && cpu > 0.0, "{note}");
    // Whichever was measured faster is the one chosen.
    let took_cpu = chosen.engine.describe().starts_with("cpu");
    assert_eq!(
        took_cpu,
        cpu >= gpu,
        "{note}: took {}",
        chosen.engine.describe()
    );
    assert_eq!(chosen.gpu.is_none(), took_cpu);
}
