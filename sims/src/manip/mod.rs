//! The manipulation layer that turns "a task + a physics engine" into a [`curio::Simulator`]:
//! state encoding, the action codec, the macro-actions (PickPlace, link/unlink, untie),
//! settling until the world is at rest, and goal evidence.
//!
//! Planning teleports objects, as the released code does; a feasibility step ([`Expander`])
//! sits between decoding and execution so an arm (IK + motion planning) can veto macro-actions
//! without changing anything else.

mod codec;
mod configuration;
mod expander;
mod goal;
mod settle;
mod sim;
mod spec;
mod state;

pub use codec::{Codec, MacroAction, Reach, reparameterize};
pub use curio::Profile;
pub use expander::{Expander, FeasibilityQuery, Teleport};
pub use goal::{Evidence, Goal, GoalError, MAX_GOAL_DEPTH};
pub use settle::{Settle, SettleRule};
pub use sim::{MAX_SPEED, MAX_SPIN, MAX_TELEPORT_OVERLAP, ManipSim, WORLD_LIMIT};
pub use spec::{
    Carry, HingeObs, MAX_KNOTS, MAX_LINKED_OBJECTS, ObjectStart, Orientation, RobotBase, RobotMount, StartRegion, TaskSpec,
    URDF_LINK_RADIUS, UrdfArm,
};
pub use state::ManipState;
