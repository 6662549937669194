//! The counters of a search, in a module of their own because the planner writes them while
//! termination conditions and observers read them.

use crate::sim::InfeasibleCounts;
use serde::Serialize;
use std::time::Duration;

/// Counters of a search so far. Every "sample" is one macro-action attempt.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Progress {
    /// Macro-action attempts, feasible or not, inserted or not.
    pub samples: u64,
    /// Feasible attempts.
    pub feasible: u64,
    /// Infeasible attempts per reason (they add up to `samples - feasible`).
    pub infeasible: InfeasibleCounts,
    /// Tree size.
    pub nodes: usize,
    /// Batch steps run.
    pub batches: u64,
    /// Planning time over all `solve` calls.
    pub elapsed: Duration,
    /// The curiosity module's last mean training loss.
    pub train_loss: f32,
    /// The candidate buffer's last mean novelty after training.
    pub mean_novelty: f32,
    /// Feasible fraction of the last batch.
    pub feasible_fraction: f32,
}
