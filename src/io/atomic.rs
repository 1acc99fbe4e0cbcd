//! Atomic file writes: a temporary file beside the target, then a rename.

use std::io::Write;
use std::path::Path;

use super::IoError;

/// Writes `bytes` to `path` atomically: readers see the old file or the whole new one, never a
/// partial write, and a failure leaves no temporary file behind.
///
/// # Errors
/// [`IoError::Os`] when the temporary file cannot be created, written, synced or renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        // Errors name the file asked for: the temporary name is ours, not the user's.
        let mut f = std::fs::File::create(&tmp).map_err(|e| IoError::os("create", path, e))?;
        f.write_all(bytes)
            .map_err(|e| IoError::os("write", path, e))?;
        f.sync_all().map_err(|e| IoError::os("sync", path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| IoError::os("rename into place", path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_without_leftovers() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failure_names_the_path() {
        let err = write_atomic(Path::new("/nonexistent-dir/x.txt"), b"x").unwrap_err();
        let msg = err.to_string();
        assert!(msg.ends_with("/nonexistent-dir/x.txt"), "{msg}");
        assert!(!msg.contains(".tmp-"), "{msg}");
    }
}
