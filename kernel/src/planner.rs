//! The planner loop (the paper's Algorithm 1): sample nodes by novelty, act, expand, goal-check,
//! score, train, and keep the most novel children — with the paper's and the released code's
//! semantics as two configurations of one loop.

use crate::curiosity::Curiosity;
use crate::error::Error;
use crate::export::TreeData;
use crate::observer::Observer;
use crate::plan::{Plan, Status};
use crate::policy::Policy;
use crate::progress::Progress;
use crate::rng::{PlanRng, stream};
use crate::sim::{SimSpec, Simulator};
use crate::termination::{StopReason, Termination};
use crate::tree::Tree;
use std::time::Instant;

mod batch;
mod checkpoint;
mod config;
pub(crate) mod expand;
mod pool;
mod scratch;

use batch::{BatchEnd, StopPool, Workers};
pub use config::{Insertion, PlannerConfig, Profile, RewardKind};
use pool::Pool;
use scratch::{Buffer, Round};

/// The Curious Sample Planner over a simulator `S`, a curiosity module `C` and a policy `P`.
///
/// Build it with [`Planner::new`], then call [`Planner::solve`] with a termination condition; it
/// may be called again to continue the same search. Every random choice comes from the seed.
pub struct Planner<S: Simulator, C: Curiosity, P: Policy> {
    /// The planner thread's simulator (expansions, plan replay, exports).
    sim: S,
    /// One clone per extra expansion thread.
    helpers: Vec<S>,
    curiosity: C,
    policy: P,
    spec: SimSpec,
    config: PlannerConfig,
    tree: Tree<S::State>,
    rng: PlanRng,
    policy_rng: PlanRng,
    curiosity_rng: PlanRng,
    progress: Progress,
    buffer: Buffer<S::State>,
    round: Round<S::State>,
    /// The master seed (checked when a checkpoint is restored).
    seed: u64,
    /// The streams and counters at the start of the last batch, kept while that batch was cut
    /// short by a stop: a checkpoint then saves them, so that a resumed search redraws the
    /// whole batch as an uninterrupted one would.
    interrupted: Option<Mark>,
}

/// Streams and counters at the start of a batch (plain copies: no allocation).
#[derive(Clone)]
struct Mark {
    rng: PlanRng,
    policy_rng: PlanRng,
    curiosity_rng: PlanRng,
    progress: Progress,
}

/// Where a search stands between two batches, as [`Planner::solve_with`]'s hook sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Boundary {
    /// Samples the next batch draws: the batch size, or fewer where the budget ends first.
    pub next_batch: usize,
    /// Whether the budget shortens the next batch. The search's state now is then the last one a
    /// longer search shares with it: after a short batch, a search with a larger budget would
    /// have run a full one instead. A checkpoint meant for resuming under a larger budget is
    /// taken here.
    pub shortened: bool,
}

