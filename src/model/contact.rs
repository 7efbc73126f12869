//! Contacts, energy and forces of docs/model.md ("Interactions").
//!
//! CPU twin of `shaders/shared/forces.wgsl`: same contact order (pairs `i < j`
//! in row order, then the four walls of each disk), same expressions, so the
//! GPU kernels can be held line by line against this file.

use super::lanes::{self, F64s, LaneKind};

/// Pairs closer than this fraction of their contact diameter are coincident:
/// their normal is `+x` on the lower label (never NaN).
pub const COINCIDENT: f64 = 1e-12;

/// One contact with positive overlap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contact {
    /// Disks `i < j`.
    Pair { i: usize, j: usize },
    /// Disk `i` and a wall.
    Wall { i: usize, wall: Wall },
}

/// The four walls of the unit box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wall {
    Left,
    Right,
    Bottom,
    Top,
}

impl Wall {
    pub const ALL: [Wall; 4] = [Wall::Left, Wall::Right, Wall::Bottom, Wall::Top];

    /// Signed centre-to-wall distance (negative outside the box).
    #[inline(always)]
    pub fn distance(self, x: f64, y: f64) -> f64 {
        match self {
            Wall::Left => x,
            Wall::Right => 1.0 - x,
            Wall::Bottom => y,
            Wall::Top => 1.0 - y,
        }
    }

    /// Coordinate index (0 = x, 1 = y) and sign of the inward normal.
    #[inline(always)]
    pub fn normal(self) -> (usize, f64) {
        match self {
            Wall::Left => (0, 1.0),
            Wall::Right => (0, -1.0),
            Wall::Bottom => (1, 1.0),
            Wall::Top => (1, -1.0),
        }
    }
}

/// Unit normal on `i` of the pair `i < j` and the centre distance.
#[inline(always)]
pub fn pair_normal(dx: f64, dy: f64, r: f64, sigma_ij: f64) -> (f64, f64) {
    if r < COINCIDENT * sigma_ij {
        (1.0, 0.0)
    } else {
        (dx / r, dy / r)
    }
}

/// Forces `F = -grad V` into `f` (overwritten); returns whether any contact exists.
///
/// `x` holds `(x_0, y_0, x_1, y_1, ...)`, `sigma` the current diameters.
#[inline]
pub fn forces(x: &[f64], sigma: &[f64], f: &mut [f64]) -> bool {
    forces_n(sigma.len(), x, sigma, f)
}

/// [`forces`] for the first `n` disks.
#[inline(always)]
pub fn forces_n(n: usize, x: &[f64], sigma: &[f64], f: &mut [f64]) -> bool {
    let (x, sigma, f) = (&x[..2 * n], &sigma[..n], &mut f[..2 * n]);
    f.iter_mut().for_each(|v| *v = 0.0);
    let mut touching = false;
    for i in 0..n {
        for j in i + 1..n {
            touching |= add_pair_force(x, sigma, f, i, j);
        }
        touching |= add_wall_forces(x, sigma, f, i);
    }
    touching
}

/// Adds the force of the pair `i < j` to `f`; whether they touch.
#[inline(always)]
fn add_pair_force(x: &[f64], sigma: &[f64], f: &mut [f64], i: usize, j: usize) -> bool {
    let dx = x[2 * i] - x[2 * j];
    let dy = x[2 * i + 1] - x[2 * j + 1];
    let sij = 0.5 * (sigma[i] + sigma[j]);
    let r2 = dx * dx + dy * dy;
    // Cheap reject before the square root: most pairs are apart.
    if r2 >= sij * sij {
        return false;
    }
    let r = r2.sqrt();
    let delta = sij - r;
    if delta <= 0.0 {
        return false;
    }
    let (nx, ny) = pair_normal(dx, dy, r, sij);
    let mag = delta / (sij * sij);
    f[2 * i] += mag * nx;
    f[2 * i + 1] += mag * ny;
    f[2 * j] -= mag * nx;
    f[2 * j + 1] -= mag * ny;
    true
}

