//! The task description: scene, objects, state layout, goal, settling and codec — everything
//! that defines a task independently of the physics engine.

use super::{Codec, Goal, Profile, Reach, Settle, reparameterize};
use crate::scene::{BodyId, JointId, Pose, Scene};
use crate::tasks::TaskError;
use curio::SimSpec;
use glam::{EulerRot, Vec3};
use serde::{Deserialize, Serialize};

/// The robot that decides feasibility when the arm is used, and how it is set up: the built-in
/// iiwa 14 (the released code scales it per task) or a serial arm from a URDF document, where its
/// base stands, and the configuration it waits in between macro-actions (a scene with furniture
/// beside the base needs the arm to wait facing away from it). The placement annulus, the
/// action codec, the start sampler's annuli and the `beyond` goal measure from the base's
/// vertical ([`TaskSpec::base_xy`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotMount {
    /// Where the arm's base stands (the world origin, facing +x, in every built-in task).
    pub base: RobotBase,
    /// Scale of the arm (1.0 = the arm as built or described).
    pub scale: f64,
    /// Bearing of the home pose about the base's vertical axis (rad; 0 faces the base's own +x,
    /// which its yaw turns), added to the home configuration's first joint.
    pub home_bearing: f64,
    /// The arm's URDF document; `None` for the built-in iiwa 14.
    pub urdf: Option<UrdfArm>,
    /// The home configuration, one value per moving joint (rad or m) before `home_bearing`;
    /// `None` for the arm's own (the iiwa's [`crate::arm::IIWA_HOME`], a URDF arm's zero
    /// configuration clamped into its limits).
    pub home: Option<Vec<f64>>,
}

/// Where a robot's base stands: a position and a turn about the vertical. Only a yaw: the tasks'
/// placement annulus, heights and grasps are all about the vertical through the base (the
/// arm stands on the floor or a table), so a tilted or wall-mounted base would need a different
/// placement region and reach test, not just another rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotBase {
    /// Position of the base link's origin in the world, m.
    pub at: [f64; 3],
    /// Turn of the base about the vertical, rad (0: the arm's own x axis along the world's +x).
    pub yaw: f64,
}

impl RobotBase {
    /// At the world origin, unturned: every built-in task's base.
    pub const ORIGIN: RobotBase = RobotBase { at: [0.0; 3], yaw: 0.0 };

    /// The base link's pose in the world, as the arm's chain is mounted
    /// ([`crate::arm::Chain::with_mount`]); the identity for [`RobotBase::ORIGIN`].
    pub fn frame(&self) -> crate::arm::Frame {
        crate::arm::Frame::new(glam::DVec3::from_array(self.at), glam::DQuat::from_rotation_z(self.yaw))
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.at.iter().all(|v| v.is_finite()) && self.yaw.is_finite()
    }
}

/// A serial arm described by a URDF document, as a task names it.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// Where it was read from, as the task names it (a scene file's `robot.urdf`, relative to the
    /// scene file).
    pub path: std::path::PathBuf,
    /// The document.
    pub xml: std::sync::Arc<str>,
}

/// Capsule radius of every link of an arm loaded from a URDF file (m): the URDF's collision
/// geometry is not read. 0.05 m clears a grasped 0.1 m cube with the default gripper; 0.06 m does not.
pub const URDF_LINK_RADIUS: f32 = 0.05;

impl RobotMount {
    /// The released stacking tasks' arm: scale 1.2, waiting towards +x.
    pub const STACKING: RobotMount = RobotMount { base: RobotBase::ORIGIN, scale: 1.2, home_bearing: 0.0, urdf: None, home: None };
    /// The released Push-Away and Bookshelf arm: scale 1.0, waiting towards +x.
    pub const UNSCALED: RobotMount = RobotMount { base: RobotBase::ORIGIN, scale: 1.0, home_bearing: 0.0, urdf: None, home: None };

    /// The arm of the URDF document `xml` read from `path`, unscaled, at its own home.
    pub fn from_urdf(path: impl Into<std::path::PathBuf>, xml: &str) -> RobotMount {
        RobotMount { urdf: Some(UrdfArm { path: path.into(), xml: xml.into() }), ..RobotMount::UNSCALED }
    }

