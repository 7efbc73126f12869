//! Contacts, energy and forces of docs/model.md ("Interactions").
//!
//! CPU twin of `shaders/shared/forces.wgsl`: same contact order (pairs `i < j`
//! in row order, then the four walls of each disk), same expressions, so the
//! GPU kernels can be held line by line against this file.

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
    let (xi, yi, si) = (x[2 * i], x[2 * i + 1], sigma[i]);
    let mut touching = false;
    for wall in Wall::ALL {
        let delta = 0.5 * si - wall.distance(xi, yi);
        if delta > 0.0 {
            touching = true;
            let (axis, sign) = wall.normal();
            f[2 * i + axis] += sign * delta / (si * si);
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
