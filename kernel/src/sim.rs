//! The world as the planner sees it: the [`Simulator`] trait a task implements, and the outcome
//! of expanding a macro-action from a state.

use serde::Serialize;
use std::fmt;

/// Dimensions and curiosity targets of a simulator, fixed for its lifetime.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimSpec {
    /// Length of the observation vector of a state (the networks' input).
    pub obs_dim: usize,
    /// Length of the raw action vector the policy produces.
    pub action_dim: usize,
    /// The observation dimensions curiosity losses are taken over (the released code's
    /// `predict_mask`: object positions, plus link bits when linking is on). Sorted, unique.
    pub predict_mask: Vec<usize>,
}

impl SimSpec {
    /// A spec whose curiosity target is the whole observation.
    pub fn new(obs_dim: usize, action_dim: usize) -> Self {
        Self { obs_dim, action_dim, predict_mask: (0..obs_dim).collect() }
    }

    /// The same spec with another curiosity target mask.
    pub fn with_predict_mask(mut self, mask: Vec<usize>) -> Self {
        self.predict_mask = mask;
        self
    }
}

/// Why a macro-action could not be turned into motion. Infeasible samples still count as samples
/// and score zero novelty in the paper profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum Infeasible {
    /// The raw action is non-finite or does not decode to a macro-action.
    BadAction,
    /// The target pose or object is out of the robot's reach (IK failed).
    Unreachable,
    /// No collision-free motion was found.
    NoPath,
    /// A link was requested between objects that do not touch (or an object and itself).
    NotTouching,
    /// The pose is outside the world or inside a fixed obstacle.
    OutOfWorld,
    /// The physics produced non-finite or runaway values.
    PhysicsBlowUp,
    /// The macro-action is not applicable in this state (e.g. unlinking an unlinked pair).
    NotApplicable,
}

impl Infeasible {
    /// Every reason, in the order [`InfeasibleCounts`] keeps them.
    pub const ALL: [Infeasible; 7] = [
        Infeasible::BadAction,
        Infeasible::Unreachable,
        Infeasible::NoPath,
        Infeasible::NotTouching,
        Infeasible::OutOfWorld,
        Infeasible::PhysicsBlowUp,
        Infeasible::NotApplicable,
    ];

    /// Snake-case name for logs and run files (`bad_action`, `unreachable`, …).
    pub fn name(self) -> &'static str {
        match self {
            Infeasible::BadAction => "bad_action",
            Infeasible::Unreachable => "unreachable",
            Infeasible::NoPath => "no_path",
            Infeasible::NotTouching => "not_touching",
            Infeasible::OutOfWorld => "out_of_world",
            Infeasible::PhysicsBlowUp => "physics_blow_up",
            Infeasible::NotApplicable => "not_applicable",
        }
    }

    fn slot(self) -> usize {
        match self {
            Infeasible::BadAction => 0,
            Infeasible::Unreachable => 1,
            Infeasible::NoPath => 2,
            Infeasible::NotTouching => 3,
            Infeasible::OutOfWorld => 4,
            Infeasible::PhysicsBlowUp => 5,
            Infeasible::NotApplicable => 6,
        }
    }
}

/// Infeasible samples counted per [`Infeasible`] reason: where a search spends its failed
/// samples (IK, motion planning, physics) is what tells a task's tuning apart from its luck.
/// A fixed array, so counting never allocates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InfeasibleCounts([u64; Infeasible::ALL.len()]);

impl InfeasibleCounts {
    /// Counts one more sample infeasible for `why`.
    #[inline]
    pub fn add(&mut self, why: Infeasible) {
        self.0[why.slot()] += 1;
    }

    /// Samples infeasible for `why`.
    #[inline]
    pub fn get(&self, why: Infeasible) -> u64 {
        self.0[why.slot()]
    }

    /// Infeasible samples over every reason.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// The counts in [`Infeasible::ALL`]'s order (for a checkpoint).
    pub fn to_array(&self) -> [u64; Infeasible::ALL.len()] {
        self.0
    }

    /// The counts [`InfeasibleCounts::to_array`] gave.
    pub fn from_array(counts: [u64; Infeasible::ALL.len()]) -> Self {
        Self(counts)
    }

    /// `(reason, count)` for every reason, zeros included, in [`Infeasible::ALL`]'s order.
    pub fn iter(&self) -> impl Iterator<Item = (Infeasible, u64)> + '_ {
        Infeasible::ALL.iter().map(|&r| (r, self.get(r)))
    }
}

impl Serialize for InfeasibleCounts {
    fn serialize<Se: serde::Serializer>(&self, serializer: Se) -> Result<Se::Ok, Se::Error> {
        use serde::ser::SerializeMap;
        let mut m = serializer.serialize_map(Some(Infeasible::ALL.len()))?;
        for (r, n) in self.iter() {
            m.serialize_entry(r.name(), &n)?;
        }
        m.end()
    }
}

/// The result of expanding a macro-action from a state.
#[derive(Debug, Clone)]
pub enum Outcome<S> {
    /// The settled state after the macro-action.
    Child(S),
    /// The macro-action could not be executed; the world is unchanged.
    Infeasible(Infeasible),
}

