//! `curio sweep --save-nets` and `--transfer-from` end to end: a run set saved by one sweep feeds
//! the paper's four transfer conditions of another, each target seed paired with one source run,
//! and every way to ask for a transfer that cannot happen is refused before a trial runs.

mod common;

use common::curio;
use serde_json::Value;
use std::path::Path;
use std::process::Output;

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-transfer-", name)
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The one error line of a refused command, which exits 2.
fn one_error_line(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    common::one_error_line(o)
}

fn trials(log: &Path) -> Vec<Value> {
    std::fs::read_to_string(log).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn sweep(seeds: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep", "--tasks", "blocks-3", "--algos", "csp", "--seeds", seeds, "--max-samples", "6000", "--jobs", "1"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    curio(&args)
}

#[test]
fn a_saved_run_set_feeds_every_transfer_condition_seed_by_seed() {
    let dir = tmp("conditions");
    let set = dir.join("set");
    ok(&sweep("0..2", &dir.join("source.jsonl"), &["--save-nets", set.to_str().unwrap()]));
    for s in 0..3 {
        for f in ["curiosity.safetensors", "policy.safetensors"] {
            assert!(set.join(format!("blocks-3/csp/seed-{s}/{f}")).is_file(), "seed {s} {f}");
        }
    }

    let log = dir.join("target.jsonl");
    ok(&sweep("10..12", &log, &["--transfer-from", set.to_str().unwrap(), "--transfer", "none,curiosity,policy,full"]));
    let got = trials(&log);
    assert_eq!(got.len(), 12);
    let column = |name: &str| -> Vec<&Value> { got.iter().filter(|t| t["algo"] == name).collect() };
    for (name, parts) in [("csp+curiosity", "curiosity"), ("csp+policy", "policy"), ("csp+full", "full")] {
        let mut col = column(name);
        assert_eq!(col.len(), 3, "{name}");
        col.sort_by_key(|t| t["seed"].as_u64());
        for (k, t) in col.iter().enumerate() {
            let loaded = &t["config"]["loaded_nets"];
            assert_eq!(loaded["parts"], parts, "{name}");
            let from = loaded["from"].as_str().unwrap();
            assert!(from.ends_with(&format!("blocks-3/csp/seed-{k}")), "target seed {} must start from source seed {k}: {from}", t["seed"]);
        }
    }

    // The `none` column is the ordinary sweep's trials, name and all.
    let none = column("csp");
    assert!(none.iter().all(|t| t["config"]["loaded_nets"].is_null()));
    let plain = dir.join("plain.jsonl");
    ok(&sweep("10..12", &plain, &[]));
    let samples = |ts: &[&Value]| -> Vec<(u64, u64)> {
        let mut v: Vec<_> = ts.iter().map(|t| (t["seed"].as_u64().unwrap(), t["samples"].as_u64().unwrap())).collect();
        v.sort();
        v
    };
    assert_eq!(samples(&none), samples(&trials(&plain).iter().collect::<Vec<_>>()));
    // Trained networks change the search.
    assert_ne!(samples(&none), samples(&column("csp+full")));
}

#[test]
fn transfers_that_cannot_happen_are_refused_before_any_trial() {
    let dir = tmp("refused");
    let set = dir.join("set");
    ok(&sweep("0..1", &dir.join("source.jsonl"), &["--save-nets", set.to_str().unwrap()]));
    let set = set.to_str().unwrap();
    let log = dir.join("target.jsonl");

    let e = one_error_line(&sweep("10..12", &log, &["--transfer-from", set]));
    assert!(e.contains("has 2 runs") && e.contains("needs 3"), "{e}");
    let e = one_error_line(&sweep("10..11", &log, &["--transfer-from", set, "--transfer-task", "five-stack"]));
    assert!(e.contains("no task 'five-stack'"), "{e}");
    let noac = ["sweep", "--tasks", "blocks-3", "--algos", "csp-noac", "--seeds", "2", "--max-samples", "100"];
    let mut args = noac.to_vec();
    args.extend_from_slice(&["--transfer-from", set, "--transfer", "policy", "--out", log.to_str().unwrap()]);
    assert!(one_error_line(&curio(&args)).contains("random policy"));
    let e = one_error_line(&sweep("0..1", &log, &["--transfer-from", dir.join("missing").to_str().unwrap()]));
    assert!(e.contains("cannot read the run set"), "{e}");
    assert!(!log.exists(), "a refused sweep leaves no log behind");

    let o = curio(&["plan", "blocks-3", "--transfer", "policy", "--max-samples", "10"]);
    assert_eq!(o.status.code(), Some(2), "--transfer needs --load-nets");
}
