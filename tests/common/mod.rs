//! Temporary paths for the CLI tests that the tests remove themselves: each lives in a fresh
//! `tempfile` folder deleted when its guard drops, so no run leaves folders in the system's
//! temporary directory (a failing test's folder goes too; print it from the test to keep it);
//! and the few ways the CLI tests run the binary and read what it wrote.

// Each test crate that includes this module uses a subset of it.
#![allow(dead_code)]

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `curio` binary of this build with `args`.
pub fn curio(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_curio")).args(args).output().expect("run curio")
}

/// The run.json of run folder `dir`.
pub fn run_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap()
}

/// The one `error:` line a refused command printed (failing unless there is exactly one).
pub fn one_error_line(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one error line, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{err:?}");
    lines[0].to_string()
}

/// A path `name` inside a fresh temporary folder, not yet created; the folder and whatever is
/// written under it are removed when this drops.
pub struct Tmp {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl Deref for Tmp {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Tmp {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

/// A fresh path called `name` (its folder prefixed `prefix`).
pub fn tmp_in(prefix: &str, name: &str) -> Tmp {
    let dir = tempfile::Builder::new().prefix(prefix).tempdir().expect("create a temporary folder");
    let path = dir.path().join(name);
    Tmp { _dir: dir, path }
}

/// [`tmp_in`], in a folder under `root` instead of the system's temporary directory.
pub fn tmp_under(root: &str, prefix: &str, name: &str) -> Tmp {
    let dir = tempfile::Builder::new().prefix(prefix).tempdir_in(root).expect("create a temporary folder");
    let path = dir.path().join(name);
    Tmp { _dir: dir, path }
}
