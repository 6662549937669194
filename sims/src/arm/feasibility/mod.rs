//! Feasibility of the arm-driven macro-actions as plain function calls: PickPlace (grasp, pick
//! IK, place IK, collision-free approach / carry / retreat) and AddLink/RemoveLink (the objects
//! touch and the arm reaches the contact point).
//!
//! Every call starts and ends at the arm's home configuration: CSP states hold object poses
//! only, so the arm's configuration is not part of a node.
//!
//! Motion of one PickPlace (`q_home` → … → `q_home`):
//! - approach: RRT-Connect `home → pre-pick` (the object at `from` is an obstacle), then the
//!   straight joint-space move down to `pick`;
//! - carry: straight `pick → pre-pick` lift (the held object is exempt from world checks: it
//!   starts resting on its support), RRT-Connect `pre-pick → pre-place` holding the object, the
//!   straight move down to `place` (exempt again: it ends resting on its support);
//! - retreat: straight `place → pre-place`, then RRT-Connect to home (object at `to` an obstacle).
//!
//! Pre-poses are the pick/place TCP poses raised by [`FeasibilityConfig::lift`] along world z.
//! The fingers are open to the grasp's width plus its clearance in every phase and are checked
//! against the scene like the links ([`crate::arm::collision::Fingers`]).

mod memo;
mod planner;

pub use planner::ArmPlanner;

use crate::arm::grasp::Grasp;
use crate::arm::kinematics::IkConfig;
use curio::motion::{Path, RrtConfig};
use glam::Vec3;

/// Where in a macro-action the arm failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Stage {
    /// The home configuration itself collides.
    Home,
    /// Grasping at the pick pose (or its pre-pose).
    Pick,
    /// Releasing at the place pose (or its pre-pose).
    Place,
    /// Moving from home to the object.
    Approach,
    /// Moving the held object.
    Carry,
    /// Moving back home.
    Retreat,
    /// Touching a link's contact point.
    Link,
}

/// Why the arm cannot execute a macro-action. Maps onto [`curio::Infeasible`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error, serde::Serialize)]
#[non_exhaustive]
pub enum ArmInfeasible {
    /// A pose or shape is non-finite or degenerate.
    #[error("invalid input: {0}")]
    InvalidInput(&'static str),
    /// No grasp fits the object in the gripper.
    #[error("no grasp fits the object")]
    NoGrasp,
    /// IK found no joint values for a needed tool pose.
    #[error("unreachable at {0:?}")]
    Unreachable(Stage),
    /// The IK solutions collide with the scene or the arm itself.
    #[error("in collision at {0:?}")]
    InCollision(Stage),
    /// RRT-Connect found no collision-free motion within its budget.
    #[error("no collision-free path for {0:?}")]
    NoPath(Stage),
    /// The two objects of a link do not touch.
    #[error("the objects do not touch")]
    NotTouching,
}

impl ArmInfeasible {
    /// How far along a PickPlace the failure happened (for keeping the most informative one).
    fn progress(&self) -> u8 {
        match self {
            ArmInfeasible::InvalidInput(_) | ArmInfeasible::NoGrasp | ArmInfeasible::NotTouching => 0,
            ArmInfeasible::Unreachable(Stage::Pick) => 1,
            ArmInfeasible::InCollision(Stage::Pick) => 2,
            ArmInfeasible::Unreachable(Stage::Place) => 3,
            ArmInfeasible::InCollision(Stage::Place) => 4,
            ArmInfeasible::Unreachable(_) | ArmInfeasible::InCollision(_) => 5,
            ArmInfeasible::NoPath(_) => 6,
        }
    }
}

impl From<ArmInfeasible> for curio::Infeasible {
    fn from(e: ArmInfeasible) -> Self {
        match e {
            ArmInfeasible::InvalidInput(_) => curio::Infeasible::BadAction,
            ArmInfeasible::NoGrasp | ArmInfeasible::Unreachable(_) => curio::Infeasible::Unreachable,
            ArmInfeasible::InCollision(_) | ArmInfeasible::NoPath(_) => curio::Infeasible::NoPath,
            ArmInfeasible::NotTouching => curio::Infeasible::NotTouching,
        }
    }
}

/// Budgets and tolerances of the feasibility checks. The planner calls these once per sample,
/// so the defaults favour a quick "no" over an exhaustive search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityConfig {
    /// Clearance between the arm / held object and obstacles (m).
    pub margin: f32,
    /// Clearance between non-adjacent links (m).
    pub self_margin: f32,
    /// Height of the pre-pick / pre-place poses above the pick / place poses (m).
    pub lift: f32,
    /// IK for pick and place poses (random restarts included).
    pub ik: IkConfig,
    /// IK for the pre-poses, seeded from the pick / place solution (usually no restarts).
    pub ik_pre: IkConfig,
    /// Grasps tried per PickPlace, best (most top-down) first.
    pub max_grasps: usize,
    /// Tilt of the extra grasps about the closing axis (rad; 0 = straight grasps only).
    pub grasp_tilt: f32,
    /// RRT-Connect budgets (configurations in radians).
    pub rrt: RrtConfig,
}

impl Default for FeasibilityConfig {
    fn default() -> Self {
        Self {
            margin: 0.005,
            self_margin: 0.0,
            lift: 0.08,
            ik: IkConfig { restarts: 2, max_iterations: 60, ..IkConfig::default() },
            ik_pre: IkConfig { restarts: 1, ..IkConfig::default() },
            max_grasps: 24,
            grasp_tilt: 0.4,
            rrt: RrtConfig { step: 0.4, resolution: 0.05, max_iterations: 300, max_nodes: 1024, shortcut_iterations: 24 },
        }
    }
}

/// A feasible PickPlace: the grasp, the key configurations and the three joint trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct PickPlacePlan {
    /// The grasp used (TCP relative to the object).
    pub grasp: Grasp,
    /// Joint values grasping the object at its start pose.
    pub q_pick: Vec<f32>,
    /// Joint values releasing it at its goal pose.
    pub q_place: Vec<f32>,
    /// Home to pick (empty-handed).
    pub approach: Path,
    /// Pick to place (holding the object).
    pub carry: Path,
    /// Place back to home (empty-handed).
    pub retreat: Path,
}

/// A feasible AddLink/RemoveLink: where the objects touch and the arm configuration at it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPlan {
    /// The contact point in the world.
    pub contact: Vec3,
    /// Joint values putting the TCP at the contact point, pointing down.
    pub q: Vec<f32>,
}