    /// The arm this mount describes: the iiwa 14 ([`crate::arm::Arm::iiwa14_mounted`]), or the
    /// URDF's serial chain (base and tip found by [`crate::arm::Chain::urdf_endpoints`]) with its
    /// link offsets and prismatic travel scaled, capsules of [`URDF_LINK_RADIUS`] and the default
    /// gripper (both scaled too); then the home configuration; then the base stood where
    /// [`RobotMount::base`] says (an unmoved base mounts the identity, which changes nothing).
    pub fn build_arm(&self) -> Result<crate::arm::Arm, crate::arm::ArmError> {
        if !self.base.is_finite() {
            return Err(crate::arm::ArmError::InvalidParameter(format!("base {:?}", self.base)));
        }
        self.build_unmounted()?.with_mount(self.base.frame())
    }

    /// The arm at the world origin, before [`RobotMount::base`] is applied.
    fn build_unmounted(&self) -> Result<crate::arm::Arm, crate::arm::ArmError> {
        use crate::arm::{Arm, Chain, Gripper, JointKind};
        let turned = |mut home: Vec<f64>| {
            if let Some(first) = home.first_mut() {
                *first += self.home_bearing;
            }
            home
        };
        let Some(urdf) = &self.urdf else {
            let arm = Arm::iiwa14_mounted(self)?;
            return match &self.home {
                None => Ok(arm),
                Some(home) => arm.with_home(turned(home.clone())),
            };
        };
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(crate::arm::ArmError::InvalidParameter(format!("scale {}", self.scale)));
        }
        let (base, tip) = Chain::urdf_endpoints(&urdf.xml)?;
        let chain = Chain::from_urdf(&urdf.xml, &base, &tip)?;
        let s = self.scale;
        let joints = chain
            .joints()
            .iter()
            .cloned()
            .map(|mut j| {
                j.origin.translation *= s;
                if j.kind == JointKind::Prismatic {
                    (j.lower, j.upper) = (j.lower * s, j.upper * s);
                }
                j
            })
            .collect();
        let chain = Chain::new(base, joints)?;
        let home = self.home.clone().unwrap_or_else(|| {
            chain.joints().iter().filter(|j| j.kind != JointKind::Fixed).map(|j| 0.0f64.clamp(j.lower, j.upper)).collect()
        });
        Arm::from_chain(chain, &[URDF_LINK_RADIUS], Gripper::default(), s, turned(home))
    }
}

/// Where the start sampler draws one object's x, y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartRegion {
    /// The placement annulus ([`Reach::radius`] about the base) at any bearing: the released
    /// sampler.
    Placement,
    /// Radius in `radius` from the base's vertical ([`TaskSpec::base_xy`]), world bearing (rad,
    /// 0 = +x, whatever the base's yaw) in `bearing`.
    Annulus {
        /// `[min, max]`, m.
        radius: [f32; 2],
        /// `[lo, hi]`, rad.
        bearing: [f32; 2],
    },
    /// x in `[min[0], max[0]]`, y in `[min[1], max[1]]`: world coordinates.
    Rect {
        /// Lower corner, m.
        min: [f32; 2],
        /// Upper corner, m.
        max: [f32; 2],
    },
}

/// How one object's start pose is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectStart {
    /// x, y uniform on `region`, at the object's [`TaskSpec::start_z`], turned about the vertical
    /// by a yaw uniform in `yaw` (rad), or unrotated without one.
    Sampled {
        /// Where x, y are drawn.
        region: StartRegion,
        /// `[lo, hi]` of the yaw, rad.
        yaw: Option<[f32; 2]>,
    },
    /// Always at this pose (its height is the pose's, not [`TaskSpec::start_z`]).
    Fixed(Pose),
}

impl ObjectStart {
    /// The released sampler: on the placement annulus, unrotated.
    pub const PLACEMENT: ObjectStart = ObjectStart::Sampled { region: StartRegion::Placement, yaw: None };

