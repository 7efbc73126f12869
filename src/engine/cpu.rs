//! The CPU reference engine: one [`Finder`] per trajectory, rayon across them.
//!
//! Deterministic: every trajectory is computed by one thread in a fixed order
//! of operations, so the results are bit-identical whatever the thread count.

use rayon::prelude::*;

use super::{Batch, Control, Engine};
use crate::model::RunResult;
use crate::model::finder::{Finder, FinderOptions};

#[derive(Clone, Debug, Default)]
pub struct CpuEngine {
    pub options: FinderOptions,
    /// Threads to use; `None` for rayon's global pool.
    pub threads: Option<usize>,
}

/// MD steps between cancellation checks of one trajectory.
const CANCEL_CHECK_STEPS: u64 = 1 << 22;

impl CpuEngine {
    fn run_all(&self, batch: &Batch, control: &Control) -> Vec<Option<RunResult>> {
        (0..batch.len())
            .into_par_iter()
            .map(|k| {
                let mut finder = Finder::with_options(
                    batch.system,
                    batch.protocol,
                    batch.initial_of(k),
                    self.options,
                );
                while finder.status() == crate::model::Status::Running {
                    if control.cancelled() {
                        return None;
                    }
                    finder.advance(CANCEL_CHECK_STEPS);
                }
                let result = crate::model::saddle::resolve(
                    batch.system,
                    batch.protocol,
                    self.options,
                    batch.initial_of(k),
                    finder.result(),
                );
                (control.progress)(1);
                Some(result)
            })
            .collect()
    }
}

impl Engine for CpuEngine {
    fn describe(&self) -> String {
        let threads = self.threads.unwrap_or_else(rayon::current_num_threads);
        format!("cpu (rayon, {threads} threads, f64)")
    }

    fn run(&self, batch: &Batch, control: &Control) -> crate::Result<Vec<Option<RunResult>>> {
        match self.threads {
            Some(t) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| {
                        crate::BasinsError::invalid(format!("cannot start {t} CPU threads: {e}"))
                    })?;
                Ok(pool.install(|| self.run_all(batch, control)))
            }
            None => Ok(self.run_all(batch, control)),
        }
    }
}
