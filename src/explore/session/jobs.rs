//! The session's work in pieces: a [`Chunk`] of pixels (plain data that
//! can cross to a browser's Web Worker) and its [`ChunkDone`], the
//! [`Executor`] that runs chunks, and the native one, [`Worker`]: an
//! engine on a thread, waking the UI through [`Wake`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use serde::{Deserialize, Serialize};
use std::time::Duration;

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::{Precision, Protocol, RunResult, System};
use crate::study::determinacy::{NudgedRuns, Nudging};

/// One chunk of pixels: everything a worker needs to run them. It is plain
/// data (serde) so that it can cross to a browser's Web Worker, which
/// rebuilds the system and the nudging from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chunk {
    pub generation: u64,
    pub system: System,
    pub protocol: Protocol,
    /// Pixel indices (row-major) of the starts, in order.
    pub pixels: Vec<u32>,
    /// `2N` coordinates per pixel, flattened.
    pub initial: Vec<f64>,
    /// Nudged copies per start (the scene's `nudges`).
    pub nudges: usize,
    /// The precision the nudges' round-off floor is scaled to.
    pub precision: Precision,
}

/// What a worker sends back for a chunk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChunkDone {
    pub generation: u64,
    pub pixels: Vec<u32>,
    /// One entry per pixel, or the engine's error as text.
    pub results: Result<Vec<NudgedRuns>, String>,
}

impl Chunk {
    /// Run the chunk on `engine`: the one code path of every executor
    /// (the native worker thread, a browser's Web Worker); an executor
    /// whose engine runs in two halves (the browser's WebGPU, finished in
    /// the workers) runs the same three steps: [`Self::cancelled`] if the
    /// cancel is set, else the engine on [`Self::starts`], then
    /// [`Self::complete`].
    pub fn run(self, engine: &dyn Engine, cancel: &AtomicBool) -> ChunkDone {
        if cancel.load(Ordering::Relaxed) {
            return self.cancelled();
        }
        let progress = |_: usize| {};
        let control = Control {
            progress: &progress,
            cancel,
        };
        let starts = self.starts();
        let batch = Batch {
            system: &self.system,
            protocol: &self.protocol,
            initial: &starts,
        };
        let runs = engine.run(&batch, &control).map_err(|e| e.to_string());
        self.complete(runs)
    }

    fn nudging(&self) -> Nudging {
        Nudging::floor(self.nudges, self.precision)
    }

    /// The batch the engine runs: every pixel's start followed by its
    /// nudged copies.
    pub fn starts(&self) -> Vec<f64> {
        self.nudging().expand(&self.system, &self.initial)
    }

    /// The chunk's answer from the engine's runs of [`Self::starts`]
    /// (a cancelled run is `None`), grouped per pixel.
    pub fn complete(self, runs: Result<Vec<Option<RunResult>>, String>) -> ChunkDone {
        let nudging = self.nudging();
        ChunkDone {
            generation: self.generation,
            pixels: self.pixels,
            results: runs.map(|runs| nudging.group(runs)),
        }
    }

    /// The answer of a chunk cancelled before it ran: every pixel unknown.
    pub fn cancelled(self) -> ChunkDone {
        ChunkDone {
            generation: self.generation,
            results: Ok(vec![None; self.pixels.len()]),
            pixels: self.pixels,
        }
    }
}

/// Where a session's chunks run: [`Worker`] (an engine on a thread) here,
/// a pool of Web Workers in the browser (`web/`). Results may come back in
/// any order; the session drops those of an older generation.
pub trait Executor {
    /// A name for reports: the engine and where it runs.
    fn describe(&self) -> String;
    /// The precision of the engine (what determinacy compares at).
    fn precision(&self) -> Precision;
    /// Chunks it runs at once, each on one thread: a pool of Web Workers,
    /// which share no queue, so each round is split evenly over them. An
    /// engine that shares its trajectories over its threads itself is 1.
    fn parallelism(&self) -> usize {
        1
    }
    /// Queue a chunk.
    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError>;
    /// Drop everything submitted so far: queued chunks never run, running
    /// ones stop at the engine's next check (or finish and are dropped by
    /// their generation).
    fn cancel(&mut self);
    /// A finished chunk, if one is waiting.
    fn try_recv(&mut self) -> Option<ChunkDone>;
    /// Wait up to `timeout` for a finished chunk (headless callers). An
    /// executor that cannot block (a browser's) only looks.
    fn recv_timeout(&mut self, timeout: Duration) -> Option<ChunkDone> {
        let _ = timeout;
        self.try_recv()
    }
}

