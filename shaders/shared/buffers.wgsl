// The buffers of the finder, shared by both layouts (`shaders/finder.wgsl`,
// `shaders/finder_wide.wgsl`), which the same host code drives
// (src/gpu/finder.rs). Keep every struct in sync with `gpu::layout`
// (src/gpu/layout.rs; tests/shader_validation.rs checks sizes and offsets).
//
// Needs from the prelude: `real`. A slot is one invocation in the thread
// layout and one workgroup in the workgroup layout.

struct FinderParams {
    slots: u32,
    steps_per_dispatch: u32,
    inbox_capacity: u32,
    out_capacity: u32,
    // Always 0, but unknown to the compiler: `opaque` uses it to stop
    // algebraic simplification (lavapipe's NIR folds (t - x) - y to 0 for
    // non-`exact` SPIR-V, which would erase the Kahan compensation).
    opaque_zero: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct FinderControl {
    // First batch index of the inbox not yet claimed (host-written).
    claim_base: u32,
    // One past the last batch index uploaded into the inbox (host-written).
    claim_limit: u32,
    // Claims made since the host reset it; indices past the limit fail.
    claimed: atomic<u32>,
    // Records written into the out ring since the host reset it.
    finished: atomic<u32>,
    // Slots still holding a running trajectory after the dispatch.
    live: atomic<u32>,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// 64-bit counters are (lo, hi).
struct SlotMeta {
    id: u32,
    status: u32,
    // Bit 0: relaxing, bit 1: confirming, bits 2..: confirmation restarts.
    relaxing: u32,
    // The saddle-escape kicks' seed (`Finder::seed`).
    seed: u32,
    relax_lo: u32,
    relax_hi: u32,
    compression_lo: u32,
    compression_hi: u32,
    md_lo: u32,
    md_hi: u32,
    _pad1: u32,
    _pad2: u32,
}

struct OutMeta {
    id: u32,
    status: u32,
    compression_lo: u32,
    compression_hi: u32,
    md_lo: u32,
    md_hi: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: FinderParams;
@group(0) @binding(1) var<storage, read_write> control: FinderControl;
@group(0) @binding(2) var<storage, read_write> slot_meta: array<SlotMeta>;
// Per slot: x[2N], v[2N], phi, dphi, direction, v_per_n, then (COMPENSATED
// only) xc[2N]: SLOT_REALS.
@group(0) @binding(3) var<storage, read_write> slot_real: array<real>;
// Ring of initial positions, 2N per entry; entry of batch index k at k % capacity.
@group(0) @binding(4) var<storage, read> inbox: array<real>;
@group(0) @binding(5) var<storage, read_write> out_meta: array<OutMeta>;
// Per record: positions[2N], phi, v_per_n (OUT_REALS).
@group(0) @binding(6) var<storage, read_write> out_real: array<real>;
