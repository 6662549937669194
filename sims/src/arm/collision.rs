//! The arm's collision model: one capsule per link (plus the gripper palm), the two fingers at
//! the opening a grasp needs, an optional held object rigidly attached to the tool, and checks
//! against the obstacles of an [`ArmWorld`] via parry3d, with a safety margin and
//! self-collision between non-adjacent links.

use super::chain::Frame;
use super::kinematics::Fk;
use glam::Vec3;
use parry3d::math::Pose;
use parry3d::query;
use parry3d::shape::{Capsule, Shape, SharedShape};

/// A capsule rigidly attached to one link frame (endpoints in that frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkCapsule {
    /// Frame index ([`super::chain::Chain::frame_of`]) the capsule moves with.
    pub frame: usize,
    /// First segment endpoint, link frame.
    pub a: Vec3,
    /// Second segment endpoint, link frame.
    pub b: Vec3,
    /// Radius (m).
    pub radius: f32,
    /// Whether this capsule is checked against world obstacles. The base link is not: it is
    /// bolted to the floor it would otherwise always touch.
    pub check_world: bool,
    /// Whether this capsule is checked against a held object. The gripper and the last links
    /// are not: they hold it.
    pub check_held: bool,
}

/// A capsule placed in the world (after FK).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldCapsule {
    /// First endpoint.
    pub a: Vec3,
    /// Second endpoint.
    pub b: Vec3,
    /// Radius.
    pub radius: f32,
}

/// A fixed obstacle: a parry shape at a pose, with a cached bounding sphere for culling.
#[derive(Clone)]
pub struct Obstacle {
    shape: SharedShape,
    pose: Pose,
    center: Vec3,
    radius: f32,
    mins: Vec3,
    maxs: Vec3,
}

impl std::fmt::Debug for Obstacle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Obstacle").field("shape", &self.shape.shape_type()).field("pose", &self.pose).field("radius", &self.radius).finish()
    }
}

impl Obstacle {
    /// The obstacle's shape.
    pub fn shape(&self) -> &dyn Shape {
        &*self.shape
    }

    /// The obstacle's pose.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }
}

/// Why an obstacle could not be added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// The pose has NaN or infinite components.
    #[error("obstacle pose is not finite")]
    NonFinitePose,
}

/// What the arm must not touch: the fixed and movable scene objects except the one being moved.
#[derive(Debug, Clone, Default)]
pub struct ArmWorld {
    obstacles: Vec<Obstacle>,
}

impl ArmWorld {
    /// An empty world.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an obstacle (a [`SharedShape`] is an `Arc`, so sharing shapes between worlds is cheap).
    pub fn push(&mut self, shape: SharedShape, pose: Pose) -> Result<(), WorldError> {
        if !(pose.translation.is_finite() && pose.rotation.is_finite()) {
            return Err(WorldError::NonFinitePose);
        }
        let pose = Pose::from_parts(pose.translation, pose.rotation.normalize());
        let bs = shape.compute_local_bounding_sphere();
        let center = pose * bs.center;
        let aabb = shape.compute_aabb(&pose);
        self.obstacles.push(Obstacle { shape, pose, center, radius: bs.radius, mins: aabb.mins, maxs: aabb.maxs });
        Ok(())
    }

    /// Removes every obstacle, keeping the storage.
    pub fn clear(&mut self) {
        self.obstacles.clear();
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.obstacles.len()
    }

    /// Whether the world has no obstacles.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }
}

/// A movable object placed for a check: its shape and world pose.
#[derive(Clone, Copy)]
pub struct Placed<'a> {
    /// The shape.
    pub shape: &'a dyn Shape,
    /// Its pose in the world.
    pub pose: Pose,
}

/// The capsules of an arm and which pairs of them may collide.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionModel {
    capsules: Vec<LinkCapsule>,
    self_pairs: Vec<(u16, u16)>,
}

impl CollisionModel {
    /// A model from capsules; self-collision is checked for every pair of capsules on
    /// non-adjacent frames that do not already touch in the reference configuration `fk`
    /// (an "allowed collision matrix" built once: capsules that overlap in the zero pose overlap
    /// by construction, e.g. across a short wrist link, and would otherwise always collide).
    pub fn new(capsules: Vec<LinkCapsule>, reference: &Fk, self_margin: f32) -> Self {
        let world: Vec<WorldCapsule> = capsules.iter().map(|c| place(c, &reference.frames)).collect();
        let mut self_pairs = Vec::new();
        for i in 0..capsules.len() {
            for j in i + 1..capsules.len() {
                let (fi, fj) = (capsules[i].frame, capsules[j].frame);
                if fi.abs_diff(fj) <= 1 {
                    continue;
                }
                if capsule_distance(&world[i], &world[j]) <= self_margin {
                    continue;
                }
                self_pairs.push((i as u16, j as u16));
            }
        }
        Self { capsules, self_pairs }
    }

