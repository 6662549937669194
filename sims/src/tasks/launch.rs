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

/// The paper world's geometry and masses. The bucket hangs by its handle from the pulley rope
/// (the knot) and, slack by a few millimetres, from a hook on a gallows rising from the
/// seesaw's near arm. Untying lets the bucket drop onto the hook, so its whole weight acts at
/// the hook's lever whatever the cubes' places in the bucket: the torque is
/// (bucket + n cubes)·g·0.55 m = 2.75 N·m for four cubes and 3.3 N·m for five, against the far
/// side (block ≈ 1.07 N·m, plank) plus 1.85 N·m of pivot friction. Measured in rapier: four
/// cubes do not move the seesaw at all, five throw the block 6–8 cm clear of the plank
/// (the goal asks for 4 cm). The far arm is long so the swing throws the block up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchParams {
    /// Pivot x.
    pub pivot_x: f32,
    /// Pivot height (plank centre line).
    pub pivot_z: f32,
    /// Near arm length (towards the robot, carrying the gallows).
    pub near: f32,
    /// Plank length (near + far arm).
    pub length: f32,
    /// Plank mass (plank, gallows post and arm together).
    pub plank_mass: f32,
    /// Pivot friction torque, N·m.
    pub pivot_friction: f32,
    /// The red block's distance from the far end along the plank.
    pub red_inset: f32,
    /// Red block side and mass.
    pub red: (f32, f32),
    /// Bucket centre x (the hook is above it).
    pub bucket_x: f32,
    /// Bucket inner width and wall height.
    pub bucket: (f32, f32),
    /// Bucket mass.
    pub bucket_mass: f32,
    /// Height of the hanging bucket's bottom.
    pub bucket_z: f32,
    /// Height of the hook (above the 1.0 m placement clip, so drops miss the gallows).
    pub hook_z: f32,
    /// Slack of the hook rope while the knot is tied.
    pub slack: f32,
    /// Small cube mass.
    pub cube_mass: f32,
    /// Clearance above the plank the red block must reach to count as launched.
    pub launch_gap: f32,
}

