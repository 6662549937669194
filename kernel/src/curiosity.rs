//! Novelty scoring: the [`Curiosity`] trait (the paper's curiosity module H), the batch view it
//! reads, and `none`, the paper's "CSP-No Curiosity" ablation.

use crate::checkpoint::CheckpointError;
use crate::error::Error;
use crate::rng::{PlanRng, unit_f32};
use crate::sim::SimSpec;
use std::ops::Range;

/// A batch of expansion samples, row-major: sample `i` went from `parent(i)` by raw action
/// `action(i)` to `child(i)`, which the physics settled from `before(i)`
/// ([`crate::Simulator::observe_before_settle`]; the parent row in a world without a settle
/// phase). For an infeasible sample the child and before rows equal the parent row.
#[derive(Debug, Clone, Copy)]
pub struct Samples<'a> {
    /// Observation length.
    pub obs_dim: usize,
    /// Raw action length.
    pub action_dim: usize,
    /// `len × obs_dim` parent observations.
    pub parent_obs: &'a [f32],
    /// `len × action_dim` raw actions.
    pub actions: &'a [f32],
    /// `len × obs_dim` child observations.
    pub child_obs: &'a [f32],
    /// `len × obs_dim` observations of each child before it settled (the parent's in a world
    /// without a settle phase).
    pub before_obs: &'a [f32],
    /// Whether each sample was feasible.
    pub feasible: &'a [bool],
}

impl<'a> Samples<'a> {
    /// Number of samples.
    #[inline]
    pub fn len(&self) -> usize {
        self.feasible.len()
    }

    /// Whether there are no samples.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.feasible.is_empty()
    }

    /// Parent observation of sample `i`.
    #[inline]
    pub fn parent(&self, i: usize) -> &'a [f32] {
        &self.parent_obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// Raw action of sample `i`.
    #[inline]
    pub fn action(&self, i: usize) -> &'a [f32] {
        &self.actions[i * self.action_dim..(i + 1) * self.action_dim]
    }

    /// Child observation of sample `i`.
    #[inline]
    pub fn child(&self, i: usize) -> &'a [f32] {
        &self.child_obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// Observation of sample `i`'s child before it settled.
    #[inline]
    pub fn before(&self, i: usize) -> &'a [f32] {
        &self.before_obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// The sub-batch of samples `r`.
    pub fn slice(&self, r: Range<usize>) -> Samples<'a> {
        Samples {
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            parent_obs: &self.parent_obs[r.start * self.obs_dim..r.end * self.obs_dim],
            actions: &self.actions[r.start * self.action_dim..r.end * self.action_dim],
            child_obs: &self.child_obs[r.start * self.obs_dim..r.end * self.obs_dim],
            before_obs: &self.before_obs[r.start * self.obs_dim..r.end * self.obs_dim],
            feasible: &self.feasible[r],
        }
    }

    /// Number of feasible samples.
    pub fn feasible_count(&self) -> usize {
        self.feasible.iter().filter(|&&f| f).count()
    }
}

/// A novelty scorer that learns online (the paper's curiosity module H).
///
/// The planner calls [`Curiosity::reserve`] once, then per batch: [`Curiosity::train`] on the
/// candidate buffer, [`Curiosity::score`] on it, and [`Curiosity::rescore`] on tree nodes, never
/// with more than `reserve`'s `max_batch` samples. After `reserve`, none of these may allocate:
/// given more samples than it reserved for, an implementation makes do with its reservation (the
/// learned modules train on the most recent rows that fit) rather than reallocate.
///
/// The planner only calls it from its own thread, so it needs neither `Clone` nor `Sync`. `Send`
/// is on the trait so that a planner holding one, boxed ones included, can be built on one
/// thread and run on another (a sweep's job, an embedder's worker).
pub trait Curiosity: Send {
    /// Short name for logs and run files (`rnd`, `fd`, `none`, …).
    fn name(&self) -> &str;

