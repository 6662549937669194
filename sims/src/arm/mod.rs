//! The robot arm: kinematic chain, inverse kinematics and collision model, and the feasibility
//! checks the macro-actions call (can this object be picked here and placed there, can the arm
//! reach this contact point) — the arm issue.
//!
//! - [`Chain`] / [`Frame`]: a serial chain of revolute, prismatic and fixed joints (the
//!   KUKA LBR iiwa 14 preset, or any chain from a URDF file).
//! - [`Chain::forward`], [`Chain::jacobian`], [`IkSolver`]: FK, the geometric Jacobian and
//!   damped-least-squares IK with joint limits and seeded random restarts.
//! - [`grasp`]: top and side grasps for boxes, cylinders (rods) and balls.
//! - [`WristReach`]: the shoulder–wrist distance test that rejects a tool pose before IK.
//! - [`collision`]: a capsule per link, the fingers, a held object, parry3d checks against an
//!   [`ArmWorld`].
//! - [`ArmPlanner`]: `plan_pick_place` (and its verdict alone, `check_pick_place`), `plan_link`,
//!   `can_reach`, with RRT-Connect from [`curio::motion`] between the IK solutions.
//! - [`ArmExpander`]: the planner behind [`crate::Expander`], for [`crate::ManipSim`].

pub mod chain;
pub mod collision;
pub mod expander;
pub mod feasibility;
pub mod grasp;
pub mod kinematics;
pub mod reach;

pub use chain::{Chain, ChainError, Frame, Joint, JointKind};
pub use collision::{ArmWorld, CheckSpec, CollisionModel, Fingers, LinkCapsule, Obstacle, Placed, WorldCapsule, WorldError};
pub use expander::{ArmExpander, ExpanderError, StepMotion, plan_trajectories};
pub use feasibility::{ArmInfeasible, ArmPlanner, FeasibilityConfig, LinkPlan, PickPlacePlan, Stage};
pub use grasp::{Grasp, GraspParams, HeldShape};
pub use kinematics::{Fk, IkConfig, IkError, IkMode, IkSolver, IkTarget};
pub use reach::WristReach;

use glam::DVec3;
/// The math and shape types of this module's API (glam 0.33 / parry3d 0.31), re-exported so
/// callers need no direct dependency on the same versions.
pub use glam::{Quat, Vec3};
pub use parry3d::math::Pose;
pub use parry3d::shape::SharedShape;

/// A simple parallel gripper on the flange: a palm (one capsule) and two fingers whose tips
/// define the TCP. Dimensions are before the arm's scale is applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gripper {
    /// Palm length from the flange to the palm face (m).
    pub palm_length: f32,
    /// Palm radius (m).
    pub palm_radius: f32,
    /// Finger length from the palm face to the TCP (m).
    pub finger_length: f32,
    /// Finger capsule radius (m): the fingers are checked against the scene, open just wider
    /// than the grasped object ([`collision::Fingers`]).
    pub finger_radius: f32,
    /// Widest opening between the fingers (m).
    pub max_opening: f32,
}

impl Default for Gripper {
    /// A compact gripper: 4 cm palm, 5 cm fingers of 1 cm radius, 12 cm opening (fits the
    /// tasks' 0.1 m cubes).
    fn default() -> Self {
        Self { palm_length: 0.04, palm_radius: 0.04, finger_length: 0.05, finger_radius: 0.01, max_opening: 0.12 }
    }
}

impl Gripper {
    fn scaled(&self, s: f32) -> Self {
        Self {
            palm_length: self.palm_length * s,
            palm_radius: self.palm_radius * s,
            finger_length: self.finger_length * s,
            finger_radius: self.finger_radius * s,
            max_opening: self.max_opening * s,
        }
    }

    fn is_valid(&self) -> bool {
        [self.palm_length, self.palm_radius, self.finger_length, self.finger_radius, self.max_opening]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
    }
}

/// Why an arm could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ArmError {
    /// The chain or URDF is bad.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// A parameter (scale, radius, home configuration, budget) is out of its domain.
    #[error("invalid arm parameter: {0}")]
    InvalidParameter(String),
    /// A motion-planner parameter is bad.
    #[error(transparent)]
    Motion(#[from] curio::motion::MotionError),
}

/// An arm: its chain from the base link to the TCP, its capsules and gripper, and a home
/// configuration it starts and ends every macro-action in. Immutable; cheap to clone.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    chain: Chain,
    flange_frame: usize,
    tcp_frame: usize,
    gripper: Gripper,
    collision: CollisionModel,
    home: Vec<f64>,
    scale: f64,
}

