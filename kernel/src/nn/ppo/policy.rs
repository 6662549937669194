//! [`ActorCriticPolicy`]: the actor-critic behind the kernel's [`Policy`] trait — acting on a
//! batch, the rollout of one-step transitions, and the PPO/A2C update.

use super::{ActorCritic, Algo, PolicyConfig, UpdateStats};
use crate::error::Error;
use crate::nn::Mlp;
use crate::nn::gaussian;
use crate::nn::io::{TensorReader, TensorWriter};
use crate::policy::{Feedback, Policy};
use crate::rng::{PlanRng, below, stream};
use crate::sim::SimSpec;
use std::path::Path;

/// The rollout of transitions since the last update, plus the rows of the pending `act`.
#[derive(Debug, Clone, Default)]
struct Rollout {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    u: Vec<f32>,
    log_prob: Vec<f32>,
    reward: Vec<f32>,
    feasible: Vec<bool>,
    value: Vec<f32>,
    next_value: Vec<f32>,
    ret: Vec<f32>,
    adv: Vec<f32>,
    order: Vec<u32>,
    len: usize,
    pending: usize,
    cap: usize,
}

/// Gathered minibatch buffers.
#[derive(Debug, Clone, Default)]
struct Minibatch {
    obs: Vec<f32>,
    u: Vec<f32>,
    old_log_prob: Vec<f32>,
    adv: Vec<f32>,
    ret: Vec<f32>,
}

/// A PPO or A2C actor-critic behind [`Policy`].
#[derive(Debug, Clone)]
pub struct ActorCriticPolicy {
    spec: SimSpec,
    config: PolicyConfig,
    ac: ActorCritic<f32>,
    std: Vec<f32>,
    inv_std: Vec<f32>,
    log_norm: f32,
    log_scale: f32,
    rollout: Rollout,
    mb: Minibatch,
    stats: UpdateStats,
}

const STREAM_POLICY_INIT: u64 = 0x4e4e_0010;

/// Actor, critic and log-std, the networks a weights file holds.
type Weights = (Mlp<f32>, Mlp<f32>, Vec<f32>);

impl ActorCriticPolicy {
    /// A fresh policy for `spec`, initial weights drawn from `seed`.
    pub fn new(spec: &SimSpec, config: PolicyConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        if spec.obs_dim == 0 || spec.action_dim == 0 {
            return Err(Error::InvalidConfig("policy needs non-empty observations and actions".into()));
        }
        let mut rng = stream(seed, STREAM_POLICY_INIT);
        let ac = ActorCritic::new(spec.obs_dim, spec.action_dim, &config, config.minibatch, &mut rng)?;
        let mut p = Self {
            spec: spec.clone(),
            log_scale: (config.action_scale as f32).ln(),
            config,
            std: Vec::new(),
            inv_std: vec![0.0; spec.action_dim],
            log_norm: 0.0,
            ac,
            rollout: Rollout::default(),
            mb: Minibatch::default(),
            stats: UpdateStats::default(),
        };
        p.refresh_std();
        p.size_rollout(p.config.minibatch);
        Ok(p)
    }

    /// The configuration.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// The networks.
    pub fn networks(&self) -> &ActorCritic<f32> {
        &self.ac
    }

    /// Losses and reward of the last update.
    pub fn stats(&self) -> UpdateStats {
        self.stats
    }

    fn refresh_std(&mut self) {
        self.std.clear();
        self.std.extend(self.ac.log_std.iter().map(|l| l.exp()));
        self.log_norm = gaussian::prepare(&self.ac.log_std, &mut self.inv_std);
    }

    fn size_rollout(&mut self, max_batch: usize) {
        let cap = self.config.rollout + max_batch.max(1);
        if self.rollout.cap >= cap {
            return;
        }
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.rollout;
        r.obs.resize(cap * d, 0.0);
        r.next_obs.resize(cap * d, 0.0);
        r.u.resize(cap * a, 0.0);
        for v in [&mut r.log_prob, &mut r.reward, &mut r.value, &mut r.next_value, &mut r.ret, &mut r.adv] {
            v.resize(cap, 0.0);
        }
        r.feasible.resize(cap, false);
        r.order = (0..self.config.rollout as u32).collect();
        r.cap = cap;
        let mb = self.config.minibatch;
        self.mb =
            Minibatch { obs: vec![0.0; mb * d], u: vec![0.0; mb * a], old_log_prob: vec![0.0; mb], adv: vec![0.0; mb], ret: vec![0.0; mb] };
    }

