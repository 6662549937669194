//! RRT over macro-actions (the paper's RRT baseline): because the effect of a macro-action is
//! unknown, the tree cannot steer towards its random target; it expands the nearest node with a
//! uniformly random macro-action and keeps the child if it is feasible.

use super::Clock;
use crate::checkpoint::{Restorer, StateCodec, StateStorage, Writer, encode_states, read_head, read_infeasible, seal, write_head};
use crate::error::Error;
use crate::export::TreeData;
use crate::observer::{BatchReport, Observer, SampleOutcome};
use crate::plan::{Plan, Status};
use crate::planner::expand::{count, expand_one};
use crate::policy::{Policy, RandomPolicy};
use crate::progress::Progress;
use crate::replay::{Edge, plan_from_edges};
use crate::rng::{PlanRng, stream};
use crate::sampler::Selection;
use crate::sim::{InfeasibleCounts, SampleConfiguration, SimSpec};
use crate::termination::{StopReason, Termination};
use crate::tree::{NodeId, Tree};
use rand::Rng;

/// What an [`Rrt`] run is configured by apart from its world and seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub struct RrtConfig {
    /// Tree nodes reserved up front and the most the tree holds (as
    /// [`crate::PlannerConfig::node_capacity`]): a full tree stops the search with
    /// [`StopReason::TreeFull`].
    pub node_capacity: usize,
    /// Samples per [`Observer::batch_trained`] report (RRT has no batches; the reports keep a
    /// progress display moving).
    pub report_every: u64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self { node_capacity: 1 << 16, report_every: 128 }
    }
}

impl RrtConfig {
    /// The same configuration whose tree holds at most `n` nodes.
    pub fn with_node_capacity(mut self, n: usize) -> Self {
        self.node_capacity = n;
        self
    }
}

/// The RRT baseline over a simulator that can draw random configurations.
///
/// Each sample: draw a random configuration ([`SampleConfiguration::sample_configuration`]),
/// find the tree node whose observation is nearest it in L2, draw a raw action uniformly in
/// `[-1, 1)` (the [`RandomPolicy`], which ignores the target), expand, and add the child to the
/// tree if it is feasible. Nearest-neighbour search is a linear scan over the tree's flat
/// observation column: O(n · obs_dim) per sample, no index to maintain, and no allocation.
pub struct Rrt<S: SampleConfiguration> {
    sim: S,
    spec: SimSpec,
    config: RrtConfig,
    tree: Tree<S::State>,
    /// Configurations and expansion seeds.
    rng: PlanRng,
    /// Raw actions (the planner's policy stream).
    action_rng: PlanRng,
    progress: Progress,
    target: Vec<f32>,
    raw: Vec<f32>,
    child_obs: Vec<f32>,
    /// This report interval's infeasible samples per reason.
    infeasible: InfeasibleCounts,
    /// The master seed (checked when a checkpoint is restored).
    seed: u64,
}

