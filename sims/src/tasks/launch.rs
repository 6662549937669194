//! Launch-Block: launch the red block off the far end of a seesaw. The paper's world hangs a
//! bucket from a rope over a pulley, tied down by a knot the robot can untie; five small cubes
//! in the bucket outweigh the block's side of the seesaw, four do not. The released planning
//! world (`launch-block-reference`) has a fixed cup instead and asks for all five cubes in it.

use super::{TaskOptions, apply_profile, cube};
use crate::manip::{Codec, Goal, HingeObs, Reach, TaskSpec};
use crate::scene::{BodyDesc, BodyKind, JointDesc, JointKind, Material, Part, Pose, Scene, Shape};
use glam::{Quat, Vec3};

/// Small cube side and mass (`small_*_heavy.urdf`: 0.05 m, 0.1 kg).
pub const CUBE: f32 = 0.05;
/// Small cube mass.
pub const CUBE_MASS: f32 = 0.1;
/// Reach for this task: the released code raises the height range to 1.2 m (clipped to 1.0).
pub const REACH: Reach = Reach { radius: [0.45, 0.65], height: [0.1, 1.2], z_clip: 1.0 };

/// Paper-world geometry and masses. The seesaw's pivot splits its 2 m plank into a short near
/// arm under the bucket and a long far arm carrying the red block, so a falling bucket swings
/// the far end up fast; the masses put the tipping point between four and five cubes:
/// torque of bucket + n cubes on the near arm = (0.1 + 0.1 n)·g·0.5 N·m (2.5 for four, 3.0
/// for five) against plank + block + pivot friction ≈ 0.25·g·0.5 + 0.1·g·1.4 + 0.1 = 2.75.
pub mod paper {
    /// Pivot x.
    pub const PIVOT_X: f32 = 0.98;
    /// Pivot height (plank centre line).
    pub const PIVOT_Z: f32 = 0.3;
    /// Near arm length (towards the robot, under the bucket).
    pub const NEAR: f32 = 0.62;
    /// Far arm length.
    pub const FAR: f32 = 1.38;
    /// Centre x of the level pad on the near arm (the bucket hangs over it).
    pub const PAD_X: f32 = 0.6;
    /// Pad length (x) and width (y).
    pub const PAD: (f32, f32) = (0.44, 0.3);
    /// Plank mass.
    pub const PLANK_MASS: f32 = 0.25;
    /// Pivot friction torque, N·m.
    pub const PIVOT_FRICTION: f32 = 0.0;
    /// Red block's distance from the pivot along the plank.
    pub const RED_ARM: f32 = 1.28;
    /// Red block side and mass.
    pub const RED: (f32, f32) = (0.1, 0.1);
    /// Bucket mass.
    pub const BUCKET_MASS: f32 = 0.1;
    /// Bucket inner width and wall height.
    pub const BUCKET: (f32, f32) = (0.36, 0.2);
    /// Gap between the hanging bucket's bottom and the plank's near end.
    pub const DROP_GAP: f32 = 0.02;
    /// Clearance above the plank the red block must reach to count as launched.
    pub const LAUNCH_GAP: f32 = 0.05;
}

fn open_box(inner: f32, wall_h: f32, t: f32) -> Vec<Part> {
    let h = inner / 2.0 + t / 2.0;
    let wz = t / 2.0 + wall_h / 2.0;
    vec![
        Part::at(Shape::cuboid(inner + 2.0 * t, inner + 2.0 * t, t), Vec3::ZERO),
        Part::at(Shape::cuboid(t, inner, wall_h), Vec3::new(h, 0.0, wz)),
        Part::at(Shape::cuboid(t, inner, wall_h), Vec3::new(-h, 0.0, wz)),
        Part::at(Shape::cuboid(inner + 2.0 * t, t, wall_h), Vec3::new(0.0, h, wz)),
        Part::at(Shape::cuboid(inner + 2.0 * t, t, wall_h), Vec3::new(0.0, -h, wz)),
    ]
}

const CUBES: [&str; 5] = ["blue", "purple", "green", "red_small", "yellow"];

