// The packing finder of MODEL.md, one workgroup per slot, resumable: the
// layout for large N (src/gpu/finder.rs, `KernelLayout::Workgroup`).
//
// Same state machine, statuses, buffers and work-queue rings as
// `shaders/finder.wgsl` (the host code in src/gpu/finder.rs drives both);
// the functions carry the same names (advance, skip_contact_free_steps,
// begin_relaxation, relax, finish_relaxation, set_scale). What changes is
// who does the work:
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
//   are per-invocation partials combined by fixed tree reductions in
//   workgroup memory: deterministic, but K and V round differently from the
//   CPU's single running sums (last bits only; they feed comparisons with
//   K_tol and V_tol, and the reported V/N).
//
// Uniformity: the scalar state of `Finder` (phi, dphi, direction, counters,
// status, the dispatch budget used) is replicated: every invocation holds
// the same copy and updates it with the same expressions from the same
// inputs, and every input from outside the invocation (the slot's meta, a
// claimed inbox index, a ring place, a reduction result) arrives through
// `workgroupUniformLoad`. So every copy stays bit-identical and all
// invocations take the same branches and reach every barrier together.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, N2, WG (a power of
// two), DPT (= ceil(N / WG)), DPT2 (= 2 DPT), PI_SUM_A2, B_TILDE,
// DT_TILDE, DPHI0, K_TOL, V_TOL, DPHI_MIN, PHI_MAX, ESCAPE, CONFIRM_K_TOL,
// MAX_RELAX, SHORTCUT,
// COMPENSATED, COINCIDENT, REAL_MAX, FREE_MARGIN, `opaque`, SLOT_REALS,
// OUT_REALS, EMPTY and the STATUS_* codes, plus `shaders/shared/common.wgsl`
// and `shaders/shared/buffers.wgsl`.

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

// The scalar fields of `Finder`, replicated (see the header).
var<private> phi: real;
var<private> dphi: real;
var<private> direction: real;
var<private> relaxing: bool;
// The current relaxation is a jam confirmation (Protocol::confirm_k_tol).
var<private> confirming: bool;
// Confirmations that restarted the compression (MAX_CONFIRM_RESTARTS).
var<private> confirm_restarts: u32;
var<private> relax_steps: vec2<u32>;
// Current scale `s`: sigma_i = scale * relative(i), recomputed where needed
// with the CPU's expression instead of kept in an array.
var<private> scale: real;
var<private> b: real;
var<private> dt: real;
var<private> compression_steps: vec2<u32>;
var<private> md_steps: vec2<u32>;
var<private> v_per_n: real;
var<private> status: u32;
var<private> seed: u32;
// MD steps spent in this dispatch (the budget is per slot, not per trajectory).
var<private> used: u32;

fn inc64(a: vec2<u32>) -> vec2<u32> {
    let lo = a.x + 1u;
    return vec2<u32>(lo, a.y + select(0u, 1u, lo == 0u));
}

fn ge64(a: vec2<u32>, limit: vec2<u32>) -> bool {
    return a.y > limit.y || (a.y == limit.y && a.x >= limit.x);
}

fn count_md_step() {
    md_steps = inc64(md_steps);
    used += 1u;
}

// `Finder::kick`: seed the buckling of saddles (Protocol::escape), each
// invocation on its own disks, with the thread layout's stream (the
// coordinate's label 2i + c). The f32 kernel adds it through the
// compensation, since 1e-9 is below an f32 ulp of a position. The caller
// puts a barrier between this and the next read of `x`.
fn kick() {
    let amp = ESCAPE * (scale * relative(0u));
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
}

// Label of owned disk `k` (may be >= N: idle).
fn owned(k: u32) -> u32 {
    return lid + k * WG;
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

// Whether `value` holds for any invocation.
fn reduce_any(value: bool) -> bool {
    red_any[lid] = select(0u, 1u, value);
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if lid < w {
            red_any[lid] = red_any[lid] | red_any[lid + w];
        }
    }
    return workgroupUniformLoad(&red_any[0]) != 0u;
}

