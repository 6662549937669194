//! The three matrix products an MLP layer needs (forward, weight gradient, input gradient), over
//! row-major slices, routed to faer or to a small hand kernel by size.
//!
//! faer's blocked kernels win once a product has a few dozen rows, but each call pays a fixed
//! dispatch cost that dominates a single-row product (the `act()` path runs batch 1). The hand
//! kernels are plain loops the compiler vectorises; below [`HAND_MAX_ROWS`] rows they are used.
//! Figures behind the cut-over are in `bench/benches/nn.rs` (group `gemm`).

use super::real::Real;
use faer::{Accum, MatMut, MatRef, Par};

/// Products with at most this many batch rows use the hand kernels; larger ones use faer.
pub const HAND_MAX_ROWS: usize = 4;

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
pub fn nn<T: Real>(backend: Backend, dst: &mut [T], a: &[T], b: &[T], rows: usize, k: usize, n: usize, accumulate: bool) {
    debug_assert!(dst.len() >= rows * n && a.len() >= rows * k && b.len() >= k * n);
    if rows == 0 || n == 0 {
        return;
    }
    if use_hand(backend, rows) {
        for r in 0..rows {
            let d = &mut dst[r * n..(r + 1) * n];
            if !accumulate {
                d.fill(T::ZERO);
            }
            let ar = &a[r * k..(r + 1) * k];
            for (kk, &av) in ar.iter().enumerate() {
                let br = &b[kk * n..(kk + 1) * n];
                for (dv, &bv) in d.iter_mut().zip(br) {
                    *dv += av * bv;
                }
            }
        }
    } else {
        let dst = MatMut::from_row_major_slice_mut(&mut dst[..rows * n], rows, n);
        let a = MatRef::from_row_major_slice(&a[..rows * k], rows, k);
        let b = MatRef::from_row_major_slice(&b[..k * n], k, n);
        faer::linalg::matmul::matmul(dst, accum(accumulate), a, b, T::ONE, Par::Seq);
    }
}

/// `dst (k×n) (+)= aᵀ · b` with `a` rows×k and `b` rows×n (the weight gradient).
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
        for r in 0..rows {
            let ar = &a[r * n..(r + 1) * n];
            for kk in 0..k {
                let br = &b[kk * n..(kk + 1) * n];
                dst[r * k + kk] = dot(ar, br);
            }
        }
    } else {
        let dst = MatMut::from_row_major_slice_mut(&mut dst[..rows * k], rows, k);
        let a = MatRef::from_row_major_slice(&a[..rows * n], rows, n);
        let b = MatRef::from_row_major_slice(&b[..k * n], k, n).transpose();
        faer::linalg::matmul::matmul(dst, Accum::Replace, a, b, T::ONE, Par::Seq);
    }
}

#[inline]
fn accum(accumulate: bool) -> Accum {
    if accumulate { Accum::Add } else { Accum::Replace }
}

/// Dot product with eight fixed partial sums, so the summation order (and the result) does not
/// depend on the vector width the compiler picks.
#[inline]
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
