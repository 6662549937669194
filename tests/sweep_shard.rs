//! `curio sweep --shard` and `curio sweep merge` end to end: three shard processes of one grid,
//! merged, hold exactly the trials of one unsharded process; shard sources (flag, Slurm,
//! Kubernetes) and their bad values; merges that must refuse and leave the output alone.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Variables that pick a shard; the tests set them explicitly, never inherit them (a test run
/// inside a Slurm array must still see an unsharded environment).
const SHARD_VARS: [&str; 5] =
    ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "JOB_COMPLETION_INDEX", "CURIO_SHARDS"];

fn curio_cmd(args: &[&str], env: &[(&str, &str)]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_curio"));
    c.args(args);
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c
}

fn curio(args: &[&str], env: &[(&str, &str)]) -> Output {
    curio_cmd(args, env).output().expect("run curio")
}

fn tmp(name: &str) -> common::Tmp {
    let t = common::tmp_in("curio-shard-", name);
    std::fs::create_dir_all(&*t).unwrap();
    t
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn one_error_line(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    let err = stderr(o);
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one error line, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{err:?}");
    lines[0].to_string()
}

/// A small grid on a fast analytic task: 2 configurations × 4 seeds, one learning (csp) and one
/// not (csp-none), at a budget where some trials may run out.
fn grid(out: &Path) -> Vec<String> {
    ["sweep", "--tasks", "blocks-3", "--algos", "csp,csp-none", "--seeds", "0..3", "--max-samples", "6000", "--jobs", "1", "--out"]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_str().unwrap().to_string()])
        .collect()
}

/// What must be equal between a sharded and an unsharded sweep: each trial's identity and outcome.
type Outcome = (String, String, u64, u64, bool, u64, u64, u64);

