//! The contract a physics engine fulfils so the manipulation layer ([`crate::manip`]) can run
//! any task on it: build from a [`Scene`], read and write body state, make and break fixed
//! links at run time, step, snapshot and restore, and answer distance queries.

use crate::scene::{BodyId, JointId, Pose, Scene, SceneError};
use glam::Vec3;

/// Linear and angular velocity of a body (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Velocity {
    /// Linear velocity of the centre of mass, m/s.
    pub linear: Vec3,
    /// Angular velocity, rad/s.
    pub angular: Vec3,
}

/// Integration settings fixed when a world is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepParams {
    /// Time step in seconds.
    pub dt: f32,
    /// Constraint solver iterations per step.
    pub solver_iterations: usize,
}

impl StepParams {
    /// pybullet's defaults as the released code runs them: 240 Hz.
    pub const BULLET: StepParams = StepParams { dt: 1.0 / 240.0, solver_iterations: 4 };
}

/// Why an engine refused an operation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// The scene is malformed.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The step parameters are out of range.
    #[error("bad step parameters: {0}")]
    BadParams(&'static str),
    /// A body id is out of range.
    #[error("unknown body {0}")]
    UnknownBody(BodyId),
    /// The two bodies are the same, already linked, or not both movable.
    #[error("cannot link bodies {0} and {1}")]
    BadLink(BodyId, BodyId),
}

/// A physics engine holding one world built from a [`Scene`].
///
/// Contract: the world is deterministic — the same sequence of calls from the same restored
/// snapshot gives bit-identical poses and velocities, whatever the world did before the
/// restore. `Clone` gives an independent world (one per planner worker thread).
pub trait Physics: Clone + Send + Sized {
    /// Everything needed to put the world back exactly as it was (bodies, contacts, joints,
    /// links, sleeping state).
    type Snapshot: Clone + Send + Sync;

    /// Builds the world. Bodies and joints keep their scene indices as ids.
    fn build(scene: &Scene, params: StepParams) -> Result<Self, PhysicsError>;

    /// The step parameters the world was built with.
    fn params(&self) -> StepParams;

    /// Number of bodies.
    fn body_count(&self) -> usize;

    /// Whether a body is dynamic.
    fn is_dynamic(&self, body: BodyId) -> bool;

    /// A body's pose.
    fn pose(&self, body: BodyId) -> Pose;

    /// Teleports a body (its velocity is left as is) and wakes it.
    fn set_pose(&mut self, body: BodyId, pose: Pose);

    /// A body's velocity.
    fn velocity(&self, body: BodyId) -> Velocity;

    /// Sets a body's velocity and wakes it.
    fn set_velocity(&mut self, body: BodyId, velocity: Velocity);

    /// Wakes every dynamic body.
    fn wake_all(&mut self);

    /// Creates a rigid link between two dynamic bodies that keeps their current relative pose.
    fn add_link(&mut self, a: BodyId, b: BodyId) -> Result<(), PhysicsError>;

    /// Removes the link between two bodies; `false` if there was none.
    fn remove_link(&mut self, a: BodyId, b: BodyId) -> bool;

    /// Whether a run-time link joins the two bodies.
    fn has_link(&self, a: BodyId, b: BodyId) -> bool;

    /// Removes one of the scene's joints (untying a knot); `false` if it was already gone.
    fn remove_joint(&mut self, joint: JointId) -> bool;

    /// Whether a scene joint is still present.
    fn has_joint(&self, joint: JointId) -> bool;

    /// Advances the world by one step of `params().dt`.
    fn step(&mut self);

    /// Captures the world.
    fn snapshot(&self) -> Self::Snapshot;

    /// Puts the world back to `snapshot` (taken from this world or a clone of it).
    fn restore(&mut self, snapshot: &Self::Snapshot);

    /// The smallest distance between two bodies' shapes (0 when touching or overlapping).
    fn distance(&self, a: BodyId, b: BodyId) -> f32;
}
