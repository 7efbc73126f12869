// The packing finder of docs/model.md, one invocation per slot, resumable: the
// layout for small N (src/gpu/finder.rs, `KernelLayout::Thread`).
//
// The state machine is `shaders/shared/state.wgsl`, the GPU twin of
// `Finder::advance` in `src/model/finder.rs`; this file holds the per-disk
// loops it calls, over all N disks of the invocation's trajectory, and the
// `find` entry point.
//
// Determinism: an invocation owns its trajectory's whole state (private
// arrays below, scalars of state.wgsl), sums forces, K and V serially in
// the CPU's order of additions with the CPU's expressions
// (`shaders/shared/forces.wgsl`), so on an IEEE device without contraction
// (lavapipe) the f64 kernel is bitwise the CPU. The dispatch split never
// shows in a result: a trajectory stops between MD steps and resumes from
// exactly the state it stored (anything derived, such as diameters and
// forces, is recomputed bit for bit).
//
// One dispatch advances every slot by at most `params.steps_per_dispatch` MD
// steps (lavapipe ends an invocation after 65,535 loop iterations in total, so
// the host sizes that budget by N, see `src/gpu/finder.rs`). A slot whose
// trajectory ends writes its record into the `out` ring and claims the next
// initial condition of the `inbox` ring with an atomic counter, then spends
// the rest of its budget on it. The host tops up the inbox and drains the
// out ring between dispatch rounds.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, N2, N_CAP, N2_CAP,
// WG, ESCAPE, COINCIDENT, COMPENSATED, `opaque`, `load_scene`, EMPTY, plus
// `shaders/shared/common.wgsl`, `buffers.wgsl`, `forces.wgsl` and
// `state.wgsl`.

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

fn set_diameters() {
    for (var i = 0u; i < N; i++) {
        sigma[i] = scale * relative(i);
    }
}

fn diameter(i: u32) -> real {
    return sigma[i];
}

// One invocation is the whole trajectory: nothing to combine.
fn slot_any(flag: bool) -> bool {
    return flag;
}

fn leader() -> bool {
    return true;
}

// `Finder::kick`: seed the buckling of saddles (Protocol::escape). The f32
// kernel adds it through the compensation, since 1e-9 is below an f32 ulp
// of a position and would otherwise vanish.
fn kick() {
    let amp = ESCAPE * sigma[0];
    for (var k = 0u; k < N2; k++) {
        let d = amp * escape_unit(compression_steps.x, k);
        if COMPENSATED {
            xc[k] -= d;
        } else {
            x[k] += d;
        }
    }
}

// Forces `F = -grad V` into `f` (overwritten); whether any contact exists.
// The CPU's `forces_n`: each pair once, row i adds to disk i what rows
// j < i have left in f[2i], f[2i + 1].
fn forces() -> bool {
    for (var k = 0u; k < N2; k++) {
        f[k] = 0.0;
    }
    var touching = false;
    for (var i = 0u; i < N; i++) {
        let xi = x[2u * i];
        let yi = x[2u * i + 1u];
        let si = sigma[i];
        var fi = DiskForce(f[2u * i], f[2u * i + 1u], false);
        for (var j = i + 1u; j < N; j++) {
            let p = pair_contact(xi, yi, si, j);
            if p.delta > 0.0 {
                fi.touching = true;
                // `pair_normal`: coincident centres get +x on the lower label.
                var nx: real = 1.0;
                var ny: real = 0.0;
                if !(p.r < COINCIDENT * p.sij) {
                    nx = p.dx / p.r;
                    ny = p.dy / p.r;
                }
                let mag = p.delta / (p.sij * p.sij);
                fi.fx += mag * nx;
                fi.fy += mag * ny;
                f[2u * j] -= mag * nx;
                f[2u * j + 1u] -= mag * ny;
            }
        }
        fi = add_wall_forces(fi, xi, yi, si);
        f[2u * i] = fi.fx;
        f[2u * i + 1u] = fi.fy;
        touching = touching || fi.touching;
    }
    return touching;
}

