// The packing finder of docs/model.md, one workgroup per slot, resumable: the
// layout for large N (src/gpu/finder.rs, `KernelLayout::Workgroup`).
//
// The state machine is `shaders/shared/state.wgsl`, the same as the thread
// layout's (`shaders/finder.wgsl`), with the same statuses, buffers and
// work-queue rings (the host code in src/gpu/finder.rs drives both); this
// file holds the per-disk loops it calls, the reductions and the `find`
// entry point. What changes is who does the work:
// - invocation `lid` owns disks lid, lid + WG, ... (DPT of them; owned
//   labels past N are idle but still reach every barrier);
// - positions live in workgroup memory (every invocation reads all of
//   them); velocities, forces and the Kahan compensation of the owned disks
//   stay private, since only their owner touches them;
// - the force on disk i is summed over j in ascending order, then the
//   walls: the CPU's sequence of additions into f[2i] and f[2i+1] (its row
//   j < i subtracts the pair term, its row i adds it; see `force_on` for
//   why the terms are bitwise the same), so forces, and therefore
//   positions, round as on the CPU. Each pair is evaluated twice (once per
//   disk) instead of once: the price of no float atomics;
// - K, V, the contact-free scale and the any-contact / any-non-finite flags
//   are per-invocation partials (the rows of `shaders/shared/forces.wgsl`
//   over the owned disks) combined by fixed tree reductions in workgroup
//   memory: deterministic, but K and V round differently from the CPU's
//   single running sums (last bits only; they feed comparisons with K_tol
//   and V_tol, and the reported V/N).
//
// Uniformity: the scalar state of `Finder` (state.wgsl: phi, dphi,
// direction, counters, status, the dispatch budget used) is replicated:
// every invocation holds the same copy and updates it with the same
// expressions from the same inputs, and every input from outside the
// invocation (the slot's meta, a claimed inbox index, a ring place, a
// reduction result) arrives through `workgroupUniformLoad`. So every copy
// stays bit-identical and all invocations take the same branches and reach
// every barrier together.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, N2, WG (a power of
// two), DPT (= ceil(N / WG)), DPT2 (= 2 DPT), ESCAPE, COMPENSATED,
// COINCIDENT, REAL_MAX, FREE_MARGIN, `opaque`, SLOT_REALS, OUT_REALS, EMPTY,
// LISTED, NB_CAP, NB_LEN (= DPT NB_CAP), LIST_SKIN, A_MAX (the larger
// relative diameter), plus `shaders/shared/common.wgsl`, `buffers.wgsl`, `forces.wgsl` and
// `state.wgsl`.

// Positions of the slot's trajectory, written by their owners only and read
// by all after a barrier.
var<workgroup> x: array<real, N2>;
// Tree-reduction scratch, one entry per invocation.
var<workgroup> red: array<real, WG>;
var<workgroup> red_any: array<u32, WG>;
// Values invocation 0 reads or claims for the whole workgroup.
var<workgroup> shared_meta: SlotMeta;
var<workgroup> shared_claim: vec2<u32>;
var<workgroup> shared_place: u32;

// The owned disks' velocities, forces and Kahan compensation (COMPENSATED
// only): entry 2k + c of owned disk k (label lid + k WG), coordinate c.
var<private> v: array<real, DPT2>;
var<private> f: array<real, DPT2>;
var<private> xc: array<real, DPT2>;
var<private> lid: u32;

// The exact Verlet list of the owned disks (LISTED: `FinderOptions::
// neighbour_list` from N = 16, the CPU's `NeighbourList` rule): owned disk
// k's partners j != i, ascending, in nb[k NB_CAP ..]; nb_len[k] > NB_CAP
// marks an overflow, and that disk runs the full loop. A pair left out was
// more than the skin apart at the build, and the list is rebuilt before
// twice the largest displacement plus the diameters' growth can use up 90%
// of the skin, so every pair that overlaps is listed. A pair that does not
// overlap adds nothing to a force, so the listed forces are bitwise those of
// the pair loop. Private, so each dispatch starts with a build.
var<private> nb: array<u32, NB_LEN>;
var<private> nb_len: array<u32, DPT>;
var<private> x_built: array<real, DPT2>;
var<private> scale_built: real;
var<private> skin_built: real;
var<private> list_built: bool = false;