    fn gather(&mut self, idx: impl Fn(usize) -> usize, rows: usize) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &self.rollout;
        for k in 0..rows {
            let i = idx(k);
            self.mb.obs[k * d..(k + 1) * d].copy_from_slice(&r.obs[i * d..(i + 1) * d]);
            self.mb.u[k * a..(k + 1) * a].copy_from_slice(&r.u[i * a..(i + 1) * a]);
            self.mb.old_log_prob[k] = r.log_prob[i];
            self.mb.adv[k] = r.adv[i];
            self.mb.ret[k] = r.ret[i];
        }
    }

    fn update(&mut self, rng: &mut PlanRng) {
        let n = self.config.rollout;
        let d = self.spec.obs_dim;
        let mb = self.config.minibatch;
        // Values with the critic as it is now (it has not changed since these rows were acted on,
        // except for rows carried over from the previous rollout).
        let mut start = 0;
        while start < n {
            let rows = mb.min(n - start);
            self.ac.values(&self.rollout.obs[start * d..(start + rows) * d], rows, &mut self.rollout.value[start..start + rows]);
            self.ac.values(&self.rollout.next_obs[start * d..(start + rows) * d], rows, &mut self.rollout.next_value[start..start + rows]);
            start += rows;
        }
        let gamma = self.config.gamma as f32;
        let r = &mut self.rollout;
        let mut mean = 0.0f64;
        let mut reward = 0.0f64;
        for i in 0..n {
            r.ret[i] = if r.feasible[i] { r.reward[i] + gamma * r.next_value[i] } else { r.reward[i] };
            r.adv[i] = r.ret[i] - r.value[i];
            mean += r.adv[i] as f64;
            reward += r.reward[i] as f64;
        }
        mean /= n as f64;
        let var = r.adv[..n].iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
        let inv = 1.0 / (var.sqrt() + 1e-5);
        for a in &mut r.adv[..n] {
            *a = ((*a as f64 - mean) * inv) as f32;
        }
        let cfg = self.config.loss();
        let (mut pl, mut vl, mut steps) = (0.0f64, 0.0f64, 0usize);
        match self.config.algo {
            Algo::Ppo => {
                for _ in 0..self.config.epochs {
                    let order = &mut self.rollout.order;
                    for i in (1..n).rev() {
                        order.swap(i, below(rng, i + 1));
                    }
                    let mut start = 0;
                    while start < n {
                        let rows = mb.min(n - start);
                        let order = std::mem::take(&mut self.rollout.order);
                        self.gather(|k| order[start + k] as usize, rows);
                        self.rollout.order = order;
                        self.ac.zero_grad();
                        let m = &self.mb;
                        let (_, p, v) =
                            self.ac.accumulate_loss(cfg, &m.obs, &m.u, &m.old_log_prob, &m.adv, &m.ret, rows, 1.0 / rows as f32);
                        self.ac.step();
                        pl += p as f64;
                        vl += v as f64;
                        steps += 1;
                        start += rows;
                    }
                }
            }
            Algo::A2c => {
                self.ac.zero_grad();
                let mut start = 0;
                while start < n {
                    let rows = mb.min(n - start);
                    self.gather(|k| start + k, rows);
                    let m = &self.mb;
                    let (_, p, v) = self.ac.accumulate_loss(cfg, &m.obs, &m.u, &m.old_log_prob, &m.adv, &m.ret, rows, 1.0 / n as f32);
                    pl += p as f64;
                    vl += v as f64;
                    start += rows;
                }
                self.ac.step();
                steps = 1;
            }
        }
        self.refresh_std();
        self.stats = UpdateStats {
            action_loss: pl / steps as f64,
            value_loss: vl / steps as f64,
            mean_reward: reward / n as f64,
            updates: self.stats.updates + 1,
        };
    }

    fn shift_remainder(&mut self) {
        let n = self.config.rollout;
        let extra = self.rollout.len - n;
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.rollout;
        r.obs.copy_within(n * d..(n + extra) * d, 0);
        r.next_obs.copy_within(n * d..(n + extra) * d, 0);
        r.u.copy_within(n * a..(n + extra) * a, 0);
        r.log_prob.copy_within(n..n + extra, 0);
        r.reward.copy_within(n..n + extra, 0);
        r.feasible.copy_within(n..n + extra, 0);
        r.len = extra;
    }

    fn save_impl(&self, path: &Path) -> Result<(), Error> {
        self.weights().write(path)
    }

    /// The networks as a weights file holds them.
    fn weights(&self) -> TensorWriter {
        let mut w = TensorWriter::new(self.config.algo.name());
        w.meta("obs_dim", self.spec.obs_dim.to_string());
        w.meta("action_dim", self.spec.action_dim.to_string());
        w.mlp("actor.", &self.ac.actor);
        w.mlp("critic.", &self.ac.critic);
        w.real("log_std", &[self.spec.action_dim], &self.ac.log_std);
        w
    }

    /// The networks of [`Self::weights`] read from `r` into copies, so that a file that fails
    /// half-way leaves the policy as it was.
    fn read_weights(&self, r: &TensorReader<'_>) -> Result<Weights, Error> {
        let (mut actor, mut critic, mut log_std) = (self.ac.actor.clone(), self.ac.critic.clone(), self.ac.log_std.clone());
        r.mlp("actor.", &mut actor)?;
        r.mlp("critic.", &mut critic)?;
        r.real("log_std", &[self.spec.action_dim], &mut log_std)?;
        Ok((actor, critic, log_std))
    }

    /// The checkpoint of [`Policy::save_state`]: the weights, Adam, the rollout rows gathered
    /// since the last update and its shuffling order (which every update permutes further), and
    /// the update counters.
    fn state_bytes(&self) -> Result<Vec<u8>, Error> {
        let mut w = self.weights();
        w.adam("adam.", &self.ac.adam);
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &self.rollout;
        let n = r.len;
        w.meta("rollout.len", n.to_string());
        w.real("rollout.obs", &[n * d], &r.obs[..n * d]);
        w.real("rollout.next_obs", &[n * d], &r.next_obs[..n * d]);
        w.real("rollout.u", &[n * a], &r.u[..n * a]);
        w.real("rollout.log_prob", &[n], &r.log_prob[..n]);
        w.real("rollout.reward", &[n], &r.reward[..n]);
        w.index("rollout.feasible", &r.feasible[..n].iter().map(|&f| f as usize).collect::<Vec<_>>());
        w.index("rollout.order", &r.order.iter().map(|&o| o as usize).collect::<Vec<_>>());
        w.meta("stats.updates", self.stats.updates.to_string());
        w.real("stats", &[3], &[self.stats.action_loss, self.stats.value_loss, self.stats.mean_reward]);
        w.to_bytes()
    }

    fn load_state_bytes(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let r = TensorReader::new(bytes, self.config.algo.name())?;
        let (actor, critic, log_std) = self.read_weights(&r)?;
        let mut adam = self.ac.adam.clone();
        r.adam("adam.", &mut adam)?;
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let n: usize = r.meta_parse("rollout.len")?;
        if n > self.rollout.cap {
            return Err(Error::Weights(format!("rollout of {n} rows, the policy holds {}", self.rollout.cap)));
        }
        let mut rollout = self.rollout.clone();
        r.real("rollout.obs", &[n * d], &mut rollout.obs[..n * d])?;
        r.real("rollout.next_obs", &[n * d], &mut rollout.next_obs[..n * d])?;
        r.real("rollout.u", &[n * a], &mut rollout.u[..n * a])?;
        r.real("rollout.log_prob", &[n], &mut rollout.log_prob[..n])?;
        r.real("rollout.reward", &[n], &mut rollout.reward[..n])?;
        for (dst, f) in rollout.feasible.iter_mut().zip(r.index("rollout.feasible", n)?) {
            *dst = match f {
                0 => false,
                1 => true,
                _ => return Err(Error::Weights("rollout.feasible holds a value that is not 0 or 1".into())),
            };
        }
        let order = r.index("rollout.order", rollout.order.len())?;
        let mut sorted = order.clone();
        sorted.sort_unstable();
        if sorted.iter().enumerate().any(|(i, &o)| i != o) {
            return Err(Error::Weights("rollout.order is not a permutation".into()));
        }
        rollout.order = order.into_iter().map(|o| o as u32).collect();
        rollout.len = n;
        rollout.pending = 0;
        let mut stats = [0.0f64; 3];
        r.real("stats", &[3], &mut stats)?;
        let updates = r.meta_parse("stats.updates")?;
        self.ac.actor = actor;
        self.ac.critic = critic;
        self.ac.log_std = log_std;
        self.ac.adam = adam;
        self.rollout = rollout;
        self.stats = UpdateStats { action_loss: stats[0], value_loss: stats[1], mean_reward: stats[2], updates };
        self.refresh_std();
        Ok(())
    }

    fn load_impl(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = crate::nn::io::read_weights_file(path)?;
        let r = TensorReader::new(&bytes, self.config.algo.name())?;
        let (actor, critic, log_std) = self.read_weights(&r)?;
        self.ac.actor = actor;
        self.ac.critic = critic;
        self.ac.log_std = log_std;
        self.ac.adam.reset();
        self.rollout.len = 0;
        self.rollout.pending = 0;
        self.refresh_std();
        Ok(())
    }
}

