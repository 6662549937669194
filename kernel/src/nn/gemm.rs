//! The three matrix products an MLP layer needs (forward, weight gradient, input gradient), over
//! row-major slices, routed to faer or to a small hand kernel by size.
//!
//! faer's blocked kernels win from a few rows up, but each call pays a fixed dispatch cost that
//! dominates a single-row product (the `act()` path runs batch 1). The hand kernels are plain
//! loops (a register-blocked row kernel for the forward product) vectorised by the compiler under
//! [`super::simd::run`]. Measured (`bench/benches/nn.rs`, group `gemm`, 1 thread, shared 2-core
//! AVX-512 machine), forward product `rows × 64 · 64 × 64`: 1 row hand 0.27 µs / faer 0.58 µs;
//! 4 rows hand 1.4 µs / faer 0.42 µs; 16 rows hand 22 µs / faer 1.7 µs; 128 rows faer 16 µs. So
//! the hand kernels run single-row products only.

use super::real::Real;
use faer::{Accum, MatMut, MatRef, Par};

/// Products with at most this many batch rows use the hand kernels; larger ones use faer.
pub const HAND_MAX_ROWS: usize = 1;

/// Which kernel family computes a product.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Hand kernels up to [`HAND_MAX_ROWS`] rows, faer above.
    Auto,
    /// Always faer (`faer::linalg::matmul::matmul`, `Par::Seq`).
    Faer,
    /// Always the hand kernels.
    Hand,
}

#[inline]
fn use_hand(backend: Backend, rows: usize) -> bool {
    match backend {
        Backend::Auto => rows <= HAND_MAX_ROWS,
        Backend::Faer => false,
        Backend::Hand => true,
    }
}

/// `dst (rows×n) (+)= a (rows×k) · b (k×n)`.
#[allow(clippy::too_many_arguments)]
pub fn nn<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, accumulate: bool) {
    debug_assert!(dst.len() >= rows * n && a.len() >= rows * k && b.len() >= k * n);
    if rows == 0 || n == 0 {
        return;
    }
    if use_hand(backend, rows) {
        super::simd::run(|| {
            for r in 0..rows {
                let d = &mut dst[r * n..(r + 1) * n];
                let ar = &a[r * k..(r + 1) * k];
                let mut j = 0;
                while j + 64 <= n {
                    row_block::<T, 64>(d, ar, b, n, j, accumulate);
                    j += 64;
                }
                while j + 16 <= n {
                    row_block::<T, 16>(d, ar, b, n, j, accumulate);
                    j += 16;
                }
                if j + 8 <= n {
                    row_block::<T, 8>(d, ar, b, n, j, accumulate);
                    j += 8;
                }
                if j + 4 <= n {
                    row_block::<T, 4>(d, ar, b, n, j, accumulate);
                    j += 4;
                }
                while j < n {
                    row_block::<T, 1>(d, ar, b, n, j, accumulate);
                    j += 1;
                }
            }
        })
    } else {
        let dst = MatMut::from_row_major_slice_mut(&mut dst[..rows * n], rows, n);
        let a = MatRef::from_row_major_slice(&a[..rows * k], rows, k);
        let b = MatRef::from_row_major_slice(&b[..k * n], k, n);
        faer::linalg::matmul::matmul(dst, accum(accumulate), a, b, T::ONE, Par::Seq);
    }
}

/// `dst (k×n) (+)= aᵀ · b` with `a` rows×k and `b` rows×n (the weight gradient).
#[allow(clippy::too_many_arguments)]
pub fn tn<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, accumulate: bool) {
    debug_assert!(dst.len() >= k * n && a.len() >= rows * k && b.len() >= rows * n);
    if k == 0 || n == 0 {
        return;
    }
    if !accumulate {
        dst[..k * n].fill(T::ZERO);
    }
    if rows == 0 {
        return;
    }
    if use_hand(backend, rows) {
        super::simd::run(|| {
            for r in 0..rows {
                let ar = &a[r * k..(r + 1) * k];
                let br = &b[r * n..(r + 1) * n];
                for (kk, &av) in ar.iter().enumerate() {
                    let d = &mut dst[kk * n..(kk + 1) * n];
                    for (dv, &bv) in d.iter_mut().zip(br) {
                        *dv += av * bv;
                    }
                }
            }
        })
    } else {
        let dst = MatMut::from_row_major_slice_mut(&mut dst[..k * n], k, n);
        let a = MatRef::from_row_major_slice(&a[..rows * k], rows, k).transpose();
        let b = MatRef::from_row_major_slice(&b[..rows * n], rows, n);
        faer::linalg::matmul::matmul(dst, Accum::Add, a, b, T::ONE, Par::Seq);
    }
}

/// `dst (rows×k) = a (rows×n) · bᵀ` with `b` k×n (the input gradient).
pub fn nt<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize) {
    debug_assert!(dst.len() >= rows * k && a.len() >= rows * n && b.len() >= k * n);
    if rows == 0 || k == 0 {
        return;
    }
    if use_hand(backend, rows) {
        super::simd::run(|| {
            for r in 0..rows {
                let ar = &a[r * n..(r + 1) * n];
                for kk in 0..k {
                    let br = &b[kk * n..(kk + 1) * n];
                    dst[r * k + kk] = dot(ar, br);
                }
            }
        })
    } else {
        let dst = MatMut::from_row_major_slice_mut(&mut dst[..rows * k], rows, k);
        let a = MatRef::from_row_major_slice(&a[..rows * n], rows, n);
        let b = MatRef::from_row_major_slice(&b[..k * n], k, n).transpose();
        faer::linalg::matmul::matmul(dst, Accum::Replace, a, b, T::ONE, Par::Seq);
    }
}

/// Columns `j..j + W` of one output row, accumulated in a register-sized local array over all of
/// `k` (so the partial sums never go back to memory between steps).
#[inline(always)]
fn row_block<T: Real, const W: usize>(d: &mut [T], ar: &[T], b: &[T], n: usize, j: usize, accumulate: bool) {
    let mut acc = [T::ZERO; W];
    if accumulate {
        acc.copy_from_slice(&d[j..j + W]);
    }
    for (kk, &av) in ar.iter().enumerate() {
        let br: &[T; W] = b[kk * n + j..kk * n + j + W].try_into().expect("W columns");
        for w in 0..W {
            acc[w] += av * br[w];
        }
    }
    d[j..j + W].copy_from_slice(&acc);
}

#[inline]
fn accum(accumulate: bool) -> Accum {
    if accumulate { Accum::Add } else { Accum::Replace }
}

/// Dot product with eight fixed partial sums, so the summation order (and the result) does not
/// depend on the vector width the compiler picks.
#[inline(always)]
fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::ZERO; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let mut tail = T::ZERO;
    for (&x, &y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
}