/// Adds the forces of the walls on disk `i` to `f`; whether any touches.
#[inline(always)]
fn add_wall_forces(x: &[f64], sigma: &[f64], f: &mut [f64], i: usize) -> bool {
    let si = sigma[i];
    add_walls(x, 0.5 * si, si * si, f, i)
}

/// [`add_wall_forces`] given disk `i`'s `sigma_i / 2` and `sigma_i^2`.
#[inline(always)]
fn add_walls(x: &[f64], half_sigma: f64, sigma2: f64, f: &mut [f64], i: usize) -> bool {
    let (xi, yi) = (x[2 * i], x[2 * i + 1]);
    let mut touching = false;
    for wall in Wall::ALL {
        let delta = half_sigma - wall.distance(xi, yi);
        if delta > 0.0 {
            touching = true;
            let (axis, sign) = wall.normal();
            f[2 * i + axis] += sign * delta / sigma2;
        }
    }
    touching
}

/// From this many disks on, the CPU finder evaluates forces through a
/// [`NeighbourList`]. Measured MD steps/s of the full loop over the list's
/// (`basins bench --n 16,32,64,100`, one core, docs/gpu.md): 0.65x to 1.3x at
/// N = 16 (noise), 0.44x at N = 32, 0.22x at 64, 0.25x at 100; below 16 the
/// list's bookkeeping costs what it saves.
pub const NEIGHBOUR_LIST_MIN_N: usize = 16;

/// A Verlet list of the pairs that can touch, for large N.
///
/// Exact, not approximate: a pair left out was at least `skin` apart (beyond
/// contact) when the list was built, and the list is rebuilt before twice the
/// largest displacement plus the growth of the diameters can use up that skin.
/// Pairs are kept in the full loop's row order (`i < j`, `j` rising) and each
/// disk's walls follow its pairs, so [`forces_listed`] adds the same terms in
/// the same order as [`forces_n`]: the forces are bitwise equal.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// `partners[start[i]..start[i + 1]]` are the `j > i` listed for disk `i`.
    start: Vec<usize>,
    partners: Vec<usize>,
    /// The same pairs as [`forces_listed_lanes`] walks them.
    blocks: PairBlocks,
    /// Positions and diameters when the list was built.
    x_built: Vec<f64>,
    sigma_built: Vec<f64>,
    skin: f64,
    rebuilds: u64,
}

impl NeighbourList {
    /// Skin as a fraction of the largest diameter: a larger skin lists more
    /// pairs, a smaller one rebuilds more often; 0.3 keeps rebuilds to about
    /// one per 30 compression steps at `dphi = 1e-2` and about 2.5 partners
    /// per disk beyond its contacts.
    pub const SKIN: f64 = 0.3;

    /// How many times the list was (re)built.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Listed pairs (for tests and diagnostics).
    pub fn len(&self) -> usize {
        self.partners.len()
    }

    pub fn is_empty(&self) -> bool {
        self.partners.is_empty()
    }

    /// Whether the list still holds every pair that can touch at `x`, `sigma`.
    fn covers(&self, n: usize, x: &[f64], sigma: &[f64]) -> bool {
        if self.start.len() != n + 1 {
            return false;
        }
        let mut max_d2: f64 = 0.0;
        for (now, then) in x[..2 * n].chunks_exact(2).zip(self.x_built.chunks_exact(2)) {
            let (dx, dy) = (now[0] - then[0], now[1] - then[1]);
            max_d2 = max_d2.max(dx * dx + dy * dy);
        }
        let mut growth: f64 = 0.0;
        for (now, then) in sigma[..n].iter().zip(&self.sigma_built) {
            growth = growth.max(now - then);
        }
        // 10% of the skin is kept back for rounding in the distance tests;
        // a NaN anywhere fails the comparison and forces a rebuild.
        2.0 * max_d2.sqrt() + growth < 0.9 * self.skin
    }

