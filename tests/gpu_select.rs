//! How `--backend` picks an engine when an adapter exists (CI: lavapipe):
//! the one rule of `basins::backend`, which the CLI and the explorer share.

mod common;

use basins::backend::{BackendChoice, EngineRequest, select};
use basins::model::Precision;
use common::test_context;

fn request(backend: BackendChoice, precision: Precision) -> EngineRequest {
    EngineRequest {
        backend,
        precision,
        ..Default::default()
    }
}

#[test]
fn gpu_is_taken_literally_and_auto_skips_software_adapters() {
    let Some(ctx) = test_context(Default::default()) else {
        return;
    };
    let gpu = select(&request(BackendChoice::Gpu, Precision::F64)).unwrap();
    assert!(
        gpu.engine.describe().starts_with("gpu ("),
        "{}",
        gpu.engine.describe()
    );
    assert!(gpu.gpu.is_some() && gpu.note.is_none());
    let auto = select(&request(BackendChoice::Auto, Precision::F64)).unwrap();
    if ctx.is_cpu() {
        // A software rasteriser is slower than the CPU engine: auto says so and uses the CPU.
        assert!(
            auto.engine.describe().starts_with("cpu ("),
            "{}",
            auto.engine.describe()
        );
        assert!(auto.note.as_deref().unwrap_or("").contains("software"));
        assert!(auto.gpu.is_none());
    } else {
        assert!(auto.gpu.is_some());
    }
    let e = select(&request(BackendChoice::Cpu, Precision::F32))
        .err()
        .expect("the CPU engine has no f32");
    assert!(e.to_string().contains("f64 only"), "{e}");
}

/// f32 exists only on the GPU engine, so `auto` with f32 takes the GPU even
/// on a software adapter (it used to fall back to the CPU engine in f64).
#[test]
fn auto_with_f32_takes_the_gpu() {
    let Some(_ctx) = test_context(Default::default()) else {
        return;
    };
    let auto = select(&request(BackendChoice::Auto, Precision::F32)).unwrap();
    assert!(auto.gpu.is_some(), "{}", auto.engine.describe());
    assert!(
        auto.engine.describe().contains("f32"),
        "{}",
        auto.engine.describe()
    );
}
