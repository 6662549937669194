//! `--max-memory` (issues 11 and 12): a run that reaches the resident-memory limit ends as
//! exhausted with its folder written, a sweep keeps its finished trials and logs none it cut
//! short, and a limit that cannot be read or parsed is one error line before anything runs.

mod common;

use common::{curio, one_error_line, run_json};

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-cli-memory-", name)
}

#[cfg(target_os = "linux")]
#[test]
fn a_run_over_its_memory_limit_stops_as_exhausted_and_writes_its_folder() {
    let out = tmp("low");
    // Any process holds more than 1 MiB resident, so the first check stops it.
    let o = curio(&["plan", "blocks-3", "--max-samples", "1000000", "--max-memory", "1M", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    assert_eq!(run["status"], "budget:memory", "{run}");
    assert!(run["samples"].as_u64().unwrap() < 1_000_000);
}

#[cfg(target_os = "linux")]
#[test]
fn a_limit_above_what_the_run_needs_changes_nothing() {
    let (a, b) = (tmp("high"), tmp("none"));
    let args = ["plan", "blocks-3", "--max-samples", "3000", "--seed", "4"];
    let with = curio(&[&args[..], &["--max-memory", "64GiB", "--out", a.to_str().unwrap()]].concat());
    let without = curio(&[&args[..], &["--out", b.to_str().unwrap()]].concat());
    assert_eq!(with.status.code(), without.status.code());
    let (ra, rb) = (run_json(&a), run_json(&b));
    for key in ["status", "samples", "solved", "plan"] {
        assert_eq!(ra[key], rb[key], "{key}");
    }
}

#[test]
fn a_size_that_does_not_parse_is_one_error_line() {
    for (value, want) in
        [("lots", "not a size"), ("0", "more than 0"), ("5X", "K, M, G or T"), ("99999999T", "too large"), ("-1G", "not a size")]
    {
        let out = tmp("bad");
        let flag = format!("--max-memory={value}");
        let o = curio(&["plan", "blocks-3", &flag, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{value}: {}", String::from_utf8_lossy(&o.stderr));
        let line = one_error_line(&o);
        assert!(line.contains("--max-memory") && line.contains(want), "{value}: {line}");
        assert!(!out.exists(), "{value} left {}", out.display());
    }
}

#[cfg(target_os = "linux")]
#[test]
fn a_sweep_at_its_memory_limit_logs_no_cut_trial_and_exits_1() {
    let dir = tmp("sweep");
    std::fs::create_dir_all(&*dir).unwrap();
    let log = dir.join("log.jsonl");
    let o = curio(&[
        "sweep",
        "--tasks",
        "blocks-3",
        "--seeds",
        "2",
        "--max-samples",
        "100000",
        "--max-memory",
        "1M",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--max-memory limit"), "{}", String::from_utf8_lossy(&o.stderr));
    let logged = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(logged.trim().is_empty(), "a trial the machine stopped is not a result: {logged}");
}
