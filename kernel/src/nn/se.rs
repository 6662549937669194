//! SE, the paper's state-estimation curiosity: a conv net reads a rendered frame of each sample's
//! child and predicts its state; novelty is the prediction error on the masked state components
//! (the same masked MSE, gate and insertion as RND and FD, [`super::WorldModel`]).
//!
//! How frames reach the module. The planner hands curiosity modules [`Samples`] of observation
//! vectors, and the kernel does not depend on any renderer. So the module owns an
//! [`ImageSource`] that draws the frame of a state from its observation vector, and renders each
//! sample's child into its own scratch as it gathers a minibatch. The alternatives were worse
//! for the kernel: an image slice in `Samples` makes every planner buffer, checkpoint and
//! curiosity module pay for frames only SE reads (an 84×84 RGB frame is 21 KB against RND's
//! 30 floats), and a render hook on `Simulator` puts renderer state on every expansion worker.
//! The cost is that a frame is drawn again whenever a sample is trained on or rescored;
//! rendering from the observation requires that the observation determine the picture (it
//! holds every object's pose in the manipulation worlds).
//!
//! Scratch: one u8 frame, one minibatch of f32 inputs (frame / 255, `C×H×W`), targets, the
//! training order and a [`ConvWork`]; sized by [`Curiosity::reserve`], none of the batch calls
//! allocate afterwards (the source's `render` must not either for that to hold end to end).

use super::adam::{Adam, AdamConfig};
use super::conv::{ConvNet, ConvNetConfig, ConvWork};
use super::io::{TensorReader, TensorWriter};
use super::loss::{LossMask, masked_mse};
use super::world::{PAPER_EPOCHS, minibatch_epochs, training_window};
use crate::curiosity::{Curiosity, Samples};
use crate::error::Error;
use crate::rng::{PlanRng, stream};
use crate::sim::SimSpec;
use std::path::Path;

/// Draws the frame a camera sees of a state, from the state's observation vector.
pub trait ImageSource: Send {
    /// Frame channels, height and width; frames are `C×H×W`, one byte per value (0–255).
    fn shape(&self) -> [usize; 3];

    /// Writes the frame of the state whose observation is `obs` into `frame` (`C·H·W` long).
    fn render(&mut self, obs: &[f32], frame: &mut [u8]);
}

/// The SE gate on the mean buffer novelty. Not the released code's (its SE planner is not in
/// the sources this port follows): set equal to forward dynamics' [`super::FD_THRESHOLD`], the
/// other module whose target is the raw state.
pub const SE_THRESHOLD: f32 = 1e-3;

/// Training schedule and architecture of an [`StateEstimation`] module.
#[derive(Debug, Clone, PartialEq)]
pub struct SeConfig {
    /// The conv net (its `input` must be the image source's shape).
    pub net: ConvNetConfig,
    /// Adam hyperparameters.
    pub adam: AdamConfig,
    /// Minibatch size (also the scoring batch).
    pub minibatch: usize,
    /// Passes over the training window per `train` call.
    pub epochs: usize,
    /// Train on at most this many most recent samples (`None`: all of them).
    pub window: Option<usize>,
    /// The adaptive gate's threshold.
    pub loss_threshold: f32,
    /// Train on infeasible samples too (see [`super::WorldConfig::train_infeasible`]).
    pub train_infeasible: bool,
}

impl SeConfig {
    /// The paper's network ([`ConvNetConfig::paper_se`]) on the schedule of
    /// [`super::WorldConfig::paper`]: Adam lr 3e-4, minibatch 128, [`PAPER_EPOCHS`] passes over
    /// the 1024 most recent feasible samples.
    pub fn paper(loss_threshold: f32) -> Self {
        Self {
            net: ConvNetConfig::paper_se(),
            adam: AdamConfig::with_lr(3e-4),
            minibatch: 128,
            epochs: PAPER_EPOCHS,
            window: Some(1024),
            loss_threshold,
            train_infeasible: false,
        }
    }
}

/// Buffers sized by [`Curiosity::reserve`].
struct Scratch {
    frame: Vec<u8>,
    x: Vec<f32>,
    target: Vec<f32>,
    order: Vec<u32>,
    work: ConvWork<f32>,
    conv_grads: Vec<f32>,
    head_grads: Vec<f32>,
}

