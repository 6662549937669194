//! Bookshelf: knock a book off a shelf that is out of reach of the arm and of one rod; two
//! 0.04 × 0.8 × 0.04 m rods can be linked into a longer tool.

use super::{TaskOptions, apply_profile};
use crate::manip::{Goal, Profile, Reach, TaskSpec};
use crate::scene::{BodyDesc, Part, Pose, Scene, Shape};
use glam::Vec3;

/// Book z below which the goal holds (it starts at 0.488).
pub const GOAL_Z: f32 = 0.3;
/// Rod size (the released `blue_rod.urdf` at globalScaling 2).
pub const ROD: [f32; 3] = [0.04, 0.8, 0.04];
/// Rod mass (URDF mass; pybullet's scaling does not change it).
pub const ROD_MASS: f32 = 10.0;
/// The book's released pose.
pub const BOOK_AT: [f32; 3] = [0.06, -1.43, 0.488];

fn slab(lo: [f32; 3], hi: [f32; 3]) -> Part {
    let lo = Vec3::from_array(lo);
    let hi = Vec3::from_array(hi);
    Part::at(Shape::Cuboid { half_extents: (hi - lo) * 0.5 }, (hi + lo) * 0.5)
}

/// The Bookshelf task.
pub fn bookshelf(name: &'static str, options: &TaskOptions) -> TaskSpec {
    let mut scene = Scene::new();
    scene.add_floor();
    // The released shelf mesh (scaled ×3 at (−0.2, −1.6, −0.01)) spans x [−0.2, 0.15],
    // y [−1.6, −1.425], z [−0.01, 0.65]; built here from boards with the book's board top at
    // the book's underside.
    let (x0, x1, y0, y1) = (-0.2, 0.15, -1.6, -1.425);
    let book_bottom = BOOK_AT[2] - 0.01;
    scene.add_body(BodyDesc::fixed(
        "shelf",
        vec![
            slab([x0, y0, -0.01], [x1, y0 + 0.02, 0.65]),
            slab([x0, y0, -0.01], [x0 + 0.02, y1, 0.65]),
            slab([x1 - 0.02, y0, -0.01], [x1, y1, 0.65]),
            slab([x0, y0, -0.01], [x1, y1, 0.01]),
            slab([x0, y0, 0.22], [x1, y1, 0.24]),
            slab([x0, y0, book_bottom - 0.02], [x1, y1, book_bottom]),
            slab([x0, y0, 0.63], [x1, y1, 0.65]),
        ],
        Pose::IDENTITY,
    ));
    let rod = |n: &str| BodyDesc::dynamic(n, Shape::cuboid(ROD[0], ROD[1], ROD[2]), ROD_MASS, Pose::IDENTITY);
    let r1 = scene.add_body(rod("blue_rod_1"));
    let r2 = scene.add_body(rod("blue_rod_2"));
    // The book mesh at globalScaling 0.15 lies flat: ~0.108 × 0.133 × 0.02 m, overhanging the
    // shelf front by a few centimetres.
    let book = scene.add_body(BodyDesc::dynamic(
        "book",
        Shape::cuboid(0.108, 0.133, 0.02),
        0.3,
        Pose::from_translation(Vec3::from_array(BOOK_AT)),
    ));
    let spec = TaskSpec {
        name: name.to_string(),
        profile: options.profile,
        scene,
        objects: vec![r1, r2],
        observed: vec![book],
        linking: true,
        knots: vec![],
        hinge: None,
        orientation: crate::manip::Orientation::Euler,
        start_z: vec![ROD[2] / 2.0; 2],
        start: vec![],
        settle_start: false,
        reach: Reach::RELEASED,
        robot: crate::manip::RobotMount::UNSCALED,
        goal: Goal::Below { slot: 2, z: GOAL_Z },
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: crate::manip::Codec::Paper,
        reset_each_expand: if options.profile == Profile::Reference { vec![book] } else { vec![] },
    };
    apply_profile(spec, options)
}
