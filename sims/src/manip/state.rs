//! A search-tree node's state: an engine snapshot plus its observation and bookkeeping.

use super::Evidence;
use std::sync::Arc;

/// A node's state: a snapshot of the world plus its observation and bookkeeping.
pub struct ManipState<S> {
    pub(super) snapshot: Arc<S>,
    /// The observation, then the observation before the expansion's settle (`2 × obs_dim`).
    pub(super) obs: Arc<[f32]>,
    pub(super) links: u64,
    pub(super) untied: u32,
    pub(super) evidence: Evidence,
    pub(super) settle_steps: u32,
}

impl<S> std::fmt::Debug for ManipState<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManipState")
            .field("obs", &self.obs())
            .field("obs_before_settle", &self.obs_before_settle())
            .field("links", &self.links)
            .field("untied", &self.untied)
            .field("evidence", &self.evidence)
            .field("settle_steps", &self.settle_steps)
            .finish_non_exhaustive()
    }
}

impl<S> Clone for ManipState<S> {
    fn clone(&self) -> Self {
        Self {
            snapshot: Arc::clone(&self.snapshot),
            obs: Arc::clone(&self.obs),
            links: self.links,
            untied: self.untied,
            evidence: self.evidence,
            settle_steps: self.settle_steps,
        }
    }
}

impl<S> ManipState<S> {
    /// The observation vector.
    pub fn obs(&self) -> &[f32] {
        &self.obs[..self.obs.len() / 2]
    }
    /// The observation of the world the expansion left before settling: the moved objects at
    /// their placed poses ([`curio::Simulator::observe_before_settle`]). A start state's equals
    /// [`ManipState::obs`].
    pub fn obs_before_settle(&self) -> &[f32] {
        &self.obs[self.obs.len() / 2..]
    }
    /// The engine snapshot.
    pub fn snapshot(&self) -> &S {
        &self.snapshot
    }
    /// Whether movable objects `a` and `b` of a task with `k` objects are linked (`false` for
    /// indices out of range).
    pub fn linked(&self, k: usize, a: usize, b: usize) -> bool {
        a < k && b < k && self.links.checked_shr((a * k + b) as u32).is_some_and(|w| w & 1 == 1)
    }
    /// Whether knot `i` is untied (`false` for a knot the task does not have).
    pub fn untied(&self, i: usize) -> bool {
        u32::try_from(i).ok().and_then(|i| self.untied.checked_shr(i)).is_some_and(|w| w & 1 == 1)
    }
    /// Goal evidence from the expansion that made this state.
    pub fn evidence(&self) -> Evidence {
        self.evidence
    }
    /// Physics steps the expansion that made this state took (settle plus any hold test).
    pub fn settle_steps(&self) -> u32 {
        self.settle_steps
    }
}