/// The paper's rope-pulley-bucket-seesaw world.
pub fn launch_block(name: &'static str, options: &TaskOptions) -> TaskSpec {
    use paper::*;
    let mut scene = Scene::new();
    scene.add_floor();
    // Far end down, resting on the floor: tilt about +y by a (positive tilts +x down).
    let a = (PIVOT_Z / FAR).asin();
    let rot = Quat::from_rotation_y(a);
    let pivot = Vec3::new(PIVOT_X, 0.0, PIVOT_Z);
    let plank_centre = pivot + rot * Vec3::new((FAR - NEAR) / 2.0, 0.0, 0.0);
    let base = scene.add_body(BodyDesc::fixed("seesaw_base", vec![Part::new(Shape::cuboid(0.1, 0.2, PIVOT_Z - 0.03))], Pose::from_translation(Vec3::new(PIVOT_X, 0.0, (PIVOT_Z - 0.03) / 2.0))));
    // A level pad on the near arm, under the bucket, so the bucket lands flat at a known lever.
    let surface_z = |x: f32| PIVOT_Z + (PIVOT_X - x) * a.tan() + 0.01 / a.cos();
    let pad_lo = PAD_X - PAD.0 / 2.0;
    let pad_world = Pose::from_translation(Vec3::new(PAD_X, 0.0, surface_z(pad_lo) + 0.01));
    let plank_pose = Pose::from_parts(plank_centre, rot);
    let plank = scene.add_body(BodyDesc {
        name: "seesaw_plank".into(),
        kind: BodyKind::Dynamic,
        parts: vec![
            Part::new(Shape::cuboid(NEAR + FAR, 0.2, 0.02)),
            Part { shape: Shape::cuboid(PAD.0, PAD.1, 0.02), local: plank_pose.inv_mul(&pad_world) },
        ],
        mass: PLANK_MASS,
        material: Material { friction: 1.0, restitution: 0.0 },
        pose: plank_pose,
        damping: 0.0,
    });
    scene.add_joint(JointDesc {
        name: "seesaw_hinge".into(),
        a: base,
        b: plank,
        kind: JointKind::Hinge {
            axis: Vec3::Y,
            anchor_a: Vec3::new(0.0, 0.0, PIVOT_Z - (PIVOT_Z - 0.03) / 2.0),
            anchor_b: Vec3::new(-(FAR - NEAR) / 2.0, 0.0, 0.0),
            limits: None,
            friction_torque: PIVOT_FRICTION,
        },
    });
    let red_at = pivot + rot * Vec3::new(RED_ARM, 0.0, 0.01 + RED.0 / 2.0);
    let red = scene.add_body(cube("red_target", RED.0, RED.1, Pose::from_parts(red_at, rot)));
    // The bucket hangs centred over the pad, its bottom just above it.
    let (inner, wall_h) = BUCKET;
    let t = 0.02;
    let bucket_x = PAD_X;
    let bucket_z = pad_world.translation.z + 0.01 + DROP_GAP + t / 2.0;
    let mut bucket = BodyDesc {
        name: "bucket".into(),
        kind: BodyKind::Dynamic,
        parts: open_box(inner, wall_h, t),
        mass: BUCKET_MASS,
        material: Material::BULLET_DEFAULT,
        pose: Pose::from_translation(Vec3::new(bucket_x, 0.0, bucket_z)),
        damping: 0.5,
    };
    bucket.material.friction = 0.5;
    let bucket = scene.add_body(bucket);
    let pulley_at = Vec3::new(bucket_x, 0.0, 1.45);
    let pulley = scene.add_body(BodyDesc::fixed(
        "pulley",
        vec![Part { shape: Shape::Cylinder { half_height: 0.02, radius: 0.06 }, local: Pose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)) }],
        Pose::from_translation(pulley_at),
    ));
    scene.add_body(BodyDesc::fixed("anchor", vec![Part::new(Shape::cuboid(0.1, 0.1, 0.1))], Pose::from_translation(Vec3::new(-0.1, -0.8, 0.05))));
    // The rope runs from the bucket over the pulley to the knot at the anchor block; while the
    // knot is tied the bucket hangs at this length, untying lets the rope run free.
    let hang = Vec3::new(0.0, 0.0, t / 2.0 + wall_h + 0.25);
    let length = (pulley_at - Vec3::new(0.0, 0.0, 0.06)).distance(Vec3::new(bucket_x, 0.0, bucket_z) + hang);
    let rope = scene.add_joint(JointDesc {
        name: "rope_knot".into(),
        a: pulley,
        b: bucket,
        kind: JointKind::Rope { anchor_a: Vec3::new(0.0, 0.0, -0.06), anchor_b: hang, length },
    });
    let objects: Vec<_> = CUBES.iter().map(|n| scene.add_body(cube(n, CUBE, CUBE_MASS, Pose::IDENTITY))).collect();
    let spec = TaskSpec {
        name,
        profile: options.profile,
        scene,
        objects,
        observed: vec![red],
        linking: false,
        knots: vec![rope],
        hinge: Some(HingeObs { body: plank, axis: Vec3::Y }),
        start_z: vec![CUBE / 2.0; 5],
        settle_start: true,
        reach: REACH,
        goal: Goal::Launched { target: red, surface: plank, gap: LAUNCH_GAP },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: Codec::Paper,
        reset_each_expand: vec![],
    };
    let mut spec = apply_profile(spec, options);
    // This world exists only in the paper's form; the reference profile changes the settle rule
    // and codec but keeps the knot and the launch goal.
    spec.profile = options.profile;
    spec
}

