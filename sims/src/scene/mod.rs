//! A backend-agnostic description of a manipulation world, so every physics engine builds the
//! same tasks from one source: bodies (shapes, mass, material, fixed or dynamic) and the joints
//! between them (hinges, ropes, fixed links).
//!
//! Frames: z up, metres, kilograms, seconds. Capsules and cylinders have their axis along their
//! local z (engines whose primitives use another axis rotate them, see [`Part::engine_local`]).

use glam::{Quat, Vec3};
use parry3d::shape::SharedShape;

pub use parry3d::math::Pose;

mod contact;

pub use contact::{BodyParts, TOUCH_DISTANCE, body_shapes, contact_point, parts_distance, penetration_depth, touch};

/// A body of a [`Scene`]: its index in [`Scene::bodies`]. A typed handle, so a body is never
/// confused with a movable object's index in a task's state (a plain `usize`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct BodyId(pub u32);

/// A joint of a [`Scene`]: its index in [`Scene::joints`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct JointId(pub u32);

impl BodyId {
    /// The handle as an index into per-body lists.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The handles of a world with `count` bodies, in order.
    pub fn all(count: usize) -> impl Iterator<Item = BodyId> {
        (0..count as u32).map(BodyId)
    }
}

impl std::fmt::Display for BodyId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::fmt::Display for JointId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl JointId {
    /// The handle as an index into per-joint lists.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A collision shape in its part's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box given by its half extents.
    Cuboid {
        /// Half the side lengths along x, y, z.
        half_extents: Vec3,
    },
    /// A sphere.
    Ball {
        /// Radius.
        radius: f32,
    },
    /// A capsule along local z.
    Capsule {
        /// Half the length of the cylindrical segment.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
    /// A cylinder along local z.
    Cylinder {
        /// Half the height.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
    /// The convex hull of a point cloud.
    ConvexHull {
        /// The points (at least four, not coplanar).
        points: Vec<Vec3>,
    },
}

impl Shape {
    /// A box from its full side lengths.
    pub fn cuboid(x: f32, y: f32, z: f32) -> Self {
        Shape::Cuboid { half_extents: Vec3::new(x, y, z) * 0.5 }
    }

    /// Volume, used to share a body's mass between its parts.
    pub fn volume(&self) -> f32 {
        use std::f32::consts::PI;
        match self {
            Shape::Cuboid { half_extents: h } => 8.0 * h.x * h.y * h.z,
            Shape::Ball { radius: r } => 4.0 / 3.0 * PI * r * r * r,
            Shape::Capsule { half_height, radius: r } => PI * r * r * (2.0 * half_height + 4.0 / 3.0 * r),
            Shape::Cylinder { half_height, radius: r } => PI * r * r * 2.0 * half_height,
            Shape::ConvexHull { .. } => self.to_parry().map(|s| s.mass_properties(1.0).mass()).unwrap_or(0.0),
        }
    }

    /// The parry shape in the engine-local frame ([`Part::engine_local`]); `None` for a
    /// degenerate hull or a non-positive dimension.
    pub fn to_parry(&self) -> Option<SharedShape> {
        let pos = |v: f32| v.is_finite() && v > 0.0;
        match self {
            Shape::Cuboid { half_extents: h } => (pos(h.x) && pos(h.y) && pos(h.z)).then(|| SharedShape::cuboid(h.x, h.y, h.z)),
            Shape::Ball { radius } => pos(*radius).then(|| SharedShape::ball(*radius)),
            Shape::Capsule { half_height, radius } => {
                (pos(*half_height) && pos(*radius)).then(|| SharedShape::capsule_z(*half_height, *radius))
            }
            Shape::Cylinder { half_height, radius } => {
                (pos(*half_height) && pos(*radius)).then(|| SharedShape::cylinder(*half_height, *radius))
            }
            Shape::ConvexHull { points } => {
                if points.len() < 4 || points.iter().any(|p| !p.is_finite()) {
                    return None;
                }
                SharedShape::convex_hull(points)
            }
        }
    }
}

/// One collision shape of a body, placed in the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// The shape.
    pub shape: Shape,
    /// Its pose in the body frame.
    pub local: Pose,
}

impl Part {
    /// A part at the body origin.
    pub fn new(shape: Shape) -> Self {
        Self { shape, local: Pose::IDENTITY }
    }

    /// A part offset from the body origin.
    pub fn at(shape: Shape, offset: Vec3) -> Self {
        Self { shape, local: Pose::from_translation(offset) }
    }

    /// The pose of [`Shape::to_parry`]'s shape in the body frame. parry's cylinder runs along
    /// y, so it is turned onto z here, once for every engine.
    pub fn engine_local(&self) -> Pose {
        match self.shape {
            Shape::Cylinder { .. } => self.local * Pose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
            _ => self.local,
        }
    }
}

/// Whether a body moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    /// Never moves (floor, shelf, pulley, seesaw base).
    Fixed,
    /// Moves under gravity, contacts and joints.
    Dynamic,
}

