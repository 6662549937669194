//! The paper's HER baseline done so that it can learn: DDPG (a deterministic actor and a critic
//! Q(s, g, a)) trained on hindsight-relabelled replay (Andrychowicz et al. 2017, the "future"
//! strategy), with a goal-conditioned sparse reward computed from the goal each transition
//! actually reached. The released code's HER could not learn from anything: its reward ignored
//! the goal (so relabelling changed nothing) and its critic targets were clipped to at most 0
//! while its rewards were positive.
//!
//! The goal space is the task's own ([`GoalConditioned`]): the real goal is one point of it, and
//! every achieved goal is another, so a trajectory that failed the task still succeeded at the
//! goals it reached — what HER learns from. The reward of a transition for goal `g` is 0 when
//! the *next* state's achieved goal meets `g` and −1 otherwise (the HER paper's reward); meeting
//! it ends that goal's episode (`done`), so returns lie in [−1/(1−γ), 0] and that is exactly the
//! range the critic's targets are clipped to.
//!
//! Sample accounting is the other baselines': one sample per macro-action attempt, feasible or
//! not, an exact cap through [`Termination::sample_allowance`], a stop at the first state where
//! [`Simulator::is_goal`] holds, and a plan re-simulated from the start before it is reported.
//! Unlike PPO's reset with probability 10^-4, HER is episodic by construction (hindsight needs
//! an episode's future): the agent returns to the start state every
//! [`HerConfig::episode_len`] macro-actions, as the HER paper's environments do.
//!
//! A run checkpoints between `solve` calls ([`Her::checkpoint`], [`Her::resume`]): networks,
//! optimisers, normalisers, the filled part of the replay ring, the current episode, every
//! random stream and the counters. The current state is not stored but replayed from the start
//! state along the episode's feasible steps, so any simulator can be checkpointed.

use super::Clock;
use crate::checkpoint::{CheckpointError, Reader, Writer, read_head, read_infeasible, same_bits, seal, write_head};
use crate::error::Error;
use crate::nn::adam::AdamConfig;
use crate::nn::ddpg::Ddpg;
use crate::nn::norm::RunningNorm;
use crate::observer::{Observer, SampleOutcome};
use crate::plan::{Plan, Status};
use crate::planner::expand::{count, expand_one};
use crate::progress::Progress;
use crate::replay::plan_from_edges;
use crate::rng::{PlanRng, below, normal_f32, stream, uniform_f32, unit_f64};
use crate::sim::{GoalConditioned, InfeasibleCounts, SimSpec};
use crate::termination::Termination;
use crate::tree::NodeId;
use rand::Rng;

/// The reward of a transition whose next state meets its goal.
pub const REWARD_MET: f32 = 0.0;
/// The reward of every other transition.
pub const REWARD_NOT_MET: f32 = -1.0;

/// What a [`Her`] run is configured by apart from its world and seed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct HerConfig {
    /// Hidden widths of the actor and of the critic (ReLU).
    pub hidden: Vec<usize>,
    /// Macro-actions per episode; the agent returns to the start state after each.
    pub episode_len: usize,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Gradient steps (critic and actor) after each episode, followed by one target update.
    pub updates_per_episode: usize,
    /// Episodes the replay buffer holds (allocated at construction); the oldest is overwritten.
    pub buffer_episodes: usize,
    /// Relabelled goals per real one: a sampled transition's goal is replaced by a future
    /// achieved goal of its episode with probability k / (k + 1).
    pub relabel_k: usize,
    /// Discount.
    pub gamma: f32,
    /// Target networks keep this share of themselves at each update.
    pub polyak: f32,
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    pub critic_lr: f64,
    /// Weight of the mean squared action in the actor's loss.
    pub action_l2: f32,
    /// Standard deviation of the Gaussian noise added to the actor's action.
    pub noise_eps: f32,
    /// Probability of a uniformly random action instead of the actor's.
    pub random_eps: f64,
    /// Normalised observations and goals are clipped to ± this many standard deviations.
    pub norm_clip: f32,
}

impl HerConfig {
    /// The HER paper's DDPG (3 × 256 ReLU, batch 256, Adam 1e-3, γ 0.98, polyak 0.95, noise
    /// 0.2, random actions 0.3, action penalty 1, future strategy with k = 4, inputs clipped
    /// at 5 σ; 40 updates per two 50-step episodes) with a buffer of 2,000 episodes (10^5
    /// transitions) instead of 10^6, so that it is allocated once without dominating memory.
    pub fn paper() -> Self {
        Self {
            hidden: vec![256, 256, 256],
            episode_len: 50,
            batch_size: 256,
            updates_per_episode: 20,
            buffer_episodes: 2_000,
            relabel_k: 4,
            gamma: 0.98,
            polyak: 0.95,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            action_l2: 1.0,
            noise_eps: 0.2,
            random_eps: 0.3,
            norm_clip: 5.0,
        }
    }

