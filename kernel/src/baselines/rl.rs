//! The deep-RL baselines (vanilla PPO/A2C and PPO-RND): an actor-critic acting in the
//! environment from one current state, with no tree to return to — what CSP adds is exactly
//! what this lacks, so it measures the planner's contribution.

use super::Clock;
use crate::checkpoint::{
    CheckpointError, Restorer, StateCodec, StateStorage, Writer, read_head, read_infeasible, seal, write_head, write_modules,
};
use crate::curiosity::{Curiosity, Samples};
use crate::error::Error;
use crate::observer::{Observer, SampleOutcome};
use crate::plan::{Plan, Status};
use crate::planner::RewardKind;
use crate::planner::expand::{count, expand_one};
use crate::policy::{Feedback, Policy};
use crate::progress::Progress;
use crate::replay::plan_from_edges;
use crate::rng::{PlanRng, stream, unit_f64};
use crate::sim::{InfeasibleCounts, SimSpec, Simulator};
use crate::termination::Termination;
use crate::tree::NodeId;
use rand::Rng;

/// What a [`DrlAgent`] run is configured by apart from its world, networks and seed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct DrlConfig {
    /// The extrinsic reward; must be [`RewardKind::Environment`] (the environment has no
    /// candidate buffer to score novelty against: that is `alpha`'s part).
    pub extrinsic: RewardKind,
    /// The reward is `alpha · extrinsic + (1 − alpha) · novelty` (the supplement's
    /// R_t = α R_e + (1 − α) R_i); 1 is vanilla PPO/A2C, whose curiosity module is then neither
    /// scored nor trained.
    pub alpha: f32,
    /// Probability of a reset to the start state after each macro-action (the paper's 1e-4).
    pub reset_probability: f64,
    /// Transitions per training round of the curiosity module (the planner's B), and per
    /// [`Observer::batch_trained`] report.
    pub batch_size: usize,
    /// Steps of one episode the plan record holds before it grows: the record grows only when an
    /// episode runs longer than every one before it (between resets an episode is a few
    /// thousand steps on average).
    pub episode_reserve: usize,
}

impl DrlConfig {
    /// The paper's vanilla PPO/A2C: the released environment reward (−0.2 per step, +1 at the
    /// goal), α = 1, reset with probability 1e-4, B = 128.
    pub fn vanilla() -> Self {
        Self { extrinsic: RewardKind::RELEASED_ENVIRONMENT, alpha: 1.0, reset_probability: 1e-4, batch_size: 128, episode_reserve: 1 << 14 }
    }

    /// PPO-RND: [`DrlConfig::vanilla`] with the novelty weighted by `1 − alpha`.
    pub fn with_novelty(alpha: f32) -> Self {
        Self { alpha, ..Self::vanilla() }
    }

    fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::InvalidConfig(m));
        if !matches!(self.extrinsic, RewardKind::Environment { step, goal } if step.is_finite() && goal.is_finite()) {
            return bad(format!("the extrinsic reward must be a finite environment reward, got {:?}", self.extrinsic));
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return bad(format!("alpha must be in [0, 1], got {}", self.alpha));
        }
        if !(0.0..=1.0).contains(&self.reset_probability) {
            return bad(format!("reset_probability must be in [0, 1], got {}", self.reset_probability));
        }
        if self.batch_size == 0 {
            return bad("batch_size must be at least 1".into());
        }
        Ok(())
    }
}

/// Transitions since the curiosity module last trained, row-major, reserved to the batch size.
struct Transitions {
    parent_obs: Vec<f32>,
    actions: Vec<f32>,
    child_obs: Vec<f32>,
    before_obs: Vec<f32>,
    feasible: Vec<bool>,
}

/// The current episode (since the start or the last reset) as plan edges: the feasible steps
/// only, since an infeasible one left the world where it was and would not replay.
struct Episode {
    raw: Vec<f32>,
    seeds: Vec<u64>,
    obs: Vec<f32>,
}

