//! PickPlace and link feasibility on the scale-1.2 iiwa: objects on the placement annulus are
//! feasible, objects beyond reach are not, blocked placements fail, returned trajectories are
//! collision-free when re-checked finely, and results are reproducible from the seed.

use curio_sims::arm::collision::capsule_distance;
use curio_sims::arm::{
    Arm, ArmInfeasible, ArmPlanner, ArmWorld, CheckSpec, FeasibilityConfig, Fk, Frame, HeldShape, PickPlacePlan, Placed, Stage,
};
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::{Shape, SharedShape};

const CUBE: HeldShape = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };

fn planner() -> ArmPlanner {
    ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), FeasibilityConfig::default()).unwrap()
}

/// The tasks' floor: an 8 × 8 × 0.1 m box with its top face at z = 0.
fn floor() -> ArmWorld {
    let mut w = ArmWorld::new();
    w.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).unwrap();
    w
}

/// A cube resting on the floor at polar (r, θ) with yaw.
fn on_floor(r: f32, theta: f32, yaw: f32) -> Pose {
    Pose::from_parts(Vec3::new(r * theta.cos(), r * theta.sin(), 0.05), Quat::from_rotation_z(yaw))
}

/// Re-checks every trajectory of `plan` at `res` rad with zero margin, with the object where
/// each phase has it (at `from` while approaching, held while carrying, at `to` after).
fn assert_plan_collision_free(p: &mut ArmPlanner, plan: &PickPlacePlan, world: &ArmWorld, from: Pose, to: Pose, res: f32) {
    let shape = CUBE.to_shared();
    let held = (&*shape as &dyn Shape, plan.grasp.tool_in_object.inverse().to_pose());
    let fingers = p.fingers(plan.grasp.width);
    let spec = |extra: Option<Pose>, held_on: bool, held_vs_world: bool| CheckSpec {
        world,
        extra: extra.map(|pose| Placed { shape: &*shape, pose }),
        held: held_on.then_some(held),
        held_vs_world,
        margin: 0.0,
        self_margin: 0.0,
        fingers: Some(fingers),
    };
    let phases = [(&plan.approach, 0), (&plan.carry, 1), (&plan.retreat, 2)];
    for (path, phase) in phases {
        assert!(path.len() >= 2);
        let segs = path.len() - 1;
        for s in 0..segs {
            let sp = match phase {
                0 => spec(Some(from), false, false),
                1 if s == 0 || s == segs - 1 => spec(None, true, false),
                1 => spec(None, true, true),
                _ => spec(Some(to), false, false),
            };
            let (a, b) = (path.waypoint(s).to_vec(), path.waypoint(s + 1).to_vec());
            let d: f32 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
            let n = (d / res).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f32 / n as f32;
                let q: Vec<f32> = a.iter().zip(&b).map(|(x, y)| x + (y - x) * t).collect();
                assert!(p.config_valid(&q, sp), "phase {phase} segment {s} collides at t = {t}");
            }
        }
    }
}

fn home32(p: &ArmPlanner) -> Vec<f32> {
    p.arm().home().iter().map(|v| *v as f32).collect()
}

#[test]
fn objects_on_the_annulus_are_feasible() {
    let mut p = planner();
    let world = floor();
    let home = home32(&p);
    for (i, r) in [0.45f32, 0.55, 0.65].into_iter().enumerate() {
        for k in 0..6 {
            let theta = -2.5 + k as f32 * 1.0;
            let from = on_floor(r, theta, 0.4 * k as f32);
            let to = on_floor(0.5 + 0.05 * i as f32, theta + 1.3, -0.3 * k as f32);
            let plan = match p.plan_pick_place(&world, &CUBE, from, to, 7) {
                Ok(plan) => plan.clone(),
                Err(e) => panic!("r {r} θ {theta}: {e:?}"),
            };
            assert_eq!(plan.approach.waypoint(0), home.as_slice());
            assert_eq!(plan.retreat.waypoint(plan.retreat.len() - 1), home.as_slice());
            assert_eq!(plan.approach.waypoint(plan.approach.len() - 1), plan.q_pick.as_slice());
            assert_eq!(plan.carry.waypoint(0), plan.q_pick.as_slice());
            assert_eq!(plan.carry.waypoint(plan.carry.len() - 1), plan.q_place.as_slice());
            // The grasp really puts the TCP on the object at both ends.
            for (q, obj) in [(&plan.q_pick, from), (&plan.q_place, to)] {
                let q64: Vec<f64> = q.iter().map(|v| *v as f64).collect();
                let tcp = p.tcp_pose(&q64);
                let want = Frame::from_pose(&obj).mul(&plan.grasp.tool_in_object);
                assert!((tcp.translation - want.translation).length() < 1e-3);
                assert!((tcp.rotation.dot(want.rotation)).abs() > 1.0 - 1e-5);
            }
            if k % 3 == 0 {
                assert_plan_collision_free(&mut p, &plan, &world, from, to, 0.01);
            }
        }
    }
}

