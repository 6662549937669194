//! The action-selection networks (the paper's π, V): a Gaussian actor and a critic trained by PPO
//! or A2C on one-step transitions parent → child, with the reward the planner feeds back (the
//! child's novelty in the paper profile).

use super::act::Activation;
use super::adam::{Adam, AdamConfig};
use super::gaussian;
use super::io::{TensorReader, TensorWriter};
use super::mlp::{Init, Mlp, MlpConfig, MlpWork};
use super::real::Real;
use crate::error::Error;
use crate::policy::{Feedback, Policy};
use crate::rng::{PlanRng, below, stream};
use crate::sim::SimSpec;
use std::path::Path;

/// Which policy-gradient update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algo {
    /// Clipped-surrogate PPO, `epochs` passes of shuffled minibatches per rollout.
    Ppo,
    /// Advantage actor-critic: one gradient step per rollout (gradients accumulated over it).
    A2c,
}

impl Algo {
    /// `ppo` or `a2c`.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ppo => "ppo",
            Algo::A2c => "a2c",
        }
    }
}

/// Hyperparameters of the actor-critic and its update.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyConfig {
    /// PPO or A2C.
    pub algo: Algo,
    /// Hidden layers of both the actor and the critic trunk.
    pub hidden: MlpConfig,
    /// Orthogonal-init gain of the actor's output layer (ikostrikov: 0.01; 1 in the CSP code).
    pub actor_head_gain: f64,
    /// Discount of the one-step return `r + γ V(child)`.
    pub gamma: f64,
    /// Optimizer settings (Adam for PPO, RMSprop for A2C: see [`AdamConfig::rmsprop`]),
    /// including the gradient-norm clip.
    pub adam: AdamConfig,
    /// PPO epochs per rollout (ignored by A2C).
    pub epochs: usize,
    /// Minibatch size.
    pub minibatch: usize,
    /// Transitions per update.
    pub rollout: usize,
    /// PPO ratio clip ε.
    pub clip_param: f64,
    /// Weight of the value loss `0.5 · mean (return − V)²`.
    pub value_coef: f64,
    /// Weight of the entropy bonus.
    pub entropy_coef: f64,
    /// Raw action = `action_scale ·` Gaussian sample; log-probabilities are of the scaled
    /// distribution (the released code's 0.25 `ACTMULT`, without its inconsistency B5).
    pub action_scale: f64,
}

impl PolicyConfig {
    /// The paper's appendix: 64-64 tanh actor and critic, clip 0.2, γ 0.9, lr 7e-4, 4 epochs,
    /// minibatch 128, 1024 samples per update, value coefficient 0.5, entropy 0, gradient clip
    /// 0.5, actor head gain 0.01, raw action = the Gaussian sample. The optimizer is the one the
    /// released (ikostrikov) code pairs with each algorithm: Adam (ε 1e-5) for PPO, RMSprop
    /// (α 0.99, ε 1e-5) for A2C.
    pub fn paper(algo: Algo) -> Self {
        Self {
            algo,
            hidden: MlpConfig::new(&[64, 64], Activation::Tanh),
            actor_head_gain: 0.01,
            gamma: 0.9,
            adam: match algo {
                Algo::Ppo => AdamConfig { eps: 1e-5, max_grad_norm: Some(0.5), ..AdamConfig::with_lr(7e-4) },
                Algo::A2c => AdamConfig::rmsprop(7e-4, 0.99, 1e-5, Some(0.5)),
            },
            epochs: 4,
            minibatch: 128,
            rollout: 1024,
            clip_param: 0.2,
            value_coef: 0.5,
            entropy_coef: 0.0,
            action_scale: 1.0,
        }
    }

    /// The paper's settings with the released code's action scaling (0.25) and actor head gain 1.
    /// The released `plan.py` learning values (lr 1e-5, 5 rollout steps) cannot run inside CSP
    /// (its bug B3), so they are not reproduced.
    pub fn reference(algo: Algo) -> Self {
        Self { actor_head_gain: 1.0, action_scale: 0.25, ..Self::paper(algo) }
    }

    /// The part of the configuration the loss reads.
    pub fn loss(&self) -> LossConfig {
        LossConfig { algo: self.algo, clip_param: self.clip_param, value_coef: self.value_coef, entropy_coef: self.entropy_coef }
    }

    fn validate(&self) -> Result<(), Error> {
        if self.minibatch == 0
            || self.rollout == 0
            || self.epochs == 0
            || !(self.adam.lr > 0.0)
            || !(self.action_scale > 0.0)
            || !(0.0..=1.0).contains(&self.gamma)
            || !(self.clip_param > 0.0)
        {
            return Err(Error::InvalidConfig(format!("policy configuration out of range: {self:?}")));
        }
        Ok(())
    }
}

