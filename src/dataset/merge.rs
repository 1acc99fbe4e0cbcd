//! `dataset merge`: the shards of one build joined into the dataset an unsharded build writes.

use std::path::{Path, PathBuf};

use super::build::finish;
use super::frame::sha256_hex;
use super::layout::listed_under;
use super::{DatasetError, MANIFEST_NAME, Manifest, read_manifest};
use crate::io::{self, IoError};

/// Joins shard builds `shards` (all `N` shards of one build, any order) into `out`: their
/// files are copied (each checked against its hash), their frames joined, the split made.
///
/// # Errors
/// [`DatasetError::Merge`] when the shards are not exactly shards `1..=N` of one build (same
/// settings, rig and command line) or a file's hash differs; [`DatasetError::Exists`] when
/// `out` is not empty and not `force`; io errors.
pub fn merge(shards: &[PathBuf], out: &Path, force: bool) -> Result<Manifest, DatasetError> {
    let mut manifests = Vec::with_capacity(shards.len());
    for dir in shards {
        manifests.push((dir, read_manifest(&dir.join(MANIFEST_NAME))?));
    }
    // The shard's manifest bounds `count`: a shard lists at least one frame per shard index
    // it could hold, and no count above the frames found can be real.
    if let Some((dir, m)) = manifests
        .iter()
        .find(|(_, m)| m.shard.is_some_and(|s| s.count as usize > shards.len()))
    {
        return Err(DatasetError::Merge {
            reason: format!(
                "its manifest says {} shards but only {} shard directories were given (shards \
                 are missing)",
                m.shard.map_or(0, |s| s.count),
                shards.len()
            ),
            path: dir.to_path_buf(),
        });
    }
    let Some((first_dir, first)) = manifests.first() else {
        return Err(DatasetError::Config("no shard directories given".into()));
    };
    let merr = |reason: String, path: &Path| DatasetError::Merge {
        reason,
        path: path.to_path_buf(),
    };
    let Some(count) = first.shard.map(|s| s.count) else {
        return Err(merr(
            "not a shard build (its manifest has no shard)".into(),
            first_dir,
        ));
    };
    let mut seen = vec![false; count as usize];
    for (dir, m) in &manifests {
        let Some(s) = m.shard.filter(|s| s.count == count) else {
            return Err(merr(format!("not one of {count} shards"), dir));
        };
        if m.settings != first.settings || m.provenance != first.provenance {
            return Err(merr(
                format!(
                    "built with other settings, rig or command line than {}",
                    first_dir.display()
                ),
                dir,
            ));
        }
        match s
            .index
            .checked_sub(1)
            .and_then(|i| seen.get_mut(i as usize))
        {
            Some(slot) if !*slot => *slot = true,
            _ => return Err(merr(format!("shard {}/{count} given twice", s.index), dir)),
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(merr(
            format!("shard {}/{count} is missing", missing + 1),
            first_dir,
        ));
    }
    if out.exists()
        && std::fs::read_dir(out)
            .map_err(|e| IoError::os("read directory", out, e))?
            .next()
            .is_some()
        && !force
    {
        return Err(DatasetError::Exists {
            reason: "the output is not empty".into(),
            path: out.to_path_buf(),
        });
    }
    let mut merged = Manifest {
        shard: None,
        frames: Vec::new(),
        skipped: Vec::new(),
        split: None,
        ..first.clone()
    };
    for (dir, m) in &manifests {
        let listed_in = dir.join(MANIFEST_NAME);
        for f in &m.frames {
            for o in f.variants.iter().flat_map(|v| &v.outputs) {
                let src = listed_under(dir, &o.path, &listed_in)?;
                let bytes = std::fs::read(&src).map_err(|e| IoError::os("read", &src, e))?;
                if sha256_hex(&bytes) != o.sha256 {
                    return Err(merr(
                        format!("{} differs from its manifest hash", o.path),
                        dir,
                    ));
                }
                let dst = listed_under(out, &o.path, &listed_in)?;
                if let Some(parent) = dst.parent() {
                    std::fs::create_dir_all(parent)
                        .map_err(|e| IoError::os("create directory", parent, e))?;
                }
                io::write_atomic(&dst, &bytes)?;
            }
        }
        merged.frames.extend(m.frames.iter().cloned());
        merged.skipped.extend(m.skipped.iter().cloned());
    }
    finish(out, &mut merged)?;
    Ok(merged)
}