impl Default for LaunchParams {
    fn default() -> Self {
        Self {
            pivot_x: 1.1,
            pivot_z: 0.3,
            near: 0.79,
            length: 2.0,
            plank_mass: 0.4,
            pivot_friction: 1.85,
            red_inset: 0.06,
            red: (0.1, 0.1),
            bucket_x: 0.55,
            bucket: (0.28, 0.2),
            bucket_mass: 0.1,
            bucket_z: 0.56,
            hook_z: 1.17,
            slack: 0.003,
            cube_mass: CUBE_MASS,
            launch_gap: 0.04,
        }
    }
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

/// The released scale; the arm waits facing +y, because at its +x home it would stand in the
/// hanging bucket (or the released cup).
pub const ROBOT: crate::manip::RobotMount = crate::manip::RobotMount {
    base: crate::manip::RobotBase::ORIGIN,
    scale: 1.2,
    home_bearing: std::f64::consts::FRAC_PI_2,
    urdf: None,
    home: None,
};

/// Gap between the bucket's far wall and the gallows post (m).
const GALLOWS_CLEARANCE: f32 = 0.04;

const CUBES: [&str; 5] = ["blue", "purple", "green", "red_small", "yellow"];

/// The paper's rope-pulley-bucket-seesaw world with the default [`LaunchParams`].
pub fn launch_block(name: &'static str, options: &TaskOptions) -> TaskSpec {
    launch_block_with(name, options, &LaunchParams::default())
}

/// The paper's world with explicit geometry and masses (for tuning and tests).
pub fn launch_block_with(name: &'static str, options: &TaskOptions, p: &LaunchParams) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    let far = p.length - p.near;
    // Far end down on the floor: a tilt about +y by `a` lowers the +x end.
    let a = (p.pivot_z / far).asin();
    let rot = Quat::from_rotation_y(a);
    let pivot = Vec3::new(p.pivot_x, 0.0, p.pivot_z);
    let plank_pose = Pose::from_parts(pivot + rot * Vec3::new((far - p.near) / 2.0, 0.0, 0.0), rot);
    let base_h = p.pivot_z - 0.03;
    let base = scene.add_body(BodyDesc::fixed(
        "seesaw_base",
        vec![Part::new(Shape::cuboid(0.1, 0.2, base_h))],
        Pose::from_translation(Vec3::new(p.pivot_x, 0.0, base_h / 2.0)),
    ));
    // The gallows: a post on the near arm just beyond the bucket's far wall and an arm back
    // over the bucket to the hook, vertical at the start. Nothing of it stands between the robot
    // and the bucket, so the arm can reach in from above.
    let (inner, wall_h) = p.bucket;
    let t = 0.02;
    let post_x = p.bucket_x + inner / 2.0 + t + GALLOWS_CLEARANCE + 0.015;
    let along = (p.pivot_x - post_x) / a.cos();
    let post_foot = pivot + rot * Vec3::new(-along, 0.0, 0.01);
    let post_h = p.hook_z + 0.02 - post_foot.z;
    let post = Pose::from_translation(Vec3::new(post_foot.x, 0.0, post_foot.z + post_h / 2.0));
    let arm_len = post_foot.x + 0.015 - (p.bucket_x - 0.03);
    let arm = Pose::from_translation(Vec3::new(post_foot.x + 0.015 - arm_len / 2.0, 0.0, p.hook_z + 0.01));
    let plank = scene.add_body(BodyDesc {
        name: "seesaw_plank".into(),
        kind: BodyKind::Dynamic,
        parts: vec![
            Part::new(Shape::cuboid(p.length, 0.2, 0.02)),
            Part { shape: Shape::cuboid(0.03, 0.06, post_h), local: plank_pose.inv_mul(&post) },
            Part { shape: Shape::cuboid(arm_len, 0.04, 0.02), local: plank_pose.inv_mul(&arm) },
        ],
        mass: p.plank_mass,
        material: Material { friction: 1.0, restitution: 0.0 },
        pose: plank_pose,
        damping: 0.0,
        colour: None,
    });
    scene.add_joint(JointDesc {
        name: "seesaw_hinge".into(),
        a: base,
        b: plank,
        kind: JointKind::Hinge {
            axis: Vec3::Y,
            anchor_a: Vec3::new(0.0, 0.0, p.pivot_z - base_h / 2.0),
            anchor_b: Vec3::new(-(far - p.near) / 2.0, 0.0, 0.0),
            limits: None,
            friction_torque: p.pivot_friction,
        },
    });
    let red_at = pivot + rot * Vec3::new(far - p.red_inset - p.red.0 / 2.0, 0.0, 0.01 + p.red.0 / 2.0);
    let red = scene.add_body(cube("red_target", p.red.0, p.red.1, Pose::from_parts(red_at, rot)));
    let bucket_origin = Vec3::new(p.bucket_x, 0.0, p.bucket_z + t / 2.0);
    let bucket = scene.add_body(BodyDesc {
        name: "bucket".into(),
        kind: BodyKind::Dynamic,
        parts: open_box(inner, wall_h, t),
        mass: p.bucket_mass,
        material: Material::BULLET_DEFAULT,
        pose: Pose::from_translation(bucket_origin),
        // Rope and air friction: a hanging bucket stops swinging within a second or so.
        damping: 3.0,
        colour: None,
    });
    let pulley_at = Vec3::new(p.bucket_x, 0.0, p.hook_z + 0.3);
    let pulley = scene.add_body(BodyDesc::fixed(
        "pulley",
        vec![Part {
            shape: Shape::Cylinder { half_height: 0.02, radius: 0.06 },
            local: Pose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        }],
        Pose::from_translation(pulley_at),
    ));
    scene.add_body(BodyDesc::fixed(
        "anchor",
        vec![Part::new(Shape::cuboid(0.1, 0.1, 0.1))],
        Pose::from_translation(Vec3::new(-0.1, -0.8, 0.05)),
    ));
    // The handle: the point above the bucket both ropes tie to.
    let handle_local = Vec3::new(0.0, 0.0, t / 2.0 + wall_h + 0.1);
    let handle = bucket_origin + handle_local;
    // The rope runs from the handle over the pulley to the knot at the anchor block. While the
    // knot is tied the taut rope holds the bucket still (a rigid hold: a swinging bucket on a
    // rope, loaded by falling cubes, never comes to rest in the solver); untying lets the rope
    // run free and the bucket drops onto the hook.
    let rope = scene.add_joint(JointDesc {
        name: "rope_knot".into(),
        a: pulley,
        b: bucket,
        kind: JointKind::Fixed { frame_a: Pose::from_translation(bucket_origin - pulley_at), frame_b: Pose::IDENTITY },
    });
    let hook_world = Vec3::new(p.bucket_x, 0.0, p.hook_z);
    scene.add_joint(JointDesc {
        name: "hook_rope".into(),
        a: plank,
        b: bucket,
        kind: JointKind::Rope {
            anchor_a: plank_pose.inverse_transform_point(hook_world),
            anchor_b: handle_local,
            length: hook_world.distance(handle) + p.slack,
        },
    });
    let objects: Vec<_> = CUBES.iter().map(|n| scene.add_body(cube(n, CUBE, p.cube_mass, Pose::IDENTITY))).collect();
    let spec = TaskSpec {
        name: name.to_string(),
        profile: options.profile,
        scene,
        objects,
        observed: vec![red],
        linking: false,
        knots: vec![rope],
        hinge: Some(HingeObs { body: plank, axis: Vec3::Y }),
        orientation: crate::manip::Orientation::Euler,
        start_z: vec![CUBE / 2.0; 5],
        start: vec![],
        settle_start: true,
        reach: REACH,
        robot: ROBOT,
        goal: Goal::Launched { target: red, surface: plank, gap: p.launch_gap },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: Codec::Paper,
        reset_each_expand: vec![],
    };
    let mut spec = apply_profile(spec, options);
    // The released codec has no untie macro (original-code.md D10), so this world keeps the
    // paper's action layout under either profile; the reference profile changes settling and
    // carrying only.
    spec.codec = Codec::Paper;
    spec
}

/// The released planning world: a fixed cup at (0.7, 0.1, 1.0), no rope; goal: all five small
/// cubes within 0.5 m of the cup.
pub fn launch_block_reference(name: &'static str, options: &TaskOptions) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    let base = scene.add_body(BodyDesc::fixed(
        "seesaw_base",
        vec![Part::new(Shape::cuboid(0.1, 0.2, 0.15))],
        Pose::from_translation(Vec3::new(1.7, 0.0, 0.075)),
    ));
    let plank = scene.add_body(BodyDesc::dynamic(
        "seesaw_plank",
        Shape::cuboid(2.0, 0.2, 0.01),
        1.0,
        Pose::from_translation(Vec3::new(1.7, 0.0, 0.2)),
    ));
    scene.add_joint(JointDesc {
        name: "seesaw_hinge".into(),
        a: base,
        b: plank,
        kind: JointKind::Hinge {
            axis: Vec3::Y,
            anchor_a: Vec3::new(0.0, 0.0, 0.125),
            anchor_b: Vec3::ZERO,
            limits: None,
            friction_torque: 0.0,
        },
    });
    let anchor = scene.add_body(BodyDesc::fixed(
        "anchor",
        vec![Part::new(Shape::cuboid(0.1, 0.1, 0.1))],
        Pose::from_translation(Vec3::new(-0.1, -0.8, 0.05)),
    ));
    let red = scene.add_body(cube("red_target", 0.1, 0.1, Pose::from_translation(Vec3::new(2.6, 0.0, 0.5))));
    // The cup mesh (~0.52 × 0.56 m across, ~0.25 m deep) as an open box with friction 1.0.
    let mut cup = BodyDesc::fixed("cup", open_box(0.48, 0.23, 0.02), Pose::from_translation(Vec3::new(0.7, 0.1, 0.88)));
    cup.material.friction = 1.0;
    let cup = scene.add_body(cup);
    let objects: Vec<_> = CUBES.iter().map(|n| scene.add_body(cube(n, CUBE, CUBE_MASS, Pose::IDENTITY))).collect();
    let spec = TaskSpec {
        name: name.to_string(),
        profile: options.profile,
        scene,
        objects,
        observed: vec![anchor, red, cup],
        linking: false,
        knots: vec![],
        hinge: None,
        orientation: crate::manip::Orientation::Euler,
        start_z: vec![CUBE / 2.0; 5],
        start: vec![],
        settle_start: false,
        reach: REACH,
        robot: ROBOT,
        goal: Goal::AllNear { slots: (0..5).collect(), point: Vec3::new(0.7, 0.1, 1.0), radius: 0.5 },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: Codec::Released,
        reset_each_expand: vec![],
    };
    let _ = plank;
    apply_profile(spec, options)
}
