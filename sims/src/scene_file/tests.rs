//! The format's contract: every built-in file is exactly its coded task, bad input is one located
//! error, valid scenes round-trip, and no input panics the loader.

use super::*;
use crate::manip::{Goal, Profile};
use crate::scene::{BodyDesc, Part, Pose, Scene, Shape};
use glam::{Quat, Vec3};
use proptest::prelude::*;

fn opts(p: Profile) -> TaskOptions {
    TaskOptions::profile(p)
}

#[test]
fn every_builtin_file_loads_to_exactly_its_coded_task() {
    for &(name, _) in BUILTIN {
        for p in [Profile::Paper, Profile::Reference] {
            let coded = crate::tasks::coded_task_spec(name, &opts(p)).unwrap();
            let loaded = load_builtin(name, &opts(p)).unwrap().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(loaded, coded, "{name} {p:?}");
            // Debug prints -0.0 and 0.0 apart, which == does not.
            assert_eq!(format!("{loaded:?}"), format!("{coded:?}"), "{name} {p:?}: some float's bits differ");
            assert_eq!((loaded.obs_dim(), loaded.action_dim()), (coded.obs_dim(), coded.action_dim()));
        }
    }
}

#[test]
fn the_catalogue_lists_every_builtin_file_with_its_summary() {
    let t = crate::tasks::tasks();
    assert_eq!(t.len(), BUILTIN.len());
    let three = t.iter().find(|t| t.name == "three-stack").unwrap();
    assert_eq!((three.summary, three.objects), ("stack 3 cubes into a tower above 0.2 m", 3));
    assert!(matches!(crate::tasks::task_spec("nope", &TaskOptions::default()), Err(crate::tasks::TaskError::Unknown { .. })));
}

const SMALL: &str = r#"format = "curio-scene/1"
name = "small"
objects = ["a", "b"]
goal = { type = "above", height = 0.05, hold = 1.0 }

[start]
z = [0.05, 0.05]

[[bodies]]
name = "floor"
fixed = true
pose = { at = [0.0, 0.0, -0.05] }
shape = { box = [4.0, 4.0, 0.05] }

[[bodies]]
name = "a"
mass = 0.1
shape = { box = [0.05, 0.05, 0.05] }

[[bodies]]
name = "b"
mass = 0.2
shape = { sphere = 0.05 }
"#;

fn load(text: &str) -> Result<TaskSpec, SceneFileError> {
    load_scene(text, Path::new("my.toml"), &TaskOptions::default())
}

fn err(text: &str) -> SceneFileError {
    load(text).expect_err("must be refused")
}

#[test]
fn a_small_hand_written_scene_loads() {
    let s = load(SMALL).unwrap();
    assert_eq!(s.name, "small");
    assert_eq!(s.k(), 2);
    assert_eq!(s.goal, Goal::Tower { height: 0.05, hold: 1.0 });
    assert_eq!(s.scene.bodies[2].mass, 0.2);
}

#[test]
fn bad_input_names_file_line_and_key() {
    let e = err(&SMALL.replace("mass = 0.1", "mass = 0.1\ncolour = \"red\""));
    assert_eq!((e.file.as_str(), e.line), ("my.toml", 18), "{e}");
    assert!(e.message.contains("colour"), "{e}");
    let e = err(&SMALL.replace("mass = 0.1", "mass = \"heavy\""));
    assert_eq!((e.line, e.key.as_str()), (17, "mass"), "{e}");
    let e = err(&SMALL.replace("mass = 0.1", "mass = -0.1"));
    assert_eq!((e.line, e.key.as_str()), (17, "bodies.a.mass"), "{e}");
    let e = err(&SMALL.replace("box = [0.05, 0.05, 0.05]", "box = [0.05, -0.05, 0.05]"));
    assert_eq!((e.line, e.key.as_str()), (18, "bodies.a.shape"), "{e}");
    let e = err(&SMALL.replace("objects = [\"a\", \"b\"]", "objects = [\"a\", \"c\"]"));
    assert_eq!((e.line, e.key.as_str()), (3, "objects"), "{e}");
    let e = err(&SMALL.replace("type = \"above\", height = 0.05, hold = 1.0", "type = \"below\", object = \"ghost\", height = 0.1"));
    assert_eq!((e.line, e.key.as_str()), (4, "goal.object"), "{e}");
    assert!(e.message.contains("ghost"), "{e}");
    let e = err(&SMALL.replace("type = \"above\", height = 0.05, hold = 1.0", "type = \"below\", object = \"floor\", height = 0.1"));
    assert!(e.message.contains("neither an object nor observed"), "{e}");
    let e = err(&SMALL.replace("z = [0.05, 0.05]", "z = [0.05]"));
    assert_eq!((e.line, e.key.as_str()), (7, "start.z"), "{e}");
    let e = err(&SMALL.replace("format = \"curio-scene/1\"", "format = \"curio-scene/9\""));
    assert_eq!((e.line, e.key.as_str()), (1, "format"), "{e}");
    let e = err(&SMALL.replace(
        "goal = { type = \"above\", height = 0.05, hold = 1.0 }",
        "goal = { type = \"above\", height = 0.05, hold = 1.0, gap = 1.0 }",
    ));
    assert_eq!(e.key, "goal.gap", "{e}");
    let e = err("not toml at all [");
    assert!(e.line >= 1 && e.to_string().starts_with("my.toml:"), "{e}");
}