    /// The lowest return the reward allows, −1/(1 − γ): every step unmet forever.
    pub fn min_return(&self) -> f32 {
        REWARD_NOT_MET / (1.0 - self.gamma)
    }

    /// Probability that a sampled transition's goal is relabelled, k / (k + 1).
    pub fn relabel_probability(&self) -> f64 {
        1.0 - 1.0 / (1.0 + self.relabel_k as f64)
    }

    fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::InvalidConfig(m));
        if self.episode_len == 0 || self.batch_size == 0 || self.buffer_episodes == 0 {
            return bad(format!(
                "episode_len ({}), batch_size ({}) and buffer_episodes ({}) must be positive",
                self.episode_len, self.batch_size, self.buffer_episodes
            ));
        }
        if self.gamma.is_nan() || self.gamma <= 0.0 || self.gamma >= 1.0 {
            return bad(format!("gamma must be in (0, 1), got {}", self.gamma));
        }
        if !(0.0..=1.0).contains(&self.polyak) {
            return bad(format!("polyak must be in [0, 1], got {}", self.polyak));
        }
        if !(0.0..=1.0).contains(&self.random_eps) {
            return bad(format!("random_eps must be in [0, 1], got {}", self.random_eps));
        }
        let finite = [self.actor_lr, self.critic_lr, self.action_l2 as f64, self.noise_eps as f64, self.norm_clip as f64];
        if finite.iter().any(|v| !v.is_finite() || *v < 0.0) || self.norm_clip <= 0.0 {
            return bad("learning rates, action_l2 and noise_eps must be finite and non-negative, norm_clip positive".into());
        }
        Ok(())
    }
}

/// Complete episodes, `episode_len` transitions each, in a ring allocated once.
struct Replay {
    t: usize,
    d: usize,
    gd: usize,
    a: usize,
    capacity: usize,
    len: usize,
    next: usize,
    /// `(t + 1) × d` observations per episode.
    obs: Vec<f32>,
    /// `(t + 1) × gd` achieved goals per episode.
    ag: Vec<f32>,
    /// `t × a` raw actions per episode.
    actions: Vec<f32>,
}

impl Replay {
    fn new(capacity: usize, t: usize, d: usize, gd: usize, a: usize) -> Self {
        Self {
            t,
            d,
            gd,
            a,
            capacity,
            len: 0,
            next: 0,
            obs: vec![0.0; capacity * (t + 1) * d],
            ag: vec![0.0; capacity * (t + 1) * gd],
            actions: vec![0.0; capacity * t * a],
        }
    }