    fn rebuild(&mut self, n: usize, x: &[f64], sigma: &[f64]) {
        let sigma_max = sigma[..n].iter().fold(0.0f64, |m, &s| m.max(s));
        self.skin = Self::SKIN * sigma_max;
        self.start.clear();
        self.partners.clear();
        self.blocks.sigma.clear();
        for i in 0..n {
            self.start.push(self.partners.len());
            let (xi, yi) = (x[2 * i], x[2 * i + 1]);
            for j in i + 1..n {
                let dx = xi - x[2 * j];
                let dy = yi - x[2 * j + 1];
                let reach = 0.5 * (sigma[i] + sigma[j]) + self.skin;
                if dx * dx + dy * dy < reach * reach {
                    self.partners.push(j);
                }
            }
        }
        self.start.push(self.partners.len());
        self.x_built.clear();
        self.x_built.extend_from_slice(&x[..2 * n]);
        self.sigma_built.clear();
        self.sigma_built.extend_from_slice(&sigma[..n]);
        self.rebuilds += 1;
    }

    /// [`Self::covers`] with the displacements `V::WIDTH` disks at a time:
    /// the same answer (a maximum is the same in any order, and the lanes
    /// pass over NaN as `f64::max` does).
    #[inline(always)]
    fn covers_lanes<V: F64s>(&self, n: usize, x: &[f64], sigma: &[f64]) -> bool {
        if self.start.len() != n + 1 {
            return false;
        }
        let w = V::WIDTH;
        let (now, then) = (&x[..2 * n], &self.x_built[..2 * n]);
        let (sigma, built) = (&sigma[..n], &self.sigma_built[..n]);
        let larger = |m: V, v: V| V::select(v.gt(m), v, m);
        let (mut max_d2, mut growth) = (V::splat(0.0), V::splat(0.0));
        let full = n - n % w;
        for i in (0..full).step_by(w) {
            let dx = V::from_fn(|l| now[2 * (i + l)]).sub(V::from_fn(|l| then[2 * (i + l)]));
            let dy =
                V::from_fn(|l| now[2 * (i + l) + 1]).sub(V::from_fn(|l| then[2 * (i + l) + 1]));
            max_d2 = larger(max_d2, dx.mul(dx).add(dy.mul(dy)));
            let grown = V::from_fn(|l| sigma[i + l]).sub(V::from_fn(|l| built[i + l]));
            growth = larger(growth, grown);
        }
        let (d2, g) = (max_d2.to_array(), growth.to_array());
        let (mut max_d2, mut growth) = (0.0f64, 0.0f64);
        for l in 0..w {
            max_d2 = max_d2.max(d2[l]);
            growth = growth.max(g[l]);
        }
        for i in full..n {
            let (dx, dy) = (now[2 * i] - then[2 * i], now[2 * i + 1] - then[2 * i + 1]);
            max_d2 = max_d2.max(dx * dx + dy * dy);
            growth = growth.max(sigma[i] - built[i]);
        }
        2.0 * max_d2.sqrt() + growth < 0.9 * self.skin
    }

