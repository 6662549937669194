//! The manipulation domain for curio: the scene description and physics trait that engines
//! implement, the macro-actions, the paper's task suite, and analytic worlds for tests and
//! benchmarks that need no physics.
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod analytic;
pub mod arm;
pub mod manip;
pub mod physics;
pub mod render;
pub mod scene;
pub mod scene_file;
pub mod tasks;

pub use manip::{
    Evidence, Expander, FeasibilityQuery, MacroAction, ManipSim, ManipState, Orientation, Profile, RobotBase, RobotMount, Settle,
    SettleRule, TaskSpec, Teleport,
};
pub use physics::{Physics, PhysicsError, StepParams, Velocity};
pub use scene::{BodyId, JointId, Pose, Scene};
pub use tasks::{TaskError, TaskInfo, TaskOptions, task_spec, tasks};