// Label of owned disk `k` (may be >= N: idle).
fn owned(k: u32) -> u32 {
    return lid + k * WG;
}

// Diameters are recomputed where needed with the CPU's expression
// `s * a_i` instead of kept in an array.
fn set_diameters() {}

fn diameter(i: u32) -> real {
    return scale * relative(i);
}

fn leader() -> bool {
    return lid == 0u;
}

// Sum of `value` over the workgroup, in a fixed tree order.
fn reduce_sum(value: real) -> real {
    red[lid] = value;
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if lid < w {
            red[lid] = red[lid] + red[lid + w];
        }
    }
    return workgroupUniformLoad(&red[0]);
}

// `min_rs` over the workgroup (exact: the CPU's minimum whatever the order).
fn reduce_min(value: real) -> real {
    red[lid] = value;
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if lid < w {
            red[lid] = min_rs(red[lid], red[lid + w]);
        }
    }
    return workgroupUniformLoad(&red[0]);
}

// Whether `flag` holds for any invocation.
fn slot_any(flag: bool) -> bool {
    red_any[lid] = select(0u, 1u, flag);
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if lid < w {
            red_any[lid] = red_any[lid] | red_any[lid + w];
        }
    }
    return workgroupUniformLoad(&red_any[0]) != 0u;
}

// `Finder::kick`: seed the buckling of saddles (Protocol::escape), each
// invocation on its own disks, with the thread layout's stream (the
// coordinate's label 2i + c). The f32 kernel adds it through the
// compensation, since 1e-9 is below an f32 ulp of a position. The caller's
// reduction of the forces' flag ended every read of `x` before this;
// the barrier at the end makes the kicked positions visible.
fn kick() {
    let amp = ESCAPE * diameter(0u);
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i >= N {
            continue;
        }
        let dx = amp * escape_unit(compression_steps.x, 2u * i);
        let dy = amp * escape_unit(compression_steps.x, 2u * i + 1u);
        if COMPENSATED {
            xc[2u * k] -= dx;
            xc[2u * k + 1u] -= dy;
        } else {
            x[2u * i] += dx;
            x[2u * i + 1u] += dy;
        }
    }
    workgroupBarrier();
}

// Add the contact of disk `j` to the force `fi` on disk `i` (centre `xi`,
// `yi`, diameter `si`), in the CPU's terms (see the header).
fn add_pair_force(fi: DiskForce, i: u32, xi: real, yi: real, si: real, j: u32) -> DiskForce {
    var out = fi;
    // Offsets from j to i. The CPU's pair (lo, hi) uses x_lo - x_hi, which
    // is exactly -dx when i is hi (IEEE subtraction is antisymmetric), so
    // r2, r, delta and |n| are the CPU's, and its `f_lo += mag n`,
    // `f_hi -= mag n` both equal `f_i += mag (dx / r)` bit for bit.
    let p = pair_contact(xi, yi, si, j);
    if p.delta > 0.0 {
        out.touching = true;
        let mag = p.delta / (p.sij * p.sij);
        if p.r < COINCIDENT * p.sij {
            // `pair_normal`: +x on the lower label, so -x on the higher.
            out.fx += select(-mag, mag, i < j);
        } else {
            out.fx += mag * (p.dx / p.r);
            out.fy += mag * (p.dy / p.r);
        }
    }
    return out;
}

// Force on owned disk `k` into f[2k], f[2k + 1]; whether it touches
// anything. The CPU's order of additions (see the header): j ascending,
// from the list where there is one.
fn force_on(k: u32) -> bool {
    let i = owned(k);
    let xi = x[2u * i];
    let yi = x[2u * i + 1u];
    let si = diameter(i);
    var fi = DiskForce(0.0, 0.0, false);
    if LISTED && nb_len[k] <= NB_CAP {
        for (var c = 0u; c < nb_len[k]; c++) {
            fi = add_pair_force(fi, i, xi, yi, si, nb[k * NB_CAP + c]);
        }
    } else {
        // Without a list, j is the same in every invocation: the loads of
        // x_j are broadcasts, not gathers.
        for (var j = 0u; j < N; j++) {
            if j != i {
                fi = add_pair_force(fi, i, xi, yi, si, j);
            }
        }
    }
    fi = add_wall_forces(fi, xi, yi, si);
    f[2u * k] = fi.fx;
    f[2u * k + 1u] = fi.fy;
    return fi.touching;
}

