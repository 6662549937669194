//! Fully connected networks with the linear map and the activation fused per layer, batch-major,
//! over one flat parameter vector (so Adam and gradient clipping are single loops) and a
//! workspace sized once from the dimensions (so forward/backward never allocate).

use super::act::Activation;
use super::gemm::{self, Backend};
use super::real::Real;
use crate::error::Error;
use crate::rng::{PlanRng, normal_f32, unit_f64};

/// Architecture of an MLP apart from its input and output sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct MlpConfig {
    /// Widths of the hidden layers (`[64, 64]` = the paper appendix's 3-layer MLP).
    pub hidden: Vec<usize>,
    /// Activation after every hidden layer.
    pub hidden_act: Activation,
    /// Activation after the output layer (identity for every CSP network).
    pub out_act: Activation,
}

impl MlpConfig {
    /// `hidden` layers with activation `act` and a linear output.
    pub fn new(hidden: &[usize], act: Activation) -> Self {
        Self { hidden: hidden.to_vec(), hidden_act: act, out_act: Activation::Identity }
    }
}

/// How the weights are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Init {
    /// PyTorch's `nn.Linear` default: weights and biases uniform in ±1/√fan_in (Kaiming-uniform
    /// with a = √5).
    Default,
    /// Orthogonal weights (`torch.nn.init.orthogonal_`) scaled by `hidden_gain` on hidden layers
    /// and `out_gain` on the output layer; zero biases (ikostrikov's actor-critic init).
    Orthogonal {
        /// Gain of the hidden layers (√2 for tanh trunks).
        hidden_gain: f64,
        /// Gain of the output layer.
        out_gain: f64,
    },
}

/// A multilayer perceptron. Layer `l` maps `sizes[l]` to `sizes[l + 1]`; its weight is stored
/// input-major (`sizes[l] × sizes[l + 1]`, i.e. the transpose of PyTorch's `weight`), followed by
/// its bias, inside one flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<T: Real = f32> {
    sizes: Vec<usize>,
    hidden_act: Activation,
    out_act: Activation,
    offsets: Vec<usize>,
    params: Vec<T>,
    backend: Backend,
}

impl<T: Real> Mlp<T> {
    /// A network from `input` through `config`'s hidden layers to `output`, all parameters zero.
    pub fn zeros(input: usize, config: &MlpConfig, output: usize) -> Result<Self, Error> {
        let mut sizes = Vec::with_capacity(config.hidden.len() + 2);
        sizes.push(input);
        sizes.extend_from_slice(&config.hidden);
        sizes.push(output);
        if sizes.contains(&0) {
            return Err(Error::InvalidConfig(format!("MLP layer sizes must be positive, got {sizes:?}")));
        }
        let mut offsets = Vec::with_capacity(sizes.len() - 1);
        let mut n = 0;
        for w in sizes.windows(2) {
            offsets.push(n);
            n += w[0] * w[1] + w[1];
        }
        Ok(Self {
            sizes,
            hidden_act: config.hidden_act,
            out_act: config.out_act,
            offsets,
            params: vec![T::ZERO; n],
            backend: Backend::Auto,
        })
    }

    /// A network initialised by `init` from `rng`.
    pub fn new(input: usize, config: &MlpConfig, output: usize, init: Init, rng: &mut PlanRng) -> Result<Self, Error> {
        let mut m = Self::zeros(input, config, output)?;
        m.init(init, rng);
        Ok(m)
    }

    /// Redraws every parameter.
    pub fn init(&mut self, init: Init, rng: &mut PlanRng) {
        let layers = self.layers();
        for l in 0..layers {
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            match init {
                Init::Default => {
                    let bound = 1.0 / (fan_in as f64).sqrt();
                    let (w, b) = self.layer_mut(l);
                    // PyTorch draws weight then bias; keep that order for comparability.
                    for v in w.iter_mut() {
                        *v = T::from_f64(bound * (2.0 * unit_f64(rng) - 1.0));
                    }
                    for v in b.iter_mut() {
                        *v = T::from_f64(bound * (2.0 * unit_f64(rng) - 1.0));
                    }
                }
                Init::Orthogonal { hidden_gain, out_gain } => {
                    let gain = if l + 1 == layers { out_gain } else { hidden_gain };
                    let q = orthogonal(fan_out, fan_in, rng);
                    let (w, b) = self.layer_mut(l);
                    // q is PyTorch's (out × in) weight; we store its transpose.
                    for o in 0..fan_out {
                        for i in 0..fan_in {
                            w[i * fan_out + o] = T::from_f64(gain * q[o * fan_in + i]);
                        }
                    }
                    b.fill(T::ZERO);
                }
            }
        }
    }

