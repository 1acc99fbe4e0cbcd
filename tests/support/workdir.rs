//! A temporary working folder that reaches the repository's samples through relative symlinks
//! (`samples/` → data-samples, `calib/` → calib), so commands run in it with relative paths
//! record the same provenance in every checkout; and the files a run wrote there.

use std::collections::BTreeMap;
use std::path::Path;

use super::repo;

/// A fresh folder with `samples/` and `calib/` linked in.
#[cfg(unix)]
pub fn with_samples() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(repo("data-samples"), tmp.path().join("samples")).unwrap();
    std::os::unix::fs::symlink(repo("calib"), tmp.path().join("calib")).unwrap();
    tmp
}

/// Every file under `root` (links not followed), by `/`-separated relative path, with its bytes.
pub fn files_under(root: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_symlink() {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_str().unwrap().to_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}
