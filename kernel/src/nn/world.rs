//! The learned curiosity modules (the paper's H): RND with a permutation target or a fixed
//! random-MLP target, and forward dynamics (FD). All three are a predictor MLP trained online
//! with Adam on the planner's candidate buffer; novelty is the predictor's per-sample error.

use super::act::Activation;
use super::adam::{Adam, AdamConfig};
use super::io::{TensorReader, TensorWriter};
use super::loss::{LossMask, masked_mse};
use super::mlp::{Init, Mlp, MlpConfig, MlpWork};
use super::norm::RunningNorm;
use crate::curiosity::{Curiosity, Samples};
use crate::error::Error;
use crate::rng::{PlanRng, below, stream};
use crate::sim::SimSpec;
use std::path::Path;

/// What the predictor is trained to reproduce.
#[derive(Debug, Clone)]
pub enum Target {
    /// RND with the released code's target: output slot `predict_mask[i]` must reproduce state
    /// component `transform[i]`, `transform` a fixed random permutation of `predict_mask`.
    Permutation {
        /// The permuted mask.
        transform: Vec<usize>,
    },
    /// RND with a fixed, randomly initialised MLP (default init) from the normalised state to
    /// `predict_mask.len()` outputs.
    RandomMlp {
        /// The frozen target network.
        net: Box<Mlp<f32>>,
    },
    /// Forward dynamics: from an observation ([`WorldConfig::dynamics_input`]) ⊕ the raw
    /// action, predict the child's masked dims (see [`WorldModel::fd`]).
    Dynamics,
}

/// What the predictor's input is made of the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inputs {
    /// The observation as the simulator gives it (the released code).
    Raw,
    /// Standardised by running mean and standard deviation, clipped at `clip` deviations.
    Standardized {
        /// Clip in standard deviations (> 0; `f32::INFINITY` for none).
        clip: f32,
    },
}

/// Which observation forward dynamics predicts the child from, with the raw action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DynamicsInput {
    /// The parent's: the paper's "concatenated vector of system states and actions".
    Parent,
    /// The child's before it settled ([`crate::Simulator::observe_before_settle`]): the
    /// released code's "prestate", so that what is left to predict is what the physics does to
    /// a placement.
    BeforeSettle,
}

/// Training schedule and architecture of a curiosity module.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Predictor (and RND-MLP target) hidden layers.
    pub arch: MlpConfig,
    /// Adam hyperparameters.
    pub adam: AdamConfig,
    /// Minibatch size.
    pub minibatch: usize,
    /// Passes over the training window per `train` call.
    pub epochs: usize,
    /// Train on at most this many most recent samples of the buffer (`None`: all of it).
    pub window: Option<usize>,
    /// The adaptive gate's threshold on the mean buffer novelty.
    pub loss_threshold: f32,
    /// Raw or standardised inputs.
    pub inputs: Inputs,
    /// Train on infeasible samples too (their child row is the parent's, unchanged), as the
    /// released code does. Off in the paper profile: with the arm, a tall tower's failed picks
    /// (covered blocks, blocked paths) taught the module the tower itself, so tower nodes turned
    /// familiar and lost the selection before a taller tower was found. A node whose expansions
    /// all fail is then kept from trapping the selection by [`crate::Selection::by_feasibility`].
    pub train_infeasible: bool,
    /// Forward dynamics' input observation (unused by RND).
    pub dynamics_input: DynamicsInput,
}

