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
    // Measured (teleporting, one thread): seeds 0, 1, 2 solve after 1,458, 3,939 and 649 samples.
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
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["task"], "mixed-tower");
    assert_eq!(run["samples"], 649, "the measured run");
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
        (good.replace("mass = 0.3", "mass = 0.3\ncolour = \"red\""), "unknown field `colour`"),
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
