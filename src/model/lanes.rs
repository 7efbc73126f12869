//! f64 vectors for the SIMD engine's lanes: one trajectory per lane.
//!
//! Why `std::arch` and not a crate: the engine needs eleven operations (add,
//! sub, mul, div, sqrt, four comparisons, a select and a mask read), each of
//! which must be the IEEE-754 correctly rounded scalar operation applied lane
//! by lane, never a fused multiply-add or an approximate reciprocal, so that
//! every lane is bitwise the scalar finder. `std::arch` guarantees exactly
//! that and detects AVX at run time; `wide` picks its width at compile time
//! (no AVX on a default x86-64 build), and `pulp`'s wider API buys nothing
//! here. Without AVX the engine takes SSE2 (baseline on x86-64); in a
//! browser (wasm32 built with `simd128`, as `scripts/web.sh` builds it) one
//! f64x2, as SSE2; elsewhere (NEON on aarch64, ...) a plain array type
//! that the compiler vectorises. wasm's f64x2 operations are IEEE-754 lane by
//! lane and it has no fused multiply-add outside `relaxed-simd` (not enabled),
//! so the browser's lanes are bitwise the native ones too.
//!
//! Comparisons follow the scalar code's NaN behaviour: `not_ge(a, b)` is
//! `!(a >= b)` (true when either is NaN), `lt`/`gt` are ordered (false on NaN).

// The negated comparisons are the point: they are the scalar code's NaN rules.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// A vector of f64 lanes.
pub trait F64s: Copy + std::fmt::Debug + Send {
    /// Lanes per vector.
    const WIDTH: usize;
    /// What [`crate::engine::cpu::CpuEngine::describe`] calls it.
    const NAME: &'static str;
    type Mask: Copy;