/// An actor-critic policy `P` acting in the environment of `S`, rewarded by the environment and
/// (when `alpha < 1`) by the novelty of a curiosity module `C`.
///
/// Each sample: the policy acts on the current state's observation, the macro-action is
/// expanded, and the next state is the child when feasible or the same state when not; the
/// policy hears of the step at once, since its next action is drawn from where this one led. It
/// batches its own update (its rollout: 1,024 transitions in the paper's PPO). After each
/// macro-action the agent is reset to the start state with probability
/// [`DrlConfig::reset_probability`]. The curiosity module scores each transition as it happens
/// and trains on every [`DrlConfig::batch_size`] of them.
///
/// In the [`Feedback`] every row but the goal's is marked feasible, which the actor-critic
/// reads as "the return bootstraps from `next_obs`": in the environment an infeasible
/// macro-action leaves the world where it was and the episode goes on from there, unlike in the
/// planner, where it leads nowhere.
pub struct DrlAgent<S: Simulator, C: Curiosity, P: Policy> {
    sim: S,
    spec: SimSpec,
    config: DrlConfig,
    curiosity: C,
    policy: P,
    root: S::State,
    root_obs: Vec<f32>,
    state: S::State,
    obs: Vec<f32>,
    raw: Vec<f32>,
    child_obs: Vec<f32>,
    /// The child's observation before it settled (the parent's after an infeasible sample).
    before_obs: Vec<f32>,
    transitions: Transitions,
    episode: Episode,
    /// Resets and expansion seeds.
    rng: PlanRng,
    policy_rng: PlanRng,
    curiosity_rng: PlanRng,
    progress: Progress,
    infeasible: InfeasibleCounts,
    resets: u64,
    train_loss: f32,
    /// The master seed (checked when a checkpoint is restored).
    seed: u64,
}