impl WorldConfig {
    /// The paper's appendix architecture (d→64→64→d tanh, minibatch 128, the 1024 most recent
    /// samples) with the released code's schedule (Adam lr 3e-4, 30 passes per update) in
    /// place of the appendix's lr 5e-5 and single pass, under which the RND loss almost never
    /// reaches the gate and every insertion is forced by a full buffer. Three-stack medians
    /// (paper profile, RND, uniform actions, orientations omitted, docs/search-efficiency.md):
    /// 1,440 samples at lr 5e-5 × 30 passes, 659 at 3e-4 × 30 (20 seeds), 1,385 and 1,726 at
    /// 3e-4 × 15 and × 50.
    ///
    /// Inputs are standardised and clipped at 5σ. The clip saturates a tower's height while the
    /// search has seen few towers (a fourth cube at z = 0.35 m is ~6σ above the mean height, so
    /// RND scores a four-block tower like a three-block one); taking it away did not pay over
    /// the eval seeds (docs/search-efficiency.md, "Tower heights and the input clip").
    pub fn paper(loss_threshold: f32) -> Self {
        Self {
            arch: MlpConfig::new(&[64, 64], Activation::Tanh),
            adam: AdamConfig::with_lr(3e-4),
            minibatch: 128,
            epochs: PAPER_EPOCHS,
            window: Some(1024),
            loss_threshold,
            inputs: Inputs::Standardized { clip: 5.0 },
            train_infeasible: false,
            dynamics_input: DynamicsInput::Parent,
        }
    }

    /// The released code: 128-128-128 ReLU, lr 3e-4, 30 epochs over the whole buffer in shuffled
    /// minibatches of 128.
    pub fn reference(loss_threshold: f32) -> Self {
        Self {
            arch: MlpConfig::new(&[128, 128, 128], Activation::Relu),
            adam: AdamConfig::with_lr(3e-4),
            minibatch: 128,
            epochs: 30,
            window: None,
            loss_threshold,
            inputs: Inputs::Raw,
            train_infeasible: true,
            dynamics_input: DynamicsInput::BeforeSettle,
        }
    }
}

/// Passes over the window per update in [`WorldConfig::paper`] (the released code's 30).
pub const PAPER_EPOCHS: usize = 30;
/// The released code's RND gate.
pub const RND_THRESHOLD: f32 = 5e-4;
/// The released code's FD gate.
pub const FD_THRESHOLD: f32 = 1e-3;

/// Buffers sized by [`Curiosity::reserve`].
#[derive(Debug, Clone)]
struct Scratch {
    xn: Vec<f32>,
    target: Vec<f32>,
    row: Vec<f32>,
    order: Vec<u32>,
    work: MlpWork<f32>,
    target_work: Option<MlpWork<f32>>,
    grads: Vec<f32>,
    norm_sum: Vec<f64>,
    norm_sq: Vec<f64>,
}

/// A predictor-based curiosity module (RND, RND-MLP or FD; see [`Target`]).
#[derive(Debug, Clone)]
pub struct WorldModel {
    name: &'static str,
    spec: SimSpec,
    config: WorldConfig,
    target: Target,
    net: Mlp<f32>,
    adam: Adam<f32>,
    norm: RunningNorm,
    loss_mask: LossMask<f32>,
    scratch: Option<Scratch>,
    last_loss: f32,
}

/// Stream ids for the construction-time draws (weights, permutation) of a module's seed.
const STREAM_PREDICTOR: u64 = 0x4e4e_0001;
const STREAM_TARGET: u64 = 0x4e4e_0002;

/// The samples a training pass learns from, as indices into `samples` written into `order`: the
/// last `window` of them (fewer if `order`'s reservation is smaller, so the scratch is never
/// regrown), feasible ones only unless `all`. Shared by every curiosity module that trains on
/// the buffer (RND, FD, SE).
pub(crate) fn training_window(order: &mut Vec<u32>, samples: &Samples<'_>, window: usize, all: bool) {
    let n = samples.len();
    let from = n - window.min(order.capacity()).min(n);
    order.clear();
    order.extend((from..n).filter(|&i| all || samples.feasible[i]).map(|i| i as u32));
}

