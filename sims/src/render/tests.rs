//! Known scenes give known pixels; the rasteriser agrees with the ray caster.

use super::*;
use crate::scene::{BodyDesc, Part, Shape};
use glam::Quat;

const RED: Rgb = [220, 30, 30];
const BLUE: Rgb = [30, 30, 220];

fn cube_group(side: f32, colour: Rgb) -> Group {
    let shape = Shape::cuboid(side, side, side).to_parry().unwrap();
    Group { parts: vec![ModelPart::new(shape, Pose::IDENTITY).unwrap()], colour, ground: false }
}

fn draw(model: &Model, poses: &[Pose], camera: &Camera, w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0; w * h * 3];
    Rasterizer::new(w, h).unwrap().render(model, poses, camera, &mut out).unwrap();
    out
}

fn px(img: &[u8], w: usize, x: usize, y: usize) -> Rgb {
    let i = (y * w + x) * 3;
    [img[i], img[i + 1], img[i + 2]]
}

/// A unit box at the origin seen from 3 m above with a 60° field of view at 84×84: its top face
/// (z = 0.5, 2.5 m away) spans ±0.5 · f / 2.5 = ±14.55 pixels about the centre, f = 42 / tan 30°,
/// so the pixel centres 27.5 … 56.5 of both axes fall inside it and no others.
#[test]
fn a_unit_box_at_the_centre_covers_the_expected_pixel_rectangle() {
    let mut model = Model::new();
    model.push(cube_group(1.0, RED));
    let img = draw(&model, &[Pose::IDENTITY], &Camera::se(), 84, 84);
    let top = shade(RED, Vec3::Z);
    let mut covered = 0;
    for y in 0..84 {
        for x in 0..84 {
            let inside = (27..=56).contains(&x) && (27..=56).contains(&y);
            assert_eq!(px(&img, 84, x, y) == top, inside, "pixel ({x}, {y})");
            covered += inside as usize;
        }
    }
    assert_eq!(covered, 30 * 30);
    // The same box moved +0.4 m in x moves right in the image (+x is image right), by
    // 0.4 · f / 2.5 = 11.6 pixels.
    let img = draw(&model, &[Pose::from_translation(Vec3::new(0.4, 0.0, 0.0))], &Camera::se(), 84, 84);
    assert_eq!(px(&img, 84, 27 + 12, 42), top);
    assert_ne!(px(&img, 84, 27 + 11, 42), top);
    assert_eq!(px(&img, 84, 56 + 11, 42), top);
    // +y is image up.
    let img = draw(&model, &[Pose::from_translation(Vec3::new(0.0, 0.4, 0.0))], &Camera::se(), 84, 84);
    assert_eq!(px(&img, 84, 42, 27 - 11), top);
    assert_ne!(px(&img, 84, 42, 56), top);
}

#[test]
fn the_nearer_body_hides_the_farther_whatever_the_drawing_order() {
    let red_above = Pose::from_translation(Vec3::new(0.3, 0.0, 1.0));
    let blue_below = Pose::IDENTITY;
    let cam = Camera::se();
    let mut a = Model::new();
    a.push(cube_group(0.5, RED));
    a.push(cube_group(0.5, BLUE));
    let mut b = Model::new();
    b.push(cube_group(0.5, BLUE));
    b.push(cube_group(0.5, RED));
    let ia = draw(&a, &[red_above, blue_below], &cam, 64, 64);
    let ib = draw(&b, &[blue_below, red_above], &cam, 64, 64);
    assert_eq!(ia, ib);
    let (r, bl) = (shade(RED, Vec3::Z), shade(BLUE, Vec3::Z));
    // Red's top (1.75 m away) spans 1.6 … 17.4 pixels right of the centre, blue's (2.75 m away)
    // ±5.0 pixels about it.
    assert_eq!(px(&ia, 64, 35, 32), r, "the overlap shows the upper, red box");
    assert_eq!(px(&ia, 64, 28, 32), bl, "blue shows where red does not cover it");
    assert_eq!(px(&ia, 64, 45, 32), r);
    // Lambert: the light comes from (1, 1, 1), so a face turned to +x is lit and one turned to
    // −x gets the ambient light only.
    assert!(shade(RED, Vec3::X)[0] > shade(RED, Vec3::NEG_X)[0]);
    assert_eq!(shade(RED, Vec3::NEG_X)[0], (RED[0] as f32 * AMBIENT + 0.5) as u8);
}

