//! The planner loop (the paper's Algorithm 1): sample nodes by novelty, act, expand, goal-check,
//! score, train, and keep the most novel children — with the paper's and the released code's
//! semantics as two configurations of one loop.

use crate::curiosity::{Curiosity, Samples};
use crate::error::Error;
use crate::export::TreeData;
use crate::observer::{BatchReport, Observer, SampleOutcome};
use crate::policy::{Feedback, Policy};
use crate::pool::{Local, Pool, Rows};
use crate::replay::{RecordedStep, replay};
use crate::rng::{PlanRng, stream};
use crate::sampler::Selection;
use crate::sim::{Infeasible, InfeasibleCounts, Outcome, SimSpec, Simulator};
use crate::termination::{StopReason, Termination};
use crate::tree::{NodeId, Tree};
use rand::Rng;
use serde::Serialize;
use std::fmt;
use std::time::{Duration, Instant};

/// Which description of CSP a configuration follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// What the paper describes (the default).
    Paper,
    /// What the released Python code does (original-code.md §5), for like-for-like comparison.
    Reference,
}

impl Profile {
    /// `"paper"` or `"reference"`.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Reference => "reference",
        }
    }
}

/// What the policy is rewarded with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RewardKind {
    /// The child's novelty (0 when infeasible): the paper's "update pi, V to maximise L".
    Novelty,
    /// The environment reward the released code trains on: `step` per sample, `goal` at the goal.
    Environment {
        /// Reward of an ordinary sample (−0.2 in the released code).
        step: f32,
        /// Reward of the goal-reaching sample (+1).
        goal: f32,
    },
}

/// Which children of a batch step join the tree once the adaptive gate passes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Insertion {
    /// The most novel fraction of the candidate buffer (the paper: keep ~10%, discard ~90%).
    TopFraction(f32),
    /// The `k` most novel candidates (the released code's `growth_factor` = 10).
    TopK(usize),
}

/// Everything that distinguishes one planner run from another apart from the seed and the parts.
/// Start from [`PlannerConfig::paper`] or [`PlannerConfig::reference`] and change fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct PlannerConfig {
    /// Which description this configuration follows (recorded in run files).
    pub profile: Profile,
    /// Samples per batch step (B). Nodes are drawn B at a time from the same P(V); the released
    /// code's 128 sequential single draws between batch steps are the same distribution, since P
    /// only changes at a batch step.
    pub batch_size: usize,
    /// Softmax temperature and standardisation of node selection.
    pub selection: Selection,
    /// Which candidates join the tree.
    pub insertion: Insertion,
    /// Score infeasible samples 0 and leave them out of the gate's mean (the paper's
    /// L(A = ∅) = 0); the released code scores and averages them like any other.
    pub zero_infeasible: bool,
    /// The policy's reward.
    pub reward: RewardKind,
    /// Hold insertion until the buffer's mean novelty after training is under the curiosity
    /// module's threshold (the paper's adaptive number of samples per update).
    pub adaptive: bool,
    /// Most samples the candidate buffer holds; when the next batch would not fit, the gate passes
    /// regardless, so memory stays bounded.
    pub buffer_cap: usize,
    /// After each rescoring, prune the least probable nodes holding at most this much selection
    /// mass (`None`: never prune). Pruned nodes stay on paths but are never sampled.
    pub prune_mass: Option<f64>,
    /// Expansion threads (one simulator clone each). Results do not depend on it.
    pub threads: usize,
    /// Tree nodes reserved up front, and the most the tree ever holds: it never reallocates on
    /// the search path, so a search that fills it stops with
    /// [`StopReason::TreeFull`] (the children of the batch that filled it are inserted while
    /// they fit). Reserved address space is about `node_capacity` × (state size + 4 × (obs +
    /// action dims) + 45) bytes, touched only as nodes arrive.
    pub node_capacity: usize,
}

