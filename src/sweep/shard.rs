//! Which part of a sweep's grid this process runs, so one sweep command spreads over a Slurm
//! array or a Kubernetes Indexed Job: shard `I` of `N` runs the trials whose index in the grid's
//! order (task, configuration, seed) is `I` modulo `N`, and the shards' logs merge back into the
//! whole grid with `curio sweep merge`.

use crate::CliError;
use std::fmt;

/// Environment variable giving the shard count to a Kubernetes Indexed Job (Kubernetes sets the
/// index, `JOB_COMPLETION_INDEX`, but not the count); `--shards` overrides it.
pub const SHARDS_ENV: &str = "CURIO_SHARDS";

/// Shard `index` of `count` (0-based, `index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This process's shard, 0-based.
    pub index: u64,
    /// How many shards the grid is split into.
    pub count: u64,
}

impl Shard {
    /// A checked shard: `count` ≥ 1 and `index < count`.
    pub fn new(index: u64, count: u64) -> Result<Self, String> {
        if count == 0 {
            return Err("the shard count must be at least 1".into());
        }
        if index >= count {
            return Err(format!("shard index {index} is not below the shard count {count} (indices are 0-based)"));
        }
        Ok(Self { index, count })
    }

    /// Whether the trial at `position` in the grid's order belongs to this shard.
    pub fn owns(&self, position: usize) -> bool {
        position as u64 % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

fn number(what: &str, s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| format!("{what} '{s}' is not a non-negative integer"))
}

/// Parses `--shard I/N`.
pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("'{s}' is not a shard: expected I/N, e.g. 0/4"))?;
    Shard::new(number("shard index", i)?, number("shard count", n)?)
}

/// This process's shard: `--shard` if given; else a Slurm array task (`SLURM_ARRAY_TASK_ID`
/// counted from `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`); else a Kubernetes Indexed
/// Job (`JOB_COMPLETION_INDEX` of `--shards` or `CURIO_SHARDS`); else the whole grid (`None`).
/// `env` looks a variable up, so tests need not touch the process environment.
pub fn resolve(shard: Option<Shard>, shards: Option<u64>, env: &dyn Fn(&str) -> Option<String>) -> Result<Option<Shard>, CliError> {
    let fail = |m: String| CliError::Input(m);
    if let Some(s) = shard {
        return Ok(Some(s));
    }
    if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
        let id = number("SLURM_ARRAY_TASK_ID", &id).map_err(fail)?;
        let count = env("SLURM_ARRAY_TASK_COUNT")
            .ok_or_else(|| fail("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into()))
            .and_then(|c| number("SLURM_ARRAY_TASK_COUNT", &c).map_err(fail))?;
        let min = env("SLURM_ARRAY_TASK_MIN").map(|m| number("SLURM_ARRAY_TASK_MIN", &m)).transpose().map_err(fail)?.unwrap_or(0);
        let index = id.checked_sub(min).ok_or_else(|| fail(format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")))?;
        if let Some(n) = shards.filter(|&n| n != count) {
            return Err(fail(format!("--shards {n} disagrees with SLURM_ARRAY_TASK_COUNT {count}")));
        }
        return Shard::new(index, count)
            .map(Some)
            .map_err(|e| fail(format!("Slurm array: {e} (use a contiguous --array=0-{}, step 1)", count.saturating_sub(1))));
    }
    let count = match shards {
        Some(n) => Some(n),
        None => env(SHARDS_ENV).map(|c| number(SHARDS_ENV, &c)).transpose().map_err(fail)?,
    };
    match (env("JOB_COMPLETION_INDEX"), count) {
        (Some(i), Some(n)) => Shard::new(number("JOB_COMPLETION_INDEX", &i).map_err(fail)?, n).map(Some).map_err(fail),
        (Some(_), None) => {
            Err(fail(format!("JOB_COMPLETION_INDEX is set but the shard count is not: pass --shards N or set {SHARDS_ENV}")))
        }
        (None, Some(n)) => {
            Err(fail(format!("{n} shards but no shard index: pass --shard I/{n}, or run as a Slurm array or a Kubernetes Indexed Job")))
        }
        (None, None) => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let vars: Vec<(String, String)> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
    }

    #[test]
    fn shards_parse_and_refuse_bad_values() {
        assert_eq!(parse_shard("2/3"), Ok(Shard { index: 2, count: 3 }));
        assert_eq!(parse_shard(" 0 / 1 "), Ok(Shard { index: 0, count: 1 }));
        for bad in ["3/3", "0/0", "1", "-1/3", "a/3", "1/b", "1/2/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_shard_owns_every_nth_trial() {
        let s = Shard::new(1, 3).unwrap();
        let owned: Vec<usize> = (0..10).filter(|&p| s.owns(p)).collect();
        assert_eq!(owned, [1, 4, 7]);
        let all: usize = (0..3).map(|i| (0..10).filter(|&p| Shard::new(i, 3).unwrap().owns(p)).count()).sum();
        assert_eq!(all, 10, "the shards partition the grid");
    }

    #[test]
    fn the_shard_comes_from_the_flag_then_slurm_then_kubernetes() {
        let flag = Some(Shard::new(0, 2).unwrap());
        let slurm = env_of(&[("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_MIN", "4"), ("SLURM_ARRAY_TASK_COUNT", "3")]);
        assert_eq!(resolve(flag, None, &slurm).unwrap(), flag);
        assert_eq!(resolve(None, None, &slurm).unwrap(), Some(Shard { index: 1, count: 3 }));
        assert!(resolve(None, Some(4), &slurm).is_err(), "a count that disagrees with Slurm's");
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(resolve(None, Some(3), &k8s).unwrap(), Some(Shard { index: 2, count: 3 }));
        assert!(resolve(None, None, &k8s).is_err(), "an index without a count");
        assert!(resolve(None, Some(2), &k8s).is_err(), "an index beyond the count");
        let k8s_env = env_of(&[("JOB_COMPLETION_INDEX", "0"), (SHARDS_ENV, "4")]);
        assert_eq!(resolve(None, None, &k8s_env).unwrap(), Some(Shard { index: 0, count: 4 }));
        assert_eq!(resolve(None, None, &env_of(&[])).unwrap(), None, "no shard: the whole grid");
        assert!(resolve(None, Some(3), &env_of(&[])).is_err(), "a count without an index");
        for bad in [
            vec![("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            vec![("SLURM_ARRAY_TASK_ID", "1")],
            vec![("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            vec![("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            vec![("JOB_COMPLETION_INDEX", "0"), (SHARDS_ENV, "zero")],
        ] {
            assert!(resolve(None, None, &env_of(&bad)).is_err(), "{bad:?}");
        }
    }
}