    /// [`Self::blocks`] for `width` lanes at the diameters `sigma`, unless
    /// they are laid out for both already (compared bit for bit, so NaN
    /// diameters lay them out every time, as they should).
    fn lay_out_blocks(&mut self, n: usize, width: usize, sigma: &[f64]) {
        let blocks = &mut self.blocks;
        let current = blocks.width == width
            && blocks.sigma.len() == n
            && blocks
                .sigma
                .iter()
                .zip(sigma)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if current {
            return;
        }
        *blocks = PairBlocks {
            width,
            sigma: sigma[..n].to_vec(),
            ..std::mem::take(blocks)
        };
        for v in [
            &mut blocks.sij,
            &mut blocks.sij2,
            &mut blocks.coincident,
            &mut blocks.live,
            &mut blocks.half_sigma,
            &mut blocks.sigma2,
        ] {
            v.clear();
        }
        blocks.first.clear();
        blocks.partner.clear();
        let mut push = |i: usize, j: usize, live: bool| {
            let sij = 0.5 * (sigma[i] + sigma[j]);
            blocks.first.push(i);
            blocks.partner.push(j);
            blocks.sij.push(sij);
            blocks.sij2.push(sij * sij);
            blocks.coincident.push(COINCIDENT * sij);
            blocks.live.push(if live { 1.0 } else { 0.0 });
        };
        // The pairs in rounds: a pair goes in the round after the last one
        // that holds either of its disks, so each disk's pairs keep the
        // list's order (all that the forces' bits depend on) while the
        // pairs of one round share no disk, and their additions do not
        // wait on each other.
        let mut next_round = vec![0usize; n];
        let mut rounds: Vec<Vec<(usize, usize)>> = Vec::new();
        for i in 0..n {
            for &j in &self.partners[self.start[i]..self.start[i + 1]] {
                let round = next_round[i].max(next_round[j]);
                if round == rounds.len() {
                    rounds.push(Vec::new());
                }
                rounds[round].push((i, j));
                (next_round[i], next_round[j]) = (round + 1, round + 1);
            }
        }
        for &(i, j) in rounds.iter().flatten() {
            push(i, j, true);
        }
        // Padding to whole blocks: the pair (0, 1), masked out by `live`.
        let listed = self.partners.len();
        for _ in 0..(width - listed % width) % width {
            push(0, 1, false);
        }
        for &s in &sigma[..n] {
            blocks.half_sigma.push(0.5 * s);
            blocks.sigma2.push(s * s);
        }
    }
}

/// A [`NeighbourList`]'s pairs laid out for [`forces_listed_lanes`], in the
/// list's order and padded to whole blocks of `width` lanes, with each
/// pair's `sigma_ij`, `sigma_ij^2` and coincidence distance, and each
/// disk's `sigma_i / 2` and `sigma_i^2` (the scalar code's expressions), at
/// the diameters `sigma` (empty: stale).
#[derive(Clone, Debug, Default)]
struct PairBlocks {
    width: usize,
    first: Vec<usize>,
    partner: Vec<usize>,
    sij: Vec<f64>,
    sij2: Vec<f64>,
    coincident: Vec<f64>,
    /// 1 where the lane holds a pair, 0 where it pads the last block.
    live: Vec<f64>,
    half_sigma: Vec<f64>,
    sigma2: Vec<f64>,
    sigma: Vec<f64>,
}

/// [`forces_n`] through a [`NeighbourList`], rebuilt first if it no longer
/// covers every pair that can touch. Bitwise the same forces and answer.
pub fn forces_listed(
    n: usize,
    x: &[f64],
    sigma: &[f64],
    f: &mut [f64],
    list: &mut NeighbourList,
) -> bool {
    if !list.covers(n, x, sigma) {
        list.rebuild(n, x, sigma);
    }
    let (x, sigma, f) = (&x[..2 * n], &sigma[..n], &mut f[..2 * n]);
    f.iter_mut().for_each(|v| *v = 0.0);
    let mut touching = false;
    for i in 0..n {
        for &j in &list.partners[list.start[i]..list.start[i + 1]] {
            touching |= add_pair_force(x, sigma, f, i, j);
        }
        touching |= add_wall_forces(x, sigma, f, i);
    }
    touching
}

