//! Boundary-only refinement of a map (`--refine boundary`): the grid is cut
//! into tiles; a tile whose border pixels all reach one final configuration
//! is *filled* from its corner without running its interior, and a tile
//! with differing borders is cut in four (the cuts share their edges) until
//! no interior is left. A filled pixel is marked as such everywhere (the
//! CSV's `computed`, the summary, `--show-filled`): nothing pretends to be
//! computed. The known failure: an island of another outcome that lies
//! wholly inside a tile and touches none of its border pixels is filled over.

use serde::{Deserialize, Serialize};

/// How much of a map is run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Refine {
    /// Every pixel.
    #[default]
    Full,
    /// Tile borders, subdivided only where they differ.
    Boundary,
}

impl crate::Choice for Refine {
    const ALL: &'static [Self] = &[Refine::Full, Refine::Boundary];
    fn name(self) -> &'static str {
        match self {
            Refine::Full => "full",
            Refine::Boundary => "boundary",
        }
    }
    fn help(self) -> &'static str {
        match self {
            Refine::Full => "run every pixel",
            Refine::Boundary => {
                "run tile borders; fill a tile whose border agrees (misses islands inside a tile)"
            }
        }
    }
}

/// Side of the first tiles, in pixels, for a `width x height` map: a
/// quarter of the longer side, between 8 and 64. The first borders cost
/// about `2 max(w, h)^2 / tile` pixels, so a tile that grows with the grid
/// keeps their share falling as the resolution rises (16 at 64 x 64: 30%
/// of the map was first borders at 128 x 128 with 16); a coarse grid keeps
/// small tiles, as an island must cross a border to be seen.
pub fn first_tile(width: u32, height: u32) -> u32 {
    (width.max(height) / 4).clamp(8, 64)
}

/// Inclusive pixel ranges of a tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tile {
    c0: u32,
    c1: u32,
    r0: u32,
    r1: u32,
}

impl Tile {
    fn has_interior(&self) -> bool {
        self.c1 > self.c0 + 1 && self.r1 > self.r0 + 1
    }
}

/// The state of a boundary refinement: which pixels to run next, and which
/// pixels are filled from which.
#[derive(Clone, Debug)]
pub struct TileRefiner {
    width: u32,
    pending: Vec<Tile>,
    /// Per pixel: `Some(k)` once known, `k` itself when computed, else the
    /// computed pixel it is filled from.
    source: Vec<Option<usize>>,
}

/// Tile corners along one axis of `n` pixels: `0, t, 2t, ..., n - 1`.
fn cuts(n: u32, t: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (0..n.saturating_sub(1))
        .step_by(t.max(1) as usize)
        .collect();
    v.push(n - 1);
    v.dedup();
    v
}

impl TileRefiner {
    pub fn new(width: u32, height: u32, first_tile: u32) -> TileRefiner {
        let (cs, rs) = (cuts(width, first_tile), cuts(height, first_tile));
        let span = |v: &[u32]| -> Vec<(u32, u32)> {
            if v.len() == 1 {
                vec![(v[0], v[0])]
            } else {
                v.windows(2).map(|w| (w[0], w[1])).collect()
            }
        };
        let mut pending = Vec::new();
        for &(r0, r1) in &span(&rs) {
            for &(c0, c1) in &span(&cs) {
                pending.push(Tile { c0, c1, r0, r1 });
            }
        }
        TileRefiner {
            width,
            pending,
            source: vec![None; (width * height) as usize],
        }
    }

    fn index(&self, c: u32, r: u32) -> usize {
        (r * self.width + c) as usize
    }

    fn border(&self, t: &Tile) -> Vec<usize> {
        let mut out = Vec::new();
        for r in t.r0..=t.r1 {
            for c in t.c0..=t.c1 {
                if r == t.r0 || r == t.r1 || c == t.c0 || c == t.c1 {
                    out.push(self.index(c, r));
                }
            }
        }
        out
    }

    /// The pixels to run before the pending tiles can be settled (each once,
    /// in pixel order).
    pub fn wanted(&self) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .pending
            .iter()
            .flat_map(|t| self.border(t))
            .filter(|&k| self.source[k].is_none())
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Pixel `k` was run.
    pub fn computed(&mut self, k: usize) {
        self.source[k] = Some(k);
    }

