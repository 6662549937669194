//! Transfer in a sweep (the paper's §4.4): one sweep saves every trial's trained networks as a
//! run set, and another starts its trials from them under the paper's conditions — none,
//! curiosity only, action selection only, full — each a column of the grid.

use super::algos::Algo;
use crate::CliError;
use crate::run::Transfer;
use std::fmt;
use std::path::{Path, PathBuf};

/// One transfer condition of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Condition {
    /// Untrained networks: the same trial as without `--transfer-from`.
    None,
    /// The curiosity module from the source run.
    Curiosity,
    /// The action-selection policy from the source run.
    Policy,
    /// Both.
    Full,
}

impl Condition {
    /// The networks a trial loads, if any.
    pub fn transfer(self) -> Option<Transfer> {
        match self {
            Condition::None => None,
            Condition::Curiosity => Some(Transfer::Curiosity),
            Condition::Policy => Some(Transfer::Policy),
            Condition::Full => Some(Transfer::Full),
        }
    }

    /// The configuration name a trial under this condition is logged as: `csp+curiosity`, …;
    /// `none` keeps the plain name, because it is the same trial as an ordinary sweep's.
    pub fn trial_name(self, algo: &str) -> String {
        match self.transfer() {
            None => algo.to_string(),
            Some(t) => format!("{algo}+{}", t.name()),
        }
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.transfer().map_or("none", Transfer::name))
    }
}

/// Refuses a condition that would load nothing into configuration `a` (a curiosity transfer
/// into `csp-none`, a policy transfer into uniform actions, any transfer into a baseline), before
/// any trial runs: such a column would be the untransferred trials under another name.
pub fn check(a: &Algo, condition: Condition) -> Result<(), CliError> {
    let Some(parts) = condition.transfer() else { return Ok(()) };
    let (Some(curiosity), Some(policy)) = (a.curiosity, a.policy) else {
        return Err(CliError::Input(format!("--transfer applies to the planner's configurations; {} is a baseline", a.name)));
    };
    let loads = match parts {
        Transfer::Curiosity => curiosity != "none",
        Transfer::Policy => policy != "random",
        Transfer::Full => curiosity != "none" || policy != "random",
    };
    if loads {
        Ok(())
    } else {
        Err(CliError::Input(format!(
            "--transfer {condition} into {}: its {curiosity} curiosity module and {policy} policy have no such networks",
            a.name
        )))
    }
}

/// Where `--save-nets` puts a trial's networks inside a run set.
pub fn run_dir(set: &Path, task: &str, algo: &str, seed: u64) -> PathBuf {
    set.join(task).join(algo).join(format!("seed-{seed}"))
}

/// The source runs of one configuration in a run set, in seed order.
#[derive(Debug, Clone)]
pub struct Sources {
    /// The source task.
    pub task: String,
    /// Each source run's seed, ascending.
    pub seeds: Vec<u64>,
}

/// The source task: `wanted`, or the run set's only task.
pub fn source_task(set: &Path, wanted: Option<&str>) -> Result<String, CliError> {
    let fail = |e: std::io::Error| CliError::Input(format!("cannot read the run set '{}': {e}", set.display()));
    let mut tasks: Vec<String> = std::fs::read_dir(set)
        .map_err(fail)?
        .filter_map(Result::ok)
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    tasks.sort();
    match wanted {
        Some(t) if tasks.iter().any(|x| x == t) => Ok(t.to_string()),
        Some(t) => Err(CliError::Input(format!("the run set '{}' has no task '{t}' (it has: {})", set.display(), list(&tasks)))),
        None => match tasks.as_slice() {
            [one] => Ok(one.clone()),
            [] => Err(CliError::Input(format!("the run set '{}' is empty; fill it with `curio sweep --save-nets`", set.display()))),
            _ => Err(CliError::Input(format!(
                "the run set '{}' holds several tasks ({}); choose one with --transfer-task",
                set.display(),
                list(&tasks)
            ))),
        },
    }
}