/// The loss's hyperparameters (see [`ActorCritic::accumulate_loss`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossConfig {
    /// PPO or A2C.
    pub algo: Algo,
    /// PPO ratio clip ε.
    pub clip_param: f64,
    /// Weight of the value loss.
    pub value_coef: f64,
    /// Weight of the entropy bonus.
    pub entropy_coef: f64,
}

/// Losses of one update (means over its minibatch steps).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    /// Policy (surrogate) loss.
    pub action_loss: f64,
    /// Value loss `0.5 · mean (return − V)²` (before the coefficient).
    pub value_loss: f64,
    /// Mean reward of the rollout.
    pub mean_reward: f64,
    /// Updates so far.
    pub updates: u64,
}

/// Actor, critic, log-std, their gradients, Adam state and workspaces, generic over the scalar so
/// gradient tests can run it in f64.
#[derive(Debug, Clone)]
pub struct ActorCritic<T: Real = f32> {
    /// Mean of the action distribution.
    pub actor: Mlp<T>,
    /// State value.
    pub critic: Mlp<T>,
    /// Learned log standard deviation, one per action component.
    pub log_std: Vec<T>,
    /// Optimiser over (actor, critic, log-std).
    pub adam: Adam<T>,
    /// Gradient of the actor's parameters.
    pub g_actor: Vec<T>,
    /// Gradient of the critic's parameters.
    pub g_critic: Vec<T>,
    /// Gradient of the log-std.
    pub g_log_std: Vec<T>,
    aw: MlpWork<T>,
    cw: MlpWork<T>,
    inv_std: Vec<T>,
}

impl<T: Real> ActorCritic<T> {
    /// Fresh networks (orthogonal init, zero biases, log-std 0) with workspaces of `rows` rows.
    pub fn new(obs_dim: usize, action_dim: usize, config: &PolicyConfig, rows: usize, rng: &mut PlanRng) -> Result<Self, Error> {
        let g = std::f64::consts::SQRT_2;
        let actor =
            Mlp::new(obs_dim, &config.hidden, action_dim, Init::Orthogonal { hidden_gain: g, out_gain: config.actor_head_gain }, rng)?;
        let critic = Mlp::new(obs_dim, &config.hidden, 1, Init::Orthogonal { hidden_gain: g, out_gain: 1.0 }, rng)?;
        Ok(Self::from_parts(actor, critic, vec![T::ZERO; action_dim], config.adam, rows))
    }

    /// Assembles an actor-critic from networks (for tests and loading).
    pub fn from_parts(actor: Mlp<T>, critic: Mlp<T>, log_std: Vec<T>, adam: AdamConfig, rows: usize) -> Self {
        let n = actor.num_params() + critic.num_params() + log_std.len();
        Self {
            aw: MlpWork::new(&actor, rows),
            cw: MlpWork::new(&critic, rows),
            g_actor: vec![T::ZERO; actor.num_params()],
            g_critic: vec![T::ZERO; critic.num_params()],
            g_log_std: vec![T::ZERO; log_std.len()],
            adam: Adam::new(adam, n),
            inv_std: vec![T::ZERO; log_std.len()],
            actor,
            critic,
            log_std,
        }
    }

    /// Largest batch the workspaces hold.
    pub fn rows(&self) -> usize {
        self.aw.rows()
    }

    /// Zeroes the gradients.
    pub fn zero_grad(&mut self) {
        self.g_actor.fill(T::ZERO);
        self.g_critic.fill(T::ZERO);
        self.g_log_std.fill(T::ZERO);
    }

    /// Critic values of `rows` observations into `out`.
    pub fn values(&mut self, obs: &[T], rows: usize, out: &mut [T]) {
        let v = self.critic.forward(obs, rows, &mut self.cw);
        out[..rows].copy_from_slice(v);
    }

    /// Actor means of `rows` observations.
    pub fn means(&mut self, obs: &[T], rows: usize) -> &[T] {
        self.actor.forward(obs, rows, &mut self.aw)
    }

