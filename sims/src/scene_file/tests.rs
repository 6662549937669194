//! The format's contract: every built-in file is exactly its coded task, bad input is one located
//! error, valid scenes round-trip, and no input panics the loader.

use super::*;
use crate::manip::{Goal, ObjectStart, Profile, StartRegion};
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
    let e = err(&SMALL.replace("mass = 0.1", "mass = 0.1\ncolor = \"red\""));
    assert_eq!((e.file.as_str(), e.line), ("my.toml", 18), "{e}");
    assert!(e.message.contains("unknown field `color`"), "{e}");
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
        goal_kind in 0..6usize,
        starts in prop::collection::vec((0..4usize, f32s(0.0, 1.0), f32s(-3.0, 3.0), f32s(0.0, 1.0), prop::option::of(f32s(-3.0, 3.0))), 5),
        colours in prop::collection::vec(prop::option::of((f32s(0.0, 1.0), f32s(0.0, 1.0), f32s(0.0, 1.0))), 8),
        home in prop::option::of(-0.15..0.15f64),
        base in prop::option::of((-2.0..2.0f64, -2.0..2.0f64, 0.0..0.5f64, -3.0..3.0f64)),
        height in f32s(0.0, 1.0),
        profile in prop_oneof![Just(Profile::Paper), Just(Profile::Reference)],
        linking in any::<bool>(),
    ) -> TaskSpec {
        let mut scene = Scene::new();
        for (i, (s, x, y, yaw)) in fixed.into_iter().enumerate() {
            // Far apart in z so random fixed bodies never overlap dynamic ones.
            let pose = Pose::from_parts(Vec3::new(x, y, 10.0 + i as f32), Quat::from_rotation_z(yaw));
            let mut b = BodyDesc::fixed(&format!("fixed_{i}"), vec![Part::new(s)], pose);
            b.colour = colours[i].map(|(r, g, b)| [r, g, b]);
            scene.add_body(b);
        }
        let mut ids = vec![];
        let mut start_z = vec![];
        for (i, (s, mass, friction, restitution, z)) in objects.into_iter().enumerate() {
            let mut b = BodyDesc::dynamic(&format!("obj {i}"), s, mass, Pose::IDENTITY)
                .with_material(crate::scene::Material { friction, restitution });
            b.colour = colours[3 + i].map(|(r, g, b)| [r, g, b]);
            ids.push(scene.add_body(b));
            start_z.push(z);
        }
        let k = ids.len();
        let goal = match goal_kind {
            0 => Goal::Tower { height, hold: 2.0 },
            1 => Goal::Outside { slot: k - 1, radius: height + 0.5 },
            2 => Goal::Below { slot: 0, z: -height },
            3 => Goal::SortedBands { bands: vec![(f32::NEG_INFINITY, height), (height, f32::INFINITY)][..k.min(2)].to_vec() },
            4 => Goal::AllOf(vec![Goal::Outside { slot: k - 1, radius: height + 0.5 }, Goal::Below { slot: 0, z: -height }]),
            _ => Goal::AnyOf(vec![
                Goal::Tower { height, hold: 1.0 },
                Goal::AllOf(vec![Goal::Below { slot: 0, z: height }, Goal::AnyOf(vec![Goal::Outside { slot: 0, radius: 1.0 }])]),
            ]),
        };
        // Objects with a fixed start pose stand 1 m apart, clear of one another.
        let start: Vec<ObjectStart> = (0..k)
            .map(|i| {
                let (kind, a, b, c, yaw) = starts[i];
                let yaw = yaw.map(|y| [y, y + c]);
                match kind {
                    0 => ObjectStart::Sampled { region: StartRegion::Placement, yaw },
                    1 => ObjectStart::Sampled { region: StartRegion::Annulus { radius: [a, a + c], bearing: [b, b + c] }, yaw },
                    2 => ObjectStart::Sampled { region: StartRegion::Rect { min: [b, a], max: [b + c, a + 0.5] }, yaw },
                    _ => ObjectStart::Fixed(Pose::from_parts(Vec3::new(2.0 + i as f32, b, 0.3 + a), Quat::from_rotation_z(b))),
                }
            })
            .collect();
        let start = if start.iter().all(|s| *s == ObjectStart::PLACEMENT) { vec![] } else { start };
        let robot = crate::manip::RobotMount {
            home: home.map(|d| crate::arm::IIWA_HOME.iter().map(|v| v + d).collect()),
            base: base.map_or(crate::manip::RobotBase::ORIGIN, |(x, y, z, yaw)| crate::manip::RobotBase { at: [x, y, z], yaw }),
            ..crate::manip::RobotMount::STACKING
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
            start,
            settle_start: false,
            reach: crate::manip::Reach::RELEASED,
            robot,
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

/// SMALL with `extra` appended to its `[start]` table.
fn with_start(extra: &str) -> String {
    SMALL.replace("z = [0.05, 0.05]\n", &format!("z = [0.05, 0.05]\n{extra}"))
}

#[test]
fn per_object_start_regions_yaw_ranges_and_fixed_poses_load() {
    let s = load(&with_start(
        "\n[start.objects.a]\nregion = { min = [0.3, -0.1], max = [0.4, 0.1] }\nyaw = [0.0, 0.5]\n\n\
         [start.objects.b]\npose = { at = [0.5, 0.5, 0.05], rpy = [0.0, 0.0, 0.25] }\n",
    ))
    .unwrap();
    assert_eq!(s.start[0], ObjectStart::Sampled { region: StartRegion::Rect { min: [0.3, -0.1], max: [0.4, 0.1] }, yaw: Some([0.0, 0.5]) });
    let ObjectStart::Fixed(p) = s.start[1] else { panic!("{:?}", s.start[1]) };
    assert_eq!(p.translation, Vec3::new(0.5, 0.5, 0.05));
    assert!((p.rotation.to_euler(glam::EulerRot::ZYX).0 - 0.25).abs() < 1e-6);
    // An annulus defaults to the placement radius and every bearing; a table with only `yaw`
    // keeps the placement annulus.
    let s = load(&with_start("\n[start.objects.b]\nregion = { bearing = [0.0, 1.0] }\n\n[start.objects.a]\nyaw = [-1.0, 1.0]\n")).unwrap();
    assert_eq!(s.start[1], ObjectStart::Sampled { region: StartRegion::Annulus { radius: [0.45, 0.65], bearing: [0.0, 1.0] }, yaw: None });
    assert_eq!(s.start[0], ObjectStart::Sampled { region: StartRegion::Placement, yaw: Some([-1.0, 1.0]) });
    // A table that says nothing new is the default: no per-object starts at all.
    assert!(load(&with_start("\n[start.objects.a]\n")).unwrap().start.is_empty());
}

#[test]
fn bad_per_object_starts_name_their_key() {
    let cases = [
        ("\n[start.objects.ghost]\nyaw = [0.0, 1.0]\n", "start.objects.ghost", "not one of `objects`"),
        ("\n[start.objects.a]\npose = { at = [0.5, 0.0, 0.05] }\nyaw = [0.0, 1.0]\n", "start.objects.a.pose", "no `region` or `yaw`"),
        ("\n[start.objects.a]\nregion = { min = [0.4, 0.0], max = [0.3, 0.1] }\n", "start.objects.a.region", "lo ≤ hi"),
        ("\n[start.objects.a]\nregion = { min = [0.4, 0.0] }\n", "start.objects.a.region", "a box"),
        (
            "\n[start.objects.a]\nregion = { min = [0.3, 0.0], max = [0.4, 0.1], radius = [0.1, 0.2] }\n",
            "start.objects.a.region",
            "or an annulus",
        ),
        ("\n[start.objects.a]\nregion = { radius = [-0.1, 0.2] }\n", "start.objects.a.region.radius", "at least 0"),
        ("\n[start.objects.a]\nyaw = [1.0, 0.0]\n", "start.objects.a.yaw", "lo ≤ hi"),
        (
            "\n[start.objects.a]\npose = { at = [0.5, 0.0, 0.05] }\n\n[start.objects.b]\npose = { at = [0.55, 0.0, 0.05] }\n",
            "start.objects.b.pose",
            "clear of one another",
        ),
        ("\n[start.objects.a]\npose = { at = [0.5, 0.0, -0.02] }\n", "start.objects.a.pose", "inside 'floor'"),
    ];
    for (extra, key, message) in cases {
        let e = err(&with_start(extra));
        assert_eq!(e.key, key, "{e}");
        assert!(e.message.contains(message) && e.line >= 8, "{e}");
    }
    let e = err(&with_start("\n[start.objects.a]\nregion = { centre = [0.3, 0.0] }\n"));
    assert!(e.message.contains("centre") && e.line == 10, "{e}");
}

#[test]
fn start_poses_honour_their_regions_and_the_default_draws_as_before() {
    let mut s = load(SMALL).unwrap();
    let mut rng = curio::rng::stream(7, 1);
    let draws: Vec<[f32; 4]> = (0..2000).map(|_| std::array::from_fn(|_| curio::rng::uniform_f32(&mut rng, -1.0, 1.0))).collect();
    for u in &draws {
        // The released sampler, as the simulator computed it before per-object starts.
        let th = crate::manip::reparameterize(u[0], -std::f32::consts::PI, std::f32::consts::PI);
        let r = crate::manip::reparameterize(u[1], s.reach.radius[0], s.reach.radius[1]);
        let old = Pose::from_translation(Vec3::new(r * th.cos(), r * th.sin(), s.start_z[1]));
        let new = s.start_pose(1, u);
        assert_eq!(
            (new.translation.to_array().map(f32::to_bits), new.rotation),
            (old.translation.to_array().map(f32::to_bits), Quat::IDENTITY)
        );
    }
    let fixed = Pose::from_parts(Vec3::new(0.1, 0.2, 0.3), Quat::from_rotation_z(0.4));
    s.start = vec![
        ObjectStart::Sampled { region: StartRegion::Rect { min: [0.3, -0.2], max: [0.5, -0.1] }, yaw: Some([0.5, 1.0]) },
        ObjectStart::Sampled { region: StartRegion::Annulus { radius: [0.7, 0.8], bearing: [1.0, 1.5] }, yaw: None },
    ];
    for u in &draws {
        let a = s.start_pose(0, u);
        let (x, y) = (a.translation.x, a.translation.y);
        assert!((0.3..0.5).contains(&x) && (-0.2..-0.1).contains(&y) && a.translation.z == 0.05, "{a:?}");
        let yaw = a.rotation.to_euler(glam::EulerRot::ZYX).0;
        assert!((0.5 - 1e-5..1.0 + 1e-5).contains(&yaw), "{yaw}");
        let b = s.start_pose(1, u);
        let (r, bearing) = (b.translation.truncate().length(), b.translation.y.atan2(b.translation.x));
        assert!((0.7 - 1e-5..0.8 + 1e-5).contains(&r) && (1.0 - 1e-5..1.5 + 1e-5).contains(&bearing), "{b:?}");
        assert_eq!(b.rotation, Quat::IDENTITY);
    }
    s.start[1] = ObjectStart::Fixed(fixed);
    assert!(draws.iter().all(|u| s.start_pose(1, u) == fixed));
    s.start.pop();
    assert!(matches!(s.validate(), Err(crate::tasks::TaskError::Dimension { expected: 2, got: 1 })));
}

/// SMALL with another goal.
fn with_goal(goal: &str) -> String {
    SMALL.replace("goal = { type = \"above\", height = 0.05, hold = 1.0 }", &format!("goal = {goal}"))
}

#[test]
fn all_of_and_any_of_goals_nest_to_a_documented_depth() {
    let s = load(&with_goal(
        r#"{ all-of = [{ type = "below", object = "a", height = 0.5 }, { any-of = [{ type = "beyond", object = "b", distance = 0.7 }, { type = "above", height = 0.2, hold = 1.0 }] }] }"#,
    ))
    .unwrap();
    assert_eq!(
        s.goal,
        Goal::AllOf(vec![
            Goal::Below { slot: 0, z: 0.5 },
            Goal::AnyOf(vec![Goal::Outside { slot: 1, radius: 0.7 }, Goal::Tower { height: 0.2, hold: 1.0 }]),
        ])
    );
    assert_eq!(s.goal.tower(), Some((0.2, 1.0)));
    let leaf = r#"{ type = "below", object = "a", height = 0.5 }"#;
    let nest = |depth: usize| (0..depth).fold(leaf.to_string(), |g, _| format!("{{ any-of = [{g}] }}"));
    assert_eq!(load(&with_goal(&nest(crate::manip::MAX_GOAL_DEPTH))).unwrap().goal.depth(), crate::manip::MAX_GOAL_DEPTH);
    let e = err(&with_goal(&nest(crate::manip::MAX_GOAL_DEPTH + 1)));
    assert!(e.key.ends_with("any-of") && e.message.contains("at most 4 deep") && e.line == 4, "{e}");
    let cases = [
        (r#"{ all-of = [] }"#.to_string(), "goal.all-of", "at least one"),
        (r#"{ all-of = [{ type = "below", object = "ghost", height = 0.5 }] }"#.into(), "goal.all-of[0].object", "ghost"),
        (
            format!(r#"{{ any-of = [{leaf}, {{ type = "near", objects = ["a"], point = [0.0, 0.0, 0.0] }}] }}"#),
            "goal.any-of[1].radius",
            "needs",
        ),
        (format!(r#"{{ type = "below", object = "a", height = 0.5, all-of = [{leaf}] }}"#), "goal", "or one of"),
        (format!(r#"{{ all-of = [{leaf}], any-of = [{leaf}] }}"#), "goal", "or one of"),
        (format!(r#"{{ all-of = [{leaf}], height = 0.5 }}"#), "goal.height", "belongs in one of its goals"),
        (
            r#"{ any-of = [{ type = "above", height = 0.2, hold = 1.0 }, { type = "above", height = 0.3, hold = 1.0 }] }"#.into(),
            "goal",
            "at most one above/tower",
        ),
    ];
    for (g, key, message) in cases {
        let e = err(&with_goal(&g));
        assert_eq!((e.key.as_str(), e.line), (key, 4), "{e}");
        assert!(e.message.contains(message), "{e}");
    }
}

#[test]
fn colours_load_as_channels_or_hex_and_bad_ones_are_refused() {
    let s = load(
        &SMALL.replace("mass = 0.1", "mass = 0.1\ncolour = \"#FF8000\"").replace("mass = 0.2", "mass = 0.2\ncolour = [0.25, 0.5, 1.0]"),
    )
    .unwrap();
    assert_eq!(s.scene.bodies[1].colour, Some([1.0, 128.0 / 255.0, 0.0]));
    assert_eq!(s.scene.bodies[2].colour, Some([0.25, 0.5, 1.0]));
    assert_eq!(s.scene.bodies[0].colour, None);
    for bad in ["\"#ff80\"", "\"red\"", "\"#gg0000\"", "[1.5, 0.0, 0.0]", "[-0.1, 0.0, 0.0]"] {
        let e = err(&SMALL.replace("mass = 0.1", &format!("mass = 0.1\ncolour = {bad}")));
        assert_eq!(e.line, 18, "{bad}: {e}");
    }
    let e = err(&SMALL.replace("mass = 0.1", "mass = 0.1\ncolour = \"#ff80\""));
    assert_eq!(e.key, "bodies.a.colour", "{e}");
}

fn urdf_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("curio-scene-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_urdf_arm_named_in_the_file_loads_with_its_scale_and_home() {
    let dir = urdf_dir("urdf");
    let xml = crate::arm::Chain::iiwa14(1.0).unwrap().to_urdf("iiwa_copy");
    std::fs::write(dir.join("arm.urdf"), &xml).unwrap();
    let home = "[0.0, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0]";
    let robot = format!("\n[robot]\nurdf = \"arm.urdf\"\nscale = 1.5\nhome_bearing = 0.5\nhome = {home}\n");
    // `[robot]` goes before the bodies' array of tables.
    let text = SMALL.replacen("\n[[bodies]]", &format!("{robot}\n[[bodies]]"), 1);
    let spec = load_scene(&text, &dir.join("scene.toml"), &TaskOptions::default()).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let urdf = spec.robot.urdf.as_ref().unwrap();
    assert_eq!((urdf.path.to_str(), &*urdf.xml), (Some("arm.urdf"), xml.as_str()));
    let arm = spec.robot.build_arm().unwrap();
    let plain = crate::arm::Arm::from_serial_urdf(&xml, crate::manip::URDF_LINK_RADIUS).unwrap();
    assert!((arm.reach() - 1.5 * plain.reach()).abs() < 1e-9, "{} vs {}", arm.reach(), plain.reach());
    assert_eq!(arm.home(), &[0.5, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0]);
    // Emitted and read back: the same task.
    let back = load_scene(&to_toml(&spec, "s").unwrap(), &dir.join("again.toml"), &TaskOptions::default()).unwrap();
    assert_eq!(back, spec);
    // The recorded text stands in for a file that is gone; without it the file's line is named.
    std::fs::remove_file(dir.join("arm.urdf")).unwrap();
    assert_eq!(load_scene_with(&text, &dir.join("scene.toml"), &TaskOptions::default(), Some(&xml)).unwrap(), spec);
    let e = load_scene(&text, &dir.join("scene.toml"), &TaskOptions::default()).unwrap_err();
    assert_eq!((e.key.as_str(), e.line), ("robot.urdf", 10), "{e}");
    assert_eq!(urdf_path(&text, &dir.join("scene.toml")), Some(dir.join("arm.urdf")));
    let short = text.replace(home, "[0.0, 0.0]");
    let e = load_scene_with(&short, &dir.join("scene.toml"), &TaskOptions::default(), Some(&xml)).unwrap_err();
    assert_eq!(e.key, "robot.home", "{e}");
    let both = text.replace("urdf = \"arm.urdf\"", "arm = \"iiwa14\"\nurdf = \"arm.urdf\"");
    assert_eq!(load_scene_with(&both, &dir.join("scene.toml"), &TaskOptions::default(), Some(&xml)).unwrap_err().key, "robot.urdf");
    let e = load_scene_with(&text, &dir.join("scene.toml"), &TaskOptions::default(), Some("<robot/>")).unwrap_err();
    assert_eq!(e.key, "robot.urdf", "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_placement_region_out_of_the_arms_reach_is_refused_and_a_partly_reachable_one_warned() {
    let iiwa = crate::arm::Arm::iiwa14(1.0).unwrap();
    let placement = |radius: &str| {
        SMALL.replace(
            "\n[[bodies]]\nname = \"floor\"",
            &format!("\n[placement]\nradius = {radius}\nheight = [0.1, 0.8]\nz_clip = 1.0\n\n[[bodies]]\nname = \"floor\""),
        )
    };
    let check = |text: &str| check_reach(text, Path::new("my.toml"), &load(text).unwrap(), &iiwa);
    let e = check(&placement("[2.0, 2.5]")).unwrap_err();
    assert_eq!((e.line, e.column, e.key.as_str()), (10, 10, "placement.radius"), "{e}");
    assert!(e.to_string().starts_with("my.toml:10:10: `placement.radius`: the arm reaches at most"), "{e}");
    let w = check(&placement("[0.5, 1.6]")).unwrap();
    assert!(w.len() == 1 && w[0].message.contains("extends to"), "{w:?}");
    // The objects start on that annulus too: said in the same warning, not once more each.
    assert!(w[0].message.contains("'a', 'b' start on it"), "{w:?}");
    assert_eq!(check(&placement("[0.45, 0.65]")).unwrap(), vec![]);
    // The bound is the chain's (the iiwa 14 reaches about 0.8 m from its shoulder to the flange,
    // plus the tool), so it grows with the arm's scale.
    assert!((0.85..1.2).contains(&iiwa.reach()), "{}", iiwa.reach());
    assert!((crate::arm::Arm::iiwa14(1.2).unwrap().reach() - 1.2 * iiwa.reach()).abs() < 1e-6);
    // Every built-in task's placement region is within reach of the arm it names.
    for &(name, text) in BUILTIN {
        let spec = load_builtin(name, &TaskOptions::default()).unwrap().unwrap();
        let arm = spec.robot.build_arm().unwrap();
        assert_eq!(check_reach(text, Path::new(name), &spec, &arm), Ok(vec![]), "{name}");
    }
}

#[test]
fn the_reach_of_a_region_combines_its_horizontal_and_vertical_extent() {
    let reach = crate::manip::Reach { radius: [0.3, 0.4], height: [0.1, 0.9], z_clip: 0.5 };
    let r = placement_reach(&reach, [0.0, 0.0], glam::DVec3::new(0.0, 0.0, 0.2), 1.0);
    assert!((r.nearest - 0.3).abs() < 1e-6, "the shoulder's height is inside the clipped heights");
    assert!((r.farthest - 0.4f64.hypot(0.3)).abs() < 1e-6, "the clip caps the heights at 0.5");
    let r = placement_reach(&reach, [0.0, 0.0], glam::DVec3::new(1.0, 0.0, 0.0), 0.5);
    assert!((r.nearest - 0.6f64.hypot(0.1)).abs() < 1e-6 && r.none_reachable() && r.partly_unreachable());
    // About another centre, the same shoulder is as far from the annulus as its offset says.
    let r = placement_reach(&reach, [0.0, 1.0], glam::DVec3::new(0.0, 1.0, 0.2), 1.0);
    assert!((r.nearest - 0.3).abs() < 1e-6 && (r.farthest - 0.4f64.hypot(0.3)).abs() < 1e-6, "{r:?}");
}

/// SMALL with a `[robot]` table holding `robot` (before the bodies' array of tables).
fn with_robot(robot: &str) -> String {
    SMALL.replacen("\n[[bodies]]", &format!("\n[robot]\n{robot}\n\n[[bodies]]"), 1)
}

#[test]
fn a_moved_base_moves_the_arm_and_everything_measured_from_the_base() {
    let text = with_robot("scale = 1.2\nbase = { at = [0.5, 1.5, 0.1], yaw = 0.7 }");
    let spec = load(&text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.robot.base, crate::manip::RobotBase { at: [0.5, 1.5, 0.1], yaw: 0.7 });
    assert_eq!(spec.base_xy(), [0.5, 1.5]);
    // The arm is the unmoved one, carried by the base's transform: every link frame of every
    // configuration, and the shoulder its reach is measured from.
    let moved = spec.robot.build_arm().unwrap();
    let unmoved = crate::manip::RobotMount { base: crate::manip::RobotBase::ORIGIN, ..spec.robot.clone() }.build_arm().unwrap();
    assert_eq!(moved.reach(), unmoved.reach());
    let mount = spec.robot.base.frame();
    let (mut fa, mut fb) = (crate::arm::Fk::new(moved.chain()), crate::arm::Fk::new(unmoved.chain()));
    for q in [moved.home().to_vec(), vec![0.3, -0.5, 0.2, -1.2, 0.4, 0.9, -0.6]] {
        moved.chain().forward(&q, &mut fa);
        unmoved.chain().forward(&q, &mut fb);
        for (a, b) in fa.frames.iter().zip(&fb.frames) {
            let want = mount.mul(b);
            assert!((a.translation - want.translation).length() < 1e-12 && a.rotation.dot(want.rotation).abs() > 1.0 - 1e-12);
        }
    }
    assert!((moved.base_anchor() - mount.transform_point(unmoved.base_anchor())).length() < 1e-12);
    // The codec decodes onto the annulus about the base, and starts on the placement annulus
    // are drawn about it too.
    let mut raw = vec![0.0f32; spec.action_dim()];
    for (i, th) in [-0.9f32, -0.2, 0.4, 0.95].into_iter().enumerate() {
        raw[spec.action_dim() - 4] = th;
        raw[spec.action_dim() - 3] = 0.3 * i as f32 - 0.5;
        let Some(crate::manip::MacroAction::PickPlace { position, .. }) = spec.decode(&raw, 0) else { panic!("a PickPlace") };
        let r = (position[0] - 0.5).hypot(position[1] - 1.5);
        assert!((spec.reach.radius[0] - 1e-5..spec.reach.radius[1] + 1e-5).contains(&r), "{position:?}");
        let p = spec.start_pose(0, &[th, 0.3 * i as f32 - 0.5, 0.0, 0.0]).translation;
        assert!((spec.reach.radius[0] - 1e-5..spec.reach.radius[1] + 1e-5).contains(&(p.x - 0.5).hypot(p.y - 1.5)), "{p:?}");
    }
    // Written back, the base is kept.
    let back = load(&to_toml(&spec, "moved").unwrap()).unwrap();
    assert_eq!(back, spec);
    // A base that is not a finite pose inside the world, or that tilts, is refused at its line.
    let e = err(&with_robot("base = { at = [0.0, inf, 0.0] }"));
    assert_eq!((e.line, e.key.as_str()), (10, "robot.base"), "{e}");
    let e = err(&with_robot("base = { at = [60.0, 0.0, 0.0] }"));
    assert_eq!(e.key, "robot.base", "{e}");
    let e = err(&with_robot("base = { at = [0.0, 0.0, 0.0], rpy = [0.1, 0.0, 0.0] }"));
    assert!(e.line == 10 && e.message.contains("unknown field `rpy`"), "{e}");
    // The default base is the identity mount: the arm is exactly the one built before bases.
    let plain = load(&with_robot("scale = 1.2")).unwrap();
    assert_eq!(plain.robot.base, crate::manip::RobotBase::ORIGIN);
    assert_eq!(*plain.robot.build_arm().unwrap().chain().mount(), crate::arm::Frame::IDENTITY);
    assert_eq!(plain.robot.build_arm().unwrap(), crate::arm::Arm::iiwa14(1.2).unwrap());
}

#[test]
fn start_regions_out_of_the_arms_reach_are_refused_and_partly_reachable_ones_warned() {
    let check = |text: &str| {
        let spec = load(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        check_reach(text, Path::new("my.toml"), &spec, &spec.robot.build_arm().unwrap())
    };
    assert_eq!(check(SMALL), Ok(vec![]), "the default start, the placement annulus at 5 cm, is within reach");
    // A box far out: no start state lets the arm pick 'a'.
    let far_box = with_start("\n[start.objects.a]\nregion = { min = [2.0, 2.0], max = [2.2, 2.2] }\n");
    let e = check(&far_box).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (10, "start.objects.a.region"), "{e}");
    assert!(e.message.contains("'a' starts in its region") && e.message.contains("never be picked"), "{e}");
    // A fixed pose out of reach, and a start height the arm cannot get down or up to.
    let e = check(&with_start("\n[start.objects.b]\npose = { at = [0.0, -2.5, 0.05] }\n")).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (10, "start.objects.b.pose"), "{e}");
    let e = check(&SMALL.replace("z = [0.05, 0.05]", "z = [3.0, 0.05]")).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (7, "start.z"), "{e}");
    assert!(e.message.contains("'a' starts on the placement annulus at z = 3 m"), "{e}");
    // Part of an annulus out of reach is a warning naming the object, as is part of a box.
    let w = check(&with_start("\n[start.objects.a]\nregion = { radius = [0.5, 1.8], bearing = [0.0, 0.5] }\n")).unwrap();
    assert!(w.len() == 1 && w[0].key == "start.objects.a.region" && w[0].message.contains("up to"), "{w:?}");
    let w = check(&with_start("\n[start.objects.b]\nregion = { min = [0.5, -0.1], max = [1.5, 0.1] }\n")).unwrap();
    assert!(w.len() == 1 && w[0].key == "start.objects.b.region", "{w:?}");
    // The far box is reachable once the base stands beside it.
    let beside = far_box.replacen("\n[[bodies]]", "\n[robot]\nbase = { at = [1.6, 2.1, 0.0] }\n\n[[bodies]]", 1);
    assert_eq!(check(&beside), Ok(vec![]));
}

#[test]
fn the_reach_of_a_start_region_is_exact_for_sectors_and_boxes() {
    let spec = |start: ObjectStart| {
        let mut s = load(SMALL).unwrap();
        s.start = vec![start, ObjectStart::PLACEMENT];
        s
    };
    let sampled = |region| ObjectStart::Sampled { region, yaw: None };
    let z = 0.05;
    // A quarter annulus towards +x, seen from a shoulder on the far side (bearing π): the nearest
    // point is an inner corner's radius... along the straight edges, the farthest the outer arc.
    let sector =
        spec(sampled(StartRegion::Annulus { radius: [0.5, 1.0], bearing: [-0.25 * std::f32::consts::PI, 0.25 * std::f32::consts::PI] }));
    let anchor = glam::DVec3::new(-1.0, 0.0, z);
    let r = start_reach(&sector, 0, anchor, 10.0);
    let inner = (0.5 * std::f64::consts::FRAC_PI_4.cos() + 1.0).hypot(0.5 * std::f64::consts::FRAC_PI_4.sin());
    assert!((r.nearest - inner).abs() < 1e-6, "{r:?} vs {inner}");
    assert!((r.farthest - 2.0).abs() < 1e-6, "{r:?}");
    // From inside the sector's bearings the nearest point is straight out.
    let r = start_reach(&sector, 0, glam::DVec3::new(0.2, 0.0, z + 0.3), 10.0);
    assert!((r.nearest - 0.3f64.hypot(0.3)).abs() < 1e-6, "{r:?}");
    // A box: the nearest and farthest corners or faces.
    let rect = spec(sampled(StartRegion::Rect { min: [1.0, -0.5], max: [2.0, 0.5] }));
    let r = start_reach(&rect, 0, glam::DVec3::new(0.0, 0.0, z), 10.0);
    assert!((r.nearest - 1.0).abs() < 1e-6 && (r.farthest - 2.0f64.hypot(0.5)).abs() < 1e-6, "{r:?}");
    // A fixed pose is one point.
    let fixed = spec(ObjectStart::Fixed(Pose::from_translation(Vec3::new(0.0, 0.6, 0.45))));
    let r = start_reach(&fixed, 0, glam::DVec3::new(0.0, 0.0, 0.05), 0.5);
    assert!((r.nearest - 0.6f64.hypot(0.4)).abs() < 1e-6 && r.nearest == r.farthest && r.none_reachable(), "{r:?}");
}

#[test]
fn recorded_mesh_vertices_stand_in_for_a_mesh_file_that_is_gone() {
    let dir = urdf_dir("mesh-record");
    let obj = "v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.1\nv 0.2 0.2 0\n";
    std::fs::write(dir.join("wedge.obj"), obj).unwrap();
    let text = SMALL.replace("shape = { sphere = 0.05 }", "shape = { mesh = \"wedge.obj\", scale = 0.5 }");
    let scene = dir.join("scene.toml");
    assert_eq!(mesh_paths(&text, &scene), vec![("wedge.obj".to_string(), dir.join("wedge.obj"))]);
    assert_eq!(mesh_paths(SMALL, &scene), vec![]);
    let from_file = load_scene(&text, &scene, &TaskOptions::default()).unwrap();
    let points = mesh::read_points(&dir.join("wedge.obj")).unwrap();
    std::fs::remove_file(dir.join("wedge.obj")).unwrap();
    let meshes = BTreeMap::from([("wedge.obj".to_string(), points.clone())]);
    let attached = Attached { urdf: None, meshes: Some(&meshes) };
    assert_eq!(load_scene_attached(&text, &scene, &TaskOptions::default(), attached).unwrap(), from_file);
    // Without the record the missing file is named; a record too short for a hull is refused
    // at the shape's line like a bad file.
    assert_eq!(load_scene(&text, &scene, &TaskOptions::default()).unwrap_err().key, "bodies.b.shape.mesh");
    let short = BTreeMap::from([("wedge.obj".to_string(), points[..3].to_vec())]);
    let e = load_scene_attached(&text, &scene, &TaskOptions::default(), Attached { urdf: None, meshes: Some(&short) }).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (23, "bodies.b.shape.mesh"), "{e}");
    assert!(e.message.contains("recorded copy of 'wedge.obj'"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_profile_section_may_name_the_settle_rule() {
    use crate::manip::Settle;
    let text = SMALL.replacen("\n[[bodies]]", "\n[profiles.paper]\nsettle = \"reference\"\n\n[[bodies]]", 1);
    let at = |text: &str, p: Profile| load_scene(text, Path::new("my.toml"), &opts(p));
    let paper = at(&text, Profile::Paper).unwrap();
    assert_eq!(paper.settle, Settle::REFERENCE);
    assert_eq!(at(SMALL, Profile::Paper).unwrap().settle, Settle::FAST, "without it, the profile's own");
    assert_eq!(at(&text, Profile::Reference).unwrap().settle, Settle::REFERENCE);
    // Written back, the rule is kept; a program's own rule still wins; a bad name is located.
    assert_eq!(at(&to_toml(&paper, "s").unwrap(), Profile::Paper).unwrap(), paper);
    let forced = load_scene(&text, Path::new("my.toml"), &TaskOptions { profile: Profile::Paper, settle: Some(Settle::FAST) }).unwrap();
    assert_eq!(forced.settle, Settle::FAST);
    let e = at(&text.replace("settle = \"reference\"", "settle = \"slow\""), Profile::Paper).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (10, "profiles.settle"), "{e}");
    let mut odd = paper.clone();
    odd.settle.params.solver_iterations = 9;
    assert!(to_toml(&odd, "s").is_err(), "a rule the format has no name for is not written as another");
}
