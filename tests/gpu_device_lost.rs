//! A GPU device lost mid-run (driver reset, GPU removed) ends the run with
//! an error that names it; no panic, no results read from a dead device.

mod common;

use std::sync::Arc;

use basins::engine::{Batch, Control, Engine};
use basins::gpu::{GpuEngine, GpuOptions};
use basins::model::{Preset, Sizes, System};
use common::test_context;

#[test]
fn a_lost_device_is_an_error_naming_it() {
    let Some(ctx) = test_context(Default::default()) else {
        return;
    };
    let ctx = Arc::new(ctx);
    let engine = GpuEngine::with_context(Arc::clone(&ctx), GpuOptions::default())
        .expect("an engine on the test device");
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Preset::Preview.protocol();
    let initial = basins::model::sampling::random_starts(3, 1, 0..2);
    // What a driver reset does to a device, done on purpose.
    ctx.device.destroy();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let batch = Batch {
        system: &system,
        protocol: &protocol,
        initial: &initial,
    };
    let err = engine
        .run(&batch, &control)
        .expect_err("a run on a destroyed device must fail");
    let msg = err.to_string();
    assert!(msg.starts_with("GPU:"), "{msg}");
    assert!(
        msg.contains("lost") || msg.contains("invalid") || msg.contains("destroyed"),
        "{msg}"
    );
}
