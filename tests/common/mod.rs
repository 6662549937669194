//! Temporary paths for the CLI tests that the tests remove themselves: each lives in a fresh
//! `tempfile` folder deleted when its guard drops, so no run leaves folders in the system's
//! temporary directory (a failing test's folder goes too; print it from the test to keep it).

use std::ops::Deref;
use std::path::{Path, PathBuf};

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
