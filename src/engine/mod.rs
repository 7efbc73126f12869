//! Batches of packing-finder trajectories, with progress and cancellation:
//! the [`Engine`] trait every backend implements, and the CPU reference
//! engine. Choosing between engines is [`crate::backend`]'s job.

pub mod cpu;
pub use crate::model::lanes;
pub mod simd;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::model::{Precision, Protocol, RunResult, System};

/// A batch of initial conditions, `2N` coordinates each, flattened.
#[derive(Clone, Debug)]
pub struct Batch<'a> {
    pub system: &'a System,
    pub protocol: &'a Protocol,
    pub initial: &'a [f64],
}

impl Batch<'_> {
    pub fn len(&self) -> usize {
        self.initial.len() / (2 * self.system.n())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn initial_of(&self, k: usize) -> &[f64] {
        let w = 2 * self.system.n();
        &self.initial[k * w..(k + 1) * w]
    }
}

/// Progress reports and cancellation shared between an engine and its caller.
pub struct Control<'a> {
    /// Called with the number of trajectories just finished.
    pub progress: &'a (dyn Fn(usize) + Sync),
    /// Set to stop early; unfinished trajectories come back as `None`.
    pub cancel: &'a AtomicBool,
}

impl Control<'_> {
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// An engine that runs batches; results come back in batch order.
pub trait Engine {
    /// A name for reports ("cpu (rayon, 2 threads, f64, avx f64x4)", the adapter's name).
    fn describe(&self) -> String;
    /// The precision it computes in: what a round-off nudge and "the same
    /// final configuration" mean on it ([`crate::model::nudge`]).
    fn precision(&self) -> Precision {
        Precision::F64
    }
    /// Run a batch; `None` marks a trajectory left unfinished by a cancel. An
    /// engine that cannot run (a lost device, a refused pipeline) says so here.
    fn run(&self, batch: &Batch, control: &Control) -> crate::Result<Vec<Option<RunResult>>>;
}