    /// Adds the gradient of this chunk's share of the loss to the gradients and returns it:
    /// `weight · Σ_rows [policy term + value_coef · 0.5 (ret − V)²] − entropy_coef · weight · rows · H`,
    /// the policy term being `−min(ρA, clip(ρ, 1±ε)A)` (PPO) or `−A log π` (A2C), with
    /// ρ = exp(log π − old_log_prob). `weight` = 1/(rows of the whole batch). `u` are the
    /// unscaled Gaussian samples. Returns (total, policy part, value part before its coefficient).
    #[allow(clippy::too_many_arguments)]
    pub fn accumulate_loss(
        &mut self,
        config: LossConfig,
        obs: &[T],
        u: &[T],
        old_log_prob: &[T],
        adv: &[T],
        ret: &[T],
        rows: usize,
        weight: T,
    ) -> (T, T, T) {
        let a = self.actor.output_dim();
        let clip = T::from_f64(config.clip_param);
        let (lo, hi) = (T::ONE - clip, T::ONE + clip);
        let vcoef = T::from_f64(config.value_coef);
        let half = T::from_f64(0.5);
        self.actor.forward(obs, rows, &mut self.aw);
        let log_norm = gaussian::prepare(&self.log_std, &mut self.inv_std);
        let mut policy = T::ZERO;
        {
            let (mu, d_mu) = self.aw.output_and_grad(rows);
            d_mu.fill(T::ZERO);
            let (inv_std, g_log_std) = (&self.inv_std, &mut self.g_log_std);
            super::simd::run(|| {
                for b in 0..rows {
                    let mu_b = &mu[b * a..(b + 1) * a];
                    let u_b = &u[b * a..(b + 1) * a];
                    let lp = gaussian::log_prob_with(mu_b, u_b, inv_std, log_norm);
                    let (term, g_lp) = match config.algo {
                        Algo::Ppo => {
                            let ratio = (lp - old_log_prob[b]).exp();
                            let s1 = ratio * adv[b];
                            let rc = ratio.max(lo).min(hi);
                            let s2 = rc * adv[b];
                            if s1 <= s2 {
                                (-s1, -adv[b] * ratio)
                            } else if ratio >= lo && ratio <= hi {
                                (-s2, -adv[b] * ratio)
                            } else {
                                (-s2, T::ZERO)
                            }
                        }
                        Algo::A2c => (-adv[b] * lp, -adv[b]),
                    };
                    policy += term;
                    gaussian::grad_log_prob_with(mu_b, u_b, inv_std, weight * g_lp, &mut d_mu[b * a..(b + 1) * a], g_log_std);
                }
            });
        }
        self.actor.backward(obs, rows, &mut self.aw, &mut self.g_actor, true);
        self.critic.forward(obs, rows, &mut self.cw);
        let mut value = T::ZERO;
        {
            let (v, d_v) = self.cw.output_and_grad(rows);
            for b in 0..rows {
                let e = v[b] - ret[b];
                value += half * e * e;
                d_v[b] = weight * vcoef * e;
            }
        }
        self.critic.backward(obs, rows, &mut self.cw, &mut self.g_critic, true);
        let ecoef = T::from_f64(config.entropy_coef);
        let ent = if config.entropy_coef != 0.0 {
            let share = weight * T::from_f64(rows as f64);
            for g in self.g_log_std.iter_mut() {
                *g -= ecoef * share;
            }
            ecoef * share * gaussian::entropy(&self.log_std)
        } else {
            T::ZERO
        };
        (weight * (policy + vcoef * value) - ent, weight * policy, weight * value)
    }

    /// One Adam step on the accumulated gradients (clipped to the configured global norm);
    /// returns the gradient norm before clipping.
    pub fn step(&mut self) -> f64 {
        self.adam.step(&mut [
            (self.actor.params_mut(), &mut self.g_actor[..]),
            (self.critic.params_mut(), &mut self.g_critic[..]),
            (&mut self.log_std[..], &mut self.g_log_std[..]),
        ])
    }
}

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
        let mut w = TensorWriter::new(self.config.algo.name());
        w.meta("obs_dim", self.spec.obs_dim.to_string());
        w.meta("action_dim", self.spec.action_dim.to_string());
        w.mlp("actor.", &self.ac.actor);
        w.mlp("critic.", &self.ac.critic);
        w.real("log_std", &[self.spec.action_dim], &self.ac.log_std);
        w.write(path)
    }

    fn load_impl(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
        let r = TensorReader::new(&bytes, self.config.algo.name())?;
        let mut actor = self.ac.actor.clone();
        let mut critic = self.ac.critic.clone();
        let mut log_std = self.ac.log_std.clone();
        r.mlp("actor.", &mut actor)?;
        r.mlp("critic.", &mut critic)?;
        r.real("log_std", &[self.spec.action_dim], &mut log_std)?;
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
}

impl super::Nets for ActorCriticPolicy {
    fn save(&self, path: &Path) -> Result<(), Error> {
        self.save_impl(path)
    }

    fn load(&mut self, path: &Path) -> Result<(), Error> {
        self.load_impl(path)
    }
}