    /// The capsules.
    pub fn capsules(&self) -> &[LinkCapsule] {
        &self.capsules
    }

    /// Capsule index pairs checked for self-collision.
    pub fn self_pairs(&self) -> &[(u16, u16)] {
        &self.self_pairs
    }

    /// Places every capsule for the frames in `fk` into `out` (resized once).
    pub fn place_all(&self, fk: &Fk, out: &mut Vec<WorldCapsule>) {
        out.clear();
        out.extend(self.capsules.iter().map(|c| place(c, &fk.frames)));
    }
}

/// The two fingers of a parallel gripper, open for a check: one capsule either side of the
/// tool's closing axis (y), from the palm face to the TCP plane. A pick between two close
/// neighbours needs the room for the fingers, not only for the palm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fingers {
    /// Gap between the fingers' inner surfaces (m).
    pub opening: f32,
    /// Finger length from the palm face to the TCP (m).
    pub length: f32,
    /// Finger capsule radius (m).
    pub radius: f32,
}

impl Fingers {
    /// The finger capsules in the world for the tool (TCP) frame `tool`: segments at
    /// `y = ±(opening / 2 + radius)` whose rounded ends reach the palm face and the TCP plane.
    pub fn place(&self, tool: &Frame) -> [WorldCapsule; 2] {
        let y = (self.opening * 0.5 + self.radius) as f64;
        // A finger shorter than its diameter is a ball at the palm face.
        let z0 = (self.radius - self.length) as f64;
        let z1 = (-(self.radius as f64)).max(z0);
        [1.0, -1.0].map(|side| WorldCapsule {
            a: tool.transform_point(glam::DVec3::new(0.0, side * y, z0)).as_vec3(),
            b: tool.transform_point(glam::DVec3::new(0.0, side * y, z1)).as_vec3(),
            radius: self.radius,
        })
    }
}

/// What a configuration check tests, beyond the arm itself.
#[derive(Clone, Copy)]
pub struct CheckSpec<'a> {
    /// Fixed and movable obstacles.
    pub world: &'a ArmWorld,
    /// An extra obstacle (the object about to be picked, or just placed).
    pub extra: Option<Placed<'a>>,
    /// An object held by the tool: shape and its pose relative to the tool (TCP) frame.
    pub held: Option<(&'a dyn Shape, Pose)>,
    /// Whether the held object is checked against the world (off while it is lifted from or
    /// lowered onto its support, which it touches by definition).
    pub held_vs_world: bool,
    /// Clearance required between the arm (and held object) and obstacles (m).
    pub margin: f32,
    /// Clearance required between non-adjacent links (m).
    pub self_margin: f32,
    /// The fingers, checked against the world and the extra obstacle like the links (never
    /// against the held object, which they hold); `None` leaves them out.
    pub fingers: Option<Fingers>,
}

