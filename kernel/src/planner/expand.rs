//! One sample's expansion — decode, expand, observe, goal-check — and how it is counted, shared
//! by the planner's own thread, the worker pool and the baselines, so all produce the same rows
//! and the same counts.

use crate::observer::SampleOutcome;
use crate::progress::Progress;
use crate::sim::{Infeasible, Outcome, Simulator};

/// Samples a worker takes at a time, and how many run between two termination checks.
pub(crate) const CHUNK: usize = 4;

/// The result of one expansion, as workers hand it back.
pub(crate) struct Expanded<St> {
    pub(crate) child: Option<St>,
    pub(crate) infeasible: Option<Infeasible>,
    pub(crate) goal: bool,
}

impl<St> Expanded<St> {
    /// What the observer is told about this sample.
    pub(crate) fn outcome(&self) -> SampleOutcome {
        match self.infeasible {
            None if self.goal => SampleOutcome::Goal,
            None => SampleOutcome::Feasible,
            Some(why) => SampleOutcome::Infeasible(why),
        }
    }
}

/// Counts one sample (a macro-action attempt, feasible or not) into `progress`.
pub(crate) fn count(progress: &mut Progress, outcome: SampleOutcome) {
    progress.samples += 1;
    match outcome {
        SampleOutcome::Infeasible(why) => progress.infeasible.add(why),
        SampleOutcome::Feasible | SampleOutcome::Goal => progress.feasible += 1,
    }
}

/// Decodes, expands, observes and goal-checks one sample. Non-finite raw actions and non-finite
/// child observations are infeasible outcomes, never panics.
pub(crate) fn expand_one<S: Simulator>(sim: &mut S, state: &S::State, raw: &[f32], seed: u64, obs: &mut [f32]) -> Expanded<S::State> {
    let outcome = if raw.iter().all(|v| v.is_finite()) {
        match sim.decode(state, raw) {
            Some(m) => sim.expand(state, &m, seed),
            None => Outcome::Infeasible(Infeasible::BadAction),
        }
    } else {
        Outcome::Infeasible(Infeasible::BadAction)
    };
    match outcome {
        Outcome::Child(child) => {
            sim.observe(&child, obs);
            if obs.iter().any(|v| !v.is_finite()) {
                sim.observe(state, obs);
                return Expanded { child: None, infeasible: Some(Infeasible::PhysicsBlowUp), goal: false };
            }
            let goal = sim.is_goal(&child);
            Expanded { child: Some(child), infeasible: None, goal }
        }
        Outcome::Infeasible(why) => {
            sim.observe(state, obs);
            Expanded { child: None, infeasible: Some(why), goal: false }
        }
    }
}