#[test]
fn objects_beyond_reach_are_unreachable() {
    let mut p = planner();
    // Reach bound: the TCP is at most `reach()` from the first joint's anchor.
    let bound = p.arm().reach() as f32;
    let anchor = p.arm().base_anchor().as_vec3();
    let far = on_floor(1.5, 0.3, 0.0);
    assert!((far.translation - anchor).length() > bound - 0.05, "1.5 m must be at the edge of reach or beyond");
    let world = floor();
    let ok = on_floor(0.55, 0.0, 0.0);
    for (from, to) in [(far, ok), (ok, far), (on_floor(2.5, 1.0, 0.0), ok)] {
        let e = p.plan_pick_place(&world, &CUBE, from, to, 1).unwrap_err();
        assert!(matches!(e, ArmInfeasible::Unreachable(Stage::Pick | Stage::Place)), "{e:?}");
        assert_eq!(curio::Infeasible::from(e), curio::Infeasible::Unreachable);
    }
}

#[test]
fn blocked_placements_and_bad_input_are_infeasible() {
    let mut p = planner();
    let mut world = floor();
    // A fixed block occupying the goal pose: no grasp can place the cube there.
    let to = on_floor(0.55, 1.0, 0.0);
    world.push(SharedShape::cuboid(0.1, 0.1, 0.3), Pose::from_translation(to.translation + Vec3::Z * 0.25)).unwrap();
    let from = on_floor(0.55, -0.5, 0.0);
    let e = p.plan_pick_place(&world, &CUBE, from, to, 3).unwrap_err();
    assert!(matches!(e, ArmInfeasible::InCollision(_) | ArmInfeasible::NoPath(_)), "{e:?}");
    assert_eq!(curio::Infeasible::from(e), curio::Infeasible::NoPath);
    // An object too wide for the gripper.
    let wide = HeldShape::Cuboid { half_extents: Vec3::splat(0.2) };
    assert_eq!(
        p.plan_pick_place(&floor(), &wide, on_floor(0.55, 0.0, 0.0), on_floor(0.55, 1.0, 0.0), 3).unwrap_err(),
        ArmInfeasible::NoGrasp
    );
    // Non-finite poses and degenerate shapes.
    let nan = Pose::from_translation(Vec3::new(f32::NAN, 0.0, 0.0));
    let e = p.plan_pick_place(&world, &CUBE, nan, to, 3).unwrap_err();
    assert!(matches!(e, ArmInfeasible::InvalidInput(_)));
    assert_eq!(curio::Infeasible::from(e), curio::Infeasible::BadAction);
    let flat = HeldShape::Cuboid { half_extents: Vec3::new(0.05, 0.0, 0.05) };
    assert!(matches!(p.plan_pick_place(&world, &flat, from, to, 3), Err(ArmInfeasible::InvalidInput(_))));
    assert!(world.clone().push(SharedShape::ball(0.1), nan).is_err());
}

/// A wall between pick and place, higher than the cube, forces the carry over it.
fn walled() -> ArmWorld {
    let mut w = floor();
    let theta = 0.7f32;
    let pose = Pose::from_parts(Vec3::new(0.6 * theta.cos(), 0.6 * theta.sin(), 0.2), Quat::from_rotation_z(theta));
    w.push(SharedShape::cuboid(0.25, 0.02, 0.2), pose).unwrap();
    w
}