/// Surface properties of a body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Coulomb friction coefficient.
    pub friction: f32,
    /// Restitution (bounciness) in [0, 1].
    pub restitution: f32,
}

impl Material {
    /// Bullet's default surface (friction 0.5, no restitution), which every released task uses.
    pub const BULLET_DEFAULT: Material = Material { friction: 0.5, restitution: 0.0 };
}

/// One rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDesc {
    /// A name for messages and renderers.
    pub name: String,
    /// Fixed or dynamic.
    pub kind: BodyKind,
    /// Collision shapes (at least one).
    pub parts: Vec<Part>,
    /// Total mass in kg, shared between parts by volume (ignored for fixed bodies).
    pub mass: f32,
    /// Surface.
    pub material: Material,
    /// Initial pose.
    pub pose: Pose,
    /// Linear and angular velocity damping (0 for free bodies).
    pub damping: f32,
    /// The colour renderers draw it in, RGB in [0, 1] (sRGB); `None` leaves it to the
    /// renderer (its palette). Physics ignores it.
    pub colour: Option<[f32; 3]>,
}

impl BodyDesc {
    /// A dynamic single-shape body.
    pub fn dynamic(name: &str, shape: Shape, mass: f32, pose: Pose) -> Self {
        Self {
            name: name.to_string(),
            kind: BodyKind::Dynamic,
            parts: vec![Part::new(shape)],
            mass,
            material: Material::BULLET_DEFAULT,
            pose,
            damping: 0.0,
            colour: None,
        }
    }

    /// A fixed body made of parts.
    pub fn fixed(name: &str, parts: Vec<Part>, pose: Pose) -> Self {
        Self {
            name: name.to_string(),
            kind: BodyKind::Fixed,
            parts,
            mass: 0.0,
            material: Material::BULLET_DEFAULT,
            pose,
            damping: 0.0,
            colour: None,
        }
    }

    /// The same body with another material.
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        self
    }
}

/// What a joint constrains.
#[derive(Debug, Clone, PartialEq)]
pub enum JointKind {
    /// A revolute joint (the seesaw pivot): body b turns about `axis` through the anchors.
    Hinge {
        /// Rotation axis in body a's frame (unit).
        axis: Vec3,
        /// Anchor in body a's frame.
        anchor_a: Vec3,
        /// Anchor in body b's frame.
        anchor_b: Vec3,
        /// Angle limits in radians, if any.
        limits: Option<[f32; 2]>,
        /// Maximum friction torque in N·m the pivot resists turning with (0 = frictionless).
        friction_torque: f32,
    },
    /// A massless rope: the anchors stay at most `length` apart (a rope over a fixed pulley
    /// whose other end is tied down holds the bucket like this).
    Rope {
        /// Anchor in body a's frame.
        anchor_a: Vec3,
        /// Anchor in body b's frame.
        anchor_b: Vec3,
        /// Maximum distance between the anchors.
        length: f32,
    },
    /// A rigid link: `frame_a` in a coincides with `frame_b` in b.
    Fixed {
        /// Frame in body a.
        frame_a: Pose,
        /// Frame in body b.
        frame_b: Pose,
    },
}

/// A joint between two bodies, created with the world (run-time links are added through
/// [`crate::physics::Physics::add_link`]).
#[derive(Debug, Clone, PartialEq)]
pub struct JointDesc {
    /// A name for messages.
    pub name: String,
    /// First body.
    pub a: BodyId,
    /// Second body.
    pub b: BodyId,
    /// The constraint.
    pub kind: JointKind,
}

/// How two touching bodies' friction coefficients combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionCombine {
    /// The product (Bullet's rule, so 0.5 on 0.5 gives 0.25, as in the released tasks).
    Multiply,
    /// The mean.
    Average,
}

/// A whole world.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Gravity (the released tasks use (0, 0, −10)).
    pub gravity: Vec3,
    /// Bodies; a [`BodyId`] indexes this list.
    pub bodies: Vec<BodyDesc>,
    /// Joints present at the start; a [`JointId`] indexes this list.
    pub joints: Vec<JointDesc>,
    /// Friction combination rule.
    pub friction_combine: FrictionCombine,
}

