//! The task description: scene, objects, state layout, goal, settling and codec — everything
//! that defines a task independently of the physics engine.

use super::{Codec, Goal, Profile, Reach, Settle};
use crate::scene::{BodyId, JointId, Pose, Scene};
use crate::tasks::TaskError;
use curio::SimSpec;
use glam::{EulerRot, Vec3};
use serde::{Deserialize, Serialize};

/// How the task's built-in robot (the iiwa preset, base at the origin) is set up: the released
/// code scales its arm per task, and a scene with furniture beside the base needs the arm to
/// wait facing away from it between macro-actions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotMount {
    /// Scale of the arm (1.0 = the real iiwa 14).
    pub scale: f64,
    /// Bearing of the home pose about the base's vertical axis (rad; 0 faces +x).
    pub home_bearing: f64,
}

impl RobotMount {
    /// The released stacking tasks' arm: scale 1.2, waiting towards +x.
    pub const STACKING: RobotMount = RobotMount { scale: 1.2, home_bearing: 0.0 };
    /// The released Push-Away and Bookshelf arm: scale 1.0, waiting towards +x.
    pub const UNSCALED: RobotMount = RobotMount { scale: 1.0, home_bearing: 0.0 };
}

/// Which objects move with a picked object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carry {
    /// Only objects linked directly to it (the released code).
    OneHop,
    /// Everything connected to it through links.
    Component,
}

/// An extra observation: the angle of a hinged body about its axis relative to its scene pose
/// (the seesaw angle), wrapped to (−π, π].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeObs {
    /// The hinged body.
    pub body: BodyId,
    /// The hinge axis (world frame).
    pub axis: Vec3,
}

/// How a body's orientation appears in the state vector, after its position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Orientation {
    /// Roll, pitch, yaw as pybullet reports them: the released state vector. Discontinuous: at
    /// pitch ±π/2 roll and yaw trade off freely (gimbal lock) and ±π wrap, so one orientation
    /// has several encodings and neighbouring ones can be far apart.
    Euler,
    /// The first two columns of the rotation matrix (the continuous 6-D encoding of Zhou et
    /// al., CVPR 2019): one vector per orientation, close for close orientations.
    Matrix,
    /// Not in the state: positions only.
    Omitted,
}

impl Orientation {
    /// Values per body: position plus orientation.
    pub const fn row_len(self) -> usize {
        3 + match self {
            Orientation::Euler => 3,
            Orientation::Matrix => 6,
            Orientation::Omitted => 0,
        }
    }

    /// Writes `p`'s row (position, then orientation) into `out[..self.row_len()]`.
    pub fn write(self, p: &Pose, out: &mut [f32]) {
        let t = p.translation;
        out[..3].copy_from_slice(&[t.x, t.y, t.z]);
        match self {
            Orientation::Euler => {
                let (yaw, pitch, roll) = p.rotation.to_euler(EulerRot::ZYX);
                out[3..6].copy_from_slice(&[roll, pitch, yaw]);
            }
            Orientation::Matrix => {
                let m = glam::Mat3::from_quat(p.rotation);
                out[3..6].copy_from_slice(&m.x_axis.to_array());
                out[6..9].copy_from_slice(&m.y_axis.to_array());
            }
            Orientation::Omitted => {}
        }
    }
}

/// Everything that defines a task, independent of the engine.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskSpec {
    /// Task name (the catalogue's, or a scene file's `name`).
    pub name: String,
    /// Which description it follows.
    pub profile: Profile,
    /// The world.
    pub scene: Scene,
    /// Bodies PickPlace can move, in state order.
    pub objects: Vec<BodyId>,
    /// Static bodies that are part of the state after the objects.
    pub observed: Vec<BodyId>,
    /// Whether link/unlink macro-actions exist (adds k² link bits to the state).
    pub linking: bool,
    /// Scene joints the robot can untie (each adds an untied bit to the state).
    pub knots: Vec<JointId>,
    /// Hinge angle appended to the state.
    pub hinge: Option<HingeObs>,
    /// How each body's orientation is encoded in the state.
    pub orientation: Orientation,
    /// Start height of each object's origin.
    pub start_z: Vec<f32>,
    /// Whether the start state is settled before it becomes the root (the released code does
    /// not).
    pub settle_start: bool,
    /// Placement ranges.
    pub reach: Reach,
    /// The robot that decides feasibility when the arm is used.
    pub robot: RobotMount,
    /// The goal.
    pub goal: Goal,
    /// Settling.
    pub settle: Settle,
    /// What moves with a picked object.
    pub carry: Carry,
    /// Action layout.
    pub codec: Codec,
    /// Bodies put back to their scene pose before every expansion (the released Bookshelf
    /// resets the book in every `set_state`).
    pub reset_each_expand: Vec<BodyId>,
}

