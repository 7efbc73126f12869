// Contacts, forces and energy of docs/model.md ("Interactions"), one disk's row
// at a time: the pieces both finder layouts share. `shaders/finder.wgsl`
// runs the rows of all disks in one invocation, `shaders/finder_wide.wgsl`
// runs the rows of the disks an invocation owns; each keeps its own pair
// loop of the forces (pairs once in the thread layout, each pair from both
// of its disks in the workgroup layout).
//
// GPU twin of `src/model/contact.rs` (`forces`, `energy`) and of
// `Finder::contact_free_scale` in `src/model/finder.rs`: same contact order
// (pairs i < j in row order, then the walls Left, Right, Bottom, Top of each
// disk), same expressions, so that the f64 kernels round exactly like the
// CPU. Row accumulators are passed in and returned, so a caller that runs
// the rows in order adds the terms in the CPU's order.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, and the helpers of
// `shaders/shared/common.wgsl` (relative, wall_distance, min_rs,
// wall_energy); from the kernel: the positions `x` (2N) and `diameter(i)`,
// the current diameter of disk `i`.

// Force on one disk and whether it touches anything, summed in order.
struct DiskForce {
    fx: real,
    fy: real,
    touching: bool,
}

// Disk `j` seen from a disk at `xi`, `yi` of diameter `si`: offsets from j
// to it, the contact diameter `sij`, and where the two overlap the centre
// distance `r` and the overlap `delta` (> 0; 0 when apart).
struct PairContact {
    dx: real,
    dy: real,
    sij: real,
    r: real,
    delta: real,
}

fn pair_contact(xi: real, yi: real, si: real, j: u32) -> PairContact {
    let dx = xi - x[2u * j];
    let dy = yi - x[2u * j + 1u];
    let sij = 0.5 * (si + diameter(j));
    let r2 = dx * dx + dy * dy;
    // Cheap reject before the square root: most pairs are apart.
    if r2 >= sij * sij {
        return PairContact(dx, dy, sij, 0.0, 0.0);
    }
    let r = sqrt(r2);
    return PairContact(dx, dy, sij, r, sij - r);
}

// Add the contact of the disk (centre `xi`, `yi`, diameter `si`) with
// `wall` to `acc`, as the CPU's `add_wall_forces` does for one wall:
// `f[2i + axis] += sign * delta / (si * si)`, nothing without contact.
fn add_wall_force(acc: DiskForce, wall: u32, xi: real, yi: real, si: real) -> DiskForce {
    var out = acc;
    let delta = 0.5 * si - wall_distance(wall, xi, yi);
    if delta > 0.0 {
        out.touching = true;
        // `Wall::normal`: Left, Bottom push +1, Right, Top -1.
        let sign = select(real(-1.0), real(1.0), (wall & 1u) == 0u);
        let push = sign * delta / (si * si);
        if wall < 2u {
            out.fx += push;
        } else {
            out.fy += push;
        }
    }
    return out;
}

// The four walls in `Wall::ALL` order, unrolled (no loop iterations: the
// kernels' lavapipe budgets count loops only).
fn add_wall_forces(acc: DiskForce, xi: real, yi: real, si: real) -> DiskForce {
    var out = add_wall_force(acc, 0u, xi, yi, si);
    out = add_wall_force(out, 1u, xi, yi, si);
    out = add_wall_force(out, 2u, xi, yi, si);
    return add_wall_force(out, 3u, xi, yi, si);
}

// Row `i` of `energy`: `e` plus the pairs (i, j > i), then the walls of `i`.
fn add_energy_row(e_in: real, i: u32) -> real {
    var e = e_in;
    let xi = x[2u * i];
    let yi = x[2u * i + 1u];
    let si = diameter(i);
    for (var j = i + 1u; j < N; j++) {
        let p = pair_contact(xi, yi, si, j);
        if p.delta > 0.0 {
            let q = p.delta / p.sij;
            e += 0.5 * q * q;
        }
    }
    // Adding the 0 of a wall without contact leaves `e >= 0` unchanged, as
    // the CPU's `if` does.
    e += wall_energy(0u, xi, yi, si);
    e += wall_energy(1u, xi, yi, si);
    e += wall_energy(2u, xi, yi, si);
    e += wall_energy(3u, xi, yi, si);
    return e;
}

// Row `i` of `Finder::contact_free_scale` (before the margin): `s_free`
// lowered to the scales at which disk `i` meets a disk j > i or a wall.
fn min_contact_free_row(s_free_in: real, i: u32) -> real {
    var s_free = s_free_in;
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
    return s_free;
}