impl PlannerConfig {
    /// The paper's CSP: B = 128 nodes per batch from softmax(z-scored novelty) at temperature 1,
    /// infeasible = 0 novelty, novelty as the policy's reward, the top 10% of the buffer kept.
    pub fn paper() -> Self {
        Self {
            profile: Profile::Paper,
            batch_size: 128,
            selection: Selection::PAPER,
            insertion: Insertion::TopFraction(0.1),
            zero_infeasible: true,
            reward: RewardKind::Novelty,
            adaptive: true,
            buffer_cap: 4096,
            prune_mass: None,
            threads: 1,
            node_capacity: 1 << 16,
        }
    }

    /// The released code's CSP (original-code.md §5): 128 samples between batch steps, near-uniform
    /// selection (softmax of 1e-4 · z-score), the top 10 of the buffer inserted, environment
    /// reward for the policy, infeasible samples scored like any other.
    pub fn reference() -> Self {
        Self {
            profile: Profile::Reference,
            selection: Selection::REFERENCE,
            insertion: Insertion::TopK(10),
            zero_infeasible: false,
            reward: RewardKind::Environment { step: -0.2, goal: 1.0 },
            ..Self::paper()
        }
    }

    /// The configuration for `profile`.
    pub fn for_profile(profile: Profile) -> Self {
        match profile {
            Profile::Paper => Self::paper(),
            Profile::Reference => Self::reference(),
        }
    }

    /// The same configuration with `threads` expansion threads.
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }

    /// The same configuration with batch size `b`.
    pub fn with_batch_size(mut self, b: usize) -> Self {
        self.batch_size = b;
        self
    }

    /// The same configuration whose tree holds at most `n` nodes, reserved up front.
    pub fn with_node_capacity(mut self, n: usize) -> Self {
        self.node_capacity = n;
        self
    }

    fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::InvalidConfig(m));
        if self.batch_size == 0 {
            return bad("batch_size must be at least 1".into());
        }
        if self.buffer_cap < self.batch_size {
            return bad(format!("buffer_cap ({}) must be at least batch_size ({})", self.buffer_cap, self.batch_size));
        }
        if self.threads == 0 {
            return bad("threads must be at least 1".into());
        }
        if !(self.selection.temperature > 0.0 && self.selection.temperature.is_finite()) {
            return bad(format!("selection temperature must be finite and > 0, got {}", self.selection.temperature));
        }
        match self.insertion {
            Insertion::TopFraction(f) if !(f > 0.0 && f <= 1.0) => return bad(format!("insertion fraction must be in (0, 1], got {f}")),
            Insertion::TopK(0) => return bad("insertion top-k must be at least 1".into()),
            _ => {}
        }
        if let Some(m) = self.prune_mass
            && !(0.0..1.0).contains(&m)
        {
            return bad(format!("prune_mass must be in [0, 1), got {m}"));
        }
        Ok(())
    }
}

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

/// Samples a worker takes at a time, and how many run between two termination checks.
pub(crate) const CHUNK: usize = 4;

/// The helper threads of one `solve` call and the planner thread's own chunk buffers.
struct Workers<'p, St> {
    pool: &'p Pool<St>,
    local: Local<St>,
}

/// Shuts the pool down when dropped.
struct StopPool<'p, St>(&'p Pool<St>);

impl<St> Drop for StopPool<'_, St> {
    fn drop(&mut self) {
        self.0.shutdown();
    }
}

/// How the expansion of a batch ended.
enum BatchEnd {
    /// Every row was expanded and none is a goal.
    Complete,
    /// Row `row` is the first goal child; rows `..expanded` were expanded.
    Goal { row: usize, expanded: usize },
    /// A stop cut the batch short before any goal.
    Interrupted(StopReason),
}

/// The result of one expansion, as workers hand it back.
pub(crate) struct Expanded<St> {
    child: Option<St>,
    infeasible: Option<Infeasible>,
    goal: bool,
}

/// Candidate children since the last insertion, struct-of-arrays, reserved to `buffer_cap`.
struct Buffer<St> {
    parent: Vec<NodeId>,
    seed: Vec<u64>,
    state: Vec<Option<St>>,
    parent_obs: Vec<f32>,
    actions: Vec<f32>,
    child_obs: Vec<f32>,
    feasible: Vec<bool>,
    novelty: Vec<f32>,
    order: Vec<u32>,
}

