//! Host mirrors of the GPU structs: one `#[repr(C)]` Pod struct per WGSL
//! struct, padding spelled out, sizes pinned by tests.
//!
//! Keep in sync with `shaders/finder.wgsl` and `shaders/paint.wgsl`.

use bytemuck::{Pod, Zeroable};

/// Slot id of a slot without a trajectory. Keep in sync with `EMPTY` of the
/// prelude (src/gpu/shader.rs).
pub const EMPTY: u32 = u32::MAX;

/// Per-dispatch parameters of the finder (uniform).
/// Keep in sync with `FinderParams` in `shaders/finder.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FinderParams {
    pub slots: u32,
    /// MD steps each slot may spend per dispatch.
    pub steps_per_dispatch: u32,
    /// Entries of the inbox ring.
    pub inbox_capacity: u32,
    /// Records of the out ring.
    pub out_capacity: u32,
    /// Always 0; the kernel ORs it into bits to hide values from the
    /// optimiser (see `opaque` in `shaders/finder.wgsl`).
    pub opaque_zero: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// The work-queue counters. Keep in sync with `FinderControl` in
/// `shaders/finder.wgsl` (where `claimed`, `finished`, `live` are atomics).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FinderControl {
    pub claim_base: u32,
    pub claim_limit: u32,
    pub claimed: u32,
    pub finished: u32,
    pub live: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// Integer state of one slot; 64-bit counters as (lo, hi) pairs because WGSL
/// on Vulkan has no portable u64. Keep in sync with `SlotMeta` in `shaders/finder.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct SlotMeta {
    pub id: u32,
    pub status: u32,
    /// Bit 0: inside a relaxation; bit 1: it is a jam confirmation; bits 2..:
    /// confirmations that restarted the compression (`MAX_CONFIRM_RESTARTS`).
    pub relaxing: u32,
    /// The saddle-escape kicks' seed (`Finder::seed`).
    pub seed: u32,
    pub relax_lo: u32,
    pub relax_hi: u32,
    pub compression_lo: u32,
    pub compression_hi: u32,
    pub md_lo: u32,
    pub md_hi: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

impl SlotMeta {
    pub const EMPTY: SlotMeta = SlotMeta {
        id: EMPTY,
        status: 0,
        relaxing: 0,
        seed: 0,
        relax_lo: 0,
        relax_hi: 0,
        compression_lo: 0,
        compression_hi: 0,
        md_lo: 0,
        md_hi: 0,
        _pad1: 0,
        _pad2: 0,
    };
}

/// Integer part of one finished trajectory's record.
/// Keep in sync with `OutMeta` in `shaders/finder.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct OutMeta {
    pub id: u32,
    pub status: u32,
    pub compression_lo: u32,
    pub compression_hi: u32,
    pub md_lo: u32,
    pub md_hi: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

impl OutMeta {
    pub fn compression_steps(&self) -> u64 {
        u64::from(self.compression_lo) | (u64::from(self.compression_hi) << 32)
    }
    pub fn md_steps(&self) -> u64 {
        u64::from(self.md_lo) | (u64::from(self.md_hi) << 32)
    }
}

/// Parameters of the painter (uniform).
/// Keep in sync with `PaintParams` in `shaders/paint.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PaintParams {
    pub width: u32,
    pub height: u32,
    pub ramp_offset: u32,
    pub n_colors: u32,
    pub range_lo: f32,
    pub range_hi: f32,
    pub _pad0: u32,
    pub _pad1: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, size_of};

    #[test]
    fn finder_struct_sizes_match_wgsl() {
        // WGSL sizes: structs of u32 fields only, 4-byte aligned, no implicit padding.
        assert_eq!(size_of::<FinderParams>(), 32);
        assert_eq!(size_of::<FinderControl>(), 32);
        assert_eq!(size_of::<SlotMeta>(), 48);
        assert_eq!(size_of::<OutMeta>(), 32);
        assert_eq!(align_of::<SlotMeta>(), 4);
    }

    #[test]
    fn paint_params_size_matches_wgsl() {
        // A uniform struct: 32 bytes, a multiple of 16.
        assert_eq!(size_of::<PaintParams>(), 32);
    }

    #[test]
    fn out_meta_counters_join_halves() {
        let m = OutMeta {
            md_lo: 7,
            md_hi: 2,
            compression_lo: u32::MAX,
            compression_hi: 0,
            ..Default::default()
        };
        assert_eq!(m.md_steps(), (2u64 << 32) + 7);
        assert_eq!(m.compression_steps(), u64::from(u32::MAX));
    }
}