/// [`forces_listed`] with the listed pairs taken [`F64s::WIDTH`] at a time
/// in `V`'s lanes (one trajectory, its pairs side by side), then its disks'
/// walls the same way: bitwise the same forces and answer.
///
/// The pairs run in the list's order and add their terms in that order, as
/// the scalar loop does; the arithmetic and the tests that the scalar loop
/// branches on run in lanes, with no branch: a pair or wall that does not
/// touch adds +0, which is exact because a force is never -0 (it starts at
/// +0, and under round-to-nearest no sum or difference of values that are
/// not -0 is -0). A branch per lane on whether a pair touches cost more
/// than the additions it skipped (it is not predictable). Every disk's
/// walls come after all pairs: no pair of a later row touches disk `i`, so
/// each force still receives its terms in the scalar order.
#[inline(always)]
pub fn forces_listed_lanes<V: F64s>(
    n: usize,
    x: &[f64],
    sigma: &[f64],
    f: &mut [f64],
    list: &mut NeighbourList,
) -> bool {
    if !list.covers_lanes::<V>(n, x, sigma) {
        list.rebuild(n, x, sigma);
    }
    list.lay_out_blocks(n, V::WIDTH, sigma);
    let (x, f) = (&x[..2 * n], &mut f[..2 * n]);
    f.iter_mut().for_each(|v| *v = 0.0);
    let b = &list.blocks;
    let w = V::WIDTH;
    let lanes = b.first.len();
    assert!(lanes % w == 0 && b.partner.len() == lanes && b.live.len() == lanes);
    assert!(b.sij.len() == lanes && b.sij2.len() == lanes && b.coincident.len() == lanes);
    // Laid out for these `n` disks (`n >= 2` for the padding pair (0, 1)).
    debug_assert!(b.first.iter().chain(&b.partner).all(|&k| k < n));
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let mut touching = false;
    for at in (0..lanes).step_by(w) {
        // SAFETY: `at + l < lanes` for `l < w` (the lengths asserted), and
        // every index is below `n`, so `2 k + 1 < 2 n`.
        let (xi, yi, xj, yj) = unsafe {
            let i = |l: usize| *b.first.get_unchecked(at + l);
            let j = |l: usize| *b.partner.get_unchecked(at + l);
            (
                V::from_fn(|l| *x.get_unchecked(2 * i(l))),
                V::from_fn(|l| *x.get_unchecked(2 * i(l) + 1)),
                V::from_fn(|l| *x.get_unchecked(2 * j(l))),
                V::from_fn(|l| *x.get_unchecked(2 * j(l) + 1)),
            )
        };
        // SAFETY: as above (every per-lane vector has `lanes` entries).
        let lane = |v: &[f64]| V::from_fn(|l| unsafe { *v.get_unchecked(at + l) });
        let (sij, sij2) = (lane(&b.sij), lane(&b.sij2));
        // `add_pair_force`'s expressions, operation for operation.
        let (dx, dy) = (xi.sub(xj), yi.sub(yj));
        let r2 = dx.mul(dx).add(dy.mul(dy));
        let r = r2.sqrt();
        let delta = sij.sub(r);
        let touches = V::and(r2.not_ge(sij2), delta.not_le(zero));
        let touches = V::and(touches, lane(&b.live).gt(zero));
        let coincident = r.lt(lane(&b.coincident));
        let nx = V::select(coincident, one, dx.div(r));
        let ny = V::keep_not(coincident, dy.div(r));
        let mag = delta.div(sij2);
        let px = V::keep(touches, mag.mul(nx)).to_array();
        let py = V::keep(touches, mag.mul(ny)).to_array();
        touching |= V::bits(touches) != 0;
        for l in 0..w {
            // SAFETY: as above.
            unsafe {
                let (i, j) = (
                    *b.first.get_unchecked(at + l),
                    *b.partner.get_unchecked(at + l),
                );
                *f.get_unchecked_mut(2 * i) += px[l];
                *f.get_unchecked_mut(2 * i + 1) += py[l];
                *f.get_unchecked_mut(2 * j) -= px[l];
                *f.get_unchecked_mut(2 * j + 1) -= py[l];
            }
        }
    }
    touching |= add_wall_forces_lanes::<V>(n, x, &b.half_sigma, &b.sigma2, f);
    touching
}