    /// Checks the ranges: finite, `min ≤ max`, radii non-negative, a fixed pose finite.
    pub fn validate(&self) -> Result<(), String> {
        let range = |r: [f32; 2], what: &str| {
            if r.iter().all(|v| v.is_finite()) && r[0] <= r[1] { Ok(()) } else { Err(format!("{what} {r:?} is not a finite [lo, hi]")) }
        };
        match *self {
            ObjectStart::Sampled { region, yaw } => {
                if let Some(y) = yaw {
                    range(y, "yaw")?;
                }
                match region {
                    StartRegion::Placement => Ok(()),
                    StartRegion::Annulus { radius, bearing } => {
                        range(radius, "radius")?;
                        range(bearing, "bearing")?;
                        if radius[0] < 0.0 { Err(format!("radius {radius:?} is negative")) } else { Ok(()) }
                    }
                    StartRegion::Rect { min, max } => range([min[0], max[0]], "x").and(range([min[1], max[1]], "y")),
                }
            }
            ObjectStart::Fixed(p) => {
                if super::sim::sane(&p) {
                    Ok(())
                } else {
                    Err("a fixed start pose is non-finite or outside the world".into())
                }
            }
        }
    }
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
    /// How each object's start pose is drawn, one per object; empty when every object starts as
    /// [`ObjectStart::PLACEMENT`] (the released sampler, and every built-in task).
    pub start: Vec<ObjectStart>,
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
        if !self.start.is_empty() && self.start.len() != k {
            return Err(TaskError::Dimension { expected: k, got: self.start.len() });
        }
        self.start.iter().try_for_each(|s| s.validate()).map_err(TaskError::Start)?;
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
        self.goal.check().map_err(TaskError::Goal)?;
        let mut leaves = vec![];
        self.goal.for_each_leaf(&mut |g| leaves.push(g));
        leaves.into_iter().try_for_each(|g| match g {
            Goal::Launched { target, surface, .. } => body("goal", *target).and(body("goal", *surface)),
            Goal::Outside { slot: s, .. } | Goal::Below { slot: s, .. } => slot(*s),
            Goal::AllNear { slots: s, .. } => s.iter().try_for_each(|&i| slot(i)),
            Goal::SortedBands { .. } | Goal::Tower { .. } | Goal::AllOf(_) | Goal::AnyOf(_) => Ok(()),
        })
    }

    /// Number of movable objects.
    pub fn k(&self) -> usize {
        self.objects.len()
    }

    /// The horizontal position of the robot's base ([`RobotMount::base`]): the centre of the
    /// placement annulus the codec decodes onto, of the start sampler's annuli and of the
    /// `beyond` goal's distance. `[0, 0]` in every built-in task.
    pub fn base_xy(&self) -> [f32; 2] {
        [self.robot.base.at[0] as f32, self.robot.base.at[1] as f32]
    }

    /// How object `i` starts.
    pub fn object_start(&self, i: usize) -> ObjectStart {
        self.start.get(i).copied().unwrap_or(ObjectStart::PLACEMENT)
    }

    /// Object `i`'s start pose from four uniform draws in [−1, 1): the first two place it on its
    /// region (bearing and radius, or x and y), the third turns it within its yaw range. The
    /// released sampler is [`ObjectStart::PLACEMENT`], and it draws the same four numbers per
    /// object, so every task's start states are those of the code before per-object starts.
    pub fn start_pose(&self, i: usize, u: &[f32; 4]) -> Pose {
        let [cx, cy] = self.base_xy();
        let polar = |bearing: [f32; 2], radius: [f32; 2]| {
            let th = reparameterize(u[0], bearing[0], bearing[1]);
            let r = reparameterize(u[1], radius[0], radius[1]);
            (cx + r * th.cos(), cy + r * th.sin())
        };
        match self.object_start(i) {
            ObjectStart::Fixed(p) => p,
            ObjectStart::Sampled { region, yaw } => {
                let (x, y) = match region {
                    StartRegion::Placement => polar([-std::f32::consts::PI, std::f32::consts::PI], self.reach.radius),
                    StartRegion::Annulus { radius, bearing } => polar(bearing, radius),
                    StartRegion::Rect { min, max } => (reparameterize(u[0], min[0], max[0]), reparameterize(u[1], min[1], max[1])),
                };
                let at = Vec3::new(x, y, self.start_z[i]);
                match yaw {
                    None => Pose::from_translation(at),
                    Some([lo, hi]) => Pose::from_parts(at, glam::Quat::from_rotation_z(reparameterize(u[2], lo, hi))),
                }
            }
        }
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
