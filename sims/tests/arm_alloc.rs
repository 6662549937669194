//! After warm-up, feasibility checks allocate nothing: IK, collision checks, RRT-Connect and the
//! returned plan all reuse the planner's storage (checked with a counting allocator).

use curio::alloc_count::{CountingAllocator, allocations_during};
use curio_sims::arm::{Arm, ArmPlanner, ArmWorld, FeasibilityConfig, HeldShape};
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn pick_place_checks_after_warm_up_do_not_allocate() {
    let mut p = ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), FeasibilityConfig::default()).unwrap();
    let mut world = ArmWorld::new();
    world.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).unwrap();
    world.push(SharedShape::cuboid(0.05, 0.05, 0.05), Pose::from_translation(Vec3::new(0.0, 0.6, 0.05))).unwrap();
    let cube = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };
    let rod = HeldShape::Cylinder { half_height: 0.2, radius: 0.03 };
    let pose = |k: u32, r: f32| {
        let th = -2.0 + 0.37 * k as f32;
        Pose::from_parts(Vec3::new(r * th.cos(), r * th.sin(), 0.05), Quat::from_rotation_z(0.3 * k as f32))
    };
    let run = |p: &mut ArmPlanner, k: u32| {
        let a = p.plan_pick_place(&world, &cube, pose(k, 0.5), pose(k + 5, 0.6), k as u64).is_ok();
        let b = p.plan_pick_place(&world, &rod, pose(k, 0.55), pose(k + 3, 0.5), k as u64).is_ok();
        let c = p.plan_pick_place(&world, &cube, pose(k, 1.4), pose(k, 0.5), k as u64).is_ok();
        let d = p.can_reach(&world, Vec3::new(0.5, 0.1, 0.1 + 0.01 * k as f32), k as u64).is_ok();
        (a as u32) + (b as u32) + (c as u32) + (d as u32)
    };
    for k in 0..3 {
        run(&mut p, k);
    }
    let mut feasible = 0;
    let n = allocations_during(|| {
        for k in 0..12 {
            feasible += run(&mut p, k);
        }
    });
    assert_eq!(n, 0, "feasibility checks allocated after warm-up");
    assert!(feasible >= 24, "too few feasible calls ({feasible}) for the test to exercise planning");
}
