//! Watching a search as it runs: the [`Observer`] hook (sample expanded, node added, batch
//! trained, solution found), with a no-op `()` implementation.

use crate::plan::Plan;
use crate::sim::{Infeasible, InfeasibleCounts, Simulator};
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
    /// This batch's infeasible samples per reason.
    pub infeasible: InfeasibleCounts,
}

/// What became of one expanded sample (one macro-action attempt from a node).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleOutcome {
    /// A child state that is not a goal.
    Feasible,
    /// A child state in the goal set (the search ends with this sample).
    Goal,
    /// No child, and why.
    Infeasible(Infeasible),
}

/// Callbacks on tree events. Every method has a no-op default; `()` ignores everything.
pub trait Observer<S: Simulator> {
    /// A sample was expanded from `parent`. Called on the planner's thread once per sample that
    /// [`crate::Progress::samples`] counts, in the batch's row order whatever the thread count,
    /// after the batch's expansions and before it is trained on. Runs on the hot path: an
    /// implementation that must stay allocation-free should only count.
    fn sample_expanded(&mut self, parent: NodeId, outcome: SampleOutcome) {
        let _ = (parent, outcome);
    }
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

/// Two observers watching one search, each told everything in order (first `A`, then `B`): a
/// progress bar and a log, say, without a hand-written forwarder.
impl<S: Simulator, A: Observer<S>, B: Observer<S>> Observer<S> for (A, B) {
    fn sample_expanded(&mut self, parent: NodeId, outcome: SampleOutcome) {
        self.0.sample_expanded(parent, outcome);
        self.1.sample_expanded(parent, outcome);
    }
    fn node_added(&mut self, tree: &Tree<S::State>, id: NodeId) {
        self.0.node_added(tree, id);
        self.1.node_added(tree, id);
    }
    fn batch_trained(&mut self, report: &BatchReport) {
        self.0.batch_trained(report);
        self.1.batch_trained(report);
    }
    fn solution_found(&mut self, plan: &Plan<S>) {
        self.0.solution_found(plan);
        self.1.solution_found(plan);
    }
}