/// Every disk's walls, `V::WIDTH` disks at a time: `add_wall_forces` for
/// each, with no branch where no disk of a block is wider than the box. A
/// disk narrower than the box touches at most one wall of a pair, so one
/// division per axis gives the scalar sum (`sign delta` of the wall it
/// touches over `sigma^2`, added once); wider disks take the scalar code.
#[inline(always)]
fn add_wall_forces_lanes<V: F64s>(
    n: usize,
    x: &[f64],
    half_sigma: &[f64],
    sigma2: &[f64],
    f: &mut [f64],
) -> bool {
    let w = V::WIDTH;
    let (zero, one, minus_one) = (V::splat(0.0), V::splat(1.0), V::splat(-1.0));
    let full = n - n % w;
    let mut touching = false;
    for i in (0..full).step_by(w) {
        let xs = V::from_fn(|l| x[2 * (i + l)]);
        let ys = V::from_fn(|l| x[2 * (i + l) + 1]);
        let half = V::from_fn(|l| half_sigma[i + l]);
        // Left, right, bottom, top, as `Wall::ALL` and `Wall::distance`.
        let (left, right) = (half.sub(xs), half.sub(one.sub(xs)));
        let (bottom, top) = (half.sub(ys), half.sub(one.sub(ys)));
        let (on_left, on_right) = (left.gt(zero), right.gt(zero));
        let (on_bottom, on_top) = (bottom.gt(zero), top.gt(zero));
        let on_x = V::or(on_left, on_right);
        let on_y = V::or(on_bottom, on_top);
        touching |= V::bits(V::or(on_x, on_y)) != 0;
        if V::bits(V::and(on_left, on_right)) | V::bits(V::and(on_bottom, on_top)) != 0 {
            for k in i..i + w {
                add_walls(x, half_sigma[k], sigma2[k], f, k);
            }
            continue;
        }
        let s2 = V::from_fn(|l| sigma2[i + l]);
        let push_x = V::select(on_left, left, V::keep(on_right, minus_one.mul(right)));
        let push_y = V::select(on_bottom, bottom, V::keep(on_top, minus_one.mul(top)));
        let fx = V::keep(on_x, push_x.div(s2)).to_array();
        let fy = V::keep(on_y, push_y.div(s2)).to_array();
        for l in 0..w {
            f[2 * (i + l)] += fx[l];
            f[2 * (i + l) + 1] += fy[l];
        }
    }
    for k in full..n {
        touching |= add_walls(x, half_sigma[k], sigma2[k], f, k);
    }
    touching
}

/// [`forces_listed_lanes`] in the lanes of `kind` (which the CPU must have).
pub fn forces_listed_in(
    kind: LaneKind,
    n: usize,
    x: &[f64],
    sigma: &[f64],
    f: &mut [f64],
    list: &mut NeighbourList,
) -> bool {
    match kind {
        #[cfg(target_arch = "x86_64")]
        LaneKind::Avx => {
            assert!(kind.is_available(), "this CPU has no AVX");
            // SAFETY: the CPU reported AVX (checked above).
            unsafe { forces_listed_avx(n, x, sigma, f, list) }
        }
        #[cfg(target_arch = "x86_64")]
        LaneKind::Sse2 => forces_listed_lanes::<lanes::Sse2>(n, x, sigma, f, list),
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        LaneKind::Simd128 => forces_listed_lanes::<lanes::Simd128>(n, x, sigma, f, list),
        LaneKind::Portable => forces_listed_lanes::<lanes::Portable<4>>(n, x, sigma, f, list),
        #[allow(unreachable_patterns)]
        _ => panic!("{} lanes do not run on this target", kind.name()),
    }
}

/// The AVX instance, compiled with AVX so that its intrinsics inline.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn forces_listed_avx(
    n: usize,
    x: &[f64],
    sigma: &[f64],
    f: &mut [f64],
    list: &mut NeighbourList,
) -> bool {
    forces_listed_lanes::<lanes::Avx>(n, x, sigma, f, list)
}

/// Total energy `V = sum (delta/c)^2 / 2` over all contacts.
pub fn energy(x: &[f64], sigma: &[f64]) -> f64 {
    let n = sigma.len();
    let mut v = 0.0;
    for i in 0..n {
        let (xi, yi, si) = (x[2 * i], x[2 * i + 1], sigma[i]);
        for j in i + 1..n {
            let dx = xi - x[2 * j];
            let dy = yi - x[2 * j + 1];
            let sij = 0.5 * (si + sigma[j]);
            let r2 = dx * dx + dy * dy;
            if r2 >= sij * sij {
                continue;
            }
            let delta = sij - r2.sqrt();
            if delta > 0.0 {
                let q = delta / sij;
                v += 0.5 * q * q;
            }
        }
        for wall in Wall::ALL {
            let delta = 0.5 * si - wall.distance(xi, yi);
            if delta > 0.0 {
                let q = delta / si;
                v += 0.5 * q * q;
            }
        }
    }
    v
}