impl<S: Simulator, C: Curiosity, P: Policy> DrlAgent<S, C, P> {
    /// An agent at `root`, with every buffer sized now (the policy's for one row per act, the
    /// curiosity module's for one batch).
    pub fn new(sim: S, mut curiosity: C, mut policy: P, root: S::State, config: DrlConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        let spec = sim.spec();
        let (d, a, b) = (spec.obs_dim, spec.action_dim, config.batch_size);
        if d == 0 || a == 0 {
            return Err(Error::InvalidConfig(format!("simulator has obs_dim {d} and action_dim {a}; both must be positive")));
        }
        let mut root_obs = vec![0.0; d];
        sim.observe(&root, &mut root_obs);
        if root_obs.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidStart("the start state's observation is not finite".into()));
        }
        curiosity.reserve(&spec, b);
        policy.reserve(&spec, 1);
        let e = config.episode_reserve;
        Ok(Self {
            sim,
            config,
            curiosity,
            policy,
            state: root.clone(),
            root,
            obs: root_obs.clone(),
            root_obs,
            raw: vec![0.0; a],
            child_obs: vec![0.0; d],
            before_obs: vec![0.0; d],
            transitions: Transitions {
                parent_obs: Vec::with_capacity(b * d),
                actions: Vec::with_capacity(b * a),
                child_obs: Vec::with_capacity(b * d),
                before_obs: Vec::with_capacity(b * d),
                feasible: Vec::with_capacity(b),
            },
            episode: Episode { raw: Vec::with_capacity(e * a), seeds: Vec::with_capacity(e), obs: Vec::with_capacity(e * d) },
            rng: stream(seed, 0),
            policy_rng: stream(seed, 1),
            curiosity_rng: stream(seed, 2),
            progress: Progress::default(),
            infeasible: InfeasibleCounts::default(),
            resets: 0,
            train_loss: 0.0,
            seed,
            spec,
        })
    }

    /// Counters so far (`nodes` stays 0: there is no tree).
    pub fn progress(&self) -> Progress {
        self.progress
    }

    /// Resets to the start state so far (random ones; the search stops at its first goal).
    pub fn resets(&self) -> u64 {
        self.resets
    }

    /// The configuration.
    pub fn config(&self) -> &DrlConfig {
        &self.config
    }

    /// The simulator.
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// The start state.
    pub fn root_state(&self) -> &S::State {
        &self.root
    }

    /// The start state's observation.
    pub fn root_obs(&self) -> &[f32] {
        &self.root_obs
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

    /// Acts until a goal is reached or `termination` says stop; it may be called again to go on
    /// from where the agent is. Every sample is reported to `observer` from [`NodeId::ROOT`]
    /// (there is no tree). The plan is the current episode's feasible steps, from the start
    /// state to the goal.
    pub fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, Error> {
        let clock = Clock::start(&self.progress);
        if self.progress.samples == 0 && self.sim.is_goal(&self.root) {
            let plan = Plan { start_obs: self.root_obs.clone(), steps: Vec::new(), samples: 0 };
            observer.solution_found(&plan);
            return Ok(Status::Solved(plan));
        }
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let RewardKind::Environment { step, goal } = self.config.extrinsic else {
            return Err(Error::InvalidConfig("the extrinsic reward must be an environment reward".into()));
        };
        let alpha = self.config.alpha;
        loop {
            let n = match clock.allowance(termination, &mut self.progress) {
                Ok(n) => n,
                Err(reason) => return Ok(Status::stopped(reason)),
            };
            for _ in 0..n {
                self.policy.act(&self.obs, &mut self.raw, &mut self.policy_rng);
                let seed = self.rng.next_u64();
                let e = expand_one(&mut self.sim, &self.state, &self.raw, seed, &mut self.child_obs);
                if !e.child.as_ref().is_some_and(|c| self.sim.observe_before_settle(c, &mut self.before_obs)) {
                    self.before_obs.copy_from_slice(&self.obs);
                }
                let outcome = e.outcome();
                count(&mut self.progress, outcome);
                if let SampleOutcome::Infeasible(why) = outcome {
                    self.infeasible.add(why);
                }
                observer.sample_expanded(NodeId::ROOT, outcome);
                let feasible = e.infeasible.is_none();
                let extrinsic = if e.goal { goal } else { step };
                let reward = if alpha < 1.0 { alpha * extrinsic + (1.0 - alpha) * self.novelty(feasible) } else { extrinsic };
                let continues = !e.goal;
                self.policy.feedback(
                    Feedback {
                        obs_dim: d,
                        rewards: std::slice::from_ref(&reward),
                        next_obs: &self.child_obs,
                        feasible: std::slice::from_ref(&continues),
                    },
                    &mut self.policy_rng,
                );
                if e.goal {
                    let plan = self.extract_plan(seed)?;
                    clock.stamp(&mut self.progress);
                    observer.solution_found(&plan);
                    return Ok(Status::Solved(plan));
                }
                if let Some(child) = e.child {
                    self.state = child;
                    self.obs.copy_from_slice(&self.child_obs);
                    self.episode.raw.extend_from_slice(&self.raw[..a]);
                    self.episode.seeds.push(seed);
                    self.episode.obs.extend_from_slice(&self.child_obs);
                }
                if unit_f64(&mut self.rng) < self.config.reset_probability {
                    self.state = self.root.clone();
                    self.obs.copy_from_slice(&self.root_obs);
                    self.episode.raw.clear();
                    self.episode.seeds.clear();
                    self.episode.obs.clear();
                    self.resets += 1;
                }
                if self.progress.samples.is_multiple_of(self.config.batch_size as u64) {
                    self.report(observer);
                }
            }
        }
    }

    /// The novelty of the transition just expanded (0 when the module's score is not finite),
    /// buffered for the module's next training round, which runs once a batch is full.
    fn novelty(&mut self, feasible: bool) -> f32 {
        let (d, a) = (self.spec.obs_dim, self.spec.action_dim);
        let mut novelty = 0.0f32;
        let one = Samples {
            obs_dim: d,
            action_dim: a,
            parent_obs: &self.obs,
            actions: &self.raw,
            child_obs: &self.child_obs,
            before_obs: &self.before_obs,
            feasible: std::slice::from_ref(&feasible),
        };
        self.curiosity.score(one, std::slice::from_mut(&mut novelty), &mut self.curiosity_rng);
        let t = &mut self.transitions;
        t.parent_obs.extend_from_slice(&self.obs);
        t.actions.extend_from_slice(&self.raw);
        t.child_obs.extend_from_slice(&self.child_obs);
        t.before_obs.extend_from_slice(&self.before_obs);
        t.feasible.push(feasible);
        if t.feasible.len() >= self.config.batch_size {
            let batch = Samples {
                obs_dim: d,
                action_dim: a,
                parent_obs: &t.parent_obs,
                actions: &t.actions,
                child_obs: &t.child_obs,
                before_obs: &t.before_obs,
                feasible: &t.feasible,
            };
            self.train_loss = self.curiosity.train(batch, &mut self.curiosity_rng);
            t.parent_obs.clear();
            t.actions.clear();
            t.child_obs.clear();
            t.before_obs.clear();
            t.feasible.clear();
        }
        if novelty.is_finite() { novelty } else { 0.0 }
    }

    fn report<O: Observer<S>>(&mut self, observer: &mut O) {
        super::report_round(
            &mut self.progress,
            &mut self.infeasible,
            self.config.batch_size as u64,
            self.train_loss,
            self.transitions.feasible.len(),
            observer,
        );
    }

    /// The episode's feasible steps and the goal step just expanded, re-simulated from the start.
    fn extract_plan(&mut self, seed: u64) -> Result<Plan<S>, Error> {
        let ep = &self.episode;
        let edges = super::episode_edges(
            (self.spec.obs_dim, self.spec.action_dim),
            &ep.raw,
            &ep.seeds,
            &ep.obs,
            (&self.raw, seed, &self.child_obs),
        );
        plan_from_edges(&mut self.sim, self.root.clone(), &self.root_obs, edges, self.progress.samples)
    }
}