#[test]
fn carrying_over_a_wall_is_collision_free_and_reproducible() {
    let world = walled();
    let from = on_floor(0.55, 0.1, 0.2);
    let to = on_floor(0.55, 1.3, -0.4);
    let mut p = planner();
    let a = p.plan_pick_place(&world, &CUBE, from, to, 11).unwrap().clone();
    assert_plan_collision_free(&mut p, &a, &world, from, to, 0.01);
    // The held cube must clear the wall's top (z = 0.4): somewhere along the carry it is higher.
    let held = a.grasp.tool_in_object.inverse();
    let top = a
        .carry
        .waypoints()
        .map(|q| {
            let q64: Vec<f64> = q.iter().map(|v| *v as f64).collect();
            p.tcp_pose(&q64).mul(&held).translation.z
        })
        .fold(f64::MIN, f64::max);
    assert!(top > 0.4, "carry never lifts the cube over the wall (max z {top})");
    // Same seed, fresh planner or after other calls: the same plan.
    let _ = p.plan_pick_place(&floor(), &CUBE, on_floor(0.6, -1.0, 0.0), on_floor(0.5, 0.0, 0.0), 5);
    let b = p.plan_pick_place(&world, &CUBE, from, to, 11).unwrap().clone();
    let c = planner().plan_pick_place(&world, &CUBE, from, to, 11).unwrap().clone();
    assert_eq!(a, b);
    assert_eq!(a, c);
}

#[test]
fn links_need_touching_objects_within_reach() {
    let mut p = planner();
    let world = floor();
    let cube = CUBE.to_shared();
    let at = |x: f32, y: f32| Pose::from_translation(Vec3::new(x, y, 0.05));
    // Side by side, faces touching.
    let (a, b) = (at(0.55, -0.05), at(0.55, 0.05));
    let plan = p.plan_link(&world, Placed { shape: &*cube, pose: a }, Placed { shape: &*cube, pose: b }, 2).unwrap();
    assert!((plan.contact.y).abs() < 1e-3 && (plan.contact.x - 0.55).abs() <= 0.05 + 1e-3);
    let q64: Vec<f64> = plan.q.iter().map(|v| *v as f64).collect();
    assert!((p.tcp_pose(&q64).translation.as_vec3() - plan.contact).length() < 1e-3);
    // 5 cm apart.
    let e = p.plan_link(&world, Placed { shape: &*cube, pose: a }, Placed { shape: &*cube, pose: at(0.55, 0.1) }, 2).unwrap_err();
    assert_eq!(e, ArmInfeasible::NotTouching);
    assert_eq!(curio::Infeasible::from(e), curio::Infeasible::NotTouching);
    // Touching, but 1.6 m away.
    let e =
        p.plan_link(&world, Placed { shape: &*cube, pose: at(1.6, -0.05) }, Placed { shape: &*cube, pose: at(1.6, 0.05) }, 2).unwrap_err();
    assert_eq!(e, ArmInfeasible::Unreachable(Stage::Link));
    assert!(p.can_reach(&world, Vec3::new(0.5, 0.2, 0.1), 0).is_ok());
    assert!(p.can_reach(&world, Vec3::new(f32::NAN, 0.2, 0.1), 0).is_err());
}

#[test]
fn folding_the_arm_into_its_base_is_a_self_collision() {
    let mut p = planner();
    let empty = ArmWorld::new();
    let spec = CheckSpec { world: &empty, extra: None, held: None, held_vs_world: false, margin: 0.0, self_margin: 0.0, fingers: None };
    assert!(p.config_valid(&[0.0; 7], spec));
    assert!(p.config_valid(&home32(&p), spec));
    // Shoulder forward 2 rad, elbow back 2 rad: the forearm points down into the base column.
    let folded = [0.0, 2.0, 0.0, -2.0, 0.0, 0.0, 0.0];
    assert!(!p.config_valid(&folded, spec));
    let arm = p.arm().clone();
    let mut fk = Fk::new(arm.chain());
    arm.chain().forward(&folded.map(|v| v as f64), &mut fk);
    let mut placed = Vec::new();
    arm.collision().place_all(&fk, &mut placed);
    let base_hit = arm.collision().self_pairs().iter().any(|&(i, j)| i == 0 && capsule_distance(&placed[0], &placed[j as usize]) < 0.0);
    assert!(base_hit, "the collision is with the base link");
    // Out of limits or malformed configurations are never valid.
    assert!(!p.config_valid(&[0.0, 2.5, 0.0, 0.0, 0.0, 0.0, 0.0], spec));
    assert!(!p.config_valid(&[0.0; 6], spec));
    assert!(!p.config_valid(&[f32::NAN; 7], spec));
}