#[test]
fn a_body_outside_the_frustum_leaves_the_frame_empty() {
    let cam = Camera::look_at(Vec3::new(2.0, -2.0, 1.5), Vec3::new(0.0, 0.0, 0.3), Vec3::Z, 50.0).unwrap();
    let empty = draw(&Model::new(), &[], &cam, 80, 60);
    let mut model = Model::new();
    model.push(cube_group(0.3, RED));
    for p in [
        Vec3::new(4.0, -4.0, 2.0),
        Vec3::new(3.0, 3.0, 0.5),
        Vec3::new(-2.0, -3.0, 0.3),
        Vec3::new(0.0, 0.0, 10.0),
        Vec3::new(9.0, 0.0, 0.0),
    ] {
        assert_eq!(draw(&model, &[Pose::from_translation(p)], &cam, 80, 60), empty, "box at {p}");
    }
    assert_ne!(draw(&model, &[Pose::IDENTITY], &cam, 80, 60), empty, "in view it shows");
    // The empty frame is sky above the horizon and ground below.
    assert_eq!(px(&empty, 80, 40, 0), SKY);
    assert!(empty.chunks(3).any(|p| p == GRID));
}

fn five_stack() -> (Model, Vec<Pose>) {
    let spec = crate::task_spec("five-stack", &crate::TaskOptions::default()).unwrap();
    let model = Model::from_scene(&spec.scene).unwrap();
    let mut poses: Vec<Pose> = spec.scene.bodies.iter().map(|b| b.pose).collect();
    // The scene's own object poses are placeholders for the start sampler: spread them out.
    for (i, b) in spec.objects.iter().enumerate() {
        let a = i as f32 * std::f32::consts::TAU / 5.0;
        poses[b.index()] = Pose::from_translation(Vec3::new(0.55 * a.cos(), 0.55 * a.sin(), 0.06));
    }
    (model, poses)
}

#[test]
fn frames_are_deterministic_and_reuse_needs_no_clearing() {
    let (model, poses) = five_stack();
    let cam = Camera::look_at(Vec3::new(1.5, -1.5, 1.2), Vec3::ZERO, Vec3::Z, 60.0).unwrap();
    let mut r = Rasterizer::new(96, 72).unwrap();
    let mut first = vec![0; r.image_len()];
    r.render(&model, &poses, &cam, &mut first).unwrap();
    let mut other = vec![7; r.image_len()];
    r.render(&model, &poses, &Camera::se(), &mut other).unwrap();
    let mut again = vec![255; r.image_len()];
    r.render(&model, &poses, &cam, &mut again).unwrap();
    assert_eq!(first, again);
    // The frame of the fixed bodies is kept per camera: a frame after a camera change is a
    // fresh rasteriser's, both ways.
    assert_eq!(first, draw(&model, &poses, &cam, 96, 72));
    assert_eq!(other, draw(&model, &poses, &Camera::se(), 96, 72));
    // Every object shows in its palette colour somewhere.
    for (k, c) in PALETTE.iter().enumerate().take(5) {
        assert!(first.chunks(3).any(|p| p.iter().zip(c).all(|(a, b)| a <= b) && p != [0, 0, 0] && hue_of(p) == hue_of(c)), "object {k}");
    }
}

// The frame of the fixed bodies is kept between frames: each of the things it was drawn from
// (the model, the camera, a fixed body's pose) changing must draw it again, so that every frame
// is the frame a fresh rasteriser draws.
#[test]
fn the_kept_frame_of_the_fixed_bodies_follows_the_model_the_camera_and_their_poses() {
    let (model, poses) = five_stack();
    let floor = model.groups().iter().position(|g| g.ground).expect("five-stack has a floor");
    let cam = Camera::se();
    let mut r = Rasterizer::new(84, 84).unwrap();
    let mut out = vec![0; r.image_len()];
    let mut check = |r: &mut Rasterizer, model: &Model, poses: &[Pose], cam: &Camera, what: &str| {
        r.render(model, poses, cam, &mut out).unwrap();
        assert!(out == draw(model, poses, cam, 84, 84), "{what}");
        out.clone()
    };
    let start = check(&mut r, &model, &poses, &cam, "first frame");
    // Objects moved, fixed bodies not: the kept frame is reused.
    let mut moved = poses.clone();
    let cube = model.groups().iter().position(|g| !g.ground).unwrap();
    moved[cube] = Pose::from_translation(Vec3::new(0.0, 0.0, 0.06));
    assert_ne!(check(&mut r, &model, &moved, &cam, "an object moved"), start);
    // The floor raised under the same camera: its top is no longer the ground.
    let mut shifted = poses.clone();
    shifted[floor] = Pose::from_translation(Vec3::new(0.0, 0.0, 0.15));
    assert_ne!(check(&mut r, &model, &shifted, &cam, "the floor moved"), start);
    assert_eq!(check(&mut r, &model, &poses, &cam, "the floor back"), start);
    // Another model with the same poses: a fixed red cube where the floor was.
    let mut red = Model::new();
    for (i, g) in model.groups().iter().enumerate() {
        red.push(if i == floor { Group { ground: true, ..cube_group(1.0, RED) } } else { g.clone() });
    }
    assert_ne!(check(&mut r, &red, &poses, &cam, "another model"), start);
    // Another camera.
    let oblique = Camera::look_at(Vec3::new(1.5, -1.5, 1.2), Vec3::ZERO, Vec3::Z, 60.0).unwrap();
    check(&mut r, &model, &poses, &oblique, "another camera");
    assert_eq!(check(&mut r, &model, &poses, &cam, "the first camera again"), start);
}

