//! The explorer's compute side, free of any UI: the coarse-to-fine refinement
//! scheduler ([`Refiner`]), the worker thread that drives an [`Engine`]
//! ([`Worker`]), and the [`Session`] that joins them to the pixels of one scene.
//!
//! Every edit of the scene starts a new *generation*: the worker's cancel flag
//! of the old one is set at once (the engines stop at their next check) and
//! whatever the old generation still sends back is dropped.
//!
//! The pieces: [`schedule`] (which pixels, in what order), [`jobs`] (chunks
//! and the executors that run them), and here the [`Session`] itself.

mod jobs;
mod schedule;

pub use jobs::{Chunk, ChunkDone, Executor, Wake, Worker};
use schedule::Schedule;
pub use schedule::{FIRST_PASS_SIDE, Progress, Refiner, TileSchedule};

use std::time::Duration;
use web_time::Instant;

use crate::engine::Engine;
use crate::error::BasinsError;
use crate::model::classify::classify_runs;
use crate::model::classify::{Catalogue, Outcome};
use crate::model::nudge::EndState;
use crate::model::{Precision, RunResult};
use crate::scene::Scene;
use crate::study::determinacy::{self};
use crate::study::map::{BasinMap, PixelRecord};
use crate::study::refine::Refine;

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
    /// (the rest of its round), in chunks of at most the executor's chunk
    /// size, equal, and at least one per thread of the executor: it then
    /// runs until the round is over without waiting for a frame, no thread
    /// idles while another has a long queue, and an edit cancels the
    /// queued chunks at once.
    fn feed(&mut self) {
        if self.error.is_some() {
            return;
        }
        let round = self.schedule.next(usize::MAX);
        if round.is_empty() {
            return;
        }
        let pieces = round
            .len()
            .div_ceil(self.chunk)
            .max(self.worker.parallelism())
            .min(round.len());
        let per = round.len().div_ceil(pieces);
        for pixels in round.chunks(per) {
            let pixels = pixels.to_vec();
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
