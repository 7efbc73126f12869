//! The explorer's compute side, free of any UI: the coarse-to-fine refinement
//! scheduler ([`Refiner`]), the worker thread that drives an [`Engine`]
//! ([`Worker`]), and the [`Session`] that joins them to the pixels of one scene.
//!
//! Every edit of the scene starts a new *generation*: the worker's cancel flag
//! of the old one is set at once (the engines stop at their next check) and
//! whatever the old generation still sends back is dropped.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use serde::{Deserialize, Serialize};
use std::time::Duration;
use web_time::Instant;

use crate::engine::{Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::classify_runs;
use crate::model::classify::{Catalogue, Outcome};
use crate::model::nudge::{EndState, same_position_tol};
use crate::model::{Precision, Protocol, RunResult, System};
use crate::scene::Scene;
use crate::study::determinacy::{self, NudgedRuns, Nudging};
use crate::study::map::{BasinMap, PixelRecord};
use crate::study::refine::{Refine, TileRefiner, first_tile};

/// Samples per side of the first (coarsest) pass, at least.
pub const FIRST_PASS_SIDE: u32 = 4;

/// Coarse-to-fine order of the pixels of a `width x height` grid.
///
/// Pass `k` computes the pixels whose column and row are multiples of the
/// block size `s_k` (halving from the first pass's size down to 1), reusing
/// every pixel the coarser passes computed. Mariani-Silver's shortcut: a
/// block of side `2s` whose corner pixels all agree (same microstate or same
/// failure) has its new pixels of pass `s` *deferred*: they are computed last,
/// after every block with a boundary through it. Nothing is ever skipped, so
/// the finished map is exactly the full-resolution map.
#[derive(Clone, Debug)]
pub struct Refiner {
    width: u32,
    height: u32,
    /// Block size of the pass being issued; 0 once the deferred pass is issued.
    block: u32,
    first_block: u32,
    queue: VecDeque<u32>,
    deferred: Vec<u32>,
    /// Pixels issued but not finished, of the current pass.
    pending: usize,
    keys: Vec<Option<u64>>,
    /// The deferred pixels are being issued (the last pass).
    filling: bool,
    finished: usize,
}

impl Refiner {
    pub fn new(width: u32, height: u32) -> Refiner {
        let mut block = 1u32;
        while width.div_ceil(block * 2) >= FIRST_PASS_SIDE
            && height.div_ceil(block * 2) >= FIRST_PASS_SIDE
        {
            block *= 2;
        }
        let mut r = Refiner {
            width,
            height,
            block,
            first_block: block,
            queue: VecDeque::new(),
            deferred: Vec::new(),
            pending: 0,
            keys: vec![None; width as usize * height as usize],
            filling: false,
            finished: 0,
        };
        for row in (0..height).step_by(block as usize) {
            for col in (0..width).step_by(block as usize) {
                r.queue.push_back(r.index(col, row));
            }
        }
        r
    }

    fn index(&self, col: u32, row: u32) -> u32 {
        row * self.width + col
    }

    /// Block size of the pass now running (1 for the last passes).
    pub fn block(&self) -> u32 {
        self.block.max(1)
    }
    pub fn first_block(&self) -> u32 {
        self.first_block
    }
    pub fn finished(&self) -> usize {
        self.finished
    }
    pub fn total(&self) -> usize {
        self.keys.len()
    }
    pub fn is_done(&self) -> bool {
        self.finished == self.keys.len()
    }
    /// Pixels deferred by the Mariani-Silver test so far.
    pub fn deferred(&self) -> usize {
        self.deferred.len()
    }
    pub fn is_known(&self, index: u32) -> bool {
        self.keys[index as usize].is_some()
    }

    /// Record a pixel known before it was issued (reused from the map
    /// before an edit): it is never issued.
    pub fn known(&mut self, index: u32, outcome: &Outcome) {
        let slot = &mut self.keys[index as usize];
        if slot.is_none() {
            *slot = Some(outcome.key());
            self.finished += 1;
        }
    }

    /// Record a finished pixel.
    pub fn finish(&mut self, index: u32, outcome: &Outcome) {
        let slot = &mut self.keys[index as usize];
        if slot.is_none() {
            *slot = Some(outcome.key());
            self.finished += 1;
            self.pending = self.pending.saturating_sub(1);
        }
    }

    /// Up to `max` pixels to compute next, in order. Empty while a pass waits
    /// for its last results (the next pass's test needs them) or when done.
    pub fn next(&mut self, max: usize) -> Vec<u32> {
        loop {
            if self.queue.is_empty() && self.pending == 0 {
                self.advance_pass();
            }
            let mut out = Vec::with_capacity(max.min(self.queue.len()));
            while out.len() < max {
                let Some(i) = self.queue.pop_front() else {
                    break;
                };
                if !self.is_known(i) {
                    out.push(i);
                }
            }
            // Empty with nothing pending and passes left: every pixel of
            // this pass was known already (reused), so go on to the next.
            if !out.is_empty() || self.pending > 0 || self.filling {
                self.pending += out.len();
                return out;
            }
        }
    }

    /// Build the next pass's queue once the current one has fully finished.
    fn advance_pass(&mut self) {
        while self.queue.is_empty() && !self.filling {
            if self.block > 1 {
                let s = self.block / 2;
                let big = self.block;
                for r0 in (0..self.height).step_by(big as usize) {
                    for c0 in (0..self.width).step_by(big as usize) {
                        let new: Vec<u32> = [(c0 + s, r0), (c0, r0 + s), (c0 + s, r0 + s)]
                            .into_iter()
                            .filter(|&(c, r)| c < self.width && r < self.height)
                            .map(|(c, r)| self.index(c, r))
                            .collect();
                        if new.is_empty() {
                            continue;
                        }
                        if self.corners_agree(c0, r0, big) {
                            self.deferred.extend(new);
                        } else {
                            self.queue.extend(new);
                        }
                    }
                }
                self.block = s;
            } else {
                self.filling = true;
                self.block = 0;
                self.queue.extend(self.deferred.iter().copied());
            }
        }
    }

    /// The corners of the block `(c0, r0)` of side `side` that lie on the grid
    /// share one key. A corner deferred in an earlier pass counts with the key
    /// of its representative (it lies inside a uniform tile), so that a
    /// uniform region stays deferred all the way down.
    fn corners_agree(&self, c0: u32, r0: u32, side: u32) -> bool {
        let mut key = None;
        for (c, r) in [
            (c0, r0),
            (c0 + side, r0),
            (c0, r0 + side),
            (c0 + side, r0 + side),
        ] {
            if c >= self.width || r >= self.height {
                continue;
            }
            let known = self
                .representative(c, r)
                .and_then(|i| self.keys[i as usize]);
            match (known, key) {
                (None, _) => return false,
                (Some(k), None) => key = Some(k),
                (Some(k), Some(first)) if k != first => return false,
                _ => {}
            }
        }
        true
    }

    /// The finished pixel that stands for `(col, row)` until it is computed:
    /// itself, else the corner of the smallest computed block containing it.
    pub fn representative(&self, col: u32, row: u32) -> Option<u32> {
        let mut s = 1;
        while s <= self.first_block {
            let i = self.index(col / s * s, row / s * s);
            if self.keys[i as usize].is_some() {
                return Some(i);
            }
            s *= 2;
        }
        None
    }
}

/// Boundary-only refinement for the session ([`TileRefiner`] in rounds):
/// each round issues the borders of the pending tiles; once they are all
/// back the tiles are settled (filled or cut) and the next round begins.
#[derive(Clone, Debug)]
pub struct TileSchedule {
    tiles: TileRefiner,
    width: u32,
    first_tile: u32,
    queue: VecDeque<u32>,
    pending: usize,
    ends: Vec<Option<EndState>>,
    computed: usize,
    /// "The same final configuration" at the engine's precision.
    tol: f64,
}

impl TileSchedule {
    pub fn new(width: u32, height: u32, precision: Precision) -> TileSchedule {
        let first_tile = first_tile(width, height);
        let mut schedule = TileSchedule {
            tiles: TileRefiner::new(width, height, first_tile),
            width,
            first_tile,
            queue: VecDeque::new(),
            pending: 0,
            ends: vec![None; width as usize * height as usize],
            computed: 0,
            tol: same_position_tol(precision),
        };
        schedule
            .queue
            .extend(schedule.tiles.wanted().into_iter().map(|k| k as u32));
        schedule
    }

    fn next(&mut self, max: usize) -> Vec<u32> {
        self.advance();
        let mut out = Vec::with_capacity(max.min(self.queue.len()));
        while out.len() < max {
            let Some(i) = self.queue.pop_front() else {
                break;
            };
            if self.ends[i as usize].is_none() {
                out.push(i);
            }
        }
        self.pending += out.len();
        out
    }

    /// A pixel of this round came back.
    fn finish(&mut self, index: u32, end: EndState) {
        if self.record(index, end) {
            self.pending = self.pending.saturating_sub(1);
        }
        self.advance();
    }

    /// A pixel known before it was issued (reused across an edit).
    fn known(&mut self, index: u32, end: EndState) {
        self.record(index, end);
    }

    fn record(&mut self, index: u32, end: EndState) -> bool {
        let k = index as usize;
        if self.ends[k].is_some() {
            return false;
        }
        self.ends[k] = Some(end);
        self.tiles.computed(k);
        self.computed += 1;
        true
    }

    /// Settle the tiles once a round is back, until there is work or none is left.
    fn advance(&mut self) {
        while self.queue.is_empty() && self.pending == 0 && !self.tiles.is_done() {
            let (ends, tol) = (&self.ends, self.tol);
            self.tiles.settle(|a, b| match (&ends[a], &ends[b]) {
                (Some(x), Some(y)) => x.same_as(y, tol),
                _ => false,
            });
            let wanted = self.tiles.wanted();
            self.queue.extend(
                wanted
                    .into_iter()
                    .filter(|&k| self.ends[k].is_none())
                    .map(|k| k as u32),
            );
        }
    }

    fn is_done(&self) -> bool {
        self.tiles.is_done() && self.pending == 0
    }

    /// The computed pixel that stands for `(col, row)`: itself, the pixel
    /// it is filled from, else the corner of its first tile.
    fn representative(&self, col: u32, row: u32) -> Option<u32> {
        let k = (row * self.width + col) as usize;
        if let Some(source) = self.tiles.source_of(k) {
            return Some(source as u32);
        }
        let t = self.first_tile;
        let corner = (row / t * t * self.width + col / t * t) as usize;
        self.ends[corner].is_some().then_some(corner as u32)
    }

    /// Per pixel: the computed pixel it is filled from.
    fn filled(&self) -> Vec<Option<usize>> {
        self.tiles.filled()
    }
}

/// Which pixels a session runs, and in what order.
#[derive(Clone, Debug)]
enum Schedule {
    /// Every pixel, coarse to fine ([`Refine::Full`]).
    Passes(Refiner),
    /// Tile borders, filled where they agree ([`Refine::Boundary`]).
    Tiles(Box<TileSchedule>),
}

impl Schedule {
    fn new(refine: Refine, width: u32, height: u32, precision: Precision) -> Schedule {
        match refine {
            Refine::Full => Schedule::Passes(Refiner::new(width, height)),
            Refine::Boundary => {
                Schedule::Tiles(Box::new(TileSchedule::new(width, height, precision)))
            }
        }
    }

    fn next(&mut self, max: usize) -> Vec<u32> {
        match self {
            Schedule::Passes(r) => r.next(max),
            Schedule::Tiles(t) => t.next(max),
        }
    }

    fn finish(&mut self, index: u32, outcome: &Outcome, end: impl FnOnce() -> EndState) {
        match self {
            Schedule::Passes(r) => r.finish(index, outcome),
            Schedule::Tiles(t) => t.finish(index, end()),
        }
    }

    fn known(&mut self, index: u32, outcome: &Outcome, end: impl FnOnce() -> EndState) {
        match self {
            Schedule::Passes(r) => r.known(index, outcome),
            Schedule::Tiles(t) => t.known(index, end()),
        }
    }

    fn is_done(&self) -> bool {
        match self {
            Schedule::Passes(r) => r.is_done(),
            Schedule::Tiles(t) => t.is_done(),
        }
    }

    fn representative(&self, col: u32, row: u32) -> Option<u32> {
        match self {
            Schedule::Passes(r) => r.representative(col, row),
            Schedule::Tiles(t) => t.representative(col, row),
        }
    }

    /// Whether pixel `k`, shown as `source`, is filled (not computed).
    /// Whether pixel `k` is filled from another pixel (not computed).
    fn is_filled(&self, k: u32) -> bool {
        match self {
            Schedule::Passes(_) => false,
            Schedule::Tiles(t) => t
                .tiles
                .source_of(k as usize)
                .is_some_and(|s| s != k as usize),
        }
    }

    fn filled(&self, pixels: usize) -> Vec<Option<usize>> {
        match self {
            Schedule::Passes(_) => vec![None; pixels],
            Schedule::Tiles(t) => t.filled(),
        }
    }

    fn progress(&self) -> Progress {
        match self {
            Schedule::Passes(r) => Progress {
                finished: r.finished(),
                computed: r.finished(),
                total: r.total(),
                block: r.block(),
                deferred: r.deferred(),
                done: r.is_done(),
            },
            Schedule::Tiles(t) => {
                let filled = t.tiles.filled_count();
                Progress {
                    finished: t.computed + filled,
                    computed: t.computed,
                    total: t.ends.len(),
                    block: 1,
                    deferred: 0,
                    done: t.is_done(),
                }
            }
        }
    }
}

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
    /// (the native worker thread, a browser's Web Worker).
    pub fn run(self, engine: &dyn Engine, cancel: &AtomicBool) -> ChunkDone {
        let results = if cancel.load(Ordering::Relaxed) {
            Ok(vec![None; self.pixels.len()])
        } else {
            let progress = |_: usize| {};
            let control = Control {
                progress: &progress,
                cancel,
            };
            Nudging::floor(self.nudges, self.precision)
                .run(
                    &self.system,
                    &self.protocol,
                    &self.initial,
                    engine,
                    &control,
                )
                .map_err(|e| e.to_string())
        };
        ChunkDone {
            generation: self.generation,
            pixels: self.pixels,
            results,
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

/// Where a session stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Pixels known: computed, or filled from a tile's border.
    pub finished: usize,
    /// Pixels computed (all of them under full refinement).
    pub computed: usize,
    pub total: usize,
    /// Block size of the pass now running; 1 in the last passes.
    pub block: u32,
    pub deferred: usize,
    pub done: bool,
}

/// The slice, pixels and nudged runs of a map before an edit.
type OldMap = (
    crate::scene::Slice,
    Vec<Option<PixelRecord>>,
    Vec<Vec<RunResult>>,
);

/// One scene being refined: its pixels, its catalogue, its worker.
pub struct Session {
    scene: Scene,
    generation: u64,
    refine: Refine,
    schedule: Schedule,
    pixels: Vec<Option<PixelRecord>>,
    /// Each finished pixel's nudged runs (empty without nudges).
    nudged: Vec<Vec<RunResult>>,
    catalogue: Catalogue,
    worker: Box<dyn Executor>,
    chunk: usize,
    error: Option<String>,
    started: Instant,
    elapsed: Option<Duration>,
    /// Chunks sent by this session, all generations (for tests and the status line).
    chunks_sent: u64,
    /// Pixels of this generation reused from the previous one.
    reused: usize,
}

impl Session {
    /// A session on `scene` computing every pixel with `engine`; pixels go
    /// to the worker in chunks of `chunk` (a few per CPU core; thousands on
    /// a GPU).
    pub fn new(
        scene: Scene,
        engine: Box<dyn Engine + Send>,
        chunk: usize,
        wake: Wake,
    ) -> Result<Session, BasinsError> {
        Self::with_refine(scene, engine, chunk, wake, Refine::Full)
    }

    /// [`Session::new`] with a choice of refinement (the explorer's default
    /// is [`Refine::Boundary`]).
    pub fn with_refine(
        scene: Scene,
        engine: Box<dyn Engine + Send>,
        chunk: usize,
        wake: Wake,
        refine: Refine,
    ) -> Result<Session, BasinsError> {
        Self::with_executor(scene, Box::new(Worker::spawn(engine, wake)), chunk, refine)
    }

    /// A session whose chunks run on `executor` (a front end's own, such as
    /// the browser's pool of Web Workers).
    pub fn with_executor(
        scene: Scene,
        worker: Box<dyn Executor>,
        chunk: usize,
        refine: Refine,
    ) -> Result<Session, BasinsError> {
        scene.check()?;
        let schedule = Schedule::new(
            refine,
            scene.slice.width,
            scene.slice.height,
            worker.precision(),
        );
        let mut s = Session {
            refine,
            schedule,
            pixels: vec![None; scene.slice.pixels()],
            nudged: vec![Vec::new(); scene.slice.pixels()],
            catalogue: Catalogue::new(&scene.system),
            scene,
            generation: 0,
            worker,
            chunk: chunk.max(1),
            error: None,
            started: Instant::now(),
            elapsed: None,
            chunks_sent: 0,
            reused: 0,
        };
        s.feed();
        Ok(s)
    }

    pub fn refine(&self) -> Refine {
        self.refine
    }

    /// Switch between full and boundary refinement (starts over).
    pub fn set_refine(&mut self, refine: Refine) {
        if refine != self.refine {
            self.refine = refine;
            self.restart();
        }
    }

    /// Pixels of the current map taken from the map before the last edit
    /// (same start, so the same run) instead of being computed again.
    pub fn reused(&self) -> usize {
        self.reused
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    pub fn generation(&self) -> u64 {
        self.generation
    }
    pub fn catalogue(&self) -> &Catalogue {
        &self.catalogue
    }
    pub fn engine(&self) -> String {
        self.worker.describe()
    }
    /// The engine's precision (what determinacy compares at).
    pub fn precision(&self) -> Precision {
        self.worker.precision()
    }
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
    pub fn chunks_sent(&self) -> u64 {
        self.chunks_sent
    }
    /// Wall time of the finished map (`None` while refining).
    pub fn elapsed(&self) -> Option<Duration> {
        self.elapsed
    }

    pub fn progress(&self) -> Progress {
        self.schedule.progress()
    }

    /// Replace the executor (a new backend or precision) and start over.
    pub fn set_executor(&mut self, executor: Box<dyn Executor>, chunk: usize) {
        self.worker.cancel();
        self.worker = executor;
        self.chunk = chunk.max(1);
        self.restart();
    }

    /// Change the scene: a change of the system, protocol or slice starts a new
    /// generation (stale work cancelled at once); a change of the view only
    /// repaints. A scene that fails its checks is refused and nothing changes.
    pub fn set_scene(&mut self, scene: Scene) -> Result<bool, BasinsError> {
        scene.check()?;
        let recompute = scene.system != self.scene.system
            || scene.protocol != self.scene.protocol
            || scene.slice != self.scene.slice;
        // A pan or zoom (or a new resolution) of the same slice keeps
        // every pixel whose start is a start of the old grid.
        let same_runs = scene.system == self.scene.system
            && scene.protocol == self.scene.protocol
            && scene.slice.free == self.scene.slice.free
            && scene.slice.partners == self.scene.slice.partners
            && scene.slice.nudges == self.scene.slice.nudges;
        let old = (recompute && same_runs).then(|| {
            (
                self.scene.slice.clone(),
                std::mem::take(&mut self.pixels),
                std::mem::take(&mut self.nudged),
            )
        });
        self.scene = scene;
        if recompute {
            self.restart_reusing(old);
        }
        Ok(recompute)
    }

    /// Drop every pixel and start again (new generation).
    pub fn restart(&mut self) {
        self.restart_reusing(None);
    }

    /// Start a new generation; with the old slice and its pixels, keep
    /// those whose start is a start of the new grid.
    fn restart_reusing(&mut self, old: Option<OldMap>) {
        self.worker.cancel();
        self.generation += 1;
        self.schedule = Schedule::new(
            self.refine,
            self.scene.slice.width,
            self.scene.slice.height,
            self.worker.precision(),
        );
        self.pixels = vec![None; self.scene.slice.pixels()];
        self.nudged = vec![Vec::new(); self.scene.slice.pixels()];
        self.reused = 0;
        // A new system needs a new catalogue; a new protocol or slice of the
        // same system keeps the numbers of what was seen.
        if self.catalogue.n != self.scene.system.n()
            || self.catalogue.sizes != self.scene.system.sizes()
        {
            self.catalogue = Catalogue::new(&self.scene.system);
        }
        if let Some((slice, pixels, nudged)) = old {
            self.reuse(&slice, pixels, nudged);
        }
        self.error = None;
        self.started = Instant::now();
        self.elapsed = None;
        self.feed();
    }

    /// Take over the computed pixels of `slice` (same system, protocol and
    /// partners) whose start is the start of a pixel of the current grid:
    /// to within 1e-9 of a pixel pitch, far below any pixel's extent (an
    /// exact pan computes the shifted window's starts with an ulp of
    /// rounding). A reused record keeps the start it was run from.
    fn reuse(
        &mut self,
        slice: &crate::scene::Slice,
        pixels: Vec<Option<PixelRecord>>,
        nudged: Vec<Vec<RunResult>>,
    ) {
        let new = self.scene.slice.clone();
        let (ow, oh) = (slice.width, slice.height);
        let pitch = [
            (slice.window[1] - slice.window[0]) / f64::from(ow),
            (slice.window[3] - slice.window[2]) / f64::from(oh),
        ];
        let tol = 1e-9 * pitch[0].min(pitch[1]);
        let mut pixels = pixels;
        let mut nudged = nudged;
        for row in 0..new.height {
            for col in 0..new.width {
                let start = new.pixel_start(col, row);
                // The old pixel whose cell holds this start (row 0 at the top).
                let oc = ((start[0] - slice.window[0]) / pitch[0]).floor();
                let or = ((slice.window[3] - start[1]) / pitch[1]).floor();
                if !(oc >= 0.0 && or >= 0.0 && oc < f64::from(ow) && or < f64::from(oh)) {
                    continue;
                }
                let k_old = or as usize * ow as usize + oc as usize;
                let Some(record) = pixels[k_old].take() else {
                    continue;
                };
                let near = (record.start[0] - start[0]).abs() <= tol
                    && (record.start[1] - start[1]).abs() <= tol;
                if !near || record.run.is_none() || record.filled {
                    pixels[k_old] = Some(record);
                    continue;
                }
                let k = (row * new.width + col) as usize;
                let system = &self.scene.system;
                let run = record.run.as_ref().expect("checked above");
                self.schedule
                    .known(k as u32, &record.outcome, || EndState::of(system, run));
                self.pixels[k] = Some(PixelRecord { col, row, ..record });
                self.nudged[k] = std::mem::take(&mut nudged[k_old]);
                self.reused += 1;
            }
        }
    }

    /// Queue at the worker every pixel the refinement can hand out now
    /// (the rest of its round), in chunks: the worker then runs until the
    /// round is over without waiting for a frame, and an edit cancels the
    /// queued chunks at once.
    fn feed(&mut self) {
        if self.error.is_some() {
            return;
        }
        loop {
            let pixels = self.schedule.next(self.chunk);
            if pixels.is_empty() {
                break;
            }
            let w = self.scene.slice.width;
            let mut initial = Vec::with_capacity(pixels.len() * 2 * self.scene.system.n());
            for &i in &pixels {
                let start = self.scene.slice.pixel_start(i % w, i / w);
                initial.extend(self.scene.slice.initial_condition(start));
            }
            let chunk = Chunk {
                generation: self.generation,
                system: self.scene.system.clone(),
                protocol: self.scene.protocol,
                pixels,
                initial,
                nudges: self.scene.slice.nudges as usize,
                precision: self.worker.precision(),
            };
            if let Err(e) = self.worker.submit(chunk) {
                self.error = Some(e.to_string());
                break;
            }
            self.chunks_sent += 1;
        }
    }

    /// Take in what the worker finished; true if any pixel changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = false;
        while let Some(done) = self.worker.try_recv() {
            changed |= self.accept(done);
        }
        self.feed();
        changed
    }

    /// Block until the worker sends something or `timeout` passes; for
    /// headless callers (tests, the screenshot mode) that have no frame loop.
    pub fn poll_blocking(&mut self, timeout: Duration) -> bool {
        match self.worker.recv_timeout(timeout) {
            Some(done) => {
                let changed = self.accept(done);
                self.poll() || changed
            }
            None => false,
        }
    }

    /// Run until the map is complete (or an error, or `timeout`).
    pub fn run_to_end(&mut self, timeout: Duration) -> Result<(), BasinsError> {
        let deadline = Instant::now() + timeout;
        while !self.progress().done {
            if let Some(e) = &self.error {
                return Err(BasinsError::invalid(e.clone()));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(BasinsError::invalid(format!(
                    "the map did not finish within {timeout:?}"
                )));
            }
            self.poll_blocking(left.min(Duration::from_millis(200)));
        }
        Ok(())
    }

    fn accept(&mut self, done: ChunkDone) -> bool {
        if done.generation != self.generation {
            return false;
        }
        let runs = match done.results {
            Ok(r) => r,
            Err(e) => {
                self.error = Some(e);
                return true;
            }
        };
        let Some(runs) = runs.into_iter().collect::<Option<Vec<_>>>() else {
            // Only a cancel leaves pixels unfinished, and a cancel comes with a
            // new generation, so this chunk would have been dropped above.
            self.error = Some("the engine left pixels unfinished".into());
            return true;
        };
        let (own, nudged): (Vec<RunResult>, Vec<Vec<RunResult>>) = runs.into_iter().unzip();
        let own: Vec<Option<RunResult>> = own.into_iter().map(Some).collect();
        let classified = classify_runs(&mut self.catalogue, &own);
        let w = self.scene.slice.width;
        let precision = self.worker.precision();
        for (((&i, run), nudged), (outcome, n_rattlers)) in
            done.pixels.iter().zip(own).zip(nudged).zip(classified)
        {
            let (col, row) = (i % w, i / w);
            let run = run.expect("every run finished");
            let system = &self.scene.system;
            self.schedule
                .finish(i, &outcome, || EndState::of(system, &run));
            let determinacy = (!nudged.is_empty())
                .then(|| determinacy::of_runs(&self.scene.system, &run, &nudged, precision));
            self.pixels[i as usize] = Some(PixelRecord {
                col,
                row,
                start: self.scene.slice.pixel_start(col, row),
                run: Some(run),
                outcome,
                n_rattlers,
                determinacy,
                filled: false,
            });
            self.nudged[i as usize] = nudged;
        }
        if self.schedule.is_done() && self.elapsed.is_none() {
            self.elapsed = Some(self.started.elapsed());
        }
        true
    }

    /// The computed record of pixel `(col, row)`, if it is finished.
    pub fn pixel(&self, col: u32, row: u32) -> Option<&PixelRecord> {
        let w = self.scene.slice.width;
        if col >= w || row >= self.scene.slice.height {
            return None;
        }
        self.pixels[(row * w + col) as usize].as_ref()
    }

    /// The computed pixel that `(col, row)` is filled from, when boundary
    /// refinement filled it without computing it.
    pub fn filled_from(&self, col: u32, row: u32) -> Option<(u32, u32)> {
        let w = self.scene.slice.width;
        if col >= w || row >= self.scene.slice.height {
            return None;
        }
        let k = row * w + col;
        match &self.schedule {
            Schedule::Tiles(t) => t
                .tiles
                .source_of(k as usize)
                .filter(|&s| s != k as usize)
                .map(|s| (s as u32 % w, s as u32 / w)),
            Schedule::Passes(_) => None,
        }
    }

    /// Every finished pixel.
    pub fn finished_pixels(&self) -> impl Iterator<Item = &PixelRecord> {
        self.pixels.iter().flatten()
    }

    /// Every pixel in row-major order, `None` where not finished.
    pub fn pixel_slots(&self) -> &[Option<PixelRecord>] {
        &self.pixels
    }

    /// The map as shown: every pixel, those not yet computed standing in for
    /// by their representative (coarser pass); `run: None` before any.
    pub fn display_pixels(&self) -> Vec<PixelRecord> {
        let (w, h) = (self.scene.slice.width, self.scene.slice.height);
        let mut out = Vec::with_capacity(self.pixels.len());
        for row in 0..h {
            for col in 0..w {
                let source = self.schedule.representative(col, row);
                let rec = source.and_then(|i| self.pixels[i as usize].as_ref());
                let filled = self.schedule.is_filled(row * w + col);
                out.push(match rec {
                    Some(r) => PixelRecord {
                        col,
                        row,
                        start: self.scene.slice.pixel_start(col, row),
                        filled,
                        ..r.clone()
                    },
                    None => PixelRecord {
                        col,
                        row,
                        start: self.scene.slice.pixel_start(col, row),
                        run: None,
                        outcome: Outcome::NotJammed,
                        n_rattlers: None,
                        determinacy: None,
                        filled: false,
                    },
                });
            }
        }
        out
    }

    /// The map as `basins map` computes it: the runs in row-major order
    /// classified into a fresh catalogue, so that packing and microstate
    /// numbers (and colours) are those of the batch order. Once every pixel is
    /// finished it is exactly `basins map`'s; before, the pixels not yet
    /// computed are "not run", as in an interrupted `basins map`.
    pub fn map_for_export(&self) -> BasinMap {
        let runs: Vec<Option<RunResult>> = self
            .pixels
            .iter()
            .map(|p| p.as_ref().and_then(|p| p.run.clone()))
            .collect();
        let mut map = BasinMap::from_runs(
            &self.scene,
            self.engine(),
            &runs,
            &self.nudged,
            Catalogue::new(&self.scene.system),
            self.elapsed.unwrap_or_default(),
            self.worker.precision(),
        );
        map.fill(&self.schedule.filled(self.pixels.len()));
        map
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.worker.cancel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::classify::Microstate;

    fn stable(id: usize) -> Outcome {
        Outcome::Stable {
            microstate: Microstate {
                packing: 0,
                polarization: 0,
                permutation: id,
            },
            id,
        }
    }

    /// Drive a refiner to the end with `truth(col, row)` as the outcome.
    fn drive(w: u32, h: u32, truth: impl Fn(u32, u32) -> Outcome) -> (Vec<u32>, Refiner) {
        let mut r = Refiner::new(w, h);
        let mut order = Vec::new();
        loop {
            let next = r.next(5);
            if next.is_empty() {
                break;
            }
            for i in next {
                order.push(i);
                r.finish(i, &truth(i % w, i / w));
            }
        }
        (order, r)
    }

    #[test]
    fn every_pixel_is_computed_once() {
        for (w, h) in [(1, 1), (3, 7), (8, 8), (32, 32), (33, 17)] {
            let (order, r) = drive(w, h, |c, _| stable((c > w / 2) as usize));
            let mut sorted = order.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), order.len(), "{w}x{h}: a pixel ran twice");
            assert_eq!(order.len(), (w * h) as usize, "{w}x{h}: a pixel never ran");
            assert!(r.is_done());
        }
    }

    #[test]
    fn first_pass_is_coarse_and_uniform_tiles_wait() {
        let (w, h) = (32, 32);
        let r = Refiner::new(w, h);
        assert_eq!(r.first_block(), 8);
        // A map of one microstate: after the 4x4 first pass every tile agrees,
        // so every other pixel is deferred to the fill pass.
        let (order, r) = drive(w, h, |_, _| stable(0));
        assert_eq!(r.deferred(), (w * h) as usize - 16);
        assert!(
            order[..16]
                .iter()
                .all(|i| (i % w) % 8 == 0 && (i / w) % 8 == 0)
        );
        // With a boundary (left half / right half), tiles across it refine first.
        let (order, _) = drive(w, h, |c, _| stable((c >= 13) as usize));
        let pos = |c: u32, r: u32| order.iter().position(|&i| i == r * w + c).unwrap();
        assert!(
            pos(12, 4) < pos(2, 4),
            "boundary pixel waited for a uniform tile"
        );
    }

    #[test]
    fn representative_falls_back_to_the_coarse_corner() {
        let mut r = Refiner::new(16, 16);
        let first = r.next(100);
        assert_eq!(first.len(), 16);
        assert_eq!(r.representative(5, 6), None);
        for i in first {
            r.finish(i, &stable(0));
        }
        assert_eq!(r.representative(5, 6), Some(4 * 16 + 4));
        assert_eq!(r.representative(3, 3), Some(0));
    }
}