/// Which channel is largest and smallest: shading scales a colour, so this survives it.
fn hue_of(p: &[u8]) -> (usize, usize) {
    let max = (0..3).max_by_key(|&i| (p[i], 3 - i)).unwrap();
    let min = (0..3).min_by_key(|&i| (p[i], i)).unwrap();
    (max, min)
}

#[test]
fn the_rasteriser_agrees_with_the_ray_caster() {
    let mut scene = Scene::new();
    scene.add_floor();
    let at = |x: f32, y: f32, z: f32| Pose::from_translation(Vec3::new(x, y, z));
    scene.add_body(BodyDesc::dynamic("box", Shape::cuboid(0.3, 0.2, 0.25), 1.0, at(0.0, 0.0, 0.125)));
    scene.add_body(BodyDesc::dynamic("ball", Shape::Ball { radius: 0.15 }, 1.0, at(0.5, 0.2, 0.15)));
    scene.add_body(BodyDesc::dynamic("capsule", Shape::Capsule { half_height: 0.2, radius: 0.08 }, 1.0, at(-0.4, 0.3, 0.28)));
    scene.add_body(BodyDesc::dynamic("cylinder", Shape::Cylinder { half_height: 0.1, radius: 0.12 }, 1.0, at(0.2, -0.5, 0.1)));
    let hull = Shape::ConvexHull {
        points: vec![Vec3::ZERO, Vec3::new(0.3, 0.0, 0.0), Vec3::new(0.0, 0.3, 0.0), Vec3::new(0.0, 0.0, 0.3), Vec3::new(0.2, 0.2, 0.2)],
    };
    scene.add_body(BodyDesc::dynamic("hull", hull, 1.0, at(-0.5, -0.4, 0.0)));
    let mut shelf = BodyDesc::fixed("shelf", vec![Part::at(Shape::cuboid(0.2, 1.0, 0.05), Vec3::new(0.0, 0.0, 0.5))], at(0.8, -0.2, 0.0));
    shelf.pose.rotation = Quat::from_rotation_z(0.3);
    scene.add_body(shelf);
    let model = Model::from_scene(&scene).unwrap();
    let poses: Vec<Pose> = scene.bodies.iter().map(|b| b.pose).collect();
    let cam = Camera::look_at(Vec3::new(1.6, -1.8, 1.4), Vec3::new(0.0, 0.0, 0.15), Vec3::Z, 55.0).unwrap();
    let (w, h) = (160, 120);
    let raster = draw(&model, &poses, &cam, w, h);
    let mut rays = vec![0; w * h * 3];
    ray::render(&model, &poses, &cam, w, h, &mut rays).unwrap();
    // What each pixel shows: sky, ground, or a body (by hue, which shading does not change).
    let class = |p: &[u8]| {
        if p == SKY {
            0
        } else if p == GRID || p == shade(GROUND, Vec3::Z) {
            1
        } else {
            2 + hue_of(p).0 * 3 + hue_of(p).1
        }
    };
    let differ = raster.chunks(3).zip(rays.chunks(3)).filter(|(a, b)| class(a) != class(b)).count();
    assert!(differ * 100 <= w * h * 3, "{differ} of {} pixels show different things", w * h);
    // Flat faces shade identically; only the facets of round shapes and the edges differ.
    let same = raster.chunks(3).zip(rays.chunks(3)).filter(|(a, b)| a == b).count();
    assert!(same * 100 >= w * h * 85, "only {same} of {} pixels are identical", w * h);
}