    /// Sizes every buffer for batches of up to `max_batch` samples of `spec`'s dimensions.
    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        let _ = (spec, max_batch);
    }

    /// Writes the novelty of each sample into `novelty` (`samples.len()` long). The planner
    /// zeroes infeasible samples itself where its profile asks for it.
    fn score(&mut self, samples: Samples<'_>, novelty: &mut [f32], rng: &mut PlanRng);

    /// Novelty of existing tree nodes, used for node selection. Defaults to [`Curiosity::score`].
    fn rescore(&mut self, samples: Samples<'_>, novelty: &mut [f32], rng: &mut PlanRng) {
        self.score(samples, novelty, rng);
    }

    /// Whether training changes the scores of existing nodes. When `false` the planner scores each
    /// node once, as it joins the tree, instead of rescoring the whole tree every batch.
    fn learns(&self) -> bool {
        true
    }

    /// Trains on `samples` (an infeasible sample's child row is its parent, a visited state);
    /// returns the mean training loss (for logs).
    fn train(&mut self, samples: Samples<'_>, rng: &mut PlanRng) -> f32;

    /// The adaptive gate: the planner inserts nodes only once the mean novelty of the candidate
    /// buffer after training is at most this (the released code's `loss_threshold`).
    fn loss_threshold(&self) -> f32 {
        f32::INFINITY
    }

    /// Appends to `out` everything the module's future scores and training depend on (weights,
    /// optimiser moments and step counts, normaliser statistics), bit for bit, for a
    /// [`crate::Planner::checkpoint`]. The default refuses, so a module that does not say how it
    /// is saved is never silently restored in a fresh state.
    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        let _ = out;
        Err(CheckpointError::Unsupported(format!("curiosity module '{}' cannot be saved", self.name())).into())
    }

    /// Restores what [`Curiosity::save_state`] wrote, into a module built as the saved one was;
    /// bad bytes are an error and leave the module as it was. The default refuses.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let _ = bytes;
        Err(CheckpointError::Unsupported(format!("curiosity module '{}' cannot be restored", self.name())).into())
    }
}

impl<C: Curiosity + ?Sized> Curiosity for Box<C> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn reserve(&mut self, spec: &SimSpec, max_batch: usize) {
        (**self).reserve(spec, max_batch)
    }
    fn score(&mut self, samples: Samples<'_>, novelty: &mut [f32], rng: &mut PlanRng) {
        (**self).score(samples, novelty, rng)
    }
    fn rescore(&mut self, samples: Samples<'_>, novelty: &mut [f32], rng: &mut PlanRng) {
        (**self).rescore(samples, novelty, rng)
    }
    fn train(&mut self, samples: Samples<'_>, rng: &mut PlanRng) -> f32 {
        (**self).train(samples, rng)
    }
    fn learns(&self) -> bool {
        (**self).learns()
    }
    fn loss_threshold(&self) -> f32 {
        (**self).loss_threshold()
    }
    fn save_state(&self, out: &mut Vec<u8>) -> Result<(), Error> {
        (**self).save_state(out)
    }
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        (**self).load_state(bytes)
    }
}

/// No curiosity (the paper's "CSP-No Curiosity"): fresh samples get uniform random scores in
/// `[0, 1)`, so the kept children are a random subset; tree nodes all score 0, so selection is
/// uniform. Nothing is learned and the gate always passes.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCuriosity;

impl Curiosity for NoCuriosity {
    fn name(&self) -> &str {
        "none"
    }

    fn score(&mut self, _samples: Samples<'_>, novelty: &mut [f32], rng: &mut PlanRng) {
        for n in novelty {
            *n = unit_f32(rng);
        }
    }

    fn rescore(&mut self, _samples: Samples<'_>, novelty: &mut [f32], _rng: &mut PlanRng) {
        novelty.fill(0.0);
    }

    fn train(&mut self, _samples: Samples<'_>, _rng: &mut PlanRng) -> f32 {
        0.0
    }

    fn learns(&self) -> bool {
        false
    }

    fn save_state(&self, _out: &mut Vec<u8>) -> Result<(), Error> {
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), Error> {
        if bytes.is_empty() {
            Ok(())
        } else {
            Err(CheckpointError::Corrupt("state bytes for the stateless 'none' curiosity".into()).into())
        }
    }
}
