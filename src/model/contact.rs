//! Contacts, energy and forces of MODEL.md ("Interactions").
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
        let (xi, yi, si) = (x[2 * i], x[2 * i + 1], sigma[i]);
        for j in i + 1..n {
            let dx = xi - x[2 * j];
            let dy = yi - x[2 * j + 1];
            let sij = 0.5 * (si + sigma[j]);
            let r2 = dx * dx + dy * dy;
            // Cheap reject before the square root: most pairs are apart.
            if r2 >= sij * sij {
                continue;
            }
            let r = r2.sqrt();
            let delta = sij - r;
            if delta > 0.0 {
                touching = true;
                let (nx, ny) = pair_normal(dx, dy, r, sij);
                let mag = delta / (sij * sij);
                f[2 * i] += mag * nx;
                f[2 * i + 1] += mag * ny;
                f[2 * j] -= mag * nx;
                f[2 * j + 1] -= mag * ny;
            }
        }
        for wall in Wall::ALL {
            let delta = 0.5 * si - wall.distance(xi, yi);
            if delta > 0.0 {
                touching = true;
                let (axis, sign) = wall.normal();
                f[2 * i + axis] += sign * delta / (si * si);
            }
        }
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