/// How background work tells the UI that results are waiting.
#[derive(Clone)]
pub struct Wake {
    /// The next regular repaint takes them in.
    pub later: Arc<dyn Fn() + Send + Sync>,
    /// Take them in now: the worker has run out of queued pixels, or a
    /// one-off job has finished.
    pub now: Arc<dyn Fn() + Send + Sync>,
}

impl Wake {
    /// Nobody to wake (headless callers that poll).
    pub fn none() -> Wake {
        let nothing: Arc<dyn Fn() + Send + Sync> = Arc::new(|| {});
        Wake {
            later: Arc::clone(&nothing),
            now: nothing,
        }
    }
}

/// A chunk on its way to the worker thread, with its generation's cancel flag.
struct Queued {
    chunk: Chunk,
    cancel: Arc<AtomicBool>,
}

/// A thread that runs chunks on an engine, one at a time, in order.
pub struct Worker {
    tx: Option<Sender<Queued>>,
    /// Chunks sent and not yet taken by the thread.
    queued: Arc<AtomicUsize>,
    rx: Receiver<ChunkDone>,
    thread: Option<std::thread::JoinHandle<()>>,
    describe: String,
    precision: Precision,
    /// Set by [`Executor::cancel`]; chunks submitted after it get a new one.
    cancel: Arc<AtomicBool>,
}

impl Worker {
    /// Start a worker on `engine`. After every chunk it wakes the UI at
    /// its next repaint, or at once when nothing is queued, so that the
    /// engine does not wait for a frame: the refinement hands out its next
    /// round only once the last one is in.
    pub fn spawn(engine: Box<dyn Engine + Send>, wake: Wake) -> Worker {
        let describe = engine.describe();
        let precision = engine.precision();
        let (tx, job_rx) = channel::<Queued>();
        let (done_tx, rx) = channel::<ChunkDone>();
        let queued = Arc::new(AtomicUsize::new(0));
        let taken = Arc::clone(&queued);
        let thread = std::thread::Builder::new()
            .name("basins-explore-worker".into())
            .spawn(move || {
                for Queued { chunk, cancel } in job_rx {
                    taken.fetch_sub(1, Ordering::Relaxed);
                    let done = chunk.run(engine.as_ref(), &cancel);
                    if done_tx.send(done).is_err() {
                        break;
                    }
                    if taken.load(Ordering::Relaxed) == 0 {
                        // Idle: the round is over, and its results decide
                        // the next one.
                        (wake.now)();
                    } else {
                        (wake.later)();
                    }
                }
            })
            .expect("spawning a thread");
        Worker {
            tx: Some(tx),
            queued,
            rx,
            thread: Some(thread),
            describe,
            precision,
            cancel: Arc::new(AtomicBool::new(false)),
        }
    }
}

impl Executor for Worker {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn precision(&self) -> Precision {
        self.precision
    }

    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError> {
        let Some(tx) = &self.tx else {
            return Err(BasinsError::invalid("the compute worker stopped"));
        };
        self.queued.fetch_add(1, Ordering::Relaxed);
        let cancel = Arc::clone(&self.cancel);
        tx.send(Queued { chunk, cancel })
            .map_err(|_| BasinsError::invalid("the compute worker stopped"))
    }

    fn cancel(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
        self.cancel = Arc::new(AtomicBool::new(false));
    }

    fn try_recv(&mut self) -> Option<ChunkDone> {
        self.rx.try_recv().ok()
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Option<ChunkDone> {
        self.rx.recv_timeout(timeout).ok()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the channel ends the thread after its current chunk (which
        // is cancelled here); it is not joined so the UI never waits.
        self.cancel.store(true, Ordering::Relaxed);
        self.tx.take();
        self.thread.take();
    }
}
