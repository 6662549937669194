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

/// The trials in `text` and the length of its complete lines: a last line without its newline
/// (a write cut by a kill) is left out of both; any other line that is not a trial is an error.
fn parse_log(text: &str, path: &Path) -> Result<(Vec<Trial>, usize), CliError> {
    let complete = text.rfind('\n').map_or(0, |i| i + 1);
    let mut trials = Vec::new();
    for (n, line) in text[..complete].lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let t: Trial = serde_json::from_str(line)
            .map_err(|e| CliError::Input(format!("'{}' line {} is not a sweep trial: {e}", path.display(), n + 1)))?;
        trials.push(t);
    }
    Ok((trials, complete))
}

/// Reads the finished trials of `path` before appending to it. A torn last line (a sweep killed
/// mid-write) is dropped from the file, so appending continues on a line boundary; any other bad
/// line is an error, so a file that is not a trial log is never appended to.
pub fn read_log(path: &Path) -> Result<Vec<Trial>, CliError> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(CliError::Input(format!("cannot read '{}': {e}", path.display()))),
    };
    let (trials, complete) = parse_log(&text, path)?;
    if complete < text.len() {
        let f =
            OpenOptions::new().write(true).open(path).map_err(|e| CliError::Input(format!("cannot repair '{}': {e}", path.display())))?;
        f.set_len(complete as u64).map_err(|e| CliError::Input(format!("cannot repair '{}': {e}", path.display())))?;
    }
    Ok(trials)
}

/// Reads a finished log without changing it (the inputs of `sweep merge` and `report`): a
/// missing file or a torn last line is an error, since the trial it held would silently go
/// missing from what is built on it.
pub fn read_finished(path: &Path) -> Result<Vec<Trial>, CliError> {
    let text = fs::read_to_string(path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    let (trials, complete) = parse_log(&text, path)?;
    if complete < text.len() {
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