impl<S: SampleConfiguration> Rrt<S> {
    /// An RRT whose tree holds only `root`, with every buffer sized now.
    pub fn new(sim: S, root: S::State, config: RrtConfig, seed: u64) -> Result<Self, Error> {
        let spec = sim.spec();
        let (d, a) = (spec.obs_dim, spec.action_dim);
        if d == 0 || a == 0 {
            return Err(Error::InvalidConfig(format!("simulator has obs_dim {d} and action_dim {a}; both must be positive")));
        }
        if config.report_every == 0 {
            return Err(Error::InvalidConfig("report_every must be at least 1".into()));
        }
        let mut root_obs = vec![0.0; d];
        sim.observe(&root, &mut root_obs);
        if root_obs.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidStart("the start state's observation is not finite".into()));
        }
        let tree = Tree::new(root, &root_obs, a, Selection::REFERENCE, config.node_capacity)?;
        Ok(Self {
            sim,
            config,
            tree,
            rng: stream(seed, 0),
            action_rng: stream(seed, 1),
            progress: Progress { nodes: 1, ..Progress::default() },
            target: vec![0.0; d],
            raw: vec![0.0; a],
            child_obs: vec![0.0; d],
            infeasible: InfeasibleCounts::default(),
            seed,
            spec,
        })
    }

    /// The search tree so far.
    pub fn tree(&self) -> &Tree<S::State> {
        &self.tree
    }

    /// Counters so far.
    pub fn progress(&self) -> Progress {
        self.progress
    }

    /// The configuration.
    pub fn config(&self) -> &RrtConfig {
        &self.config
    }

    /// The simulator.
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// The tree as plain data, as [`crate::Planner::export`] gives it (every novelty is 0).
    pub fn export(&self) -> TreeData {
        TreeData::of_search(&self.tree, &self.sim)
    }

    /// Runs until a goal is reached or `termination` says stop; it may be called again to
    /// continue the same search. A start state that is already a goal is solved by the empty
    /// plan without a sample.
    pub fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, Error> {
        let clock = Clock::start(&self.progress);
        if self.progress.samples == 0 && self.sim.is_goal(self.tree.root_state()) {
            let plan = Plan { start_obs: self.tree.root_obs().to_vec(), steps: Vec::new(), samples: 0 };
            observer.solution_found(&plan);
            return Ok(Status::Solved(plan));
        }
        let d = self.spec.obs_dim;
        loop {
            self.progress.nodes = self.tree.len();
            let n = match clock.allowance(termination, &mut self.progress) {
                Ok(n) => n,
                Err(reason) => return Ok(Status::stopped(reason)),
            };
            for _ in 0..n {
                if self.tree.is_full() {
                    return Ok(Status::Exhausted(StopReason::TreeFull));
                }
                self.sim.sample_configuration(self.tree.root_state(), &mut self.rng, &mut self.target);
                let near = NodeId(nearest(self.tree.all_obs(), d, &self.target) as u32);
                RandomPolicy.act(&self.target, &mut self.raw, &mut self.action_rng);
                let seed = self.rng.next_u64();
                let e = expand_one(&mut self.sim, self.tree.state_at(near), &self.raw, seed, &mut self.child_obs);
                let outcome = e.outcome();
                count(&mut self.progress, outcome);
                if let SampleOutcome::Infeasible(why) = outcome {
                    self.infeasible.add(why);
                }
                observer.sample_expanded(near, outcome);
                // `near` was drawn from this tree.
                let _ = self.tree.record_expansion(near, e.infeasible.is_none());
                if e.goal {
                    let plan = self.extract_plan(near, seed)?;
                    clock.stamp(&mut self.progress);
                    observer.solution_found(&plan);
                    return Ok(Status::Solved(plan));
                }
                if let Some(child) = e.child {
                    let batch = (self.progress.samples / self.config.report_every) as u32;
                    // Only a full tree refuses a push, and the next sample stops on it.
                    if let Ok(id) = self.tree.push(near, child, &self.child_obs, &self.raw, seed, 0.0, batch) {
                        observer.node_added(&self.tree, id);
                    }
                }
                if self.progress.samples.is_multiple_of(self.config.report_every) {
                    self.report(observer);
                }
            }
        }
    }

    fn report<O: Observer<S>>(&mut self, observer: &mut O) {
        let every = self.config.report_every;
        let feasible = every - self.infeasible.total().min(every);
        self.progress.batches += 1;
        self.progress.nodes = self.tree.len();
        self.progress.feasible_fraction = feasible as f32 / every as f32;
        observer.batch_trained(&BatchReport {
            batch: self.progress.batches - 1,
            samples: self.progress.samples,
            nodes: self.tree.len(),
            buffered: 0,
            train_loss: 0.0,
            mean_novelty: 0.0,
            feasible_fraction: self.progress.feasible_fraction,
            inserted: 0,
            infeasible: self.infeasible,
        });
        self.infeasible = InfeasibleCounts::default();
    }

    /// The path to `parent`, then the goal edge just expanded from it, re-simulated from the root.
    fn extract_plan(&mut self, parent: NodeId, seed: u64) -> Result<Plan<S>, Error> {
        let mut edges = Edge::path_to(&self.tree, parent)?;
        edges.push(Edge { node: None, raw_action: self.raw.clone(), seed, obs: self.child_obs.clone() });
        let root = self.tree.root_state().clone();
        plan_from_edges(&mut self.sim, root, self.tree.root_obs(), edges, self.progress.samples)
    }
}

