//! Point cloud files: PCD (with its LZF compression), PLY and KITTI `.bin`, and the field
//! mapping they share.

pub(super) mod fields;
pub(super) mod file;
pub(super) mod kitti_bin;
pub(super) mod lzf;
pub(super) mod pcd_header;
pub(super) mod pcd_read;
pub(super) mod pcd_write;
pub(super) mod ply_read;
pub(super) mod ply_write;
