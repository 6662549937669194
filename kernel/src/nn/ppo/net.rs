//! The actor-critic networks and their fused loss and backward pass, generic over the scalar so
//! gradient checks can run them in f64.

use super::{Algo, LossConfig, PolicyConfig};
use crate::error::Error;
use crate::nn::adam::{Adam, AdamConfig};
use crate::nn::gaussian;
use crate::nn::mlp::{Init, Mlp, MlpWork};
use crate::nn::real::Real;
use crate::rng::PlanRng;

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
    pub(super) aw: MlpWork<T>,
    pub(super) cw: MlpWork<T>,
    pub(super) inv_std: Vec<T>,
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
            crate::nn::simd::run(|| {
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
