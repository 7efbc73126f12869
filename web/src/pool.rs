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
use basins::explore::background::{Task, TaskAnswer, TaskDone, TaskProgress, TaskRunner};
use basins::explore::session::{Chunk, ChunkDone, Executor};
use basins::gpu::engine::finish_on_cpu;
use basins::model::{FinderOptions, Precision, Protocol, RunResult, System};
use eframe::egui;
use serde::{Deserialize, Serialize};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{MessageEvent, Worker, WorkerOptions, WorkerType};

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
    /// A one-off job of the explorer (replay, the uncertainty study).
    Task(Task),
}

/// A worker's answer to a [`Job`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Answer {
    Chunk(ChunkDone),
    Finish(Vec<RunResult>),
    Task(TaskAnswer),
}

impl Job {
    /// Run the job on this thread: what a worker does with each message;
    /// `progress` hears a task's trajectories done.
    pub fn run(self, progress: &(dyn Fn(usize) + Sync)) -> Answer {
        let cancel = std::sync::atomic::AtomicBool::new(false);
        match self {
            Job::Task(task) => Answer::Task(task.run(&cancel, progress)),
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

/// Hears a running job's progress messages (trajectories done).
pub type Hear = Rc<dyn Fn(usize)>;

/// A job on its way or running: what hears its answer and its progress,
/// and whether it is a map chunk (which a cancel stops).
struct Running {
    then: Then,
    hear: Option<Hear>,
    chunk: bool,
}

struct Inner {
    workers: Vec<Worker>,
    /// Each worker's message handler, kept alive as long as the worker.
    handlers: Vec<Option<Handler>>,
    /// The job each worker runs.
    running: Vec<Option<Running>>,
    queue: VecDeque<(Job, Then, Option<Hear>)>,
    script: String,
}

impl Inner {
    /// Hand queued jobs to idle workers; the continuations of jobs a worker
    /// refused, to be called once the pool is no longer borrowed.
    #[must_use]
    fn dispatch(&mut self) -> Vec<(Then, String)> {
        let mut refused = Vec::new();
        for (k, (worker, running)) in self.workers.iter().zip(&mut self.running).enumerate() {
            if running.is_some() {
                continue;
            }
            let Some((job, then, hear)) = self.queue.pop_front() else {
                break;
            };
            let (kind, pixels) = match &job {
                Job::Chunk(chunk) => ("chunk", chunk.pixels.len()),
                Job::Finish(finish) => ("finish", finish.runs.len()),
                Job::Task(_) => ("task", 0),
            };
            let bytes = postcard::to_allocvec(&job).expect("a job serialises");
            match worker.post_message(&js_sys::Uint8Array::from(bytes.as_slice())) {
                Ok(()) => {
                    *running = Some(Running {
                        then,
                        hear,
                        chunk: kind == "chunk",
                    });
                    SPANS.with(|s| {
                        s.borrow_mut().push(Span {
                            worker: k,
                            kind,
                            pixels,
                            sent_ms: now_ms(),
                            answered_ms: f64::NAN,
                        })
                    });
                }
                Err(e) => refused.push((then, format!("a Web Worker refused a job: {e:?}"))),
            }
        }
        refused
    }
}

/// One job's life in the pool, for `basins.workerSpans()`: where the time
/// goes (docs/web.md).
#[derive(Clone, Copy, Debug)]
pub struct Span {
    pub worker: usize,
    pub kind: &'static str,
    pub pixels: usize,
    /// ms since the navigation: posted to the worker, and its answer back
    /// (NaN while it runs, or if it was stopped).
    pub sent_ms: f64,
    pub answered_ms: f64,
}

thread_local! {
    static SPANS: RefCell<Vec<Span>> = const { RefCell::new(Vec::new()) };
}

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(f64::NAN, |p| p.now())
}

/// Every job posted so far.
pub fn spans() -> Vec<Span> {
    SPANS.with(|s| s.borrow().clone())
}

fn answered(worker: usize) {
    let now = now_ms();
    SPANS.with(|s| {
        if let Some(span) = s
            .borrow_mut()
            .iter_mut()
            .rev()
            .find(|span| span.worker == worker)
        {
            span.answered_ms = now;
        }
    });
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
}

/// Start worker `k` of `inner`: a module worker that gets this page's
/// compiled module first. A `WebAssembly.Module` is shared, not copied, so
/// the worker neither fetches nor compiles the 10 MB again, and the
/// engine's optimised code is compiled once for all of them (so a stopped
/// worker is replaced in milliseconds).
fn start_worker(inner: &Rc<RefCell<Inner>>, k: usize) -> Result<(), BasinsError> {
    let options = WorkerOptions::new();
    options.set_type(WorkerType::Module);
    let script = inner.borrow().script.clone();
    let worker = Worker::new_with_options(&script, &options).map_err(|e| {
        BasinsError::invalid(format!("cannot start a Web Worker from {script}: {e:?}"))
    })?;
    worker.post_message(&wasm_bindgen::module()).map_err(|e| {
        BasinsError::invalid(format!("cannot hand the module to a Web Worker: {e:?}"))
    })?;
    let weak = Rc::downgrade(inner);
    let handler: Handler = Closure::new(move |event: MessageEvent| {
        let Some(inner) = weak.upgrade() else { return };
        let data = event.data();
        // A number is a running task's progress, not its answer.
        if let Some(done) = data.as_f64() {
            let hear = inner.borrow().running[k]
                .as_ref()
                .and_then(|r| r.hear.clone());
            if let Some(hear) = hear {
                hear(done as usize);
            }
            return;
        }
        answered(k);
        let then = inner.borrow_mut().running[k].take().map(|r| r.then);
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
    worker.set_onmessage(Some(handler.as_ref().unchecked_ref()));
    let mut inner = inner.borrow_mut();
    if let Some(old) = inner.workers.get(k) {
        // Deaf first: an answer already on its way must not reach the new
        // worker's job. Its handler is kept (a closure dropped while an
        // event may still call it throws).
        old.set_onmessage(None);
        old.terminate();
        inner.workers[k] = worker;
        if let Some(old_handler) = inner.handlers[k].replace(handler) {
            old_handler.forget();
        }
    } else {
        inner.workers.push(worker);
        inner.handlers.push(Some(handler));
    }
    Ok(())
}

impl WorkerPool {
    /// `count` workers loading `script` (a module script beside the page).
    pub fn new(count: usize, script: &str) -> Result<WorkerPool, BasinsError> {
        let count = count.max(1);
        let inner = Rc::new(RefCell::new(Inner {
            workers: Vec::with_capacity(count),
            handlers: Vec::with_capacity(count),
            running: (0..count).map(|_| None).collect(),
            queue: VecDeque::new(),
            script: script.to_string(),
        }));
        for k in 0..count {
            start_worker(&inner, k)?;
        }
        Ok(WorkerPool { inner })
    }

    pub fn workers(&self) -> usize {
        self.inner.borrow().workers.len()
    }

    /// Queue `job`; `then` gets its answer. A finish job goes before the
    /// map's chunks: the GPU waits on it.
    pub fn run(&self, job: Job, then: Then) {
        let first = matches!(job, Job::Finish(_));
        self.queue(job, then, None, first);
    }

    /// Queue `job` before every other (`auto`'s measurement, which runs
    /// beside the first map).
    pub fn run_first(&self, job: Job, then: Then) {
        self.queue(job, then, None, true);
    }

    /// Queue a one-off task ahead of the map's chunks; `hear` gets its
    /// progress as the worker reports it.
    pub fn run_task(&self, task: Task, hear: Hear, then: Then) {
        self.queue(Job::Task(task), then, Some(hear), true);
    }

    fn queue(&self, job: Job, then: Then, hear: Option<Hear>, first: bool) {
        let refused = {
            let mut inner = self.inner.borrow_mut();
            if first {
                inner.queue.push_front((job, then, hear));
            } else {
                inner.queue.push_back((job, then, hear));
            }
            inner.dispatch()
        };
        tell_refused(refused);
    }

    /// Stop the map: queued chunks are dropped and a worker running one is
    /// replaced by a fresh one (a worker cannot be interrupted, and its
    /// chunk may have seconds to go); their continuations hear so. Finish
    /// jobs and tasks go on.
    pub fn clear(&self) {
        let (dropped, stopped) = {
            let mut inner = self.inner.borrow_mut();
            let (chunks, kept): (VecDeque<_>, VecDeque<_>) = inner
                .queue
                .drain(..)
                .partition(|(job, _, _)| matches!(job, Job::Chunk(_)));
            inner.queue = kept;
            let stopped: Vec<(usize, Then)> = inner
                .running
                .iter_mut()
                .enumerate()
                .filter(|(_, r)| r.as_ref().is_some_and(|r| r.chunk))
                .filter_map(|(k, r)| r.take().map(|r| (k, r.then)))
                .collect();
            (chunks, stopped)
        };
        for (k, then) in stopped {
            if let Err(e) = start_worker(&self.inner, k) {
                web_sys::console::error_1(&format!("basins: {e}").into());
            }
            then(Err("cancelled".into()));
        }
        for (_, then, _) in dropped {
            then(Err("cancelled".into()));
        }
        let refused = self.inner.borrow_mut().dispatch();
        tell_refused(refused);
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

    fn parallelism(&self) -> usize {
        self.pool.workers()
    }

    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError> {
        let (generation, pixels) = (chunk.generation, chunk.pixels.clone());
        let (inbox, pool) = (self.inbox.clone(), self.pool.clone());
        self.pool.run(
            Job::Chunk(chunk),
            Box::new(move |answer| {
                let done = match answer {
                    Ok(Answer::Chunk(done)) => done,
                    Ok(Answer::Finish(_) | Answer::Task(_)) => ChunkDone {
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

/// The explorer's one-off tasks, each a job of the pool: the page's thread
/// never computes one. A cancelled task's answer is dropped (a worker
/// cannot be interrupted; it finishes the task and takes the next job).
pub struct WorkerTasks {
    pub pool: WorkerPool,
}

impl TaskRunner for WorkerTasks {
    fn start(
        &self,
        task: Task,
        cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
        progress: TaskProgress,
        done: TaskDone,
    ) {
        use std::sync::atomic::Ordering;
        let hear: Hear = Rc::new(move |k| progress(k));
        self.pool.run_task(
            task,
            hear,
            Box::new(move |answer| {
                if cancel.load(Ordering::Relaxed) {
                    return;
                }
                match answer {
                    Ok(Answer::Task(answer)) => done(answer),
                    Ok(_) => {
                        web_sys::console::error_1(&"a Web Worker answered the wrong job".into())
                    }
                    Err(e) => {
                        web_sys::console::error_1(&format!("basins: a task failed: {e}").into())
                    }
                }
            }),
        );
    }
}

/// A worker's progress sink, which the engine's `Sync` bound asks for.
struct OneThread<'a>(&'a dyn Fn(usize));
// SAFETY: a Web Worker is one thread (wasm32 without shared memory), so
// nothing calls the sink from another.
unsafe impl Sync for OneThread<'_> {}

impl OneThread<'_> {
    fn call(&self, k: usize) {
        (self.0)(k)
    }
}

/// The worker's side (called by `worker.js` for each message); `progress`
/// (a JS function) hears a task's trajectories done, at most ten times a
/// second.
#[wasm_bindgen]
pub fn worker_run_job(bytes: &[u8], progress: &js_sys::Function) -> Result<Vec<u8>, JsValue> {
    let job: Job = postcard::from_bytes(bytes)
        .map_err(|e| JsValue::from_str(&format!("a job does not decode: {e}")))?;
    let said = std::cell::Cell::new((0usize, web_time::Instant::now()));
    let tell = |k: usize| {
        let (pending, last) = said.get();
        let pending = pending + k;
        if last.elapsed() >= Duration::from_millis(100) {
            let _ = progress.call1(&JsValue::NULL, &JsValue::from(pending as f64));
            said.set((0, web_time::Instant::now()));
        } else {
            said.set((pending, last));
        }
    };
    let one = OneThread(&tell);
    let answer = job.run(&|k| one.call(k));
    let (pending, _) = said.get();
    if pending > 0 {
        let _ = progress.call1(&JsValue::NULL, &JsValue::from(pending as f64));
    }
    postcard::to_allocvec(&answer).map_err(|e| JsValue::from_str(&format!("an answer: {e}")))
}
