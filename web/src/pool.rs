//! A pool of Web Workers, each an instance of this module running the
//! library's CPU engine (f64, one thread) on one job at a time, and the
//! session's CPU executor on it.
//!
//! Jobs wait in a queue on the page; a worker that posts its answer back
//! gets the next job at once, in the message handler, so the workers never
//! wait for a frame. A cancel empties the queue; a job already running
//! finishes and is dropped by its generation in the session.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use basins::error::BasinsError;
use basins::explore::session::{Chunk, ChunkDone, Executor};
use basins::gpu::engine::finish_on_cpu;
use basins::model::{FinderOptions, Precision, Protocol, RunResult, System};
use eframe::egui;
use serde::{Deserialize, Serialize};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{MessageEvent, Worker, WorkerOptions, WorkerType};

/// Pixels per chunk. A worker runs one chunk at a time, so a round of the
/// refinement is shared out in pieces this small (N = 3 under `fast`: about
/// 0.1 s a chunk), and an edit waits at most that long for a busy worker.
pub const WEB_CHUNK: usize = 16;

/// The CPU half of GPU end states: [`finish_on_cpu`] for each trajectory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FinishJob {
    pub system: System,
    pub protocol: Protocol,
    /// `2N` coordinates per trajectory, flattened.
    pub initial: Vec<f64>,
    pub runs: Vec<RunResult>,
}

/// What a worker is asked to do (postcard bytes: exact f64, NaN and
/// infinities included, which JSON cannot carry).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Job {
    Chunk(Chunk),
    Finish(FinishJob),
}

/// A worker's answer to a [`Job`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Answer {
    Chunk(ChunkDone),
    Finish(Vec<RunResult>),
}

impl Job {
    /// Run the job on this thread: what a worker does with each message.
    pub fn run(self) -> Answer {
        let cancel = std::sync::atomic::AtomicBool::new(false);
        match self {
            Job::Chunk(chunk) => {
                Answer::Chunk(chunk.run(&basins::backend::cpu_engine(None), &cancel))
            }
            Job::Finish(job) => {
                let w = 2 * job.system.n();
                Answer::Finish(
                    job.runs
                        .into_iter()
                        .zip(job.initial.chunks_exact(w))
                        .map(|(run, initial)| {
                            finish_on_cpu(
                                &job.system,
                                &job.protocol,
                                FinderOptions::default(),
                                true,
                                initial,
                                run,
                            )
                        })
                        .collect(),
                )
            }
        }
    }
}

/// Called with a worker's answer, or why there is none (the worker failed,
/// or the job was cancelled before it ran).
pub type Then = Box<dyn FnOnce(Result<Answer, String>)>;

struct Inner {
    workers: Vec<Worker>,
    /// The continuation of each worker's running job.
    running: Vec<Option<Then>>,
    queue: VecDeque<(Job, Then)>,
}

impl Inner {
    /// Hand queued jobs to idle workers; the continuations of jobs a worker
    /// refused, to be called once the pool is no longer borrowed.
    #[must_use]
    fn dispatch(&mut self) -> Vec<(Then, String)> {
        let mut refused = Vec::new();
        for (worker, running) in self.workers.iter().zip(&mut self.running) {
            if running.is_some() {
                continue;
            }
            let Some((job, then)) = self.queue.pop_front() else {
                break;
            };
            let bytes = postcard::to_allocvec(&job).expect("a job serialises");
            match worker.post_message(&js_sys::Uint8Array::from(bytes.as_slice())) {
                Ok(()) => *running = Some(then),
                Err(e) => refused.push((then, format!("a Web Worker refused a job: {e:?}"))),
            }
        }
        refused
    }
}

fn tell_refused(refused: Vec<(Then, String)>) {
    for (then, e) in refused {
        then(Err(e));
    }
}

/// A worker's message handler.
type Handler = Closure<dyn FnMut(MessageEvent)>;

/// The pool; clones share it.
#[derive(Clone)]
pub struct WorkerPool {
    inner: Rc<RefCell<Inner>>,
    /// Kept alive as long as the workers.
    _handlers: Rc<Vec<Handler>>,
}

impl WorkerPool {
    /// `count` workers loading `script` (a module script beside the page).
    pub fn new(count: usize, script: &str) -> Result<WorkerPool, BasinsError> {
        let count = count.max(1);
        let options = WorkerOptions::new();
        options.set_type(WorkerType::Module);
        // This page's compiled module, the first message to each worker: a
        // `WebAssembly.Module` is shared, not copied, so the workers neither
        // fetch nor compile the 10 MB again, and the engine's optimised code
        // is compiled once for all of them.
        let module = wasm_bindgen::module();
        let mut workers = Vec::with_capacity(count);
        for _ in 0..count {
            let worker = Worker::new_with_options(script, &options).map_err(|e| {
                BasinsError::invalid(format!("cannot start a Web Worker from {script}: {e:?}"))
            })?;
            worker.post_message(&module).map_err(|e| {
                BasinsError::invalid(format!("cannot hand the module to a Web Worker: {e:?}"))
            })?;
            workers.push(worker);
        }
        let inner = Rc::new(RefCell::new(Inner {
            running: (0..count).map(|_| None).collect(),
            workers,
            queue: VecDeque::new(),
        }));
        let mut handlers = Vec::with_capacity(count);
        for k in 0..count {
            let weak = Rc::downgrade(&inner);
            let handler: Handler = Closure::new(move |event: MessageEvent| {
                let Some(inner) = weak.upgrade() else { return };
                let then = inner.borrow_mut().running[k].take();
                let data = event.data();
                let answer = match data.dyn_ref::<js_sys::Uint8Array>() {
                    Some(bytes) => postcard::from_bytes::<Answer>(&bytes.to_vec())
                        .map_err(|e| format!("a Web Worker's answer does not decode: {e}")),
                    None => Err(format!(
                        "the CPU engine failed in a Web Worker: {}",
                        data.as_string().unwrap_or_else(|| format!("{data:?}"))
                    )),
                };
                // Next job first, so that the worker starts while the page
                // takes the answer in.
                let refused = inner.borrow_mut().dispatch();
                tell_refused(refused);
                match then {
                    Some(then) => then(answer),
                    None => web_sys::console::error_1(&"a Web Worker answered no job".into()),
                }
            });
            inner.borrow().workers[k].set_onmessage(Some(handler.as_ref().unchecked_ref()));
            handlers.push(handler);
        }
        Ok(WorkerPool {
            inner,
            _handlers: Rc::new(handlers),
        })
    }

