//! The `curio` command line end to end: exit codes, run folders, determinism across runs and
//! thread counts, replay, and one-line errors on bad input.

mod common;

use common::{curio, one_error_line, run_json};
use std::path::Path;
use std::process::Command;

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-cli-", name)
}

#[test]
fn plan_writes_the_run_folder_and_replays() {
    let out = tmp("plan");
    let o = curio(&["plan", "blocks-3", "--seed", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    for key in ["task", "profile", "curiosity", "policy", "seed", "solved", "samples", "nodes", "wall_s", "plan"] {
        assert!(run.get(key).is_some(), "run.json lacks {key}");
    }
    assert_eq!(run["solved"], true);
    assert_eq!(run["threads"], 1, "analytic tasks default to one expansion thread");
    let plan = run["plan"].as_array().unwrap();
    assert!(plan.len() >= 2);
    assert!(plan[0]["macro_action"]["object"].is_u64(), "decoded parameters are written");
    assert!(out.join("tree.graphml").exists() && out.join("tree.json").exists());
    let graphml = std::fs::read_to_string(out.join("tree.graphml")).unwrap();
    assert!(graphml.contains("<graphml") && graphml.contains("macro_action"));
    let tree = curio::TreeData::from_json(&std::fs::read_to_string(out.join("tree.json")).unwrap()).unwrap();
    assert_eq!(tree.nodes.len() as u64, run["nodes"].as_u64().unwrap());
    let r = curio(&["replay", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stdout));
}

#[test]
fn batches_jsonl_logs_every_batch_step_and_when_the_gate_opened() {
    let out = tmp("batches");
    let o = curio(&["plan", "blocks-5", "--seed", "2", "--max-samples", "1000", "--tree", "none", "--out", out.to_str().unwrap()]);
    assert!(o.status.code().is_some_and(|c| c < 2), "{}", String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    let log = lines(&out.join("batches.jsonl"));
    assert_eq!(log.len() as u64, run["batches"].as_u64().unwrap(), "one line per batch step");
    let (mut samples, mut nodes, mut inserted) = (0, 1, 0);
    for (i, b) in log.iter().enumerate() {
        assert_eq!(b["batch"], i as u64);
        assert!(b["samples"].as_u64().unwrap() > samples, "samples grow");
        samples = b["samples"].as_u64().unwrap();
        inserted += b["inserted"].as_u64().unwrap();
        assert_eq!(b["nodes"].as_u64().unwrap(), nodes + b["inserted"].as_u64().unwrap(), "batch {i}: nodes grow by what was inserted");
        nodes = b["nodes"].as_u64().unwrap();
        if b["inserted"].as_u64().unwrap() > 0 {
            assert_eq!(b["buffered"], 0, "an insertion empties the candidate buffer");
        }
        assert!(b["mean_novelty"].is_number() && b["train_loss"].is_number());
        assert!(b["infeasible"].get("unreachable").is_some(), "every reason is named");
    }
    assert!(inserted > 0, "the gate never opened on blocks-5");
    assert_eq!(nodes, run["nodes"].as_u64().unwrap());
    assert!(samples <= run["samples"].as_u64().unwrap());
}

#[test]
fn same_seed_same_plan_and_threads_do_not_matter() {
    let runs: Vec<serde_json::Value> = [("a", "1"), ("b", "1"), ("c", "2")]
        .iter()
        .map(|(name, threads)| {
            let out = tmp(&format!("det-{name}"));
            // The default parts (RND curiosity, PPO policy) learn online: determinism covers training.
            let o = curio(&["plan", "blocks-3", "--seed", "5", "--threads", threads, "--out", out.to_str().unwrap()]);
            assert!(o.status.success());
            run_json(&out)
        })
        .collect();
    let plan = |r: &serde_json::Value| serde_json::to_string(&r["plan"]).unwrap();
    assert!(!runs[0]["plan"].as_array().unwrap().is_empty());
    assert_eq!(plan(&runs[0]), plan(&runs[1]));
    assert_eq!(plan(&runs[0]), plan(&runs[2]));
    assert_eq!(runs[0]["samples"], runs[2]["samples"]);
    let other = tmp("det-other");
    assert!(curio(&["plan", "blocks-3", "--seed", "6", "--out", other.to_str().unwrap()]).status.success());
    assert_ne!(plan(&runs[0]), plan(&run_json(&other)));
}

#[test]
fn networks_saved_by_a_run_load_into_the_same_task_and_refuse_another() {
    let nets = tmp("nets");
    let out = tmp("nets-run");
    let o = curio(&["plan", "blocks-3", "--seed", "2", "--save-nets", nets.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(nets.join("curiosity.safetensors").exists() && nets.join("policy.safetensors").exists());
    let o = curio(&["plan", "blocks-3", "--seed", "4", "--load-nets", nets.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Networks for 3 blocks do not fit a 4-block task: a clear error, exit 2.
    let o = curio(&["plan", "blocks-4", "--load-nets", nets.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("cannot load"));
}

/// Loaded weights are what the run uses: the same seed scores its nodes differently with loaded
/// networks than with fresh ones, and identically when the same file is loaded twice.
#[test]
fn loaded_networks_are_used_by_the_run() {
    let nets = tmp("nets-used");
    let trained = tmp("nets-used-train");
    let o = curio(&["plan", "blocks-3", "--seed", "2", "--save-nets", nets.to_str().unwrap(), "--out", trained.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let novelties = |args: &[&str]| {
        let out = tmp("nets-used-run");
        let mut all = vec!["plan", "blocks-3", "--seed", "5", "--out", out.to_str().unwrap()];
        all.extend_from_slice(args);
        assert!(curio(&all).status.success());
        let tree = curio::TreeData::from_json(&std::fs::read_to_string(out.join("tree.json")).unwrap()).unwrap();
        assert!(tree.nodes.len() > 1, "the tree must have scored nodes to compare");
        tree.nodes.iter().map(|n| n.novelty.to_bits()).collect::<Vec<_>>()
    };
    let fresh = novelties(&[]);
    let loaded = novelties(&["--load-nets", nets.to_str().unwrap()]);
    let again = novelties(&["--load-nets", nets.to_str().unwrap()]);
    assert_ne!(fresh, loaded, "loading changed nothing: the weights are not used");
    assert_eq!(loaded, again, "the same weights give the same run");
}

#[test]
fn exhausted_budget_exits_one() {
    let out = tmp("budget");
    let o =
        curio(&["plan", "blocks-5", "--max-samples", "300", "--curiosity", "none", "--policy", "random", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let run = run_json(&out);
    assert_eq!(run["solved"], false);
    assert_eq!(run["samples"], 300);
    assert_eq!(run["status"], "budget:samples");
}

#[test]
fn bad_input_is_one_line_and_exit_two() {
    let out = tmp("bad");
    let o = curio(&["plan", "no-such-task", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("unknown task"));
    for budget in ["0", "-5", "many"] {
        let o = curio(&["plan", "blocks-3", "--max-samples", budget, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "budget {budget}");
        one_error_line(&o);
    }
    let o = curio(&["plan", "blocks-3", "--threads", "0", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
    // A folder under a regular file cannot be created.
    let file = tmp("a-file");
    std::fs::write(&file, b"x").unwrap();
    let o = curio(&["plan", "blocks-3", "--out", file.join("sub").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("cannot write"));
    let o = curio(&["plan", "blocks-3", "--profile", "fancy", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
    for (flag, value) in [("--curiosity", "telepathy"), ("--policy", "oracle")] {
        let o = curio(&["plan", "blocks-3", flag, value, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        let line = one_error_line(&o);
        assert!(line.contains(value) && line.contains("possible values: "), "{line}");
    }
}

#[test]
fn replay_rejects_corrupt_and_mismatched_run_folders() {
    let out = tmp("replay-bad");
    assert!(curio(&["plan", "blocks-3", "--seed", "1", "--out", out.to_str().unwrap()]).status.success());
    let good = std::fs::read_to_string(out.join("run.json")).unwrap();
    std::fs::write(out.join("run.json"), &good[..good.len() / 2]).unwrap();
    let o = curio(&["replay", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
    let mut run: serde_json::Value = serde_json::from_str(&good).unwrap();
    run["seed"] = 2.into();
    std::fs::write(out.join("run.json"), run.to_string()).unwrap();
    let o = curio(&["replay", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("start state"));
    let mut run: serde_json::Value = serde_json::from_str(&good).unwrap();
    run["plan"][0]["raw_action"] = serde_json::json!([0.5]);
    std::fs::write(out.join("run.json"), run.to_string()).unwrap();
    let o = curio(&["replay", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
    let o = curio(&["replay", "/nonexistent/curio/run"]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
}

/// Regression: `curio_rapier::replay` took a *start* seed while run.json stores the *master*
/// seed, so a library user feeding it a run file's seed replayed another start state, and it
/// skipped the recorded-state check `curio replay` makes. The library's `replay_run` now reads
/// the run file itself, and it and the CLI agree on a good file and on a tampered one.
#[test]
fn regression_library_replay_reads_run_json_like_the_cli() {
    use curio::Simulator;
    use curio_rapier::run::{RunError, RunFile, replay_run, start_seed};
    let out = tmp("library-replay");
    let o = curio(&["plan", "three-stack", "--no-arm", "--seed", "4", "--max-samples", "20000", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("run.json")).unwrap();
    let run: RunFile = serde_json::from_str(&text).unwrap();
    assert_eq!(replay_run(&run), Ok(curio_rapier::run::RunReplay { steps: run.plan.len(), goal_reached: true }));
    // The trap the old API set: the master seed is not the start state's seed.
    let mut sim = curio_rapier::build("three-stack", &curio_sims::TaskOptions::default()).unwrap();
    let obs = |sim: &mut curio_rapier::RapierSim, seed| {
        let s = sim.start_state(seed).unwrap();
        let mut o = vec![0.0; sim.spec().obs_dim];
        sim.observe(&s, &mut o);
        o
    };
    assert_ne!(obs(&mut sim, run.seed), run.start_state);
    assert_eq!(obs(&mut sim, start_seed(run.seed)), run.start_state);
    // A recorded state the world does not reach: both refuse it.
    let mut tampered = run.clone();
    tampered.plan[0].state[0] += 1e-3;
    assert!(matches!(replay_run(&tampered), Err(RunError::Replay(curio::ReplayError::Diverged { step: 0 }))));
    std::fs::write(out.join("run.json"), serde_json::to_string(&tampered).unwrap()).unwrap();
    let o = curio(&["replay", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("different state"));
    let mut moved = run.clone();
    moved.seed += 1;
    assert!(matches!(replay_run(&moved), Err(RunError::StartMismatch { .. })));
}

#[test]
fn tasks_lists_dimensions() {
    let o = curio(&["tasks"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    let line = s.lines().find(|l| l.starts_with("blocks-3 ")).expect("blocks-3 listed");
    let cols: Vec<&str> = line.split_whitespace().collect();
    assert_eq!((cols[1], cols[2]), ("18", "7"));
}

/// The README's main command: 3-Stack on rapier with the arm, RND and PPO (paper defaults).
/// Seed 0 solves in 915 samples (measured); the budget leaves room without hiding a regression.
#[test]
fn three_stack_with_the_arm_solves_replays_and_ignores_threads() {
    let one = tmp("three-stack-1");
    let o = curio(&["plan", "three-stack", "--seed", "0", "--max-samples", "4000", "--threads", "1", "--out", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let run = run_json(&one);
    assert_eq!((run["solved"].as_bool(), run["arm"].as_bool(), run["profile"].as_str()), (Some(true), Some(true), Some("paper")));
    assert!(run["plan"][0]["macro_action"]["pick_place"].is_object());
    let failed: u64 = run["infeasible"].as_object().expect("infeasible counts per reason").values().filter_map(|n| n.as_u64()).sum();
    assert_eq!(
        run["feasible_samples"].as_u64().unwrap() + failed,
        run["samples"].as_u64().unwrap(),
        "every sample is feasible or has a reason"
    );
    assert!(run["infeasible"]["no_path"].as_u64() > Some(0), "the arm rejects some macro-actions: {}", run["infeasible"]);
    let motion = &run["plan"][0]["motion"];
    assert_eq!(motion["kind"], "pick_place", "the arm's joint trajectories are in the plan");
    assert_eq!(motion["approach"][0].as_array().map(|q| q.len()), Some(7));
    let r = curio(&["replay", one.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stdout));
    let two = tmp("three-stack-2");
    let o = curio(&["plan", "three-stack", "--seed", "0", "--max-samples", "4000", "--threads", "2", "--out", two.to_str().unwrap()]);
    assert!(o.status.success());
    assert_eq!(run["plan"], run_json(&two)["plan"]);
    assert_eq!(run["samples"], run_json(&two)["samples"]);
}

/// `--robot FILE` plans with a serial arm loaded from a URDF the test writes (the iiwa 14
/// preset exported as URDF); a file that is not a robot is one error line and exit 2.
#[test]
fn robot_from_a_urdf_file() {
    let urdf = tmp("arm.urdf");
    let chain = curio_sims::arm::Chain::iiwa14(1.2).unwrap();
    std::fs::write(&urdf, chain.to_urdf("test_arm")).unwrap();
    let out = tmp("robot-run");
    let o = curio(&[
        "plan",
        "two-stack",
        "--seed",
        "1",
        "--robot",
        urdf.to_str().unwrap(),
        "--max-samples",
        "20000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let run = run_json(&out);
    assert_eq!(run["arm"], true);
    assert_eq!(run["robot"].as_str(), urdf.to_str());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get().min(8));
    assert_eq!(run["threads"].as_u64(), Some(cores as u64), "physical tasks default to every core");
    assert!(run["plan"][0]["motion"]["approach"].is_array());
    assert!(curio(&["replay", out.to_str().unwrap()]).status.success());
    let bad = tmp("bad.urdf");
    std::fs::write(&bad, "<robot name=\"x\"><link name=\"a\"/><link name=\"b\"/></robot>").unwrap();
    let o = curio(&["plan", "two-stack", "--robot", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("robot"));
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn sweep_runs_the_grid_resumes_and_keeps_finished_trials() {
    let dir = tmp("sweep");
    let log = dir.join("s.jsonl");
    let args = |jobs: &str, log: &Path| {
        let log = log.to_str().unwrap().to_string();
        vec![
            "sweep",
            "--tasks",
            "blocks-3",
            "--algos",
            "csp,csp-none",
            "--seeds",
            "4..6",
            "--max-samples",
            "20000",
            "--jobs",
            jobs,
            "--out",
        ]
        .into_iter()
        .map(String::from)
        .chain([log])
        .collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| Command::new(env!("CARGO_BIN_EXE_curio")).args(&a).output().unwrap();
    let o = run(args("2", &log));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trials = lines(&log);
    assert_eq!(trials.len(), 6, "2 configurations × seeds 4, 5, 6");
    for key in ["task", "algo", "seed", "solved", "status", "samples", "nodes", "wall_s", "plan_len", "config"] {
        assert!(trials[0].get(key).is_some(), "trial lacks {key}");
    }
    let summary = std::fs::read_to_string(dir.join("s.summary.md")).unwrap();
    assert!(summary.contains("| blocks-3 | csp | ") && summary.contains("| blocks-3 | csp-none | "), "{summary}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("| blocks-3 | csp | "), "the summary is printed");

    // Trials are the same whatever runs beside them (one job against two).
    let serial = dir.join("serial.jsonl");
    assert!(run(args("1", &serial)).status.success());
    let key =
        |t: &serde_json::Value| (t["algo"].as_str().unwrap().to_string(), t["seed"].as_u64().unwrap(), t["samples"].as_u64().unwrap());
    let mut a: Vec<_> = trials.iter().map(key).collect();
    let mut b: Vec<_> = lines(&serial).iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b);

    // A rerun finds every trial done; a torn last line (a kill mid-write) is dropped and rerun.
    let o = run(args("2", &log));
    assert!(String::from_utf8_lossy(&o.stderr).contains(", 0 to run"), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&log).unwrap();
    let mut kept: Vec<&str> = text.lines().collect();
    let last = kept.pop().unwrap();
    std::fs::write(&log, format!("{}\n{}", kept.join("\n"), &last[..last.len() / 2])).unwrap();
    let o = run(args("2", &log));
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(", 1 to run"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(lines(&log).len(), 6);

    // A file that is not a trial log is refused and left as it was.
    let other = dir.join("notes.jsonl");
    std::fs::write(&other, "my notes\n").unwrap();
    let o = run(args("2", &other));
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("not a sweep trial"));
    assert_eq!(std::fs::read_to_string(&other).unwrap(), "my notes\n");

    // Unknown configurations and bad seed ranges are one-line errors.
    let o = curio(&["sweep", "--tasks", "blocks-3", "--algos", "nope", "--out", log.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("unknown configuration"));
    let o = curio(&["sweep", "--tasks", "blocks-3", "--seeds", "9..3", "--out", log.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    one_error_line(&o);
}