// Diameters (through `scale`), damping and time step at the current `phi`.
fn set_scale() {
    scale = sqrt(4.0 * phi / PI_SUM_A2);
    b = B_TILDE / scale;
    dt = DT_TILDE * scale;
}

// Force on owned disk `k` into f[2k], f[2k + 1]; whether it touches
// anything. The CPU's order of additions (see the header).
fn force_on(k: u32) -> bool {
    let i = owned(k);
    let xi = x[2u * i];
    let yi = x[2u * i + 1u];
    let si = scale * relative(i);
    var fx: real = 0.0;
    var fy: real = 0.0;
    var touching = false;
    for (var j = 0u; j < N; j++) {
        if j == i {
            continue;
        }
        // Offsets from j to i. The CPU's pair (lo, hi) uses x_lo - x_hi,
        // which is exactly -dx when i is hi (IEEE subtraction is
        // antisymmetric), so r2, r, delta and |n| are the CPU's, and its
        // `f_lo += mag n`, `f_hi -= mag n` both equal `f_i += mag (dx / r)`
        // bit for bit. j is the same in every invocation: the loads of x_j
        // are broadcasts, not gathers.
        let dx = xi - x[2u * j];
        let dy = yi - x[2u * j + 1u];
        let sij = 0.5 * (si + scale * relative(j));
        let r2 = dx * dx + dy * dy;
        if r2 >= sij * sij {
            continue;
        }
        let r = sqrt(r2);
        let delta = sij - r;
        if delta > 0.0 {
            touching = true;
            let mag = delta / (sij * sij);
            if r < COINCIDENT * sij {
                // `pair_normal`: +x on the lower label, so -x on the higher.
                fx += select(-mag, mag, i < j);
            } else {
                fx += mag * (dx / r);
                fy += mag * (dy / r);
            }
        }
    }
    // The walls in `Wall::ALL` order: Left, Right push along x, Bottom, Top along y.
    let d0 = 0.5 * si - wall_distance(0u, xi, yi);
    if d0 > 0.0 {
        touching = true;
        fx += 1.0 * d0 / (si * si);
    }
    let d1 = 0.5 * si - wall_distance(1u, xi, yi);
    if d1 > 0.0 {
        touching = true;
        fx += -1.0 * d1 / (si * si);
    }
    let d2 = 0.5 * si - wall_distance(2u, xi, yi);
    if d2 > 0.0 {
        touching = true;
        fy += 1.0 * d2 / (si * si);
    }
    let d3 = 0.5 * si - wall_distance(3u, xi, yi);
    if d3 > 0.0 {
        touching = true;
        fy += -1.0 * d3 / (si * si);
    }
    f[2u * k] = fx;
    f[2u * k + 1u] = fy;
    return touching;
}

// Forces on the owned disks; whether any of them touches (this invocation
// only: reduce it where the protocol needs it). The caller has made the
// positions visible with a barrier.
fn forces_owned() -> bool {
    var touching = false;
    for (var k = 0u; k < DPT; k++) {
        if owned(k) < N {
            touching = force_on(k) || touching;
        }
    }
    return touching;
}

// Total energy `V`: pairs j > i and the walls of each owned disk i, then a
// tree sum (rounds differently from the CPU's running sum).
fn energy() -> real {
    var e: real = 0.0;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i >= N {
            continue;
        }
        let xi = x[2u * i];
        let yi = x[2u * i + 1u];
        let si = scale * relative(i);
        for (var j = i + 1u; j < N; j++) {
            let dx = xi - x[2u * j];
            let dy = yi - x[2u * j + 1u];
            let sij = 0.5 * (si + scale * relative(j));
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
        e += wall_energy(0u, xi, yi, si);
        e += wall_energy(1u, xi, yi, si);
        e += wall_energy(2u, xi, yi, si);
        e += wall_energy(3u, xi, yi, si);
    }
    return reduce_sum(e);
}

