//! An engine that records what it is asked to run (moved here from
//! `basins::explore::session`: only tests used it).

use std::sync::{Arc, Mutex};

use basins::engine::{Batch, Control, Engine};
use basins::model::{Protocol, RunResult};

/// An engine that records every batch it is given, then runs it on `inner`:
/// lets tests assert what the explorer asked for.
pub struct RecordingEngine {
    pub inner: Box<dyn Engine + Send>,
    pub log: Arc<Mutex<Vec<RecordedBatch>>>,
}

/// One batch seen by a [`RecordingEngine`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedBatch {
    pub protocol: Protocol,
    pub n: usize,
    pub initial: Vec<f64>,
}

impl Engine for RecordingEngine {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn precision(&self) -> basins::model::Precision {
        self.inner.precision()
    }
    fn run(&self, batch: &Batch, control: &Control) -> basins::Result<Vec<Option<RunResult>>> {
        if let Ok(mut log) = self.log.lock() {
            log.push(RecordedBatch {
                protocol: *batch.protocol,
                n: batch.system.n(),
                initial: batch.initial.to_vec(),
            });
        }
        self.inner.run(batch, control)
    }
}
