//! The command line as a new user tries it (issue 12): every value that parses works or is one
//! `error:` line, flags that would do nothing are refused, a failed run leaves nothing behind,
//! replay trusts nothing a file could have had edited, and Ctrl-C/SIGTERM keep what was found.

mod common;

use common::{curio, one_error_line, run_json};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-cli-robust-", name)
}

/// Exit 2 with one error line containing `want`, and no output folder left behind.
fn refused(args: &[&str], out: &Path, want: &str) -> String {
    let mut all = args.to_vec();
    all.extend(["--out", out.to_str().unwrap()]);
    let o = curio(&all);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let line = one_error_line(&o);
    assert!(line.contains(want), "{args:?}: {line}");
    assert!(!out.exists(), "{args:?} left {}", out.display());
    line
}

#[test]
fn regression_max_seconds_beyond_a_duration_does_not_panic() {
    for secs in ["1e20", "1e300", "1.7976931348623157e308"] {
        let out = tmp("secs");
        let o = curio(&["plan", "blocks-3", "--max-samples", "100", "--max-seconds", secs, "--out", out.to_str().unwrap()]);
        // It panicked with exit 101: "cannot convert float seconds to Duration".
        assert!(matches!(o.status.code(), Some(0 | 1)), "{secs}: {:?} {}", o.status, String::from_utf8_lossy(&o.stderr));
        assert!(run_json(&out)["samples"].as_u64() <= Some(100));
    }
}

