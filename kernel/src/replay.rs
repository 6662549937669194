//! Re-simulates a recorded plan from its start state. One implementation serves the planner's
//! check of every plan it finds, `curio replay`, the adapters' replay helpers and the arm's
//! trajectory recorder, so they cannot disagree about what "the same plan" means.

use crate::sim::{Infeasible, Outcome, Simulator};

/// One macro-action of a saved plan, as a run folder stores it (`run.json`'s `plan`) and every
/// replay reads it back: the planner's [`crate::PlanStep`] without the live state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// The decoded macro-action as the simulator serialises it (checked against a fresh decode
    /// on replay; `null` when the simulator's macro-actions are not serialisable).
    pub macro_action: serde_json::Value,
    /// The policy's raw action.
    pub raw_action: Vec<f32>,
    /// The per-sample expansion seed (a string above 2^53: [`crate::json_u64`]).
    #[serde(with = "crate::json_u64")]
    pub seed: u64,
    /// Observation of the state reached; a replay must reach it bit for bit.
    pub state: Vec<f32>,
    /// What the expander found for this step, when it records anything (the arm's joint
    /// trajectories).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<serde_json::Value>,
}

impl StepRecord {
    /// The record of a planned step.
    pub fn of<S: Simulator>(step: &crate::PlanStep<S>) -> Self {
        Self {
            macro_action: serde_json::to_value(&step.macro_action).unwrap_or(serde_json::Value::Null),
            raw_action: step.raw_action.clone(),
            seed: step.seed,
            state: step.obs.clone(),
            motion: None,
        }
    }

    /// The view [`replay`] consumes, checking the recorded observation.
    pub fn recorded(&self) -> RecordedStep<'_> {
        RecordedStep {
            raw_action: &self.raw_action,
            seed: self.seed,
            obs: Some(&self.state),
            macro_action: (!self.macro_action.is_null()).then_some(&self.macro_action),
        }
    }
}

/// One recorded edge of a plan, borrowed: what [`replay`] reads (from a [`StepRecord`], or from
/// the planner's tree without copying).
#[derive(Debug, Clone, Copy)]
pub struct RecordedStep<'a> {
    /// The policy's raw action (`SimSpec::action_dim` values).
    pub raw_action: &'a [f32],
    /// The per-sample expansion seed.
    pub seed: u64,
    /// The observation recorded after the step; when given, the replayed one must match it bit
    /// for bit.
    pub obs: Option<&'a [f32]>,
    /// The macro-action recorded for the step, as the simulator serialises it; when given, the
    /// raw action must decode to it (a file written by another action codec is refused at the
    /// first step that decodes otherwise, before that step runs).
    pub macro_action: Option<&'a serde_json::Value>,
}

/// Why a recorded plan does not replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// A raw action has the wrong length.
    #[error("step {step}: raw action has {got} values, the task takes {expected}")]
    Dimension {
        /// Plan step.
        step: usize,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A raw action holds NaN or infinity.
    #[error("step {step}: raw action is not finite")]
    NonFinite {
        /// Plan step.
        step: usize,
    },
    /// A finite raw action the simulator cannot decode.
    #[error("step {step}: raw action does not decode to a macro-action")]
    Undecodable {
        /// Plan step.
        step: usize,
    },
    /// A step that was feasible when planned is infeasible now.
    #[error("step {step}: macro-action infeasible on replay ({reason:?})")]
    Infeasible {
        /// Plan step.
        step: usize,
        /// Why.
        reason: Infeasible,
    },
    /// A step reaches a different state than the one recorded.
    #[error("step {step}: reaches a different state than recorded")]
    Diverged {
        /// Plan step.
        step: usize,
    },
    /// A step's raw action decodes to another macro-action than the one recorded (the file was
    /// written by another action codec).
    #[error("step {step}: the raw action decodes to {decoded}, the file records {recorded}")]
    MacroMismatch {
        /// Plan step.
        step: usize,
        /// In the file.
        recorded: String,
        /// Decoded now.
        decoded: String,
    },
}

impl ReplayError {
    /// The plan step the error is about.
    pub fn step(&self) -> usize {
        match *self {
            Self::Dimension { step, .. } | Self::NonFinite { step } | Self::Undecodable { step } => step,
            Self::Infeasible { step, .. } | Self::Diverged { step } | Self::MacroMismatch { step, .. } => step,
        }
    }
}

/// One re-simulated step.
pub struct ReplayedStep<S: Simulator> {
    /// The decoded macro-action.
    pub macro_action: S::MacroAction,
    /// The state reached.
    pub state: S::State,
    /// Its observation.
    pub obs: Vec<f32>,
}

/// A re-simulated plan.
pub struct Replayed<S: Simulator> {
    /// The steps in order.
    pub steps: Vec<ReplayedStep<S>>,
    /// Whether the last state (the start state for an empty plan) is a goal.
    pub goal_reached: bool,
}

