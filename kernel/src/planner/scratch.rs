//! The planner's preallocated buffers (candidate buffer and per-batch scratch), sized once in
//! `Planner::new` so that the batch step never allocates.

use super::pool::Rows;
use crate::curiosity::Samples;
use crate::sim::InfeasibleCounts;
use crate::tree::NodeId;

/// Candidate children since the last insertion, struct-of-arrays, reserved to `buffer_cap`.
pub(super) struct Buffer<St> {
    pub(super) parent: Vec<NodeId>,
    pub(super) seed: Vec<u64>,
    pub(super) state: Vec<Option<St>>,
    pub(super) parent_obs: Vec<f32>,
    pub(super) actions: Vec<f32>,
    pub(super) child_obs: Vec<f32>,
    pub(super) before_obs: Vec<f32>,
    pub(super) feasible: Vec<bool>,
    pub(super) novelty: Vec<f32>,
    pub(super) order: Vec<u32>,
}

impl<St> Buffer<St> {
    pub(super) fn with_capacity(cap: usize, d: usize, a: usize) -> Self {
        Self {
            parent: Vec::with_capacity(cap),
            seed: Vec::with_capacity(cap),
            state: Vec::with_capacity(cap),
            parent_obs: Vec::with_capacity(cap * d),
            actions: Vec::with_capacity(cap * a),
            child_obs: Vec::with_capacity(cap * d),
            before_obs: Vec::with_capacity(cap * d),
            feasible: Vec::with_capacity(cap),
            novelty: Vec::with_capacity(cap),
            order: Vec::with_capacity(cap),
        }
    }

    pub(super) fn len(&self) -> usize {
        self.parent.len()
    }

    pub(super) fn clear(&mut self) {
        self.parent.clear();
        self.seed.clear();
        self.state.clear();
        self.parent_obs.clear();
        self.actions.clear();
        self.child_obs.clear();
        self.before_obs.clear();
        self.feasible.clear();
        self.novelty.clear();
    }

    pub(super) fn samples(&self, d: usize, a: usize) -> Samples<'_> {
        Samples {
            obs_dim: d,
            action_dim: a,
            parent_obs: &self.parent_obs,
            actions: &self.actions,
            child_obs: &self.child_obs,
            before_obs: &self.before_obs,
            feasible: &self.feasible,
        }
    }
}

/// Per-batch scratch, sized to the batch once.
pub(super) struct Round<St> {
    /// Selected nodes, actions, seeds and what their expansion gave: what workers share.
    pub(super) rows: Rows<St>,
    pub(super) obs: Vec<f32>,
    /// Each row's child observation before it settled ([`crate::Simulator::observe_before_settle`]).
    pub(super) before: Vec<f32>,
    pub(super) feasible: Vec<bool>,
    pub(super) novelty: Vec<f32>,
    pub(super) infeasible: InfeasibleCounts,
    pub(super) rewards: Vec<f32>,
    pub(super) rescore_parent: Vec<f32>,
    pub(super) rescore_before: Vec<f32>,
    pub(super) rescore_feasible: Vec<bool>,
    pub(super) rescore_novelty: Vec<f32>,
    pub(super) prune_order: Vec<u32>,
}

impl<St> Round<St> {
    pub(super) fn new(b: usize, d: usize, a: usize, node_capacity: usize) -> Self {
        Self {
            rows: Rows {
                ids: Vec::with_capacity(b),
                actions: vec![0.0; b * a],
                seeds: vec![0; b],
                child_obs: vec![0.0; b * d],
                results: (0..b).map(|_| None).collect(),
            },
            obs: vec![0.0; b * d],
            before: vec![0.0; b * d],
            feasible: vec![false; b],
            novelty: vec![0.0; b],
            infeasible: InfeasibleCounts::default(),
            rewards: vec![0.0; b],
            rescore_parent: vec![0.0; b * d],
            rescore_before: vec![0.0; b * d],
            rescore_feasible: vec![true; b],
            rescore_novelty: vec![0.0; b],
            prune_order: Vec::with_capacity(node_capacity),
        }
    }
}