/// Every contact with positive overlap, pairs first.
pub fn contacts(x: &[f64], sigma: &[f64]) -> Vec<Contact> {
    let n = sigma.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let dx = x[2 * i] - x[2 * j];
            let dy = x[2 * i + 1] - x[2 * j + 1];
            let sij = 0.5 * (sigma[i] + sigma[j]);
            if sij - (dx * dx + dy * dy).sqrt() > 0.0 {
                out.push(Contact::Pair { i, j });
            }
        }
    }
    for i in 0..n {
        for wall in Wall::ALL {
            if 0.5 * sigma[i] - wall.distance(x[2 * i], x[2 * i + 1]) > 0.0 {
                out.push(Contact::Wall { i, wall });
            }
        }
    }
    out
}

/// Hessian of `V` over the coordinates of `members` (in that order), counting
/// only contacts whose disks are all members; a `2m x 2m` row-major matrix.
///
/// Pair term with `V(r) = (c - r)^2 / (2 c^2)`:
/// `H = V''(r) n n^T + V'(r)/r (I - n n^T)`, `V'' = 1/c^2`, `V' = -(c - r)/c^2`.
/// Wall term: `1/sigma^2` on the wall's axis.
pub fn hessian(x: &[f64], sigma: &[f64], members: &[usize]) -> Vec<f64> {
    let m = members.len();
    let dim = 2 * m;
    let mut h = vec![0.0; dim * dim];
    let mut slot = vec![usize::MAX; sigma.len()];
    for (k, &i) in members.iter().enumerate() {
        slot[i] = k;
    }
    for contact in contacts(x, sigma) {
        match contact {
            Contact::Pair { i, j } => {
                let (a, b) = (slot[i], slot[j]);
                if a == usize::MAX || b == usize::MAX {
                    continue;
                }
                let dx = x[2 * i] - x[2 * j];
                let dy = x[2 * i + 1] - x[2 * j + 1];
                let c = 0.5 * (sigma[i] + sigma[j]);
                let r = (dx * dx + dy * dy).sqrt();
                let (nx, ny) = pair_normal(dx, dy, r, c);
                let k_normal = 1.0 / (c * c);
                // Tangential term V'(r)/r; finite for coincident centres by the
                // fixed-normal rule only if r > 0, so clamp r to the same scale.
                let k_tangent = -(c - r) / (c * c * r.max(COINCIDENT * c));
                let n = [nx, ny];
                let mut block = [[0.0; 2]; 2];
                for (p, row) in block.iter_mut().enumerate() {
                    for (q, entry) in row.iter_mut().enumerate() {
                        let delta_pq = if p == q { 1.0 } else { 0.0 };
                        *entry = k_normal * n[p] * n[q] + k_tangent * (delta_pq - n[p] * n[q]);
                    }
                }
                for p in 0..2 {
                    for q in 0..2 {
                        h[(2 * a + p) * dim + 2 * a + q] += block[p][q];
                        h[(2 * b + p) * dim + 2 * b + q] += block[p][q];
                        h[(2 * a + p) * dim + 2 * b + q] -= block[p][q];
                        h[(2 * b + p) * dim + 2 * a + q] -= block[p][q];
                    }
                }
            }
            Contact::Wall { i, wall } => {
                let a = slot[i];
                if a == usize::MAX {
                    continue;
                }
                let (axis, _) = wall.normal();
                let s = sigma[i];
                h[(2 * a + axis) * dim + 2 * a + axis] += 1.0 / (s * s);
            }
        }
    }
    h
}