fn outcomes(log: &Path) -> Vec<Outcome> {
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .map(|l| {
            let t: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                t["task"].as_str().unwrap().to_string(),
                t["algo"].as_str().unwrap().to_string(),
                t["seed"].as_u64().unwrap(),
                t["max_samples"].as_u64().unwrap(),
                t["solved"].as_bool().unwrap(),
                t["samples"].as_u64().unwrap(),
                t["nodes"].as_u64().unwrap(),
                t["plan_len"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// A summary table without its wall-time column, the one column that differs between runs.
fn summary_without_wall(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| match l.trim_end_matches('|').rsplit_once('|') {
            Some((rest, _)) if l.starts_with('|') => rest.to_string(),
            _ => l.to_string(),
        })
        .collect()
}

#[test]
fn three_shards_merged_equal_one_unsharded_sweep() {
    let dir = tmp("merge");
    let whole = dir.join("whole.jsonl");
    let shards: Vec<PathBuf> = (0..3).map(|i| dir.join(format!("s.{i}.jsonl"))).collect();
    // The shards run at once as separate processes, as on a cluster; the unsharded run beside them.
    let mut children: Vec<_> = shards
        .iter()
        .enumerate()
        .map(|(i, log)| {
            let mut args = grid(log);
            args.extend(["--shard".to_string(), format!("{i}/3")]);
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            curio_cmd(&args, &[]).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap()
        })
        .collect();
    let args = grid(&whole);
    let o = curio(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep: 8 trials in the grid, 0 already in"), "{}", stderr(&o));
    let mut sizes = Vec::new();
    for (i, c) in children.drain(..).enumerate() {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "shard {i}: {}", stderr(&o));
        // Positions 0..8 modulo 3: shards 0 and 1 own 3 trials, shard 2 owns 2.
        let n = [3, 3, 2][i];
        assert!(stderr(&o).contains(&format!("sweep: shard {i}/3 runs {n} of the 8 trials in the grid")), "{}", stderr(&o));
        sizes.push(outcomes(&shards[i]).len());
    }
    assert_eq!(sizes, [3, 3, 2]);
    let all: BTreeSet<Outcome> = shards.iter().flat_map(|s| outcomes(s)).collect();
    assert_eq!(all.len(), 8, "the shards are disjoint and cover the grid");

    let merged = dir.join("all.jsonl");
    let mut args = vec!["sweep", "merge"];
    let names: Vec<String> = shards.iter().map(|s| s.to_str().unwrap().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let o = curio(&args, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let merged_trials = outcomes(&merged);
    let mut sorted = merged_trials.clone();
    sorted.sort();
    assert_eq!(merged_trials, sorted, "the merged log is sorted by trial");
    let whole_trials: BTreeSet<Outcome> = outcomes(&whole).into_iter().collect();
    assert_eq!(merged_trials.into_iter().collect::<BTreeSet<_>>(), whole_trials);
    // The merged summary is the unsharded sweep's table (same rows, same numbers but wall time).
    assert_eq!(summary_without_wall(&dir.join("all.summary.md")), summary_without_wall(&dir.join("whole.summary.md")));
    assert!(String::from_utf8_lossy(&o.stdout).contains("| blocks-3 | csp-none | "), "the summary is printed");

    // Merging a log with itself (agreeing duplicates) changes nothing; the output may be an input.
    let before = std::fs::read(&merged).unwrap();
    let o = curio(&["sweep", "merge", merged.to_str().unwrap(), shards[1].to_str().unwrap(), "--out", merged.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("11 lines from 2 logs, 8 trials (3 duplicates)"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&merged).unwrap(), before, "same input, same bytes");

    // A disagreeing duplicate is an error naming the trial, and the existing output is left alone.
    let text = std::fs::read_to_string(&shards[0]).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let mut changed = first.clone();
    changed["samples"] = serde_json::json!(first["samples"].as_u64().unwrap() + 1);
    let bad = dir.join("bad.jsonl");
    std::fs::write(&bad, format!("{changed}\n")).unwrap();
    let o = curio(&["sweep", "merge", shards[0].to_str().unwrap(), bad.to_str().unwrap(), "--out", merged.to_str().unwrap()], &[]);
    let e = one_error_line(&o);
    let name = format!("{} {} seed {} (budget 6000)", first["task"].as_str().unwrap(), first["algo"].as_str().unwrap(), first["seed"]);
    assert!(e.contains(&name), "{e}");
    assert_eq!(std::fs::read(&merged).unwrap(), before);

    // A torn input (a shard still running) and a file that is not a log are refused, unchanged.
    let torn = dir.join("torn.jsonl");
    std::fs::write(&torn, &text[..text.len() - 10]).unwrap();
    let o = curio(&["sweep", "merge", torn.to_str().unwrap(), "--out", merged.to_str().unwrap()], &[]);
    assert!(one_error_line(&o).contains("torn line"));
    assert_eq!(std::fs::read_to_string(&torn).unwrap(), text[..text.len() - 10], "an input is never repaired by a merge");
    let notes = dir.join("notes.jsonl");
    std::fs::write(&notes, "my notes\n").unwrap();
    let o = curio(&["sweep", "merge", notes.to_str().unwrap(), "--out", merged.to_str().unwrap()], &[]);
    assert!(one_error_line(&o).contains("not a sweep trial"));
    let o = curio(&["sweep", "merge", dir.join("missing.jsonl").to_str().unwrap(), "--out", merged.to_str().unwrap()], &[]);
    assert!(one_error_line(&o).contains("cannot read"));
    assert_eq!(std::fs::read(&merged).unwrap(), before);
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "no temporary files left: {left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_shard_comes_from_slurm_or_kubernetes_and_bad_values_are_one_line() {
    let dir = tmp("env");
    let log = dir.join("s.jsonl");
    let args = grid(&log);
    let base: Vec<&str> = args.iter().map(String::as_str).collect();
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        base.iter().chain(extra).copied().collect()
    }

    // Bad values stop before any trial runs: nothing is written.
    for (extra, env, says) in [
        (vec!["--shard", "3/3"], vec![], "not below the shard count"),
        (vec!["--shard", "1"], vec![], "expected I/N"),
        (vec!["--shard", "0/0"], vec![], "at least 1"),
        (vec!["--shards", "3"], vec![], "no shard index"),
        (vec![], vec![("SLURM_ARRAY_TASK_ID", "4"), ("SLURM_ARRAY_TASK_COUNT", "3")], "Slurm array"),
        (vec![], vec![("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "3")], "SLURM_ARRAY_TASK_ID"),
        (vec![], vec![("JOB_COMPLETION_INDEX", "1")], "--shards"),
        (vec!["--shards", "2"], vec![("JOB_COMPLETION_INDEX", "2")], "not below"),
        (vec![], vec![("JOB_COMPLETION_INDEX", "0"), ("CURIO_SHARDS", "many")], "CURIO_SHARDS"),
    ] {
        let o = curio(&with(&base, &extra), &env);
        let e = one_error_line(&o);
        assert!(e.contains(says), "{extra:?} {env:?}: {e}");
        assert!(!log.exists(), "{extra:?} {env:?} wrote the log");
    }

    // A Slurm array task counted from its minimum; a Kubernetes index with the count from the
    // flag or from CURIO_SHARDS. Each runs its shard of the 8 trials (the last one, 7, is 7 % 4).
    let slurm = [("SLURM_ARRAY_TASK_ID", "9"), ("SLURM_ARRAY_TASK_MIN", "7"), ("SLURM_ARRAY_TASK_COUNT", "4")];
    let o = curio(&base, &slurm);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep: shard 2/4 runs 2 of the 8 trials in the grid"), "{}", stderr(&o));
    let seeds: Vec<u64> = outcomes(&log).iter().map(|t| t.2).collect();
    assert_eq!(seeds, [2, 2], "positions 2 (csp seed 2) and 6 (csp-none seed 2)");
    let o = curio(&with(&base, &["--shards", "4"]), &[("JOB_COMPLETION_INDEX", "2")]);
    assert!(stderr(&o).contains("shard 2/4 runs 2 of the 8 trials in the grid, 2 already in"), "{}", stderr(&o));
    let o = curio(&base, &[("JOB_COMPLETION_INDEX", "3"), ("CURIO_SHARDS", "4")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("shard 3/4 runs 2 of the 8 trials in the grid, 0 already in"), "{}", stderr(&o));
    // The flag wins over the environment.
    let o = curio(&with(&base, &["--shard", "0/1"]), &slurm);
    assert!(stderr(&o).contains("shard 0/1 runs 8 of the 8 trials in the grid, 4 already in"), "{}", stderr(&o));

    // `curio sweep` without a grid or a subcommand is still a one-line error.
    one_error_line(&curio(&["sweep"], &[]));
    one_error_line(&curio(&["sweep", "merge", "--out", log.to_str().unwrap()], &[]));
    std::fs::remove_dir_all(&dir).unwrap();
}