// Rebuild the list of the owned disks at the current positions and scale
// (`NeighbourList::rebuild`, skin `LIST_SKIN` of the largest diameter).
fn build_list() {
    let skin = LIST_SKIN * (scale * A_MAX);
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        var count = 0u;
        if i < N {
            let xi = x[2u * i];
            let yi = x[2u * i + 1u];
            let si = diameter(i);
            for (var j = 0u; j < N; j++) {
                let dx = xi - x[2u * j];
                let dy = yi - x[2u * j + 1u];
                let reach = 0.5 * (si + diameter(j)) + skin;
                if j != i && dx * dx + dy * dy < reach * reach {
                    if count < NB_CAP {
                        nb[k * NB_CAP + count] = j;
                    }
                    count += 1u;
                }
            }
            x_built[2u * k] = xi;
            x_built[2u * k + 1u] = yi;
        }
        nb_len[k] = count;
    }
    scale_built = scale;
    skin_built = skin;
    list_built = true;
}

// Rebuild the list unless it still covers every pair that can touch
// (`NeighbourList::covers`): the displacement test per owned disk, then an
// any over the workgroup, so every invocation rebuilds or none. A NaN fails
// the test and forces a rebuild.
fn ensure_list() {
    let growth = max((scale - scale_built) * A_MAX, 0.0);
    let half = 0.5 * (0.9 * skin_built - growth);
    var covered = list_built && half > 0.0;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            let dx = x[2u * i] - x_built[2u * k];
            let dy = x[2u * i + 1u] - x_built[2u * k + 1u];
            covered = covered && dx * dx + dy * dy < half * half;
        }
    }
    if slot_any(!covered) {
        build_list();
    }
}

// Forces on the owned disks; whether any of them touches (this invocation
// only: state.wgsl reduces it where the protocol needs it). The caller has
// made the positions visible with a barrier.
fn forces() -> bool {
    if LISTED {
        ensure_list();
    }
    var touching = false;
    for (var k = 0u; k < DPT; k++) {
        if owned(k) < N {
            touching = force_on(k) || touching;
        }
    }
    return touching;
}

// Total energy `V`: the rows of the owned disks, then a tree sum (rounds
// differently from the CPU's running sum).
fn energy() -> real {
    var e: real = 0.0;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            e = add_energy_row(e, i);
        }
    }
    return reduce_sum(e);
}

// `Finder::contact_free_scale` (a minimum: exactly the CPU's value).
fn contact_free_scale() -> real {
    var s_free: real = REAL_MAX;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            s_free = min_contact_free_row(s_free, i);
        }
    }
    return reduce_min(s_free) * FREE_MARGIN;
}

// `finish_relaxation`'s per-disk part, for the owned disks.
fn rest_disks() -> bool {
    var bad_x = false;
    for (var k = 0u; k < DPT; k++) {
        v[2u * k] = 0.0;
        v[2u * k + 1u] = 0.0;
        let i = owned(k);
        if i < N {
            bad_x = bad_x || !is_finite(x[2u * i]) || !is_finite(x[2u * i + 1u]);
        }
    }
    return bad_x;
}

// One velocity-Verlet step of `relax` on the owned disks: half kick and
// drift, forces, half kick; the sum of v^2 over the workgroup.
fn verlet_step(hdt: real, dtl: real, bl: real, inv: real) -> real {
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i >= N {
            continue;
        }
        let vx = v[2u * k] + hdt * (f[2u * k] - bl * v[2u * k]);
        let vy = v[2u * k + 1u] + hdt * (f[2u * k + 1u] - bl * v[2u * k + 1u]);
        v[2u * k] = vx;
        v[2u * k + 1u] = vy;
        if COMPENSATED {
            // Kahan summation of x += dt vh (f32 only; see F32Protocol).
            let yx = dtl * vx - xc[2u * k];
            let tx = opaque(x[2u * i] + yx);
            xc[2u * k] = (tx - x[2u * i]) - yx;
            x[2u * i] = tx;
            let yy = dtl * vy - xc[2u * k + 1u];
            let ty = opaque(x[2u * i + 1u] + yy);
            xc[2u * k + 1u] = (ty - x[2u * i + 1u]) - yy;
            x[2u * i + 1u] = ty;
        } else {
            x[2u * i] += dtl * vx;
            x[2u * i + 1u] += dtl * vy;
        }
    }
    // Every new position is in place before any force reads it. (The
    // reads of the previous step ended at the barriers of its reduction.)
    workgroupBarrier();
    forces();
    var sum_v2: real = 0.0;
    for (var k = 0u; k < DPT; k++) {
        if owned(k) >= N {
            continue;
        }
        let vx = (v[2u * k] + hdt * f[2u * k]) * inv;
        let vy = (v[2u * k + 1u] + hdt * f[2u * k + 1u]) * inv;
        v[2u * k] = vx;
        v[2u * k + 1u] = vy;
        sum_v2 += vx * vx;
        sum_v2 += vy * vy;
    }
    return reduce_sum(sum_v2);
}

