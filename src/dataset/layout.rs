//! Where each file of a frame goes.

use std::path::{Path, PathBuf};

use super::{Layout, Variant};

/// `000042`: the frame's six-digit number.
#[must_use]
pub fn frame_name(frame: u32) -> String {
    format!("{frame:06}")
}

/// The tree of a variant: `OUT` for a single-variant build, `OUT/<variant>` otherwise.
#[must_use]
pub fn tree_root(out: &Path, variant: Variant, variants: usize) -> PathBuf {
    if variants > 1 {
        out.join(variant.name())
    } else {
        out.to_path_buf()
    }
}

/// The four files of a frame, relative to its tree: left, right, disparity (occ), disparity
/// (noc).
#[must_use]
pub(crate) fn frame_files(layout: Layout, frame: u32) -> [String; 4] {
    let n = frame_name(frame);
    match layout {
        Layout::Kitti => [
            format!("training/image_2/{n}_10.png"),
            format!("training/image_3/{n}_10.png"),
            format!("training/disp_occ_0/{n}_10.png"),
            format!("training/disp_noc_0/{n}_10.png"),
        ],
        Layout::Sceneflow => [
            format!("frames_cleanpass/left/{n}.png"),
            format!("frames_cleanpass/right/{n}.png"),
            format!("disparity/left/{n}.pfm"),
            format!("disparity_noc/left/{n}.pfm"),
        ],
    }
}

/// The mask of a frame's densified pixels (255: filled, 0: from points or none), relative to
/// its tree; written only by a build with the densification.
#[must_use]
pub(crate) fn fill_file(layout: Layout, frame: u32) -> String {
    let n = frame_name(frame);
    match layout {
        Layout::Kitti => format!("training/disp_fill_0/{n}_10.png"),
        Layout::Sceneflow => format!("disparity_fill/left/{n}.png"),
    }
}

/// Path of `rel`, a `/`-separated relative path read from the manifest `listed_in`, under
/// `root`: checked to be a plain relative path that stays under `root`.
pub(crate) fn listed_under(
    root: &Path,
    rel: &str,
    listed_in: &Path,
) -> Result<PathBuf, crate::io::IoError> {
    crate::io::join_relative(root, rel, listed_in)
}

/// Path of `rel` (a `/`-separated relative path this crate made) under `root`.
#[must_use]
pub(crate) fn under(root: &Path, rel: &str) -> PathBuf {
    rel.split('/').fold(root.to_path_buf(), |p, c| p.join(c))
}
