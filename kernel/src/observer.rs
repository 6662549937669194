//! Watching a search as it runs: the [`Observer`] hook (node added, batch trained, solution
//! found), with a no-op `()` implementation.

use crate::planner::Plan;
use crate::sim::Simulator;
use crate::tree::{NodeId, Tree};

/// What one batch step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatchReport {
    /// Index of this batch step (0-based).
    pub batch: u64,
    /// Samples so far, including this batch.
    pub samples: u64,
    /// Tree size after the step.
    pub nodes: usize,
    /// Samples waiting in the candidate buffer after the step (0 once the gate passed).
    pub buffered: usize,
    /// Mean training loss the curiosity module reported.
    pub train_loss: f32,
    /// Mean novelty of the buffer after training (the value the adaptive gate compares).
    pub mean_novelty: f32,
    /// Fraction of this batch's samples that were feasible.
    pub feasible_fraction: f32,
    /// Whether the gate passed and children were inserted.
    pub inserted: usize,
}

/// Callbacks on tree events. Every method has a no-op default; `()` ignores everything.
pub trait Observer<S: Simulator> {
    /// A node joined the tree.
    fn node_added(&mut self, tree: &Tree<S::State>, id: NodeId) {
        let _ = (tree, id);
    }
    /// A batch step finished.
    fn batch_trained(&mut self, report: &BatchReport) {
        let _ = report;
    }
    /// A goal was reached and its plan re-simulated.
    fn solution_found(&mut self, plan: &Plan<S>) {
        let _ = plan;
    }
}

impl<S: Simulator> Observer<S> for () {}
