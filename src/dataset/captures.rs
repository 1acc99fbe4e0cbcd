//! Capture folders: `DIR/<id>/left.png right.png cloud.{pcd,ply,bin}` and an optional
//! `meta.json` (read through [`crate::capture`], the one schema), taken in sorted name order
//! (frame k is the k-th name). A `synth field` folder (with `captures/` inside) is accepted as
//! DIR too.

use std::path::{Path, PathBuf};

use crate::capture::{CaptureMeta, read_capture_meta};
use crate::io::IoError;

/// Image names tried, in order.
const IMAGE_EXTS: [&str; 3] = ["png", "jpg", "jpeg"];
/// Cloud names tried, in order.
const CLOUD_EXTS: [&str; 3] = ["pcd", "ply", "bin"];

/// One capture folder and the files found in it (absent ones are `None`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Capture {
    /// The folder's name.
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// `left.png` (or `.jpg`).
    pub left: Option<PathBuf>,
    /// `right.png` (or `.jpg`).
    pub right: Option<PathBuf>,
    /// `cloud.pcd`, `cloud.ply` or `cloud.bin`.
    pub cloud: Option<PathBuf>,
    /// `meta.json`.
    pub meta: Option<PathBuf>,
}

impl Capture {
    /// The capture's `meta.json`, if it has one (old `synth` files included).
    ///
    /// # Errors
    /// [`IoError`] when it cannot be read or is not a capture's `meta.json`.
    pub fn read_meta(&self) -> Result<Option<CaptureMeta>, IoError> {
        self.meta.as_deref().map(read_capture_meta).transpose()
    }
}

fn first_existing(dir: &Path, stem: &str, exts: &[&str]) -> Option<PathBuf> {
    exts.iter()
        .map(|e| dir.join(format!("{stem}.{e}")))
        .find(|p| p.is_file())
}

/// The capture folders under `dir` (or `dir/captures` when that exists), sorted by name.
///
/// # Errors
/// [`IoError::Os`] when the directory cannot be read.
pub fn list_captures(dir: &Path) -> Result<Vec<Capture>, IoError> {
    let nested = dir.join("captures");
    let root = if nested.is_dir() {
        nested
    } else {
        dir.to_path_buf()
    };
    let entries = std::fs::read_dir(&root).map_err(|e| IoError::os("read directory", &root, e))?;
    let mut caps = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| IoError::os("read directory", &root, e))?;
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        caps.push(Capture {
            left: first_existing(&path, "left", &IMAGE_EXTS),
            right: first_existing(&path, "right", &IMAGE_EXTS),
            cloud: first_existing(&path, "cloud", &CLOUD_EXTS),
            meta: first_existing(&path, "meta", &["json"]),
            name,
            dir: path,
        });
    }
    caps.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(caps)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: failures should panic
    use super::*;

    #[test]
    fn the_bundled_sample_meta_is_read() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data-samples/orchard");
        let caps = list_captures(&dir).unwrap();
        let meta = caps[0].read_meta().unwrap().unwrap();
        assert_eq!(meta.schema, crate::capture::CAPTURE_SCHEMA);
        assert_eq!(meta.cloud.file, "cloud.pcd");
    }
}
