// The packing finder of MODEL.md, one invocation per slot, resumable.
//
// GPU twin of `Finder::advance` in `src/model/finder.rs`: the functions below
// carry the CPU's names and loop shapes (advance, skip_contact_free_steps,
// begin_relaxation, relax, finish_relaxation, set_scale) and the same
// expressions in the same order.
//
// One dispatch advances every slot by at most `params.steps_per_dispatch` MD
// steps (lavapipe ends an invocation after 65,535 loop iterations in total, so
// the host sizes that budget by N, see `src/gpu/finder.rs`). A slot whose
// trajectory ends writes its record into the `out` ring and claims the next
// initial condition of the `inbox` ring with an atomic counter, then spends
// the rest of its budget on it. The host tops up the inbox and drains the
// out ring between dispatch rounds.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N, N2, WG, PI_SUM_A2,
// B_TILDE, DT_TILDE, DPHI0, K_TOL, V_TOL, DPHI_MIN, PHI_MAX, MAX_RELAX, ESCAPE,
// CONFIRM_K_TOL,
// SHORTCUT, COMPENSATED, `opaque`, SLOT_REALS, OUT_REALS, EMPTY and the STATUS_* codes, plus
// `shaders/shared/buffers.wgsl` and `shaders/shared/forces.wgsl`.


// The scalar fields of `Finder`.
var<private> phi: real;
var<private> dphi: real;
var<private> direction: real;
var<private> relaxing: bool;
// The current relaxation is a jam confirmation (Protocol::confirm_k_tol).
var<private> confirming: bool;
// Confirmations that restarted the compression (MAX_CONFIRM_RESTARTS).
var<private> confirm_restarts: u32;
var<private> relax_steps: vec2<u32>;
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

// Every place the CPU does `md_steps += 1`.
fn count_md_step() {
    md_steps = inc64(md_steps);
    used += 1u;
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

// Diameters, damping and time step at the current `phi`.
fn set_scale() {
    let s = sqrt(4.0 * phi / PI_SUM_A2);
    for (var i = 0u; i < N; i++) {
        sigma[i] = s * relative(i);
    }
    b = B_TILDE / s;
    dt = DT_TILDE * s;
}

// Skip compression steps that cannot create a contact (MODEL.md's exact
// shortcut). Unlike the CPU it stops when the dispatch budget is spent; the
// next dispatch recomputes the same `s_free` from the same positions and goes
// on with the same additions, so the result does not depend on the split.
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
        // Same expression as `set_scale`, so the decision matches stepping.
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
    for (var k = 0u; k < N2; k++) {
        v[k] = 0.0;
    }
    v_per_n = vpn;
    var bad = !is_finite(vpn);
    for (var k = 0u; k < N2; k++) {
        bad = bad || !is_finite(x[k]);
    }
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
    let touching = forces();
    if !touching {
        // Nothing moves: a one-step relaxation with K = 0 and V = 0, exact.
        count_md_step();
        finish_relaxation(0.0);
        return;
    }
    if ESCAPE > 0.0 {
        kick();
        forces();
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
        relax_steps = inc64(relax_steps);
        count_md_step();
        let k_per_n = 0.5 * sum_v2 / real(N);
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
                    // Those steps left V = 0 and the direction at +1.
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
    for (var k = 0u; k < N2; k++) {
        x[k] = inbox[base + k];
        xc[k] = 0.0;
        v[k] = 0.0;
    }
    seed = escape_seed();
    phi = 0.0;
    dphi = DPHI0;
    direction = 1.0;
    relaxing = false;
    confirming = false;
    confirm_restarts = 0u;
    relax_steps = vec2<u32>(0u, 0u);
    b = 0.0;
    dt = 0.0;
    compression_steps = vec2<u32>(0u, 0u);
    md_steps = vec2<u32>(0u, 0u);
    v_per_n = 0.0;
    status = STATUS_RUNNING;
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
    if relaxing {
        // Diameters, b, dt and the forces are functions of (phi, x): the CPU
        // keeps them, the kernel recomputes them bit for bit.
        set_scale();
        forces();
    }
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

// `Finder::result` into the out ring.
fn write_result(id: u32) {
    let o = atomicAdd(&control.finished, 1u);
    if o >= params.out_capacity {
        // Cannot happen with the host's sizing (slots + inbox capacity);
        // the host checks `finished` against the capacity and reports it.
        return;
    }
    out_meta[o] = OutMeta(
        id, status,
        compression_steps.x, compression_steps.y,
        md_steps.x, md_steps.y, 0u, 0u,
    );
    let base = o * OUT_REALS;
    for (var k = 0u; k < N2; k++) {
        out_real[base + k] = x[k];
    }
    out_real[base + N2] = phi;
    out_real[base + N2 + 1u] = v_per_n;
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
    let budget = params.steps_per_dispatch;
    used = 0u;
    let m = slot_meta[slot];
    var id = m.id;
    if id != EMPTY {
        load_slot(slot, m);
    }
    loop {
        if id == EMPTY {
            if used >= budget {
                break;
            }
            let k = atomicAdd(&control.claimed, 1u);
            let idx = control.claim_base + k;
            if idx >= control.claim_limit {
                break;
            }
            start_trajectory(idx);
            id = idx;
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
        atomicAdd(&control.live, 1u);
    } else if m.id != EMPTY {
        slot_meta[slot].id = EMPTY;
    }
}
