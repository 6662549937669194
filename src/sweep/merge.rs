//! `curio sweep merge`: the logs of a sharded sweep (or of sweeps run on several machines) joined
//! into one trial log with its summary, as if one process had run the whole grid.

use super::algos::ALGOS;
use super::log::{Trial, TrialKey, read_finished, to_lines};
use super::summary::{summarise, write_summary};
use crate::CliError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `curio sweep merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The trial logs to join (e.g. one per shard).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged log, replaced atomically (it may be one of the inputs); the summary is written
    /// beside it.
    #[arg(long)]
    pub out: PathBuf,
}

/// Joins logs: a trial (task, configuration, seed, budget) that appears more than once is kept
/// once if every copy agrees on solved, samples, nodes and plan length, and is an error naming
/// it otherwise (the same trial is deterministic, so a disagreement means different builds or a
/// damaged log). The result is sorted by trial key.
pub fn merge_trials(logs: impl IntoIterator<Item = Vec<Trial>>) -> Result<Vec<Trial>, CliError> {
    let mut all: BTreeMap<TrialKey, Trial> = BTreeMap::new();
    for t in logs.into_iter().flatten() {
        match all.get(&t.key()) {
            None => {
                all.insert(t.key(), t);
            }
            Some(had) => {
                let outcome = |t: &Trial| (t.solved, t.samples, t.nodes, t.plan_len);
                if outcome(had) != outcome(&t) {
                    return Err(CliError::Input(format!(
                        "trial {} appears twice with different results (solved {}, samples {}, nodes {}, plan length {} against {}, {}, {}, {})",
                        t.describe(),
                        had.solved,
                        had.samples,
                        had.nodes,
                        had.plan_len,
                        t.solved,
                        t.samples,
                        t.nodes,
                        t.plan_len
                    )));
                }
            }
        }
    }
    Ok(all.into_values().collect())
}

/// The tasks of `trials` in name order and their configurations in `--algos`' documented order
/// (names this build does not know last, by name): the summary's rows.
pub fn rows_of(trials: &[Trial]) -> (Vec<String>, Vec<String>) {
    let tasks: BTreeSet<&str> = trials.iter().map(|t| t.task.as_str()).collect();
    let names: BTreeSet<&str> = trials.iter().map(|t| t.algo.as_str()).collect();
    let mut algos: Vec<String> = ALGOS.iter().filter(|a| names.contains(a.name)).map(|a| a.name.to_string()).collect();
    algos.extend(names.iter().filter(|n| !ALGOS.iter().any(|a| a.name == **n)).map(|n| n.to_string()));
    (tasks.into_iter().map(String::from).collect(), algos)
}

/// Runs `curio sweep merge`.
pub fn merge(args: &MergeArgs) -> Result<ExitCode, CliError> {
    let logs = args.inputs.iter().map(|p| read_finished(p)).collect::<Result<Vec<_>, _>>()?;
    let read: usize = logs.iter().map(Vec::len).sum();
    let trials = merge_trials(logs)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| CliError::Input(format!("cannot create '{}': {e}", dir.display())))?;
    }
    crate::atomic::write_atomic(&args.out, to_lines(&trials).as_bytes())?;
    eprintln!(
        "sweep merge: {read} lines from {} logs, {} trials ({} duplicates) -> {}",
        args.inputs.len(),
        trials.len(),
        read - trials.len(),
        args.out.display()
    );
    let (tasks, algos) = rows_of(&trials);
    let algos: Vec<&str> = algos.iter().map(String::as_str).collect();
    let refs: Vec<&Trial> = trials.iter().collect();
    write_summary(&args.out, &summarise(&refs, &tasks, &algos))?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(task: &str, algo: &str, seed: u64, samples: u64) -> Trial {
        Trial {
            task: task.into(),
            algo: algo.into(),
            seed,
            solved: true,
            status: "solved".into(),
            samples,
            feasible_samples: samples,
            infeasible: BTreeMap::new(),
            nodes: 7,
            wall_s: 0.5,
            plan_len: 3,
            max_samples: 1000,
            config: serde_json::Value::Null,
        }
    }

    #[test]
    fn agreeing_duplicates_merge_and_the_result_is_sorted() {
        let a = vec![trial("blocks-3", "csp", 2, 10), trial("blocks-3", "csp", 0, 30)];
        let mut again = trial("blocks-3", "csp", 2, 10);
        again.wall_s = 9.0;
        let b = vec![again, trial("blocks-3", "csp-none", 1, 20)];
        let merged = merge_trials([a, b]).unwrap();
        let keys: Vec<(String, u64)> = merged.iter().map(|t| (t.algo.clone(), t.seed)).collect();
        assert_eq!(keys, [("csp".into(), 0), ("csp".into(), 2), ("csp-none".into(), 1)]);
        assert_eq!(merged[1].wall_s, 0.5, "the first copy is kept");
        let other_budget = Trial { max_samples: 2000, samples: 99, ..trial("blocks-3", "csp", 2, 10) };
        assert_eq!(merge_trials([merged, vec![other_budget]]).unwrap().len(), 4, "another budget is another trial");
    }

    #[test]
    fn disagreeing_duplicates_are_an_error_naming_the_trial() {
        let changes: [fn(&mut Trial); 4] = [
            |t: &mut Trial| t.samples += 1,
            |t: &mut Trial| t.nodes += 1,
            |t: &mut Trial| t.plan_len += 1,
            |t: &mut Trial| t.solved = false,
        ];
        for change in changes {
            let mut b = trial("blocks-3", "csp", 4, 10);
            change(&mut b);
            let e = merge_trials([vec![trial("blocks-3", "csp", 4, 10)], vec![b]]).unwrap_err();
            let CliError::Input(msg) = e;
            assert!(msg.contains("blocks-3 csp seed 4 (budget 1000)"), "{msg}");
        }
    }

    #[test]
    fn rows_follow_the_documented_configuration_order() {
        let t = [trial("b", "reference", 0, 1), trial("a", "zzz", 0, 1), trial("b", "csp", 0, 1)];
        let (tasks, algos) = rows_of(&t);
        assert_eq!(tasks, ["a", "b"]);
        assert_eq!(algos, ["csp", "reference", "zzz"]);
    }
}