/// `epochs` passes over `order`, each reshuffled on `rng` (Fisher–Yates) and cut into minibatches
/// of at most `minibatch`; `step` trains on one minibatch's sample indices and returns its mean
/// loss. Returns the last pass's mean loss over its samples (0 with none).
pub(crate) fn minibatch_epochs(
    order: &mut [u32],
    epochs: usize,
    minibatch: usize,
    rng: &mut PlanRng,
    mut step: impl FnMut(&[u32]) -> f32,
) -> f32 {
    let total = order.len();
    let mut loss_sum = 0.0f64;
    for _ in 0..epochs {
        for i in (1..total).rev() {
            order.swap(i, below(rng, i + 1));
        }
        loss_sum = 0.0;
        for idx in order.chunks(minibatch.max(1)) {
            loss_sum += step(idx) as f64 * idx.len() as f64;
        }
    }
    if total == 0 { 0.0 } else { (loss_sum / total as f64) as f32 }
}

fn check_spec(spec: &SimSpec) -> Result<(), Error> {
    if spec.obs_dim == 0 {
        return Err(Error::InvalidConfig("curiosity needs a non-empty observation".into()));
    }
    if spec.predict_mask.is_empty() || spec.predict_mask.iter().any(|&i| i >= spec.obs_dim) {
        return Err(Error::InvalidConfig(format!(
            "predict_mask {:?} must be non-empty and inside obs_dim {}",
            spec.predict_mask, spec.obs_dim
        )));
    }
    Ok(())
}

fn check_config(c: &WorldConfig) -> Result<(), Error> {
    if c.minibatch == 0
        || c.epochs == 0
        || c.window == Some(0)
        || !(c.adam.lr > 0.0)
        || matches!(c.inputs, Inputs::Standardized { clip } if !(clip > 0.0))
    {
        return Err(Error::InvalidConfig(format!("curiosity schedule out of range: {c:?}")));
    }
    Ok(())
}

impl WorldModel {
    /// RND with the permutation target, weights and permutation drawn from `seed`.
    pub fn rnd(spec: &SimSpec, config: WorldConfig, seed: u64) -> Result<Self, Error> {
        check_spec(spec)?;
        let mut rng = stream(seed, STREAM_TARGET);
        let mut transform = spec.predict_mask.clone();
        for i in (1..transform.len()).rev() {
            transform.swap(i, below(&mut rng, i + 1));
        }
        Self::build("rnd", spec, config, Target::Permutation { transform }, seed)
    }

    /// RND with a fixed random-MLP target of the predictor's architecture.
    pub fn rnd_mlp(spec: &SimSpec, config: WorldConfig, seed: u64) -> Result<Self, Error> {
        check_spec(spec)?;
        let mut rng = stream(seed, STREAM_TARGET);
        let net = Mlp::new(spec.obs_dim, &config.arch, spec.predict_mask.len(), Init::Default, &mut rng)?;
        Self::build("rnd-mlp", spec, config, Target::RandomMlp { net: Box::new(net) }, seed)
    }

    /// Forward dynamics: (an observation ⊕ the raw action) → the child, the observation being
    /// the parent's in [`WorldConfig::paper`] (the paper's "state and action") and the child's
    /// before settling in [`WorldConfig::reference`] (the released `EffectPredictionPlanner`'s
    /// prestate). From the parent the predictor must learn the action decoding itself — which
    /// object the raw action picks and where it puts it — and on three-stack its buffer error
    /// stays at 0.03–0.04 against the 1e-3 gate, so only a full buffer inserts nodes; from the
    /// prestate only the physics of a placement is left to predict and the gate opens within
    /// a few batches (docs/search-efficiency.md, "Forward dynamics").
    pub fn fd(spec: &SimSpec, config: WorldConfig, seed: u64) -> Result<Self, Error> {
        check_spec(spec)?;
        Self::build("fd", spec, config, Target::Dynamics, seed)
    }

    fn build(name: &'static str, spec: &SimSpec, config: WorldConfig, target: Target, seed: u64) -> Result<Self, Error> {
        check_config(&config)?;
        let input = Self::input_dim_of(&target, spec);
        let mut rng = stream(seed, STREAM_PREDICTOR);
        let net = Mlp::new(input, &config.arch, spec.obs_dim, Init::Default, &mut rng)?;
        let adam = Adam::new(config.adam, net.num_params());
        let clip = match config.inputs {
            Inputs::Standardized { clip } => clip,
            Inputs::Raw => f32::INFINITY,
        };
        let norm = RunningNorm::new(input, clip);
        let loss_mask = LossMask::new(spec.obs_dim, &spec.predict_mask)?;
        Ok(Self { name, spec: spec.clone(), config, target, net, adam, norm, loss_mask, scratch: None, last_loss: 0.0 })
    }

