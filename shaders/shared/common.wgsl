// Pure per-disk helpers of docs/model.md ("Interactions"), shared by both finder
// layouts (`shaders/finder.wgsl`, `shaders/finder_wide.wgsl`) and by
// `shaders/shared/forces.wgsl`. Same expressions as `src/model/contact.rs`.
//
// Needs from the prelude (src/gpu/shader.rs): `real`, N2, N_SMALL, A_SMALL,
// A_LARGE, REAL_MAX; from the kernel: `x` (the escape seed); from
// `shaders/shared/state.wgsl`: `seed` (the escape helpers).

// Relative diameter `a_i`: small labels first (System::relative_diameters).
fn relative(i: u32) -> real {
    return select(A_SMALL, A_LARGE, i >= N_SMALL);
}

// `Wall::distance` for Left (0), Right (1), Bottom (2), Top (3).
fn wall_distance(wall: u32, xi: real, yi: real) -> real {
    switch wall {
        case 0u: { return xi; }
        case 1u: { return 1.0 - xi; }
        case 2u: { return yi; }
        default: { return 1.0 - yi; }
    }
}

// A finite number (not NaN, not infinite). Written as a comparison because
// WGSL has no isnan/isinf and cannot bitcast f64; false for NaN under IEEE.
fn is_finite(a: real) -> bool {
    return abs(a) <= REAL_MAX;
}

// Rust's `f64::min`: a NaN argument loses to the other one.
fn min_rs(a: real, b: real) -> real {
    if b < a {
        return b;
    }
    if a == a {
        return a;
    }
    return b;
}

// One wall term `(delta / sigma)^2 / 2` of `energy`.
fn wall_energy(wall: u32, xi: real, yi: real, si: real) -> real {
    let delta = 0.5 * si - wall_distance(wall, xi, yi);
    if delta > 0.0 {
        let q = delta / si;
        return 0.5 * q * q;
    }
    return 0.0;
}

// `hash32` of src/model/finder.rs (lowbias32; u32 arithmetic wraps).
fn hash32(a: u32) -> u32 {
    var h = a;
    h ^= h >> 16u;
    h *= 0x7feb352du;
    h ^= h >> 15u;
    h *= 0x846ca68bu;
    h ^= h >> 16u;
    return h;
}

// `escape_seed` of src/model/finder.rs: a hash of the initial coordinates as
// 31-bit fixed point. Reads the kernel's `x` (private in finder.wgsl,
// workgroup memory in finder_wide.wgsl, where every invocation computes the
// same value).
fn escape_seed() -> u32 {
    var h = 0x9e3779b9u;
    for (var k = 0u; k < N2; k++) {
        h = hash32(h ^ u32(clamp(x[k], 0.0, 1.0) * 2147483648.0));
    }
    return h;
}

// `escape_unit`: the kick direction of coordinate `k` at compression step
// `step`, in [-1, 1), exact in f64. Reads the kernel's `seed`.
fn escape_unit(step: u32, k: u32) -> real {
    let h = hash32(hash32(step * N2 + k) ^ seed);
    return real(h) * (2.0 / 4294967296.0) - 1.0;
}