/// The most movable objects a linking task may have: its k² link bits live in a `u64`.
pub const MAX_LINKED_OBJECTS: usize = 8;
/// The most knots a task may have: their untied bits live in a `u32`.
pub const MAX_KNOTS: usize = 32;

impl TaskSpec {
    /// Checks what a hand-built task could get wrong: every handle names a body or joint of
    /// the scene, each object has a start height, and the link and knot bits fit their words.
    pub fn validate(&self) -> Result<(), TaskError> {
        let k = self.k();
        if k == 0 {
            return Err(TaskError::NoObjects);
        }
        if self.linking && k > MAX_LINKED_OBJECTS {
            return Err(TaskError::TooManyLinkedObjects { objects: k, max: MAX_LINKED_OBJECTS });
        }
        if self.knots.len() > MAX_KNOTS {
            return Err(TaskError::TooManyKnots { knots: self.knots.len(), max: MAX_KNOTS });
        }
        if self.start_z.len() != k {
            return Err(TaskError::Dimension { expected: k, got: self.start_z.len() });
        }
        let (bodies, joints) = (self.scene.bodies.len(), self.scene.joints.len());
        let body = |role, id: BodyId| {
            let index = id.index();
            if index < bodies { Ok(()) } else { Err(TaskError::UnknownHandle { role, kind: "body", index, count: bodies }) }
        };
        let slots = k + self.observed.len();
        let slot = |index: usize| {
            if index < slots { Ok(()) } else { Err(TaskError::UnknownHandle { role: "goal", kind: "state slot", index, count: slots }) }
        };
        self.objects.iter().try_for_each(|&b| body("objects", b))?;
        self.observed.iter().try_for_each(|&b| body("observed", b))?;
        self.reset_each_expand.iter().try_for_each(|&b| body("reset_each_expand", b))?;
        if let Some(h) = self.hinge {
            body("hinge", h.body)?;
        }
        for &j in &self.knots {
            if j.index() >= joints {
                return Err(TaskError::UnknownHandle { role: "knots", kind: "joint", index: j.index(), count: joints });
            }
        }
        match &self.goal {
            Goal::Launched { target, surface, .. } => body("goal", *target).and(body("goal", *surface)),
            Goal::Outside { slot: s, .. } | Goal::Below { slot: s, .. } => slot(*s),
            Goal::AllNear { slots: s, .. } => s.iter().try_for_each(|&i| slot(i)),
            Goal::SortedBands { .. } | Goal::Tower { .. } => Ok(()),
        }
    }

    /// Number of movable objects.
    pub fn k(&self) -> usize {
        self.objects.len()
    }