    fn push(&mut self, obs: &[f32], ag: &[f32], actions: &[f32]) {
        let (t, d, gd, a, e) = (self.t, self.d, self.gd, self.a, self.next);
        self.obs[e * (t + 1) * d..(e + 1) * (t + 1) * d].copy_from_slice(obs);
        self.ag[e * (t + 1) * gd..(e + 1) * (t + 1) * gd].copy_from_slice(ag);
        self.actions[e * t * a..(e + 1) * t * a].copy_from_slice(actions);
        self.next = (e + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    fn obs(&self, e: usize, step: usize) -> &[f32] {
        let at = (e * (self.t + 1) + step) * self.d;
        &self.obs[at..at + self.d]
    }

    fn ag(&self, e: usize, step: usize) -> &[f32] {
        let at = (e * (self.t + 1) + step) * self.gd;
        &self.ag[at..at + self.gd]
    }

    fn action(&self, e: usize, step: usize) -> &[f32] {
        let at = (e * self.t + step) * self.a;
        &self.actions[at..at + self.a]
    }
}

/// One minibatch of relabelled transitions, raw and normalised, sized once.
struct Batch {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    goals: Vec<f32>,
    next_ag: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    done: Vec<f32>,
    /// (episode, step, future step or `None` for the real goal) per row.
    source: Vec<(usize, usize, Option<usize>)>,
    x: Vec<f32>,
    next_x: Vec<f32>,
    targets: Vec<f32>,
}

/// One relabelled transition of the last minibatch, as [`Her::relabelled_batch`] shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relabelled<'a> {
    /// Index of the stored episode it came from.
    pub episode: usize,
    /// Its step within the episode.
    pub step: usize,
    /// The later step whose achieved goal became its goal, or `None` for the task's goal.
    pub future: Option<usize>,
    /// The goal it is trained for.
    pub goal: &'a [f32],
    /// The goal its next state achieved.
    pub next_achieved: &'a [f32],
    /// Its reward: [`REWARD_MET`] when `next_achieved` meets `goal`, else [`REWARD_NOT_MET`].
    pub reward: f32,
    /// Whether the goal was met (its bootstrap term is then dropped).
    pub done: bool,
}

/// The current episode: every transition for the replay buffer, and the feasible steps alone
/// as plan edges (an infeasible one left the world where it was and would not replay).
struct Episode {
    step: usize,
    obs: Vec<f32>,
    ag: Vec<f32>,
    actions: Vec<f32>,
    plan_raw: Vec<f32>,
    plan_seeds: Vec<u64>,
    plan_obs: Vec<f32>,
}

/// DDPG + hindsight experience replay acting in the environment of a goal-conditioned world.
///
/// Each sample: the actor acts on the normalised observation and task goal (with Gaussian noise,
/// or a uniformly random action with probability [`HerConfig::random_eps`]), the raw action is
/// expanded, and the next state is the child when feasible or the same state when not. After
/// [`HerConfig::episode_len`] samples the episode is stored, the normalisers are updated, the
/// networks take [`HerConfig::updates_per_episode`] gradient steps on relabelled minibatches,
/// the targets move once, and the agent returns to the start state.
pub struct Her<S: GoalConditioned> {
    sim: S,
    spec: SimSpec,
    config: HerConfig,
    nets: Ddpg<f32>,
    gd: usize,
    root: S::State,
    root_obs: Vec<f32>,
    root_ag: Vec<f32>,
    desired: Vec<f32>,
    state: S::State,
    obs: Vec<f32>,
    ag: Vec<f32>,
    raw: Vec<f32>,
    child_obs: Vec<f32>,
    child_ag: Vec<f32>,
    /// One actor input row: normalised observation, normalised goal.
    input: Vec<f32>,
    episode: Episode,
    replay: Replay,
    batch: Batch,
    obs_norm: RunningNorm,
    goal_norm: RunningNorm,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    /// Expansion seeds.
    rng: PlanRng,
    /// Exploration noise and random actions.
    explore_rng: PlanRng,
    /// Minibatch sampling and relabelling.
    replay_rng: PlanRng,
    progress: Progress,
    infeasible: InfeasibleCounts,
    episodes: u64,
    critic_loss: f32,
    actor_loss: f32,
    /// The master seed (checked when a checkpoint is restored).
    seed: u64,
}

impl<S: GoalConditioned> Her<S> {
    /// An agent at `root`, networks drawn from `seed`, with every buffer (the replay ring
    /// included) allocated now.
    pub fn new(sim: S, root: S::State, config: HerConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        let spec = sim.spec();
        let (d, a, gd) = (spec.obs_dim, spec.action_dim, sim.goal_dim());
        if d == 0 || a == 0 || gd == 0 {
            return Err(Error::InvalidConfig(format!("simulator has obs_dim {d}, action_dim {a} and goal_dim {gd}; all must be positive")));
        }
        let mut root_obs = vec![0.0; d];
        sim.observe(&root, &mut root_obs);
        let mut root_ag = vec![0.0; gd];
        sim.achieved_goal(&root, &mut root_ag);
        let mut desired = vec![0.0; gd];
        sim.desired_goal(&mut desired);
        if root_obs.iter().chain(&root_ag).any(|v| !v.is_finite()) {
            return Err(Error::InvalidStart("the start state's observation or achieved goal is not finite".into()));
        }
        if desired.iter().any(|v| v.is_nan()) {
            return Err(Error::InvalidConfig("the task's desired goal is not a number".into()));
        }
        let (t, b) = (config.episode_len, config.batch_size);
        let adam = |lr: f64| AdamConfig::with_lr(lr);
        let nets = Ddpg::new(d + gd, a, &config.hidden, adam(config.actor_lr), adam(config.critic_lr), b, &mut stream(seed, 3))?;
        let mut episode = Episode {
            step: 0,
            obs: vec![0.0; (t + 1) * d],
            ag: vec![0.0; (t + 1) * gd],
            actions: vec![0.0; t * a],
            plan_raw: Vec::with_capacity(t * a),
            plan_seeds: Vec::with_capacity(t),
            plan_obs: Vec::with_capacity(t * d),
        };
        episode.obs[..d].copy_from_slice(&root_obs);
        episode.ag[..gd].copy_from_slice(&root_ag);
        Ok(Self {
            replay: Replay::new(config.buffer_episodes, t, d, gd, a),
            batch: Batch {
                obs: vec![0.0; b * d],
                next_obs: vec![0.0; b * d],
                goals: vec![0.0; b * gd],
                next_ag: vec![0.0; b * gd],
                actions: vec![0.0; b * a],
                rewards: vec![0.0; b],
                done: vec![0.0; b],
                source: vec![(0, 0, None); b],
                x: vec![0.0; b * (d + gd)],
                next_x: vec![0.0; b * (d + gd)],
                targets: vec![0.0; b],
            },
            obs_norm: RunningNorm::new(d, config.norm_clip),
            goal_norm: RunningNorm::new(gd, config.norm_clip),
            sum: vec![0.0; d.max(gd)],
            sum_sq: vec![0.0; d.max(gd)],
            nets,
            gd,
            state: root.clone(),
            root,
            obs: root_obs.clone(),
            ag: root_ag.clone(),
            root_obs,
            root_ag,
            desired,
            raw: vec![0.0; a],
            child_obs: vec![0.0; d],
            child_ag: vec![0.0; gd],
            input: vec![0.0; d + gd],
            episode,
            rng: stream(seed, 0),
            explore_rng: stream(seed, 1),
            replay_rng: stream(seed, 2),
            progress: Progress::default(),
            infeasible: InfeasibleCounts::default(),
            episodes: 0,
            critic_loss: 0.0,
            actor_loss: 0.0,
            seed,
            config,
            spec,
            sim,
        })
    }

