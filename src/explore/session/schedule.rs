//! Which pixels a session runs, and in what order: the coarse-to-fine
//! refinement ([`Refiner`]), boundary-only tiles ([`TileSchedule`]), and
//! the [`Schedule`] that picks one for a session.

use std::collections::VecDeque;

use crate::model::Precision;
use crate::model::classify::Outcome;
use crate::model::nudge::{EndState, same_position_tol};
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

    pub(super) fn index(&self, col: u32, row: u32) -> u32 {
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
    pub(super) fn advance_pass(&mut self) {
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
    pub(super) fn corners_agree(&self, c0: u32, r0: u32, side: u32) -> bool {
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
    pub(super) tiles: TileRefiner,
    pub(super) width: u32,
    pub(super) first_tile: u32,
    pub(super) queue: VecDeque<u32>,
    pub(super) pending: usize,
    pub(super) ends: Vec<Option<EndState>>,
    pub(super) computed: usize,
    /// "The same final configuration" at the engine's precision.
    pub(super) tol: f64,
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

    pub(super) fn next(&mut self, max: usize) -> Vec<u32> {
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
    pub(super) fn finish(&mut self, index: u32, end: EndState) {
        if self.record(index, end) {
            self.pending = self.pending.saturating_sub(1);
        }
        self.advance();
    }

    /// A pixel known before it was issued (reused across an edit).
    pub(super) fn known(&mut self, index: u32, end: EndState) {
        self.record(index, end);
    }

    pub(super) fn record(&mut self, index: u32, end: EndState) -> bool {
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
    pub(super) fn advance(&mut self) {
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

    pub(super) fn is_done(&self) -> bool {
        self.tiles.is_done() && self.pending == 0
    }

    /// The computed pixel that stands for `(col, row)`: itself, the pixel
    /// it is filled from, else the corner of its first tile.
    pub(super) fn representative(&self, col: u32, row: u32) -> Option<u32> {
        let k = (row * self.width + col) as usize;
        if let Some(source) = self.tiles.source_of(k) {
            return Some(source as u32);
        }
        let t = self.first_tile;
        let corner = (row / t * t * self.width + col / t * t) as usize;
        self.ends[corner].is_some().then_some(corner as u32)
    }

    /// Per pixel: the computed pixel it is filled from.
    pub(super) fn filled(&self) -> Vec<Option<usize>> {
        self.tiles.filled()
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

/// Which pixels a session runs, and in what order.
#[derive(Clone, Debug)]
pub(super) enum Schedule {
    /// Every pixel, coarse to fine ([`Refine::Full`]).
    Passes(Refiner),
    /// Tile borders, filled where they agree ([`Refine::Boundary`]).
    Tiles(Box<TileSchedule>),
}

impl Schedule {
    pub(super) fn new(refine: Refine, width: u32, height: u32, precision: Precision) -> Schedule {
        match refine {
            Refine::Full => Schedule::Passes(Refiner::new(width, height)),
            Refine::Boundary => {
                Schedule::Tiles(Box::new(TileSchedule::new(width, height, precision)))
            }
        }
    }

    pub(super) fn next(&mut self, max: usize) -> Vec<u32> {
        match self {
            Schedule::Passes(r) => r.next(max),
            Schedule::Tiles(t) => t.next(max),
        }
    }

    pub(super) fn finish(&mut self, index: u32, outcome: &Outcome, end: impl FnOnce() -> EndState) {
        match self {
            Schedule::Passes(r) => r.finish(index, outcome),
            Schedule::Tiles(t) => t.finish(index, end()),
        }
    }

    pub(super) fn known(&mut self, index: u32, outcome: &Outcome, end: impl FnOnce() -> EndState) {
        match self {
            Schedule::Passes(r) => r.known(index, outcome),
            Schedule::Tiles(t) => t.known(index, end()),
        }
    }

    pub(super) fn is_done(&self) -> bool {
        match self {
            Schedule::Passes(r) => r.is_done(),
            Schedule::Tiles(t) => t.is_done(),
        }
    }

    pub(super) fn representative(&self, col: u32, row: u32) -> Option<u32> {
        match self {
            Schedule::Passes(r) => r.representative(col, row),
            Schedule::Tiles(t) => t.representative(col, row),
        }
    }

    /// Whether pixel `k`, shown as `source`, is filled (not computed).
    /// Whether pixel `k` is filled from another pixel (not computed).
    pub(super) fn is_filled(&self, k: u32) -> bool {
        match self {
            Schedule::Passes(_) => false,
            Schedule::Tiles(t) => t
                .tiles
                .source_of(k as usize)
                .is_some_and(|s| s != k as usize),
        }
    }

    pub(super) fn filled(&self, pixels: usize) -> Vec<Option<usize>> {
        match self {
            Schedule::Passes(_) => vec![None; pixels],
            Schedule::Tiles(t) => t.filled(),
        }
    }

    pub(super) fn progress(&self) -> Progress {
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