    pub fn workers(&self) -> usize {
        self.inner.borrow().workers.len()
    }

    /// Queue `job`; `then` gets its answer. A finish job goes before the
    /// map's chunks: the GPU waits on it.
    pub fn run(&self, job: Job, then: Then) {
        let first = matches!(job, Job::Finish(_));
        self.queue(job, then, first);
    }

    /// Queue `job` before every other (`auto`'s measurement, which runs
    /// beside the first map).
    pub fn run_first(&self, job: Job, then: Then) {
        self.queue(job, then, true);
    }

    fn queue(&self, job: Job, then: Then, first: bool) {
        let refused = {
            let mut inner = self.inner.borrow_mut();
            if first {
                inner.queue.push_front((job, then));
            } else {
                inner.queue.push_back((job, then));
            }
            inner.dispatch()
        };
        tell_refused(refused);
    }

    /// Drop the queued jobs (their continuations hear so).
    pub fn clear(&self) {
        let dropped: Vec<(Job, Then)> = self.inner.borrow_mut().queue.drain(..).collect();
        for (_, then) in dropped {
            then(Err("cancelled".into()));
        }
    }

    /// Whether no job is queued or running.
    pub fn is_idle(&self) -> bool {
        let inner = self.inner.borrow();
        inner.queue.is_empty() && inner.running.iter().all(Option::is_none)
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        for worker in &self.workers {
            worker.terminate();
        }
    }
}

/// Results waiting for the session, and how to wake the page for them.
#[derive(Clone)]
pub struct Inbox {
    done: Rc<RefCell<VecDeque<ChunkDone>>>,
    ctx: egui::Context,
    repaint_every: Duration,
}

impl Inbox {
    pub fn new(ctx: &egui::Context, repaint_every: Duration) -> Inbox {
        Inbox {
            done: Rc::default(),
            ctx: ctx.clone(),
            repaint_every,
        }
    }

    /// A chunk is back. As the native worker does: the next regular frame
    /// takes it in, unless the work ran dry (the round is over, and its
    /// results decide the next one).
    pub fn deliver(&self, done: ChunkDone, idle: bool) {
        self.done.borrow_mut().push_back(done);
        if idle {
            self.ctx.request_repaint();
        } else {
            self.ctx.request_repaint_after(self.repaint_every);
        }
    }

    pub fn take(&self) -> Option<ChunkDone> {
        self.done.borrow_mut().pop_front()
    }
}

/// The session's CPU executor: each chunk a job of the pool.
pub struct CpuExecutor {
    pool: WorkerPool,
    inbox: Inbox,
    describe: String,
}

impl CpuExecutor {
    pub fn new(pool: WorkerPool, inbox: Inbox) -> CpuExecutor {
        let lanes = basins::backend::cpu_engine(None).lanes_for(3).name();
        let describe = format!("cpu (f64, {lanes}) in {} Web Workers", pool.workers());
        CpuExecutor {
            pool,
            inbox,
            describe,
        }
    }
}

impl Executor for CpuExecutor {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn precision(&self) -> Precision {
        Precision::F64
    }

    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError> {
        let (generation, pixels) = (chunk.generation, chunk.pixels.clone());
        let (inbox, pool) = (self.inbox.clone(), self.pool.clone());
        self.pool.run(
            Job::Chunk(chunk),
            Box::new(move |answer| {
                let done = match answer {
                    Ok(Answer::Chunk(done)) => done,
                    Ok(Answer::Finish(_)) => ChunkDone {
                        generation,
                        pixels,
                        results: Err("a Web Worker answered the wrong job".into()),
                    },
                    Err(e) => ChunkDone {
                        generation,
                        pixels,
                        results: Err(e),
                    },
                };
                inbox.deliver(done, pool.is_idle());
            }),
        );
        Ok(())
    }

    fn cancel(&mut self) {
        self.pool.clear();
    }

    fn try_recv(&mut self) -> Option<ChunkDone> {
        self.inbox.take()
    }
}

/// The worker's side (called by `worker.js` for each message).
#[wasm_bindgen]
pub fn worker_run_job(bytes: &[u8]) -> Result<Vec<u8>, JsValue> {
    let job: Job = postcard::from_bytes(bytes)
        .map_err(|e| JsValue::from_str(&format!("a job does not decode: {e}")))?;
    postcard::to_allocvec(&job.run()).map_err(|e| JsValue::from_str(&format!("an answer: {e}")))
}