/// A world the planner can search: states, their observations, macro-actions and a goal.
///
/// Contract: [`Simulator::expand`] is a pure function of `(state, action, seed)`. Whatever ran
/// before, expanding the same triple gives the same child bit for bit; the planner re-simulates
/// every plan from the root and reports [`crate::Error::ReplayDiverged`] if it does not.
///
/// The bounds are what the planner uses, on the trait so that generic code over any simulator
/// need not repeat them: `Clone` because each expansion thread owns a clone (which must be an
/// independent world); `Send` because those clones run on the worker threads.
pub trait Simulator: Clone + Send {
    /// A node's state snapshot (poses, velocities, links: whatever restoring the world needs).
    /// `Sync` because workers read the tree's states concurrently, `Send` because the children
    /// they expand come back to the planner's thread, `Clone` for plans and re-simulation.
    type State: Clone + Send + Sync;
    /// A decoded macro-action with its parameters, as written into plans. `Debug` and
    /// `Serialize` for plans and tree exports; `Send + Sync` so a plan or status can cross
    /// threads (an embedder's worker returning its result).
    type MacroAction: Clone + fmt::Debug + Serialize + Send + Sync;

    /// Dimensions and curiosity targets. Called once when a planner is built.
    fn spec(&self) -> SimSpec;

    /// Writes the observation vector of `state` into `obs` (`spec().obs_dim` long).
    fn observe(&self, state: &Self::State, obs: &mut [f32]);

    /// Writes the observation of the world as `state`'s macro-action left it *before* the
    /// physics settled it (`spec().obs_dim` long): the placed object where the action put it,
    /// nothing yet fallen, slid or toppled. This is the released code's "prestate", the input of
    /// its forward-dynamics curiosity, which therefore predicts what settling does to a placement
    /// (`crate::nn::WorldModel::fd`). A start state, which no macro-action made, writes its own
    /// observation.
    ///
    /// Returns whether it wrote anything. The default writes nothing and returns `false`, for a
    /// world without a settle phase: there the planner hands the curiosity module the parent's
    /// observation in its place, so forward dynamics learns parent ⊕ action → child.
    fn observe_before_settle(&self, state: &Self::State, obs: &mut [f32]) -> bool {
        let _ = (state, obs);
        false
    }

    /// Decodes a raw policy output (`spec().action_dim` long) into the macro-action it asks of
    /// `state`; `None` when it cannot be decoded (non-finite values), which counts as an
    /// infeasible sample.
    ///
    /// The state is there so that a world can leave out macro-actions that have no meaning in it
    /// (untying a knot that is already untied) and give the raw action to the ones that do,
    /// rather than spend a sample on an action that cannot apply. What is merely infeasible (an
    /// unreachable pose, two objects that do not touch) is for [`Simulator::expand`] to say.
    /// Decoding must be a pure function of `(state, raw)`: plans are replayed by decoding again.
    fn decode(&self, state: &Self::State, raw: &[f32]) -> Option<Self::MacroAction>;

    /// Executes `action` from `state` (motion primitives, then settling) and returns the child,
    /// or why it is infeasible. `seed` feeds any randomness the expansion needs (IK restarts,
    /// motion planning).
    fn expand(&mut self, state: &Self::State, action: &Self::MacroAction, seed: u64) -> Outcome<Self::State>;

    /// Whether `state` lies in the goal set.
    fn is_goal(&self, state: &Self::State) -> bool;
}

/// A world that can draw random configurations: the sampling distribution of the RRT baseline
/// ([`crate::baselines::Rrt`]), kept apart from [`Simulator`] so a world the planner alone
/// searches need not describe its configuration space.
pub trait SampleConfiguration: Simulator {
    /// Writes the observation of a random configuration into `obs` (`spec().obs_dim` long),
    /// drawing only from `rng`: each movable object's coordinates uniformly over where a
    /// macro-action can put it (the task's placement region), and whatever no macro-action sets
    /// (fixed bodies, say) as it is in `reference`. It must not allocate: RRT calls it once per
    /// sample.
    fn sample_configuration(&self, reference: &Self::State, rng: &mut crate::PlanRng, obs: &mut [f32]);
}

/// A world whose goal is a point in an explicit goal space: what hindsight experience replay
/// ([`crate::baselines::Her`]) needs to ask "would this transition have succeeded had the goal been
/// the one it actually reached?". Kept apart from [`Simulator`] because only HER needs it.
///
/// Contract: `goal_met(achieved_goal(s), desired_goal())` is [`Simulator::is_goal`]`(s)` for every
/// state `s` (the real goal is one point of the space, not an approximation of the task), and
/// `goal_met(g, g)` holds for every achieved goal `g` (a relabelled goal is met by the state that
/// reached it). None of the methods may allocate: HER calls them once per sample and per
/// relabelled transition.
pub trait GoalConditioned: Simulator {
    /// Length of a goal vector.
    fn goal_dim(&self) -> usize;

    /// Writes the goal `state` achieves into `out` (`goal_dim` long).
    fn achieved_goal(&self, state: &Self::State, out: &mut [f32]);

    /// Writes the task's goal into `out` (`goal_dim` long).
    fn desired_goal(&self, out: &mut [f32]);

    /// Whether a state that achieved `achieved` satisfies the goal `desired`.
    fn goal_met(&self, achieved: &[f32], desired: &[f32]) -> bool;
}