    /// Counters so far (`nodes` stays 0: there is no tree).
    pub fn progress(&self) -> Progress {
        self.progress
    }

    /// Complete episodes so far.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The configuration.
    pub fn config(&self) -> &HerConfig {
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

    /// The networks.
    pub fn nets(&self) -> &Ddpg<f32> {
        &self.nets
    }

    /// The critic's and the actor's loss at the last gradient step (0 before the first).
    pub fn losses(&self) -> (f32, f32) {
        (self.critic_loss, self.actor_loss)
    }

    /// Acts until a goal is reached or `termination` says stop; it may be called again to go on
    /// from where the agent is. Every sample is reported to `observer` from [`NodeId::ROOT`]
    /// (there is no tree), and every episode's training as a batch. The plan is the current
    /// episode's feasible steps, from the start state to the goal.
    pub fn solve<T: Termination, O: Observer<S>>(&mut self, termination: &T, observer: &mut O) -> Result<Status<S>, Error> {
        let clock = Clock::start(&self.progress);
        if self.progress.samples == 0 && self.sim.is_goal(&self.root) {
            let plan = Plan { start_obs: self.root_obs.clone(), steps: Vec::new(), samples: 0 };
            observer.solution_found(&plan);
            return Ok(Status::Solved(plan));
        }
        let (d, a, gd) = (self.spec.obs_dim, self.spec.action_dim, self.gd);
        loop {
            let n = match clock.allowance(termination, &mut self.progress) {
                Ok(n) => n,
                Err(reason) => return Ok(Status::stopped(reason)),
            };
            for _ in 0..n {
                self.choose_action();
                let seed = self.rng.next_u64();
                let e = expand_one(&mut self.sim, &self.state, &self.raw, seed, &mut self.child_obs);
                let outcome = e.outcome();
                count(&mut self.progress, outcome);
                if let SampleOutcome::Infeasible(why) = outcome {
                    self.infeasible.add(why);
                }
                observer.sample_expanded(NodeId::ROOT, outcome);
                if e.goal {
                    let plan = self.extract_plan(seed)?;
                    clock.stamp(&mut self.progress);
                    observer.solution_found(&plan);
                    return Ok(Status::Solved(plan));
                }
                match e.child {
                    Some(child) => {
                        self.sim.achieved_goal(&child, &mut self.child_ag);
                        self.state = child;
                        let ep = &mut self.episode;
                        ep.plan_raw.extend_from_slice(&self.raw);
                        ep.plan_seeds.push(seed);
                        ep.plan_obs.extend_from_slice(&self.child_obs);
                    }
                    None => self.child_ag.copy_from_slice(&self.ag),
                }
                if self.child_ag.iter().any(|v| !v.is_finite()) {
                    // A goal the normaliser cannot take: keep the last finite one rather than
                    // poison the networks' inputs.
                    self.child_ag.copy_from_slice(&self.ag);
                }
                let ep = &mut self.episode;
                let t = ep.step;
                ep.actions[t * a..(t + 1) * a].copy_from_slice(&self.raw);
                ep.obs[(t + 1) * d..(t + 2) * d].copy_from_slice(&self.child_obs);
                ep.ag[(t + 1) * gd..(t + 2) * gd].copy_from_slice(&self.child_ag);
                ep.step += 1;
                self.obs.copy_from_slice(&self.child_obs);
                self.ag.copy_from_slice(&self.child_ag);
                if self.episode.step == self.config.episode_len {
                    self.end_episode(observer);
                }
            }
        }
    }

    /// The actor's action for the current observation and the task's goal, explored: Gaussian
    /// noise clipped to [−1, 1], or with probability `random_eps` a uniform action.
    fn choose_action(&mut self) {
        let d = self.spec.obs_dim;
        let (xo, xg) = self.input.split_at_mut(d);
        self.obs_norm.apply(&self.obs, xo);
        self.goal_norm.apply(&self.desired, xg);
        let mu = self.nets.act(&self.input, 1);
        let eps = self.config.noise_eps;
        for (r, &m) in self.raw.iter_mut().zip(mu) {
            *r = (m + eps * normal_f32(&mut self.explore_rng)).clamp(-1.0, 1.0);
        }
        if unit_f64(&mut self.explore_rng) < self.config.random_eps {
            for r in self.raw.iter_mut() {
                *r = uniform_f32(&mut self.explore_rng, -1.0, 1.0);
            }
        }
    }

    /// Stores the episode, trains, and starts the next one from the start state.
    fn end_episode<O: Observer<S>>(&mut self, observer: &mut O) {
        let (d, gd) = (self.spec.obs_dim, self.gd);
        self.replay.push(&self.episode.obs, &self.episode.ag, &self.episode.actions);
        update_norm(&mut self.obs_norm, &self.episode.obs, d, &mut self.sum, &mut self.sum_sq);
        update_norm(&mut self.goal_norm, &self.episode.ag, gd, &mut self.sum, &mut self.sum_sq);
        for _ in 0..self.config.updates_per_episode {
            self.sample_batch();
            self.gradient_step();
        }
        if self.config.updates_per_episode > 0 {
            self.nets.update_targets(self.config.polyak);
        }
        self.episodes += 1;
        self.report(observer);
        let ep = &mut self.episode;
        ep.step = 0;
        ep.obs[..d].copy_from_slice(&self.root_obs);
        ep.ag[..gd].copy_from_slice(&self.root_ag);
        ep.plan_raw.clear();
        ep.plan_seeds.clear();
        ep.plan_obs.clear();
        self.state = self.root.clone();
        self.obs.copy_from_slice(&self.root_obs);
        self.ag.copy_from_slice(&self.root_ag);
    }

    /// Draws a minibatch of stored transitions, relabelling each one's goal with probability
    /// k/(k+1) to the achieved goal of a uniformly chosen later step of its episode (the
    /// "future" strategy), and computes each reward from the next state's achieved goal against
    /// the goal it ends up with. Nothing is drawn before the first episode is stored.
    fn sample_batch(&mut self) {
        let (d, a, gd, t) = (self.spec.obs_dim, self.spec.action_dim, self.gd, self.config.episode_len);
        if self.replay.len == 0 {
            return;
        }
        let p = self.config.relabel_probability();
        let bt = &mut self.batch;
        for b in 0..self.config.batch_size {
            let e = below(&mut self.replay_rng, self.replay.len);
            let step = below(&mut self.replay_rng, t);
            let future = (unit_f64(&mut self.replay_rng) < p).then(|| step + 1 + below(&mut self.replay_rng, t - step));
            let goal = &mut bt.goals[b * gd..(b + 1) * gd];
            match future {
                Some(f) => goal.copy_from_slice(self.replay.ag(e, f)),
                None => goal.copy_from_slice(&self.desired),
            }
            let next_ag = &mut bt.next_ag[b * gd..(b + 1) * gd];
            next_ag.copy_from_slice(self.replay.ag(e, step + 1));
            let met = self.sim.goal_met(next_ag, goal);
            bt.rewards[b] = if met { REWARD_MET } else { REWARD_NOT_MET };
            bt.done[b] = if met { 1.0 } else { 0.0 };
            bt.obs[b * d..(b + 1) * d].copy_from_slice(self.replay.obs(e, step));
            bt.next_obs[b * d..(b + 1) * d].copy_from_slice(self.replay.obs(e, step + 1));
            bt.actions[b * a..(b + 1) * a].copy_from_slice(self.replay.action(e, step));
            bt.source[b] = (e, step, future);
        }
    }

    /// One critic step against clipped targets, then one actor step, on the last minibatch.
    fn gradient_step(&mut self) {
        if self.replay.len == 0 {
            return;
        }
        let (d, gd, rows) = (self.spec.obs_dim, self.gd, self.config.batch_size);
        let bt = &mut self.batch;
        for b in 0..rows {
            let goal = &bt.goals[b * gd..(b + 1) * gd];
            for (x, obs) in [(&mut bt.x, &bt.obs), (&mut bt.next_x, &bt.next_obs)] {
                let (xo, xg) = x[b * (d + gd)..(b + 1) * (d + gd)].split_at_mut(d);
                self.obs_norm.apply(&obs[b * d..(b + 1) * d], xo);
                self.goal_norm.apply(goal, xg);
            }
        }
        let c = &self.config;
        self.nets.targets(&bt.next_x, &bt.rewards, &bt.done, rows, c.gamma, c.min_return(), REWARD_MET / (1.0 - c.gamma), &mut bt.targets);
        self.critic_loss = self.nets.critic_loss(&bt.x, &bt.actions, &bt.targets, rows);
        self.nets.step_critic();
        self.actor_loss = self.nets.actor_loss(&bt.x, rows, c.action_l2);
        self.nets.step_actor();
    }

    /// Draws a fresh relabelled minibatch (without training on it) and returns its rows: how
    /// tests check that every reward is the goal test of the goal it ends up with. Empty before
    /// the first episode is stored.
    pub fn relabelled_batch(&mut self) -> Vec<Relabelled<'_>> {
        if self.replay.len == 0 {
            return Vec::new();
        }
        self.sample_batch();
        let (gd, bt) = (self.gd, &self.batch);
        (0..self.config.batch_size)
            .map(|b| Relabelled {
                episode: bt.source[b].0,
                step: bt.source[b].1,
                future: bt.source[b].2,
                goal: &bt.goals[b * gd..(b + 1) * gd],
                next_achieved: &bt.next_ag[b * gd..(b + 1) * gd],
                reward: bt.rewards[b],
                done: bt.done[b] != 0.0,
            })
            .collect()
    }

