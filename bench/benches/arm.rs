//! Arm benchmarks: one IK solve, RRT-Connect for a PickPlace that must carry over a wall (the
//! full plan), and the cost of one PickPlace feasibility call as the planner makes it
//! (`check_pick_place`: feasible on the annulus, from one node of a three-cube scene,
//! infeasible beyond reach), plus one link check.
//!
//! Run: `cargo bench -p curio-bench --bench arm`

use criterion::{Criterion, criterion_group, criterion_main};
use curio::rng::stream;
use curio_sims::arm::{
    Arm, ArmPlanner, ArmWorld, FeasibilityConfig, Fk, HeldShape, IkConfig, IkMode, IkSolver, IkTarget, Placed, Pose, Quat, SharedShape,
    Vec3,
};
use std::f32::consts::PI;
use std::hint::black_box;

const CUBE: HeldShape = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };

fn floor() -> ArmWorld {
    let mut w = ArmWorld::new();
    w.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).unwrap();
    w
}

fn on_floor(r: f32, theta: f32, yaw: f32) -> Pose {
    Pose::from_parts(Vec3::new(r * theta.cos(), r * theta.sin(), 0.05), Quat::from_rotation_z(yaw))
}

fn ik(c: &mut Criterion) {
    let arm = Arm::iiwa14(1.2).unwrap();
    let chain = arm.chain();
    let mut fk = Fk::new(chain);
    // 16 reachable TCP targets from fixed joint vectors; solved from home as the planner does.
    let targets: Vec<_> = (0..16)
        .map(|k| {
            let t = k as f64 * 0.37;
            let q = [t.sin() * 2.0, 0.3 + 0.5 * t.cos(), 0.4 * t.sin(), -1.2 - 0.4 * t.cos(), 0.6 * t.sin(), 0.8, t.cos()];
            chain.forward(&q, &mut fk);
            fk.frames[arm.tcp_frame()]
        })
        .collect();
    let mut solver = IkSolver::new(chain);
    let cfg = IkConfig::default();
    let mut rng = stream(1, 0);
    let mut k = 0;
    c.bench_function("arm/ik_solve_pose", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(
                solver
                    .solve(chain, &IkTarget { pose: targets[k], frame: arm.tcp_frame(), mode: IkMode::Pose }, arm.home(), &mut rng, &cfg)
                    .is_ok(),
            )
        })
    });
}

fn pick_place(c: &mut Criterion) {
    let mut p = ArmPlanner::new(Arm::iiwa14(1.2).unwrap(), FeasibilityConfig::default()).unwrap();
    let open = floor();
    let mut walled = floor();
    let theta = 0.7f32;
    walled
        .push(
            SharedShape::cuboid(0.25, 0.02, 0.2),
            Pose::from_parts(Vec3::new(0.6 * theta.cos(), 0.6 * theta.sin(), 0.2), Quat::from_rotation_z(theta)),
        )
        .unwrap();
    let mut seed = 0u64;
    c.bench_function("arm/pick_place_over_wall", |b| {
        b.iter(|| {
            seed += 1;
            black_box(p.plan_pick_place(&walled, &CUBE, on_floor(0.55, 0.1, 0.2), on_floor(0.55, 1.3, -0.4), seed).is_ok())
        })
    });
    // Random annulus-to-annulus PickPlaces with random yaw, as the planner samples them.
    let mut rng = stream(3, 3);
    let poses: Vec<(Pose, Pose)> = (0..64)
        .map(|_| {
            let mut pose = || {
                let th = curio::rng::uniform_f32(&mut rng, -PI, PI);
                let r = curio::rng::uniform_f32(&mut rng, 0.45, 0.65);
                on_floor(r, th, curio::rng::uniform_f32(&mut rng, -PI, PI))
            };
            (pose(), pose())
        })
        .collect();
    let mut k = 0;
    c.bench_function("arm/feasibility_annulus", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            black_box(p.check_pick_place(&open, &CUBE, poses[k].0, poses[k].1, k as u64).is_ok())
        })
    });
    // As the planner asks from one node of a three-stack: one of three cubes on the floor (the
    // other two are obstacles) picked at its pose, towards random annulus targets. Repeated
    // picks at one pose reuse their pick IK.
    let cubes = [on_floor(0.5, -0.6, 0.3), on_floor(0.55, 0.4, -0.2), on_floor(0.6, 1.6, 0.9)];
    let scenes: Vec<ArmWorld> = (0..3)
        .map(|i| {
            let mut w = floor();
            for (j, pose) in cubes.iter().enumerate() {
                if j != i {
                    w.push(CUBE.to_shared(), *pose).unwrap();
                }
            }
            w
        })
        .collect();
    let mut k = 0;
    c.bench_function("arm/feasibility_node", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            let i = k % 3;
            black_box(p.check_pick_place(&scenes[i], &CUBE, cubes[i], poses[k].1, k as u64).is_ok())
        })
    });
    c.bench_function("arm/feasibility_beyond_reach", |b| {
        b.iter(|| black_box(p.check_pick_place(&open, &CUBE, on_floor(1.5, 0.3, 0.0), on_floor(0.55, 0.0, 0.0), 1).is_ok()))
    });
    let cube = CUBE.to_shared();
    let a = Placed { shape: &*cube, pose: Pose::from_translation(Vec3::new(0.55, -0.05, 0.05)) };
    let bb = Placed { shape: &*cube, pose: Pose::from_translation(Vec3::new(0.55, 0.05, 0.05)) };
    c.bench_function("arm/link_check", |b| b.iter(|| black_box(p.plan_link(&open, a, bb, 1).is_ok())));
}

criterion_group!(benches, ik, pick_place);
criterion_main!(benches);