impl<S: StateCodec, C: Curiosity, P: Policy> DrlAgent<S, C, P> {
    /// What must be equal for a checkpoint's search to be this agent's.
    fn identity(&self) -> String {
        serde_json::json!({
            "search": "drl",
            "kernel": env!("CARGO_PKG_VERSION"),
            "seed": self.seed.to_string(),
            "config": self.config,
            "obs_dim": self.spec.obs_dim,
            "action_dim": self.spec.action_dim,
            "curiosity": self.curiosity.name(),
            "policy": self.policy.name(),
        })
        .to_string()
    }

    /// The whole search as a checkpoint ([`crate::checkpoint`]'s format, `meta` stored verbatim
    /// as [`crate::Planner::checkpoint`] does), taken between two `solve` calls, where every
    /// sample is answered: the agent has no batches, so any sample boundary is one a resumed
    /// search continues from exactly. The current state is not stored: it is the end of the
    /// current episode, which the restore replays from the start state (so any simulator can be
    /// checkpointed, whatever its [`StateStorage`]).
    pub fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, Error> {
        let mut w = Writer::new();
        write_head(&mut w, meta, &self.identity(), &self.progress, &[&self.rng, &self.policy_rng, &self.curiosity_rng]);
        w.u64s(&self.infeasible.to_array());
        w.u64(self.resets);
        w.f32(self.train_loss);
        let t = &self.transitions;
        w.f32s(&t.parent_obs);
        w.f32s(&t.actions);
        w.f32s(&t.child_obs);
        w.f32s(&t.before_obs);
        w.bools(&t.feasible);
        w.f32s(&self.episode.raw);
        w.u64s(&self.episode.seeds);
        w.f32s(&self.episode.obs);
        write_modules(&mut w, &self.curiosity, &self.policy)?;
        Ok(seal(&w.buf))
    }

