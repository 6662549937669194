//! Prints the arm's verdict on N random PickPlaces of a cube, one line each, so two builds can be
//! compared call for call (`diff`), and the mean time per call on stderr. The iiwa at scale 1.2;
//! positions on the placement annulus (radius 0.45–0.65 m, any bearing and yaw).
//! - `empty` (the default): from one random pose to another on an empty floor, as the
//!   `arm/feasibility_annulus` benchmark draws them.
//! - `clutter`: a three-cube tower and three loose cubes, as a five-stack search meets them: one
//!   loose cube (or the tower's top) is moved to a random floor pose or onto the tower, the
//!   other cubes are obstacles.
//!
//! Run: `cargo run --release --example arm_verdicts -- 2000 clutter > verdicts.txt`; for
//! instruction counts, `valgrind --tool=callgrind` on the built example with a smaller N.

use curio::rng::stream;
use curio_sims::arm::{Arm, ArmPlanner, ArmWorld, FeasibilityConfig, HeldShape, Pose, Quat, SharedShape, Vec3};
use std::f32::consts::PI;
use std::fmt::Write;

const CUBE: HeldShape = HeldShape::Cuboid { half_extents: Vec3::splat(0.05) };

fn main() {
    let n: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 2000,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("error: the count must be a whole number ({e})");
            std::process::exit(2);
        }
    };
    let clutter = match std::env::args().nth(2).as_deref() {
        None | Some("empty") => false,
        Some("clutter") => true,
        Some(other) => {
            eprintln!("error: unknown scene `{other}` (empty or clutter)");
            std::process::exit(2);
        }
    };
    let mut planner = ArmPlanner::new(Arm::iiwa14(1.2).expect("the preset arm"), FeasibilityConfig::default()).expect("default budgets");
    let mut floor = ArmWorld::new();
    floor.push(SharedShape::cuboid(4.0, 4.0, 0.05), Pose::from_translation(Vec3::new(0.0, 0.0, -0.05))).expect("a finite floor");
    let mut rng = stream(3, 3);
    let mut on_annulus = || {
        let bearing = curio::rng::uniform_f32(&mut rng, -PI, PI);
        let r = curio::rng::uniform_f32(&mut rng, 0.45, 0.65);
        let yaw = curio::rng::uniform_f32(&mut rng, -PI, PI);
        Pose::from_parts(Vec3::new(r * bearing.cos(), r * bearing.sin(), 0.05), Quat::from_rotation_z(yaw))
    };
    let at = |r: f32, bearing: f32, z: f32, yaw: f32| {
        Pose::from_parts(Vec3::new(r * bearing.cos(), r * bearing.sin(), z), Quat::from_rotation_z(yaw))
    };
    // Tower cubes first (bottom to top), then the loose ones.
    let cubes = [
        at(0.55, 0.3, 0.05, 0.1),
        at(0.55, 0.3, 0.15, 0.3),
        at(0.55, 0.3, 0.25, -0.2),
        at(0.5, -0.8, 0.05, 0.5),
        at(0.6, 1.5, 0.05, 1.1),
        at(0.47, 2.6, 0.05, -0.7),
    ];
    let mut out = String::new();
    let mut feasible = 0;
    let start = std::time::Instant::now();
    for k in 0..n {
        let (world, from, to) = if clutter {
            let moved = 2 + (on_annulus().translation.x.to_bits() as usize % 4);
            let mut world = floor.clone();
            for (i, c) in cubes.iter().enumerate() {
                if i != moved {
                    world.push(CUBE.to_shared(), *c).expect("a finite cube");
                }
            }
            let mut to = on_annulus();
            if moved != 2 && k % 2 == 0 {
                to.translation = cubes[2].translation + Vec3::new(0.0, 0.0, 0.1);
            }
            (world, cubes[moved], to)
        } else {
            (floor.clone(), on_annulus(), on_annulus())
        };
        let verdict = planner.check_pick_place(&world, &CUBE, from, to, k as u64);
        feasible += verdict.is_ok() as usize;
        let _ = writeln!(out, "{k} {verdict:?}");
    }
    let per_call = start.elapsed().as_secs_f64() * 1e6 / n.max(1) as f64;
    eprintln!("{n} PickPlaces, {feasible} feasible, {per_call:.1} µs per call");
    print!("{out}");
}
