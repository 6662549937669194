use curio_sims::arm::*;
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;
#[test]
fn probe() {
    let mut world = ArmWorld::new();
    world.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).unwrap();
    let cube = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };
    for (tilt, mg) in [(0.5f32, 12usize), (0.3, 12), (0.4, 12), (0.4, 24), (0.4, 40)] {
        let cfg = FeasibilityConfig { grasp_tilt: tilt, max_grasps: mg, ..Default::default() };
        let mut p = ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), cfg).unwrap();
        let mut rng = curio::rng::stream(3, 3);
        let mut ok = 0; let n = 300;
        let mut fails = std::collections::BTreeMap::new();
        let t = std::time::Instant::now();
        for _ in 0..n {
            let mut pose = || { let th = curio::rng::uniform_f32(&mut rng, -3.14, 3.14); let r = curio::rng::uniform_f32(&mut rng, 0.45, 0.65); let yaw = curio::rng::uniform_f32(&mut rng, -3.14, 3.14); Pose::from_parts(Vec3::new(r*th.cos(), r*th.sin(), 0.05), Quat::from_rotation_z(yaw)) };
            let (a, b) = (pose(), pose());
            match p.plan_pick_place(&world, &cube, a, b, 1) { Ok(_) => ok += 1, Err(e) => *fails.entry(format!("{e:?}")).or_insert(0) += 1 }
        }
        println!("tilt {tilt} mg {mg}: {ok}/{n} {:?} per call {:?}", fails, t.elapsed() / n);
    }
}
