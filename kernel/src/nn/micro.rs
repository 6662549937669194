//! Register-blocked f32 GEMM microkernels for the MLP's small products (a few hundred rows, inner
//! and output widths up to a few hundred), written once over a tiny vector abstraction and
//! instantiated for AVX-512F and AVX2+FMA: faer's general kernels spend most of a 128×64·64×64
//! product on dispatch and packing, which these shapes do not need (B fits in L1).
//!
//! A tile of `M` rows × `NV` vectors of the output lives in registers for the whole inner loop;
//! at each inner step it loads `NV` vectors of a B row and broadcasts one A element per tile row
//! into fused multiply-adds. Every output element is therefore computed as the chain
//! `c = start; for p in 0..inner { c = fma(a[i,p], b[p,j], c) }` with `start` = 0, the previous
//! destination value or the bias — the order the portable fallback in [`super::gemm`] follows
//! with `mul_add`, so every level produces the same bits. The epilogue (activation or activation
//! derivative) runs on the registers before the single store.

#![cfg(target_arch = "x86_64")]

use super::act::Activation;
use super::tanh::{TANH_CLAMP, TANH_P, TANH_Q};
use std::arch::x86_64::*;

/// Where a tile's accumulators start.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Start<'a> {
    /// Zero.
    Zero,
    /// The destination's current values.
    Dst,
    /// A bias row (`n` values, broadcast over the rows).
    Bias(&'a [f32]),
}

/// What happens to the accumulators before they are stored.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Epilogue<'a> {
    /// Nothing.
    None,
    /// `c = f(c)`.
    Act(Activation),
    /// `c = c · f'(y)` given the activation outputs `y` (same shape and row stride as the
    /// destination): the backward pass through a layer's non-linearity.
    Deriv(Activation, &'a [f32]),
}

/// One product `C (m×n) = start + A (m×inner) · B (inner×n)` over raw row-major views: element
/// `(i, p)` of A is at `a[i·a_rs + p·a_cs]` (so a transposed A is just other strides), B and C are
/// row-major with row strides `b_rs`, `c_rs`. The pointers come from slices borrowed for `'a`
/// ([`Product::new`]), C mutably, so a product cannot outlive or alias what it reads and writes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Product<'a> {
    pub m: usize,
    pub n: usize,
    pub inner: usize,
    pub a: *const f32,
    pub a_rs: usize,
    pub a_cs: usize,
    pub b: *const f32,
    pub b_rs: usize,
    pub c: *mut f32,
    pub c_rs: usize,
    pub start: Start<'a>,
    pub epilogue: Epilogue<'a>,
    _borrow: std::marker::PhantomData<(&'a [f32], &'a mut [f32])>,
}

/// The shape and strides of a [`Product`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Dims {
    pub m: usize,
    pub n: usize,
    pub inner: usize,
    pub a_rs: usize,
    pub a_cs: usize,
    pub b_rs: usize,
    pub c_rs: usize,
}

impl<'a> Product<'a> {
    /// A product over `a`, `b` and `c`, borrowed for as long as the product lives. The caller
    /// still checks that the slices cover every element the dimensions reach.
    pub(crate) fn new(d: Dims, a: &'a [f32], b: &'a [f32], c: &'a mut [f32], start: Start<'a>, epilogue: Epilogue<'a>) -> Self {
        Self {
            m: d.m,
            n: d.n,
            inner: d.inner,
            a: a.as_ptr(),
            a_rs: d.a_rs,
            a_cs: d.a_cs,
            b: b.as_ptr(),
            b_rs: d.b_rs,
            c: c.as_mut_ptr(),
            c_rs: d.c_rs,
            start,
            epilogue,
            _borrow: std::marker::PhantomData,
        }
    }
}