    /// Settle every pending tile whose border is known: `same(a, b)` says
    /// whether computed pixels `a` and `b` reached one final configuration.
    pub fn settle(&mut self, same: impl Fn(usize, usize) -> bool) {
        let mut next = Vec::new();
        for t in std::mem::take(&mut self.pending) {
            let border = self.border(&t);
            if border.iter().any(|&k| self.source[k] != Some(k)) {
                next.push(t); // not run yet (an interrupt): keep it
                continue;
            }
            if !t.has_interior() {
                continue;
            }
            let first = border[0];
            if border.iter().all(|&k| same(first, k)) {
                for r in t.r0 + 1..t.r1 {
                    for c in t.c0 + 1..t.c1 {
                        let k = self.index(c, r);
                        if self.source[k].is_none() {
                            self.source[k] = Some(first);
                        }
                    }
                }
            } else {
                let (cm, rm) = ((t.c0 + t.c1) / 2, (t.r0 + t.r1) / 2);
                for (c0, c1) in [(t.c0, cm), (cm, t.c1)] {
                    for (r0, r1) in [(t.r0, rm), (rm, t.r1)] {
                        next.push(Tile { c0, c1, r0, r1 });
                    }
                }
            }
        }
        self.pending = next;
    }

    pub fn is_done(&self) -> bool {
        self.pending.is_empty()
    }

    /// Pixels filled so far (not computed).
    pub fn filled_count(&self) -> usize {
        self.source
            .iter()
            .enumerate()
            .filter(|&(k, s)| s.is_some_and(|from| from != k))
            .count()
    }

    /// The computed pixel that pixel `k` is (itself) or is filled from, if
    /// either is known yet.
    pub fn source_of(&self, k: usize) -> Option<usize> {
        self.source[k]
    }

    /// Per pixel: the computed pixel it is filled from (`None` for a computed
    /// pixel or one not reached).
    pub fn filled(&self) -> Vec<Option<usize>> {
        self.source
            .iter()
            .enumerate()
            .map(|(k, s)| s.filter(|&from| from != k))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drive a refiner to the end on `truth(col, row)`; returns it and the
    /// pixels it ran.
    fn drive(w: u32, h: u32, truth: impl Fn(u32, u32) -> u32) -> (TileRefiner, usize) {
        let mut r = TileRefiner::new(w, h, first_tile(w, h));
        let mut ran = 0;
        while !r.is_done() {
            let want = r.wanted();
            ran += want.len();
            for k in want {
                r.computed(k);
            }
            let at = |k: usize| truth(k as u32 % w, k as u32 / w);
            r.settle(|a, b| at(a) == at(b));
        }
        (r, ran)
    }

    #[test]
    fn every_pixel_is_computed_or_filled_with_the_truth_of_a_smooth_map() {
        for (w, h) in [(1, 1), (2, 3), (5, 5), (17, 9), (64, 64), (100, 37)] {
            let truth = |c: u32, r: u32| (2 * c + r > w) as u32;
            let (r, ran) = drive(w, h, truth);
            let filled = r.filled();
            let mut known = 0;
            for (k, from) in filled.iter().enumerate() {
                let (c, row) = (k as u32 % w, k as u32 / w);
                match *from {
                    Some(from) => {
                        assert_eq!(truth(from as u32 % w, from as u32 / w), truth(c, row));
                        known += 1;
                    }
                    None => assert_eq!(
                        r.source[k],
                        Some(k),
                        "{w}x{h}: pixel {k} neither run nor filled"
                    ),
                }
            }
            assert_eq!(known + ran, (w * h) as usize, "{w}x{h}: a pixel ran twice");
        }
    }

    #[test]
    fn a_uniform_map_runs_only_the_first_tile_borders() {
        let (r, ran) = drive(64, 64, |_, _| 0);
        // 16-pixel tiles at 64 x 64: 5 lines of 64 each way, shared
        // crossings once.
        assert_eq!(first_tile(64, 64), 16);
        assert_eq!(ran, 5 * 64 + 5 * 64 - 25);
        assert!(r.is_done());
        // A boundary costs about its length times the log of the tile side.
        let (_, ran) = drive(128, 128, |c, _| (c >= 77) as u32);
        assert!(ran < 128 * 128 / 4, "{ran}");
    }

    #[test]
    fn an_island_inside_a_tile_is_missed_and_one_on_a_border_is_found() {
        // Pixel (5, 5) differs: inside the first 8-pixel tile (32 x 32),
        // off every border, so it is filled over (the known failure).
        let (r, _) = drive(32, 32, |c, row| (c == 5 && row == 5) as u32);
        assert!(r.filled()[5 * 32 + 5].is_some());
        // On the border (column 0 of the tile at 16): found, and the
        // tiles around it are cut until it is isolated.
        assert_eq!(first_tile(32, 32), 8);
        let (r, _) = drive(32, 32, |c, row| (c == 16 && row == 5) as u32);
        assert!(r.filled()[5 * 32 + 16].is_none());
    }
}