    /// The achieved goal of stored episode `episode` at `step` (0 = its start), or `None` when
    /// there is no such episode or step.
    pub fn stored_achieved_goal(&self, episode: usize, step: usize) -> Option<&[f32]> {
        (episode < self.replay.len && step <= self.config.episode_len).then(|| self.replay.ag(episode, step))
    }

    fn report<O: Observer<S>>(&mut self, observer: &mut O) {
        super::report_round(
            &mut self.progress,
            &mut self.infeasible,
            self.config.episode_len as u64,
            self.critic_loss,
            self.replay.len,
            observer,
        );
    }

    /// The episode's feasible steps and the goal step just expanded, re-simulated from the start.
    fn extract_plan(&mut self, seed: u64) -> Result<Plan<S>, Error> {
        let ep = &self.episode;
        let edges = super::episode_edges(
            (self.spec.obs_dim, self.spec.action_dim),
            &ep.plan_raw,
            &ep.plan_seeds,
            &ep.plan_obs,
            (&self.raw, seed, &self.child_obs),
        );
        plan_from_edges(&mut self.sim, self.root.clone(), &self.root_obs, edges, self.progress.samples)
    }
}

impl<S: GoalConditioned> Her<S> {
    /// What must be equal for a checkpoint's search to be this agent's.
    fn identity(&self) -> String {
        serde_json::json!({
            "search": "her",
            "kernel": env!("CARGO_PKG_VERSION"),
            "seed": self.seed.to_string(),
            "config": self.config,
            "obs_dim": self.spec.obs_dim,
            "action_dim": self.spec.action_dim,
            "goal_dim": self.gd,
        })
        .to_string()
    }