// `Finder::contact_free_scale` (a minimum: exactly the CPU's value).
fn contact_free_scale() -> real {
    var s_free: real = REAL_MAX;
    for (var k = 0u; k < DPT; k++) {
        let i = owned(k);
        if i >= N {
            continue;
        }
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
    return reduce_min(s_free) * FREE_MARGIN;
}

// As in finder.wgsl; every condition here is replicated state.
fn skip_contact_free_steps(budget: u32) {
    if direction != 1.0 || phi > PHI_MAX {
        return;
    }
    let s_free = contact_free_scale();
    if !(s_free > 0.0) {
        return;
    }
    loop {
        if used >= budget {
            return;
        }
        let next = phi + dphi;
        let s = sqrt(4.0 * next / PI_SUM_A2);
        if s >= s_free || next > PHI_MAX {
            return;
        }
        phi = next;
        compression_steps = inc64(compression_steps);
        count_md_step();
    }
}

// Step 2 and 3 of the finder: bisection on `V/N`, then the failure checks.
fn finish_relaxation(vpn: real) {
    var bad_x = false;
    for (var k = 0u; k < DPT; k++) {
        v[2u * k] = 0.0;
        v[2u * k + 1u] = 0.0;
        let i = owned(k);
        if i < N {
            bad_x = bad_x || !is_finite(x[2u * i]) || !is_finite(x[2u * i + 1u]);
        }
    }
    v_per_n = vpn;
    let bad = reduce_any(bad_x) || !is_finite(vpn);
    if bad {
        status = STATUS_NON_FINITE;
        return;
    }
    if vpn > 2.0 * V_TOL {
        if direction == 1.0 {
            direction = -1.0;
            dphi *= 0.5;
        }
    } else if vpn < V_TOL {
        if direction == -1.0 {
            direction = 1.0;
            dphi *= 0.5;
        }
    } else if CONFIRM_K_TOL > 0.0 && !confirming && confirm_restarts < MAX_CONFIRM_RESTARTS {
        // Relax once more from rest at this phi; `f` holds the forces of the
        // current positions and diameters.
        confirming = true;
        relaxing = true;
        relax_steps = vec2<u32>(0u, 0u);
        return;
    } else {
        status = STATUS_JAMMED;
        return;
    }
    if confirming && vpn < V_TOL {
        // The state crept out of the window: compress again from it.
        confirm_restarts += 1u;
        direction = 1.0;
        dphi = DPHI0;
    }
    confirming = false;
    if dphi < DPHI_MIN {
        status = STATUS_BISECTION_STALLED;
    } else if phi > PHI_MAX {
        status = STATUS_OVERFLOW;
    }
}

// Step 1 of the finder: `phi += direction dphi`, rescale, fresh forces.
fn begin_relaxation() {
    phi += direction * dphi;
    compression_steps = inc64(compression_steps);
    set_scale();
    let touching = reduce_any(forces_owned());
    if !touching {
        count_md_step();
        finish_relaxation(0.0);
        return;
    }
    if ESCAPE > 0.0 {
        // The reduction's barriers ended every read of `x` by forces_owned.
        kick();
        workgroupBarrier();
        forces_owned();
    }
    relaxing = true;
    relax_steps = vec2<u32>(0u, 0u);
}

// Velocity-Verlet steps with implicit damping until `K/N < K_tol`.
fn relax(budget: u32) {
    let hdt = 0.5 * dt;
    let dtl = dt;
    let bl = b;
    let inv = 1.0 / (1.0 + bl * hdt);
    let ktol = select(K_TOL, CONFIRM_K_TOL, confirming);
    for (var step = 0u; step < budget; step++) {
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
        forces_owned();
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
        let k_per_n = 0.5 * reduce_sum(sum_v2) / real(N);
        relax_steps = inc64(relax_steps);
        count_md_step();
        if !is_finite(k_per_n) {
            relaxing = false;
            status = STATUS_NON_FINITE;
            return;
        }
        if k_per_n < ktol {
            relaxing = false;
            let e = energy() / real(N);
            finish_relaxation(e);
            return;
        }
        if ge64(relax_steps, MAX_RELAX) {
            relaxing = false;
            status = STATUS_RELAX_FAILED;
            v_per_n = energy() / real(N);
            return;
        }
    }
}

// Advance until the dispatch budget is spent or the trajectory ends.
fn advance(budget: u32) {
    loop {
        if status != STATUS_RUNNING || used >= budget {
            break;
        }
        if !relaxing {
            if SHORTCUT {
                let before = used;
                skip_contact_free_steps(budget);
                if used != before {
                    v_per_n = 0.0;
                    continue;
                }
            }
            begin_relaxation();
        } else {
            relax(budget - used);
        }
    }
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
    phi = 0.0;
    dphi = DPHI0;
    direction = 1.0;
    relaxing = false;
    confirming = false;
    confirm_restarts = 0u;
    relax_steps = vec2<u32>(0u, 0u);
    scale = 0.0;
    b = 0.0;
    dt = 0.0;
    compression_steps = vec2<u32>(0u, 0u);
    md_steps = vec2<u32>(0u, 0u);
    v_per_n = 0.0;
    status = STATUS_RUNNING;
    // The new positions are visible before anything reads them.
    workgroupBarrier();
    seed = escape_seed();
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
    // Every invocation reads the same scalars (nothing writes them in this
    // dispatch before `store_slot`, after many barriers).
    phi = slot_real[base + 2u * N2];
    dphi = slot_real[base + 2u * N2 + 1u];
    direction = slot_real[base + 2u * N2 + 2u];
    v_per_n = slot_real[base + 2u * N2 + 3u];
    status = m.status;
    seed = m.seed;
    relaxing = (m.relaxing & 1u) != 0u;
    confirming = (m.relaxing & 2u) != 0u;
    confirm_restarts = m.relaxing >> 2u;
    relax_steps = vec2<u32>(m.relax_lo, m.relax_hi);
    compression_steps = vec2<u32>(m.compression_lo, m.compression_hi);
    md_steps = vec2<u32>(m.md_lo, m.md_hi);
    workgroupBarrier();
    if relaxing {
        // Scale, b, dt and the forces are functions of (phi, x), recomputed
        // bit for bit as in finder.wgsl.
        set_scale();
        forces_owned();
    }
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
    if lid == 0u {
        slot_real[base + 2u * N2] = phi;
        slot_real[base + 2u * N2 + 1u] = dphi;
        slot_real[base + 2u * N2 + 2u] = direction;
        slot_real[base + 2u * N2 + 3u] = v_per_n;
        slot_meta[slot] = SlotMeta(
            id, status, select(0u, 1u, relaxing) | select(0u, 2u, confirming) | (confirm_restarts << 2u), seed,
            relax_steps.x, relax_steps.y,
            compression_steps.x, compression_steps.y,
            md_steps.x, md_steps.y, 0u, 0u,
        );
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
    if lid == 0u {
        out_meta[o] = OutMeta(
            id, status,
            compression_steps.x, compression_steps.y,
            md_steps.x, md_steps.y, 0u, 0u,
        );
        out_real[base + N2] = phi;
        out_real[base + N2 + 1u] = v_per_n;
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
    let budget = params.steps_per_dispatch;
    used = 0u;
    if lid == 0u {
        shared_meta = slot_meta[slot];
    }
    let m = workgroupUniformLoad(&shared_meta);
    var id = m.id;
    if id != EMPTY {
        load_slot(slot, m);
    }
    loop {
        if id == EMPTY {
            if used >= budget {
                break;
            }
            if lid == 0u {
                let k = atomicAdd(&control.claimed, 1u);
                shared_claim = vec2<u32>(control.claim_base + k, control.claim_limit);
            }
            let claim = workgroupUniformLoad(&shared_claim);
            if claim.x >= claim.y {
                break;
            }
            start_trajectory(claim.x);
            id = claim.x;
        }
        advance(budget);
        if status == STATUS_RUNNING {
            break;
        }
        write_result(id);
        id = EMPTY;
    }
    if id != EMPTY {
        store_slot(slot, id);
        if lid == 0u {
            atomicAdd(&control.live, 1u);
        }
    } else if m.id != EMPTY && lid == 0u {
        slot_meta[slot].id = EMPTY;
    }
}
