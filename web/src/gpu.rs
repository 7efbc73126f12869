//! The session's GPU executor in a browser: the library's GPU engine (the
//! f32 kernel, WebGPU having no f64) with every readback awaited, its end
//! states finished in f64 by the Web Workers (`finish_on_cpu`, what the
//! native engine runs on its CPU cores), and `auto`'s measurement of it
//! against the CPU engine on a hardware adapter.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use basins::backend::Rates;
use basins::engine::{Batch, Control};
use basins::error::BasinsError;
use basins::explore::session::{Chunk, ChunkDone, Executor};
use basins::gpu::{GpuContext, GpuEngine, GpuOptions};
use basins::model::{Precision, RunResult};
use web_time::Instant;

use crate::pool::{Answer, FinishJob, Inbox, Job, WorkerPool};

/// Pixels per chunk for `engine`'s adapter: the library's table.
pub fn gpu_chunk(engine: &GpuEngine) -> usize {
    basins::explore::chunk_pixels(basins::explore::ChunkPlace::Gpu {
        software: engine.context().is_cpu(),
        awaited: true,
    })
}

/// A WebGPU device, or why there is none.
pub async fn open_webgpu() -> Result<Arc<GpuContext>, BasinsError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::BROWSER_WEBGPU,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions::default())
        .await
        .map_err(|e| BasinsError::Gpu(format!("no WebGPU adapter in this browser: {e}")))?;
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("basins (browser)"),
            required_limits: adapter.limits(),
            ..Default::default()
        })
        .await
        .map_err(|e| BasinsError::Gpu(format!("cannot open a WebGPU device: {e}")))?;
    Ok(Arc::new(GpuContext::from_device(adapter, device, queue)))
}

/// The f32 engine with the f64 finish on `ctx`.
pub fn f32_engine(ctx: &Arc<GpuContext>) -> Result<GpuEngine, BasinsError> {
    GpuEngine::with_context(
        Arc::clone(ctx),
        GpuOptions {
            precision: Precision::F32,
            ..Default::default()
        },
    )
}

/// `runs` (from `initial`, `2N` coordinates each) finished on the workers,
/// in pieces of one per worker; cancelled runs (`None`) stay `None`.
async fn finish_on_workers(
    pool: &WorkerPool,
    chunk: &Chunk,
    initial: &[f64],
    runs: Vec<Option<RunResult>>,
) -> Result<Vec<Option<RunResult>>, String> {
    let w = 2 * chunk.system.n();
    let todo: Vec<usize> = (0..runs.len()).filter(|&k| runs[k].is_some()).collect();
    let per = todo.len().div_ceil(pool.workers()).max(1);
    let mut runs = runs;
    let mut waiting = Vec::new();
    for piece in todo.chunks(per) {
        let job = FinishJob {
            system: chunk.system.clone(),
            protocol: chunk.protocol,
            initial: piece
                .iter()
                .flat_map(|&k| initial[k * w..(k + 1) * w].iter().copied())
                .collect(),
            runs: piece
                .iter()
                .map(|&k| runs[k].take().expect("kept"))
                .collect(),
        };
        let (tx, rx) = futures_channel::oneshot::channel();
        pool.run(
            Job::Finish(job),
            Box::new(move |answer| {
                let _ = tx.send(answer);
            }),
        );
        waiting.push((piece.to_vec(), rx));
    }
    for (piece, rx) in waiting {
        match rx
            .await
            .map_err(|_| "a finish job was lost".to_string())??
        {
            Answer::Finish(finished) if finished.len() == piece.len() => {
                for (k, run) in piece.into_iter().zip(finished) {
                    runs[k] = Some(run);
                }
            }
            _ => return Err("a Web Worker answered the wrong job".into()),
        }
    }
    Ok(runs)
}

/// One chunk on the GPU, finished on the workers: [`Chunk::run`]'s steps
/// (the cancel check, the chunk's starts, the runs grouped per pixel) with
/// the engine's two halves apart.
async fn run_chunk(
    engine: &GpuEngine,
    pool: &WorkerPool,
    chunk: Chunk,
    cancel: &AtomicBool,
) -> ChunkDone {
    if cancel.load(Ordering::Relaxed) {
        return chunk.cancelled();
    }
    let starts = chunk.starts();
    let progress = |_: usize| {};
    let control = Control {
        progress: &progress,
        cancel,
    };
    let batch = Batch {
        system: &chunk.system,
        protocol: &chunk.protocol,
        initial: &starts,
    };
    let runs = match engine.run_on_device(&batch, &control).await {
        Ok(raw) => finish_on_workers(pool, &chunk, &starts, raw).await,
        Err(e) => Err(e.to_string()),
    };
    chunk.complete(runs)
}

struct State {
    queue: VecDeque<Chunk>,
    busy: bool,
    cancel: Arc<AtomicBool>,
}