// Total energy `V = sum (delta/c)^2 / 2`, summed in the CPU's order.
fn energy() -> real {
    var e: real = 0.0;
    for (var i = 0u; i < N; i++) {
        e = add_energy_row(e, i);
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
        s_free = min_contact_free_row(s_free, i);
    }
    return s_free * FREE_MARGIN;
}

// `finish_relaxation`'s per-disk part.
fn rest_disks() -> bool {
    for (var k = 0u; k < N2; k++) {
        v[k] = 0.0;
    }
    var bad = false;
    for (var k = 0u; k < N2; k++) {
        bad = bad || !is_finite(x[k]);
    }
    return bad;
}

// One velocity-Verlet step of `relax`: half kick and drift, forces, half
// kick; the sum of v^2.
fn verlet_step(hdt: real, dtl: real, bl: real, inv: real) -> real {
    for (var k = 0u; k < N2; k++) {
        let vh = v[k] + hdt * (f[k] - bl * v[k]);
        v[k] = vh;
        if COMPENSATED {
            // Kahan summation of x += dt vh (f32 only; see F32Protocol).
            let y = dtl * vh - xc[k];
            let t = opaque(x[k] + y);
            xc[k] = (t - x[k]) - y;
            x[k] = t;
        } else {
            x[k] += dtl * vh;
        }
    }
    forces();
    var sum_v2: real = 0.0;
    for (var k = 0u; k < N2; k++) {
        let vk = (v[k] + hdt * f[k]) * inv;
        v[k] = vk;
        sum_v2 += vk * vk;
    }
    return sum_v2;
}

fn read_slot_meta(slot: u32) -> SlotMeta {
    return slot_meta[slot];
}

// The next batch index of the inbox, or EMPTY when none is left.
fn claim() -> u32 {
    let k = atomicAdd(&control.claimed, 1u);
    let idx = control.claim_base + k;
    if idx >= control.claim_limit {
        return EMPTY;
    }
    return idx;
}

// `Finder::new`: a run from the inbox entry of batch index `idx` at phi = 0.
fn start_trajectory(idx: u32) {
    let base = (idx % params.inbox_capacity) * N2;
    for (var k = 0u; k < N2; k++) {
        x[k] = inbox[base + k];
        xc[k] = 0.0;
        v[k] = 0.0;
    }
    start_state();
}

fn load_slot(slot: u32, m: SlotMeta) {
    let base = slot * SLOT_REALS;
    for (var k = 0u; k < N2; k++) {
        x[k] = slot_real[base + k];
        v[k] = slot_real[base + N2 + k];
    }
    if COMPENSATED {
        for (var k = 0u; k < N2; k++) {
            xc[k] = slot_real[base + 2u * N2 + 4u + k];
        }
    }
    load_state(slot, m);
}

fn store_slot(slot: u32, id: u32) {
    let base = slot * SLOT_REALS;
    for (var k = 0u; k < N2; k++) {
        slot_real[base + k] = x[k];
        slot_real[base + N2 + k] = v[k];
    }
    if COMPENSATED {
        for (var k = 0u; k < N2; k++) {
            slot_real[base + 2u * N2 + 4u + k] = xc[k];
        }
    }
    store_state(slot, id);
}

// `Finder::result` into the out ring.
fn write_result(id: u32) {
    let o = atomicAdd(&control.finished, 1u);
    if o >= params.out_capacity {
        // Cannot happen with the host's sizing (slots + inbox capacity);
        // the host checks `finished` against the capacity and reports it.
        return;
    }
    let base = o * OUT_REALS;
    for (var k = 0u; k < N2; k++) {
        out_real[base + k] = x[k];
    }
    record_state(o, id);
}

@compute @workgroup_size(WG)
fn find(@builtin(global_invocation_id) gid: vec3<u32>) {
    let slot = gid.x;
    if slot >= params.slots {
        return;
    }
    // Empty in a specialised kernel; the unspecialised one reads N, the
    // sizes, the protocol and the flags here (FinderSpec::specialised).
    load_scene();
    run_slot(slot);
}
