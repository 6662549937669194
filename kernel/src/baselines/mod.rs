//! The paper's comparison searches — RRT, vanilla PPO/A2C, PPO-RND and HER (§5 and the
//! supplement's "Baselines") — over the same [`Simulator`](crate::Simulator), macro-actions and sample
//! accounting as the planner, so that samples-to-goal compare like for like.
//!
//! Every baseline counts one sample per macro-action attempt, feasible or not, exactly as
//! [`crate::Planner`] does (the same expansion and counting code), honours a sample cap exactly
//! through [`Termination::sample_allowance`], stops at the first goal, re-simulates the plan
//! from the start state before reporting it, and draws every random choice from streams of the
//! master seed. They run on the calling thread: each sample depends on the one before (RRT's
//! nearest node, the agent's current state), so there is no batch to share out, and the result
//! cannot depend on a thread count.
//!
//! - [`Rrt`]: a tree over states grown towards random configurations
//!   ([`crate::SampleConfiguration`]) by uniformly random macro-actions.
//! - [`DrlAgent`]: an actor-critic [`crate::Policy`] acting in the environment without a tree,
//!   rewarded by the environment (−0.2 per step, +1 at the goal) and, for PPO-RND, by a
//!   curiosity module's novelty, reset to the start state with probability 10^-4 per step.
//! - [`Her`]: DDPG with hindsight experience replay over a [`crate::GoalConditioned`] world,
//!   rewarded −1/0 by whether the next state meets the (possibly relabelled) goal, episodic
//!   with a return to the start state every [`HerConfig::episode_len`] steps.

mod her;
mod rl;
mod rrt;

pub use her::{Her, HerConfig, REWARD_MET, REWARD_NOT_MET, Relabelled};
pub use rl::{DrlAgent, DrlConfig};
pub use rrt::{Rrt, RrtConfig};

use crate::progress::Progress;
use crate::termination::{StopReason, Termination};
use std::time::{Duration, Instant};

/// Most samples a baseline runs between two termination checks: a wall-time limit or a stop flag
/// is noticed within this many samples, while a sample cap stays exact (the allowance is never
/// more than what the cap leaves).
const CHECK_EVERY: u64 = 16;

/// The wall clock of one `solve` call, carried over [`Progress::elapsed`] as the planner does.
struct Clock {
    started: Instant,
    base: Duration,
}

impl Clock {
    fn start(progress: &Progress) -> Self {
        Self { started: Instant::now(), base: progress.elapsed }
    }

    fn stamp(&self, progress: &mut Progress) {
        progress.elapsed = self.base + self.started.elapsed();
    }

    /// How many samples may run before the next check, or why the search stops now.
    fn allowance<T: Termination>(&self, termination: &T, progress: &mut Progress) -> Result<u64, StopReason> {
        self.stamp(progress);
        if let Some(reason) = termination.check(progress) {
            return Err(reason);
        }
        Ok(termination.sample_allowance(progress).clamp(1, CHECK_EVERY))
    }
}

/// Counts one training round of `every` samples into `progress` and tells `observer`: a baseline
/// has no tree, so nodes, insertions and novelty are zero. Clears `infeasible` for the next round.
pub(crate) fn report_round<S: crate::Simulator, O: crate::Observer<S>>(
    progress: &mut Progress,
    infeasible: &mut crate::InfeasibleCounts,
    every: u64,
    loss: f32,
    buffered: usize,
    observer: &mut O,
) {
    let feasible = every - infeasible.total().min(every);
    progress.batches += 1;
    progress.train_loss = loss;
    progress.feasible_fraction = feasible as f32 / every as f32;
    observer.batch_trained(&crate::BatchReport {
        batch: progress.batches - 1,
        samples: progress.samples,
        nodes: 0,
        buffered,
        train_loss: loss,
        mean_novelty: 0.0,
        feasible_fraction: progress.feasible_fraction,
        inserted: 0,
        infeasible: *infeasible,
    });
    *infeasible = crate::InfeasibleCounts::default();
}

/// An episode's feasible steps so far (raw actions, seeds and child observations, row by row)
/// and the goal step just expanded, as the edges of a plan from the start state.
pub(crate) fn episode_edges(
    (obs_dim, action_dim): (usize, usize),
    raw: &[f32],
    seeds: &[u64],
    obs: &[f32],
    goal_step: (&[f32], u64, &[f32]),
) -> Vec<crate::replay::Edge> {
    let (d, a) = (obs_dim, action_dim);
    let mut edges: Vec<crate::replay::Edge> = (0..seeds.len())
        .map(|k| crate::replay::Edge {
            node: None,
            raw_action: raw[k * a..(k + 1) * a].to_vec(),
            seed: seeds[k],
            obs: obs[k * d..(k + 1) * d].to_vec(),
        })
        .collect();
    let (raw_action, seed, child) = goal_step;
    edges.push(crate::replay::Edge { node: None, raw_action: raw_action.to_vec(), seed, obs: child.to_vec() });
    edges
}
