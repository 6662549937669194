//! `curio plan --algo` and `curio sweep` with the paper's baselines: each solves blocks-3 and
//! writes a run folder `curio replay` accepts, spends exactly `--max-samples` when it does not,
//! repeats itself from a seed, and bad flags are one-line errors.

mod common;

use common::{curio, run_json};

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-cli-baselines-", name)
}

const BASELINES: [&str; 4] = ["rrt", "ppo", "a2c", "ppo-rnd"];

// blocks-3, seed 2: samples to the goal when this test was written (deterministic runs, so the
// counts, not estimates): rrt 6,280, ppo 3,886, a2c 1,549, ppo-rnd 3,886. ppo and ppo-rnd share
// the policy's initial weights and noise stream; their actions part from the 1,024th on (the
// first update) but stay close, and here both reach the goal at the same sample. The budget is
// ~3× the worst.
const SEED: &str = "2";
const BUDGET: &str = "20000";

#[test]
fn every_baseline_solves_blocks_3_and_its_run_replays() {
    for algo in BASELINES {
        let out = tmp(&format!("solve-{algo}"));
        let o = curio(&["plan", "blocks-3", "--algo", algo, "--seed", SEED, "--max-samples", BUDGET, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{algo}: {} {}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        let run = run_json(&out);
        assert_eq!(run["algo"], algo);
        assert_eq!(run["solved"], true, "{algo}");
        assert_eq!(run["threads"], 1, "{algo}");
        let samples = run["samples"].as_u64().unwrap();
        assert!(samples > 0 && samples <= BUDGET.parse().unwrap(), "{algo}: {samples}");
        assert!(!run["plan"].as_array().unwrap().is_empty(), "{algo}");
        assert_eq!(out.join("tree.json").exists(), algo == "rrt", "{algo}: only RRT keeps a tree");
        if algo == "rrt" {
            let tree = curio::TreeData::from_json(&std::fs::read_to_string(out.join("tree.json")).unwrap()).unwrap();
            assert_eq!(tree.nodes.len() as u64, run["nodes"].as_u64().unwrap());
        }
        let r = curio(&["replay", out.to_str().unwrap()]);
        assert!(r.status.success(), "{algo}: {} {}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    }
}

#[test]
fn baselines_spend_exactly_the_cap_and_repeat_from_a_seed() {
    // blocks-5 needs a five-block tower: none of the baselines gets there in 777 samples.
    for algo in BASELINES {
        let plan = |name: &str| {
            let out = tmp(&format!("cap-{algo}-{name}"));
            let o = curio(&["plan", "blocks-5", "--algo", algo, "--seed", "2", "--max-samples", "777", "--out", out.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(1), "{algo}: {}", String::from_utf8_lossy(&o.stderr));
            run_json(&out)
        };
        let (a, b) = (plan("a"), plan("b"));
        assert_eq!(a["samples"], 777, "{algo}");
        assert_eq!(a["status"], "budget:samples", "{algo}");
        for key in ["samples", "feasible_samples", "infeasible", "nodes", "batches", "start_state", "config"] {
            assert_eq!(a[key], b[key], "{algo}: {key} differs between two runs of one seed");
        }
    }
    // A solved run repeats bit for bit, plan included.
    let plan = |name: &str| {
        let out = tmp(&format!("repeat-{name}"));
        assert!(
            curio(&["plan", "blocks-3", "--algo", "ppo-rnd", "--seed", SEED, "--max-samples", BUDGET, "--out", out.to_str().unwrap()])
                .status
                .success()
        );
        run_json(&out)
    };
    let (a, b) = (plan("a"), plan("b"));
    assert_eq!((&a["samples"], &a["plan"]), (&b["samples"], &b["plan"]));
}

#[test]
fn her_writes_a_run_with_exactly_the_samples_it_spent() {
    // blocks-5 is out of reach in 333 samples (six and a bit 50-step episodes, each followed by
    // 20 gradient steps); the cap is not a multiple of an episode.
    let run = |name: &str| {
        let out = tmp(&format!("her-{name}"));
        let o = curio(&["plan", "blocks-5", "--algo", "her", "--seed", "1", "--max-samples", "333", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
        run_json(&out)
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a["algo"], "her");
    assert_eq!(a["samples"], 333);
    assert_eq!(a["status"], "budget:samples");
    assert_eq!(a["config"]["her"]["relabel_k"], 4);
    assert_eq!(a["config"]["episodes"], 6);
    for key in ["samples", "feasible_samples", "infeasible", "config"] {
        assert_eq!(a[key], b[key], "{key} differs between two runs of one seed");
    }
}

#[test]
fn baseline_flags_are_checked() {
    let out = tmp("flags");
    let cases: [&[&str]; 5] = [
        &["--algo", "rrt", "--policy", "ppo"],
        &["--algo", "ppo", "--curiosity", "rnd"],
        &["--algo", "ppo-rnd", "--alpha", "1.5"],
        &["--algo", "her", "--policy", "ppo"],
        &["--algo", "her", "--save-nets", "nets"],
    ];
    for extra in cases {
        let mut args = vec!["plan", "blocks-3", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = curio(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(err.lines().filter(|l| !l.trim().is_empty()).count(), 1, "{extra:?}: {err}");
        assert!(err.starts_with("error: "), "{err}");
    }
}

#[test]
fn sweep_runs_the_baselines_by_name() {
    let dir = tmp("sweep");
    let log = dir.join("b.jsonl");
    let o = curio(&[
        "sweep",
        "--tasks",
        "blocks-3",
        "--algos",
        "rrt,ppo-rnd-0.9",
        "--seeds",
        "2",
        "--max-samples",
        "3000",
        "--jobs",
        "1",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trials: Vec<serde_json::Value> = std::fs::read_to_string(&log).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(trials.len(), 4);
    for t in &trials {
        let name = t["algo"].as_str().unwrap();
        let expected = if name == "rrt" { "rrt" } else { "ppo-rnd" };
        assert_eq!(t["config"]["algo"], expected);
        assert!(t["samples"].as_u64().unwrap() <= 3000);
        if name == "ppo-rnd-0.9" {
            assert_eq!(t["config"]["planner"]["drl"]["alpha"].as_f64().unwrap() as f32, 0.9);
        }
    }
}
