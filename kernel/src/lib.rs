//! The Curious Sample Planner kernel: grows a search tree over states with macro-actions,
//! choosing which nodes to expand and which children to keep by learned novelty.
//!
//! curio implements CSP (Curtis, Xin, Arumugam, Feigelis, Yamins, ICML 2020). This crate knows
//! nothing about physics: a world plugs in through [`Simulator`], a novelty scorer through
//! [`Curiosity`] and an action-selection policy through [`Policy`]; [`Planner`] runs the paper's
//! Algorithm 1 over them, and [`baselines`] the paper's comparison searches (RRT, PPO/A2C,
//! PPO-RND) over the same parts.
//!
//! ```
//! use curio::{Planner, PlannerConfig, NoCuriosity, RandomPolicy, MaxSamples, Status};
//! # use curio::{Simulator, SimSpec, Outcome};
//! # #[derive(Clone)] struct Line;
//! # impl Simulator for Line {
//! #     type State = f32; type MacroAction = f32;
//! #     fn spec(&self) -> SimSpec { SimSpec::new(1, 1) }
//! #     fn observe(&self, s: &f32, obs: &mut [f32]) { obs[0] = *s; }
//! #     fn decode(&self, _state: &Self::State, raw: &[f32]) -> Option<f32> { raw[0].is_finite().then_some(raw[0]) }
//! #     fn expand(&mut self, s: &f32, a: &f32, _seed: u64) -> Outcome<f32> { Outcome::Child(s + a) }
//! #     fn is_goal(&self, s: &f32) -> bool { *s > 2.5 }
//! # }
//! let mut planner = Planner::new(Line, NoCuriosity, RandomPolicy::new(), 0.0, PlannerConfig::paper(), 7)?;
//! match planner.solve(&MaxSamples(1_000_000), &mut ())? {
//!     Status::Solved(plan) => assert!(plan.steps.len() >= 3),
//!     other => panic!("no plan: {other:?}"),
//! }
//! # Ok::<(), curio::Error>(())
//! ```
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]
// `!(x > 0.0)` is the NaN-rejecting check we mean wherever it appears.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod alloc_count;
pub mod baselines;
pub mod checkpoint;
pub mod curiosity;
pub mod error;
pub mod export;
pub mod json_u64;
pub mod motion;
#[cfg(feature = "nn")]
pub mod nn;
pub mod observer;
pub mod plan;
pub mod planner;
pub mod policy;
pub mod progress;
pub mod replay;
pub mod rng;
pub mod sampler;
pub mod sim;
pub mod termination;
pub mod tree;

pub use baselines::{DrlAgent, DrlConfig, Her, HerConfig, Rrt, RrtConfig};
pub use checkpoint::{CheckpointError, StateCodec, StateStorage};
pub use curiosity::{Curiosity, NoCuriosity, Samples};
pub use error::Error;
pub use export::{NodeData, TreeData};
pub use observer::{BatchReport, Observer, SampleOutcome};
pub use plan::{Plan, PlanStep, Status};
pub use planner::{Boundary, Insertion, Planner, PlannerConfig, Profile, RewardKind};
pub use policy::{Feedback, Policy, RandomPolicy};
pub use progress::Progress;
pub use replay::{RecordedStep, ReplayError, Replayed, ReplayedStep, StepRecord, replay, replay_records};
pub use rng::{PlanRng, derive_seed};
pub use sampler::{Expansions, Selection};
pub use sim::{GoalConditioned, Infeasible, InfeasibleCounts, Outcome, SampleConfiguration, SimSpec, Simulator};
pub use termination::{
    Fault, FromFn, MaxMemory, MaxNodes, MaxSamples, MaxWallTime, StopFlag, StopReason, Termination, TerminationExt, from_fn,
};
pub use tree::{NodeId, Tree};
