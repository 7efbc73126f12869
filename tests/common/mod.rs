//! Test support shared by every test binary (`mod common;`): one GPU
//! context policy, quiet batch runs, named test protocols, the paper's
//! slice, one CPU-vs-GPU parity assertion, and the test-only helpers that
//! used to sit in the library.
#![allow(dead_code)] // each test binary uses a part

pub mod fuzz;
pub mod golden;
pub mod parity;
pub mod protocols;
pub mod recording;
pub mod slice;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use basins::engine::{Batch, Control, Engine};
use basins::gpu::{DeviceRequest, GpuContext, GpuEngine, GpuOptions};
use basins::model::RunResult;

/// Environment variable that turns "no GPU adapter" into a test failure (CI).
pub const REQUIRE_GPU_ENV: &str = "BASINS_REQUIRE_GPU";

/// Whether `BASINS_REQUIRE_GPU=1`: a test that needs a device (or a display)
/// and finds none must fail instead of skipping.
pub fn gpu_required() -> bool {
    std::env::var(REQUIRE_GPU_ENV).as_deref() == Ok("1")
}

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
            if gpu_required() {
                panic!("{REQUIRE_GPU_ENV}=1 but no usable GPU adapter: {e}");
            }
            eprintln!(
                "\n*** skipped: no GPU adapter ({e}); set {REQUIRE_GPU_ENV}=1 to fail instead ***\n"
            );
            None
        }
    }
}

/// [`test_context`] for the finder kernels: f64 required, shareable by
/// several engines.
pub fn f64_context() -> Option<Arc<GpuContext>> {
    test_context(DeviceRequest { require_f64: true }).map(Arc::new)
}

/// A finder engine on the test device.
pub fn gpu_engine(ctx: &Arc<GpuContext>, options: GpuOptions) -> GpuEngine {
    GpuEngine::with_context(Arc::clone(ctx), options).expect("engine on the test device")
}

/// Call `f` with a control that reports no progress and never cancels.
pub fn with_quiet_control<R>(f: impl FnOnce(&Control) -> R) -> R {
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    f(&control)
}

/// Run a batch on any engine with no progress output and no cancellation.
pub fn run_quiet(engine: &dyn Engine, batch: &Batch) -> Vec<Option<RunResult>> {
    with_quiet_control(|control| engine.run(batch, control)).expect("the engine runs")
}

/// Relabel a configuration: disk `i` of the result sits where disk `perm[i]`
/// was (moved here from `basins::model::symmetry`: only tests used it).
pub fn relabel(positions: &[f64], perm: &[usize]) -> Vec<f64> {
    perm.iter()
        .flat_map(|&j| [positions[2 * j], positions[2 * j + 1]])
        .collect()
}