#[test]
fn the_released_camera_is_top_down_from_three_metres() {
    let c = Camera::top_down(Vec3::ZERO, 3.0, 60.0).unwrap();
    let se = Camera::se();
    assert!(c.eye.abs_diff_eq(se.eye, 1e-6) && c.forward.abs_diff_eq(se.forward, 1e-6));
    assert!(c.right.abs_diff_eq(se.right, 1e-6) && c.up.abs_diff_eq(se.up, 1e-6));
    assert!((c.tan_half_fov - se.tan_half_fov).abs() < 1e-6);
}

#[test]
fn chw_puts_each_channel_in_its_own_plane() {
    // 2×1 image: pixel 0 = (1, 2, 3), pixel 1 = (4, 5, 6).
    let hwc = [1, 2, 3, 4, 5, 6];
    let mut chw = [0.0; 6];
    to_chw(&hwc, 2, 1, &mut chw).unwrap();
    assert_eq!(chw, [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
    assert_eq!(to_chw(&hwc, 3, 1, &mut chw), Err(RenderError::BufferSize { expected: 9, got: 6 }));
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    assert!(matches!(Rasterizer::new(0, 10), Err(RenderError::BadSize { .. })));
    assert!(matches!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Z, 60.0), Err(RenderError::BadCamera(_))));
    assert!(matches!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Z, 60.0), Err(RenderError::BadCamera(_))));
    assert!(matches!(Camera::look_at(Vec3::X, Vec3::ZERO, Vec3::Z, 180.0), Err(RenderError::BadCamera(_))));
    let mut model = Model::new();
    model.push(cube_group(1.0, RED));
    let mut r = Rasterizer::new(8, 8).unwrap();
    let cam = Camera::se();
    assert_eq!(r.render(&model, &[Pose::IDENTITY], &cam, &mut [0; 5]), Err(RenderError::BufferSize { expected: 192, got: 5 }));
    assert_eq!(r.render(&model, &[], &cam, &mut [0; 192]), Err(RenderError::PoseCount { expected: 1, got: 0 }));
    // A non-finite pose is not drawn.
    let mut a = [0; 192];
    r.render(&model, &[Pose::from_translation(Vec3::NAN)], &cam, &mut a).unwrap();
    assert_eq!(a.to_vec(), draw(&Model::new(), &[], &cam, 8, 8));
}

#[test]
fn the_arm_is_drawn_where_its_kinematics_put_it() {
    let arm = crate::arm::Arm::iiwa14(1.2).unwrap();
    let g = arm.gripper();
    let fingers = crate::arm::Fingers { opening: g.max_opening * 0.5, length: g.finger_length, radius: g.finger_radius };
    let mut model = Model::new();
    let mut am = ArmModel::add_to(&mut model, &arm, fingers).unwrap();
    assert_eq!(am.groups(), 0..model.len());
    let mut poses = vec![Pose::IDENTITY; model.len()];
    let cam = Camera::look_at(Vec3::new(2.5, 0.0, 1.0), Vec3::new(0.0, 0.0, 0.6), Vec3::Z, 60.0).unwrap();
    let tool = am.place(&arm, arm.home(), &mut poses);
    let home = draw(&model, &poses, &cam, 64, 64);
    assert!(home.chunks(3).any(|p| hue_of(p) == hue_of(&arm::ARM) && p != SKY), "the links show");
    // Straight up, the TCP is far above home's and the picture changes.
    let up = vec![0.0; arm.dof()];
    let tool_up = am.place(&arm, &up, &mut poses);
    assert!(tool_up.translation.z > tool.translation.z + 0.3);
    assert_ne!(draw(&model, &poses, &cam, 64, 64), home);
}

#[test]
fn a_scene_colour_wins_and_the_other_bodies_keep_their_palette_colours() {
    let mut scene = Scene::new();
    scene.add_floor();
    let cube = |name: &str| BodyDesc::dynamic(name, Shape::cuboid(0.05, 0.05, 0.05), 0.1, Pose::IDENTITY);
    scene.add_body(cube("a"));
    let mut b = cube("b");
    b.colour = Some([1.0, 0.5, 0.0]);
    scene.add_body(b);
    scene.add_body(cube("c"));
    let colours: Vec<Rgb> = Model::from_scene(&scene).unwrap().groups().iter().map(|g| g.colour).collect();
    assert_eq!(colours, vec![FIXED, PALETTE[0], [255, 128, 0], PALETTE[2]]);
    assert_eq!(rgb_bytes([2.0, -1.0, f32::NAN]), [255, 0, 0], "out-of-range channels clamp");
}
