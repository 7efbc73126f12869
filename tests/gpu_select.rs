//! How `--backend` picks an engine when an adapter exists (CI: lavapipe).

use basins::engine::{BackendChoice, select};
use basins::gpu::Precision;
use basins::gpu::testing::test_context;

#[test]
fn gpu_is_taken_literally_and_auto_skips_software_adapters() {
    let Some(ctx) = test_context(Default::default()) else {
        return;
    };
    let gpu = select(BackendChoice::Gpu, None, Precision::F64).unwrap();
    assert!(
        gpu.engine.describe().starts_with("gpu ("),
        "{}",
        gpu.engine.describe()
    );
    assert!(gpu.gpu.is_some() && gpu.note.is_none());
    let auto = select(BackendChoice::Auto, None, Precision::F64).unwrap();
    if ctx.is_cpu() {
        // A software rasteriser is slower than the CPU engine: auto says so and uses the CPU.
        assert!(
            auto.engine.describe().starts_with("cpu ("),
            "{}",
            auto.engine.describe()
        );
        assert!(auto.note.as_deref().unwrap_or("").contains("software"));
    } else {
        assert!(auto.gpu.is_some());
    }
    let e = select(BackendChoice::Cpu, None, Precision::F32)
        .err()
        .expect("the CPU engine has no f32");
    assert!(e.to_string().contains("f64 only"), "{e}");
}
