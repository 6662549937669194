//! Whole-file writes that never leave a half-written result: a reader (or a crash) sees the old
//! file or the new one, so regenerating a merged log, a summary or a figure cannot corrupt what
//! was saved before.

use crate::CliError;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary sibling `path` is written through: same folder (so the rename stays on one
/// file system), hidden, tagged with the process id so concurrent writers do not collide, and
/// keeping the extension so writers that pick a format by it still can.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = match name.rsplit_once('.') {
        Some((stem, ext)) => format!(".{stem}.tmp-{}.{ext}", std::process::id()),
        None => format!(".{name}.tmp-{}", std::process::id()),
    };
    path.with_file_name(tmp)
}

/// Writes `bytes` to `path` atomically: temporary file, fsync, rename over `path`, fsync of the
/// folder. On failure the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let tmp = temp_path(path);
    let written = File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(CliError::Input(format!("cannot write '{}': {e}", path.display())));
    }
    commit(&tmp, path)
}

/// Renames the finished temporary file `tmp` over `path` and syncs the folder, so the rename
/// itself survives a crash.
pub fn commit(tmp: &Path, path: &Path) -> Result<(), CliError> {
    if let Err(e) = fs::rename(tmp, path) {
        let _ = fs::remove_file(tmp);
        return Err(CliError::Input(format!("cannot write '{}': {e}", path.display())));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // Some file systems refuse to open or sync a directory; the data itself is already synced.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_whole_file_and_leaves_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let path = dir.join("a.jsonl");
        fs::write(&path, "old contents that are longer\n").unwrap();
        write_atomic(&path, b"new\n").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new\n");
        let left: Vec<_> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 1, "{left:?}");
        assert!(temp_path(&path).extension().is_some_and(|e| e == "jsonl"));
        assert!(write_atomic(&dir.join("missing").join("b.jsonl"), b"x").is_err());
    }
}