/// Whether the arm placed as `placed` (from [`CollisionModel::place_all`]) with tool frame
/// `tool` is collision-free under `spec`.
pub fn config_free(model: &CollisionModel, placed: &[WorldCapsule], tool: &Frame, spec: &CheckSpec<'_>) -> bool {
    for &(i, j) in &model.self_pairs {
        let (ci, cj) = (&placed[i as usize], &placed[j as usize]);
        // Bounding-sphere reject before the exact segment distance.
        let gap = ((ci.a + ci.b) - (cj.a + cj.b)).length() * 0.5 - (ci.b - ci.a).length() * 0.5 - (cj.b - cj.a).length() * 0.5;
        if gap - ci.radius - cj.radius > spec.self_margin {
            continue;
        }
        if capsule_distance(ci, cj) <= spec.self_margin {
            return false;
        }
    }
    let held_pose = spec.held.map(|(_, rel)| tool.to_pose() * rel);
    let extra_box = spec.extra.map(|e| e.shape.compute_aabb(&e.pose));
    let held_box = match (spec.held, held_pose) {
        (Some((shape, _)), Some(hp)) => Some(shape.compute_aabb(&hp)),
        _ => None,
    };
    // A capsule against the world and the extra obstacle.
    let hits_world = |w: &WorldCapsule, lo: Vec3, hi: Vec3| {
        let apart = |mins: Vec3, maxs: Vec3| lo.cmpgt(maxs).any() || hi.cmplt(mins).any();
        for o in &spec.world.obstacles {
            // World-AABB cull first: it removes the floor for every link above it.
            if apart(o.mins, o.maxs) {
                continue;
            }
            if capsule_hits(w, spec.margin, o.center, o.radius, &o.pose, &*o.shape) {
                return true;
            }
        }
        matches!((&spec.extra, &extra_box), (Some(e), Some(bb)) if !apart(bb.mins, bb.maxs)
            && capsule_hits(w, spec.margin, e.pose.translation, f32::INFINITY, &e.pose, e.shape))
    };
    for (c, w) in model.capsules.iter().zip(placed) {
        let pad = w.radius + spec.margin;
        let (lo, hi) = (w.a.min(w.b) - pad, w.a.max(w.b) + pad);
        let apart = |mins: Vec3, maxs: Vec3| lo.cmpgt(maxs).any() || hi.cmplt(mins).any();
        if c.check_world && hits_world(w, lo, hi) {
            return false;
        }
        if c.check_held
            && let (Some((shape, _)), Some(hp), Some(bb)) = (spec.held, held_pose, &held_box)
            && !apart(bb.mins, bb.maxs)
            && capsule_hits(w, spec.margin, hp.translation, f32::INFINITY, &hp, shape)
        {
            return false;
        }
    }
    if let Some(f) = spec.fingers {
        for w in &f.place(tool) {
            let pad = w.radius + spec.margin;
            if hits_world(w, w.a.min(w.b) - pad, w.a.max(w.b) + pad) {
                return false;
            }
        }
    }
    if let (Some((shape, _)), Some(hp), true) = (spec.held, held_pose, spec.held_vs_world) {
        let bb = held_box.unwrap_or_else(|| shape.compute_aabb(&hp));
        let (lo, hi) = (bb.mins - spec.margin, bb.maxs + spec.margin);
        for o in &spec.world.obstacles {
            if lo.cmpgt(o.maxs).any() || hi.cmplt(o.mins).any() {
                continue;
            }
            if shapes_closer_than(&hp, shape, &o.pose, &*o.shape, spec.margin) {
                return false;
            }
        }
    }
    true
}

fn place(c: &LinkCapsule, frames: &[Frame]) -> WorldCapsule {
    let f = &frames[c.frame.min(frames.len() - 1)];
    WorldCapsule { a: f.transform_point(c.a.as_dvec3()).as_vec3(), b: f.transform_point(c.b.as_dvec3()).as_vec3(), radius: c.radius }
}

/// Capsule vs shape within `margin`, culled by bounding spheres first (`radius` = the shape's
/// bounding-sphere radius about `center`; infinity disables the cull). A query parry does not
/// support counts as a collision, so an exotic shape can only make the check conservative.
fn capsule_hits(w: &WorldCapsule, margin: f32, center: Vec3, radius: f32, pose: &Pose, shape: &dyn Shape) -> bool {
    let mid = (w.a + w.b) * 0.5;
    let reach = (w.b - w.a).length() * 0.5 + w.radius + margin;
    if radius.is_finite() && (mid - center).length() > reach + radius {
        return false;
    }
    let cap = Capsule::new(w.a, w.b, w.radius + margin);
    query::intersection_test(&Pose::IDENTITY, &cap, pose, shape).map(|r| r.intersecting).unwrap_or(true)
}

fn shapes_closer_than(p1: &Pose, s1: &dyn Shape, p2: &Pose, s2: &dyn Shape, margin: f32) -> bool {
    if margin <= 0.0 {
        return query::intersection_test(p1, s1, p2, s2).map(|r| r.intersecting).unwrap_or(true);
    }
    query::distance(p1, s1, p2, s2).map(|d| d.distance < margin).unwrap_or(true)
}

/// Surface distance between two capsules (negative when they overlap).
pub fn capsule_distance(c1: &WorldCapsule, c2: &WorldCapsule) -> f32 {
    segment_distance(c1.a, c1.b, c2.a, c2.b) - c1.radius - c2.radius
}

/// Distance between segments `p1q1` and `p2q2` (Ericson, Real-Time Collision Detection §5.1.9).
pub fn segment_distance(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> f32 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    const EPS: f32 = 1e-12;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > EPS { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}
