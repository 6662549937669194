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
