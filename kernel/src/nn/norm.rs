//! Running mean and variance of network inputs, so curiosity sees comparable scales across
//! observation components (positions in metres, Euler angles in radians, link bits).

/// Per-component running mean/variance (Chan et al.'s parallel update over batches) and the
/// normalisation `clamp((x − mean) / √(var + ε), −clip, clip)`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningNorm {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
    /// Clip of the normalised value, in standard deviations.
    pub clip: f32,
    // f32 copies used on the hot path: mean and 1/std.
    mean32: Vec<f32>,
    inv_std: Vec<f32>,
}

/// Variance floor: components that never move (static objects) normalise to 0 instead of
/// amplifying settle jitter; 1e-6 = a standard deviation of 1 mm in metres.
pub const VAR_EPS: f64 = 1e-6;

impl RunningNorm {
    /// Identity statistics (mean 0, variance 1, count 0) for `dim` components.
    pub fn new(dim: usize, clip: f32) -> Self {
        let mut n = Self { mean: vec![0.0; dim], var: vec![1.0; dim], count: 0.0, clip, mean32: vec![0.0; dim], inv_std: vec![1.0; dim] };
        n.refresh();
        n
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Samples seen.
    pub fn count(&self) -> f64 {
        self.count
    }

    /// Running means.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Running (population) variances.
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// Replaces the statistics (weights loading); lengths must equal [`RunningNorm::dim`].
    pub fn set(&mut self, mean: &[f64], var: &[f64], count: f64) {
        self.mean.copy_from_slice(mean);
        self.var.copy_from_slice(var);
        self.count = count;
        self.refresh();
    }

    /// Folds in a batch of `n` samples given as per-component sums of `x − mean` and of
    /// `(x − mean)²`, taken about the current [`RunningNorm::mean`] (shifting keeps the f64 sums
    /// accurate) — the caller accumulates them without any buffer of rows.
    pub fn update_shifted(&mut self, n: usize, sum: &[f64], sum_sq: &[f64]) {
        if n == 0 {
            return;
        }
        let nb = n as f64;
        let tot = self.count + nb;
        for c in 0..self.dim() {
            let d = sum[c] / nb; // batch mean − running mean
            let bv = (sum_sq[c] / nb - d * d).max(0.0);
            if self.count == 0.0 {
                self.mean[c] += d;
                self.var[c] = bv;
            } else {
                let m2 = self.var[c] * self.count + bv * nb + d * d * self.count * nb / tot;
                self.mean[c] += d * nb / tot;
                self.var[c] = m2 / tot;
            }
        }
        self.count = tot;
        self.refresh();
    }

    fn refresh(&mut self) {
        for c in 0..self.mean.len() {
            self.mean32[c] = self.mean[c] as f32;
            self.inv_std[c] = (1.0 / (self.var[c] + VAR_EPS).sqrt()) as f32;
        }
    }

    /// Writes the normalised `x` into `out` (both `dim` long).
    #[inline]
    pub fn apply(&self, x: &[f32], out: &mut [f32]) {
        let clip = self.clip;
        for (((o, &x), &m), &s) in out.iter_mut().zip(x).zip(&self.mean32).zip(&self.inv_std) {
            *o = ((x - m) * s).clamp(-clip, clip);
        }
    }
}
