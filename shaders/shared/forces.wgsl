// Contacts, forces and energy of MODEL.md ("Interactions").
//
// GPU twin of `src/model/contact.rs` (`forces`, `energy`) and of
// `Finder::contact_free_scale` in `src/model/finder.rs`: same contact order
// (pairs i < j in row order, then the walls Left, Right, Bottom, Top of each
// disk), same expressions, so that the f64 kernel rounds exactly like the CPU.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, N2, N_SMALL,
// A_SMALL, A_LARGE, COINCIDENT, REAL_MAX, FREE_MARGIN, and the helpers of
// `shaders/shared/common.wgsl` (relative, wall_distance, is_finite, min_rs,
// wall_energy).

// Per-invocation state of one trajectory: positions, velocities, forces and
// the current diameters (the `x`, `v`, `f`, `sigma` fields of `Finder`).
// Sized by N2_CAP/N_CAP: N2/N in a specialised kernel, a fixed cap in the
// unspecialised one of the ablation (FinderSpec::specialised).
var<private> x: array<real, N2_CAP>;
var<private> v: array<real, N2_CAP>;
var<private> f: array<real, N2_CAP>;
// Kahan compensation of `x` (the f32 kernel only, COMPENSATED): the part of
// the position updates that `x` could not hold, so that updates below half
// an ulp still accumulate instead of freezing a disk in place.
var<private> xc: array<real, N2_CAP>;
var<private> sigma: array<real, N_CAP>;

// Add one disk-wall contact of disk `i` (inward normal along `axis` with
// `sign`) to the forces; returns whether it touches. Same expression as the
// CPU: `f[2i + axis] += sign * delta / (si * si)`.
fn wall_force(i: u32, wall: u32, xi: real, yi: real, si: real) -> bool {
    let delta = 0.5 * si - wall_distance(wall, xi, yi);
    if delta > 0.0 {
        let axis = wall / 2u;
        let sign = select(real(-1.0), real(1.0), (wall & 1u) == 0u);
        f[2u * i + axis] += sign * delta / (si * si);
        return true;
    }
    return false;
}

// Forces `F = -grad V` into `f` (overwritten); whether any contact exists.
fn forces() -> bool {
    for (var k = 0u; k < N2; k++) {
        f[k] = 0.0;
    }
    var touching = false;
    for (var i = 0u; i < N; i++) {
        let xi = x[2u * i];
        let yi = x[2u * i + 1u];
        let si = sigma[i];
        for (var j = i + 1u; j < N; j++) {
            let dx = xi - x[2u * j];
            let dy = yi - x[2u * j + 1u];
            let sij = 0.5 * (si + sigma[j]);
            let r2 = dx * dx + dy * dy;
            // Cheap reject before the square root: most pairs are apart.
            if r2 >= sij * sij {
                continue;
            }
            let r = sqrt(r2);
            let delta = sij - r;
            if delta > 0.0 {
                touching = true;
                // `pair_normal`: coincident centres get +x on the lower label.
                var nx: real = 1.0;
                var ny: real = 0.0;
                if !(r < COINCIDENT * sij) {
                    nx = dx / r;
                    ny = dy / r;
                }
                let mag = delta / (sij * sij);
                f[2u * i] += mag * nx;
                f[2u * i + 1u] += mag * ny;
                f[2u * j] -= mag * nx;
                f[2u * j + 1u] -= mag * ny;
            }
        }
        // The four walls in `Wall::ALL` order, unrolled (no loop iterations).
        let t0 = wall_force(i, 0u, xi, yi, si);
        let t1 = wall_force(i, 1u, xi, yi, si);
        let t2 = wall_force(i, 2u, xi, yi, si);
        let t3 = wall_force(i, 3u, xi, yi, si);
        touching = touching || t0 || t1 || t2 || t3;
    }
    return touching;
}

// Total energy `V = sum (delta/c)^2 / 2`, summed in the CPU's order.
fn energy() -> real {
    var e: real = 0.0;
    for (var i = 0u; i < N; i++) {
        let xi = x[2u * i];
        let yi = x[2u * i + 1u];
        let si = sigma[i];
        for (var j = i + 1u; j < N; j++) {
            let dx = xi - x[2u * j];
            let dy = yi - x[2u * j + 1u];
            let sij = 0.5 * (si + sigma[j]);
            let r2 = dx * dx + dy * dy;
            if r2 >= sij * sij {
                continue;
            }
            let delta = sij - sqrt(r2);
            if delta > 0.0 {
                let q = delta / sij;
                e += 0.5 * q * q;
            }
        }
        // The walls unrolled in `Wall::ALL` order; adding the 0 of a wall
        // without contact leaves `e >= 0` unchanged, as the CPU's `if` does.
        e += wall_energy(0u, xi, yi, si);
        e += wall_energy(1u, xi, yi, si);
        e += wall_energy(2u, xi, yi, si);
        e += wall_energy(3u, xi, yi, si);
    }
    return e;
}

// `Finder::contact_free_scale`: the largest scale `s` at which the current
// positions have no contact, minus a margin far above rounding.
// Starts from REAL_MAX instead of infinity (WGSL has no infinity literal):
// with N >= 2 a finite pair distance always replaces it, and a NaN-only
// minimum behaves the same in the skip loop either way.
fn contact_free_scale() -> real {
    var s_free: real = REAL_MAX;
    for (var i = 0u; i < N; i++) {
        let xi = x[2u * i];
        let yi = x[2u * i + 1u];
        let ai = relative(i);
        for (var j = i + 1u; j < N; j++) {
            let dx = xi - x[2u * j];
            let dy = yi - x[2u * j + 1u];
            let r = sqrt(dx * dx + dy * dy);
            s_free = min_rs(s_free, 2.0 * r / (ai + relative(j)));
        }
        s_free = min_rs(s_free, 2.0 * wall_distance(0u, xi, yi) / ai);
        s_free = min_rs(s_free, 2.0 * wall_distance(1u, xi, yi) / ai);
        s_free = min_rs(s_free, 2.0 * wall_distance(2u, xi, yi) / ai);
        s_free = min_rs(s_free, 2.0 * wall_distance(3u, xi, yi) / ai);
    }
    return s_free * FREE_MARGIN;
}
