//! Loss functions with their gradients, written once and generic over the scalar so the
//! curiosity modules (f32) and the gradient tests (f64) run the same code.

use super::real::Real;
use crate::error::Error;

/// Which output slots a masked loss reads (the simulator's `predict_mask`), as 0/1 weights over
/// all the slots. Storing targets in the output's own layout makes the loss one contiguous,
/// vectorisable pass whatever the mask (an index gather cost ~1.3 ns per element).
#[derive(Debug, Clone, PartialEq)]
pub struct LossMask<T: Real> {
    weight: Vec<T>,
    slots: Vec<usize>,
}

impl<T: Real> LossMask<T> {
    /// The mask `slots` over `out_dim` outputs. Errors when it is empty, names a slot outside
    /// the output or names one twice (a slot's single target could not stand for two).
    pub fn new(out_dim: usize, slots: &[usize]) -> Result<Self, Error> {
        let mut weight = vec![T::ZERO; out_dim];
        for &s in slots {
            if s >= out_dim || weight[s] != T::ZERO {
                return Err(Error::InvalidConfig(format!("loss mask {slots:?}: slot {s} is outside {out_dim} outputs or repeated")));
            }
            weight[s] = T::ONE;
        }
        if slots.is_empty() {
            return Err(Error::InvalidConfig("loss mask is empty".into()));
        }
        Ok(Self { weight, slots: slots.to_vec() })
    }

    /// Output width.
    pub fn out_dim(&self) -> usize {
        self.weight.len()
    }

    /// The masked slots, in mask order.
    pub fn slots(&self) -> &[usize] {
        &self.slots
    }
}

/// Masked mean squared error over a batch: for row `b`, the per-sample loss is
/// `mean_{j ∈ mask} (out[b, j] − target[b, j])²` (the released code's `nn.MSELoss` over
/// `predict_mask`); the batch loss is the mean of those. `out` and `target` are both
/// `rows × out_dim`; target slots outside the mask are never read into the result. Writes each
/// per-sample loss into `per_sample` (when given) and dL/d(out) of the batch loss into `d_out`
/// (when given; zero outside the mask).
pub fn masked_mse<T: Real>(
    out: &[T],
    target: &[T],
    mask: &LossMask<T>,
    rows: usize,
    per_sample: Option<&mut [T]>,
    d_out: Option<&mut [T]>,
) -> T {
    let od = mask.out_dim();
    assert!(out.len() >= rows * od && target.len() >= rows * od, "masked_mse: {rows} rows of {od} outputs");
    assert!(per_sample.as_ref().is_none_or(|p| p.len() >= rows) && d_out.as_ref().is_none_or(|d| d.len() >= rows * od));
    if rows == 0 {
        return T::ZERO;
    }
    // Explicit entry points per level: `simd::run`'s closure is too large here to be inlined into
    // its target-feature function, and the loop then ran as scalar SSE (1.3 ns per element).
    match super::simd::detected() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX-512F (just detected); the body is safe code.
        super::simd::Level::Avx512 => unsafe { mse_avx512(out, target, mask, rows, per_sample, d_out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (just detected); the body is safe code.
        super::simd::Level::Avx2 => unsafe { mse_avx2(out, target, mask, rows, per_sample, d_out) },
        _ => mse_rows(out, target, mask, rows, per_sample, d_out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn mse_avx512<T: Real>(out: &[T], target: &[T], mask: &LossMask<T>, rows: usize, p: Option<&mut [T]>, d: Option<&mut [T]>) -> T {
    mse_rows(out, target, mask, rows, p, d)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn mse_avx2<T: Real>(out: &[T], target: &[T], mask: &LossMask<T>, rows: usize, p: Option<&mut [T]>, d: Option<&mut [T]>) -> T {
    mse_rows(out, target, mask, rows, p, d)
}

#[inline(always)]
fn mse_rows<T: Real>(
    out: &[T],
    target: &[T],
    mask: &LossMask<T>,
    rows: usize,
    mut per_sample: Option<&mut [T]>,
    mut d_out: Option<&mut [T]>,
) -> T {
    let od = mask.out_dim();
    let inv_m = T::ONE / T::from_f64(mask.slots.len() as f64);
    let g_scale = T::from_f64(2.0 / (mask.slots.len() as f64 * rows as f64));
    let w = &mask.weight[..];
    // Sixteen fixed lanes per row, reduced in a fixed tree: the sum's order does not depend on
    // the vector width the compiler picks.
    const L: usize = 16;
    let full = od / L * L;
    let mut total = T::ZERO;
    for (b, (o, t)) in out[..rows * od].chunks_exact(od).zip(target[..rows * od].chunks_exact(od)).enumerate() {
        let mut acc = [T::ZERO; L];
        for ((oc, tc), wc) in o[..full].chunks_exact(L).zip(t[..full].chunks_exact(L)).zip(w[..full].chunks_exact(L)) {
            for l in 0..L {
                let e = (oc[l] - tc[l]) * wc[l];
                acc[l] += e * e;
            }
        }
        for (l, ((&ov, &tv), &wv)) in o[full..].iter().zip(&t[full..]).zip(&w[full..]).enumerate() {
            let e = (ov - tv) * wv;
            acc[l] += e * e;
        }
        let mut n = L;
        while n > 1 {
            n /= 2;
            for l in 0..n {
                acc[l] += acc[l + n];
            }
        }
        let l = acc[0] * inv_m;
        if let Some(p) = per_sample.as_deref_mut() {
            p[b] = l;
        }
        total += l;
        if let Some(d) = d_out.as_deref_mut() {
            for ((dv, (&ov, &tv)), &wv) in d[b * od..(b + 1) * od].iter_mut().zip(o.iter().zip(t)).zip(w) {
                *dv = g_scale * ((ov - tv) * wv);
            }
        }
    }
    total / T::from_f64(rows as f64)
}