    fn input_dim_of(target: &Target, spec: &SimSpec) -> usize {
        match target {
            Target::Dynamics => spec.obs_dim + spec.action_dim,
            _ => spec.obs_dim,
        }
    }

    /// The predictor network.
    pub fn predictor(&self) -> &Mlp<f32> {
        &self.net
    }

    /// The target.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// The input normaliser.
    pub fn normalizer(&self) -> &RunningNorm {
        &self.norm
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The simulator spec this module was built for.
    pub fn spec(&self) -> &SimSpec {
        &self.spec
    }

    /// Mean loss of the last `train` call.
    pub fn last_loss(&self) -> f32 {
        self.last_loss
    }

    /// Training rows the scratch has room for (0 before the first `reserve`, `train` or `score`).
    /// [`Curiosity::train`] on a longer window trains on its most recent this-many rows instead
    /// of reallocating; the planner never asks for more than it reserved.
    pub fn reserved_rows(&self) -> usize {
        self.scratch.as_ref().map_or(0, |s| s.order.capacity())
    }

    /// Sizes the scratch for training windows of `rows`. Only [`Curiosity::reserve`] grows an
    /// existing scratch; the batch calls size it only when there is none yet (no `reserve`).
    fn ensure_scratch(&mut self, rows: usize) {
        let mb = self.config.minibatch;
        if self.scratch.as_ref().is_some_and(|s| s.order.capacity() >= rows) {
            return;
        }
        let input = self.net.input_dim();
        self.scratch = Some(Scratch {
            xn: vec![0.0; mb * input],
            // In the predictor output's layout; slots outside the mask stay 0 and are not read.
            target: vec![0.0; mb * self.spec.obs_dim],
            row: vec![0.0; input],
            order: Vec::with_capacity(rows.max(mb)),
            work: MlpWork::new(&self.net, mb),
            target_work: match &self.target {
                Target::RandomMlp { net } => Some(MlpWork::new(net, mb)),
                _ => None,
            },
            grads: vec![0.0; self.net.num_params()],
            norm_sum: vec![0.0; input],
            norm_sq: vec![0.0; input],
        });
    }

    /// Raw network input of sample `i`.
    fn raw_input(target: &Target, dynamics_input: DynamicsInput, samples: &Samples<'_>, i: usize, out: &mut [f32]) {
        match target {
            Target::Dynamics => {
                let d = samples.obs_dim;
                out[..d].copy_from_slice(match dynamics_input {
                    DynamicsInput::Parent => samples.parent(i),
                    DynamicsInput::BeforeSettle => samples.before(i),
                });
                out[d..].copy_from_slice(samples.action(i));
            }
            _ => out.copy_from_slice(samples.child(i)),
        }
    }

    /// Fills `xn` and `target` for the samples `idx(0..rows)`, then runs the predictor.
    fn prepare(&self, s: &mut Scratch, samples: &Samples<'_>, rows: usize, idx: impl Fn(usize) -> usize) {
        let input = self.net.input_dim();
        let (d, m) = (self.spec.obs_dim, self.spec.predict_mask.len());
        super::simd::run(|| self.gather_rows(s, samples, rows, idx));
        if let (Target::RandomMlp { net }, Some(tw)) = (&self.target, s.target_work.as_mut()) {
            let out = net.forward(&s.xn[..rows * input], rows, tw);
            for (t, o) in s.target[..rows * d].chunks_exact_mut(d).zip(out.chunks_exact(m)) {
                for (&slot, &v) in self.spec.predict_mask.iter().zip(o) {
                    t[slot] = v;
                }
            }
        }
        self.net.forward(&s.xn[..rows * input], rows, &mut s.work);
    }

    /// Normalised inputs and (except for RND-MLP) targets of the samples `idx(0..rows)`.
    #[inline(always)]
    fn gather_rows(&self, s: &mut Scratch, samples: &Samples<'_>, rows: usize, idx: impl Fn(usize) -> usize) {
        let input = self.net.input_dim();
        let d = self.spec.obs_dim;
        let mask = &self.spec.predict_mask;
        for r in 0..rows {
            let i = idx(r);
            match self.config.inputs {
                Inputs::Raw => Self::raw_input(&self.target, self.config.dynamics_input, samples, i, &mut s.xn[r * input..(r + 1) * input]),
                Inputs::Standardized { .. } => {
                    Self::raw_input(&self.target, self.config.dynamics_input, samples, i, &mut s.row);
                    self.norm.apply(&s.row, &mut s.xn[r * input..(r + 1) * input]);
                }
            }
            let t = &mut s.target[r * d..(r + 1) * d];
            let child = samples.child(i);
            match &self.target {
                Target::Permutation { transform } => {
                    for (&slot, &c) in mask.iter().zip(transform) {
                        t[slot] = child[c];
                    }
                }
                Target::Dynamics => {
                    for &slot in mask {
                        t[slot] = child[slot];
                    }
                }
                Target::RandomMlp { .. } => {}
            }
        }
    }

    fn update_norm(&mut self, s: &mut Scratch, samples: &Samples<'_>) {
        let n = s.order.len();
        if n == 0 || self.config.inputs == Inputs::Raw {
            return;
        }
        let input = self.net.input_dim();
        s.norm_sum[..input].fill(0.0);
        s.norm_sq[..input].fill(0.0);
        let mean = self.norm.mean();
        for &i in &s.order {
            Self::raw_input(&self.target, self.config.dynamics_input, samples, i as usize, &mut s.row);
            for (((&x, &m), sum), sq) in s.row.iter().zip(mean).zip(s.norm_sum.iter_mut()).zip(s.norm_sq.iter_mut()) {
                let d = x as f64 - m;
                *sum += d;
                *sq += d * d;
            }
        }
        self.norm.update_shifted(n, &s.norm_sum, &s.norm_sq);
    }

    fn save_impl(&self, path: &Path) -> Result<(), Error> {
        self.weights().write(path)
    }

    /// The networks, normaliser and target as a weights file holds them.
    fn weights(&self) -> TensorWriter {
        let mut w = TensorWriter::new(self.name);
        w.meta("obs_dim", self.spec.obs_dim.to_string());
        w.meta("action_dim", self.spec.action_dim.to_string());
        w.mlp("predictor.", &self.net);
        w.norm("norm.", &self.norm);
        w.index("predict_mask", &self.spec.predict_mask);
        match &self.target {
            Target::Permutation { transform } => w.index("permutation", transform),
            Target::RandomMlp { net } => w.mlp("target.", net),
            Target::Dynamics => {}
        }
        w
    }

    fn load_impl(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = super::io::read_weights_file(path)?;
        let r = TensorReader::new(&bytes, self.name)?;
        let (net, norm, target) = self.read_weights(&r)?;
        self.net = net;
        self.norm = norm;
        self.target = target;
        self.adam.reset();
        Ok(())
    }

    /// The networks, normaliser and target `r` holds, checked against this module's shapes.
    fn read_weights(&self, r: &TensorReader<'_>) -> Result<(Mlp<f32>, RunningNorm, Target), Error> {
        let mask = r.index("predict_mask", self.spec.predict_mask.len())?;
        if mask != self.spec.predict_mask {
            return Err(Error::Weights(format!("predict_mask {mask:?} in file, {:?} in this simulator", self.spec.predict_mask)));
        }
        // Read everything before touching self, so a failed load leaves the module intact.
        let mut net = self.net.clone();
        r.mlp("predictor.", &mut net)?;
        let mut norm = self.norm.clone();
        r.norm("norm.", &mut norm)?;
        let mut target = self.target.clone();
        match &mut target {
            Target::Permutation { transform } => {
                let t = r.index("permutation", transform.len())?;
                let mut sorted = t.clone();
                sorted.sort_unstable();
                if sorted != self.spec.predict_mask {
                    return Err(Error::Weights(format!("permutation {t:?} is not a permutation of the predict mask")));
                }
                *transform = t;
            }
            Target::RandomMlp { net } => r.mlp("target.", net)?,
            Target::Dynamics => {}
        }
        Ok((net, norm, target))
    }
}

impl Curiosity for WorldModel {
    fn name(&self) -> &str {
        self.name
    }

    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        debug_assert_eq!(spec, &self.spec, "curiosity built for another simulator");
        self.ensure_scratch(max_batch);
    }

