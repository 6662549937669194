//! The three matrix products an MLP layer needs (forward, weight gradient, input gradient), over
//! row-major slices, with the layer's bias and activation (or the activation's derivative on the
//! way back) fused in: routed to the register-blocked microkernels of `micro.rs` or to faer.
//!
//! Why hand kernels: the MLP's products are small enough that B stays in L1, so a microkernel
//! that keeps an output tile in registers over the whole inner loop and reads A and B in place
//! needs no packing or dispatch, and it can apply the bias and activation (or the derivative)
//! before its single store instead of in separate passes. Measured (group `gemm` of
//! `bench/benches/nn.rs`, same session): standalone `128 × 64 · 64 × 64` products are level with
//! faer (~10 µs, ~105 GFLOP/s, near this machine's register peak at the time); 1-row products
//! (`act()`) are 2× faster (forward 0.16 µs against 0.38 µs); the end-to-end gains come from the
//! fused epilogues and the work around the products (see the [`crate::nn`] module docs). faer
//! remains the route for inner widths above [`HAND_MAX_INNER`].
//!
//! Every hand-kernel output element is `c = start; for p in 0..inner { c = fma(a[i,p], b[p,j], c) }`
//! — `start` being 0, the destination's previous value or the bias — on every level (AVX-512,
//! AVX2 + FMA, portable `mul_add`), so the levels agree bit for bit.

use super::act::Activation;
use super::real::Real;
use super::simd::{self, Level};
use faer::{Accum, MatMut, MatRef, Par};

/// [`Backend::Auto`] uses the hand kernels when the inner dimension of a product is at most this
/// (B panels of up to 64 columns then stay within L1/L2), faer above. Measured bounds, not a
/// tuned point: at inner 128 the hand kernels are at least level with faer on all three
/// products (`128×128×128`: 39/39/45 µs hand, 43/42/44 µs faer); at inner 1024 they are level
/// on the forward and weight-gradient products and 20 % slower on the input gradient.
pub const HAND_MAX_INNER: usize = 512;

/// Which kernel family computes a product.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The hand kernels at the best level the CPU has, up to [`HAND_MAX_INNER`]; faer above.
    Auto,
    /// Always faer (`faer::linalg::matmul::matmul`, `Par::Seq`).
    Faer,
    /// Always the hand kernels, at the best level the CPU has.
    Hand,
    /// Always the hand kernels, at this level or the best the CPU has if that is lower (for
    /// comparing levels; `f64` always runs the portable kernel).
    HandAt(Level),
}

impl Backend {
    /// The hand-kernel level for a product with this inner dimension, or `None` for faer.
    fn level(self, inner: usize) -> Option<Level> {
        match self {
            Backend::Auto if inner <= HAND_MAX_INNER => Some(simd::detected()),
            Backend::Auto | Backend::Faer => None,
            Backend::Hand => Some(simd::detected()),
            Backend::HandAt(l) => Some(l.min(simd::detected())),
        }
    }
}

/// Length of the scratch [`nt`] and [`nt_deriv`] need for a `k × n` weight.
pub fn nt_pack_len(k: usize, n: usize) -> usize {
    k * n
}

/// `dst (rows×n) (+)= a (rows×k) · b (k×n)`.
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn nn<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, accumulate: bool) {
    let start = if accumulate { Start::Dst } else { Start::Zero };
    product(backend, View { m: rows, n, inner: k, a, a_rs: k, a_cs: 1, b, b_rs: n, transposed_a: false }, dst, start, Epi::None);
}

/// A layer's forward pass: `dst (rows×n) = act(bias + a (rows×k) · b (k×n))`, bias broadcast over
/// the rows.
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn nn_bias_act<T: Real>(
    backend: Backend,
    dst: &mut [T],
    a: &[T],
    b: &[T],
    bias: &[T],
    act: Activation,
    rows: usize,
    k: usize,
    n: usize,
) {
    assert!(bias.len() >= n, "bias of {} for {n} outputs", bias.len());
    product(
        backend,
        View { m: rows, n, inner: k, a, a_rs: k, a_cs: 1, b, b_rs: n, transposed_a: false },
        dst,
        Start::Bias(bias),
        Epi::Act(act),
    );
}

