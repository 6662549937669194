//! The arm in a picture: one group per collision capsule of its links and per finger, placed by
//! forward kinematics — what the planner checks the arm as is what the viewer sees.

use super::{Group, Model, ModelPart, RenderError, Rgb};
use crate::arm::{Arm, Fingers, Fk, WorldCapsule};
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

/// Colour of the arm's links.
pub const ARM: Rgb = [110, 116, 128];
/// Colour of the fingers.
pub const FINGER: Rgb = [60, 62, 70];

/// The groups an arm adds to a [`Model`], and the scratch to place them for a configuration.
#[derive(Debug, Clone)]
pub struct ArmModel {
    /// The model group of the first capsule; the rest follow in order, the two fingers last.
    first: usize,
    links: usize,
    fingers: Fingers,
    tcp_frame: usize,
    fk: Fk,
    placed: Vec<WorldCapsule>,
}

/// Shortest capsule segment drawn: a capsule whose ends coincide is drawn as (nearly) a ball.
const MIN_HALF_HEIGHT: f32 = 1e-4;

fn capsule_group(c: &WorldCapsule, colour: Rgb) -> Result<Group, RenderError> {
    let half = (c.a.distance(c.b) * 0.5).max(MIN_HALF_HEIGHT);
    let part = ModelPart::new(SharedShape::capsule_z(half, c.radius), Pose::IDENTITY).ok_or(RenderError::BadShape(usize::MAX))?;
    Ok(Group { parts: vec![part], colour, ground: false })
}

/// The pose that puts a capsule along local z, centred at the origin, onto `c`.
fn capsule_pose(c: &WorldCapsule) -> Pose {
    let axis = (c.b - c.a).try_normalize().unwrap_or(Vec3::Z);
    Pose::from_parts((c.a + c.b) * 0.5, Quat::from_rotation_arc(Vec3::Z, axis))
}

impl ArmModel {
    /// Adds `arm`'s link capsules and its two fingers (at `fingers`' opening) to `model`.
    pub fn add_to(model: &mut Model, arm: &Arm, fingers: Fingers) -> Result<ArmModel, RenderError> {
        let mut fk = Fk::new(arm.chain());
        arm.chain().forward_frames(arm.home(), &mut fk);
        let mut placed = Vec::new();
        arm.collision().place_all(&fk, &mut placed);
        let first = model.len();
        for c in &placed {
            model.push(capsule_group(c, ARM)?);
        }
        for c in fingers.place(&fk.frames[arm.tcp_frame()]) {
            model.push(capsule_group(&c, FINGER)?);
        }
        Ok(ArmModel { first, links: placed.len(), fingers, tcp_frame: arm.tcp_frame(), fk, placed })
    }

    /// The model groups this arm occupies.
    pub fn groups(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.links + 2
    }

    /// Writes the poses of the arm's groups at joint values `q` into `poses` (a whole frame's
    /// poses, indexed like the model's groups); `q` is used as [`crate::arm::Chain::forward`]
    /// uses it. Returns the TCP's pose.
    pub fn place(&mut self, arm: &Arm, q: &[f64], poses: &mut [Pose]) -> Pose {
        arm.chain().forward_frames(q, &mut self.fk);
        self.placed.clear();
        arm.collision().place_all(&self.fk, &mut self.placed);
        let tool = self.fk.frames[self.tcp_frame];
        let fingers = self.fingers.place(&tool);
        for (k, c) in self.placed.iter().chain(fingers.iter()).enumerate() {
            if let Some(p) = poses.get_mut(self.first + k) {
                *p = capsule_pose(c);
            }
        }
        tool.to_pose()
    }
}