    /// The whole search as a checkpoint ([`crate::checkpoint`]'s format, `meta` stored verbatim
    /// as [`crate::Planner::checkpoint`] does), taken between two `solve` calls: training runs
    /// inside the sample that ends an episode, so any sample boundary is one a resumed search
    /// continues from exactly. Only the replay ring's filled episodes and the current episode's
    /// filled rows are written (the rest is never read before it is overwritten), and the
    /// current state not at all: the restore replays the episode's feasible steps.
    pub fn checkpoint(&self, meta: &[u8]) -> Result<Vec<u8>, Error> {
        let (d, a, gd, t) = (self.spec.obs_dim, self.spec.action_dim, self.gd, self.config.episode_len);
        let mut w = Writer::new();
        write_head(&mut w, meta, &self.identity(), &self.progress, &[&self.rng, &self.explore_rng, &self.replay_rng]);
        w.u64s(&self.infeasible.to_array());
        w.u64(self.episodes);
        w.f32(self.critic_loss);
        w.f32(self.actor_loss);
        for norm in [&self.obs_norm, &self.goal_norm] {
            w.f64s(norm.mean());
            w.f64s(norm.var());
            w.f64(norm.count());
        }
        self.nets.write_state(&mut w);
        let rp = &self.replay;
        w.u64(rp.len as u64);
        w.u64(rp.next as u64);
        w.f32s(&rp.obs[..rp.len * (t + 1) * d]);
        w.f32s(&rp.ag[..rp.len * (t + 1) * gd]);
        w.f32s(&rp.actions[..rp.len * t * a]);
        let ep = &self.episode;
        w.u64(ep.step as u64);
        w.f32s(&ep.obs[..(ep.step + 1) * d]);
        w.f32s(&ep.ag[..(ep.step + 1) * gd]);
        w.f32s(&ep.actions[..ep.step * a]);
        w.f32s(&ep.plan_raw);
        w.u64s(&ep.plan_seeds);
        w.f32s(&ep.plan_obs);
        Ok(seal(&w.buf))
    }