/// `dst (k×n) (+)= aᵀ · b` with `a` rows×k and `b` rows×n (the weight gradient).
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn tn<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, accumulate: bool) {
    let start = if accumulate { Start::Dst } else { Start::Zero };
    product(backend, View { m: k, n, inner: rows, a, a_rs: 1, a_cs: k, b, b_rs: n, transposed_a: true }, dst, start, Epi::None);
}

/// `dst (rows×k) = a (rows×n) · bᵀ` with `b` k×n (the input gradient). `pack` is scratch of at
/// least [`nt_pack_len`]`(k, n)` (the hand kernels read `bᵀ` from it).
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn nt<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, pack: &mut [T]) {
    nt_epi(backend, dst, a, b, rows, k, n, pack, Epi::None);
}

/// The input gradient through the previous layer's activation:
/// `dst (rows×k) = (a (rows×n) · bᵀ) ⊙ act'(y)`, where `y` (rows×k) holds that activation's
/// outputs (see [`Activation::backprop`]). `pack` as in [`nt`].
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn nt_deriv<T: Real>(
    backend: Backend,
    dst: &mut [T],
    a: &[T],
    b: &[T],
    act: Activation,
    y: &[T],
    rows: usize,
    k: usize,
    n: usize,
    pack: &mut [T],
) {
    assert!(y.len() >= rows * k, "activations of {} for {rows}×{k}", y.len());
    nt_epi(backend, dst, a, b, rows, k, n, pack, Epi::Deriv(act, y));
}

#[allow(clippy::too_many_arguments)]
fn nt_epi<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, pack: &mut [T], epi: Epi<'_, T>) {
    assert!(b.len() >= k * n, "b of {} for {k}×{n}", b.len());
    if backend.level(n).is_some() {
        // bᵀ row-major (n × k), so the kernel's B rows are contiguous.
        assert!(pack.len() >= k * n, "pack of {} for {k}×{n}", pack.len());
        transpose(&b[..k * n], k, n, &mut pack[..k * n]);
        product(
            backend,
            View { m: rows, n: k, inner: n, a, a_rs: n, a_cs: 1, b: &pack[..k * n], b_rs: k, transposed_a: false },
            dst,
            Start::Zero,
            epi,
        );
    } else {
        faer_product(dst, FaerOp::Nt { a, b }, rows, k, n, Start::Zero, epi);
    }
}

/// `dst (n×k) = srcᵀ`, `src` row-major k×n.
fn transpose<T: Real>(src: &[T], k: usize, n: usize, dst: &mut [T]) {
    assert!(src.len() >= k * n && dst.len() >= k * n);
    #[cfg(target_arch = "x86_64")]
    if simd::detected() >= Level::Avx2
        && let (Some(s), Some(d)) = (T::as_f32(src), T::as_f32_mut(dst))
    {
        // SAFETY: AVX2 is present (`simd::detected` picks AVX-512 only with AVX2 and FMA) and both slices hold k·n elements.
        unsafe { super::micro::transpose_avx2(s.as_ptr(), k, n, d.as_mut_ptr()) };
        return;
    }
    for i in 0..k {
        for j in 0..n {
            dst[j * k + i] = src[i * n + j];
        }
    }
}

/// Where the accumulators start.
#[derive(Clone, Copy)]
enum Start<'a, T> {
    Zero,
    Dst,
    Bias(&'a [T]),
}

/// What is applied before the store.
#[derive(Clone, Copy)]
enum Epi<'a, T> {
    None,
    Act(Activation),
    Deriv(Activation, &'a [T]),
}