/// The SE curiosity module (see the module docs).
pub struct StateEstimation {
    spec: SimSpec,
    config: SeConfig,
    net: ConvNet<f32>,
    adam: Adam<f32>,
    loss_mask: LossMask<f32>,
    source: Box<dyn ImageSource>,
    scratch: Option<Scratch>,
    last_loss: f32,
}

impl std::fmt::Debug for StateEstimation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StateEstimation").field("spec", &self.spec).field("config", &self.config).finish_non_exhaustive()
    }
}

const STREAM_NET: u64 = 0x5e;

impl StateEstimation {
    /// A module for `spec` reading frames from `source`, with initial weights drawn from `seed`.
    /// An error when the source's frame shape is not the network's input, or the config is
    /// degenerate.
    pub fn new(spec: &SimSpec, config: SeConfig, source: Box<dyn ImageSource>, seed: u64) -> Result<Self, Error> {
        if source.shape() != config.net.input {
            return Err(Error::InvalidConfig(format!(
                "SE: the image source draws {:?} frames, the network reads {:?}",
                source.shape(),
                config.net.input
            )));
        }
        if config.minibatch == 0 || config.epochs == 0 || config.window == Some(0) {
            return Err(Error::InvalidConfig(format!(
                "SE: minibatch, epochs and window must be positive, got {}, {}, {:?}",
                config.minibatch, config.epochs, config.window
            )));
        }
        if spec.predict_mask.is_empty() {
            return Err(Error::InvalidConfig("SE: empty predict mask".into()));
        }
        let net = ConvNet::new(&config.net, spec.obs_dim, &mut stream(seed, STREAM_NET))?;
        let adam = Adam::new(config.adam, net.num_params());
        let loss_mask = LossMask::new(spec.obs_dim, &spec.predict_mask)?;
        Ok(Self { spec: spec.clone(), config, net, adam, loss_mask, source, scratch: None, last_loss: 0.0 })
    }

    /// The network.
    pub fn net(&self) -> &ConvNet<f32> {
        &self.net
    }

    /// The configuration.
    pub fn config(&self) -> &SeConfig {
        &self.config
    }

    /// Mean loss of the last `train` call.
    pub fn last_loss(&self) -> f32 {
        self.last_loss
    }

    fn ensure_scratch(&mut self, rows: usize) {
        if self.scratch.as_ref().is_some_and(|s| s.order.capacity() >= rows) {
            return;
        }
        let mb = self.config.minibatch;
        let input = self.net.input_len();
        self.scratch = Some(Scratch {
            frame: vec![0; input],
            x: vec![0.0; mb * input],
            target: vec![0.0; mb * self.spec.obs_dim],
            order: Vec::with_capacity(rows.max(mb)),
            work: ConvWork::new(&self.net, mb),
            conv_grads: vec![0.0; self.net.conv_params().len()],
            head_grads: vec![0.0; self.net.head().num_params()],
        });
    }

    /// Renders the children of samples `idx(0..rows)` into the input batch, fills their targets
    /// and runs the network.
    fn prepare(&mut self, s: &mut Scratch, samples: &Samples<'_>, rows: usize, idx: impl Fn(usize) -> usize) {
        let input = self.net.input_len();
        let d = self.spec.obs_dim;
        for r in 0..rows {
            let child = samples.child(idx(r));
            self.source.render(child, &mut s.frame);
            for (x, &p) in s.x[r * input..(r + 1) * input].iter_mut().zip(&s.frame) {
                *x = p as f32 * (1.0 / 255.0);
            }
            let t = &mut s.target[r * d..(r + 1) * d];
            for &slot in &self.spec.predict_mask {
                t[slot] = child[slot];
            }
        }
        self.net.forward(&s.x[..rows * input], rows, &mut s.work);
    }