    fn splat(x: f64) -> Self;
    /// Lane `l` is `f(l)`, called for `l` in order.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// The lanes, first [`Self::WIDTH`] of the array (the rest zero).
    fn to_array(self) -> [f64; 4];
    fn lane(self, l: usize) -> f64;
    fn set_lane(&mut self, l: usize, x: f64);
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    fn sqrt(self) -> Self;
    /// `!(self >= o)`.
    fn not_ge(self, o: Self) -> Self::Mask;
    /// `!(self <= o)`.
    fn not_le(self, o: Self) -> Self::Mask;
    /// `self < o`, false on NaN.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self > o`, false on NaN.
    fn gt(self, o: Self) -> Self::Mask;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Per lane: `mask ? a : b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Per lane: `mask ? a : +0`.
    fn keep(mask: Self::Mask, a: Self) -> Self;
    /// Per lane: `mask ? +0 : a`.
    fn keep_not(mask: Self::Mask, a: Self) -> Self;
    /// Bit `l` set where lane `l` of the mask is true.
    fn bits(mask: Self::Mask) -> u32;
}

/// Lanes as a plain array: the fallback on targets without the intrinsics
/// below, and the reference the intrinsic types are tested against.
#[derive(Clone, Copy, Debug)]
pub struct Portable<const W: usize>([f64; W]);

impl<const W: usize> Portable<W> {
    #[inline(always)]
    fn map2(self, o: Self, op: impl Fn(f64, f64) -> f64) -> Self {
        Portable(std::array::from_fn(|l| op(self.0[l], o.0[l])))
    }
    #[inline(always)]
    fn test(self, o: Self, op: impl Fn(f64, f64) -> bool) -> [bool; W] {
        std::array::from_fn(|l| op(self.0[l], o.0[l]))
    }
}

impl<const W: usize> F64s for Portable<W> {
    const WIDTH: usize = W;
    const NAME: &'static str = "portable";
    type Mask = [bool; W];

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; W])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Portable(std::array::from_fn(f))
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let mut out = [0.0; 4];
        out[..W].copy_from_slice(&self.0);
        out
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        self.0[l]
    }
    #[inline(always)]
    fn set_lane(&mut self, l: usize, x: f64) {
        self.0[l] = x;
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.map2(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.map2(o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.map2(o, |a, b| a * b)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.map2(o, |a, b| a / b)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Portable(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn not_ge(self, o: Self) -> [bool; W] {
        self.test(o, |a, b| !(a >= b))
    }
    #[inline(always)]
    fn not_le(self, o: Self) -> [bool; W] {
        self.test(o, |a, b| !(a <= b))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> [bool; W] {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; W] {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn and(a: [bool; W], b: [bool; W]) -> [bool; W] {
        std::array::from_fn(|l| a[l] & b[l])
    }
    #[inline(always)]
    fn or(a: [bool; W], b: [bool; W]) -> [bool; W] {
        std::array::from_fn(|l| a[l] | b[l])
    }
    #[inline(always)]
    fn select(mask: [bool; W], a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(
            |l| if mask[l] { a.0[l] } else { b.0[l] },
        ))
    }
    #[inline(always)]
    fn keep(mask: [bool; W], a: Self) -> Self {
        Self::select(mask, a, Self::splat(0.0))
    }
    #[inline(always)]
    fn keep_not(mask: [bool; W], a: Self) -> Self {
        Self::select(mask, Self::splat(0.0), a)
    }
    #[inline(always)]
    fn bits(mask: [bool; W]) -> u32 {
        mask.iter()
            .enumerate()
            .fold(0, |bits, (l, &m)| bits | (u32::from(m) << l))
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx, Sse2};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::F64s;

    /// Two lanes of SSE2, which every x86-64 CPU has.
    #[derive(Clone, Copy, Debug)]
    pub struct Sse2(__m128d);

    // SAFETY (every `unsafe` below): SSE2 is part of the x86-64 baseline, so
    // its intrinsics are always available.
    impl F64s for Sse2 {
        const WIDTH: usize = 2;
        const NAME: &'static str = "sse2";
        type Mask = __m128d;

        #[inline(always)]
        fn splat(x: f64) -> Self {
            Sse2(unsafe { _mm_set1_pd(x) })
        }
        #[inline(always)]
        fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
            let (a, b) = (f(0), f(1));
            Sse2(unsafe { _mm_set_pd(b, a) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn lane(self, l: usize) -> f64 {
            let mut out = [0.0; 2];
            unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
            out[l]
        }
        #[inline(always)]
        fn set_lane(&mut self, l: usize, x: f64) {
            let mut out = [0.0; 2];
            unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
            out[l] = x;
            self.0 = unsafe { _mm_loadu_pd(out.as_ptr()) };
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Sse2(unsafe { _mm_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Sse2(unsafe { _mm_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Sse2(unsafe { _mm_mul_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Sse2(unsafe { _mm_div_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Sse2(unsafe { _mm_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn not_ge(self, o: Self) -> __m128d {
            unsafe { _mm_cmpnge_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn not_le(self, o: Self) -> __m128d {
            unsafe { _mm_cmpnle_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m128d {
            unsafe { _mm_cmplt_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m128d {
            unsafe { _mm_cmpgt_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn and(a: __m128d, b: __m128d) -> __m128d {
            unsafe { _mm_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m128d, b: __m128d) -> __m128d {
            unsafe { _mm_or_pd(a, b) }
        }
        #[inline(always)]
        fn select(mask: __m128d, a: Self, b: Self) -> Self {
            // SSE2 has no blend: (mask & a) | (!mask & b), exact bit for bit.
            Sse2(unsafe { _mm_or_pd(_mm_and_pd(mask, a.0), _mm_andnot_pd(mask, b.0)) })
        }
        #[inline(always)]
        fn keep(mask: __m128d, a: Self) -> Self {
            // A compare's mask is all ones or all zeros per lane.
            Sse2(unsafe { _mm_and_pd(mask, a.0) })
        }
        #[inline(always)]
        fn keep_not(mask: __m128d, a: Self) -> Self {
            Sse2(unsafe { _mm_andnot_pd(mask, a.0) })
        }
        #[inline(always)]
        fn bits(mask: __m128d) -> u32 {
            unsafe { _mm_movemask_pd(mask) as u32 }
        }
    }

    /// Four lanes of AVX. Only made after `is_x86_feature_detected!("avx")`
    /// ([`super::LaneKind::detect`]), and only used inside functions compiled
    /// with `#[target_feature(enable = "avx")]`.
    #[derive(Clone, Copy, Debug)]
    pub struct Avx(__m256d);

