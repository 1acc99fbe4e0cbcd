//! Calibration files: `rig.json`, board specs, and the formats a rig is imported from and
//! exported to (OpenCV FileStorage YAML/XML, ROS `camera_info`, KITTI, mrcal).

pub(super) mod board_file;
pub(super) mod file;
#[cfg(test)]
mod formats_tests;
pub(super) mod kitti;
pub(super) mod kitti_object;
pub(super) mod kitti_raw;
pub(super) mod mrcal_cameramodel;
pub(super) mod opencv_nodes;
pub(super) mod opencv_rig;
pub(super) mod opencv_stereo_export;
pub(super) mod opencv_storage;
pub(super) mod opencv_xml_parse;
pub(super) mod opencv_yaml_parse;
pub(super) mod opencv_yaml_write;
pub(super) mod rig_file;
pub(super) mod ros_camera_info;
pub(super) mod ros_rig;