/// `C (m×n, row stride n) = start + A · B` where A's element (i, p) is `a[i·a_rs + p·a_cs]` and B
/// is row-major with row stride `b_rs`.
#[derive(Clone, Copy)]
struct View<'a, T> {
    m: usize,
    n: usize,
    inner: usize,
    a: &'a [T],
    a_rs: usize,
    a_cs: usize,
    b: &'a [T],
    b_rs: usize,
    /// A is stored transposed (the weight gradient), for the faer route.
    transposed_a: bool,
}

/// The faer form of a product (faer takes transposes as views, not strides).
enum FaerOp<'a, T> {
    Nn { a: &'a [T], b: &'a [T] },
    Tn { a: &'a [T], b: &'a [T] },
    Nt { a: &'a [T], b: &'a [T] },
}

fn product<T: Real>(backend: Backend, v: View<'_, T>, dst: &mut [T], start: Start<'_, T>, epi: Epi<'_, T>) {
    let (m, n, inner) = (v.m, v.n, v.inner);
    if m == 0 || n == 0 {
        return;
    }
    let need =
        |rows: usize, rs: usize, cs: usize, cols: usize| if rows == 0 || cols == 0 { 0 } else { (rows - 1) * rs + (cols - 1) * cs + 1 };
    assert!(dst.len() >= m * n, "destination of {} for {m}×{n}", dst.len());
    assert!(v.a.len() >= need(m, v.a_rs, v.a_cs, inner), "a of {} too short", v.a.len());
    assert!(v.b.len() >= need(inner, v.b_rs, 1, n), "b of {} too short", v.b.len());
    if let Start::Bias(b) = start {
        assert!(b.len() >= n);
    }
    if let Epi::Deriv(_, y) = epi {
        assert!(y.len() >= m * n);
    }
    let Some(level) = backend.level(inner) else {
        // `nt` routes to faer itself, before packing.
        let (op, rows, k) =
            if v.transposed_a { (FaerOp::Tn { a: v.a, b: v.b }, inner, m) } else { (FaerOp::Nn { a: v.a, b: v.b }, m, inner) };
        faer_product(dst, op, rows, k, n, start, epi);
        return;
    };
    // A single output column would use one lane per vector (the critic head's weight gradient
    // took 2.6 µs where faer takes 0.6). When A's rows run contiguously along i, compute the
    // column as a row instead: c_i = start_i, then fma(b_p, a_ip, c_i) over p — the same chain
    // with the factors swapped, so the same bits.
    let v = if n == 1 && m > 1 && v.a_rs == 1 && !matches!(start, Start::Bias(_)) {
        View { m: 1, n: m, inner, a: v.b, a_rs: 0, a_cs: v.b_rs, b: v.a, b_rs: v.a_cs, transposed_a: false }
    } else {
        v
    };
    let (m, n) = (v.m, v.n);
    #[cfg(target_arch = "x86_64")]
    if level >= Level::Avx2
        && let (Some(c), Some(a), Some(b)) = (T::as_f32_mut(dst), T::as_f32(v.a), T::as_f32(v.b))
    {
        let dims = super::micro::Dims { m, n, inner, a_rs: v.a_rs, a_cs: v.a_cs, b_rs: v.b_rs, c_rs: n };
        let start = match start {
            Start::Zero => super::micro::Start::Zero,
            Start::Dst => super::micro::Start::Dst,
            Start::Bias(b) => super::micro::Start::Bias(T::as_f32(b).expect("f32 like the rest")),
        };
        let epilogue = match epi {
            Epi::None => super::micro::Epilogue::None,
            Epi::Act(f) => super::micro::Epilogue::Act(f),
            Epi::Deriv(f, y) => super::micro::Epilogue::Deriv(f, T::as_f32(y).expect("f32 like the rest")),
        };
        let p = super::micro::Product::new(dims, a, b, c, start, epilogue);
        // SAFETY: the CPU supports the level (`Backend::level` caps it at `simd::detected`),
        // and the asserts above check that A, B, C, the bias and `y` cover every element the
        // product reads or writes at these strides.
        unsafe {
            if level == Level::Avx512 {
                super::micro::product_avx512(&p);
            } else {
                super::micro::product_avx2(&p);
            }
        }
        return;
    }
    let _ = level;
    portable(v, dst, start, epi);
}