#[test]
fn bodies_placed_inside_one_another_are_refused() {
    let extra = "\n[[bodies]]\nname = \"crate\"\nmass = 1.0\npose = { at = [0.0, 0.0, -0.02] }\nshape = { box = [0.1, 0.1, 0.1] }\n";
    let e = err(&format!("{SMALL}{extra}"));
    assert_eq!((e.line, e.key.as_str()), (25, "bodies.crate.pose"), "{e}");
    assert!(e.message.contains("inside 'floor'"), "{e}");
    let resting = extra.replace("-0.02", "0.1");
    assert!(load(&format!("{SMALL}{resting}")).is_ok());
}

#[test]
fn meshes_resolve_against_the_scene_file_and_bad_ones_are_refused() {
    let dir = std::env::temp_dir().join(format!("curio-scene-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("wedge.obj"), "v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.1\nv 0.2 0.2 0\n").unwrap();
    std::fs::write(dir.join("flat.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n").unwrap();
    let with = |mesh: &str| {
        let text = SMALL.replace("shape = { sphere = 0.05 }", &format!("shape = {{ mesh = \"{mesh}\", scale = 0.5 }}"));
        load_scene(&text, &dir.join("scene.toml"), &TaskOptions::default())
    };
    let s = with("wedge.obj").unwrap();
    let Shape::ConvexHull { points } = &s.scene.bodies[2].parts[0].shape else { panic!("a hull") };
    assert_eq!(points[1], Vec3::new(0.1, 0.0, 0.0), "scaled");
    let e = with("missing.obj").unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (23, "bodies.b.shape.mesh"), "{e}");
    let e = with("flat.obj").unwrap_err();
    assert!(e.message.contains("degenerate"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_tower_goal_counts_blocks_of_mixed_heights() {
    let mut scene = Scene::new();
    let ids: Vec<_> =
        [0.06, 0.06, 0.14].iter().map(|&h| scene.add_body(BodyDesc::dynamic("c", Shape::cuboid(h, h, h), 0.1, Pose::IDENTITY))).collect();
    // Any 2-tower tops out at 0.14 + 0.03 = 0.17 at most, any 3-tower at 0.12 + 0.07 = 0.19 at least.
    assert!((tower_height(&scene, &ids, 3).unwrap() - 0.18).abs() < 1e-6);
    let mut scene = Scene::new();
    let ids: Vec<_> =
        [0.02, 0.02, 0.5].iter().map(|&h| scene.add_body(BodyDesc::dynamic("c", Shape::cuboid(h, h, h), 0.1, Pose::IDENTITY))).collect();
    assert_eq!(tower_height(&scene, &ids, 3), None, "a tall pair outreaches a tower of three");
}

fn f32s(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    lo..hi
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (f32s(0.01, 0.2), f32s(0.01, 0.2), f32s(0.01, 0.2)).prop_map(|(x, y, z)| Shape::Cuboid { half_extents: Vec3::new(x, y, z) }),
        f32s(0.01, 0.2).prop_map(|radius| Shape::Ball { radius }),
        (f32s(0.01, 0.2), f32s(0.01, 0.2)).prop_map(|(half_height, radius)| Shape::Capsule { half_height, radius }),
        (f32s(0.01, 0.2), f32s(0.01, 0.2)).prop_map(|(half_height, radius)| Shape::Cylinder { half_height, radius }),
        (f32s(0.05, 0.3), f32s(0.05, 0.3), f32s(0.05, 0.3)).prop_map(|(x, y, z)| Shape::ConvexHull {
            points: vec![Vec3::ZERO, Vec3::new(x, 0.0, 0.0), Vec3::new(0.0, y, 0.0), Vec3::new(0.0, 0.0, z), Vec3::new(x, y, 0.0)]
        }),
    ]
}

prop_compose! {
    fn scene_task()(
        objects in prop::collection::vec((shape(), f32s(0.01, 5.0), f32s(0.0, 1.5), f32s(0.0, 1.0), f32s(0.02, 0.3)), 1..5),
        fixed in prop::collection::vec((shape(), f32s(-3.0, 3.0), f32s(-3.0, 3.0), f32s(-std::f32::consts::PI, std::f32::consts::PI)), 0..3),
        goal_kind in 0..4usize,
        height in f32s(0.0, 1.0),
        profile in prop_oneof![Just(Profile::Paper), Just(Profile::Reference)],
        linking in any::<bool>(),
    ) -> TaskSpec {
        let mut scene = Scene::new();
        for (i, (s, x, y, yaw)) in fixed.into_iter().enumerate() {
            // Far apart in z so random fixed bodies never overlap dynamic ones.
            let pose = Pose::from_parts(Vec3::new(x, y, 10.0 + i as f32), Quat::from_rotation_z(yaw));
            scene.add_body(BodyDesc::fixed(&format!("fixed_{i}"), vec![Part::new(s)], pose));
        }
        let mut ids = vec![];
        let mut start_z = vec![];
        for (i, (s, mass, friction, restitution, z)) in objects.into_iter().enumerate() {
            let b = BodyDesc::dynamic(&format!("obj {i}"), s, mass, Pose::IDENTITY)
                .with_material(crate::scene::Material { friction, restitution });
            ids.push(scene.add_body(b));
            start_z.push(z);
        }
        let k = ids.len();
        let goal = match goal_kind {
            0 => Goal::Tower { height, hold: 2.0 },
            1 => Goal::Outside { slot: k - 1, radius: height + 0.5 },
            2 => Goal::Below { slot: 0, z: -height },
            _ => Goal::SortedBands { bands: vec![(f32::NEG_INFINITY, height), (height, f32::INFINITY)][..k.min(2)].to_vec() },
        };
        let spec = TaskSpec {
            name: "random".into(),
            profile,
            scene,
            objects: ids,
            observed: vec![],
            linking: linking && k <= crate::manip::MAX_LINKED_OBJECTS,
            knots: vec![],
            hinge: None,
            orientation: crate::manip::Orientation::Euler,
            start_z,
            settle_start: false,
            reach: crate::manip::Reach::RELEASED,
            robot: crate::manip::RobotMount::STACKING,
            goal,
            settle: crate::manip::Settle::FAST,
            carry: crate::manip::Carry::Component,
            codec: crate::manip::Codec::Paper,
            reset_each_expand: vec![],
        };
        crate::tasks::apply_profile(spec, &TaskOptions::profile(profile))
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_valid_scenes_round_trip_through_the_format(spec in scene_task()) {
        let text = to_toml(&spec, "a random scene").unwrap();
        let back = load_scene(&text, Path::new("random.toml"), &TaskOptions::profile(spec.profile));
        let back = back.map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(format!("{back:?}"), format!("{spec:?}"));
        prop_assert_eq!(back, spec);
    }

    #[test]
    fn random_bytes_never_panic_the_loader(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = load_scene(&text, Path::new("noise.toml"), &TaskOptions::default());
    }

    #[test]
    fn mangled_builtin_files_never_panic_the_loader(task in 0..BUILTIN.len(), cut in 0usize..20_000, at in 0usize..20_000, byte in any::<u8>()) {
        let text = BUILTIN[task].1;
        let mut bytes = text.as_bytes()[..cut.min(text.len())].to_vec();
        if !bytes.is_empty() {
            let i = at % bytes.len();
            bytes[i] = byte;
        }
        let _ = load_scene(&String::from_utf8_lossy(&bytes), Path::new("mangled.toml"), &TaskOptions::default());
    }

    #[test]
    fn f32_values_survive_the_decimal_round_trip(x in any::<f32>().prop_filter("finite", |x| x.is_finite())) {
        let text = format!("{x}");
        prop_assert_eq!((text.parse::<f64>().unwrap() as f32).to_bits(), x.to_bits());
    }
}
