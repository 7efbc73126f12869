// The pixel painter: labels and scalar values to an RGBA8 texture.
//
// GPU twin of `paint_pixel` in `src/paint.rs`, with exactly its arithmetic.
// The host (src/gpu/paint.rs) checks every label against the palette first,
// as the CPU's indexing would.

// Keep in sync with `gpu::layout::PaintParams` (src/gpu/layout.rs).
struct PaintParams {
    width: u32,
    height: u32,
    ramp_offset: u32,
    n_colors: u32,
    range_lo: f32,
    range_hi: f32,
    _pad0: u32,
    _pad1: u32,
}

// `crate::paint::LABEL_SCALAR` and `RAMP_LEN`.
const LABEL_SCALAR: u32 = 0xffffffffu;
const RAMP_LEN: u32 = 256u;

@group(0) @binding(0) var<uniform> params: PaintParams;
@group(0) @binding(1) var<storage, read> labels: array<u32>;
@group(0) @binding(2) var<storage, read> values: array<f32>;
// Palette entries as RGBA8 packed little-endian into a u32 (r in the low byte).
@group(0) @binding(3) var<storage, read> colors: array<u32>;
@group(0) @binding(4) var image: texture_storage_2d<rgba8unorm, write>;

fn palette_entry(index: u32) -> u32 {
    return colors[min(index, params.n_colors - 1u)];
}

// `paint_pixel`: the packed colour of one pixel.
fn paint_pixel(label: u32, value: f32) -> u32 {
    if label != LABEL_SCALAR {
        return palette_entry(label);
    }
    let span = params.range_hi - params.range_lo;
    var t = 0.0;
    if span > 0.0 {
        t = (value - params.range_lo) / span;
    }
    // Rust's `clamp(0, 1)` keeps a NaN, and `NaN as u32` is 0: the same
    // index as t = 0, which this comparison form gives without relying on
    // how a driver's clamp or float-to-int conversion treats NaN.
    if !(t > 0.0) {
        t = 0.0;
    }
    if t > 1.0 {
        t = 1.0;
    }
    let index = min(u32(t * f32(RAMP_LEN)), RAMP_LEN - 1u);
    return palette_entry(params.ramp_offset + index);
}

@compute @workgroup_size(8, 8)
fn paint(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= params.width || gid.y >= params.height {
        return;
    }
    let k = gid.y * params.width + gid.x;
    let c = paint_pixel(labels[k], values[k]);
    // Bytes b / 255 convert back to exactly b on the unorm store.
    textureStore(image, vec2<u32>(gid.x, gid.y), unpack4x8unorm(c));
}