/// The hand kernel in plain Rust: the same per-element chain of `mul_add`s as the SIMD levels.
fn portable<T: Real>(v: View<'_, T>, dst: &mut [T], start: Start<'_, T>, epi: Epi<'_, T>) {
    let n = v.n;
    simd::run(|| {
        for (i, row) in dst[..v.m * n].chunks_exact_mut(n).enumerate() {
            match start {
                Start::Zero => row.fill(T::ZERO),
                Start::Dst => {}
                Start::Bias(b) => row.copy_from_slice(&b[..n]),
            }
            for p in 0..v.inner {
                let av = v.a[i * v.a_rs + p * v.a_cs];
                let br = &v.b[p * v.b_rs..p * v.b_rs + n];
                for (c, &bv) in row.iter_mut().zip(br) {
                    *c = av.mul_add(bv, *c);
                }
            }
            match epi {
                Epi::None => {}
                Epi::Act(f) => f.apply(row),
                Epi::Deriv(f, y) => f.backprop(&y[i * n..(i + 1) * n], row),
            }
        }
    })
}

/// faer's matmul with the start and epilogue as separate passes. `rows`, `k`, `n` are the
/// operands' shapes as in the public functions.
fn faer_product<T: Real>(dst: &mut [T], op: FaerOp<'_, T>, rows: usize, k: usize, n: usize, start: Start<'_, T>, epi: Epi<'_, T>) {
    let (dm, dn) = match op {
        FaerOp::Nn { .. } => (rows, n),
        FaerOp::Tn { .. } => (k, n),
        FaerOp::Nt { .. } => (rows, k),
    };
    if dm == 0 || dn == 0 {
        return;
    }
    let d = &mut dst[..dm * dn];
    let acc = match start {
        Start::Zero => Accum::Replace,
        Start::Dst => Accum::Add,
        Start::Bias(b) => {
            for row in d.chunks_exact_mut(dn) {
                row.copy_from_slice(&b[..dn]);
            }
            Accum::Add
        }
    };
    let inner = match op {
        FaerOp::Tn { .. } => rows,
        FaerOp::Nn { .. } => k,
        FaerOp::Nt { .. } => n,
    };
    if inner == 0 {
        if matches!(acc, Accum::Replace) {
            d.fill(T::ZERO);
        }
    } else {
        let out = MatMut::from_row_major_slice_mut(d, dm, dn);
        match op {
            FaerOp::Nn { a, b } => {
                let a = MatRef::from_row_major_slice(&a[..rows * k], rows, k);
                let b = MatRef::from_row_major_slice(&b[..k * n], k, n);
                faer::linalg::matmul::matmul(out, acc, a, b, T::ONE, Par::Seq);
            }
            FaerOp::Tn { a, b } => {
                let a = MatRef::from_row_major_slice(&a[..rows * k], rows, k).transpose();
                let b = MatRef::from_row_major_slice(&b[..rows * n], rows, n);
                faer::linalg::matmul::matmul(out, acc, a, b, T::ONE, Par::Seq);
            }
            FaerOp::Nt { a, b } => {
                let a = MatRef::from_row_major_slice(&a[..rows * n], rows, n);
                let b = MatRef::from_row_major_slice(&b[..k * n], k, n).transpose();
                faer::linalg::matmul::matmul(out, acc, a, b, T::ONE, Par::Seq);
            }
        }
    }
    match epi {
        Epi::None => {}
        Epi::Act(f) => f.apply(d),
        Epi::Deriv(f, y) => f.backprop(&y[..dm * dn], d),
    }
}