#[test]
fn regression_batch_size_is_bounded_by_the_budget_and_a_maximum() {
    let out = tmp("batch");
    // It allocated until the OOM killer ended it.
    refused(&["plan", "blocks-3", "--batch-size", "100000000"], &out, "--batch-size 100000000");
    refused(&["plan", "blocks-3", "--batch-size", "100000", "--max-samples", "1000000"], &out, "65536");
    refused(&["plan", "blocks-3", "--batch-size", "200", "--max-samples", "100"], &out, "--max-samples (100)");
    let o = curio(&["plan", "blocks-3", "--batch-size", "100", "--max-samples", "100", "--out", out.to_str().unwrap()]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn regression_launch_block_reference_with_the_arm_is_refused() {
    let out = tmp("launch");
    // It got 0 feasible samples of 30,000 and spent the budget silently.
    refused(&["plan", "launch-block-reference"], &out, "--no-arm");
}

#[test]
fn regression_a_sweep_with_se_on_an_analytic_task_is_refused_before_any_trial() {
    // It printed "1 trials in the grid" and created an empty log before the trial refused it.
    let log = tmp("se.jsonl");
    let o = curio(&["sweep", "--tasks", "three-stack,blocks-3", "--algos", "csp-se", "--seeds", "1", "--out", log.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let line = one_error_line(&o);
    assert!(line.contains("csp-se") && line.contains("blocks-3") && line.contains("analytic"), "{line}");
    assert!(!log.exists(), "the refused sweep created {}", log.display());
    let out = tmp("se");
    refused(&["plan", "blocks-3", "--curiosity", "se"], &out, "analytic");
}

#[test]
fn regression_flags_that_do_nothing_are_refused() {
    let out = tmp("flags");
    refused(&["plan", "blocks-3", "--robot", "arm.urdf"], &out, "analytic");
    refused(&["plan", "three-stack", "--profile", "reference", "--robot", "arm.urdf"], &out, "reference profile");
    for flag in ["--load-nets", "--save-nets"] {
        refused(&["plan", "blocks-3", "--curiosity", "none", "--policy", "random", flag, "nets"], &out, flag);
    }
}

#[test]
fn regression_a_failed_run_leaves_no_empty_output_folder() {
    let out = tmp("failed");
    let nets = tmp("no-nets");
    // The folder was created, then the load failed.
    refused(&["plan", "blocks-3", "--load-nets", nets.to_str().unwrap()], &out, "cannot load");
}

#[test]
fn regression_a_missing_argument_is_named() {
    // clap's message was cut at "the following required arguments were not provided:".
    for (cmd, arg) in [("plan", "<TASK>"), ("replay", "<DIR>")] {
        let o = curio(&[cmd]);
        assert_eq!(o.status.code(), Some(2));
        let line = one_error_line(&o);
        assert!(line.contains(arg), "{cmd}: {line}");
    }
}

#[test]
fn regression_counts_of_one_are_singular() {
    // 100 samples of blocks-3 stay below the insertion gate: the tree is its root alone.
    let out = tmp("plural");
    let o = curio(&["plan", "blocks-3", "--max-samples", "100", "--out", out.to_str().unwrap()]);
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(run_json(&out)["nodes"], 1, "{line}");
    // It said "1 nodes".
    assert!(line.contains("(1 node,"), "{line}");
    // A solved plan cut to its first step replays one macro-action (and misses the goal).
    let solved = tmp("plural-solved");
    assert!(curio(&["plan", "blocks-3", "--seed", "1", "--out", solved.to_str().unwrap()]).status.success());
    let mut run = run_json(&solved);
    run["plan"].as_array_mut().unwrap().truncate(1);
    std::fs::write(solved.join("run.json"), run.to_string()).unwrap();
    let r = curio(&["replay", solved.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    let replayed = String::from_utf8_lossy(&r.stdout);
    assert!(replayed.contains("replayed 1 macro-action;"), "{replayed}");
}

#[test]
fn regression_seeds_above_2_pow_53_are_strings_in_json_and_replay() {
    let out = tmp("big-seed");
    let seed = u64::MAX.to_string();
    let o = curio(&["plan", "blocks-3", "--seed", &seed, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    // It was a JSON number that jq and JavaScript read as 18446744073709552000.
    assert_eq!(run["seed"].as_str(), Some(seed.as_str()));
    let steps = run["plan"].as_array().unwrap();
    assert!(steps.iter().all(|s| s["seed"].is_string() || s["seed"].as_u64() <= Some(1 << 53)), "{steps:?}");
    assert!(curio(&["replay", out.to_str().unwrap()]).status.success());
    // The number form (older files) still reads.
    let mut old = run.clone();
    old["seed"] = serde_json::Value::from(u64::MAX);
    std::fs::write(out.join("run.json"), old.to_string()).unwrap();
    assert!(curio(&["replay", out.to_str().unwrap()]).status.success());
}

#[test]
fn regression_tree_flag_chooses_the_tree_files() {
    for (tree, graphml, json) in [("none", false, false), ("json", false, true), ("graphml", true, false), ("both", true, true)] {
        let out = tmp("tree");
        let o = curio(&["plan", "blocks-3", "--tree", tree, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{tree}");
        assert_eq!((out.join("tree.graphml").exists(), out.join("tree.json").exists()), (graphml, json), "--tree {tree}");
        assert!(out.join("run.json").exists());
    }
}

#[test]
fn regression_weights_from_another_task_name_the_tasks() {
    let nets = tmp("nets");
    let out = tmp("nets-run");
    let o = curio(&["plan", "blocks-3", "--seed", "2", "--save-nets", nets.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let other = tmp("nets-other");
    // It said "tensor predict_mask has shape [9], expected [12]".
    let line = refused(&["plan", "blocks-4", "--load-nets", nets.to_str().unwrap()], &other, "saved from task 'blocks-3'");
    let fits = line.split(" and fit ").nth(1).unwrap_or_default();
    assert!(line.contains("into task 'blocks-4'") && fits.contains("blocks-3") && !fits.contains("blocks-4"), "{line}");
    assert!(!line.contains("tensor"), "{line}");
    let line = refused(&["plan", "blocks-3", "--curiosity", "fd", "--load-nets", nets.to_str().unwrap()], &other, "--curiosity rnd");
    assert!(!line.contains("Some("), "{line}");
}

/// A solved run's file, edited: replay must trust neither `solved` nor `arm` nor the motions.
#[test]
fn regression_replay_refuses_edited_solved_and_arm_fields() {
    let out = tmp("edited");
    assert!(curio(&["plan", "blocks-3", "--seed", "1", "--out", out.to_str().unwrap()]).status.success());
    let good: serde_json::Value = run_json(&out);
    let replay_with = |edit: &dyn Fn(&mut serde_json::Value), want: &str| {
        let mut run = good.clone();
        edit(&mut run);
        std::fs::write(out.join("run.json"), run.to_string()).unwrap();
        let o = curio(&["replay", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{want}");
        let line = one_error_line(&o);
        assert!(line.contains(want), "{line}");
    };
    // It said "holds no plan to replay (status solved)".
    replay_with(&|r| r["solved"] = false.into(), "solved is false but status is 'solved'");
    replay_with(
        &|r| {
            r["solved"] = false.into();
            r["status"] = "budget:samples".into();
        },
        "holds no plan to replay (status budget:samples)",
    );
    replay_with(&|r| r["arm"] = true.into(), "arm is true but task 'blocks-3' is analytic");
    replay_with(&|r| r["plan"][0]["motion"] = serde_json::json!({"kind": "pick_place"}), "arm motions but arm is false");
}

/// With the arm: a deleted motion, an edited one, and a flipped `arm` flag are refused.
#[test]
fn regression_replay_rechecks_the_arms_recorded_trajectories() {
    let out = tmp("arm");
    let o = curio(&["plan", "three-stack", "--seed", "0", "--max-samples", "4000", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let good = run_json(&out);
    assert!(curio(&["replay", out.to_str().unwrap()]).status.success());
    let replay_with = |edit: &dyn Fn(&mut serde_json::Value), want: &str| {
        let mut run = good.clone();
        edit(&mut run);
        std::fs::write(out.join("run.json"), run.to_string()).unwrap();
        let o = curio(&["replay", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{want}: {}", String::from_utf8_lossy(&o.stdout));
        let line = one_error_line(&o);
        assert!(line.contains(want), "{line}");
    };
    // It replayed all three without a word.
    replay_with(
        &|r| {
            r["plan"][0].as_object_mut().unwrap().remove("motion").expect("a recorded motion");
        },
        "step 0's recorded arm motion is missing",
    );
    replay_with(&|r| r["plan"][0]["motion"]["approach"][0][0] = 0.123.into(), "differs from the one the arm plans");
    replay_with(&|r| r["arm"] = false.into(), "arm motions but arm is false");
}

/// Waits for `child` up to `limit`; kills it and fails the test past that.
fn wait(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("curio did not stop within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn signal(child: &std::process::Child, name: &str) {
    let ok = Command::new("kill").args([&format!("-{name}"), &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill -{name}");
}

#[test]
fn regression_sigint_during_plan_writes_an_aborted_run_and_exits_130() {
    let out = tmp("sigint");
    let mut child = Command::new(env!("CARGO_BIN_EXE_curio"))
        .args(["plan", "five-stack", "--seed", "0", "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Long enough to be planning (five-stack with the arm takes minutes), not a requirement:
    // a signal before the first sample must give the same folder.
    std::thread::sleep(Duration::from_secs(4));
    signal(&child, "INT");
    let status = wait(&mut child, Duration::from_secs(120));
    let o = child.wait_with_output().unwrap();
    // It exited 130 with an empty folder.
    assert_eq!(status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    assert_eq!((run["status"].as_str(), run["solved"].as_bool()), (Some("aborted"), Some(false)));
    assert!(out.join("tree.json").exists() && out.join("tree.graphml").exists());
    let nodes = run["nodes"].as_u64().unwrap();
    match &run["best"] {
        serde_json::Value::Null => assert_eq!(nodes, 1, "a tree beyond its root has a best node"),
        best => assert_eq!(best["path"].as_array().map(|p| p.len() as u64), best["depth"].as_u64()),
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains("aborted"));
}

#[test]
fn regression_sigterm_during_sweep_keeps_finished_trials_and_exits_130() {
    let log = tmp("sweep.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_curio"))
        .args(["sweep", "--tasks", "blocks-3,five-stack", "--seeds", "2", "--jobs", "1", "--out", log.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The two blocks-3 trials finish in moments; then five-stack runs for minutes.
    let started = Instant::now();
    while std::fs::read_to_string(&*log).map_or(0, |t| t.lines().count()) < 2 {
        assert!(started.elapsed() < Duration::from_secs(120), "the blocks-3 trials did not finish");
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(2));
    signal(&child, "TERM");
    let status = wait(&mut child, Duration::from_secs(120));
    assert_eq!(status.code(), Some(130));
    let text = std::fs::read_to_string(&*log).unwrap();
    let trials: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(trials.len(), 2, "the finished trials are kept, the interrupted one is not logged: {text}");
    assert!(trials.iter().all(|t| t["task"] == "blocks-3" && t["status"] != "aborted"));
    assert!(log.with_file_name("sweep.summary.md").exists());
}

/// Everything the README and docs/ link to is in the repository: a clone has no `../shared/`.
#[test]
fn readme_and_docs_link_nothing_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("README.md")];
    files.extend(
        std::fs::read_dir(root.join("docs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "md")),
    );
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for bad in ["](../", "../shared/"] {
            assert!(!text.contains(bad), "{} links outside the repository ({bad})", f.display());
        }
    }
}
