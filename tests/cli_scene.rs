//! `curio plan --scene`, `curio scene check`/`show` end to end: a user's scene file plans, its run
//! replays from run.json alone, and a bad file is one located error line with exit 2.

mod common;

use common::curio;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A fresh, existing folder called `name`, removed when the test ends.
fn tmp(name: &str) -> common::Tmp {
    let d = common::tmp_in("curio-cli-scene-", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes").join(name)
}

/// `curio plan --scene SCENE` teleporting on one thread with seed 2 and 3,000 samples (the
/// mixed tower's measured run) into `out`, which must succeed.
fn plan_mixed_tower(scene: &Path, out: &Path) {
    let o = curio(&[
        "plan",
        "--scene",
        scene.to_str().unwrap(),
        "--seed",
        "2",
        "--no-arm",
        "--threads",
        "1",
        "--max-samples",
        "3000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

/// The one error line of a refused command, which exits 2.
fn one_error_line(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    common::one_error_line(o)
}

#[test]
fn a_scene_file_with_mixed_blocks_plans_and_replays_without_the_file() {
    let dir = tmp("mixed");
    let scene = dir.join("mixed-tower.toml");
    std::fs::copy(data("mixed-tower.toml"), &scene).unwrap();
    let out = dir.join("run");
    // Measured (teleporting, one thread): seeds 0, 1, 2 solve after 2,427, 889 and 1,027 samples.
    plan_mixed_tower(&scene, &out);
    let run = common::run_json(&out);
    assert_eq!(run["task"], "mixed-tower");
    assert_eq!(run["samples"], 1027, "the measured run");
    assert_eq!(run["scene"]["text"].as_str(), Some(std::fs::read_to_string(&scene).unwrap().as_str()));
    std::fs::remove_file(&scene).unwrap();
    let r = curio(&["replay", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
}

#[test]
fn scene_check_prints_dimensions_and_show_prints_the_builtin_file() {
    let o = curio(&["scene", "check", data("push-away-wedge.toml").to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("task 'push-away-wedge'") && text.contains("paper     state   27  action   7"), "{text}");
    let o = curio(&["scene", "show", "three-stack"]);
    assert!(o.status.success());
    let shipped = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sims/tasks/three-stack.toml")).unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout), shipped);
    assert!(one_error_line(&curio(&["scene", "show", "nope"])).contains("three-stack"));
}

#[test]
fn a_bad_scene_file_is_one_line_naming_file_line_and_key() {
    let dir = tmp("bad");
    let good = std::fs::read_to_string(data("mixed-tower.toml")).unwrap();
    let cases = [
        (good.replace("mass = 0.3", "mass = -0.3"), ":26:8: `bodies.big.mass`"),
        (good.replace("mass = 0.3", "mass = 0.3\ncolor = \"red\""), "unknown field `color`"),
        (good.replace("mass = 0.3", "mass = 0.3\ncolour = \"red\""), ":27:10: `bodies.big.colour`: a colour string is"),
        (
            good.replace("objects = [\"big\", \"small_a\", \"small_b\"]", "objects = [\"big\", \"small_a\", \"tiny\"]"),
            "no body is named 'tiny'",
        ),
        (good.replace("count = 3", "count = \"three\""), ":9:34: `goal`: invalid type"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        for args in [vec!["scene", "check", path.to_str().unwrap()], vec!["plan", "--scene", path.to_str().unwrap()]] {
            let line = one_error_line(&curio(&args));
            assert!(line.contains(path.to_str().unwrap()) && line.contains(want), "{line} lacks {want}");
        }
    }
    one_error_line(&curio(&["plan", "--scene", dir.join("missing.toml").to_str().unwrap()]));
    one_error_line(&curio(&["plan"]));
}

/// The mixed-tower scene with `start` added to its `[start]` table, `goal` as its goal and
/// `placement` (a `[placement]` table, or nothing) before its bodies.
fn mixed_tower_with(start: &str, goal: &str, placement: &str) -> String {
    let good = std::fs::read_to_string(data("mixed-tower.toml")).unwrap();
    let text = good.replace("goal = { type = \"tower\", count = 3, hold = 2.0 }", &format!("goal = {goal}"));
    let text = text.replace("z = [0.07, 0.03, 0.03]\n", &format!("z = [0.07, 0.03, 0.03]\n{start}"));
    text.replace("\n[robot]", &format!("{placement}\n[robot]"))
}

#[test]
fn per_object_starts_and_an_all_of_goal_plan_and_the_start_honours_them() {
    let dir = tmp("starts");
    let start = "\n[start.objects.big]\npose = { at = [0.5, 0.0, 0.07] }\n\n\
                 [start.objects.small_a]\nregion = { min = [-0.6, 0.3], max = [-0.4, 0.5] }\nyaw = [0.0, 1.0]\n\n\
                 [start.objects.small_b]\nregion = { radius = [0.5, 0.6], bearing = [-1.5, -1.0] }\n";
    let goal =
        "{ all-of = [{ type = \"beyond\", object = \"small_a\", distance = 0.8 }, { type = \"below\", object = \"big\", height = 0.1 }] }";
    let scene = dir.join("starts.toml");
    std::fs::write(&scene, mixed_tower_with(start, goal, "")).unwrap();
    let check = curio(&["scene", "check", scene.to_str().unwrap()]);
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    let out = dir.join("run");
    let o = curio(&[
        "plan",
        "--scene",
        scene.to_str().unwrap(),
        "--seed",
        "1",
        "--no-arm",
        "--curiosity",
        "none",
        "--policy",
        "random",
        "--threads",
        "1",
        "--max-samples",
        "300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success() || o.status.code() == Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let run = common::run_json(&out);
    let s: Vec<f64> = run["start_state"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    // The paper profile settles the start and encodes no orientation for cubes: x, y, z per object.
    assert_eq!(s.len(), 9, "{s:?}");
    let near = |a: f64, b: f64| (a - b).abs() < 0.01;
    assert!(near(s[0], 0.5) && near(s[1], 0.0) && near(s[2], 0.07), "big at its fixed pose: {s:?}");
    assert!((-0.61..-0.39).contains(&s[3]) && (0.29..0.51).contains(&s[4]), "small_a in its box: {s:?}");
    let (r, bearing) = (s[6].hypot(s[7]), s[7].atan2(s[6]));
    assert!((0.49..0.61).contains(&r) && (-1.51..-0.99).contains(&bearing), "small_b on its annulus: {s:?}");
    // Planned far enough to meet the goal when solved; the goal is both parts.
    if run["solved"] == true {
        let last = run["plan"].as_array().unwrap().last().unwrap();
        let state: Vec<f64> = last["state"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!(state[3].hypot(state[4]) >= 0.8 && state[2] < 0.1, "{state:?}");
    }
}

#[test]
fn a_placement_region_the_arm_cannot_reach_is_one_error_line_before_planning() {
    let dir = tmp("reach");
    let far = mixed_tower_with(
        "",
        "{ type = \"tower\", count = 3, hold = 2.0 }",
        "\n[placement]\nradius = [2.0, 2.5]\nheight = [0.1, 0.8]\nz_clip = 1.0\n",
    );
    let path = dir.join("far.toml");
    std::fs::write(&path, &far).unwrap();
    let line_no = far.lines().position(|l| l.starts_with("radius = [2.0")).unwrap() + 1;
    let want = format!("{}:{line_no}:10: `placement.radius`: the arm reaches at most", path.display());
    for args in [vec!["scene", "check", path.to_str().unwrap()], vec!["plan", "--scene", path.to_str().unwrap(), "--max-samples", "10"]] {
        let line = one_error_line(&curio(&args));
        assert!(line.contains(&want), "{line} lacks {want}");
    }
    // Without the arm nothing needs reaching.
    let o =
        curio(&["plan", "--scene", path.to_str().unwrap(), "--no-arm", "--max-samples", "5", "--out", dir.join("run").to_str().unwrap()]);
    assert!(o.status.code() != Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    // Partly out of reach: a warning, then planning.
    let part = far.replace("radius = [2.0, 2.5]", "radius = [0.5, 1.8]");
    std::fs::write(&path, &part).unwrap();
    let o = curio(&["scene", "check", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("warning: ") && err.contains("`placement.radius`") && err.contains("extends to"), "{err}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("reaches part of the placement region"));
}

#[test]
fn a_scene_naming_a_urdf_arm_records_its_text_for_replay() {
    let dir = tmp("urdf");
    // The iiwa 14 as a URDF file: `curio plan --robot` reads the same format.
    let xml = curio_sims::arm::Chain::iiwa14(1.2).unwrap().to_urdf("iiwa_copy");
    std::fs::write(dir.join("arm.urdf"), &xml).unwrap();
    let text = mixed_tower_with("", "{ type = \"tower\", count = 3, hold = 2.0 }", "")
        .replace("arm = \"iiwa14\"\nscale = 1.2", "urdf = \"arm.urdf\"\nhome = [0.0, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0]");
    let scene = dir.join("urdf.toml");
    std::fs::write(&scene, &text).unwrap();
    let o = curio(&["scene", "check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("urdf 'arm.urdf', 7 joints"), "{}", String::from_utf8_lossy(&o.stdout));
    let out = dir.join("run");
    let o = curio(&[
        "plan",
        "--scene",
        scene.to_str().unwrap(),
        "--seed",
        "0",
        "--max-samples",
        "4",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success() || o.status.code() == Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let run = common::run_json(&out);
    assert_eq!(run["arm"], true);
    assert_eq!(run["scene"]["urdf"].as_str(), Some(xml.as_str()));
    // A missing URDF is one line naming the scene file's line and key.
    std::fs::remove_file(dir.join("arm.urdf")).unwrap();
    let line = one_error_line(&curio(&["scene", "check", scene.to_str().unwrap()]));
    assert!(line.contains("`robot.urdf`: cannot read"), "{line}");
}

#[test]
fn an_arm_on_a_moved_base_plans_its_scene_and_the_same_scene_at_the_origin_is_refused() {
    let dir = tmp("moved");
    let scene = dir.join("moved-base.toml");
    std::fs::copy(data("moved-base.toml"), &scene).unwrap();
    let o = curio(&["scene", "check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("base at [0, 1.5, 0] yaw 1.5707964"), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(o.stderr.is_empty(), "no region is out of reach: {}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("run");
    let o = curio(&[
        "plan",
        "--scene",
        scene.to_str().unwrap(),
        "--seed",
        "0",
        "--threads",
        "1",
        "--max-samples",
        "2000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let run = common::run_json(&out);
    assert_eq!((run["arm"].as_bool(), run["solved"].as_bool()), (Some(true), Some(true)));
    // Measured (with the arm, one thread): seeds 0, 1, 2 solve after 24, 250 and 20 samples.
    assert_eq!(run["samples"], 24, "the measured run");
    let r = curio(&["replay", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    // The base left at the origin: green's start box is out of the arm's reach.
    let text = std::fs::read_to_string(&scene).unwrap().replace("base = { at = [0.0, 1.5, 0.0], yaw = 1.5707964 }\n", "");
    let origin = dir.join("origin.toml");
    std::fs::write(&origin, text).unwrap();
    let want = format!("{}:15:10: `start.objects.green.region`: the arm reaches at most", origin.display());
    for args in [vec!["scene", "check", origin.to_str().unwrap()], vec!["plan", "--scene", origin.to_str().unwrap(), "--max-samples", "10"]]
    {
        let line = one_error_line(&curio(&args));
        assert!(line.contains(&want) && line.contains("never be picked"), "{line} lacks {want}");
    }
}

#[test]
fn a_mesh_is_recorded_in_the_run_and_replays_after_the_file_is_gone_or_changed() {
    let dir = tmp("mesh");
    std::fs::copy(data("wedge.obj"), dir.join("ramp.obj")).unwrap();
    // The mixed tower with a fixed wedge well away from the blocks, its hull read from ramp.obj.
    let ramp = "\n[[bodies]]\nname = \"ramp\"\nfixed = true\npose = { at = [2.0, 2.0, 0.0] }\nshape = { mesh = \"ramp.obj\" }\n";
    let text = format!("{}{ramp}", std::fs::read_to_string(data("mixed-tower.toml")).unwrap());
    let scene = dir.join("ramp.toml");
    std::fs::write(&scene, &text).unwrap();
    let out = dir.join("run");
    plan_mixed_tower(&scene, &out);
    let run = common::run_json(&out);
    // A fixed body 2.8 m from the tower changes nothing about it: the 1,027 samples of the
    // mixed-tower run without it.
    assert_eq!(run["samples"], 1027);
    let mesh = &run["scene"]["meshes"]["ramp.obj"];
    assert_eq!(mesh["points"].as_array().map(Vec::len), Some(6), "{mesh}");
    assert_eq!(mesh["points"][4], serde_json::json!([-0.3, -0.1, 0.25]));
    assert_eq!(mesh["hash"].as_str().map(str::len), Some(16), "{mesh}");
    let replay = || curio(&["replay", out.to_str().unwrap()]);
    // Gone, then replaced by a different mesh: the replay uses the recorded vertices.
    std::fs::remove_file(dir.join("ramp.obj")).unwrap();
    let r = replay();
    assert!(r.status.success(), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    std::fs::write(dir.join("ramp.obj"), "v 0 0 0\nv 9 0 0\nv 0 9 0\nv 0 0 9\n").unwrap();
    assert!(replay().status.success());
    // An edited record is refused rather than replayed as another body.
    let path = out.join("run.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let mut edited: serde_json::Value = serde_json::from_str(&good).unwrap();
    edited["scene"]["meshes"]["ramp.obj"]["points"][4][2] = serde_json::json!(0.3);
    std::fs::write(&path, serde_json::to_string(&edited).unwrap()).unwrap();
    let line = one_error_line(&replay());
    assert!(line.contains("mesh 'ramp.obj' do not match their hash"), "{line}");
}
