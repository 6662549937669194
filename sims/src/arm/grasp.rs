//! Grasps for a parallel gripper on boxes, cylinders (rods) and balls: tool poses relative to
//! the object, generated over the object's faces and sorted per use from top-down to side.
//!
//! Tool (TCP) frame convention: +z is the approach direction (out of the flange, into the
//! object), +y is the axis the fingers close along, x = y × z. The TCP sits between the finger
//! tips; the palm is `finger_length` behind it along −z.

use super::chain::Frame;
use glam::{DMat3, DQuat, DVec3, Vec3};
use parry3d::shape::{Ball, Cuboid, Cylinder, Shape, SharedShape};

/// The shape of an object the arm may pick (its own frame: parry conventions, cylinders along y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeldShape {
    /// A box with these half extents.
    Cuboid {
        /// Half extents along x, y, z.
        half_extents: Vec3,
    },
    /// A cylinder (or rod) along the local y axis.
    Cylinder {
        /// Half length along y.
        half_height: f32,
        /// Radius.
        radius: f32,
    },
    /// A ball.
    Ball {
        /// Radius.
        radius: f32,
    },
}

impl HeldShape {
    /// Whether every dimension is finite and positive.
    pub fn is_valid(&self) -> bool {
        let ok = |v: f32| v.is_finite() && v > 0.0;
        match *self {
            HeldShape::Cuboid { half_extents: h } => ok(h.x) && ok(h.y) && ok(h.z),
            HeldShape::Cylinder { half_height, radius } => ok(half_height) && ok(radius),
            HeldShape::Ball { radius } => ok(radius),
        }
    }

    /// The parry shape by value (no allocation), for collision checks.
    pub fn to_parry(&self) -> ParryHeld {
        match *self {
            HeldShape::Cuboid { half_extents } => ParryHeld::Cuboid(Cuboid::new(half_extents)),
            HeldShape::Cylinder { half_height, radius } => ParryHeld::Cylinder(Cylinder::new(half_height, radius)),
            HeldShape::Ball { radius } => ParryHeld::Ball(Ball::new(radius)),
        }
    }

    /// The parry shape behind an `Arc`, for an [`super::ArmWorld`] obstacle.
    pub fn to_shared(&self) -> SharedShape {
        match *self {
            HeldShape::Cuboid { half_extents: h } => SharedShape::cuboid(h.x, h.y, h.z),
            HeldShape::Cylinder { half_height, radius } => SharedShape::cylinder(half_height, radius),
            HeldShape::Ball { radius } => SharedShape::ball(radius),
        }
    }
}

/// A [`HeldShape`] as a parry shape held by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParryHeld {
    /// A box.
    Cuboid(Cuboid),
    /// A cylinder along y.
    Cylinder(Cylinder),
    /// A ball.
    Ball(Ball),
}

impl ParryHeld {
    /// The shape as a parry trait object.
    pub fn as_shape(&self) -> &dyn Shape {
        match self {
            ParryHeld::Cuboid(s) => s,
            ParryHeld::Cylinder(s) => s,
            ParryHeld::Ball(s) => s,
        }
    }
}

/// One grasp: where the TCP goes relative to the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// TCP pose in the object frame.
    pub tool_in_object: Frame,
    /// Finger separation the grasp needs (m).
    pub width: f32,
    /// Generation order (the tie-break that keeps sorting deterministic).
    pub index: u32,
}

/// Gripper dimensions the grasps depend on (already scaled).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspParams {
    /// Widest finger opening (m).
    pub max_opening: f32,
    /// Finger length from the palm face to the TCP (m).
    pub finger_length: f32,
    /// Palm radius (m), for how deep a tilted grasp may go.
    pub palm_radius: f32,
    /// Gap kept between the palm and the grasped face (m).
    pub clearance: f32,
    /// Tilts about the closing axis added to each straight grasp (rad; 0 is always included).
    pub tilt: f32,
}

