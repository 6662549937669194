//! What a planner run is configured by, apart from its parts and seed: the paper's CSP and the
//! released code's are two values of [`PlannerConfig`], so one loop serves both.

use crate::error::Error;
use crate::sampler::Selection;
use serde::{Deserialize, Serialize};

/// Which description of CSP to follow where the paper and the released code differ: the
/// planner's configuration, the networks' and the tasks' (settle rule, state layout, codec) all
/// take this one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// What the paper describes (the default).
    #[default]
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

    /// The profile called `name` (`"paper"` or `"reference"`).
    pub fn by_name(name: &str) -> Option<Profile> {
        match name {
            "paper" => Some(Profile::Paper),
            "reference" => Some(Profile::Reference),
            _ => None,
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

impl RewardKind {
    /// The released code's environment reward: −0.2 per sample, +1 at the goal.
    pub const RELEASED_ENVIRONMENT: RewardKind = RewardKind::Environment { step: -0.2, goal: 1.0 };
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
    /// [`StopReason::TreeFull`](crate::StopReason::TreeFull) (the children of the batch that filled it are inserted while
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
            reward: RewardKind::RELEASED_ENVIRONMENT,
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

    /// The same configuration with batch size `b`, its candidate buffer grown to hold one batch
    /// when it is smaller (a buffer that cannot hold a batch is a configuration error).
    pub fn with_batch_size(mut self, b: usize) -> Self {
        self.batch_size = b;
        self.buffer_cap = self.buffer_cap.max(b);
        self
    }

    /// The same configuration whose tree holds at most `n` nodes, reserved up front.
    pub fn with_node_capacity(mut self, n: usize) -> Self {
        self.node_capacity = n;
        self
    }

    pub(super) fn validate(&self) -> Result<(), Error> {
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