    fn score(&mut self, samples: Samples<'_>, novelty: &mut [f32], _rng: &mut PlanRng) {
        let n = samples.len();
        // Scoring runs minibatch by minibatch: any number of rows fits the scratch once it exists.
        if self.scratch.is_none() {
            self.ensure_scratch(n);
        }
        let mut s = self.scratch.take().expect("scratch reserved above");
        let mb = self.config.minibatch;
        let d = self.spec.obs_dim;
        let mut start = 0;
        while start < n {
            let rows = mb.min(n - start);
            self.prepare(&mut s, &samples, rows, |r| start + r);
            let out = s.work.output(rows);
            masked_mse(out, &s.target[..rows * d], &self.loss_mask, rows, Some(&mut novelty[start..start + rows]), None);
            start += rows;
        }
        self.scratch = Some(s);
    }

    fn train(&mut self, samples: Samples<'_>, rng: &mut PlanRng) -> f32 {
        let window = self.config.window.map_or(samples.len(), |w| w.min(samples.len()));
        if self.scratch.is_none() {
            self.ensure_scratch(window);
        }
        let mut s = self.scratch.take().expect("scratch reserved above");
        training_window(&mut s.order, &samples, window, self.config.train_infeasible);
        self.update_norm(&mut s, &samples);
        let (epochs, mb, d) = (self.config.epochs, self.config.minibatch, self.spec.obs_dim);
        let mut order = std::mem::take(&mut s.order);
        let loss = minibatch_epochs(&mut order, epochs, mb, rng, |idx| {
            let rows = idx.len();
            self.prepare(&mut s, &samples, rows, |r| idx[r] as usize);
            let (out, d_out) = s.work.output_and_grad(rows);
            let loss = masked_mse(out, &s.target[..rows * d], &self.loss_mask, rows, None, Some(d_out));
            self.net.backward(&s.xn[..rows * self.net.input_dim()], rows, &mut s.work, &mut s.grads, false);
            self.adam.step(&mut [(self.net.params_mut(), &mut s.grads[..])]);
            loss
        });
        s.order = order;
        self.scratch = Some(s);
        self.last_loss = loss;
        self.last_loss
    }

    fn loss_threshold(&self) -> f32 {
        self.config.loss_threshold
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        let mut w = self.weights();
        w.adam("adam.", &self.adam);
        w.real("last_loss", &[1], &[self.last_loss]);
        out.extend_from_slice(&w.to_bytes()?);
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let r = TensorReader::new(bytes, self.name)?;
        let (net, norm, target) = self.read_weights(&r)?;
        let mut adam = self.adam.clone();
        r.adam("adam.", &mut adam)?;
        let mut last = [0.0f32];
        r.real("last_loss", &[1], &mut last)?;
        self.net = net;
        self.norm = norm;
        self.target = target;
        self.adam = adam;
        self.last_loss = last[0];
        Ok(())
    }
}

impl super::Nets for WorldModel {
    fn save(&self, path: &Path) -> Result<(), Error> {
        self.save_impl(path)
    }

    fn load(&mut self, path: &Path) -> Result<(), Error> {
        self.load_impl(path)
    }
}