/// Decodes each recorded raw action, expands it with its seed from the state the previous step
/// reached (starting at `root`), checks any recorded observation bit for bit, and goal-tests the
/// end. `after_step(sim, k)` runs right after step `k` expands, for callers that read what the
/// simulator recorded while expanding (the arm's motions).
pub fn replay<'a, S: Simulator>(
    sim: &mut S,
    root: S::State,
    steps: impl IntoIterator<Item = RecordedStep<'a>>,
    mut after_step: impl FnMut(&mut S, usize),
) -> Result<Replayed<S>, ReplayError> {
    let spec = sim.spec();
    let steps = steps.into_iter();
    let mut out = Vec::with_capacity(steps.size_hint().0);
    let mut state = root;
    for (step, r) in steps.enumerate() {
        if r.raw_action.len() != spec.action_dim {
            return Err(ReplayError::Dimension { step, expected: spec.action_dim, got: r.raw_action.len() });
        }
        if r.raw_action.iter().any(|v| !v.is_finite()) {
            return Err(ReplayError::NonFinite { step });
        }
        let m = sim.decode(&state, r.raw_action).ok_or(ReplayError::Undecodable { step })?;
        if let Some(recorded) = r.macro_action {
            let decoded = serde_json::to_value(&m).unwrap_or(serde_json::Value::Null);
            if decoded != *recorded {
                return Err(ReplayError::MacroMismatch { step, recorded: recorded.to_string(), decoded: decoded.to_string() });
            }
        }
        state = match sim.expand(&state, &m, r.seed) {
            Outcome::Child(c) => c,
            Outcome::Infeasible(reason) => return Err(ReplayError::Infeasible { step, reason }),
        };
        after_step(sim, step);
        let mut obs = vec![0.0; spec.obs_dim];
        sim.observe(&state, &mut obs);
        if let Some(expected) = r.obs
            && (expected.len() != obs.len() || expected.iter().zip(&obs).any(|(x, y)| x.to_bits() != y.to_bits()))
        {
            return Err(ReplayError::Diverged { step });
        }
        out.push(ReplayedStep { macro_action: m, state: state.clone(), obs });
    }
    let goal_reached = sim.is_goal(&state);
    Ok(Replayed { steps: out, goal_reached })
}

/// [`replay`] over saved [`StepRecord`]s, also checking each recorded macro-action (a `null`
/// record is not checked) against the raw action decoded from the state the plan reached: the
/// one entry point for re-simulating a file.
pub fn replay_records<S: Simulator>(
    sim: &mut S,
    root: S::State,
    steps: &[StepRecord],
    after_step: impl FnMut(&mut S, usize),
) -> Result<Replayed<S>, ReplayError> {
    replay(sim, root, steps.iter().map(StepRecord::recorded), after_step)
}

/// One edge of a found path, owned: what [`plan_from_edges`] turns into a [`crate::PlanStep`].
pub(crate) struct Edge {
    /// The tree node the edge reaches, if it joined a tree.
    pub(crate) node: Option<crate::NodeId>,
    pub(crate) raw_action: Vec<f32>,
    pub(crate) seed: u64,
    /// The observation recorded when the edge was expanded; the replay must reach it bit for bit.
    pub(crate) obs: Vec<f32>,
}

impl Edge {
    /// The edges from `tree`'s root down to node `to`, root first (none for the root itself).
    pub(crate) fn path_to<St>(tree: &crate::Tree<St>, to: crate::NodeId) -> Result<Vec<Edge>, crate::Error> {
        let mut path = Vec::new();
        tree.path_into(to, &mut path)?;
        Ok(path[1..]
            .iter()
            .map(|&id| Edge {
                node: Some(id),
                raw_action: tree.action_at(id).to_vec(),
                seed: tree.seed_at(id),
                obs: tree.obs_at(id).to_vec(),
            })
            .collect())
    }
}

/// Re-simulates `edges` from `root` and returns them as a plan, or
/// [`crate::Error::ReplayDiverged`] if a step comes out differently or the end is not a goal:
/// every search (the planner, the baselines) reports only plans that replay.
pub(crate) fn plan_from_edges<S: Simulator>(
    sim: &mut S,
    root: S::State,
    start_obs: &[f32],
    edges: Vec<Edge>,
    samples: u64,
) -> Result<crate::Plan<S>, crate::Error> {
    let recorded = edges.iter().map(|e| RecordedStep { raw_action: &e.raw_action, seed: e.seed, obs: Some(&e.obs), macro_action: None });
    let replayed = replay(sim, root, recorded, |_, _| ()).map_err(|e| crate::Error::ReplayDiverged { step: e.step() })?;
    if !replayed.goal_reached {
        return Err(crate::Error::ReplayDiverged { step: edges.len().saturating_sub(1) });
    }
    let steps = edges
        .into_iter()
        .zip(replayed.steps)
        .map(|(e, r)| crate::PlanStep {
            node: e.node,
            raw_action: e.raw_action,
            macro_action: r.macro_action,
            seed: e.seed,
            state: r.state,
            obs: r.obs,
        })
        .collect();
    Ok(crate::Plan { start_obs: start_obs.to_vec(), steps, samples })
}
