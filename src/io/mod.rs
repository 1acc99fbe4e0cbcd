//! The only module that reads or writes bytes: images, disparity maps, point clouds and
//! calibration files.
//!
//! Readers check every size a header claims against the bytes actually present before they
//! allocate, and every error names the file and what is wrong with it. Writers write to a
//! temporary name beside the target and rename it into place, so no partial file is left behind.

mod atomic;
#[cfg(test)]
mod calib_formats_tests;
mod error;
mod opencv_rig;
mod opencv_storage;
mod opencv_xml_parse;
mod opencv_yaml_parse;
mod opencv_yaml_write;
mod ros_camera_info;
mod ros_rig;

pub use atomic::write_atomic;
pub use error::IoError;
pub use opencv_rig::{
    LengthUnit, MAX_BASELINE_M, OpenCvReadOptions, opencv_storage_from_rig, opencv_yaml_from_rig,
    q_from_projections, read_opencv_rig, read_opencv_rig_split, rig_from_opencv_storage,
    write_opencv_rig,
};
pub use opencv_storage::{
    FsMap, FsMatrix, FsNode, FsScalar, looks_like_opencv_storage, parse_opencv_storage,
    read_opencv_storage,
};
pub use opencv_yaml_write::{format_opencv_double, opencv_yaml_from_storage};
pub use ros_camera_info::{
    RosCameraInfo, looks_like_ros_camera_info, parse_ros_camera_info, read_ros_camera_info,
    ros_camera_info_yaml,
};
pub use ros_rig::{
    RosExportError, Side, camera_info_from_rig, read_ros_rig_pair, rig_from_ros_pair,
    rig_from_ros_single, ros_camera_info_from_rig, write_ros_camera_info,
};
