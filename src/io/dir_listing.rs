//! Listing the files of a folder by extension, in name order.

use std::path::{Path, PathBuf};

use super::IoError;

/// The files directly in `dir` whose extension is one of `exts` (lower case, without the dot;
/// compared case-insensitively), sorted by file name. Sub-folders are not entered.
///
/// # Errors
/// [`IoError::Os`] when the folder cannot be listed.
pub fn list_files(dir: &Path, exts: &[&str]) -> Result<Vec<PathBuf>, IoError> {
    let entries = std::fs::read_dir(dir).map_err(|e| IoError::os("list", dir, e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| IoError::os("list", dir, e))?;
        let path = entry.path();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if exts.contains(&ext.as_str()) && path.is_file() {
            files.push(path);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_by_extension_in_name_order() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["b.PNG", "a.pfm", "c.txt", "d.png"] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join("e.png")).unwrap();
        let names: Vec<String> = list_files(dir.path(), &["png", "pfm"])
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.pfm", "b.PNG", "d.png"]);
        assert!(list_files(&dir.path().join("nope"), &["png"]).is_err());
    }
}
