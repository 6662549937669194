//! The trial log: one JSON line per finished trial. It is what a sweep appends to and resumes
//! from, what `sweep merge` joins and what `report` reads, so its format and its reading rules
//! live here once.

use crate::CliError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::path::Path;

/// One line of the trial log.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trial {
    /// Task name.
    pub task: String,
    /// Configuration name.
    pub algo: String,
    /// Master seed (a string above 2^53: `curio::json_u64`).
    #[serde(with = "curio::json_u64")]
    pub seed: u64,
    /// Whether a plan was found.
    pub solved: bool,
    /// `solved`, `budget:samples`, `budget:wall-time`, …
    pub status: String,
    /// Samples spent (to the goal when solved).
    pub samples: u64,
    /// Feasible samples. Absent from logs written before it existed.
    #[serde(default)]
    pub feasible_samples: u64,
    /// Infeasible samples per reason, as in run.json.
    #[serde(default)]
    pub infeasible: BTreeMap<String, u64>,
    /// Tree size at the end.
    pub nodes: usize,
    /// Planning wall time (s).
    pub wall_s: f64,
    /// Macro-actions in the plan (0 when not solved).
    pub plan_len: usize,
    /// The trial's sample budget.
    pub max_samples: u64,
    /// The resolved configuration: profile, curiosity, policy, arm and the planner's settings.
    pub config: serde_json::Value,
}

/// What makes two lines the same trial: task, configuration, seed and budget.
pub type TrialKey = (String, String, u64, u64);

impl Trial {
    /// The trial's identity in a log.
    pub fn key(&self) -> TrialKey {
        (self.task.clone(), self.algo.clone(), self.seed, self.max_samples)
    }

    /// The key as a person reads it, for error messages.
    pub fn describe(&self) -> String {
        format!("{} {} seed {} (budget {})", self.task, self.algo, self.seed, self.max_samples)
    }
}

/// How a log's text ends after its last line break.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Tail {
    /// Nothing: the file ends on a line boundary (or is empty).
    None,
    /// A whole trial whose line break is missing (a file edited by hand): a finished trial.
    Complete,
    /// The start of a trial line cut short (a sweep killed mid-write).
    Torn,
}

/// The first bytes of every trial line [`to_lines`] writes (`task` is the first field): a torn
/// line is a prefix of it or starts with it, so a tail that is neither is not a torn trial.
const LINE_START: &str = "{\"task\":";

/// The trials in `text`, the length of its complete lines and how it ends. A last line without
/// its newline is a finished trial if it parses as one, a torn one if it is the start of one (the
/// beginning of a line [`to_lines`] writes, cut short); anything else — like any other line that
/// is not a trial — is an error, so a file that merely is not a log is never mistaken for a
/// torn one.
fn parse_log(text: &str, path: &Path) -> Result<(Vec<Trial>, usize, Tail), CliError> {
    let complete = text.rfind('\n').map_or(0, |i| i + 1);
    let bad =
        |n: usize, e: &dyn std::fmt::Display| CliError::Input(format!("'{}' line {} is not a sweep trial: {e}", path.display(), n + 1));
    let mut trials = Vec::new();
    let mut lines = 0;
    for (n, line) in text[..complete].lines().enumerate() {
        lines = n + 1;
        if line.trim().is_empty() {
            continue;
        }
        trials.push(serde_json::from_str::<Trial>(line).map_err(|e| bad(n, &e))?);
    }
    let rest = &text[complete..];
    let tail = if rest.trim().is_empty() {
        Tail::None
    } else if let Ok(t) = serde_json::from_str::<Trial>(rest) {
        trials.push(t);
        Tail::Complete
    } else if LINE_START.starts_with(rest) || rest.starts_with(LINE_START) {
        Tail::Torn
    } else {
        return Err(bad(lines, &"a last line that is neither a trial nor the start of one"));
    };
    Ok((trials, complete, tail))
}

/// Reads the finished trials of `path` before appending to it. A torn last line (a sweep killed
/// mid-write) is dropped from the file, so appending continues on a line boundary; a finished
/// last trial missing its line break gets it; any other bad line is an error and the file is left
/// as it was, so a file that is not a trial log is never appended to or cut.
pub fn read_log(path: &Path) -> Result<Vec<Trial>, CliError> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(CliError::Input(format!("cannot read '{}': {e}", path.display()))),
    };
    let (trials, complete, tail) = parse_log(&text, path)?;
    let repair = |e: std::io::Error| CliError::Input(format!("cannot repair '{}': {e}", path.display()));
    match tail {
        Tail::None => {}
        Tail::Torn => {
            let f = OpenOptions::new().write(true).open(path).map_err(repair)?;
            f.set_len(complete as u64).map_err(repair)?;
        }
        Tail::Complete => {
            use std::io::Write as _;
            let mut f = OpenOptions::new().append(true).open(path).map_err(repair)?;
            f.write_all(b"\n").map_err(repair)?;
        }
    }
    Ok(trials)
}

/// Reads a finished log without changing it (the inputs of `sweep merge` and `report`): a
/// missing file or a torn last line is an error, since the trial it held would silently go
/// missing from what is built on it.
pub fn read_finished(path: &Path) -> Result<Vec<Trial>, CliError> {
    let text = fs::read_to_string(path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    let (trials, _, tail) = parse_log(&text, path)?;
    if tail == Tail::Torn {
        return Err(CliError::Input(format!(
            "'{}' ends in a torn line (a sweep still running or killed); rerun that sweep to finish it",
            path.display()
        )));
    }
    Ok(trials)
}

/// Serialises trials as log lines.
pub fn to_lines<'a>(trials: impl IntoIterator<Item = &'a Trial>) -> String {
    let mut s = String::new();
    for t in trials {
        s.push_str(&serde_json::to_string(t).expect("a trial serialises"));
        s.push('\n');
    }
    s
}
