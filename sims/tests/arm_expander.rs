//! The arm behind the manipulation layer's `Expander` slot, on the released two-stack task:
//! stacking one cube on the other is feasible, carrying a cube 1.5 m out is not, and a link
//! check needs the cubes to touch within the arm's reach.

use curio::Infeasible;
use curio_sims::arm::{Arm, ArmExpander, ArmPlanner, FeasibilityConfig, Pose, Quat, Vec3};
use curio_sims::{Expander, FeasibilityQuery, MacroAction, TaskOptions, task_spec};

fn expander(task: &curio_sims::TaskSpec) -> ArmExpander {
    let planner = ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), FeasibilityConfig::default()).unwrap();
    ArmExpander::new(planner, task).unwrap()
}

#[test]
fn two_stack_pick_place_through_the_expander() {
    let task = task_spec("two-stack", &TaskOptions::default()).unwrap();
    let mut ex = expander(&task);
    let (a, b) = (task.objects[0], task.objects[1]);
    let mut poses: Vec<Pose> = task.scene.bodies.iter().map(|body| body.pose).collect();
    poses[a.index()] = Pose::from_translation(Vec3::new(0.5, -0.2, 0.05));
    poses[b.index()] = Pose::from_translation(Vec3::new(0.5, 0.25, 0.05));
    // Put cube a on top of cube b.
    let goal = Pose::from_parts(poses[b.index()].translation + Vec3::Z * 0.1, Quat::from_rotation_z(0.3));
    let action = MacroAction::PickPlace { object: 0, position: goal.translation.to_array(), yaw: 0.3 };
    let moved = [a];
    let shapes = task.scene.shapes().unwrap();
    let query = FeasibilityQuery {
        task: &task,
        poses: &poses,
        action: &action,
        target: Some((a, goal)),
        moved: &moved,
        contact: None,
        shapes: &shapes,
    };
    assert_eq!(ex.check(&query, 1), Ok(()));
    // The same move 1.5 m out.
    let far = Pose::from_translation(Vec3::new(1.5, 0.0, 0.05));
    let query = FeasibilityQuery {
        task: &task,
        poses: &poses,
        action: &action,
        target: Some((a, far)),
        moved: &moved,
        contact: None,
        shapes: &shapes,
    };
    assert_eq!(ex.check(&query, 1), Err(Infeasible::Unreachable));
}

#[test]
fn links_through_the_expander() {
    let task = task_spec("two-stack", &TaskOptions::default()).unwrap();
    let ex = expander(&task);
    let (a, b) = (task.objects[0], task.objects[1]);
    let mut poses: Vec<Pose> = task.scene.bodies.iter().map(|body| body.pose).collect();
    let action = MacroAction::Link { a: 0, b: 1 };
    let shapes = task.scene.shapes().unwrap();
    // As the simulator asks: the contact point from the one touching test, or NotTouching.
    let query = |poses: &[Pose]| -> Result<(), Infeasible> {
        let (sa, sb) = (&shapes[a.index()], &shapes[b.index()]);
        let contact = curio_sims::scene::contact_point(sa, &poses[a.index()], sb, &poses[b.index()]).ok_or(Infeasible::NotTouching)?;
        let q = FeasibilityQuery { task: &task, poses, action: &action, target: None, moved: &[], contact: Some(contact), shapes: &shapes };
        ex.clone().check(&q, 3)
    };
    poses[a.index()] = Pose::from_translation(Vec3::new(0.55, -0.05, 0.05));
    poses[b.index()] = Pose::from_translation(Vec3::new(0.55, 0.05, 0.05));
    assert_eq!(query(&poses), Ok(()));
    poses[b.index()] = Pose::from_translation(Vec3::new(0.55, 0.2, 0.05));
    assert_eq!(query(&poses), Err(Infeasible::NotTouching));
    poses[a.index()] = Pose::from_translation(Vec3::new(1.6, -0.05, 0.05));
    poses[b.index()] = Pose::from_translation(Vec3::new(1.6, 0.05, 0.05));
    assert_eq!(query(&poses), Err(Infeasible::Unreachable));
}

#[test]
fn touches_robot_measures_against_the_arm_at_home() {
    let task = task_spec("three-stack", &TaskOptions::default()).unwrap();
    let mut ex = expander(&task);
    let top = task.objects[2];
    let shapes = task.scene.shapes().unwrap();
    let mut poses: Vec<Pose> = task.scene.bodies.iter().map(|body| body.pose).collect();
    // Out on the placement annulus, at the height of a 3-tower's top block: clear of the arm.
    poses[top.index()] = Pose::from_translation(Vec3::new(0.5, 0.0, 0.25));
    assert!(!ex.touches_robot(&shapes, &poses, top));
    // Against the column above the shoulder (iiwa at scale 1.2: capsule radius 9 cm).
    poses[top.index()] = Pose::from_translation(Vec3::new(0.13, 0.0, 0.25));
    assert!(ex.touches_robot(&shapes, &poses, top));
    // 1 mm is the threshold: beside the vertical capsule of the first link, a cube 0.5 mm from
    // its surface touches and one 2 mm away does not.
    let arm = Arm::iiwa14(1.2).unwrap();
    let mut fk = curio_sims::arm::Fk::new(arm.chain());
    arm.chain().forward(arm.home(), &mut fk);
    let mut caps = Vec::new();
    arm.collision().place_all(&fk, &mut caps);
    let c = caps.iter().find(|c| c.a.truncate().length() < 1e-6 && c.b.truncate().length() < 1e-6 && c.b.z > c.a.z + 0.1).unwrap();
    let z = 0.5 * (c.a.z + c.b.z);
    let half = 0.05;
    for (gap, touching) in [(0.0005, true), (0.002, false)] {
        poses[top.index()] = Pose::from_translation(Vec3::new(0.0, -(c.radius + half + gap), z));
        assert_eq!(ex.touches_robot(&shapes, &poses, top), touching, "gap {gap}");
    }
    // Bad input is "not touching", not a panic.
    assert!(!ex.touches_robot(&shapes, &poses[..1], top));
    assert!(!ex.touches_robot(&shapes, &poses, curio_sims::BodyId(999)));
    // Without a robot nothing touches.
    assert!(!curio_sims::Teleport.touches_robot(&shapes, &poses, top));
}