    /// The agent [`Her::new`] builds from these arguments, continued from `checkpoint` exactly as
    /// the agent that wrote it would have gone on. A checkpoint of another search, a corrupt one,
    /// or an episode whose replay does not reproduce its saved observations is an
    /// [`Error::Checkpoint`]; nothing read is trusted to fit before its length is checked.
    pub fn resume(sim: S, root: S::State, config: HerConfig, seed: u64, checkpoint: &[u8]) -> Result<Self, Error> {
        let mut her = Self::new(sim, root, config, seed)?;
        let (d, a, gd, t) = (her.spec.obs_dim, her.spec.action_dim, her.gd, her.config.episode_len);
        let corrupt = |m: String| Error::Checkpoint(CheckpointError::Corrupt(m));
        let (mut r, progress, [rng, explore_rng, replay_rng]) =
            read_head(checkpoint, &her.identity(), ["expansion stream", "exploration stream", "replay stream"])?;
        let infeasible = read_infeasible(&mut r, "report interval's infeasible counts")?;
        let episodes = r.u64("episodes")?;
        let critic_loss = r.f32("critic loss")?;
        let actor_loss = r.f32("actor loss")?;
        let clip = her.config.norm_clip;
        let obs_norm = read_norm(&mut r, d, clip, "observation normaliser")?;
        let goal_norm = read_norm(&mut r, gd, clip, "goal normaliser")?;
        her.nets.read_state(&mut r)?;
        // Lengths in whole rows: `n` rows of `w` values, or None when that overflows.
        let rows = |v: &[f32], n: usize, w: usize| Some(v.len()) == n.checked_mul(w);
        let capacity = her.replay.capacity;
        let (len, next) = (r.usize("replay length")?, r.usize("replay position")?);
        // Every finished episode was pushed once, so the ring's fill and write position follow
        // from the episode count.
        let pushed = usize::try_from(episodes).unwrap_or(usize::MAX);
        if len != pushed.min(capacity) || next != pushed % capacity {
            return Err(corrupt(format!("replay ring of {len} episodes at {next} after {episodes} episodes in a capacity of {capacity}")));
        }
        let (r_obs, r_ag, r_actions) = (r.f32s("replay observations")?, r.f32s("replay achieved goals")?, r.f32s("replay actions")?);
        let episode_rows = |e: usize| e.checked_mul(t + 1);
        if episode_rows(len).is_none_or(|n| !rows(&r_obs, n, d) || !rows(&r_ag, n, gd)) || !rows(&r_actions, len.saturating_mul(t), a) {
            return Err(corrupt("replay columns do not hold its episodes".into()));
        }
        let step = r.usize("episode step")?;
        // One sample per step, plus the goal's when the last `solve` ended at one (its step is
        // not counted: the episode ended there).
        let spent = episodes.checked_mul(t as u64).and_then(|n| n.checked_add(step as u64));
        if step >= t || spent.and_then(|n| progress.samples.checked_sub(n)).is_none_or(|extra| extra > 1) {
            return Err(corrupt(format!("episode step {step} of {t} after {episodes} episodes and {} samples", progress.samples)));
        }
        let (e_obs, e_ag, e_actions) = (r.f32s("episode observations")?, r.f32s("episode achieved goals")?, r.f32s("episode actions")?);
        if !rows(&e_obs, step + 1, d) || !rows(&e_ag, step + 1, gd) || !rows(&e_actions, step, a) {
            return Err(corrupt("episode columns do not hold its steps".into()));
        }
        let (plan_raw, plan_seeds, plan_obs) = (r.f32s("plan actions")?, r.u64s("plan seeds")?, r.f32s("plan observations")?);
        let k = plan_seeds.len();
        if k > step || !rows(&plan_raw, k, a) || !rows(&plan_obs, k, d) {
            return Err(corrupt("plan columns of different lengths, or more feasible steps than steps".into()));
        }
        r.finish("the checkpoint")?;
        // Every plan step was a feasible child of the one before; the episode's last row is
        // what the current state shows (an infeasible step observes the state it stayed in).
        let mut state = her.root.clone();
        for i in 0..k {
            let e = expand_one(&mut her.sim, &state, &plan_raw[i * a..(i + 1) * a], plan_seeds[i], &mut her.child_obs);
            match e.child {
                Some(child) if same_bits(&her.child_obs, &plan_obs[i * d..(i + 1) * d]) => state = child,
                _ => return Err(Error::Checkpoint(CheckpointError::Diverged { node: i })),
            }
        }
        her.sim.observe(&state, &mut her.child_obs);
        if !same_bits(&her.child_obs, &e_obs[step * d..]) {
            return Err(Error::Checkpoint(CheckpointError::Diverged { node: k }));
        }
        // Nothing below can fail.
        her.state = state;
        her.obs.copy_from_slice(&e_obs[step * d..]);
        her.ag.copy_from_slice(&e_ag[step * gd..]);
        let ep = &mut her.episode;
        ep.step = step;
        ep.obs[..e_obs.len()].copy_from_slice(&e_obs);
        ep.ag[..e_ag.len()].copy_from_slice(&e_ag);
        ep.actions[..e_actions.len()].copy_from_slice(&e_actions);
        ep.plan_raw.extend_from_slice(&plan_raw);
        ep.plan_seeds.extend_from_slice(&plan_seeds);
        ep.plan_obs.extend_from_slice(&plan_obs);
        let rp = &mut her.replay;
        rp.len = len;
        rp.next = next;
        rp.obs[..r_obs.len()].copy_from_slice(&r_obs);
        rp.ag[..r_ag.len()].copy_from_slice(&r_ag);
        rp.actions[..r_actions.len()].copy_from_slice(&r_actions);
        her.obs_norm = obs_norm;
        her.goal_norm = goal_norm;
        her.progress = progress;
        her.rng = rng;
        her.explore_rng = explore_rng;
        her.replay_rng = replay_rng;
        her.infeasible = infeasible;
        her.episodes = episodes;
        her.critic_loss = critic_loss;
        her.actor_loss = actor_loss;
        Ok(her)
    }
}

/// Reads a normaliser's statistics as [`Her::checkpoint`] wrote them, `dim` components wide,
/// clipped at `clip` (the configuration's, which the identity already checked).
fn read_norm(r: &mut Reader<'_>, dim: usize, clip: f32, what: &str) -> Result<RunningNorm, CheckpointError> {
    let (mean, var, count) = (r.f64s(what)?, r.f64s(what)?, r.f64(what)?);
    if mean.len() != dim || var.len() != dim {
        return Err(CheckpointError::Corrupt(format!("{what}: {} means and {} variances for {dim} components", mean.len(), var.len())));
    }
    if !(count >= 0.0 && count.is_finite()) || mean.iter().any(|m| !m.is_finite()) || var.iter().any(|v| !(*v >= 0.0 && v.is_finite())) {
        return Err(CheckpointError::Corrupt(format!("{what}: statistics no normaliser holds")));
    }
    let mut norm = RunningNorm::new(dim, clip);
    norm.set(&mean, &var, count);
    Ok(norm)
}

/// Folds `rows` (`dim` wide) into `norm`, with the sums taken about its current mean in `sum`
/// and `sum_sq` (scratch at least `dim` long).
fn update_norm(norm: &mut RunningNorm, rows: &[f32], dim: usize, sum: &mut [f64], sum_sq: &mut [f64]) {
    let (sum, sum_sq) = (&mut sum[..dim], &mut sum_sq[..dim]);
    sum.fill(0.0);
    sum_sq.fill(0.0);
    for row in rows.chunks_exact(dim) {
        for (c, &v) in row.iter().enumerate() {
            let x = v as f64 - norm.mean()[c];
            sum[c] += x;
            sum_sq[c] += x * x;
        }
    }
    norm.update_shifted(rows.len() / dim, sum, sum_sq);
}
