//! The feasibility checks' shortcuts change costs, never answers: a verdict-only check agrees
//! with the full plan, and a planner whose memo of IK's seeded attempts is warm (the same pick
//! poses asked again, as from one node) plans bit for bit what a fresh planner plans.

use curio_sims::arm::{Arm, ArmInfeasible, ArmPlanner, ArmWorld, FeasibilityConfig, HeldShape, PickPlacePlan};
use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;
use proptest::prelude::*;

const CUBE: HeldShape = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };

fn planner() -> ArmPlanner {
    ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), FeasibilityConfig::default()).unwrap()
}

fn on_floor(r: f32, theta: f32, yaw: f32) -> Pose {
    Pose::from_parts(Vec3::new(r * theta.cos(), r * theta.sin(), 0.05), Quat::from_rotation_z(yaw))
}

/// Three cubes on the floor, as one node of three-stack holds them.
const NODE: [(f32, f32, f32); 3] = [(0.5, -0.6, 0.3), (0.55, 0.4, -0.2), (0.6, 1.6, 0.9)];

/// The floor and every cube of the node but cube `skip` (the one picked).
fn scene(skip: usize) -> ArmWorld {
    let mut w = ArmWorld::new();
    w.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).unwrap();
    for (i, &(r, t, y)) in NODE.iter().enumerate() {
        if i != skip {
            w.push(CUBE.to_shared(), on_floor(r, t, y)).unwrap();
        }
    }
    w
}

fn plan(p: &mut ArmPlanner, world: &ArmWorld, from: Pose, to: Pose, seed: u64) -> Result<PickPlacePlan, ArmInfeasible> {
    p.plan_pick_place(world, &CUBE, from, to, seed).cloned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random targets (on the annulus, off it, beyond reach) for a cube of the node: the warm
    /// planner's plan and verdict are the fresh planner's, and the verdict-only check agrees.
    #[test]
    fn shortcuts_never_change_an_answer(
        cube in 0usize..3,
        r in 0.3f32..1.6,
        theta in -3.2f32..3.2,
        yaw in -3.2f32..3.2,
        seed in 0u64..1_000_000,
    ) {
        let mut warm = planner();
        let world = scene(cube);
        let (cr, ct, cy) = NODE[cube];
        let from = on_floor(cr, ct, cy);
        let to = on_floor(r, theta, yaw);
        // Warm the memo: other targets from the same pick pose, with other seeds.
        for k in 0..3u64 {
            let _ = warm.check_pick_place(&world, &CUBE, from, on_floor(0.55, theta + 1.0 + k as f32, 0.0), seed ^ (k + 1));
        }
        let fresh = plan(&mut planner(), &world, from, to, seed);
        let again = plan(&mut warm, &world, from, to, seed);
        prop_assert_eq!(&again, &fresh);
        let verdict = warm.check_pick_place(&world, &CUBE, from, to, seed);
        prop_assert_eq!(verdict, fresh.as_ref().map(|_| ()).map_err(|e| *e));
        let verdict_fresh = planner().check_pick_place(&world, &CUBE, from, to, seed);
        prop_assert_eq!(verdict_fresh, verdict);
    }
}

#[test]
fn a_node_s_picks_are_feasible_and_infeasible_both() {
    // The property above must see both answers to mean anything.
    let mut p = planner();
    let (mut ok, mut no) = (0, 0);
    for k in 0..24u64 {
        let cube = (k % 3) as usize;
        let (cr, ct, cy) = NODE[cube];
        let to = on_floor(0.45 + 0.01 * k as f32, k as f32 * 0.7, k as f32 * 0.3);
        match p.check_pick_place(&scene(cube), &CUBE, on_floor(cr, ct, cy), to, k) {
            Ok(()) => ok += 1,
            Err(_) => no += 1,
        }
    }
    assert!(ok > 0 && no > 0, "{ok} feasible, {no} infeasible");
}