    /// Chooses the matmul kernels (see [`Backend`]); results agree to rounding.
    pub fn set_backend(&mut self, backend: Backend) {
        self.backend = backend;
    }

    /// Number of linear layers.
    pub fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Layer sizes `[input, hidden…, output]`.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Activation after layer `l`.
    pub fn activation(&self, l: usize) -> Activation {
        if l + 1 == self.layers() { self.out_act } else { self.hidden_act }
    }

    /// All parameters, layer by layer (weight input-major, then bias).
    pub fn params(&self) -> &[T] {
        &self.params
    }

    /// All parameters, mutable (for the optimiser).
    pub fn params_mut(&mut self) -> &mut [T] {
        &mut self.params
    }

    /// Number of parameters (the length of a gradient vector).
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// Layer `l`'s weight (`in × out`, input-major) and bias.
    pub fn layer(&self, l: usize) -> (&[T], &[T]) {
        let (i, o) = (self.sizes[l], self.sizes[l + 1]);
        let s = &self.params[self.offsets[l]..self.offsets[l] + i * o + o];
        s.split_at(i * o)
    }

    /// Layer `l`'s weight and bias, mutable.
    pub fn layer_mut(&mut self, l: usize) -> (&mut [T], &mut [T]) {
        let (i, o) = (self.sizes[l], self.sizes[l + 1]);
        let s = &mut self.params[self.offsets[l]..self.offsets[l] + i * o + o];
        s.split_at_mut(i * o)
    }

    /// Offset of layer `l`'s weight in [`Mlp::params`].
    pub fn layer_offset(&self, l: usize) -> usize {
        self.offsets[l]
    }

    /// Whether `other` has the same architecture.
    pub fn same_shape<U: Real>(&self, other: &Mlp<U>) -> bool {
        self.sizes == other.sizes && self.hidden_act == other.hidden_act && self.out_act == other.out_act
    }

    /// The same network in another scalar type.
    pub fn cast<U: Real>(&self) -> Mlp<U> {
        Mlp {
            sizes: self.sizes.clone(),
            hidden_act: self.hidden_act,
            out_act: self.out_act,
            offsets: self.offsets.clone(),
            params: self.params.iter().map(|v| U::from_f64(v.to_f64())).collect(),
            backend: self.backend,
        }
    }

    /// Forward pass of `rows` input rows (`x`: `rows × input_dim`); every layer's output stays in
    /// `work` for [`Mlp::backward`]. Returns the output rows.
    pub fn forward<'w>(&self, x: &[T], rows: usize, work: &'w mut MlpWork<T>) -> &'w [T] {
        assert!(rows <= work.rows, "batch of {rows} rows exceeds the workspace's {}", work.rows);
        debug_assert_eq!(work.acts.len(), self.layers());
        for l in 0..self.layers() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.layer(l);
            let (before, rest) = work.acts.split_at_mut(l);
            let input: &[T] = if l == 0 { &x[..rows * i] } else { &before[l - 1][..rows * i] };
            gemm::nn_bias_act(self.backend, &mut rest[0][..rows * o], input, w, b, self.activation(l), rows, i, o);
        }
        let o = self.output_dim();
        &work.acts[self.layers() - 1][..rows * o]
    }

    /// Backward pass for the rows of the last [`Mlp::forward`] on `x`: reads dL/d(output) from
    /// [`MlpWork::output_and_grad`] and writes dL/d(params) into `grads` (added when `accumulate`).
    pub fn backward(&self, x: &[T], rows: usize, work: &mut MlpWork<T>, grads: &mut [T], accumulate: bool) {
        debug_assert_eq!(grads.len(), self.params.len());
        self.backward_impl(x, rows, work, Some(grads), accumulate, false);
    }

    /// [`Mlp::backward`] that also returns dL/d(input) (`rows × input_dim`), and skips the
    /// parameter gradients when `grads` is `None`: DDPG's actor update needs the critic's
    /// gradient with respect to its action input, not with respect to its weights.
    pub fn backward_input<'w>(&self, x: &[T], rows: usize, work: &'w mut MlpWork<T>, grads: Option<&mut [T]>, accumulate: bool) -> &'w [T] {
        debug_assert!(grads.as_ref().is_none_or(|g| g.len() == self.params.len()));
        self.backward_impl(x, rows, work, grads, accumulate, true);
        &work.delta[..rows * self.input_dim()]
    }

    fn backward_impl(&self, x: &[T], rows: usize, work: &mut MlpWork<T>, mut grads: Option<&mut [T]>, accumulate: bool, input: bool) {
        assert!(rows <= work.rows);
        let last = self.layers() - 1;
        let out = self.output_dim();
        self.out_act.backprop(&work.acts[last][..rows * out], &mut work.delta[..rows * out]);
        for l in (0..self.layers()).rev() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            // dL/d(pre-activation) of layer l.
            let dz = &work.delta[..rows * o];
            if let Some(grads) = grads.as_deref_mut() {
                let off = self.offsets[l];
                let (gw, gb) = grads[off..off + i * o + o].split_at_mut(i * o);
                let input: &[T] = if l == 0 { &x[..rows * i] } else { &work.acts[l - 1][..rows * i] };
                gemm::tn(self.backend, gw, input, dz, rows, i, o, accumulate);
                if !accumulate {
                    gb.fill(T::ZERO);
                }
                super::simd::run(|| {
                    for row in dz.chunks_exact(o) {
                        for (g, &d) in gb.iter_mut().zip(row) {
                            *g += d;
                        }
                    }
                });
            }
            let (w, _) = self.layer(l);
            if l > 0 {
                let y = &work.acts[l - 1][..rows * i];
                gemm::nt_deriv(
                    self.backend,
                    &mut work.delta_prev[..rows * i],
                    dz,
                    w,
                    self.activation(l - 1),
                    y,
                    rows,
                    i,
                    o,
                    &mut work.pack,
                );
                std::mem::swap(&mut work.delta, &mut work.delta_prev);
            } else if input {
                // The input has no activation of its own: a plain product with the weight.
                gemm::nt(self.backend, &mut work.delta_prev[..rows * i], dz, w, rows, i, o, &mut work.pack);
                std::mem::swap(&mut work.delta, &mut work.delta_prev);
            }
        }
    }
}