/// Link capsule radii of the iiwa 14 preset before scaling (base, links 1–7), chosen to
/// enclose the links' published outer diameters of roughly 12–14 cm.
const IIWA_RADII: [f32; 8] = [0.1, 0.075, 0.075, 0.07, 0.07, 0.06, 0.06, 0.045];

/// The iiwa preset's home configuration: elbow up, tool pointing down, about 0.38 m out and
/// 0.6 m up at scale 1.2, clear of the placement annulus.
pub const IIWA_HOME: [f64; 7] = [0.0, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0];

impl Arm {
    /// The KUKA LBR iiwa 14 ([`Chain::iiwa14`]) at `scale` with the default [`Gripper`], base at
    /// the origin, home [`IIWA_HOME`].
    pub fn iiwa14(scale: f64) -> Result<Self, ArmError> {
        let chain = Chain::iiwa14(scale)?;
        Self::from_chain(chain, &IIWA_RADII, Gripper::default(), scale, IIWA_HOME.to_vec())
    }

    /// The iiwa 14 as a task mounts it: at the mount's scale, home [`IIWA_HOME`] turned about
    /// the first joint to the mount's bearing, the base where the mount's base stands.
    pub fn iiwa14_mounted(mount: &crate::manip::RobotMount) -> Result<Self, ArmError> {
        let arm = Self::iiwa14(mount.scale)?;
        let mut home = arm.home.clone();
        home[0] += mount.home_bearing;
        arm.with_home(home)?.with_mount(mount.base.frame())
    }

