//! A trajectory's seed and the integer hash that draws from it: the
//! saddle-escape kicks, the signs of mode steps. Exact in integers, so the
//! GPU kernels draw the same numbers.

/// Chris Wellons' `lowbias32` integer hash; `shaders/shared/common.wgsl` has the
/// same function (u32 arithmetic wraps in both).
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// The kicks' seed of a trajectory: a hash of its initial coordinates, each
/// clamped to the box and read as a 31-bit fixed-point number, so that it
/// never depends on the batch, shard or backend a start runs in.
pub fn escape_seed(initial: &[f64]) -> u32 {
    initial.iter().fold(0x9e37_79b9, |h, &x| {
        let q = (x.clamp(0.0, 1.0) * 2_147_483_648.0) as u32;
        hash32(h ^ q)
    })
}

/// The kick direction `u` in `[-1, 1)` of coordinate `k` at compression step
/// `step` (its low 32 bits); exact in f64, so the GPU's value is the same.
pub fn escape_unit(seed: u32, step: u32, k: u32, n2: u32) -> f64 {
    let h = hash32(hash32(step.wrapping_mul(n2).wrapping_add(k)) ^ seed);
    f64::from(h) * (2.0 / 4_294_967_296.0) - 1.0
}
