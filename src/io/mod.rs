//! The only module that reads or writes bytes: images, disparity maps, point clouds and
//! calibration files.
//!
//! Readers check every size a header claims against the bytes actually present before they
//! allocate, and every error names the file and what is wrong with it. Writers write to a
//! temporary name beside the target and rename it into place, so no partial file is left behind.

mod atomic;
mod calib;
mod cloud;
mod dir_listing;
mod error;
mod image;
mod labels;
mod provenance;
mod recording;
mod rel_path;

pub use self::image::disparity_file::{DisparityFormat, read_disparity, write_disparity};
pub use self::image::disparity_kitti::{
    KittiOverflow, KittiOverflowError, disparity_from_kitti_values, kitti_values_from_disparity,
    read_kitti_disparity, write_kitti_disparity,
};
pub(crate) use self::image::file::encode_image;
pub use self::image::file::read_image_size;
pub use self::image::file::{
    JPEG_QUALITY, MAX_DECODED_BYTES, MAX_IMAGE_SIDE_PX, read_image, write_image,
};
pub use self::image::pfm::{
    PfmImage, disparity_from_pfm, encode_pfm_disparity, parse_pfm, read_pfm, read_pfm_disparity,
    write_pfm_disparity,
};
pub use self::image::png_compression::{PngCompression, png_compression, set_png_compression};
pub use atomic::write_atomic;
pub use calib::board_file::{board_from_json, read_board};
pub use calib::file::{CalibFormat, read_calibration, write_calibration};
pub use calib::file::{CalibReadOptions, sniff_calib_format};
pub use calib::kitti_object::{
    KITTI_OBJECT_HEIGHT_PX, KITTI_OBJECT_WIDTH_PX, KittiExportError, kitti_object_calib_from_rig,
    parse_kitti_object_calib, read_kitti_object_calib, write_kitti_object_calib,
};
pub use calib::kitti_raw::{parse_kitti_raw_calib, read_kitti_raw_calib};
pub use calib::mrcal_cameramodel::{MrcalCamera, parse_mrcal_cameramodel, rig_from_mrcal};
pub use calib::opencv_nodes::{FsMap, FsMatrix, FsNode, FsScalar};
pub use calib::opencv_rig::{
    LengthUnit, MAX_BASELINE_M, OpenCvReadOptions, opencv_storage_from_rig, opencv_yaml_from_rig,
    read_opencv_rig, read_opencv_rig_split, rig_from_opencv_storage, write_opencv_rig,
};
pub use calib::opencv_stereo_export::{opencv_stereo_yaml, write_opencv_stereo};
pub use calib::opencv_storage::{
    looks_like_opencv_storage, parse_opencv_storage, read_opencv_storage,
};
pub use calib::opencv_yaml_write::{format_opencv_double, opencv_yaml_from_storage};
pub use calib::rig_file::{
    CameraFile, CamerasFile, RIG_SCHEMA, RectificationFile, RigFile, TransformFile, rig_to_json,
};
pub use calib::rig_file::{read_rig, rig_from_json, write_rig};
pub use calib::ros_camera_info::{
    RosCameraInfo, looks_like_ros_camera_info, parse_ros_camera_info, read_ros_camera_info,
    ros_camera_info_yaml,
};
pub use calib::ros_rig::{
    RosExportError, camera_info_from_rig, read_ros_rig_pair, rig_from_ros_pair,
    rig_from_ros_single, ros_camera_info_from_rig, write_ros_camera_info,
};
pub use cloud::file::{
    CloudFileInfo, CloudFormat, CloudWriteOptions, PcdViewpoint, read_cloud, write_cloud,
};
pub use cloud::kitti_bin::{decode_kitti_bin, encode_kitti_bin, read_kitti_bin, write_kitti_bin};
pub use cloud::pcd_header::PcdEncoding;
pub use cloud::pcd_read::{decode_pcd, read_pcd};
pub use cloud::pcd_write::{encode_pcd, write_pcd};
pub use cloud::ply_read::{PlyEncoding, decode_ply, read_ply};
pub use cloud::ply_write::{encode_ply, write_ply};
pub use dir_listing::list_files;
pub use error::IoError;
pub use labels::coco::{
    CocoAnnotation, CocoCategory, CocoDetection, CocoGt, CocoImage, check_coco_results,
    parse_coco_gt, parse_coco_results, read_coco_gt, read_coco_results,
};
pub use labels::fruit_csv::{
    FRUIT_CSV_HEADER, FruitRow, fruit_csv_text, parse_fruit_csv, read_fruit_csv, write_fruit_csv,
};
pub use labels::voc::{
    VocAnnotation, VocObject, parse_voc_xml, read_voc_xml, voc_xml_text, write_voc_xml,
};
pub use labels::yolo::read_class_names;
pub use labels::yolo::{
    YoloLabel, parse_yolo_labels, read_yolo_labels, write_yolo_labels, yolo_labels_text,
};
pub use provenance::Provenance;
pub use provenance::{InputHash, sha256_file, tool_version};
pub use recording::lvx::{
    LvxCounts, LvxDevice, LvxFrame, LvxHeader, LvxReader, LvxSummary, LvxVersion, looks_like_lvx,
    lvx_summary, read_lvx,
};
pub use recording::lvx_packets::LvxPoints;
pub use recording::mcap_read::{McapMessages, looks_like_mcap, mcap_topics, read_mcap};
pub use recording::messages::{
    RawMessage, ReadOptions, SkipReport, TopicInfo, TopicMeta, message_error,
};
/// ROS message types and their decoding, kept as a namespace of its own: the names
/// (`Value`, `MsgHeader`, `Stamp`) are ROS's and would be vague at the top of `io`.
pub use recording::ros;
pub use recording::rosbag_read::{BagMessages, looks_like_rosbag, read_rosbag, rosbag_topics};
pub use rel_path::{check_relative, join_relative};
// The format names errors use, for `capture` extraction's own errors about the same files.
pub(crate) use recording::mcap_read::FORMAT as MCAP_FORMAT;
pub(crate) use recording::rosbag_read::FORMAT as ROSBAG_FORMAT;
