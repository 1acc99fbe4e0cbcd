//! Nothing half-written: a run builds its output in a sibling folder and renames it into place
//! at the end; a failed run removes it and leaves the old output as it was.

use std::path::{Path, PathBuf};

use super::RunError;
use crate::io::IoError;

fn os(action: &'static str, path: &Path, e: std::io::Error) -> RunError {
    RunError::Output {
        source: IoError::os(action, path, e),
    }
}

/// `.NAME.<tag>-PID` beside `out`.
fn sibling(out: &Path, tag: &str) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!(".{name}.{tag}-{}", std::process::id()))
}

/// A fresh, empty staging folder for `out` (its parent is created if needed).
///
/// # Errors
/// [`RunError::Output`] when it cannot be created.
pub fn create_staging(out: &Path) -> Result<PathBuf, RunError> {
    let staging = sibling(out, "partial");
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| os("remove", &staging, e))?;
    }
    std::fs::create_dir_all(&staging).map_err(|e| os("create directory", &staging, e))?;
    Ok(staging)
}

/// Removes a staging folder (after a failure); errors are ignored, the run's own error counts.
pub fn discard_staging(staging: &Path) {
    let _ = std::fs::remove_dir_all(staging);
}

/// Moves `staging` to `out`, replacing an existing `out` (the caller checked `--force`): the old
/// folder is renamed aside first and removed only once the new one is in place.
///
/// # Errors
/// [`RunError::Output`] when a rename fails (the old output is put back).
pub fn publish_staging(staging: &Path, out: &Path) -> Result<(), RunError> {
    let old = sibling(out, "old");
    let had_old = out.exists();
    if had_old {
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| os("remove", &old, e))?;
        }
        std::fs::rename(out, &old).map_err(|e| os("move aside", out, e))?;
    }
    if let Err(e) = std::fs::rename(staging, out) {
        if had_old {
            let _ = std::fs::rename(&old, out);
        }
        return Err(os("rename into place", out, e));
    }
    if had_old {
        let _ = std::fs::remove_dir_all(&old);
    }
    Ok(())
}