    /// An arm from a chain that ends at the flange. `radii[k]` is the capsule radius of frame
    /// `k` (0 = base; the capsule runs from the frame origin to the next joint's origin; the
    /// last value repeats for frames past the end), before `scale`; the gripper is scaled by
    /// `scale` too (the chain is taken as given, already scaled).
    pub fn from_chain(mut chain: Chain, radii: &[f32], gripper: Gripper, scale: f64, home: Vec<f64>) -> Result<Self, ArmError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(ArmError::InvalidParameter(format!("scale {scale}")));
        }
        if radii.is_empty() || radii.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(ArmError::InvalidParameter("capsule radii must be positive".into()));
        }
        if !gripper.is_valid() {
            return Err(ArmError::InvalidParameter("gripper dimensions must be positive".into()));
        }
        if home.len() != chain.dof() || home.iter().any(|v| !v.is_finite()) {
            return Err(ArmError::InvalidParameter(format!("home has {} values, the chain {} joints", home.len(), chain.dof())));
        }
        if chain.lower().zip(chain.upper()).zip(&home).any(|((l, u), h)| h < &l || h > &u) {
            return Err(ArmError::InvalidParameter("home is outside the joint limits".into()));
        }
        let s = scale as f32;
        let g = gripper.scaled(s);
        let flange_frame = chain.joints().len();
        let tcp = Frame::new(DVec3::Z * (g.palm_length + g.finger_length) as f64, glam::DQuat::IDENTITY);
        chain.push_fixed("tool_tcp_joint", "tool_tcp", tcp)?;
        let tcp_frame = flange_frame + 1;
        let last_moving_child = chain.moving().last().map(|&i| i + 1).unwrap_or(0);
        let held_exempt_from = last_moving_child.saturating_sub(1);
        let mut capsules = Vec::new();
        for k in 0..flange_frame {
            let next = chain.joints()[k].origin.translation.as_vec3();
            if next.length() < 1e-6 {
                continue;
            }
            let r = radii[k.min(radii.len() - 1)] * s;
            capsules.push(LinkCapsule {
                frame: k,
                a: Vec3::ZERO,
                b: next,
                radius: r,
                check_world: k != 0,
                check_held: k < held_exempt_from,
            });
        }
        let pr = g.palm_radius;
        // The capsule must end at the palm face (the grasps keep their clearance from it); on a
        // palm shorter than its diameter it pokes back into the flange link instead.
        let pb = g.palm_length - pr;
        let pa = pr.min(pb);
        capsules.push(LinkCapsule {
            frame: flange_frame,
            a: Vec3::Z * pa,
            b: Vec3::Z * pb,
            radius: pr,
            check_world: true,
            check_held: false,
        });
        let mut fk = Fk::new(&chain);
        chain.forward(&vec![0.0; chain.dof()], &mut fk);
        let collision = CollisionModel::new(capsules, &fk, 0.0);
        Ok(Self { chain, flange_frame, tcp_frame, gripper: g, collision, home, scale })
    }

    /// An arm from the chain `base → tip` of a URDF document (tip = flange), with one capsule
    /// radius for every link and no scaling.
    pub fn from_urdf(xml: &str, base: &str, tip: &str, link_radius: f32, gripper: Gripper, home: Vec<f64>) -> Result<Self, ArmError> {
        let chain = Chain::from_urdf(xml, base, tip)?;
        Self::from_chain(chain, &[link_radius], gripper, 1.0, home)
    }

    /// An arm from a URDF document describing one serial chain (base and tip found with
    /// [`Chain::urdf_endpoints`]), capsules of `link_radius`, the default gripper, and the zero
    /// configuration as home (clamped into the joint limits).
    pub fn from_serial_urdf(xml: &str, link_radius: f32) -> Result<Self, ArmError> {
        let (base, tip) = Chain::urdf_endpoints(xml)?;
        let chain = Chain::from_urdf(xml, &base, &tip)?;
        let home = chain.joints().iter().filter(|j| j.kind != JointKind::Fixed).map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        Self::from_urdf(xml, &base, &tip, link_radius, Gripper::default(), home)
    }

    /// The chain, base link to TCP (the flange, then the fixed `tool_tcp` joint).
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Frame index of the flange.
    pub fn flange_frame(&self) -> usize {
        self.flange_frame
    }

    /// Frame index of the TCP (between the finger tips).
    pub fn tcp_frame(&self) -> usize {
        self.tcp_frame
    }

    /// The gripper, scaled.
    pub fn gripper(&self) -> &Gripper {
        &self.gripper
    }

    /// The collision model.
    pub fn collision(&self) -> &CollisionModel {
        &self.collision
    }

    /// The home configuration.
    pub fn home(&self) -> &[f64] {
        &self.home
    }

    /// The scale the arm was built at.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// A new arm with another home configuration (must be within limits).
    pub fn with_home(mut self, home: Vec<f64>) -> Result<Self, ArmError> {
        if home.len() != self.dof() || home.iter().any(|v| !v.is_finite()) {
            return Err(ArmError::InvalidParameter("home length or value".into()));
        }
        if self.chain.lower().zip(self.chain.upper()).zip(&home).any(|((l, u), h)| h < &l || h > &u) {
            return Err(ArmError::InvalidParameter("home is outside the joint limits".into()));
        }
        self.home = home;
        Ok(self)
    }

    /// The arm with its base standing at `mount` in the world ([`Chain::with_mount`]): kinematics,
    /// IK targets, collision checks and [`Arm::base_anchor`] all follow it. The collision model's
    /// self-collision pairs do not depend on where the base stands, so they are kept.
    pub fn with_mount(mut self, mount: Frame) -> Result<Self, ArmError> {
        self.chain = self.chain.with_mount(mount)?;
        Ok(self)
    }

    /// The pivot the reach bound is measured from: the second moving joint's anchor if it lies
    /// on the first joint's axis (the iiwa's shoulder: turning joint 1 does not move it), else
    /// the first joint's anchor. Zero-pose world coordinates (the chain's mount applied), which
    /// for that point hold in every pose.
    pub fn base_anchor(&self) -> DVec3 {
        self.pivot().1
    }

    /// An upper bound on how far the TCP can be from [`Arm::base_anchor`]: the sum of the
    /// chain's link offsets after the pivot joint plus the tool. Farther targets are
    /// unreachable without running IK. Prismatic travel anywhere in the chain is added.
    pub fn reach(&self) -> f64 {
        let (k, _) = self.pivot();
        let links: f64 = self.chain.joints()[k + 1..].iter().map(|j| j.origin.translation.length()).sum();
        let travel: f64 =
            self.chain.joints().iter().filter(|j| j.kind == JointKind::Prismatic).map(|j| j.lower.abs().max(j.upper.abs())).sum();
        links + travel
    }

    fn pivot(&self) -> (usize, DVec3) {
        let mut fk = Fk::new(&self.chain);
        self.chain.forward(&vec![0.0; self.dof()], &mut fk);
        let moving = self.chain.moving();
        let (a0, axis0) = fk.axes[0];
        if moving.len() > 1 {
            let (a1, _) = fk.axes[1];
            if (a1 - a0).cross(axis0).length() < 1e-9 {
                return (moving[1], a1);
            }
        }
        (moving[0], a0)
    }
}
