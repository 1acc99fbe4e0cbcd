//! Relative paths read from a file (a manifest, a journal): checked before anything is read,
//! written or deleted through them, so a crafted file cannot reach outside its folder.

use std::path::{Component, Path, PathBuf};

use super::IoError;

/// Why `rel` is not a plain relative path, or `None` when it is one: `/`-separated, non-empty
/// components, none `.` or `..`, no root, drive prefix, backslash or NUL.
fn lexical_problem(rel: &str) -> Option<&'static str> {
    if rel.is_empty() {
        return Some("is empty");
    }
    if rel.contains('\\') || rel.contains('\0') {
        return Some("holds a backslash or NUL (paths are /-separated)");
    }
    if rel.starts_with('/') {
        return Some("is absolute");
    }
    for c in rel.split('/') {
        match c {
            "" => return Some("has an empty component"),
            "." | ".." => return Some("has a . or .. component"),
            _ => {}
        }
        // What the platform makes of the component: a drive letter (`C:`) is a prefix on Windows.
        let mut parts = Path::new(c).components();
        if !matches!(
            (parts.next(), parts.next()),
            (Some(Component::Normal(_)), None)
        ) {
            return Some("has a component that is not a plain name");
        }
    }
    None
}

/// Checks that `rel`, a path read from `listed_in`, is a plain relative path (see
/// [`join_relative`]) without touching the file system.
///
/// # Errors
/// [`IoError::UnsafePath`] naming `rel` and `listed_in`.
pub fn check_relative(rel: &str, listed_in: &Path) -> Result<(), IoError> {
    match lexical_problem(rel) {
        Some(reason) => Err(IoError::UnsafePath {
            rel: rel.to_owned(),
            reason: reason.into(),
            listed_in: listed_in.to_path_buf(),
        }),
        None => Ok(()),
    }
}

/// The deepest ancestor of `p` (itself included) that exists, resolved through symlinks.
fn resolved_existing(p: &Path) -> Option<PathBuf> {
    p.ancestors().find_map(|a| {
        let a = if a.as_os_str().is_empty() {
            Path::new(".")
        } else {
            a
        };
        a.canonicalize().ok()
    })
}

/// `base` joined with `rel`, a `/`-separated relative path read from the file `listed_in`:
/// `rel` must be normalised (no `..`, `.`, root, prefix or empty component), and the joined
/// path must stay under `base` once existing symlinks are resolved. Use it before every read,
/// write or delete through a path that came from a file.
///
/// # Errors
/// [`IoError::UnsafePath`] naming `rel` and `listed_in`.
pub fn join_relative(base: &Path, rel: &str, listed_in: &Path) -> Result<PathBuf, IoError> {
    check_relative(rel, listed_in)?;
    let joined = rel.split('/').fold(base.to_path_buf(), |p, c| p.join(c));
    // Lexically the join cannot leave `base`; a symlink inside `base` still could.
    // A base that does not exist yet holds nothing, symlinks included.
    if let (Ok(b), Some(j)) = (base.canonicalize(), resolved_existing(&joined))
        && !j.starts_with(&b)
    {
        return Err(IoError::UnsafePath {
            rel: rel.to_owned(),
            reason: format!("leads outside {} through a symlink", base.display()),
            listed_in: listed_in.to_path_buf(),
        });
    }
    Ok(joined)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_paths_join_and_bad_ones_are_named() {
        let m = Path::new("m.json");
        let p = join_relative(Path::new("out"), "training/a.png", m).unwrap();
        assert_eq!(p, Path::new("out").join("training").join("a.png"));
        for bad in [
            "",
            "/etc/passwd",
            "../x",
            "a/../../x",
            "a//b",
            "a/./b",
            "a/",
            "a\\..\\b",
            "..",
        ] {
            let err = join_relative(Path::new("out"), bad, m).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains("m.json"), "{msg}");
            assert!(msg.contains(&format!("{bad:?}")), "{msg}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_out_of_the_base_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("base");
        let outside = dir.path().join("outside");
        std::fs::create_dir_all(&base).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::os::unix::fs::symlink(&outside, base.join("link")).unwrap();
        let m = Path::new("manifest.json");
        assert!(join_relative(&base, "link/x.txt", m).is_err());
        assert!(join_relative(&base, "inside/x.txt", m).is_ok());
    }
}