/// Why a scene cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// A body has no parts, a degenerate shape, or a non-finite or non-positive value.
    #[error("body {index} ({name}): {reason}")]
    BadBody {
        /// Body index.
        index: usize,
        /// Body name.
        name: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A joint refers to a missing body, joins a body to itself, or has bad values.
    #[error("joint {index} ({name}): {reason}")]
    BadJoint {
        /// Joint index.
        index: usize,
        /// Joint name.
        name: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// More bodies or joints than a 32-bit handle addresses.
    #[error("more than 2^32 bodies or joints")]
    TooLarge,
}

impl Scene {
    /// An empty world with the released gravity and Bullet's friction rule.
    pub fn new() -> Self {
        Self { gravity: Vec3::new(0.0, 0.0, -10.0), bodies: Vec::new(), joints: Vec::new(), friction_combine: FrictionCombine::Multiply }
    }

    /// Adds a body and returns its id.
    pub fn add_body(&mut self, body: BodyDesc) -> BodyId {
        self.bodies.push(body);
        // A scene past u32::MAX bodies cannot be built by any engine; `validate` refuses it.
        BodyId(u32::try_from(self.bodies.len() - 1).unwrap_or(u32::MAX))
    }

    /// Adds a joint and returns its id.
    pub fn add_joint(&mut self, joint: JointDesc) -> JointId {
        self.joints.push(joint);
        JointId(u32::try_from(self.joints.len() - 1).unwrap_or(u32::MAX))
    }

    /// Every body's collision parts ([`body_shapes`]), indexed by [`BodyId`]; the first body
    /// with a degenerate part is the error.
    pub fn shapes(&self) -> Result<Vec<BodyParts>, BodyId> {
        self.body_ids().map(|id| body_shapes(&self.bodies[id.index()]).ok_or(id)).collect()
    }

    /// Every body's handle, in order.
    pub fn body_ids(&self) -> impl Iterator<Item = BodyId> + use<> {
        BodyId::all(self.bodies.len())
    }

    /// The released floor: an 8 × 8 × 0.1 m fixed box with its top face at z = 0.
    pub fn add_floor(&mut self) -> BodyId {
        self.add_body(BodyDesc::fixed(
            "floor",
            vec![Part::new(Shape::cuboid(8.0, 8.0, 0.1))],
            Pose::from_translation(Vec3::new(0.0, 0.0, -0.05)),
        ))
    }

    /// Checks every value an engine would trip over.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.bodies.len() > u32::MAX as usize || self.joints.len() > u32::MAX as usize {
            return Err(SceneError::TooLarge);
        }
        for (index, b) in self.bodies.iter().enumerate() {
            let bad = |reason| Err(SceneError::BadBody { index, name: b.name.clone(), reason });
            if b.parts.is_empty() {
                return bad("no collision parts");
            }
            if b.parts.iter().any(|p| p.shape.to_parry().is_none() || !p.local.is_finite()) {
                return bad("degenerate shape or non-finite part pose");
            }
            if b.kind == BodyKind::Dynamic && !(b.mass.is_finite() && b.mass > 0.0) {
                return bad("a dynamic body needs a positive finite mass");
            }
            if !(b.material.friction.is_finite() && b.material.friction >= 0.0 && b.material.restitution.is_finite()) {
                return bad("bad material");
            }
            if !(b.pose.is_finite() && b.damping.is_finite() && b.damping >= 0.0) {
                return bad("non-finite pose or bad damping");
            }
        }
        for (index, j) in self.joints.iter().enumerate() {
            let bad = |reason| Err(SceneError::BadJoint { index, name: j.name.clone(), reason });
            if j.a.index() >= self.bodies.len() || j.b.index() >= self.bodies.len() {
                return bad("unknown body");
            }
            if j.a == j.b {
                return bad("joins a body to itself");
            }
            let finite = match &j.kind {
                JointKind::Hinge { axis, anchor_a, anchor_b, limits, friction_torque } => {
                    axis.is_finite()
                        && axis.length() > 0.5
                        && anchor_a.is_finite()
                        && anchor_b.is_finite()
                        && limits.is_none_or(|l| l[0].is_finite() && l[1].is_finite() && l[0] <= l[1])
                        && friction_torque.is_finite()
                        && *friction_torque >= 0.0
                }
                JointKind::Rope { anchor_a, anchor_b, length } => {
                    anchor_a.is_finite() && anchor_b.is_finite() && length.is_finite() && *length > 0.0
                }
                JointKind::Fixed { frame_a, frame_b } => frame_a.is_finite() && frame_b.is_finite(),
            };
            if !finite {
                return bad("non-finite or out-of-range joint parameters");
            }
        }
        Ok(())
    }
}

impl Default for Scene {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_scenes_are_rejected() {
        let mut s = Scene::new();
        s.add_body(BodyDesc::dynamic("cube", Shape::cuboid(0.1, 0.1, 0.1), -1.0, Pose::IDENTITY));
        assert!(matches!(s.validate(), Err(SceneError::BadBody { index: 0, .. })));
        s.bodies[0].mass = 0.1;
        assert!(s.validate().is_ok());
        s.add_joint(JointDesc {
            name: "self".into(),
            a: BodyId(0),
            b: BodyId(0),
            kind: JointKind::Fixed { frame_a: Pose::IDENTITY, frame_b: Pose::IDENTITY },
        });
        assert!(matches!(s.validate(), Err(SceneError::BadJoint { index: 0, .. })));
    }
}