impl Policy for ActorCriticPolicy {
    fn name(&self) -> &str {
        self.config.algo.name()
    }

    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        debug_assert_eq!(spec, &self.spec, "policy built for another simulator");
        self.size_rollout(max_batch);
    }

    fn act(&mut self, obs: &[f32], actions: &mut [f32], rng: &mut PlanRng) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let rows = (obs.len() / d).min(actions.len() / a);
        let cap = self.rollout.cap;
        let scale = self.config.action_scale as f32;
        let correction = a as f32 * self.log_scale;
        let chunk = self.ac.rows();
        let mut stored = 0;
        let mut start = 0;
        while start < rows {
            let n = chunk.min(rows - start);
            let mu = self.ac.actor.forward(&obs[start * d..(start + n) * d], n, &mut self.ac.aw);
            for k in 0..n {
                let row = start + k;
                let mu_k = &mu[k * a..(k + 1) * a];
                let act = &mut actions[row * a..(row + 1) * a];
                let slot = self.rollout.len + stored;
                if slot < cap {
                    let u = &mut self.rollout.u[slot * a..(slot + 1) * a];
                    gaussian::sample(mu_k, &self.std, rng, u);
                    self.rollout.log_prob[slot] = gaussian::log_prob_with(mu_k, u, &self.inv_std, self.log_norm) - correction;
                    self.rollout.obs[slot * d..(slot + 1) * d].copy_from_slice(&obs[row * d..(row + 1) * d]);
                    for (o, &x) in act.iter_mut().zip(u.iter()) {
                        *o = scale * x;
                    }
                    stored += 1;
                } else {
                    // More rows than reserved: act, but these rows are not learned from.
                    gaussian::sample(mu_k, &self.std, rng, act);
                    act.iter_mut().for_each(|x| *x *= scale);
                }
            }
            start += n;
        }
        self.rollout.pending = stored;
    }

    fn feedback(&mut self, feedback: Feedback<'_>, rng: &mut PlanRng) {
        let d = self.spec.obs_dim;
        let n = self.rollout.pending.min(feedback.rewards.len()).min(feedback.feasible.len());
        let base = self.rollout.len;
        for k in 0..n {
            let i = base + k;
            self.rollout.reward[i] = feedback.rewards[k];
            self.rollout.feasible[i] = feedback.feasible[k];
            self.rollout.next_obs[i * d..(i + 1) * d].copy_from_slice(&feedback.next_obs[k * d..(k + 1) * d]);
        }
        self.rollout.pending = 0;
        self.rollout.len += n;
        if self.rollout.len >= self.config.rollout {
            self.update(rng);
            self.shift_remainder();
        }
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        out.extend_from_slice(&self.state_bytes()?);
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.load_state_bytes(bytes)
    }
}

impl crate::nn::Nets for ActorCriticPolicy {
    fn save(&self, path: &Path) -> Result<(), Error> {
        self.save_impl(path)
    }

    fn load(&mut self, path: &Path) -> Result<(), Error> {
        self.load_impl(path)
    }
}