/// The session's executor on WebGPU: one chunk at a time on the device.
pub struct GpuExecutor {
    state: Rc<RefCell<State>>,
    engine: Rc<GpuEngine>,
    pool: WorkerPool,
    inbox: Inbox,
}

impl GpuExecutor {
    pub fn new(engine: Rc<GpuEngine>, pool: WorkerPool, inbox: Inbox) -> GpuExecutor {
        GpuExecutor {
            state: Rc::new(RefCell::new(State {
                queue: VecDeque::new(),
                busy: false,
                cancel: Arc::new(AtomicBool::new(false)),
            })),
            engine,
            pool,
            inbox,
        }
    }
}

/// Run the queued chunks until the queue is empty.
async fn drive(state: Rc<RefCell<State>>, engine: Rc<GpuEngine>, pool: WorkerPool, inbox: Inbox) {
    loop {
        let next = {
            let mut s = state.borrow_mut();
            match s.queue.pop_front() {
                Some(chunk) => Some((chunk, Arc::clone(&s.cancel))),
                None => {
                    s.busy = false;
                    None
                }
            }
        };
        let Some((chunk, cancel)) = next else { return };
        let done = run_chunk(&engine, &pool, chunk, &cancel).await;
        let idle = state.borrow().queue.is_empty();
        inbox.deliver(done, idle);
    }
}

impl Executor for GpuExecutor {
    fn describe(&self) -> String {
        use basins::engine::Engine;
        format!(
            "{}, finished in {} Web Workers",
            self.engine.describe(),
            self.pool.workers()
        )
    }

    fn precision(&self) -> Precision {
        Precision::F32
    }

    fn submit(&mut self, chunk: Chunk) -> Result<(), BasinsError> {
        let start = {
            let mut s = self.state.borrow_mut();
            s.queue.push_back(chunk);
            !std::mem::replace(&mut s.busy, true)
        };
        if start {
            wasm_bindgen_futures::spawn_local(drive(
                Rc::clone(&self.state),
                Rc::clone(&self.engine),
                self.pool.clone(),
                self.inbox.clone(),
            ));
        }
        Ok(())
    }

    fn cancel(&mut self) {
        let mut s = self.state.borrow_mut();
        s.queue.clear();
        s.cancel.store(true, Ordering::Relaxed);
        s.cancel = Arc::new(AtomicBool::new(false));
    }

    fn try_recv(&mut self) -> Option<ChunkDone> {
        self.inbox.take()
    }
}

/// The library's calibration batch as a chunk, at `precision`.
fn calibration_chunk(precision: Precision) -> Chunk {
    let batch = basins::backend::calibration_batch();
    Chunk {
        generation: 0,
        pixels: (0..basins::backend::CALIBRATION_STARTS as u32).collect(),
        system: batch.system,
        protocol: batch.protocol,
        initial: batch.initial,
        nudges: 0,
        precision,
    }
}

/// `auto`'s measurement on a hardware adapter without f64 (WebGPU has
/// none), as native `auto` makes it ([`basins::backend::calibrate`]): both
/// engines on the library's calibration batch, the GPU's kernel build and
/// f64 finish included; the CPU's starts shared out over the workers.
pub async fn race(engine: &GpuEngine, pool: &WorkerPool) -> Result<Rates, BasinsError> {
    let per_s = |t: Instant| {
        basins::backend::CALIBRATION_STARTS as f64 / t.elapsed().as_secs_f64().max(1e-9)
    };
    let t = Instant::now();
    let done = run_chunk(
        engine,
        pool,
        calibration_chunk(Precision::F32),
        &AtomicBool::new(false),
    )
    .await;
    done.results.map_err(BasinsError::Gpu)?;
    let gpu_per_s = per_s(t);
    let chunk = calibration_chunk(Precision::F64);
    let per = chunk.pixels.len().div_ceil(pool.workers());
    let w = 2 * chunk.system.n();
    let t = Instant::now();
    let mut waiting = Vec::new();
    for (k, pixels) in chunk.pixels.chunks(per).enumerate() {
        let piece = Chunk {
            pixels: pixels.to_vec(),
            initial: chunk.initial[k * per * w..(k * per + pixels.len()) * w].to_vec(),
            ..chunk.clone()
        };
        let (tx, rx) = futures_channel::oneshot::channel();
        pool.run_first(
            Job::Chunk(piece),
            Box::new(move |answer| {
                let _ = tx.send(answer);
            }),
        );
        waiting.push(rx);
    }
    for rx in waiting {
        match rx.await {
            Ok(Ok(Answer::Chunk(done))) => {
                done.results.map_err(BasinsError::invalid)?;
            }
            _ => return Err(BasinsError::invalid("a calibration chunk was lost")),
        }
    }
    Ok(Rates {
        gpu_per_s,
        cpu_per_s: per_s(t),
    })
}
