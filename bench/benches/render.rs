//! Renderer benchmarks: one frame of five-stack's start scene by the rasteriser and by the ray
//! caster, at the released state-estimation size (84×84, top-down, the target is ≤ 50 µs on one
//! core) and at 640×480 from an oblique camera with the arm drawn — the measurements that chose
//! the rasteriser.
//!
//! Run: `cargo bench --workspace --bench render` (add `-- --noplot` where no system font is
//! installed: criterion's plots need one)

use criterion::{Criterion, criterion_group, criterion_main};
use curio_sims::arm::{Arm, Fingers, Vec3};
use curio_sims::render::{ArmModel, Camera, Model, Rasterizer, ray};
use curio_sims::scene::Pose;
use std::hint::black_box;

fn five_stack() -> (Model, Vec<Pose>) {
    let spec = curio_sims::task_spec("five-stack", &curio_sims::TaskOptions::default()).expect("five-stack");
    let model = Model::from_scene(&spec.scene).expect("five-stack's shapes");
    let mut poses: Vec<Pose> = spec.scene.bodies.iter().map(|b| b.pose).collect();
    // The scene's object poses are placeholders for the start sampler: the cubes spread over
    // the placement annulus as a start state has them.
    for (i, b) in spec.objects.iter().enumerate() {
        let a = i as f32 * std::f32::consts::TAU / 5.0 + 0.3;
        poses[b.index()] = Pose::from_translation(Vec3::new(0.55 * a.cos(), 0.55 * a.sin(), 0.06));
    }
    (model, poses)
}

fn with_arm(mut model: Model, mut poses: Vec<Pose>) -> (Model, Vec<Pose>) {
    let arm = Arm::iiwa14(1.2).expect("iiwa");
    let g = *arm.gripper();
    let fingers = Fingers { opening: 0.12, length: g.finger_length, radius: g.finger_radius };
    let mut am = ArmModel::add_to(&mut model, &arm, fingers).expect("arm model");
    poses.resize(model.len(), Pose::IDENTITY);
    am.place(&arm, arm.home(), &mut poses);
    (model, poses)
}

fn render(c: &mut Criterion) {
    let (model, poses) = five_stack();
    let se = Camera::se();
    let mut g = c.benchmark_group("render");
    let mut r84 = Rasterizer::new(84, 84).unwrap();
    let mut out84 = vec![0u8; r84.image_len()];
    g.bench_function("raster_84_top_five_stack", |b| b.iter(|| r84.render(black_box(&model), &poses, &se, &mut out84).unwrap()));
    g.bench_function("ray_84_top_five_stack", |b| b.iter(|| ray::render(black_box(&model), &poses, &se, 84, 84, &mut out84).unwrap()));
    let (arm_model, arm_poses) = with_arm(model.clone(), poses.clone());
    g.bench_function("raster_84_top_five_stack_arm", |b| {
        b.iter(|| r84.render(black_box(&arm_model), &arm_poses, &se, &mut out84).unwrap())
    });
    let oblique = Camera::look_at(Vec3::new(1.8, -1.8, 1.5), Vec3::new(0.0, 0.0, 0.3), Vec3::Z, 60.0).unwrap();
    let mut r640 = Rasterizer::new(640, 480).unwrap();
    let mut out640 = vec![0u8; r640.image_len()];
    g.bench_function("raster_640_oblique_five_stack_arm", |b| {
        b.iter(|| r640.render(black_box(&arm_model), &arm_poses, &oblique, &mut out640).unwrap())
    });
    g.sample_size(10);
    g.bench_function("ray_640_oblique_five_stack_arm", |b| {
        b.iter(|| ray::render(black_box(&arm_model), &arm_poses, &oblique, 640, 480, &mut out640).unwrap())
    });
    g.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
