//! The action-selection networks (the paper's π, V): a Gaussian actor and a critic trained by PPO
//! or A2C on one-step transitions parent → child, with the reward the planner feeds back (the
//! child's novelty in the paper profile).

mod net;
mod policy;

pub use net::ActorCritic;
pub use policy::ActorCriticPolicy;

use super::act::Activation;
use super::adam::AdamConfig;
use super::mlp::MlpConfig;
use crate::error::Error;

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