/// Buffers for one MLP's forward and backward passes over up to `rows` rows.
#[derive(Debug, Clone)]
pub struct MlpWork<T: Real = f32> {
    rows: usize,
    out: usize,
    acts: Vec<Vec<T>>,
    delta: Vec<T>,
    delta_prev: Vec<T>,
    pack: Vec<T>,
}

impl<T: Real> MlpWork<T> {
    /// A workspace for `mlp` and batches of up to `rows` rows.
    pub fn new(mlp: &Mlp<T>, rows: usize) -> Self {
        let max_w = mlp.sizes.iter().copied().max().unwrap_or(0);
        Self {
            rows,
            out: mlp.output_dim(),
            acts: mlp.sizes[1..].iter().map(|&w| vec![T::ZERO; rows * w]).collect(),
            delta: vec![T::ZERO; rows * max_w],
            delta_prev: vec![T::ZERO; rows * max_w],
            // Every layer, the first included, for [`Mlp::backward_input`].
            pack: vec![T::ZERO; mlp.sizes.windows(2).map(|w| gemm::nt_pack_len(w[0], w[1])).max().unwrap_or(0)],
        }
    }

    /// Largest batch this workspace holds.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The output of the last forward pass (`rows × out`) and the buffer the caller fills with
    /// dL/d(output) before [`Mlp::backward`].
    pub fn output_and_grad(&mut self, rows: usize) -> (&[T], &mut [T]) {
        let o = self.out;
        let last = self.acts.last().map(|v| &v[..rows * o]).unwrap_or(&[]);
        (last, &mut self.delta[..rows * o])
    }

    /// The output of the last forward pass.
    pub fn output(&self, rows: usize) -> &[T] {
        self.acts.last().map(|v| &v[..rows * self.out]).unwrap_or(&[])
    }
}

/// A `rows × cols` matrix (row-major, f64) with orthonormal rows or columns, whichever are fewer:
/// the Q factor of a standard-normal matrix with the signs fixed so R has a positive diagonal
/// (what `torch.nn.init.orthogonal_` computes), by modified Gram–Schmidt.
fn orthogonal(rows: usize, cols: usize, rng: &mut PlanRng) -> Vec<f64> {
    let transpose = rows < cols;
    let (m, n) = if transpose { (cols, rows) } else { (rows, cols) }; // m ≥ n; orthonormalise n columns
    let mut a: Vec<f64> = (0..m * n).map(|_| normal_f32(rng) as f64).collect();
    for j in 0..n {
        for p in 0..j {
            let d: f64 = (0..m).map(|r| a[r * n + j] * a[r * n + p]).sum();
            for r in 0..m {
                a[r * n + j] -= d * a[r * n + p];
            }
        }
        let norm = (0..m).map(|r| a[r * n + j] * a[r * n + j]).sum::<f64>().sqrt().max(1e-300);
        for r in 0..m {
            a[r * n + j] /= norm;
        }
    }
    if !transpose {
        return a;
    }
    let mut t = vec![0.0; rows * cols];
    for r in 0..m {
        for c in 0..n {
            t[c * cols + r] = a[r * n + c];
        }
    }
    t
}