impl<S: SampleConfiguration + StateCodec> Rrt<S> {
    /// What must be equal for a checkpoint's search to be this RRT's.
    fn identity(&self) -> String {
        serde_json::json!({
            "search": "rrt",
            "kernel": env!("CARGO_PKG_VERSION"),
            "seed": self.seed.to_string(),
            "config": self.config,
            "obs_dim": self.spec.obs_dim,
            "action_dim": self.spec.action_dim,
            "states": match self.sim.state_storage() { StateStorage::Encoded => "encoded", StateStorage::Replayed => "replayed" },
        })
        .to_string()
    }

    /// The whole search as a checkpoint ([`crate::checkpoint`]'s format, `meta` stored verbatim
    /// as [`crate::Planner::checkpoint`] does), taken between two `solve` calls: RRT has no
    /// batches, so any sample boundary is one a resumed search continues from exactly.
    pub fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, Error> {
        let mut w = Writer::new();
        write_head(&mut w, meta, &self.identity(), &self.progress, &[&self.rng, &self.action_rng]);
        w.u64s(&self.infeasible.to_array());
        w.bytes(&encode_states(&self.sim, self.tree.ids().skip(1).map(|id| self.tree.state_at(id)))?);
        self.tree.write_columns(&mut w);
        Ok(seal(&w.buf))
    }

    /// The RRT [`Rrt::new`] builds from these arguments, continued from `checkpoint` exactly as
    /// the search that wrote it would have gone on. A checkpoint of another search, a corrupt
    /// one, or a restored state that does not reproduce its saved observation is an
    /// [`Error::Checkpoint`].
    pub fn resume(sim: S, root: S::State, config: RrtConfig, seed: u64, checkpoint: &[u8]) -> Result<Self, Error> {
        let mut rrt = Self::new(sim, root, config, seed)?;
        let (mut r, mut progress, [rng, action_rng]) = read_head(checkpoint, &rrt.identity(), ["search stream", "action stream"])?;
        let infeasible = read_infeasible(&mut r, "report interval's infeasible counts")?;
        let mut states = Restorer::new(rrt.sim.state_storage(), r.bytes("encoded states")?, rrt.spec.obs_dim);
        let root = rrt.tree.root_state().clone();
        let root_obs = rrt.tree.root_obs().to_vec();
        let sim = &mut rrt.sim;
        let tree = Tree::read_columns(
            &mut r,
            Selection::REFERENCE,
            config.node_capacity,
            root,
            &root_obs,
            rrt.spec.action_dim,
            |made, i, p, seed, action, want| states.state(sim, &made[p], i, seed, action, want),
        )?;
        states.finish()?;
        r.finish("the checkpoint")?;
        progress.nodes = tree.len();
        rrt.tree = tree;
        rrt.progress = progress;
        rrt.rng = rng;
        rrt.action_rng = action_rng;
        rrt.infeasible = infeasible;
        Ok(rrt)
    }
}

/// The row of `rows` (row-major, `dim` wide) nearest `target` in L2, the first of equals. A row
/// whose distance is not a number is never nearer than another, so a broken configuration
/// sampler degrades to expanding the root rather than panicking.
pub(crate) fn nearest(rows: &[f32], dim: usize, target: &[f32]) -> usize {
    let mut best = (0, f32::INFINITY);
    for (i, row) in rows.chunks_exact(dim).enumerate() {
        let d2: f32 = row.iter().zip(target).map(|(x, t)| (x - t) * (x - t)).sum();
        if d2 < best.1 {
            best = (i, d2);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::nearest;

    #[test]
    fn nearest_is_the_closest_row_and_the_first_of_equals() {
        let rows = [0.0, 0.0, 1.0, 1.0, 3.0, 0.0, 1.0, 1.0];
        assert_eq!(nearest(&rows, 2, &[0.9, 1.2]), 1);
        assert_eq!(nearest(&rows, 2, &[2.9, -0.5]), 2);
        assert_eq!(nearest(&rows, 2, &[1.0, 1.0]), 1, "rows 1 and 3 tie; the first wins");
        assert_eq!(nearest(&rows, 2, &[f32::NAN, 0.0]), 0);
    }
}
