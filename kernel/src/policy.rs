//! Action selection: the [`Policy`] trait (the paper's actor-critic pi, V) and `random`, the
//! "No AC" ablation that draws raw actions uniformly in [-1, 1].

use crate::checkpoint::CheckpointError;
use crate::error::Error;
use crate::rng::{PlanRng, uniform_f32};
use crate::sim::SimSpec;

/// What the planner tells a policy about the rows of its most recent [`Policy::act`] call.
#[derive(Debug, Clone, Copy)]
pub struct Feedback<'a> {
    /// Observation length.
    pub obs_dim: usize,
    /// One reward per row: the child's novelty in the paper profile (0 when infeasible), the
    /// environment reward (−0.2 per step, +1 at the goal) in the reference profile.
    pub rewards: &'a [f32],
    /// `rows × obs_dim` observations reached (the parent's own row when infeasible).
    pub next_obs: &'a [f32],
    /// Whether each row was feasible. The actor-critic policies bootstrap a row's return from
    /// `next_obs` only where this is set, since an infeasible sample leads nowhere the planner
    /// goes on from; the environment baselines ([`crate::DrlAgent`]) set it on every row but the
    /// goal's, since there the episode goes on from wherever the step left the world.
    pub feasible: &'a [bool],
}

/// Maps observations of the nodes being expanded to raw action vectors, and learns from the
/// rewards of what they produced.
///
/// The planner calls [`Policy::reserve`] once, then per batch [`Policy::act`] followed by exactly
/// one [`Policy::feedback`] for the same rows, the batch that reaches the goal included. The one
/// exception is a batch a stop interrupts (see [`crate::Planner::solve`]): its `act` gets no
/// feedback, so an implementation must let the next `act` replace an unanswered one. After
/// `reserve`, neither may allocate.
///
/// As with [`crate::Curiosity`], the planner calls it from its own thread only (no `Clone`, no
/// `Sync`); `Send` lets a planner holding one, boxed ones included, move to another thread.
pub trait Policy: Send {
    /// Short name for logs and run files (`ppo`, `a2c`, `random`, …).
    fn name(&self) -> &str;

    /// Sizes every buffer for batches of up to `max_batch` rows of `spec`'s dimensions.
    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        let _ = (spec, max_batch);
    }

    /// Writes one raw action row (`action_dim` long) per observation row of `obs` into `actions`.
    fn act(&mut self, obs: &[f32], actions: &mut [f32], rng: &mut PlanRng);

    /// Rewards for the rows of the most recent `act` call, in the same order.
    fn feedback(&mut self, feedback: Feedback<'_>, rng: &mut PlanRng) {
        let _ = (feedback, rng);
    }

    /// Appends to `out` everything the policy's future actions and updates depend on (weights,
    /// optimiser moments and step counts, the rollout gathered so far), bit for bit, for a
    /// [`crate::Planner::checkpoint`], which is taken between batches: an `act` not answered
    /// yet is not part of it. The default refuses (see [`crate::Curiosity::save_state`]).
    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        let _ = out;
        Err(CheckpointError::Unsupported(format!("policy '{}' cannot be saved", self.name())).into())
    }

    /// Restores what [`Policy::save_state`] wrote, into a policy built as the saved one was; bad
    /// bytes are an error and leave the policy as it was. The default refuses.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let _ = bytes;
        Err(CheckpointError::Unsupported(format!("policy '{}' cannot be restored", self.name())).into())
    }
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        (**self).reserve(spec, max_batch)
    }
    fn act(&mut self, obs: &[f32], actions: &mut [f32], rng: &mut PlanRng) {
        (**self).act(obs, actions, rng)
    }
    fn feedback(&mut self, feedback: Feedback<'_>, rng: &mut PlanRng) {
        (**self).feedback(feedback, rng)
    }
    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        (**self).save_state(out)
    }
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        (**self).load_state(bytes)
    }
}

/// Uniform raw actions in `[-1, 1)` that ignore the observation (the released `RandomPolicy`).
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomPolicy;

impl RandomPolicy {
    /// The uniform policy.
    pub fn new() -> Self {
        Self
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> &str {
        "random"
    }

    fn act(&mut self, _obs: &[f32], actions: &mut [f32], rng: &mut PlanRng) {
        for a in actions {
            *a = uniform_f32(rng, -1.0, 1.0);
        }
    }

    fn save_state(&self, _out: &mut Vec<u8>) -> Result<(), Error> {
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        if bytes.is_empty() { Ok(()) } else { Err(CheckpointError::Corrupt("state bytes for the stateless 'random' policy".into()).into()) }
    }
}
