//! Scene files on rapier: every built-in file starts exactly like the Rust builder it replaced,
//! and user-made scenes (a wedge ramp from an OBJ mesh, blocks of mixed sizes) play out.

use curio::Outcome;
use curio::Simulator;
use curio_rapier::RapierSim;
use curio_sims::scene_file::{BUILTIN, check_reach, load_builtin, load_scene};
use curio_sims::tasks::coded_task_spec;
use curio_sims::{Profile, TaskOptions};
use std::path::PathBuf;

// The helpers are shared with the other scripted-plan tests; this one needs two of them.
#[allow(dead_code)]
mod common;
use common::{pp, run};

fn scene(name: &str) -> (String, PathBuf) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenes").join(name);
    (std::fs::read_to_string(&path).unwrap(), path)
}

fn load(name: &str) -> RapierSim {
    let (text, path) = scene(name);
    RapierSim::new(load_scene(&text, &path, &TaskOptions::default()).unwrap_or_else(|e| panic!("{e}"))).unwrap()
}

#[test]
fn builtin_files_start_like_their_coded_tasks() {
    for &(name, _) in BUILTIN {
        for p in [Profile::Paper, Profile::Reference] {
            let o = TaskOptions::profile(p);
            let mut coded = RapierSim::new(coded_task_spec(name, &o).unwrap()).unwrap();
            let mut file = RapierSim::new(load_builtin(name, &o).unwrap().unwrap()).unwrap();
            assert_eq!(coded.spec(), file.spec(), "{name} {p:?}");
            for seed in [0, 3] {
                let (a, b) = (coded.start_state(seed).unwrap(), file.start_state(seed).unwrap());
                let bits = |s: &[f32]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a.obs()), bits(b.obs()), "{name} {p:?} seed {seed}");
            }
        }
    }
}

#[test]
fn a_wedge_from_an_obj_mesh_makes_a_ramp_that_solves_push_away() {
    let mut sim = load("push-away-wedge.toml");
    let start = sim.start_state(3).unwrap();
    assert!(!sim.is_goal(&start));
    // The wedge with its high end towards the robot, then the target dropped onto its slope.
    let ramp = run(&mut sim, &start, &[pp(1, 0.55, 0.0, 0.0, 0.0)]);
    assert!(!sim.is_goal(&ramp));
    let end = run(&mut sim, &ramp, &[pp(0, 0.45, 0.0, 0.3, 0.0)]);
    let o = end.obs();
    assert!(sim.is_goal(&end), "target ended at r = {}", o[0].hypot(o[1]));
    // Dropped on the floor instead, it stays within reach.
    let floor = run(&mut sim, &start, &[pp(0, 0.6, 0.0, 0.1, 0.0)]);
    assert!(!sim.is_goal(&floor));
}

#[test]
fn blocks_of_mixed_sizes_stack_into_a_tower_of_three() {
    let mut sim = load("mixed-tower.toml");
    let start = sim.start_state(7).unwrap();
    let (x, y) = (start.obs()[0], start.obs()[1]);
    let two = run(&mut sim, &start, &[pp(1, x, y, 0.18, 0.0)]);
    assert!(!sim.is_goal(&two), "two blocks are not a tower of three");
    let three = run(&mut sim, &two, &[pp(2, x, y, 0.24, 0.0)]);
    assert!(sim.is_goal(&three), "{:?}", three.obs());
}

/// Two 0.1 m cubes on a floor with `start` in `[start]` and `goal` as the goal.
fn two_cubes(start: &str, goal: &str) -> String {
    format!(
        "format = \"curio-scene/1\"\nname = \"two\"\nobjects = [\"a\", \"b\"]\ngoal = {goal}\n\n[start]\nz = [0.05, 0.05]\n{start}\n\
         [[bodies]]\nname = \"floor\"\nfixed = true\npose = {{ at = [0.0, 0.0, -0.05] }}\nshape = {{ box = [4.0, 4.0, 0.05] }}\n\n\
         [[bodies]]\nname = \"a\"\nmass = 0.1\nshape = {{ box = [0.05, 0.05, 0.05] }}\n\n\
         [[bodies]]\nname = \"b\"\nmass = 0.1\nshape = {{ box = [0.05, 0.05, 0.05] }}\n"
    )
}

fn sim_of(text: &str, profile: Profile) -> RapierSim {
    let spec = load_scene(text, &PathBuf::from("two.toml"), &TaskOptions::profile(profile)).unwrap_or_else(|e| panic!("{e}\n{text}"));
    RapierSim::new(spec).unwrap()
}

#[test]
fn start_states_honour_per_object_regions_yaw_ranges_and_fixed_poses() {
    let start = "\n[start.objects.a]\nregion = { min = [0.3, 0.2], max = [0.5, 0.4] }\nyaw = [0.2, 0.6]\n\n\
                 [start.objects.b]\npose = { at = [0.6, -0.3, 0.05], rpy = [0.0, 0.0, 0.5] }\n";
    let goal = "{ type = \"beyond\", object = \"a\", distance = 2.0 }";
    // The reference profile does not settle the start, so the drawn poses are the state's.
    let mut sim = sim_of(&two_cubes(start, goal), Profile::Reference);
    let mut xs = vec![];
    for seed in 0..20 {
        let o = sim.start_state(seed).unwrap().obs().to_vec();
        // Euler rows: x, y, z, roll, pitch, yaw per object.
        let (x, y, yaw) = (o[0], o[1], o[5]);
        assert!((0.3..0.5).contains(&x) && (0.2..0.4).contains(&y) && o[2] == 0.05, "seed {seed}: {o:?}");
        assert!((0.2 - 1e-5..0.6 + 1e-5).contains(&yaw), "seed {seed}: yaw {yaw}");
        assert!((o[6] - 0.6).abs() < 1e-6 && (o[7] + 0.3).abs() < 1e-6 && (o[11] - 0.5).abs() < 1e-5, "seed {seed}: {o:?}");
        xs.push(x);
    }
    assert!(xs.iter().any(|&x| x < 0.4) && xs.iter().any(|&x| x > 0.4), "the region is sampled, not one point: {xs:?}");
}