/// The source runs of configuration `algo` of `task` in the run set.
pub fn sources(set: &Path, task: &str, algo: &str) -> Result<Sources, CliError> {
    let dir = set.join(task).join(algo);
    let entries = std::fs::read_dir(&dir)
        .map_err(|e| CliError::Input(format!("the run set '{}' has no runs of {task} {algo} ('{}': {e})", set.display(), dir.display())))?;
    let mut seeds: Vec<u64> = entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().into_string().ok())
        .filter_map(|n| n.strip_prefix("seed-").and_then(|s| s.parse().ok()))
        .collect();
    seeds.sort_unstable();
    Ok(Sources { task: task.to_string(), seeds })
}

impl Sources {
    /// The source seed of the `index`-th target seed: target seeds are paired with source seeds
    /// in order, so the seeds 10..15 of a target start from the run set's first six runs. A
    /// target that needs more runs than the set holds is an error, never a reuse.
    pub fn seed_for(&self, index: usize, algo: &str, needed: usize) -> Result<u64, CliError> {
        self.seeds.get(index).copied().ok_or_else(|| {
            CliError::Input(format!(
                "the run set has {} runs of {} {algo}, and the sweep needs {needed} (one per target seed)",
                self.seeds.len(),
                self.task
            ))
        })
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "nothing".into() } else { names.join(", ") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_names_keep_the_plain_name_for_no_transfer() {
        assert_eq!(Condition::None.trial_name("csp"), "csp");
        assert_eq!(Condition::Curiosity.trial_name("csp"), "csp+curiosity");
        assert_eq!(Condition::Policy.trial_name("csp-noac"), "csp-noac+policy");
        assert_eq!(Condition::Full.trial_name("csp"), "csp+full");
    }

    #[test]
    fn a_condition_that_loads_nothing_is_refused_up_front() {
        let a = |n| super::super::algos::algo(n).unwrap();
        assert!(check(a("csp"), Condition::Policy).is_ok());
        assert!(check(a("csp-noac"), Condition::Curiosity).is_ok());
        assert!(check(a("csp-noac"), Condition::Full).is_ok());
        assert!(check(a("csp-noac"), Condition::Policy).unwrap_err().to_string().contains("random policy"));
        assert!(check(a("csp-none"), Condition::Full).is_err());
        assert!(check(a("rrt"), Condition::Curiosity).unwrap_err().to_string().contains("baseline"));
        assert!(check(a("csp-none"), Condition::None).is_ok());
    }

    #[test]
    fn sources_pair_in_seed_order_and_refuse_running_out() {
        let set = tempfile::tempdir().unwrap();
        for s in [7, 3, 12] {
            std::fs::create_dir_all(run_dir(set.path(), "three-stack", "csp", s)).unwrap();
        }
        std::fs::create_dir_all(set.path().join("three-stack/csp/not-a-run")).unwrap();
        assert_eq!(source_task(set.path(), None).unwrap(), "three-stack");
        let src = sources(set.path(), "three-stack", "csp").unwrap();
        assert_eq!(src.seeds, vec![3, 7, 12]);
        assert_eq!(src.seed_for(1, "csp", 3).unwrap(), 7);
        let e = src.seed_for(3, "csp", 4).unwrap_err().to_string();
        assert!(e.contains("has 3 runs") && e.contains("needs 4"), "{e}");
        assert!(sources(set.path(), "three-stack", "csp-fd").is_err());
        std::fs::create_dir_all(set.path().join("five-stack")).unwrap();
        assert!(source_task(set.path(), None).unwrap_err().to_string().contains("--transfer-task"));
        assert_eq!(source_task(set.path(), Some("five-stack")).unwrap(), "five-stack");
        assert!(source_task(set.path(), Some("bookshelf")).is_err());
    }
}