    /// The agent [`DrlAgent::new`] builds from these arguments, continued from `checkpoint`
    /// exactly as the agent that wrote it would have gone on; the curiosity module's and policy's
    /// saved state replaces the weights they were built with. A checkpoint of another search, a
    /// corrupt one, or an episode whose replay does not reproduce its saved observations is an
    /// [`Error::Checkpoint`].
    pub fn resume(sim: S, curiosity: C, policy: P, root: S::State, config: DrlConfig, seed: u64, checkpoint: &[u8]) -> Result<Self, Error> {
        let mut agent = Self::new(sim, curiosity, policy, root, config, seed)?;
        let (d, a) = (agent.spec.obs_dim, agent.spec.action_dim);
        let corrupt = |m: &str| Error::Checkpoint(CheckpointError::Corrupt(m.into()));
        let (mut r, progress, [rng, policy_rng, curiosity_rng]) =
            read_head(checkpoint, &agent.identity(), ["search stream", "policy stream", "curiosity stream"])?;
        let infeasible = read_infeasible(&mut r, "report interval's infeasible counts")?;
        let resets = r.u64("resets")?;
        let train_loss = r.f32("train loss")?;
        let t = Transitions {
            parent_obs: r.f32s("transition parent observations")?,
            actions: r.f32s("transition actions")?,
            child_obs: r.f32s("transition observations")?,
            before_obs: r.f32s("transition observations before settling")?,
            feasible: r.bools("transition feasibility")?,
        };
        let n = t.feasible.len();
        let rows = |v: &[f32], w: usize| Some(v.len()) == n.checked_mul(w);
        if n >= agent.config.batch_size
            || !rows(&t.parent_obs, d)
            || !rows(&t.actions, a)
            || !rows(&t.child_obs, d)
            || !rows(&t.before_obs, d)
        {
            return Err(corrupt("transition columns of different lengths, or a whole batch untrained"));
        }
        let ep = Episode { raw: r.f32s("episode actions")?, seeds: r.u64s("episode seeds")?, obs: r.f32s("episode observations")? };
        let k = ep.seeds.len();
        if Some(ep.raw.len()) != k.checked_mul(a) || Some(ep.obs.len()) != k.checked_mul(d) {
            return Err(corrupt("episode columns of different lengths"));
        }
        let curiosity_state = r.bytes("curiosity state")?;
        let policy_state = r.bytes("policy state")?;
        r.finish("the checkpoint")?;
        // Every step of the episode was a feasible child of the one before.
        let mut replay = Restorer::new(StateStorage::Replayed, &[], d);
        let mut state = agent.root.clone();
        for i in 0..k {
            state = replay.state(&mut agent.sim, &state, i, ep.seeds[i], &ep.raw[i * a..(i + 1) * a], &ep.obs[i * d..(i + 1) * d])?;
        }
        agent.curiosity.load_state(curiosity_state)?;
        agent.policy.load_state(policy_state)?;
        // Nothing below can fail.
        if k > 0 {
            agent.obs.copy_from_slice(&ep.obs[(k - 1) * d..]);
        }
        agent.state = state;
        agent.transitions.parent_obs.extend_from_slice(&t.parent_obs);
        agent.transitions.actions.extend_from_slice(&t.actions);
        agent.transitions.child_obs.extend_from_slice(&t.child_obs);
        agent.transitions.before_obs.extend_from_slice(&t.before_obs);
        agent.transitions.feasible.extend_from_slice(&t.feasible);
        agent.episode.raw.extend_from_slice(&ep.raw);
        agent.episode.seeds.extend_from_slice(&ep.seeds);
        agent.episode.obs.extend_from_slice(&ep.obs);
        agent.progress = progress;
        agent.rng = rng;
        agent.policy_rng = policy_rng;
        agent.curiosity_rng = curiosity_rng;
        agent.infeasible = infeasible;
        agent.resets = resets;
        agent.train_loss = train_loss;
        Ok(agent)
    }
}