    fn weights(&self) -> TensorWriter {
        let mut w = TensorWriter::new("se");
        w.meta("obs_dim", self.spec.obs_dim.to_string());
        w.meta("action_dim", self.spec.action_dim.to_string());
        w.meta("input", self.config.net.input.map(|v| v.to_string()).join(","));
        let convs: Vec<String> = self.config.net.convs.iter().map(|c| format!("{}x{}/{}", c.out_ch, c.kernel, c.stride)).collect();
        w.meta("convs", convs.join(","));
        w.index("predict_mask", &self.spec.predict_mask);
        for (l, s) in self.net.shapes().iter().enumerate() {
            let (wt, b) = self.net.layer(l);
            w.real(&format!("conv{l}.weight"), &[s.patch(), s.spec.out_ch], wt);
            w.real(&format!("conv{l}.bias"), &[s.spec.out_ch], b);
        }
        w.mlp("head.", self.net.head());
        w
    }

    /// The network `r` holds, checked against this module's shapes; `self` untouched.
    fn read_weights(&self, r: &TensorReader<'_>) -> Result<ConvNet<f32>, Error> {
        let mask = r.index("predict_mask", self.spec.predict_mask.len())?;
        if mask != self.spec.predict_mask {
            return Err(Error::Weights(format!("predict_mask {mask:?} in file, {:?} in this simulator", self.spec.predict_mask)));
        }
        let mut net = self.net.clone();
        for l in 0..net.shapes().len() {
            let s = net.shapes()[l];
            let (wt, b) = net.layer_mut(l);
            r.real(&format!("conv{l}.weight"), &[s.patch(), s.spec.out_ch], wt)?;
            r.real(&format!("conv{l}.bias"), &[s.spec.out_ch], b)?;
        }
        r.mlp("head.", net.head_mut())?;
        Ok(net)
    }
}

impl Curiosity for StateEstimation {
    fn name(&self) -> &str {
        "se"
    }

    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        debug_assert_eq!(spec, &self.spec, "curiosity built for another simulator");
        self.ensure_scratch(max_batch);
    }

    fn score(&mut self, samples: Samples<'_>, novelty: &mut [f32], _rng: &mut PlanRng) {
        let n = samples.len();
        if self.scratch.is_none() {
            self.ensure_scratch(n);
        }
        let mut s = self.scratch.take().expect("scratch reserved above");
        let (mb, d) = (self.config.minibatch, self.spec.obs_dim);
        let mut start = 0;
        while start < n {
            let rows = mb.min(n - start);
            self.prepare(&mut s, &samples, rows, |r| start + r);
            masked_mse(s.work.output(rows), &s.target[..rows * d], &self.loss_mask, rows, Some(&mut novelty[start..start + rows]), None);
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
        let (epochs, mb, d, input) = (self.config.epochs, self.config.minibatch, self.spec.obs_dim, self.net.input_len());
        let mut order = std::mem::take(&mut s.order);
        let loss = minibatch_epochs(&mut order, epochs, mb, rng, |idx| {
            let rows = idx.len();
            self.prepare(&mut s, &samples, rows, |r| idx[r] as usize);
            let (out, d_out) = s.work.output_and_grad(rows);
            let loss = masked_mse(out, &s.target[..rows * d], &self.loss_mask, rows, None, Some(d_out));
            self.net.backward(&s.x[..rows * input], rows, &mut s.work, &mut s.conv_grads, &mut s.head_grads, false);
            let (conv, head) = self.net.params_mut();
            self.adam.step(&mut [(conv, &mut s.conv_grads[..]), (head, &mut s.head_grads[..])]);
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
        let r = TensorReader::new(bytes, "se")?;
        let net = self.read_weights(&r)?;
        let mut adam = self.adam.clone();
        r.adam("adam.", &mut adam)?;
        let mut last = [0.0f32];
        r.real("last_loss", &[1], &mut last)?;
        self.net = net;
        self.adam = adam;
        self.last_loss = last[0];
        Ok(())
    }
}

impl super::Nets for StateEstimation {
    fn save(&self, path: &Path) -> Result<(), Error> {
        self.weights().write(path)
    }

    fn load(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = super::io::read_weights_file(path)?;
        let r = TensorReader::new(&bytes, "se")?;
        self.net = self.read_weights(&r)?;
        self.adam.reset();
        Ok(())
    }
}
