//! The session's executor in a browser: a pool of Web Workers, each running
//! the library's CPU engine (f64, one thread) on one chunk at a time.
//!
//! Chunks wait in a queue on the page; a worker that posts its result back
//! gets the next one at once, in the message handler, so the workers never
//! wait for a frame. A cancel empties the queue; a chunk already running
//! finishes and is dropped by its generation in the session.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use basins::error::BasinsError;
use basins::explore::session::{Chunk, ChunkDone, Executor};
use basins::model::Precision;
use eframe::egui;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{MessageEvent, Worker, WorkerOptions, WorkerType};

/// Pixels per chunk. A worker runs one chunk at a time, so a round of the
/// refinement is shared out in pieces this small (N = 3 under `fast`: about
/// 0.1 s a chunk), and an edit waits at most that long for a busy worker.
pub const WEB_CHUNK: usize = 16;

/// What a worker is doing: the chunk it runs (to fail it if the worker dies).
#[derive(Default)]
struct Slot {
    running: Option<(u64, Vec<u32>)>,
}

struct Inner {
    workers: Vec<Worker>,
    slots: Vec<Slot>,
    queue: VecDeque<Chunk>,
    done: VecDeque<ChunkDone>,
    ctx: egui::Context,
    repaint_every: Duration,
}

impl Inner {
    /// Hand queued chunks to idle workers.
    fn dispatch(&mut self) {
        for (worker, slot) in self.workers.iter().zip(&mut self.slots) {
            if slot.running.is_some() {
                continue;
            }
            let Some(chunk) = self.queue.pop_front() else {
                return;
            };
            let bytes = postcard::to_allocvec(&chunk).expect("a chunk serialises");
            let message = js_sys::Uint8Array::from(bytes.as_slice());
            match worker.post_message(&message) {
                Ok(()) => slot.running = Some((chunk.generation, chunk.pixels)),
                Err(e) => self.done.push_back(ChunkDone {
                    generation: chunk.generation,
                    pixels: chunk.pixels,
                    results: Err(format!("a Web Worker refused a chunk: {e:?}")),
                }),
            }
        }
    }

    /// Worker `k` answered: its result, or the error it reported.
    fn answered(&mut self, k: usize, data: JsValue) {
        let running = self.slots[k].running.take();
        let done = if let Some(bytes) = data.dyn_ref::<js_sys::Uint8Array>() {
            postcard::from_bytes::<ChunkDone>(&bytes.to_vec())
                .map_err(|e| format!("a Web Worker's result does not decode: {e}"))
        } else {
            Err(format!(
                "the CPU engine failed in a Web Worker: {}",
                data.as_string().unwrap_or_else(|| format!("{data:?}"))
            ))
        };
        match (done, running) {
            (Ok(done), _) => self.done.push_back(done),
            (Err(e), Some((generation, pixels))) => self.done.push_back(ChunkDone {
                generation,
                pixels,
                results: Err(e),
            }),
            (Err(e), None) => web_sys::console::error_1(&e.into()),
        }
        self.dispatch();
        // As the native worker does: the next regular frame takes the result
        // in, unless the pool ran dry (the round is over, and its results
        // decide the next one).
        if self.queue.is_empty() && self.slots.iter().all(|s| s.running.is_none()) {
            self.ctx.request_repaint();
        } else {
            self.ctx.request_repaint_after(self.repaint_every);
        }
    }
}

/// A pool of Web Workers running `worker.js` (this module's
/// [`worker_run_chunk`]).
pub struct WorkerPool {
    inner: Rc<RefCell<Inner>>,
    describe: String,
    /// Kept alive as long as the workers.
    _handlers: Vec<Closure<dyn FnMut(MessageEvent)>>,
}

impl WorkerPool {
    /// `count` workers loading `script` (a module script beside the page);
    /// results repaint `ctx` within `repaint_every`.
    pub fn new(
        count: usize,
        script: &str,
        ctx: &egui::Context,
        repaint_every: Duration,
    ) -> Result<WorkerPool, BasinsError> {
        let count = count.max(1);
        let options = WorkerOptions::new();
        options.set_type(WorkerType::Module);
        let mut workers = Vec::with_capacity(count);
        for _ in 0..count {
            let worker = Worker::new_with_options(script, &options).map_err(|e| {
                BasinsError::invalid(format!("cannot start a Web Worker from {script}: {e:?}"))
            })?;
            workers.push(worker);
        }
        let inner = Rc::new(RefCell::new(Inner {
            slots: (0..count).map(|_| Slot::default()).collect(),
            workers,
            queue: VecDeque::new(),
            done: VecDeque::new(),
            ctx: ctx.clone(),
            repaint_every,
        }));
        let mut handlers = Vec::with_capacity(count);
        for k in 0..count {
            let weak = Rc::downgrade(&inner);
            let handler = Closure::<dyn FnMut(MessageEvent)>::new(move |event: MessageEvent| {
                if let Some(inner) = weak.upgrade() {
                    inner.borrow_mut().answered(k, event.data());
                }
            });
            inner.borrow().workers[k].set_onmessage(Some(handler.as_ref().unchecked_ref()));
            handlers.push(handler);
        }
        let engine = basins::backend::cpu_engine(None);
        let describe = format!(
            "cpu (f64, {}) in {count} Web Workers",
            engine.lanes_for(3).name()
        );
        Ok(WorkerPool {
            inner,
            describe,
            _handlers: handlers,
        })
    }
}

impl Executor for WorkerPool {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn precision(&self) -> Precision {
        Precision::F64
    }

    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError> {
        let mut inner = self.inner.borrow_mut();
        inner.queue.push_back(chunk);
        inner.dispatch();
        Ok(())
    }

    fn cancel(&mut self) {
        self.inner.borrow_mut().queue.clear();
    }

    fn try_recv(&mut self) -> Option<ChunkDone> {
        self.inner.borrow_mut().done.pop_front()
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        for worker in &self.inner.borrow().workers {
            worker.terminate();
        }
    }
}

/// The worker's side (called by `worker.js` for each message): run one
/// chunk on the CPU engine, f64, on this worker's one thread. The result
/// is bitwise that of the native CPU engine: wasm's f64 is IEEE 754 without
/// fused multiply-add, and the engine's lanes are bitwise its scalar finder.
#[wasm_bindgen]
pub fn worker_run_chunk(bytes: &[u8]) -> Result<Vec<u8>, JsValue> {
    let chunk: Chunk = postcard::from_bytes(bytes)
        .map_err(|e| JsValue::from_str(&format!("a chunk does not decode: {e}")))?;
    let engine = basins::backend::cpu_engine(None);
    let done = chunk.run(&engine, &std::sync::atomic::AtomicBool::new(false));
    postcard::to_allocvec(&done).map_err(|e| JsValue::from_str(&format!("a result: {e}")))
}
