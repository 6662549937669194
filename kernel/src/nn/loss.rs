//! Loss functions with their gradients, written once and generic over the scalar so the
//! curiosity modules (f32) and the gradient tests (f64) run the same code.

use super::real::Real;

/// Masked mean squared error over a batch: for row `b`, the per-sample loss is
/// `mean_i (out[b, mask[i]] − target[b, i])²` (the released code's `nn.MSELoss` over
/// `predict_mask`); the batch loss is the mean of those. Writes each per-sample loss into
/// `per_sample` (when given) and dL/d(out) of the batch loss into `d_out` (when given; entries
/// outside the mask are zero). `out` is `rows × out_dim`, `target` `rows × mask.len()`.
#[allow(clippy::too_many_arguments)]
pub fn masked_mse<T: Real>(
    out: &[T],
    out_dim: usize,
    mask: &[usize],
    target: &[T],
    rows: usize,
    mut per_sample: Option<&mut [T]>,
    mut d_out: Option<&mut [T]>,
) -> T {
    let m = mask.len();
    if rows == 0 || m == 0 {
        return T::ZERO;
    }
    let inv_m = T::ONE / T::from_f64(m as f64);
    let g_scale = T::from_f64(2.0 / (m as f64 * rows as f64));
    if let Some(d) = d_out.as_deref_mut() {
        d[..rows * out_dim].fill(T::ZERO);
    }
    // Eight rows at a time: each row's sum is still one chain over the mask in order, but eight
    // independent chains hide the add latency that made this loop ~2 ns per element.
    const R: usize = 8;
    let mut total = T::ZERO;
    super::simd::run(|| {
        let mut b0 = 0;
        while b0 < rows {
            let nb = R.min(rows - b0);
            let mut s = [T::ZERO; R];
            if nb == R {
                let o: [&[T]; R] = std::array::from_fn(|r| &out[(b0 + r) * out_dim..(b0 + r + 1) * out_dim]);
                let t: [&[T]; R] = std::array::from_fn(|r| &target[(b0 + r) * m..(b0 + r + 1) * m]);
                for (i, &slot) in mask.iter().enumerate() {
                    for r in 0..R {
                        let e = o[r][slot] - t[r][i];
                        s[r] += e * e;
                    }
                }
            } else {
                for (i, &slot) in mask.iter().enumerate() {
                    for (r, sr) in s.iter_mut().enumerate().take(nb) {
                        let b = b0 + r;
                        let e = out[b * out_dim + slot] - target[b * m + i];
                        *sr += e * e;
                    }
                }
            }
            for (r, &sr) in s.iter().enumerate().take(nb) {
                let l = sr * inv_m;
                if let Some(p) = per_sample.as_deref_mut() {
                    p[b0 + r] = l;
                }
                total += l;
            }
            b0 += nb;
        }
        if let Some(d) = d_out {
            for b in 0..rows {
                let o = &out[b * out_dim..(b + 1) * out_dim];
                let t = &target[b * m..(b + 1) * m];
                let dr = &mut d[b * out_dim..(b + 1) * out_dim];
                for (&slot, &tv) in mask.iter().zip(t) {
                    dr[slot] = g_scale * (o[slot] - tv);
                }
            }
        }
    });
    total / T::from_f64(rows as f64)
}