#[test]
fn combined_goals_keep_the_goal_vector_contract() {
    use curio::GoalConditioned;
    let goals = [
        "{ all-of = [{ type = \"beyond\", object = \"a\", distance = 0.7 }, { type = \"below\", object = \"b\", height = 0.2 }] }",
        "{ any-of = [{ type = \"beyond\", object = \"a\", distance = 0.7 }, { all-of = [{ type = \"near\", objects = [\"b\"], point = [0.0, 0.5, 0.05], radius = 0.1 }] }] }",
    ];
    let pose = |x: f32, y: f32, z: f32| curio_sims::Pose::from_translation(glam::Vec3::new(x, y, z));
    for (g, goal) in goals.iter().enumerate() {
        let mut sim = sim_of(&two_cubes("", goal), Profile::Paper);
        let dim = sim.goal_dim();
        assert_eq!(dim, if g == 0 { 2 } else { 4 });
        let (mut achieved, mut desired) = (vec![0.0; dim], vec![0.0; dim]);
        sim.desired_goal(&mut desired);
        assert!(sim.goal_met(&desired, &desired));
        let mut seen = [false; 2];
        for (ax, bz, by) in [(0.5, 0.05, 0.5), (0.9, 0.05, 0.5), (0.9, 0.4, 0.0), (0.5, 0.4, 0.0), (0.9, 0.05, -0.5), (0.5, 0.05, 0.45)] {
            let s = sim.state_from_poses(&[pose(ax, 0.0, 0.05), pose(0.0, by, bz)]).unwrap();
            sim.achieved_goal(&s, &mut achieved);
            let goal_holds = sim.is_goal(&s);
            seen[usize::from(goal_holds)] = true;
            assert_eq!(sim.goal_met(&achieved, &desired), goal_holds, "goal {g}, a at {ax}, b at {by}, {bz}: {achieved:?}");
            assert!(sim.goal_met(&achieved, &achieved), "a relabelled goal is met by the state that reached it");
        }
        assert_eq!(seen, [true, true], "goal {g}: both verdicts are exercised");
    }
}

/// `tests/data/scenes/moved-base.toml` without its `base` line: the same file with the arm at the
/// origin.
fn base_at_origin(text: &str) -> String {
    let moved = "base = { at = [0.0, 1.5, 0.0], yaw = 1.5707964 }\n";
    assert!(text.contains(moved));
    text.replace(moved, "")
}

#[test]
fn an_arm_on_a_moved_base_stacks_the_cubes_beside_it_and_one_at_the_origin_cannot() {
    let (text, path) = scene("moved-base.toml");
    let spec = load_scene(&text, &path, &TaskOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let arm = spec.robot.build_arm().unwrap();
    assert_eq!(check_reach(&text, &path, &spec, &arm), Ok(vec![]), "every region is within the moved arm's reach");
    let mut sim = curio_rapier::run::build_spec_with_arm(spec, None).unwrap();
    let start = sim.start_state(3).unwrap();
    let w = sim.task().row_len();
    let (x, y) = (start.obs()[w], start.obs()[w + 1]);
    assert!((x - 0.0).hypot(y - 1.5) > 0.4 && y > 1.5, "red starts on its annulus about the base: {:?}", start.obs());
    // Green onto red, planned by the moved arm (IK, motions, collision checks all where it stands).
    let end = run(&mut sim, &start, &[pp(0, x, y, 0.16, 0.0)]);
    assert!(sim.is_goal(&end), "{:?}", end.obs());

    // With the base at the origin the file is refused before planning, and the arm could not
    // make that PickPlace anyway: green starts 2 m away.
    let origin = base_at_origin(&text);
    let spec0 = load_scene(&origin, &path, &TaskOptions::default()).unwrap();
    let e = check_reach(&origin, &path, &spec0, &spec0.robot.build_arm().unwrap()).unwrap_err();
    assert_eq!((e.key.as_str(), e.line), ("start.objects.green.region", 15), "{e}");
    let mut sim0 = curio_rapier::run::build_spec_with_arm(spec0, None).unwrap();
    let start0 = sim0.start_state(3).unwrap();
    let (x0, y0) = (start0.obs()[w], start0.obs()[w + 1]);
    assert!(matches!(sim0.expand(&start0, &pp(0, x0, y0, 0.16, 0.0), 0), Outcome::Infeasible(_)));
}

#[test]
fn the_beyond_goal_measures_from_the_moved_base() {
    let goal = "{ type = \"beyond\", object = \"a\", distance = 0.8 }";
    let text = two_cubes("", goal).replacen("\n[[bodies]]", "\n[robot]\nbase = { at = [1.0, 1.0, 0.0] }\n\n[[bodies]]", 1);
    let mut sim = sim_of(&text, Profile::Paper);
    let pose = |x: f32, y: f32| curio_sims::Pose::from_translation(glam::Vec3::new(x, y, 0.05));
    // 0.9 m from the base but 0.1 m from the origin, and the other way round.
    let far = sim.state_from_poses(&[pose(0.1, 0.0), pose(1.0, 1.5)]).unwrap();
    assert!(sim.is_goal(&far));
    let near = sim.state_from_poses(&[pose(1.5, 1.2), pose(1.0, 1.5)]).unwrap();
    assert!(!sim.is_goal(&near));
}
