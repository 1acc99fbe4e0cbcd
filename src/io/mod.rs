//! The only module that reads or writes bytes: images, disparity maps, point clouds and
//! calibration files.
//!
//! Readers check every size a header claims against the bytes actually present before they
//! allocate, and every error names the file and what is wrong with it. Writers write to a
//! temporary name beside the target and rename it into place, so no partial file is left behind.

mod atomic;
pub mod board_file;
pub mod calib_file;
#[cfg(test)]
mod calib_formats_tests;
pub mod capture_extract;
mod capture_extract_assembly;
pub mod capture_extract_cloud;
mod capture_extract_recording;
mod cloud_fields;
mod cloud_file;
mod dir_listing;
mod disparity_file;
mod disparity_kitti;
mod error;
mod fruit_csv;
mod image_file;
mod kitti_bin;
mod kitti_calib;
mod kitti_calib_object;
mod kitti_calib_raw;
mod labels_coco;
mod labels_voc;
mod labels_yolo;
pub mod lvx;
pub mod lvx_packets;
mod lzf;
pub mod mcap_read;
mod mrcal_cameramodel;
mod opencv_rig;
mod opencv_stereo_export;
mod opencv_storage;
mod opencv_xml_parse;
mod opencv_yaml_parse;
mod opencv_yaml_write;
mod pcd_header;
mod pcd_read;
mod pcd_write;
mod pfm;
mod ply_read;
mod ply_write;
pub mod provenance;
pub mod recording;
pub mod recording_pairing;
pub mod rig_file;
pub mod ros;
mod ros_camera_info;
mod ros_rig;
pub mod rosbag_read;

pub use atomic::write_atomic;
pub use board_file::{board_from_json, read_board};
pub use calib_file::{CalibFormat, read_calibration, write_calibration};
pub use capture_extract::{ExtractOptions, ExtractReport, capture_extract};
pub use cloud_file::{
    CloudFileInfo, CloudFormat, CloudWriteOptions, PcdViewpoint, read_cloud, write_cloud,
};
pub use dir_listing::list_files;
pub use disparity_file::{DisparityFormat, read_disparity, write_disparity};
pub use disparity_kitti::{
    KittiOverflow, KittiOverflowError, disparity_from_kitti_values, kitti_values_from_disparity,
    read_kitti_disparity, write_kitti_disparity,
};
pub use error::IoError;
pub use fruit_csv::{
    FRUIT_CSV_HEADER, FruitRow, fruit_csv_text, parse_fruit_csv, read_fruit_csv, write_fruit_csv,
};
pub(crate) use image_file::encode_image;
pub use image_file::read_image_size;
pub use image_file::{JPEG_QUALITY, MAX_DECODED_BYTES, MAX_IMAGE_SIDE_PX, read_image, write_image};
pub use kitti_bin::{decode_kitti_bin, encode_kitti_bin, read_kitti_bin, write_kitti_bin};
pub use kitti_calib_object::{
    KITTI_OBJECT_HEIGHT_PX, KITTI_OBJECT_WIDTH_PX, KittiExportError, kitti_object_calib_from_rig,
    parse_kitti_object_calib, read_kitti_object_calib, write_kitti_object_calib,
};
pub use kitti_calib_raw::{parse_kitti_raw_calib, read_kitti_raw_calib};
pub use labels_coco::{
    CocoAnnotation, CocoCategory, CocoDetection, CocoGt, CocoImage, check_coco_results,
    parse_coco_gt, parse_coco_results, read_coco_gt, read_coco_results,
};
pub use labels_voc::{
    VocAnnotation, VocObject, parse_voc_xml, read_voc_xml, voc_xml_text, write_voc_xml,
};
pub use labels_yolo::read_class_names;
pub use labels_yolo::{
    YoloLabel, parse_yolo_labels, read_yolo_labels, write_yolo_labels, yolo_labels_text,
};
pub use mrcal_cameramodel::{MrcalCamera, parse_mrcal_cameramodel, rig_from_mrcal};
pub use opencv_rig::{
    LengthUnit, MAX_BASELINE_M, OpenCvReadOptions, opencv_storage_from_rig, opencv_yaml_from_rig,
    read_opencv_rig, read_opencv_rig_split, rig_from_opencv_storage, write_opencv_rig,
};
pub use opencv_stereo_export::{opencv_stereo_yaml, write_opencv_stereo};
pub use opencv_storage::{
    FsMap, FsMatrix, FsNode, FsScalar, looks_like_opencv_storage, parse_opencv_storage,
    read_opencv_storage,
};
pub use opencv_yaml_write::{format_opencv_double, opencv_yaml_from_storage};
pub use pcd_header::PcdEncoding;
pub use pcd_read::{decode_pcd, read_pcd};
pub use pcd_write::{encode_pcd, write_pcd};
pub use pfm::{
    PfmImage, disparity_from_pfm, encode_pfm_disparity, parse_pfm, read_pfm, read_pfm_disparity,
    write_pfm_disparity,
};
pub use ply_read::{PlyEncoding, decode_ply, read_ply};
pub use ply_write::{encode_ply, write_ply};
pub use provenance::Provenance;
pub use rig_file::{read_rig, rig_from_json, write_rig};
pub use ros_camera_info::{
    RosCameraInfo, looks_like_ros_camera_info, parse_ros_camera_info, read_ros_camera_info,
    ros_camera_info_yaml,
};
pub use ros_rig::{
    RosExportError, Side, camera_info_from_rig, read_ros_rig_pair, rig_from_ros_pair,
    rig_from_ros_single, ros_camera_info_from_rig, write_ros_camera_info,
};