    // SAFETY (every `unsafe` below): the engine runs this type only when the
    // CPU reported AVX at run time.
    impl F64s for Avx {
        const WIDTH: usize = 4;
        const NAME: &'static str = "avx";
        type Mask = __m256d;

        #[inline(always)]
        fn splat(x: f64) -> Self {
            Avx(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
            let (a, b, c, d) = (f(0), f(1), f(2), f(3));
            Avx(unsafe { _mm256_set_pd(d, c, b, a) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn lane(self, l: usize) -> f64 {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out[l]
        }
        #[inline(always)]
        fn set_lane(&mut self, l: usize, x: f64) {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out[l] = x;
            self.0 = unsafe { _mm256_loadu_pd(out.as_ptr()) };
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Avx(unsafe { _mm256_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Avx(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Avx(unsafe { _mm256_mul_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Avx(unsafe { _mm256_div_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Avx(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn not_ge(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_NGE_UQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn not_le(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_NLE_UQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn and(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_or_pd(a, b) }
        }
        #[inline(always)]
        fn select(mask: __m256d, a: Self, b: Self) -> Self {
            Avx(unsafe { _mm256_blendv_pd(b.0, a.0, mask) })
        }
        #[inline(always)]
        fn keep(mask: __m256d, a: Self) -> Self {
            // A compare's mask is all ones or all zeros per lane; a plain
            // AND, since LLVM lowers a blend with zero through AVX2 integer
            // compares, split in halves on AVX alone.
            Avx(unsafe { _mm256_and_pd(mask, a.0) })
        }
        #[inline(always)]
        fn keep_not(mask: __m256d, a: Self) -> Self {
            Avx(unsafe { _mm256_andnot_pd(mask, a.0) })
        }
        #[inline(always)]
        fn bits(mask: __m256d) -> u32 {
            unsafe { _mm256_movemask_pd(mask) as u32 }
        }
    }
}

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
pub use wasm::Simd128;

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod wasm {
    use std::arch::wasm32::*;

    use super::F64s;

    /// Two lanes in one wasm `f64x2`, as native SSE2. Two `f64x2` a lane
    /// set (four trajectories) were tried first: the N = 3 state alone is
    /// then 36 vectors against x86-64's 16 registers, and the browser's JIT
    /// spilled it, running the default map at native scalar speed
    /// (docs/web.md).
    #[derive(Clone, Copy, Debug)]
    pub struct Simd128(v128);

    // The intrinsics are safe to call: the whole module is compiled with
    // `simd128` (the `cfg` above), so no caller lacks the feature.
    impl F64s for Simd128 {
        const WIDTH: usize = 2;
        const NAME: &'static str = "simd128";
        type Mask = v128;

        #[inline(always)]
        fn splat(x: f64) -> Self {
            Simd128(f64x2_splat(x))
        }
        #[inline(always)]
        fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
            let (a, b) = (f(0), f(1));
            Simd128(f64x2(a, b))
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            [
                f64x2_extract_lane::<0>(self.0),
                f64x2_extract_lane::<1>(self.0),
                0.0,
                0.0,
            ]
        }
        #[inline(always)]
        fn lane(self, l: usize) -> f64 {
            if l == 0 {
                f64x2_extract_lane::<0>(self.0)
            } else {
                f64x2_extract_lane::<1>(self.0)
            }
        }
        #[inline(always)]
        fn set_lane(&mut self, l: usize, x: f64) {
            self.0 = if l == 0 {
                f64x2_replace_lane::<0>(self.0, x)
            } else {
                f64x2_replace_lane::<1>(self.0, x)
            };
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            Simd128(f64x2_add(self.0, o.0))
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            Simd128(f64x2_sub(self.0, o.0))
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            Simd128(f64x2_mul(self.0, o.0))
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            Simd128(f64x2_div(self.0, o.0))
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Simd128(f64x2_sqrt(self.0))
        }
        #[inline(always)]
        fn not_ge(self, o: Self) -> v128 {
            // `ge` is ordered (false on NaN), so its complement is true there.
            v128_not(f64x2_ge(self.0, o.0))
        }
        #[inline(always)]
        fn not_le(self, o: Self) -> v128 {
            v128_not(f64x2_le(self.0, o.0))
        }
        #[inline(always)]
        fn lt(self, o: Self) -> v128 {
            f64x2_lt(self.0, o.0)
        }
        #[inline(always)]
        fn gt(self, o: Self) -> v128 {
            f64x2_gt(self.0, o.0)
        }
        #[inline(always)]
        fn and(a: v128, b: v128) -> v128 {
            v128_and(a, b)
        }
        #[inline(always)]
        fn or(a: v128, b: v128) -> v128 {
            v128_or(a, b)
        }
        #[inline(always)]
        fn select(mask: v128, a: Self, b: Self) -> Self {
            Simd128(v128_bitselect(a.0, b.0, mask))
        }
        #[inline(always)]
        fn keep(mask: v128, a: Self) -> Self {
            // A compare's mask is all ones or all zeros per lane.
            Simd128(v128_and(mask, a.0))
        }
        #[inline(always)]
        fn keep_not(mask: v128, a: Self) -> Self {
            Simd128(v128_andnot(a.0, mask))
        }
        #[inline(always)]
        fn bits(mask: v128) -> u32 {
            u32::from(i64x2_bitmask(mask))
        }
    }
}

/// Which vectors the SIMD engine runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LaneKind {
    /// Four lanes of AVX (x86-64, detected at run time).
    Avx,
    /// Two lanes of SSE2 (every x86-64).
    Sse2,
    /// Two lanes in one wasm `f64x2` (wasm32 built with `simd128`).
    Simd128,
    /// Four lanes as a plain array (any target).
    Portable,
}

impl LaneKind {
    /// The widest kind this CPU runs.
    pub fn detect() -> LaneKind {
        Self::available()[0]
    }

    /// Every kind this CPU runs, widest first.
    pub fn available() -> Vec<LaneKind> {
        [
            LaneKind::Avx,
            LaneKind::Sse2,
            LaneKind::Simd128,
            LaneKind::Portable,
        ]
        .into_iter()
        .filter(|k| k.is_available())
        .collect()
    }

    pub fn is_available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            LaneKind::Avx => std::arch::is_x86_feature_detected!("avx"),
            #[cfg(target_arch = "x86_64")]
            LaneKind::Sse2 => true,
            #[cfg(not(target_arch = "x86_64"))]
            LaneKind::Avx | LaneKind::Sse2 => false,
            LaneKind::Simd128 => cfg!(all(target_arch = "wasm32", target_feature = "simd128")),
            LaneKind::Portable => true,
        }
    }

    /// [`verify`] on this kind's vectors: every operation bitwise the scalar one.
    pub fn verify(self) -> Result<(), String> {
        if !self.is_available() {
            return Err(format!("this CPU cannot run {} lanes", self.name()));
        }
        match self {
            #[cfg(target_arch = "x86_64")]
            LaneKind::Avx => verify::<Avx>(),
            #[cfg(target_arch = "x86_64")]
            LaneKind::Sse2 => verify::<Sse2>(),
            #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
            LaneKind::Simd128 => verify::<Simd128>(),
            LaneKind::Portable => verify::<Portable<4>>(),
            // Not available on this target: refused above.
            #[allow(unreachable_patterns)]
            _ => unreachable!(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LaneKind::Avx => "avx f64x4",
            LaneKind::Sse2 => "sse2 f64x2",
            LaneKind::Simd128 => "simd128 f64x2",
            LaneKind::Portable => "portable f64x4",
        }
    }

    pub fn width(self) -> usize {
        match self {
            LaneKind::Avx | LaneKind::Portable => 4,
            LaneKind::Sse2 | LaneKind::Simd128 => 2,
        }
    }
}

/// Every operation of `V` against the scalar one, bit for bit, on values
/// that include NaN, infinities, zeros of both signs and subnormals; the
/// first difference, if any. The unit tests run it natively; the browser
/// runs it on its own lanes (`basins.lanesCheck()`, tests/web.rs), where
/// `cargo test` cannot go.
// `== !(x >= y)` spells the scalar code's NaN rule as the scalar code does.
#[allow(clippy::nonminimal_bool)]
pub fn verify<V: F64s>() -> Result<(), String> {
    let values = [
        0.0,
        -0.0,
        1.0,
        -2.5,
        1e-310,
        3.0e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        0.1,
        0.7,
        -1e-17,
    ];
    let load = |at: usize| {
        let mut v = V::splat(0.0);
        for l in 0..V::WIDTH {
            v.set_lane(l, values[(at + 5 * l) % values.len()]);
        }
        v
    };
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for i in 0..values.len() {
        for j in 0..values.len() {
            let (a, b) = (load(i), load(j));
            for l in 0..V::WIDTH {
                let (x, y) = (a.lane(l), b.lane(l));
                let bit = |m: V::Mask| V::bits(m) >> l & 1 == 1;
                let pick = V::select(a.lt(b), a, b).lane(l);
                let kept = V::keep(a.lt(b), a).lane(l);
                let dropped = V::keep_not(a.lt(b), a).lane(l);
                let built = V::from_fn(|k| values[(i + 5 * k) % values.len()]);
                let checks = [
                    ("add", same(a.add(b).lane(l), x + y)),
                    ("sub", same(a.sub(b).lane(l), x - y)),
                    ("mul", same(a.mul(b).lane(l), x * y)),
                    ("div", same(a.div(b).lane(l), x / y)),
                    ("sqrt", same(a.sqrt().lane(l), x.sqrt())),
                    ("not_ge", bit(a.not_ge(b)) == !(x >= y)),
                    ("not_le", bit(a.not_le(b)) == !(x <= y)),
                    ("lt", bit(a.lt(b)) == (x < y)),
                    ("gt", bit(a.gt(b)) == (x > y)),
                    ("and", bit(V::and(a.lt(b), a.not_ge(b))) == (x < y)),
                    (
                        "or",
                        bit(V::or(a.lt(b), a.not_le(b))) == (x < y || !(x <= y)),
                    ),
                    ("select", same(pick, if x < y { x } else { y })),
                    ("keep", same(kept, if x < y { x } else { 0.0 })),
                    ("keep_not", same(dropped, if x < y { 0.0 } else { x })),
                    ("from_fn", same(built.lane(l), x)),
                    ("to_array", same(a.to_array()[l], x)),
                ];
                if let Some((op, _)) = checks.iter().find(|(_, ok)| !ok) {
                    return Err(format!(
                        "{} lanes: {op} differs from the scalar operation in lane {l} at ({x:e}, {y:e})",
                        V::NAME
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_lanes_are_the_scalar_operations() {
        verify::<Portable<4>>().unwrap();
        verify::<Portable<2>>().unwrap();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_lanes_are_the_scalar_operations() {
        verify::<Sse2>().unwrap();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_are_the_scalar_operations() {
        if !LaneKind::Avx.is_available() {
            eprintln!("this CPU has no AVX: nothing to check");
            return;
        }
        verify::<Avx>().unwrap();
    }
}
