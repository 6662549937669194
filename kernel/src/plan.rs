//! What a `solve` call hands back: the plan (root-to-goal macro-actions, re-simulated) or the
//! reason the search stopped without one.

use crate::sim::Simulator;
use crate::termination::StopReason;
use crate::tree::NodeId;
use std::fmt;

/// One macro-action of a plan.
pub struct PlanStep<S: Simulator> {
    /// The tree node this step reaches (`None` for the goal child, which is not inserted).
    pub node: Option<NodeId>,
    /// The policy's raw action.
    pub raw_action: Vec<f32>,
    /// The decoded macro-action.
    pub macro_action: S::MacroAction,
    /// The expansion seed.
    pub seed: u64,
    /// The state reached.
    pub state: S::State,
    /// Its observation.
    pub obs: Vec<f32>,
}

impl<S: Simulator> Clone for PlanStep<S> {
    fn clone(&self) -> Self {
        Self {
            node: self.node,
            raw_action: self.raw_action.clone(),
            macro_action: self.macro_action.clone(),
            seed: self.seed,
            state: self.state.clone(),
            obs: self.obs.clone(),
        }
    }
}

/// A root-to-goal sequence of macro-actions, re-simulated from the root before it is reported.
pub struct Plan<S: Simulator> {
    /// Observation of the start state.
    pub start_obs: Vec<f32>,
    /// The macro-actions in order; the last reaches the goal.
    pub steps: Vec<PlanStep<S>>,
    /// Samples spent when the goal was reached (the paper's samples-to-goal).
    pub samples: u64,
}

impl<S: Simulator> Clone for Plan<S> {
    fn clone(&self) -> Self {
        Self { start_obs: self.start_obs.clone(), steps: self.steps.clone(), samples: self.samples }
    }
}

impl<S: Simulator> fmt::Debug for Plan<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Plan")
            .field("samples", &self.samples)
            .field("macro_actions", &self.steps.iter().map(|s| &s.macro_action).collect::<Vec<_>>())
            .finish()
    }
}

/// How a `solve` call ended. Running out of budget is a status, not an error.
pub enum Status<S: Simulator> {
    /// A goal was reached; the plan has been re-simulated from the root.
    Solved(Plan<S>),
    /// A budget ran out (samples, wall time, nodes).
    Exhausted(StopReason),
    /// The external stop flag was raised.
    Aborted,
}

impl<S: Simulator> Status<S> {
    /// The status of a search that `reason` stopped: aborted for an external stop, exhausted
    /// otherwise.
    pub(crate) fn stopped(reason: StopReason) -> Self {
        match reason {
            StopReason::External => Status::Aborted,
            r => Status::Exhausted(r),
        }
    }

    /// The status as run records write it: `solved`, `aborted`, or `budget:` and the
    /// [`crate::StopReason::name`] of what ran out (`budget:samples`, `budget:wall-time`, …).
    pub fn label(&self) -> String {
        match self {
            Status::Solved(_) => "solved".into(),
            Status::Exhausted(r) => format!("budget:{}", r.name()),
            Status::Aborted => "aborted".into(),
        }
    }

    /// Whether a plan was found.
    pub fn is_solved(&self) -> bool {
        matches!(self, Status::Solved(_))
    }
}

impl<S: Simulator> fmt::Debug for Status<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Solved(p) => f.debug_tuple("Solved").field(p).finish(),
            Status::Exhausted(r) => f.debug_tuple("Exhausted").field(r).finish(),
            Status::Aborted => f.write_str("Aborted"),
        }
    }
}
