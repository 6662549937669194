//! Block-Stack (2/3/4/5-Stack) and its 5-object transfer variant: K cubes of side h = 0.1 m
//! and 0.1 kg; build a tower whose top block is above (K−1)·h.

use super::{TaskOptions, apply_profile, cube};
use crate::manip::{Goal, Profile, Reach, TaskSpec};
use crate::scene::{Pose, Scene};

/// Cube side (the released `box_*.urdf`).
pub const BLOCK: f32 = 0.1;
/// Cube mass.
pub const BLOCK_MASS: f32 = 0.1;
const NAMES: [&str; 5] = ["green", "red", "blue", "purple", "yellow"];

/// The released sorted-z bands for a K-tower: rank 0 below 0.06, rank i in (0.1·i − 0.04,
/// 0.1·i + 0.06); 2-Stack only asks for some block above 0.06.
pub fn released_bands(tower: usize) -> Vec<(f32, f32)> {
    if tower == 2 {
        return vec![(0.06, f32::INFINITY)];
    }
    (0..tower)
        .map(|i| {
            let lo = if i == 0 { f32::NEG_INFINITY } else { 0.1 * i as f32 - 0.04 };
            // The released 3-Stack has no upper bound on its top block.
            let hi = if tower == 3 && i == 2 { f32::INFINITY } else { 0.1 * i as f32 + 0.06 };
            (lo, hi)
        })
        .collect()
}

/// A stack task: a `tower`-high goal with `cubes` cubes in the world.
pub fn stack(name: &'static str, tower: usize, cubes: usize, options: &TaskOptions) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    let objects = (0..cubes).map(|i| scene.add_body(cube(NAMES[i % 5], BLOCK, BLOCK_MASS, Pose::IDENTITY))).collect();
    let goal = match options.profile {
        Profile::Reference => Goal::SortedBands { bands: released_bands(tower) },
        Profile::Paper => Goal::Tower { height: (tower - 1) as f32 * BLOCK, hold: 2.0 },
    };
    let spec = TaskSpec {
        name: name.to_string(),
        profile: options.profile,
        scene,
        objects,
        observed: vec![],
        linking: false,
        knots: vec![],
        hinge: None,
        orientation: crate::manip::Orientation::Euler,
        start_z: vec![BLOCK / 2.0; cubes],
        start: vec![],
        settle_start: false,
        reach: Reach::RELEASED,
        robot: crate::manip::RobotMount::STACKING,
        goal,
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: crate::manip::Codec::Paper,
        reset_each_expand: vec![],
    };
    apply_profile(spec, options)
}