#[test]
fn random_annulus_pick_places_are_almost_always_feasible() {
    // Pick and place poses drawn like the planner's PickPlace samples: θ ∈ [−π, π),
    // r ∈ [0.45, 0.65), any yaw. A parallel gripper cannot take every pair (a cube picked at the
    // inner edge needs a tilted grasp that may point the wrong way at the goal yaw), so a few
    // percent may fail; more would mean the grasp set or the budgets are broken.
    let mut p = planner();
    let world = floor();
    let mut rng = curio::rng::stream(21, 0);
    let mut pose = || {
        let theta = curio::rng::uniform_f32(&mut rng, -std::f32::consts::PI, std::f32::consts::PI);
        let r = curio::rng::uniform_f32(&mut rng, 0.45, 0.65);
        on_floor(r, theta, curio::rng::uniform_f32(&mut rng, -std::f32::consts::PI, std::f32::consts::PI))
    };
    let trials = 100;
    let mut feasible = 0;
    for k in 0..trials {
        let (from, to) = (pose(), pose());
        match p.plan_pick_place(&world, &CUBE, from, to, k) {
            Ok(_) => feasible += 1,
            Err(e) => assert!(matches!(e, ArmInfeasible::Unreachable(_) | ArmInfeasible::InCollision(_)), "{e:?}"),
        }
    }
    assert!(feasible >= 95, "{feasible} of {trials} feasible");
}

#[test]
fn every_obstacle_shape_kind_is_checked_with_the_margin() {
    let mut p = planner();
    let home = home32(&p);
    let home64: Vec<f64> = home.iter().map(|v| *v as f64).collect();
    let tcp = p.tcp_pose(&home64).translation.as_vec3();
    let hull = SharedShape::convex_hull(&[
        Vec3::new(-0.05, -0.05, -0.05),
        Vec3::new(0.05, -0.05, -0.05),
        Vec3::new(0.0, 0.05, -0.05),
        Vec3::new(0.0, 0.0, 0.05),
    ])
    .unwrap();
    let shapes = [
        ("ball", SharedShape::ball(0.03)),
        ("cuboid", SharedShape::cuboid(0.03, 0.03, 0.03)),
        ("cylinder", SharedShape::cylinder(0.03, 0.03)),
        ("capsule", SharedShape::capsule_z(0.03, 0.02)),
        ("convex polyhedron", hull),
    ];
    for (name, shape) in shapes {
        // On the palm (0.1 m behind the TCP along the tool axis, which points down): a collision.
        let mut world = ArmWorld::new();
        world.push(shape.clone(), Pose::from_translation(tcp + Vec3::Z * 0.1)).unwrap();
        let spec = CheckSpec { world: &world, extra: None, held: None, held_vs_world: false, margin: 0.0, self_margin: 0.0, fingers: None };
        assert!(!p.config_valid(&home, spec), "{name} on the palm not detected");
        // Well below the TCP: free, but within a large margin it counts as a collision.
        let mut world = ArmWorld::new();
        world.push(shape, Pose::from_translation(tcp - Vec3::Z * 0.15)).unwrap();
        let spec = CheckSpec { world: &world, extra: None, held: None, held_vs_world: false, margin: 0.0, self_margin: 0.0, fingers: None };
        assert!(p.config_valid(&home, spec), "{name} below the TCP reported as a collision");
        assert!(!p.config_valid(&home, CheckSpec { margin: 0.2, ..spec }), "{name}: margin ignored");
    }
}

/// Four cubes around `at`, `spacing` centre to centre, as obstacles on the floor.
fn boxed_in(at: Pose, spacing: f32) -> ArmWorld {
    let mut world = floor();
    let cube = CUBE.to_shared();
    for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
        world.push(cube.clone(), Pose::from_translation(at.translation + Vec3::new(dx, dy, 0.0) * spacing)).unwrap();
    }
    world
}

/// Regression (the fingers were not in the collision model): a cube with a neighbour 1 cm away
/// on every side leaves room for the palm above it but not for a finger beside it, so it cannot
/// be picked — the model without fingers accepted this pick. With 10 cm gaps it can.
#[test]
fn a_pick_between_close_neighbours_is_rejected_for_the_fingers() {
    let mut p = planner();
    let from = on_floor(0.55, 0.0, 0.0);
    let to = on_floor(0.55, 1.2, 0.0);
    let e = p.plan_pick_place(&boxed_in(from, 0.11), &CUBE, from, to, 3).unwrap_err();
    assert_eq!(e, ArmInfeasible::InCollision(Stage::Pick));
    let world = boxed_in(from, 0.2);
    let plan = p.plan_pick_place(&world, &CUBE, from, to, 3).expect("room for the fingers").clone();
    assert_plan_collision_free(&mut p, &plan, &world, from, to, 0.01);
}
