//! Push-Away: move the small target beyond the robot's reach (horizontal distance ≥ 0.95 m =
//! the 0.65 m placement radius + 0.3 m), with two large cubes and a plank to build a ramp from.

use super::{TaskOptions, apply_profile, cube};
use crate::manip::{Goal, Profile, Reach, TaskSpec};
use crate::scene::{BodyDesc, Material, Pose, Scene, Shape};

/// Which target object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The released 0.05 m cube with Bullet's default friction.
    Cube,
    /// The paper's low-friction sphere (radius 0.025 m), which rolls away when dropped.
    Sphere,
    /// The paper's high-friction cube ([`STICKY_FRICTION`]).
    Sticky,
}

/// Friction of the sticky target: 40 % above Bullet's default. Combined by product with the
/// plank's 0.5 it gives 0.35, so the cube no longer slides off a gentle slope but still slides
/// down the steepest ramp two stacked cubes and the plank make (≈ 20°, tan = 0.36); at 1.0 no
/// ramp buildable from these objects is steep enough (measured).
pub const STICKY_FRICTION: f32 = 0.7;

/// The goal radius.
pub const GOAL_RADIUS: f32 = 0.95;

/// A Push-Away task with `objects` movable objects (4 as released, 5 for transfer).
pub fn push_away(name: &'static str, target: Target, objects: usize, options: &TaskOptions) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    let (t, t_z) = match target {
        Target::Cube => (cube("blue_target", 0.05, 0.1, Pose::IDENTITY), 0.025),
        Target::Sticky => {
            (cube("blue_target", 0.05, 0.1, Pose::IDENTITY).with_material(Material { friction: STICKY_FRICTION, restitution: 0.0 }), 0.025)
        }
        Target::Sphere => {
            let mut b = BodyDesc::dynamic("blue_sphere", Shape::Ball { radius: 0.025 }, 0.1, Pose::IDENTITY)
                .with_material(Material { friction: 0.1, restitution: 0.0 });
            // rapier has no rolling resistance; a little damping stands in for it so a rolling
            // ball comes to rest instead of rolling until the settle cap.
            b.damping = 1.0;
            (b, 0.025)
        }
    };
    let mut ids = vec![scene.add_body(t)];
    let mut z = vec![t_z];
    ids.push(scene.add_body(cube("red", 0.1, 0.1, Pose::IDENTITY)));
    ids.push(scene.add_body(cube("green", 0.1, 0.1, Pose::IDENTITY)));
    z.extend([0.05, 0.05]);
    ids.push(scene.add_body(BodyDesc::dynamic("purple_plank", Shape::cuboid(0.1, 0.9, 0.02), 0.1, Pose::IDENTITY)));
    z.push(0.01);
    for i in 4..objects {
        ids.push(scene.add_body(cube(["yellow", "blue"][i % 2], 0.1, 0.1, Pose::IDENTITY)));
        z.push(0.05);
    }
    if options.profile == Profile::Reference {
        // Released: every object starts at the green cube's stable z.
        z.iter_mut().for_each(|v| *v = 0.05);
    }
    let spec = TaskSpec {
        name: name.to_string(),
        profile: options.profile,
        scene,
        objects: ids,
        observed: vec![],
        linking: false,
        knots: vec![],
        hinge: None,
        orientation: crate::manip::Orientation::Euler,
        start_z: z,
        start: vec![],
        settle_start: false,
        reach: Reach::RELEASED,
        robot: crate::manip::RobotMount::UNSCALED,
        goal: Goal::Outside { slot: 0, radius: GOAL_RADIUS },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: crate::manip::Codec::Paper,
        reset_each_expand: vec![],
    };
    apply_profile(spec, options)
}
