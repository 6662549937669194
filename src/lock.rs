//! One writer per run folder and per trial log: two `curio plan` processes resuming one folder,
//! a `plan --out` into a folder a live run writes, or two sweeps appending to one log would
//! interleave their files into a run neither of them made. Each holds an operating-system
//! advisory lock (`flock`) for as long as it writes; a second process is refused before it
//! changes anything. The kernel drops the lock with the process, so a `kill -9` leaves nothing
//! stale to clean up.
//!
//! A run folder is locked through the folder itself rather than a lock file inside it: a refused
//! or failed command must leave the folder as it found it (and a failed first run leaves no
//! folder at all), which a lock file created for the attempt would break.

use crate::CliError;
use std::fs::{File, OpenOptions, TryLockError};
use std::path::Path;

/// A held lock on an open file (the folder, or the log written through it); released when
/// dropped, or when the process ends, however it ends.
#[derive(Debug)]
pub struct Held(File);

impl Held {
    /// The locked file, to write through.
    pub fn file(&mut self) -> &mut File {
        &mut self.0
    }
}

/// Locks `file` (opened on `path`), or says that another process holds it.
fn try_lock(file: File, path: &Path, what: &str) -> Result<Held, CliError> {
    match file.try_lock() {
        Ok(()) => Ok(Held(file)),
        Err(TryLockError::WouldBlock) => Err(CliError::Input(format!(
            "{what} '{}' is in use by another curio process; wait for it to finish or stop it",
            path.display()
        ))),
        Err(TryLockError::Error(e)) => Err(CliError::Input(format!("cannot lock {what} '{}': {e}", path.display()))),
    }
}

/// Locks the run folder `dir` (which exists) for this process.
pub fn run_folder(dir: &Path) -> Result<Held, CliError> {
    let file = File::open(dir).map_err(|e| CliError::Input(format!("cannot lock run folder '{}': {e}", dir.display())))?;
    try_lock(file, dir, "run folder")
}

/// Locks the trial log `path`, open for appending, when it exists; `None` when there is no
/// such file yet (then [`create_log`] creates and locks it, once the sweep is known to run).
pub fn existing_log(path: &Path) -> Result<Option<Held>, CliError> {
    match OpenOptions::new().append(true).open(path) {
        Ok(f) => Ok(Some(try_lock(f, path, "trial log")?)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(CliError::Input(format!("cannot write '{}': {e}", path.display()))),
    }
}

/// Creates (or opens) the trial log `path` for appending and locks it.
pub fn create_log(path: &Path) -> Result<Held, CliError> {
    let f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| CliError::Input(format!("cannot write '{}': {e}", path.display())))?;
    try_lock(f, path, "trial log")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_folder_or_log_is_refused_until_the_first_is_dropped() {
        let tmp = tempfile::tempdir().unwrap();
        let held = run_folder(tmp.path()).unwrap();
        // A second open file description conflicts even within one process, as another
        // process's would.
        let e = run_folder(tmp.path()).unwrap_err();
        assert!(e.to_string().contains("in use by another curio process"), "{e}");
        drop(held);
        run_folder(tmp.path()).unwrap();
        let log = tmp.path().join("trials.jsonl");
        assert!(existing_log(&log).unwrap().is_none());
        let first = create_log(&log).unwrap();
        assert!(existing_log(&log).is_err());
        assert!(create_log(&log).is_err());
        drop(first);
        assert!(existing_log(&log).unwrap().is_some());
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1, "locking a folder creates nothing in it");
    }
}
