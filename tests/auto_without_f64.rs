//! `--backend auto` on an adapter without `SHADER_F64`. Here lavapipe
//! stands in for a laptop GPU (`BASINS_GPU_WITHOUT_F64` hides its f64). It
//! is a software adapter, so the rule sends `auto` to the CPU engine without
//! measuring (as it does for SwiftShader in a browser); the measurement a
//! hardware adapter without f64 gets is run here directly: both engines on
//! the calibration batch, and the faster chosen, saying which and why. Its
//! own test binary: the variable is process-wide.

use basins::backend::{
    AdapterFacts, BackendChoice, EngineRequest, Route, calibrate, cpu_engine, select,
};
use basins::gpu::{DeviceRequest, GpuEngine, GpuOptions};
use basins::model::Precision;
use std::sync::Arc;

mod common;

#[test]
fn auto_without_f64_on_a_software_adapter_takes_the_cpu_and_the_measurement_picks_the_faster() {
    // SAFETY: the only test of this binary, set before any thread reads it.
    unsafe { std::env::set_var("BASINS_GPU_WITHOUT_F64", "1") };
    // Any adapter (BASINS_REQUIRE_GPU=1 makes none a failure).
    let Some(ctx) = common::test_context(DeviceRequest::default()) else {
        return;
    };
    assert!(!ctx.has_f64(), "BASINS_GPU_WITHOUT_F64 hides f64");
    let facts = AdapterFacts::of(&ctx);
    let refusal = select(&EngineRequest {
        backend: BackendChoice::Gpu,
        precision: Precision::F64,
        ..Default::default()
    })
    .err()
    .expect("f64 must be refused without SHADER_F64");
    assert!(refusal.to_string().contains("SHADER_F64"), "{refusal}");

    let chosen = select(&EngineRequest {
        backend: BackendChoice::Auto,
        precision: Precision::F64,
        ..Default::default()
    })
    .expect("auto always finds an engine");
    let note = chosen.note.clone().expect("auto says why");
    if facts.software {
        assert!(note.contains("software"), "{note}");
        assert!(chosen.gpu.is_none() && chosen.engine.describe().starts_with("cpu"));
    } else {
        assert!(note.contains("no SHADER_F64"), "{note}");
    }

    // The measurement itself, as a hardware adapter without f64 gets it.
    let f32_engine = GpuEngine::with_context(
        Arc::new(ctx),
        GpuOptions {
            precision: Precision::F32,
            ..Default::default()
        },
    )
    .expect("the f32 engine runs without SHADER_F64");
    let rates = calibrate(&f32_engine, &cpu_engine(None)).expect("both engines run");
    assert!(rates.gpu_per_s > 0.0 && rates.cpu_per_s > 0.0, "{rates:?}");
    match rates.route(&facts.describe) {
        Route::Gpu { precision, note } => {
            assert!(rates.gpu_per_s > rates.cpu_per_s, "{rates:?}");
            assert_eq!(precision, Precision::F32);
            let note = note.expect("says why");
            assert!(note.contains("no SHADER_F64") && note.contains(&rates.describe()));
        }
        Route::Cpu { note } => {
            assert!(rates.cpu_per_s >= rates.gpu_per_s, "{rates:?}");
            let note = note.expect("says why");
            assert!(
                note.contains("slower than the CPU engine") && note.contains(&rates.describe())
            );
        }
        other => panic!("a measurement decides, not {other:?}"),
    }
}
