//! Hostile input through the `curio` binary itself, a handful of runs (the many-case properties
//! run in-process in src/fuzz_props.rs): a corrupted run folder, trial log or flag value is one
//! `error:` line with exit status 2, and every file the command was handed is byte for byte as
//! it was — `curio replay` and `curio render` on a corrupted run folder, a sweep resuming on a
//! corrupted log, `curio report` on one.

mod common;
#[path = "../kernel/tests/mangle/mod.rs"]
mod mangle;

use common::{curio, one_error_line, tmp_in};
use mangle::snapshot;
use std::path::Path;

fn tmp(name: &str) -> common::Tmp {
    tmp_in("curio-fuzz-", name)
}

/// Runs `curio args`, which must fail with exit status 2 and one error line, leaving `dir` as
/// it was; returns the error line.
fn refused_unchanged(args: &[&str], dir: &Path) -> String {
    let before = snapshot(dir);
    let o = curio(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let line = one_error_line(&o);
    assert_eq!(snapshot(dir), before, "{args:?} changed {}", dir.display());
    line
}

#[test]
fn corrupted_run_folders_are_refused_and_left_as_they_were() {
    let root = tmp("runs");
    let run = root.join("good");
    let o = curio(&["plan", "blocks-3", "--seed", "3", "--max-samples", "20000", "--out", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(run.join("run.json")).unwrap();
    let tree = std::fs::read_to_string(run.join("tree.json")).unwrap();
    let plan_at = text.find("\"plan\"").unwrap();
    let corruptions: Vec<(&str, String)> = vec![
        ("truncated", text[..text.len() / 2].to_string()),
        ("empty", String::new()),
        ("binary", "\u{0}\u{1}\u{2}".into()),
        ("nan-seed", text.replacen("\"seed\": 3", "\"seed\": NaN", 1)),
        ("huge-seed", text.replacen("\"seed\": 3", "\"seed\": 1e400", 1)),
        ("negative-samples", text.replacen("\"samples\":", "\"samples\": -1, \"x\":", 1)),
        ("flipped-raw-action", format!("{}{}", &text[..plan_at], text[plan_at..].replacen("0.", "7.", 1))),
        ("no-plan-key", text.replacen("\"plan\"", "\"plan_gone\"", 1)),
    ];
    for (name, body) in &corruptions {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("run.json"), body).unwrap();
        std::fs::write(dir.join("tree.json"), &tree).unwrap();
        let d = dir.to_str().unwrap();
        let line = refused_unchanged(&["replay", d], &dir);
        assert!(line.contains("run.json"), "{name}: {line}");
        refused_unchanged(&["render", d, "--tree"], &dir);
    }
}

#[test]
fn a_sweep_resuming_on_a_corrupted_log_refuses_it_and_leaves_it_as_it_was() {
    let dir = tmp("sweep");
    std::fs::create_dir_all(&*dir).unwrap();
    let good = include_str!("data/sweep-small.jsonl");
    let lines: Vec<&str> = good.lines().collect();
    let corruptions = [
        ("middle", format!("{}\nnot a trial\n{}\n", lines[0], lines[1..].join("\n"))),
        ("no-newline-at-all", "my notes without a line break".to_string()),
        ("number-swapped", good.replacen("\"samples\":549", "\"samples\":-1", 1)),
        ("garbage-tail", format!("{good}garbage without a newline")),
    ];
    for (name, body) in &corruptions {
        let log = dir.join(format!("{name}.jsonl"));
        std::fs::write(&log, body).unwrap();
        let args =
            ["sweep", "--tasks", "blocks-3", "--algos", "csp", "--seeds", "1", "--max-samples", "50", "--out", log.to_str().unwrap()];
        let line = refused_unchanged(&args, &dir);
        assert!(line.contains("line"), "{name}: {line}");
        // `curio report` refuses it too, creating nothing.
        let out = dir.join("report");
        refused_unchanged(&["report", log.to_str().unwrap(), "--out", out.to_str().unwrap()], &dir);
        assert!(!out.exists());
    }
}

#[test]
fn hostile_flag_values_are_one_line_errors_that_create_nothing() {
    let dir = tmp("flags");
    std::fs::create_dir_all(&*dir).unwrap();
    let out = dir.join("run");
    let log = dir.join("log.jsonl");
    let (o, l) = (out.to_str().unwrap(), log.to_str().unwrap());
    for args in [
        vec!["plan", "blocks-3", "--max-seconds", "1e400", "--out", o],
        vec!["plan", "blocks-3", "--max-seconds", "NaN", "--out", o],
        vec!["plan", "blocks-3", "--max-samples", "18446744073709551616", "--out", o],
        vec!["plan", "blocks-3", "--max-memory", "17179869184T", "--out", o],
        vec!["plan", "blocks-3", "--batch-size", "-1", "--out", o],
        vec!["plan", "blocks-3", "--alpha", "inf", "--algo", "ppo-rnd", "--out", o],
        vec!["sweep", "--tasks", "blocks-3", "--seeds", "0..18446744073709551615", "--out", l],
        vec!["sweep", "--tasks", "blocks-3", "--shard", "3/0", "--out", l],
        vec!["render", o, "--size", "99999x1"],
        vec!["render", o, "--eye", "NaN,0,0", "--target", "0,0,0"],
        vec!["render", o, "--fov", "1e400"],
    ] {
        refused_unchanged(&args, &dir);
        assert!(!out.exists() && !log.exists(), "{args:?} created a file");
    }
}
