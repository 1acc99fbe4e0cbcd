//! Where a frame's files go once the split is known. With `--split-layout folders` each split
//! is its own tree (`train/training/…`); the split depends on which frames were built, so the
//! frames are written to the one tree first and moved here, at the end of a whole build or a
//! merge (a shard never splits, so its files stay in the one tree until the merge).

use std::path::Path;

use super::layout::{fill_file, frame_files, listed_under, tree_root, under};
use super::{DatasetError, Layout, MANIFEST_NAME, Manifest, SPLIT_NAMES, SplitLayout};
use crate::io::IoError;

/// `rel` (a file of the one tree) in split `split`'s tree: unchanged for `lists`,
/// `<split>/rel` for `folders`.
pub(crate) fn in_split(split_layout: SplitLayout, split: usize, rel: &str) -> String {
    match (split_layout, SPLIT_NAMES.get(split)) {
        (SplitLayout::Folders, Some(name)) => format!("{name}/{rel}"),
        _ => rel.to_owned(),
    }
}

/// Moves each frame's outputs to where the split layout puts them (`parts`: the frames of
/// train, val, test) and records the new paths. Files already in place are left alone, so a
/// default build's files and manifest are exactly as before.
///
/// # Errors
/// A recorded path outside `out` ([`IoError::UnsafePath`]) or a move that fails.
pub(crate) fn place_frames(
    out: &Path,
    manifest: &mut Manifest,
    parts: &[Vec<u32>; 3],
) -> Result<(), DatasetError> {
    let cfg = manifest.settings.config.clone();
    let n_variants = cfg.variants.len();
    let listed_in = out.join(MANIFEST_NAME);
    for f in &mut manifest.frames {
        let Some(split) = parts.iter().position(|p| p.binary_search(&f.frame).is_ok()) else {
            continue;
        };
        let files = frame_files(cfg.layout, f.frame);
        // A densified build's fifth output, the fill mask, moves with the others.
        let files: Vec<String> = files
            .into_iter()
            .chain([fill_file(cfg.layout, f.frame)])
            .collect();
        for vr in &mut f.variants {
            let prefix = tree_root(Path::new(""), vr.variant, n_variants);
            let prefix = prefix.to_string_lossy();
            for (o, file) in vr.outputs.iter_mut().zip(&files) {
                let rel = in_split(cfg.split_layout, split, file);
                let target = if prefix.is_empty() {
                    rel
                } else {
                    format!("{prefix}/{rel}")
                };
                if o.path == target {
                    continue;
                }
                let src = listed_under(out, &o.path, &listed_in)?;
                let dst = under(out, &target);
                if let Some(dir) = dst.parent() {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| IoError::os("create directory", dir, e))?;
                }
                std::fs::rename(&src, &dst).map_err(|e| IoError::os("move", &src, e))?;
                o.path = target;
            }
        }
    }
    if cfg.split_layout == SplitLayout::Folders {
        remove_empty_single_tree(out, cfg.layout, &cfg.variants);
    }
    Ok(())
}

/// Removes the one tree's folders once the frames have moved out (only folders left empty:
/// anything else in them stays).
fn remove_empty_single_tree(out: &Path, layout: Layout, variants: &[super::Variant]) {
    for &v in variants {
        let root = tree_root(out, v, variants.len());
        // The fill mask's folder too (a densified build's).
        for f in frame_files(layout, 0)
            .into_iter()
            .chain([fill_file(layout, 0)])
        {
            let mut dir = under(&root, &f).parent().map(Path::to_path_buf);
            while let Some(d) = dir.filter(|d| *d != root) {
                if std::fs::remove_dir(&d).is_err() {
                    break;
                }
                dir = d.parent().map(Path::to_path_buf);
            }
        }
    }
}
