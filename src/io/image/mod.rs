//! Image files: PNG and JPEG, PFM, and disparity maps (KITTI 16-bit PNG or PFM by extension).

pub(super) mod disparity_file;
pub(super) mod disparity_kitti;
pub(super) mod file;
pub(super) mod pfm;
pub(super) mod png_compression;
