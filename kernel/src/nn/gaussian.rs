//! The diagonal Gaussian action distribution of the actor (ikostrikov's `DiagGaussian`): mean from
//! the actor network, a learned state-independent log standard deviation.

use super::real::Real;
use crate::rng::{PlanRng, unit_f32};

/// ln(2π).
pub const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// log N(u; mu, exp(log_std)²), summed over the components.
#[inline]
pub fn log_prob<T: Real>(mu: &[T], log_std: &[T], u: &[T]) -> T {
    let half = T::from_f64(0.5);
    let c = T::from_f64(0.5 * LN_2PI);
    let mut s = T::ZERO;
    for ((&m, &ls), &x) in mu.iter().zip(log_std).zip(u) {
        let z = (x - m) * (-ls).exp();
        s -= half * z * z + ls + c;
    }
    s
}

/// Adds `g ·` d(log_prob)/d(mu) into `d_mu` and `g ·` d(log_prob)/d(log_std) into `d_log_std`.
#[inline]
pub fn grad_log_prob<T: Real>(mu: &[T], log_std: &[T], u: &[T], g: T, d_mu: &mut [T], d_log_std: &mut [T]) {
    for ((((&m, &ls), &x), dm), dl) in mu.iter().zip(log_std).zip(u).zip(d_mu.iter_mut()).zip(d_log_std.iter_mut()) {
        let inv_var = (-(ls + ls)).exp();
        let e = x - m;
        *dm += g * e * inv_var;
        *dl += g * (e * e * inv_var - T::ONE);
    }
}

/// `exp(−log_std)` into `inv_std` and returns `Σ log_std + n/2 · ln 2π` — what
/// [`log_prob_with`] and [`grad_log_prob_with`] need, computed once per batch instead of per row.
pub fn prepare<T: Real>(log_std: &[T], inv_std: &mut [T]) -> T {
    let c = T::from_f64(0.5 * LN_2PI);
    let mut norm = T::ZERO;
    for (i, &ls) in inv_std.iter_mut().zip(log_std) {
        *i = (-ls).exp();
        norm += ls + c;
    }
    norm
}

/// [`log_prob`] from [`prepare`]'s outputs. The squared z-scores are summed over eight
/// interleaved partial sums combined in a fixed tree (a single chain cost ~4 cycles per action
/// component on every row of every PPO minibatch); fixed lanes keep the bits independent of the
/// vector width.
#[inline]
pub fn log_prob_with<T: Real>(mu: &[T], u: &[T], inv_std: &[T], log_norm: T) -> T {
    let n = mu.len().min(u.len()).min(inv_std.len());
    let mut acc = [T::ZERO; 8];
    let full = n / 8 * 8;
    for c in (0..full).step_by(8) {
        for (l, a) in acc.iter_mut().enumerate() {
            let z = (u[c + l] - mu[c + l]) * inv_std[c + l];
            *a += z * z;
        }
    }
    for (a, i) in acc.iter_mut().zip(full..n) {
        let z = (u[i] - mu[i]) * inv_std[i];
        *a += z * z;
    }
    let s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    -(T::from_f64(0.5) * s) - log_norm
}

/// [`grad_log_prob`] from [`prepare`]'s `inv_std`.
#[inline]
pub fn grad_log_prob_with<T: Real>(mu: &[T], u: &[T], inv_std: &[T], g: T, d_mu: &mut [T], d_log_std: &mut [T]) {
    for ((((&m, &x), &is), dm), dl) in mu.iter().zip(u).zip(inv_std).zip(d_mu.iter_mut()).zip(d_log_std.iter_mut()) {
        let z = (x - m) * is;
        *dm += g * z * is;
        *dl += g * (z * z - T::ONE);
    }
}

/// Entropy of the distribution, summed over the components.
pub fn entropy<T: Real>(log_std: &[T]) -> T {
    let c = T::from_f64(0.5 + 0.5 * LN_2PI);
    log_std.iter().fold(T::ZERO, |s, &ls| s + ls + c)
}

/// Writes `mu + std ⊙ ε`, ε standard normal, into `u`. Box–Muller in f32 with both outputs of
/// each pair used (half the transcendental calls of one-at-a-time sampling).
#[inline]
pub fn sample(mu: &[f32], std: &[f32], rng: &mut PlanRng, u: &mut [f32]) {
    let n = u.len();
    let mut i = 0;
    while i < n {
        let u1 = 1.0 - unit_f32(rng); // (0, 1]
        let u2 = unit_f32(rng);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
        u[i] = mu[i] + std[i] * r * c;
        if i + 1 < n {
            u[i + 1] = mu[i + 1] + std[i + 1] * r * s;
        }
        i += 2;
    }
}
