//! One sample's expansion — decode, expand, observe, goal-check — shared by the planner's own
//! thread and the worker pool, so both produce the same rows.

use crate::sim::{Infeasible, Outcome, Simulator};

/// Samples a worker takes at a time, and how many run between two termination checks.
pub(crate) const CHUNK: usize = 4;

/// The result of one expansion, as workers hand it back.
pub(crate) struct Expanded<St> {
    pub(super) child: Option<St>,
    pub(super) infeasible: Option<Infeasible>,
    pub(super) goal: bool,
}

/// Decodes, expands, observes and goal-checks one sample. Non-finite raw actions and non-finite
/// child observations are infeasible outcomes, never panics.
pub(crate) fn expand_one<S: Simulator>(sim: &mut S, state: &S::State, raw: &[f32], seed: u64, obs: &mut [f32]) -> Expanded<S::State> {
    let outcome = if raw.iter().all(|v| v.is_finite()) {
        match sim.decode(raw) {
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