impl<S, C, P> Planner<S, C, P>
where
    S: Simulator,
    C: Curiosity,
    P: Policy,
{
    /// A planner whose tree holds only `root`. Sizes every buffer now (the tree to
    /// [`PlannerConfig::node_capacity`]), so that after the first batch nothing on the sequential
    /// search path allocates.
    pub fn new(sim: S, mut curiosity: C, mut policy: P, root: S::State, config: PlannerConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        let spec = sim.spec();
        let (d, a, b) = (spec.obs_dim, spec.action_dim, config.batch_size);
        if d == 0 || a == 0 {
            return Err(Error::InvalidConfig(format!("simulator has obs_dim {d} and action_dim {a}; both must be positive")));
        }
        if let Some(&m) = spec.predict_mask.iter().find(|&&m| m >= d) {
            return Err(Error::InvalidConfig(format!("predict_mask index {m} is outside the observation ({d})")));
        }
        let mut root_obs = vec![0.0; d];
        sim.observe(&root, &mut root_obs);
        if root_obs.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidStart("the start state's observation is not finite".into()));
        }
        let tree = Tree::new(root, &root_obs, a, config.selection, config.node_capacity)?;
        curiosity.reserve(&spec, config.buffer_cap.max(b));
        policy.reserve(&spec, b);
        let helpers = (1..config.threads).map(|_| sim.clone()).collect();
        let round = Round::new(b, d, a, config.node_capacity);
        Ok(Self {
            sim,
            helpers,
            curiosity,
            policy,
            buffer: Buffer::with_capacity(config.buffer_cap, d, a),
            spec,
            tree,
            rng: stream(seed, 0),
            policy_rng: stream(seed, 1),
            curiosity_rng: stream(seed, 2),
            progress: Progress { nodes: 1, ..Progress::default() },
            round,
            config,
            seed,
            interrupted: None,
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
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The simulator's dimensions.
    pub fn spec(&self) -> &SimSpec {
        &self.spec
    }

    /// The simulator (the first worker's).
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// The curiosity module.
    pub fn curiosity(&self) -> &C {
        &self.curiosity
    }

    /// The policy.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// Mutable access to the curiosity module (e.g. to load weights before solving).
    pub fn curiosity_mut(&mut self) -> &mut C {
        &mut self.curiosity
    }

    /// Mutable access to the policy.
    pub fn policy_mut(&mut self) -> &mut P {
        &mut self.policy
    }

    /// The tree as plain data (OMPL's PlannerData): every node with its novelty, depth and the
    /// decoded macro-action of its incoming edge (JSON of the simulator's `MacroAction`).
    pub fn export(&self) -> TreeData {
        TreeData::of_search(&self.tree, &self.sim)
    }

    /// Runs until a goal is reached or `termination` says stop; it may be called again to
    /// continue the same search (every counter, and [`MaxWallTime`](crate::MaxWallTime)'s clock,
    /// carries over).
    ///
    /// A start state that is already a goal is solved by the empty plan, without a sample.
    ///
    /// `termination` is checked before every batch and at sample boundaries inside one. A batch
    /// it interrupts is cut to its longest prefix of expanded rows (workers finish the sample in
    /// hand and take no more; rows expanded past the prefix are dropped). The prefix's samples
    /// are counted (in [`Progress`] and by [`Observer::sample_expanded`]): they were spent. If a
    /// goal child lies in the prefix it is the goal the uninterrupted batch would have returned,
    /// and the search is solved with the same plan. Otherwise the batch is discarded: the
    /// candidate buffer, the curiosity module, the tree and the policy are as before it (the
    /// policy's `act` for that batch gets no feedback), and the status is the stop's. A search
    /// that is never interrupted is bit-for-bit the same whatever the thread count.
    pub fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, Error> {
        self.solve_with(termination, observer, |_, _| Ok(()))
    }

    /// [`Planner::solve`], calling `at_boundary` between batches: after the termination check
    /// lets the next batch run and before it starts, with the planner as it stands there (e.g. to
    /// write a [`Planner::checkpoint`]). An error from the hook ends the search with that error.
    /// The hook runs on the planner's thread, off the per-sample path; nothing it does can change
    /// the search, which only reads the planner.
    pub fn solve_with<T, O, F>(&mut self, termination: &T, observer: &mut O, mut at_boundary: F) -> Result<Status<S>, Error>
    where
        T: Termination,
        O: Observer<S>,
        F: FnMut(&Self, Boundary) -> Result<(), Error>,
    {
        let hook: &mut dyn FnMut(&Self, Boundary) -> Result<(), Error> = &mut at_boundary;
        if self.helpers.is_empty() {
            return self.search(termination, observer, None, hook);
        }
        // The helper threads live for this call, not for one batch: spawning allocates, and a
        // batch of fast samples would spend more on spawning than on expanding.
        let mut helpers = std::mem::take(&mut self.helpers);
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let pool = Pool::new(Tree::vacant(d, a, self.config.selection), helpers.len(), d, a);
        let result = std::thread::scope(|scope| {
            let pool = &pool;
            // Dropped last, also when the search panics, so no helper is left waiting.
            let _stop = StopPool(pool);
            for sim in helpers.iter_mut() {
                scope.spawn(move || pool.serve(sim));
            }
            let mut workers = Workers { pool, local: pool.local() };
            self.search(termination, observer, Some(&mut workers), hook)
        });
        self.helpers = helpers;
        result
    }

    /// The search loop of [`Planner::solve`], with the helper threads of this call, if any.
    fn search<T: Termination, O: Observer<S>>(
        &mut self,
        termination: &T,
        observer: &mut O,
        mut workers: Option<&mut Workers<'_, S::State>>,
        at_boundary: &mut dyn FnMut(&Self, Boundary) -> Result<(), Error>,
    ) -> Result<Status<S>, Error> {
        let started = Instant::now();
        let base = self.progress.elapsed;
        if self.progress.samples == 0 && self.sim.is_goal(self.tree.root_state()) {
            let plan = Plan { start_obs: self.tree.root_obs().to_vec(), steps: Vec::new(), samples: 0 };
            observer.solution_found(&plan);
            return Ok(Status::Solved(plan));
        }
        loop {
            self.progress.elapsed = base + started.elapsed();
            self.progress.nodes = self.tree.len();
            if let Some(reason) = termination.check(&self.progress) {
                return Ok(Status::stopped(reason));
            }
            if self.tree.is_full() {
                return Ok(Status::Exhausted(StopReason::TreeFull));
            }
            let allowance = termination.sample_allowance(&self.progress).max(1);
            let n = (self.config.batch_size as u64).min(allowance) as usize;
            at_boundary(self, Boundary { next_batch: n, shortened: n < self.config.batch_size })?;
            let mark = Mark {
                rng: self.rng.clone(),
                policy_rng: self.policy_rng.clone(),
                curiosity_rng: self.curiosity_rng.clone(),
                progress: self.progress,
            };
            self.interrupted = None;
            let at_start = self.progress;
            let poll = || {
                let mut p = at_start;
                p.elapsed = base + started.elapsed();
                termination.check(&p)
            };
            match self.expand_batch(n, poll, observer, workers.as_deref_mut()) {
                BatchEnd::Complete => self.batch_step(n, observer),
                BatchEnd::Goal { row, expanded } => {
                    if expanded == n {
                        self.reward_solving_batch(n);
                    }
                    let plan = self.extract_plan(row)?;
                    self.progress.elapsed = base + started.elapsed();
                    observer.solution_found(&plan);
                    return Ok(Status::Solved(plan));
                }
                BatchEnd::Interrupted(reason) => {
                    self.progress.elapsed = base + started.elapsed();
                    self.interrupted = Some(mark);
                    return Ok(Status::stopped(reason));
                }
            }
        }
    }
}