/// Appends every grasp of `shape` to `out` (cleared first).
pub fn generate(shape: &HeldShape, p: &GraspParams, out: &mut Vec<Grasp>) {
    out.clear();
    let mut push = |normal: DVec3, close: DVec3, half_depth: f64, width: f64, offset: DVec3| {
        if width > p.max_opening as f64 {
            return;
        }
        for tilt in [0.0, p.tilt as f64, -p.tilt as f64] {
            if tilt != 0.0 && p.tilt <= 0.0 {
                continue;
            }
            let (s, c) = tilt.sin_cos();
            let reach = p.finger_length as f64 * c - p.palm_radius as f64 * s.abs() - p.clearance as f64;
            let depth = reach.min(half_depth);
            if depth < 0.005 {
                continue;
            }
            // Straight tool: z = −normal, y = close; then tilt about y.
            let z = -normal;
            let y = close;
            let x = y.cross(z);
            let base = DQuat::from_mat3(&DMat3::from_cols(x, y, z));
            let rotation = (base * DQuat::from_axis_angle(DVec3::Y, tilt)).normalize();
            let tcp = normal * (half_depth - depth) + offset;
            let index = out.len() as u32;
            out.push(Grasp { tool_in_object: Frame::new(tcp, rotation), width: width as f32, index });
        }
    };
    let axes = [DVec3::X, DVec3::Y, DVec3::Z];
    match *shape {
        HeldShape::Cuboid { half_extents } => {
            let h = half_extents.as_dvec3().to_array();
            for a in 0..3 {
                for sign in [1.0, -1.0] {
                    let normal = axes[a] * sign;
                    for c in (0..3).filter(|&c| c != a) {
                        let t = 3 - a - c;
                        // Long boxes (rods) are also grasped away from their middle.
                        let offsets: &[f64] = if h[t] > 0.1 { &[0.0, 0.5, -0.5] } else { &[0.0] };
                        for &o in offsets {
                            for flip in [1.0, -1.0] {
                                push(normal, axes[c] * flip, h[a], 2.0 * h[c], axes[t] * (o * h[t]));
                            }
                        }
                    }
                }
            }
        }
        HeldShape::Cylinder { half_height, radius } => {
            let (hh, r) = (half_height as f64, radius as f64);
            let offsets: &[f64] = if hh > 0.1 { &[0.0, 0.5, -0.5] } else { &[0.0] };
            for k in 0..8 {
                let phi = k as f64 * std::f64::consts::FRAC_PI_4;
                let normal = DVec3::new(phi.cos(), 0.0, phi.sin());
                let across = normal.cross(DVec3::Y);
                for &o in offsets {
                    for flip in [1.0, -1.0] {
                        push(normal, across * flip, r, 2.0 * r, DVec3::Y * (o * hh));
                    }
                }
                push(normal, DVec3::Y, r, 2.0 * hh, DVec3::ZERO);
            }
            for sign in [1.0, -1.0] {
                for k in 0..4 {
                    let phi = k as f64 * std::f64::consts::FRAC_PI_4;
                    push(DVec3::Y * sign, DVec3::new(phi.cos(), 0.0, phi.sin()), hh, 2.0 * r, DVec3::ZERO);
                }
            }
        }
        HeldShape::Ball { radius } => {
            let r = radius as f64;
            for a in 0..3 {
                for sign in [1.0, -1.0] {
                    let c = (a + 1) % 3;
                    for flip in [1.0, -1.0] {
                        push(axes[a] * sign, axes[c] * flip, r, 2.0 * r, DVec3::ZERO);
                    }
                }
            }
        }
    }
}

/// Keeps the grasps usable with the object at both `poses` (the tool must not approach from
/// below: `approach.z <= max_up`) and orders them for the first pose: top-down first (approach
/// z rounded to 0.05, so equal tilts tie), then those whose approach leans towards `base` (the
/// wrist stays out, away from the arm's base, which is what near objects need), then by
/// generation order. Each grasp's key is worked out once into `keys` (indexed by
/// [`Grasp::index`]; grown to fit, so after the first call nothing is allocated), and the sort
/// is total (index tie-break), so it does not vary.
pub fn order_for(grasps: &mut Vec<Grasp>, poses: &[Frame], max_up: f64, base: DVec3, keys: &mut Vec<(i64, f64)>) {
    let approach = |g: &Grasp, pose: &Frame| pose.rotation * g.tool_in_object.rotation * DVec3::Z;
    grasps.retain(|g| poses.iter().all(|p| approach(g, p).z <= max_up));
    let first = poses.first().copied().unwrap_or(Frame::IDENTITY);
    let mut inward = base - first.translation;
    inward.z = 0.0;
    let inward = inward.normalize_or_zero();
    let len = grasps.iter().map(|g| g.index as usize + 1).max().unwrap_or(0);
    if keys.len() < len {
        keys.resize(len, (0, 0.0));
    }
    for g in grasps.iter() {
        let a = approach(g, &first);
        keys[g.index as usize] = ((a.z * 20.0).round() as i64, -a.dot(inward));
    }
    grasps.sort_unstable_by(|a, b| {
        let (ka, kb) = (keys[a.index as usize], keys[b.index as usize]);
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(a.index.cmp(&b.index))
    });
}