    pub(super) fn slots(&self) -> impl Iterator<Item = BodyId> + '_ {
        self.objects.iter().chain(self.observed.iter()).copied()
    }

    /// Values per body row of the state vector (position, then orientation).
    pub fn row_len(&self) -> usize {
        self.orientation.row_len()
    }

    /// Offset of the link bits in the state vector.
    pub fn link_offset(&self) -> usize {
        self.row_len() * (self.objects.len() + self.observed.len())
    }

    /// Length of the state (observation) vector.
    pub fn obs_dim(&self) -> usize {
        let k = self.k();
        self.link_offset() + if self.linking { k * k } else { 0 } + usize::from(self.hinge.is_some()) + self.knots.len()
    }

    /// The curiosity target dimensions: movable objects' positions, link bits, and in the paper
    /// profile the observed objects' positions and the extra observations too.
    pub fn predict_mask(&self) -> Vec<usize> {
        let (k, w) = (self.k(), self.row_len());
        let mut m: Vec<usize> = (0..k).flat_map(|i| [w * i, w * i + 1, w * i + 2]).collect();
        if self.profile == Profile::Paper {
            m.extend((k..k + self.observed.len()).flat_map(|i| [w * i, w * i + 1, w * i + 2]));
        }
        let lo = self.link_offset();
        if self.linking {
            m.extend(lo..lo + k * k);
        }
        if self.profile == Profile::Paper {
            m.extend(lo + if self.linking { k * k } else { 0 }..self.obs_dim());
        }
        m
    }

    /// The kernel's view of the dimensions.
    pub fn sim_spec(&self) -> SimSpec {
        SimSpec::new(self.obs_dim(), self.action_dim()).with_predict_mask(self.predict_mask())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::{TaskOptions, task_spec};
    use glam::Quat;

    #[test]
    fn a_hand_built_task_with_more_linked_objects_than_link_bits_is_an_error() {
        let mut spec = task_spec("bookshelf", &TaskOptions::default()).unwrap();
        assert_eq!(spec.validate(), Ok(()));
        let extra = spec.objects[0];
        spec.objects = vec![extra; MAX_LINKED_OBJECTS + 1];
        spec.start_z = vec![0.05; MAX_LINKED_OBJECTS + 1];
        assert_eq!(spec.validate(), Err(TaskError::TooManyLinkedObjects { objects: 9, max: 8 }));
        spec.linking = false;
        assert_eq!(spec.validate(), Ok(()), "without links any number of objects fits");
        spec.start_z.pop();
        assert_eq!(spec.validate(), Err(TaskError::Dimension { expected: 9, got: 8 }));
    }

    #[test]
    fn a_hand_built_task_naming_a_missing_body_is_an_error() {
        let mut spec = task_spec("three-stack", &TaskOptions::default()).unwrap();
        let n = spec.scene.bodies.len();
        spec.observed.push(BodyId(n as u32));
        assert_eq!(spec.validate(), Err(TaskError::UnknownHandle { role: "observed", kind: "body", index: n, count: n }));
        spec.observed.clear();
        spec.knots.push(JointId(0));
        assert!(matches!(spec.validate(), Err(TaskError::UnknownHandle { role: "knots", .. })));
        spec.knots.clear();
        spec.objects.clear();
        spec.start_z.clear();
        assert_eq!(spec.validate(), Err(TaskError::NoObjects));
    }

    #[test]
    fn euler_rows_follow_pybullet_order() {
        let q = Quat::from_euler(EulerRot::ZYX, 0.3, -0.2, 0.1);
        let mut row = [0.0; 6];
        Orientation::Euler.write(&Pose::from_parts(Vec3::new(1.0, 2.0, 3.0), q), &mut row);
        let want = [1.0, 2.0, 3.0, 0.1, -0.2, 0.3];
        for (a, b) in row.iter().zip(want) {
            assert!((a - b).abs() < 1e-5, "{row:?}");
        }
    }

    #[test]
    fn matrix_rows_are_continuous_through_gimbal_lock() {
        // Two orientations 0.02 rad apart on either side of pitch = π/2: their Euler rows jump
        // (roll and yaw are arbitrary at the lock), their matrix rows stay close.
        let half_pi = std::f32::consts::FRAC_PI_2;
        let a = Pose::from_parts(Vec3::ZERO, Quat::from_euler(EulerRot::ZYX, 0.0, half_pi - 0.01, 0.0));
        let b = Pose::from_parts(Vec3::ZERO, Quat::from_rotation_y(half_pi + 0.01));
        let rows = |o: Orientation| {
            let (mut ra, mut rb) = ([0.0; 9], [0.0; 9]);
            o.write(&a, &mut ra);
            o.write(&b, &mut rb);
            ra.iter().zip(&rb).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
        };
        assert!(rows(Orientation::Euler) > 3.0, "Euler rows should jump across the lock");
        assert!(rows(Orientation::Matrix) < 0.05, "matrix rows should stay close");
        let mut r = [0.0; 9];
        Orientation::Matrix.write(&Pose::from_translation(Vec3::new(1.0, 2.0, 3.0)), &mut r);
        assert_eq!(r, [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    }
}