/// The vector operations the kernels need. Implementations are `#[inline(always)]` wrappers of
/// intrinsics; they are only called from functions compiled with the matching target features.
trait Simd {
    /// Lanes.
    const W: usize;
    type V: Copy;
    type M: Copy;
    /// Mask of the first `n` lanes (`1 ≤ n ≤ W`).
    unsafe fn mask(n: usize) -> Self::M;
    unsafe fn zero() -> Self::V;
    unsafe fn splat(x: f32) -> Self::V;
    unsafe fn load(p: *const f32) -> Self::V;
    /// Loads the masked lanes (the others read as 0 and their memory is not touched).
    unsafe fn load_m(p: *const f32, m: Self::M) -> Self::V;
    unsafe fn store(p: *mut f32, v: Self::V);
    /// Stores the masked lanes only.
    unsafe fn store_m(p: *mut f32, v: Self::V, m: Self::M);
    /// `a · b + c`, rounded once.
    unsafe fn fma(a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    unsafe fn add(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn sub(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn div(a: Self::V, b: Self::V) -> Self::V;
    /// `if a > b { a } else { b }` per lane (so `max(lo, NaN)` is NaN).
    unsafe fn max(a: Self::V, b: Self::V) -> Self::V;
    /// `if a < b { a } else { b }` per lane.
    unsafe fn min(a: Self::V, b: Self::V) -> Self::V;
    /// `if y <= 0 { 0 } else { g }` per lane.
    unsafe fn zero_where_le0(y: Self::V, g: Self::V) -> Self::V;
}

#[derive(Clone, Copy)]
struct Avx512;

impl Simd for Avx512 {
    const W: usize = 16;
    type V = __m512;
    type M = __mmask16;
    #[inline(always)]
    unsafe fn mask(n: usize) -> __mmask16 {
        ((1u32 << n) - 1) as u16
    }
    #[inline(always)]
    unsafe fn zero() -> __m512 {
        // SAFETY (all methods of this impl): only reached from `#[target_feature(enable =
        // "avx512f")]` entry points, called after runtime detection; pointer arguments are
        // valid for the lanes they touch (the callers' contract).
        unsafe { _mm512_setzero_ps() }
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_set1_ps(x) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn load_m(p: *const f32, m: __mmask16) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_maskz_loadu_ps(m, p) }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: __m512) {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_storeu_ps(p, v) }
    }
    #[inline(always)]
    unsafe fn store_m(p: *mut f32, v: __m512, m: __mmask16) {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_mask_storeu_ps(p, m, v) }
    }
    #[inline(always)]
    unsafe fn fma(a: __m512, b: __m512, c: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn add(a: __m512, b: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m512, b: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m512, b: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn div(a: __m512, b: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_div_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn max(a: __m512, b: __m512) -> __m512 {
        // vmaxps returns the second operand unless the first is greater.
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_max_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn min(a: __m512, b: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe { _mm512_min_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn zero_where_le0(y: __m512, g: __m512) -> __m512 {
        // SAFETY: see the note in `zero`.
        unsafe {
            let keep = _mm512_cmp_ps_mask::<_CMP_NLE_UQ>(y, _mm512_setzero_ps());
            _mm512_maskz_mov_ps(keep, g)
        }
    }
}

#[derive(Clone, Copy)]
struct Avx2;

impl Simd for Avx2 {
    const W: usize = 8;
    type V = __m256;
    type M = __m256i;
    #[inline(always)]
    unsafe fn mask(n: usize) -> __m256i {
        // SAFETY (all methods of this impl): only reached from `#[target_feature(enable =
        // "avx2,fma")]` entry points, called after runtime detection; pointer arguments are
        // valid for the lanes they touch (the callers' contract).
        unsafe { _mm256_cmpgt_epi32(_mm256_set1_epi32(n as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)) }
    }
    #[inline(always)]
    unsafe fn zero() -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_setzero_ps() }
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_set1_ps(x) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn load_m(p: *const f32, m: __m256i) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_maskload_ps(p, m) }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: __m256) {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_storeu_ps(p, v) }
    }
    #[inline(always)]
    unsafe fn store_m(p: *mut f32, v: __m256, m: __m256i) {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_maskstore_ps(p, m, v) }
    }
    #[inline(always)]
    unsafe fn fma(a: __m256, b: __m256, c: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn add(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn div(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_div_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn max(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_max_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn min(a: __m256, b: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe { _mm256_min_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn zero_where_le0(y: __m256, g: __m256) -> __m256 {
        // SAFETY: see the note in `mask`.
        unsafe {
            let keep = _mm256_cmp_ps::<_CMP_NLE_UQ>(y, _mm256_setzero_ps());
            _mm256_and_ps(keep, g)
        }
    }
}

/// [`super::tanh::fast_tanh`] on a vector, operation for operation (separate multiplies and adds,
/// no FMA), so it returns the scalar function's bits.
#[inline(always)]
unsafe fn tanh_v<S: Simd>(x: S::V) -> S::V {
    // SAFETY: the caller runs with `S`'s target features.
    unsafe {
        let x = S::min(S::splat(TANH_CLAMP), S::max(S::splat(-TANH_CLAMP), x));
        let x2 = S::mul(x, x);
        let mut p = S::splat(TANH_P[0]);
        for &c in &TANH_P[1..] {
            p = S::add(S::mul(x2, p), S::splat(c));
        }
        let p = S::mul(x, p);
        let mut q = S::splat(TANH_Q[0]);
        for &c in &TANH_Q[1..] {
            q = S::add(S::mul(x2, q), S::splat(c));
        }
        S::div(p, q)
    }
}

#[inline(always)]
unsafe fn act_v<S: Simd>(act: Activation, v: S::V) -> S::V {
    // SAFETY: the caller runs with `S`'s target features.
    unsafe {
        match act {
            Activation::Tanh => tanh_v::<S>(v),
            Activation::Relu => S::max(v, S::zero()),
            Activation::Identity => v,
        }
    }
}

#[inline(always)]
unsafe fn deriv_v<S: Simd>(act: Activation, g: S::V, y: S::V) -> S::V {
    // SAFETY: the caller runs with `S`'s target features.
    unsafe {
        match act {
            Activation::Tanh => S::mul(g, S::sub(S::splat(1.0), S::mul(y, y))),
            Activation::Relu => S::zero_where_le0(y, g),
            Activation::Identity => g,
        }
    }
}

/// One `M × NV·W` tile (the last vector masked by `last`) at row `i0`, column `j0` of `p`.
#[inline(always)]
unsafe fn tile<S: Simd, const M: usize, const NV: usize>(p: &Product<'_>, i0: usize, j0: usize, last: S::M) {
    // SAFETY: the caller guarantees rows `i0..i0 + M` and columns `j0..j0 + width` (width =
    // the lanes selected by `last` in the last vector) lie inside `p`'s views, whose memory is
    // valid; only those lanes are loaded from B, the bias and `y`, and stored to C.
    unsafe {
        let w = S::W;
        let mut acc = [[S::zero(); NV]; M];
        let c0 = p.c.add(i0 * p.c_rs + j0);
        match p.start {
            Start::Zero => {}
            Start::Dst => {
                for (i, row) in acc.iter_mut().enumerate() {
                    let ci = c0.add(i * p.c_rs);
                    for (v, a) in row.iter_mut().enumerate() {
                        *a = if v + 1 == NV { S::load_m(ci.add(v * w), last) } else { S::load(ci.add(v * w)) };
                    }
                }
            }
            Start::Bias(bias) => {
                let b0 = bias.as_ptr().add(j0);
                let mut bv = [S::zero(); NV];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = if v + 1 == NV { S::load_m(b0.add(v * w), last) } else { S::load(b0.add(v * w)) };
                }
                for row in acc.iter_mut() {
                    *row = bv;
                }
            }
        }
        let a0 = p.a.add(i0 * p.a_rs);
        let b0 = p.b.add(j0);
        for k in 0..p.inner {
            let bk = b0.add(k * p.b_rs);
            let mut bv = [S::zero(); NV];
            for (v, x) in bv.iter_mut().enumerate() {
                *x = if v + 1 == NV { S::load_m(bk.add(v * w), last) } else { S::load(bk.add(v * w)) };
            }
            let ak = a0.add(k * p.a_cs);
            for (i, row) in acc.iter_mut().enumerate() {
                let av = S::splat(*ak.add(i * p.a_rs));
                for (a, &b) in row.iter_mut().zip(&bv) {
                    *a = S::fma(av, b, *a);
                }
            }
        }
        // Store the accumulators as they are, then run the epilogue over the (L1-hot) tile: an
        // epilogue too large to unroll would otherwise index the accumulators dynamically and
        // pin them to the stack for the whole inner loop.
        for (i, row) in acc.iter().enumerate() {
            let ci = c0.add(i * p.c_rs);
            for (v, &a) in row.iter().enumerate() {
                if v + 1 < NV {
                    S::store(ci.add(v * w), a);
                } else {
                    S::store_m(ci.add(v * w), a, last);
                }
            }
        }
        if matches!(p.epilogue, Epilogue::None | Epilogue::Act(Activation::Identity) | Epilogue::Deriv(Activation::Identity, _)) {
            return;
        }
        for i in 0..M {
            let ci = c0.add(i * p.c_rs);
            for v in 0..NV {
                let full = v + 1 < NV;
                let cv = ci.add(v * w);
                let mut x = if full { S::load(cv) } else { S::load_m(cv, last) };
                match p.epilogue {
                    Epilogue::None => {}
                    Epilogue::Act(f) => x = act_v::<S>(f, x),
                    Epilogue::Deriv(f, y) => {
                        let yi = y.as_ptr().add((i0 + i) * p.c_rs + j0 + v * w);
                        let yv = if full { S::load(yi) } else { S::load_m(yi, last) };
                        x = deriv_v::<S>(f, x, yv);
                    }
                }
                if full {
                    S::store(cv, x);
                } else {
                    S::store_m(cv, x, last);
                }
            }
        }
    }
}

/// All rows of one column panel: full `MR`-row tiles, then one shorter tile.
#[inline(always)]
unsafe fn panel<S: Simd, const MR: usize, const NV: usize>(p: &Product<'_>, j0: usize, last: S::M) {
    // SAFETY: every tile stays inside rows 0..m (and the caller's columns).
    unsafe {
        let mut i = 0;
        while i + MR <= p.m {
            tile::<S, MR, NV>(p, i, j0, last);
            i += MR;
        }
        match p.m - i {
            0 => {}
            1 => tile::<S, 1, NV>(p, i, j0, last),
            2 => tile::<S, 2, NV>(p, i, j0, last),
            3 => tile::<S, 3, NV>(p, i, j0, last),
            4 => tile::<S, 4, NV>(p, i, j0, last),
            5 => tile::<S, 5, NV>(p, i, j0, last),
            6 => tile::<S, 6, NV>(p, i, j0, last),
            _ => tile::<S, 7, NV>(p, i, j0, last),
        }
    }
}

/// The product on AVX-512: column panels of up to 64 (4 vectors × 6 rows = 24 accumulators of
/// the 32 registers), narrower panels with taller tiles so the FMA chains stay independent.
///
/// # Safety
/// The CPU must support AVX-512F, and `p`'s views must be valid: A for `m × inner`, B for
/// `inner × n`, C (and the bias, `y`) for `m × n` at their strides.
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn product_avx512(p: &Product<'_>) {
    let w = Avx512::W;
    let mut j = 0;
    while j < p.n {
        let left = p.n - j;
        let nv = left.div_ceil(w).min(4);
        let width = left.min(nv * w);
        // SAFETY: the CPU has AVX-512F (this function's contract); the panel covers columns
        // j..j + width ⊆ 0..n and `last` selects exactly the lanes below `width`.
        unsafe {
            let last = Avx512::mask(width - (nv - 1) * w);
            match nv {
                4 => panel::<Avx512, 6, 4>(p, j, last),
                3 => panel::<Avx512, 8, 3>(p, j, last),
                2 => panel::<Avx512, 8, 2>(p, j, last),
                _ => panel::<Avx512, 8, 1>(p, j, last),
            }
        }
        j += width;
    }
}

/// The product on AVX2 + FMA: 16 registers, so panels of 16 columns × 6 rows (12 accumulators,
/// two B vectors and the broadcast), 8-column panels × 8 rows.
///
/// # Safety
/// As [`product_avx512`], with AVX2 and FMA instead of AVX-512F.
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn product_avx2(p: &Product<'_>) {
    let w = Avx2::W;
    let mut j = 0;
    while j < p.n {
        let left = p.n - j;
        let nv = left.div_ceil(w).min(2);
        let width = left.min(nv * w);
        // SAFETY: as in `product_avx512`, with AVX2 + FMA present.
        unsafe {
            let last = Avx2::mask(width - (nv - 1) * w);
            match nv {
                2 => panel::<Avx2, 6, 2>(p, j, last),
                _ => panel::<Avx2, 8, 1>(p, j, last),
            }
        }
        j += width;
    }
}

/// `dst (n×k) = srcᵀ` for a row-major `src` (k×n), in 8×8 register blocks (the input-gradient
/// product reads the weight transposed; a scalar transpose cost ~1 ns per element, as much as
/// the product). Pure data movement, so any level may use it.
///
/// # Safety
/// The CPU must support AVX2; `src` must be valid for `k·n` reads and `dst` for `k·n` writes.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn transpose_avx2(src: *const f32, k: usize, n: usize, dst: *mut f32) {
    let (k8, n8) = (k / 8 * 8, n / 8 * 8);
    // SAFETY: every access below is at `src[i·n + j]` / `dst[j·k + i]` with i < k, j < n; the
    // 8-wide loads/stores cover i..i+8 ≤ k8 ≤ k and j..j+8 ≤ n8 ≤ n.
    unsafe {
        for i in (0..k8).step_by(8) {
            for j in (0..n8).step_by(8) {
                let r: [__m256; 8] = std::array::from_fn(|q| _mm256_loadu_ps(src.add((i + q) * n + j)));
                let t0 = _mm256_unpacklo_ps(r[0], r[1]);
                let t1 = _mm256_unpackhi_ps(r[0], r[1]);
                let t2 = _mm256_unpacklo_ps(r[2], r[3]);
                let t3 = _mm256_unpackhi_ps(r[2], r[3]);
                let t4 = _mm256_unpacklo_ps(r[4], r[5]);
                let t5 = _mm256_unpackhi_ps(r[4], r[5]);
                let t6 = _mm256_unpacklo_ps(r[6], r[7]);
                let t7 = _mm256_unpackhi_ps(r[6], r[7]);
                let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
                let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
                let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
                let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
                let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
                let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
                let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
                let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
                let o = [
                    _mm256_permute2f128_ps::<0x20>(u0, u4),
                    _mm256_permute2f128_ps::<0x20>(u1, u5),
                    _mm256_permute2f128_ps::<0x20>(u2, u6),
                    _mm256_permute2f128_ps::<0x20>(u3, u7),
                    _mm256_permute2f128_ps::<0x31>(u0, u4),
                    _mm256_permute2f128_ps::<0x31>(u1, u5),
                    _mm256_permute2f128_ps::<0x31>(u2, u6),
                    _mm256_permute2f128_ps::<0x31>(u3, u7),
                ];
                for (q, &v) in o.iter().enumerate() {
                    _mm256_storeu_ps(dst.add((j + q) * k + i), v);
                }
            }
            for j in n8..n {
                for q in 0..8 {
                    *dst.add(j * k + i + q) = *src.add((i + q) * n + j);
                }
            }
        }
        for i in k8..k {
            for j in 0..n {
                *dst.add(j * k + i) = *src.add(i * n + j);
            }
        }
    }
}