impl<St> Buffer<St> {
    fn with_capacity(cap: usize, d: usize, a: usize) -> Self {
        Self {
            parent: Vec::with_capacity(cap),
            seed: Vec::with_capacity(cap),
            state: Vec::with_capacity(cap),
            parent_obs: Vec::with_capacity(cap * d),
            actions: Vec::with_capacity(cap * a),
            child_obs: Vec::with_capacity(cap * d),
            feasible: Vec::with_capacity(cap),
            novelty: Vec::with_capacity(cap),
            order: Vec::with_capacity(cap),
        }
    }

    fn len(&self) -> usize {
        self.parent.len()
    }

    fn clear(&mut self) {
        self.parent.clear();
        self.seed.clear();
        self.state.clear();
        self.parent_obs.clear();
        self.actions.clear();
        self.child_obs.clear();
        self.feasible.clear();
        self.novelty.clear();
    }

    fn samples(&self, d: usize, a: usize) -> Samples<'_> {
        Samples {
            obs_dim: d,
            action_dim: a,
            parent_obs: &self.parent_obs,
            actions: &self.actions,
            child_obs: &self.child_obs,
            feasible: &self.feasible,
        }
    }
}

/// Per-batch scratch, sized to the batch once.
struct Round<St> {
    /// Selected nodes, actions, seeds and what their expansion gave: what workers share.
    rows: Rows<St>,
    obs: Vec<f32>,
    feasible: Vec<bool>,
    novelty: Vec<f32>,
    infeasible: InfeasibleCounts,
    rewards: Vec<f32>,
    rescore_parent: Vec<f32>,
    rescore_feasible: Vec<bool>,
    rescore_novelty: Vec<f32>,
    prune_order: Vec<u32>,
}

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
        let round = Round {
            rows: Rows {
                ids: Vec::with_capacity(b),
                actions: vec![0.0; b * a],
                seeds: vec![0; b],
                child_obs: vec![0.0; b * d],
                results: (0..b).map(|_| None).collect(),
            },
            obs: vec![0.0; b * d],
            feasible: vec![false; b],
            novelty: vec![0.0; b],
            infeasible: InfeasibleCounts::default(),
            rewards: vec![0.0; b],
            rescore_parent: vec![0.0; b * d],
            rescore_feasible: vec![true; b],
            rescore_novelty: vec![0.0; b],
            prune_order: Vec::with_capacity(config.node_capacity),
        };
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
        let sim = &self.sim;
        TreeData::from_tree(&self.tree, |id| {
            if id == NodeId::ROOT {
                return None;
            }
            sim.decode(self.tree.action_at(id)).and_then(|m| serde_json::to_string(&m).ok())
        })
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
        if self.helpers.is_empty() {
            return self.search(termination, observer, None);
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
            self.search(termination, observer, Some(&mut workers))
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
    ) -> Result<Status<S>, Error> {
        let started = Instant::now();
        let base = self.progress.elapsed;
        if self.progress.samples == 0 && self.sim.is_goal(self.tree.root_state()) {
            let plan = Plan { start_obs: self.tree.root_obs().to_vec(), steps: Vec::new(), samples: 0 };
            observer.solution_found(&plan);
            return Ok(Status::Solved(plan));
        }
        let stopped = |reason| match reason {
            StopReason::External => Status::Aborted,
            r => Status::Exhausted(r),
        };
        loop {
            self.progress.elapsed = base + started.elapsed();
            self.progress.nodes = self.tree.len();
            if let Some(reason) = termination.check(&self.progress) {
                return Ok(stopped(reason));
            }
            if self.tree.is_full() {
                return Ok(Status::Exhausted(StopReason::TreeFull));
            }
            let allowance = termination.sample_allowance(&self.progress).max(1);
            let n = (self.config.batch_size as u64).min(allowance) as usize;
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
                    return Ok(stopped(reason));
                }
            }
        }
    }

    /// Selects `n` nodes, acts, expands and goal-checks, asking `poll` between chunks of samples
    /// whether to stop. Counts the samples it keeps (see [`Planner::solve`] for an interrupted
    /// batch) and reports each to the observer.
    fn expand_batch<O: Observer<S>>(
        &mut self,
        n: usize,
        mut poll: impl FnMut() -> Option<StopReason>,
        observer: &mut O,
        workers: Option<&mut Workers<'_, S::State>>,
    ) -> BatchEnd {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.round;
        r.rows.ids.clear();
        for _ in 0..n {
            r.rows.ids.push(self.tree.sample(&mut self.rng));
        }
        for (i, id) in r.rows.ids.iter().enumerate() {
            r.obs[i * d..(i + 1) * d].copy_from_slice(self.tree.obs_at(*id));
        }
        self.policy.act(&r.obs[..n * d], &mut r.rows.actions[..n * a], &mut self.policy_rng);
        for s in &mut r.rows.seeds[..n] {
            *s = self.rng.next_u64();
        }
        let mut stop = None;
        match workers {
            Some(w) if n > CHUNK => {
                // The planner's thread works too, and is the only one that asks `poll` (the
                // termination need not be `Sync`); the pool tells the others to stop.
                let mut poll = || {
                    stop = poll();
                    stop.is_some()
                };
                if !w.pool.run_batch(&mut self.tree, &mut r.rows, n, &mut self.sim, &mut w.local, &mut poll) {
                    // A helper panicked; the scope re-raises its panic once `solve` unwinds.
                    for e in &mut r.rows.results[..n] {
                        *e = None;
                    }
                    return BatchEnd::Interrupted(StopReason::External);
                }
            }
            _ => {
                let (tree, rows) = (&self.tree, &mut r.rows);
                let chunks = rows.ids[..n]
                    .chunks(CHUNK)
                    .zip(rows.actions[..n * a].chunks(CHUNK * a))
                    .zip(rows.seeds[..n].chunks(CHUNK))
                    .zip(rows.child_obs[..n * d].chunks_mut(CHUNK * d))
                    .zip(rows.results[..n].chunks_mut(CHUNK));
                for (k, ((((ids, actions), seeds), obs), out)) in chunks.enumerate() {
                    if k > 0 {
                        stop = poll();
                        if stop.is_some() {
                            break;
                        }
                    }
                    for (i, id) in ids.iter().enumerate() {
                        let raw = &actions[i * a..(i + 1) * a];
                        out[i] = Some(expand_one(&mut self.sim, tree.state_at(*id), raw, seeds[i], &mut obs[i * d..(i + 1) * d]));
                    }
                }
            }
        }
        // Rows expanded past the first unexpanded one are the scheduler's accident, not the
        // batch's: only the prefix is kept, so an interrupted batch keeps what a single thread
        // would have.
        let kept = r.rows.results[..n].iter().position(Option::is_none).unwrap_or(n);
        r.infeasible = InfeasibleCounts::default();
        let mut goal = None;
        for i in 0..kept {
            let e = r.rows.results[i].as_ref().expect("rows before `kept` are expanded");
            r.feasible[i] = e.infeasible.is_none();
            if goal.is_some() {
                // Rows after the goal are expanded and the policy hears of them, but the
                // search ended at the goal: they are not counted.
                continue;
            }
            self.progress.samples += 1;
            let outcome = match e.infeasible {
                None if e.goal => SampleOutcome::Goal,
                None => SampleOutcome::Feasible,
                Some(why) => SampleOutcome::Infeasible(why),
            };
            match e.infeasible {
                None => self.progress.feasible += 1,
                Some(why) => {
                    self.progress.infeasible.add(why);
                    r.infeasible.add(why);
                }
            }
            observer.sample_expanded(r.rows.ids[i], outcome);
            if e.goal {
                goal = Some(i);
            }
        }
        if let Some(row) = goal {
            return BatchEnd::Goal { row, expanded: kept };
        }
        if kept < n {
            for e in &mut r.rows.results[..n] {
                *e = None;
            }
            // `kept < n` only happens when a worker stopped early, which only `poll` causes.
            return BatchEnd::Interrupted(stop.unwrap_or(StopReason::External));
        }
        BatchEnd::Complete
    }

    /// Rewards the policy for every row of the batch that reached the goal, so that each `act`
    /// gets its feedback: the batch's own novelty scores (nothing is trained), or the
    /// environment reward with the goal reward on goal rows.
    fn reward_solving_batch(&mut self, n: usize) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.round;
        if let RewardKind::Novelty = self.config.reward {
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &r.obs[..n * d],
                actions: &r.rows.actions[..n * a],
                child_obs: &r.rows.child_obs[..n * d],
                feasible: &r.feasible[..n],
            };
            self.curiosity.score(samples, &mut r.novelty[..n], &mut self.curiosity_rng);
        }
        for i in 0..n {
            let goal = r.rows.results[i].as_ref().is_some_and(|e| e.goal);
            r.rewards[i] = match self.config.reward {
                RewardKind::Novelty => {
                    let v = r.novelty[i];
                    if !v.is_finite() || (self.config.zero_infeasible && !r.feasible[i]) { 0.0 } else { v }
                }
                RewardKind::Environment { goal: g, .. } if goal => g,
                RewardKind::Environment { step, .. } => step,
            };
        }
        self.policy.feedback(
            Feedback { obs_dim: d, rewards: &r.rewards[..n], next_obs: &r.rows.child_obs[..n * d], feasible: &r.feasible[..n] },
            &mut self.policy_rng,
        );
    }

    /// Buffers the batch, trains and scores curiosity, rewards the policy, and inserts the most
    /// novel children once the adaptive gate passes.
    fn batch_step<O: Observer<S>>(&mut self, n: usize, observer: &mut O) {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let start = self.buffer.len();
        let r = &mut self.round;
        let mut feasible_in_batch = 0usize;
        for i in 0..n {
            let e = r.rows.results[i].take().expect("every row was expanded");
            let feasible = e.infeasible.is_none();
            feasible_in_batch += feasible as usize;
            let b = &mut self.buffer;
            b.parent.push(r.rows.ids[i]);
            b.seed.push(r.rows.seeds[i]);
            b.state.push(e.child);
            b.parent_obs.extend_from_slice(&r.obs[i * d..(i + 1) * d]);
            b.actions.extend_from_slice(&r.rows.actions[i * a..(i + 1) * a]);
            b.child_obs.extend_from_slice(&r.rows.child_obs[i * d..(i + 1) * d]);
            b.feasible.push(feasible);
        }
        let len = self.buffer.len();
        self.buffer.novelty.resize(len, 0.0);
        let train_loss = self.curiosity.train(self.buffer.samples(d, a), &mut self.curiosity_rng);
        {
            let b = &mut self.buffer;
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &b.parent_obs,
                actions: &b.actions,
                child_obs: &b.child_obs,
                feasible: &b.feasible,
            };
            self.curiosity.score(samples, &mut b.novelty, &mut self.curiosity_rng);
            for (v, &f) in b.novelty.iter_mut().zip(&b.feasible) {
                if !v.is_finite() || (self.config.zero_infeasible && !f) {
                    *v = 0.0;
                }
            }
        }
        let b = &self.buffer;
        let (mut sum, mut count) = (0.0f64, 0usize);
        for (v, &f) in b.novelty.iter().zip(&b.feasible) {
            // The paper's infeasible samples score 0 and say nothing about how well H has
            // learned; the released code averages over every sample.
            if f || !self.config.zero_infeasible {
                sum += *v as f64;
                count += 1;
            }
        }
        let mean_novelty = if count > 0 { (sum / count as f64) as f32 } else { 0.0 };

        for i in 0..n {
            r.rewards[i] = match self.config.reward {
                RewardKind::Novelty => b.novelty[start + i],
                RewardKind::Environment { step, .. } => step,
            };
        }
        self.policy.feedback(
            Feedback {
                obs_dim: d,
                rewards: &r.rewards[..n],
                next_obs: &b.child_obs[start * d..len * d],
                feasible: &b.feasible[start..len],
            },
            &mut self.policy_rng,
        );

        let full = len + self.config.batch_size > self.config.buffer_cap;
        let gate = !self.config.adaptive || mean_novelty <= self.curiosity.loss_threshold() || full;
        let mut inserted = 0;
        if gate {
            let before = self.tree.len();
            inserted = self.insert_best(observer);
            self.buffer.clear();
            // P(V) is recomputed when the gate passes, whether or not anything joined the tree:
            // recomputing it only on insertion froze selection on a novel node whose every
            // expansion failed (nothing inserted, so P never moved off it). Recomputing it
            // after every batch instead, gate closed or not, measured worse (three-stack,
            // 40 seeds: median 1,512 against 819), so the gate is where P changes.
            if self.curiosity.learns() {
                self.rescore(0);
            } else if inserted > 0 {
                self.rescore(before);
            }
            if inserted > 0
                && let Some(mass) = self.config.prune_mass
            {
                self.tree.prune_low_probability(mass, &mut self.round.prune_order);
            }
        }
        self.progress.batches += 1;
        self.progress.nodes = self.tree.len();
        self.progress.train_loss = train_loss;
        self.progress.mean_novelty = mean_novelty;
        self.progress.feasible_fraction = feasible_in_batch as f32 / n.max(1) as f32;
        observer.batch_trained(&BatchReport {
            batch: self.progress.batches - 1,
            samples: self.progress.samples,
            nodes: self.tree.len(),
            buffered: self.buffer.len(),
            train_loss,
            mean_novelty,
            feasible_fraction: self.progress.feasible_fraction,
            inserted,
            infeasible: self.round.infeasible,
        });
    }

    /// Moves the most novel feasible candidates into the tree, most novel first.
    fn insert_best<O: Observer<S>>(&mut self, observer: &mut O) -> usize {
        let b = &mut self.buffer;
        b.order.clear();
        b.order.extend((0..b.len() as u32).filter(|&i| b.feasible[i as usize] && b.state[i as usize].is_some()));
        let k = match self.config.insertion {
            Insertion::TopK(k) => k,
            Insertion::TopFraction(f) => ((b.len() as f64 * f as f64).round() as usize).max(1),
        }
        .min(b.order.len());
        let novelty = &b.novelty;
        b.order.sort_unstable_by(|&x, &y| novelty[y as usize].total_cmp(&novelty[x as usize]).then(x.cmp(&y)));
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let batch = self.progress.batches as u32 + 1;
        let mut inserted = 0;
        for j in 0..k {
            let i = b.order[j] as usize;
            let Some(state) = b.state[i].take() else { continue };
            match self.tree.push(
                b.parent[i],
                state,
                &b.child_obs[i * d..(i + 1) * d],
                &b.actions[i * a..(i + 1) * a],
                b.seed[i],
                b.novelty[i],
                batch,
            ) {
                Ok(id) => {
                    inserted += 1;
                    observer.node_added(&self.tree, id);
                }
                // Only a full tree refuses a push: the rest are dropped, and `solve` stops with
                // `StopReason::TreeFull` before the next batch.
                Err(_) => break,
            }
        }
        inserted
    }

    /// Rescores nodes `from..` with the current curiosity module in batched passes of B rows. A
    /// full pass recomputes the selection distribution; a partial one (new nodes of a module
    /// that does not learn) updates their weights in O(log n) each.
    fn rescore(&mut self, from: usize) {
        let (d, a, b) = (self.spec.obs_dim, self.spec.action_dim, self.config.batch_size);
        let n = self.tree.len();
        let r = &mut self.round;
        let mut lo = from;
        while lo < n {
            let hi = (lo + b).min(n);
            let m = hi - lo;
            for (k, i) in (lo..hi).enumerate() {
                let id = NodeId(i as u32);
                let p = self.tree.parent(id).unwrap_or(id);
                r.rescore_parent[k * d..(k + 1) * d].copy_from_slice(self.tree.obs_at(p));
            }
            let samples = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &r.rescore_parent[..m * d],
                actions: &self.tree.all_actions()[lo * a..hi * a],
                child_obs: &self.tree.all_obs()[lo * d..hi * d],
                feasible: &r.rescore_feasible[..m],
            };
            self.curiosity.rescore(samples, &mut r.rescore_novelty[..m], &mut self.curiosity_rng);
            if from == 0 {
                self.tree.novelty_mut()[lo..hi].copy_from_slice(&r.rescore_novelty[..m]);
            } else {
                for (k, i) in (lo..hi).enumerate() {
                    // Rows `from..n` are this tree's nodes, so the id is always known.
                    let _ = self.tree.set_novelty(NodeId(i as u32), r.rescore_novelty[k]);
                }
            }
            lo = hi;
        }
        if from == 0 {
            self.tree.refresh_selection();
        }
    }

    /// The path to the goal child in row `row` of the last batch, re-simulated from the root.
    fn extract_plan(&mut self, row: usize) -> Result<Plan<S>, Error> {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let r = &mut self.round;
        let parent = r.rows.ids[row];
        let mut path = Vec::new();
        self.tree.path_into(parent, &mut path)?;
        // (node reached, raw action, seed, recorded observation) per edge, root first.
        type Edge = (Option<NodeId>, Vec<f32>, u64, Vec<f32>);
        let mut edges: Vec<Edge> = path[1..]
            .iter()
            .map(|&id| (Some(id), self.tree.action_at(id).to_vec(), self.tree.seed_at(id), self.tree.obs_at(id).to_vec()))
            .collect();
        edges.push((
            None,
            r.rows.actions[row * a..(row + 1) * a].to_vec(),
            r.rows.seeds[row],
            r.rows.child_obs[row * d..(row + 1) * d].to_vec(),
        ));
        for e in r.rows.results.iter_mut() {
            *e = None;
        }
        let recorded = edges.iter().map(|(_, raw, seed, obs)| RecordedStep { raw_action: raw, seed: *seed, obs: Some(obs) });
        let root = self.tree.root_state().clone();
        let replayed = replay(&mut self.sim, root, recorded, |_, _| ()).map_err(|e| Error::ReplayDiverged { step: e.step() })?;
        if !replayed.goal_reached {
            return Err(Error::ReplayDiverged { step: edges.len() - 1 });
        }
        let steps = edges
            .into_iter()
            .zip(replayed.steps)
            .map(|((node, raw_action, seed, _), r)| PlanStep {
                node,
                raw_action,
                macro_action: r.macro_action,
                seed,
                state: r.state,
                obs: r.obs,
            })
            .collect();
        Ok(Plan { start_obs: self.tree.root_obs().to_vec(), steps, samples: self.progress.samples })
    }
}

/// Decodes, expands, observes and goal-checks one sample. Non-finite raw actions and non-finite
/// child observations are infeasible outcomes, never panics.
pub(crate) fn expand_one<S: Simulator>(sim: &mut S, state: &S::State, raw: &[f32], seed: u64, obs: &mut [f32]) -> Expanded<S::State> {
    let outcome = if raw.iter().all(|v| v.is_finite()) {
        match sim.decode(raw) {
            Some(m) => sim.expand(state, &m, seed),
            None => Outcome::Infeasible(Infeasible::BadAction),
        }
    } else {
        Outcome::Infeasible(Infeasible::BadAction)
    };
    match outcome {
        Outcome::Child(child) => {
            sim.observe(&child, obs);
            if obs.iter().any(|v| !v.is_finite()) {
                sim.observe(state, obs);
                return Expanded { child: None, infeasible: Some(Infeasible::PhysicsBlowUp), goal: false };
            }
            let goal = sim.is_goal(&child);
            Expanded { child: Some(child), infeasible: None, goal }
        }
        Outcome::Infeasible(why) => {
            sim.observe(state, obs);
            Expanded { child: None, infeasible: Some(why), goal: false }
        }
    }
}
