//! Adam (Kingma & Ba, with PyTorch's bias correction and ε placement) over one or more flat
//! parameter segments, with optional global gradient-norm clipping as in
//! `torch.nn.utils.clip_grad_norm_`. RMSprop is the same update without momentum and without
//! bias correction (`torch.optim.RMSprop`: v = αv + (1 − α)g², p −= lr·g / (√v + ε)), so it is
//! this type configured by [`AdamConfig::rmsprop`] rather than a second optimizer.

use super::real::Real;

/// Adam hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Added to √v̂ in the denominator.
    pub eps: f64,
    /// Rescale the gradient so its global L2 norm is at most this (`None`: no clipping).
    pub max_grad_norm: Option<f64>,
    /// Divide the moments by 1 − βᵗ (Adam); `false` with `beta1 = 0` is RMSprop.
    pub bias_correction: bool,
}

impl AdamConfig {
    /// PyTorch's defaults (β = 0.9, 0.999, ε = 1e-8), no clipping, at learning rate `lr`.
    pub fn with_lr(lr: f64) -> Self {
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, max_grad_norm: None, bias_correction: true }
    }

    /// `torch.optim.RMSprop(lr, alpha, eps)` (no momentum, not centred) with optional clipping.
    pub fn rmsprop(lr: f64, alpha: f64, eps: f64, max_grad_norm: Option<f64>) -> Self {
        Self { lr, beta1: 0.0, beta2: alpha, eps, max_grad_norm, bias_correction: false }
    }
}

/// Adam state for a fixed total number of parameters.
#[derive(Debug, Clone)]
pub struct Adam<T: Real = f32> {
    /// Hyperparameters (may be changed between steps).
    pub config: AdamConfig,
    t: u32,
    m: Vec<T>,
    v: Vec<T>,
}

impl<T: Real> Adam<T> {
    /// Moments for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Self { config, t: 0, m: vec![T::ZERO; n], v: vec![T::ZERO; n] }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u32 {
        self.t
    }

    /// The step count and the first and second moments, for a checkpoint.
    pub fn state(&self) -> (u32, &[T], &[T]) {
        (self.t, &self.m, &self.v)
    }

    /// Replaces the step count and moments with saved ones of the same length; `false` (and
    /// nothing changed) when the lengths differ.
    pub fn set_state(&mut self, t: u32, m: &[T], v: &[T]) -> bool {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return false;
        }
        self.t = t;
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        true
    }

    /// Forgets the moments and the step count.
    pub fn reset(&mut self) {
        self.t = 0;
        self.m.fill(T::ZERO);
        self.v.fill(T::ZERO);
    }

    /// One step over `segments` (parameters, gradient) whose lengths add up to the size given
    /// to [`Adam::new`]. Gradients are clipped in place first when configured. Returns the
    /// gradient norm before clipping.
    pub fn step(&mut self, segments: &mut [(&mut [T], &mut [T])]) -> f64 {
        let total: usize = segments.iter().map(|(p, _)| p.len()).sum();
        assert_eq!(total, self.m.len(), "Adam was sized for {} parameters, got {total}", self.m.len());
        let norm = segments.iter().map(|(_, g)| sum_sq(g)).sum::<f64>().sqrt();
        if let Some(max) = self.config.max_grad_norm {
            let coef = max / (norm + 1e-6);
            if coef < 1.0 {
                let c = T::from_f64(coef);
                for (_, g) in segments.iter_mut() {
                    g.iter_mut().for_each(|x| *x *= c);
                }
            }
        }
        self.t += 1;
        let c = &self.config;
        let b1 = T::from_f64(c.beta1);
        let b2 = T::from_f64(c.beta2);
        let one_b1 = T::from_f64(1.0 - c.beta1);
        let one_b2 = T::from_f64(1.0 - c.beta2);
        let (inv_bc1, inv_bc2) = if c.bias_correction {
            (T::from_f64(1.0 / (1.0 - c.beta1.powi(self.t as i32))), T::from_f64(1.0 / (1.0 - c.beta2.powi(self.t as i32))))
        } else {
            (T::ONE, T::ONE)
        };
        let lr = T::from_f64(c.lr);
        let eps = T::from_f64(c.eps);
        let mut at = 0;
        for (p, g) in segments.iter_mut() {
            let n = p.len();
            let m = &mut self.m[at..at + n];
            let v = &mut self.v[at..at + n];
            super::simd::run(|| {
                for (((p, &g), m), v) in p.iter_mut().zip(g.iter()).zip(m.iter_mut()).zip(v.iter_mut()) {
                    *m = b1 * *m + one_b1 * g;
                    *v = b2 * *v + one_b2 * g * g;
                    let mh = *m * inv_bc1;
                    let vh = *v * inv_bc2;
                    *p -= lr * mh / (vh.sqrt() + eps);
                }
            });
            at += n;
        }
        norm
    }
}

/// Σ x² in f64 over eight interleaved partial sums combined in a fixed tree: one sequential
/// chain of f64 adds cost ~4 cycles per parameter (11 µs of a 13 µs RND Adam step); the fixed
/// lanes keep the result independent of the vector width.
fn sum_sq<T: Real>(g: &[T]) -> f64 {
    super::simd::run(|| {
        let mut acc = [0.0f64; 8];
        let mut chunks = g.chunks_exact(8);
        for c in &mut chunks {
            for (a, &x) in acc.iter_mut().zip(c) {
                let x = x.to_f64();
                *a += x * x;
            }
        }
        for (a, &x) in acc.iter_mut().zip(chunks.remainder()) {
            let x = x.to_f64();
            *a += x * x;
        }
        ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
    })
}
