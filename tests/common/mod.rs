//! Test support shared by every test binary (`mod common;`): one GPU
//! context policy, quiet batch runs.
#![allow(dead_code)] // each test binary uses a part

pub mod golden;

use std::sync::atomic::AtomicBool;

use basins::engine::{Batch, Control, Engine};
use basins::gpu::{DeviceRequest, GpuContext};
use basins::model::RunResult;

/// Environment variable that turns "no GPU adapter" into a test failure (CI).
pub const REQUIRE_GPU_ENV: &str = "BASINS_REQUIRE_GPU";

/// A fresh device for one test, or `None` (with a loud note) when no adapter
/// is found and `BASINS_REQUIRE_GPU=1` is not set.
///
/// # Panics
/// When no adapter is found and `BASINS_REQUIRE_GPU=1`: CI must not pass
/// silently without a device.
pub fn test_context(request: DeviceRequest) -> Option<GpuContext> {
    match GpuContext::new(request) {
        Ok(ctx) => {
            eprintln!("GPU test device: {}", ctx.describe());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var(REQUIRE_GPU_ENV).as_deref() == Ok("1") {
                panic!("{REQUIRE_GPU_ENV}=1 but no usable GPU adapter: {e}");
            }
            eprintln!(
                "\n*** skipped: no GPU adapter ({e}); set {REQUIRE_GPU_ENV}=1 to fail instead ***\n"
            );
            None
        }
    }
}

/// Run a batch on any engine with no progress output and no cancellation.
pub fn run_quiet(engine: &dyn Engine, batch: &Batch) -> Vec<Option<RunResult>> {
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    engine.run(batch, &control).expect("the engine runs")
}