fn read_slot_meta(slot: u32) -> SlotMeta {
    if lid == 0u {
        shared_meta = slot_meta[slot];
    }
    return workgroupUniformLoad(&shared_meta);
}

// The next batch index of the inbox, or EMPTY when none is left: invocation
// 0 claims for the workgroup.
fn claim() -> u32 {
    if lid == 0u {
        let k = atomicAdd(&control.claimed, 1u);
        shared_claim = vec2<u32>(control.claim_base + k, control.claim_limit);
    }
    let c = workgroupUniformLoad(&shared_claim);
    if c.x >= c.y {
        return EMPTY;
    }
    return c.x;
}

// `Finder::new`: a run from the inbox entry of batch index `idx` at phi = 0.
fn start_trajectory(idx: u32) {
    let base = (idx % params.inbox_capacity) * N2;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            x[2u * i] = inbox[base + 2u * i];
            x[2u * i + 1u] = inbox[base + 2u * i + 1u];
        }
        v[2u * k] = 0.0;
        v[2u * k + 1u] = 0.0;
        xc[2u * k] = 0.0;
        xc[2u * k + 1u] = 0.0;
    }
    // The new positions are visible before anything reads them.
    workgroupBarrier();
    start_state();
}

fn load_slot(slot: u32, m: SlotMeta) {
    let base = slot * SLOT_REALS;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            x[2u * i] = slot_real[base + 2u * i];
            x[2u * i + 1u] = slot_real[base + 2u * i + 1u];
            v[2u * k] = slot_real[base + N2 + 2u * i];
            v[2u * k + 1u] = slot_real[base + N2 + 2u * i + 1u];
            if COMPENSATED {
                xc[2u * k] = slot_real[base + 2u * N2 + 4u + 2u * i];
                xc[2u * k + 1u] = slot_real[base + 2u * N2 + 4u + 2u * i + 1u];
            }
        }
    }
    workgroupBarrier();
    load_state(slot, m);
}

fn store_slot(slot: u32, id: u32) {
    let base = slot * SLOT_REALS;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            slot_real[base + 2u * i] = x[2u * i];
            slot_real[base + 2u * i + 1u] = x[2u * i + 1u];
            slot_real[base + N2 + 2u * i] = v[2u * k];
            slot_real[base + N2 + 2u * i + 1u] = v[2u * k + 1u];
            if COMPENSATED {
                slot_real[base + 2u * N2 + 4u + 2u * i] = xc[2u * k];
                slot_real[base + 2u * N2 + 4u + 2u * i + 1u] = xc[2u * k + 1u];
            }
        }
    }
    if leader() {
        store_state(slot, id);
    }
}

// `Finder::result` into the out ring: invocation 0 takes the place, every
// invocation writes its disks.
fn write_result(id: u32) {
    if lid == 0u {
        shared_place = atomicAdd(&control.finished, 1u);
    }
    let o = workgroupUniformLoad(&shared_place);
    if o >= params.out_capacity {
        // Cannot happen with the host's sizing; the host checks `finished`.
        return;
    }
    let base = o * OUT_REALS;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i < N {
            out_real[base + 2u * i] = x[2u * i];
            out_real[base + 2u * i + 1u] = x[2u * i + 1u];
        }
    }
    if leader() {
        record_state(o, id);
    }
}

@compute @workgroup_size(WG)
fn find(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
) {
    lid = local;
    let slot = wid.x;
    // Uniform: the whole workgroup leaves together.
    if slot >= params.slots {
        return;
    }
    run_slot(slot);
}