/// The released planning world: a fixed cup at (0.7, 0.1, 1.0), no rope; goal: all five small
/// cubes within 0.5 m of the cup.
pub fn launch_block_reference(name: &'static str, options: &TaskOptions) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    let base = scene.add_body(BodyDesc::fixed("seesaw_base", vec![Part::new(Shape::cuboid(0.1, 0.2, 0.15))], Pose::from_translation(Vec3::new(1.7, 0.0, 0.075))));
    let plank = scene.add_body(BodyDesc::dynamic("seesaw_plank", Shape::cuboid(2.0, 0.2, 0.01), 1.0, Pose::from_translation(Vec3::new(1.7, 0.0, 0.2))));
    scene.add_joint(JointDesc {
        name: "seesaw_hinge".into(),
        a: base,
        b: plank,
        kind: JointKind::Hinge { axis: Vec3::Y, anchor_a: Vec3::new(0.0, 0.0, 0.125), anchor_b: Vec3::ZERO, limits: None, friction_torque: 0.0 },
    });
    let anchor = scene.add_body(BodyDesc::fixed("anchor", vec![Part::new(Shape::cuboid(0.1, 0.1, 0.1))], Pose::from_translation(Vec3::new(-0.1, -0.8, 0.05))));
    let red = scene.add_body(cube("red_target", 0.1, 0.1, Pose::from_translation(Vec3::new(2.6, 0.0, 0.5))));
    // The cup mesh (~0.52 × 0.56 m across, ~0.25 m deep) as an open box with friction 1.0.
    let mut cup = BodyDesc::fixed("cup", open_box(0.48, 0.23, 0.02), Pose::from_translation(Vec3::new(0.7, 0.1, 0.88)));
    cup.material.friction = 1.0;
    let cup = scene.add_body(cup);
    let objects: Vec<_> = CUBES.iter().map(|n| scene.add_body(cube(n, CUBE, CUBE_MASS, Pose::IDENTITY))).collect();
    let spec = TaskSpec {
        name,
        profile: options.profile,
        scene,
        objects,
        observed: vec![anchor, red, cup],
        linking: false,
        knots: vec![],
        hinge: None,
        start_z: vec![CUBE / 2.0; 5],
        settle_start: false,
        reach: REACH,
        goal: Goal::AllNear { slots: (0..5).collect(), point: Vec3::new(0.7, 0.1, 1.0), radius: 0.5 },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: Codec::Released,
        reset_each_expand: vec![],
    };
    let _ = plank;
    apply_profile(spec, options)
}
