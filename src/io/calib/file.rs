//! Calibration files of every supported format: recognition by content, reading into a
//! [`Rig`] and writing from one.

use std::path::{Path, PathBuf};

use crate::camera::Rig;
use crate::camera::Side;
use crate::io::IoError;
use crate::io::calib::kitti_object::{
    KITTI_OBJECT_HEIGHT_PX, KITTI_OBJECT_WIDTH_PX, parse_kitti_object_calib,
    write_kitti_object_calib,
};
use crate::io::calib::kitti_raw::parse_kitti_raw_calib;
use crate::io::calib::mrcal_cameramodel::{
    looks_like_mrcal_cameramodel, parse_mrcal_cameramodel, rig_from_mrcal,
};
use crate::io::calib::opencv_rig::{
    LengthUnit, OpenCvReadOptions, read_opencv_rig_split, rig_from_opencv_storage, write_opencv_rig,
};
use crate::io::calib::opencv_storage::{
    looks_like_opencv_storage, parse_opencv_storage, read_calibration_text,
};
use crate::io::calib::rig_file::{self, RIG_SCHEMA};
use crate::io::calib::ros_camera_info::{
    looks_like_ros_camera_info, parse_ros_camera_info, read_ros_camera_info,
};
use crate::io::calib::ros_rig::{rig_from_ros_pair, rig_from_ros_single, write_ros_camera_info};
use crate::io::provenance::Provenance;

/// A calibration file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum CalibFormat {
    /// `rig.json`, schema `lidarstereo/rig/v1`.
    Rig,
    /// KITTI object-benchmark `calib/*.txt` (`P0:` … `Tr_velo_to_cam:`).
    KittiObject,
    /// KITTI raw `calib_cam_to_cam.txt` (with `calib_velo_to_cam.txt` beside it).
    KittiRaw,
    /// OpenCV FileStorage YAML or XML (`M1 D1 M2 D2 R T R1 R2 P1 P2 Q`).
    Opencv,
    /// ROS `camera_info` YAML (one file per camera).
    Ros,
    /// mrcal `.cameramodel` (one file per camera; OpenCV-family and pinhole models).
    Mrcal,
}

impl CalibFormat {
    /// The name used on the command line and in `inspect`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rig => "rig",
            Self::KittiObject => "kitti-object",
            Self::KittiRaw => "kitti-raw",
            Self::Opencv => "opencv",
            Self::Ros => "ros",
            Self::Mrcal => "mrcal",
        }
    }
}

/// What a reader may need beyond the file itself.
#[derive(Clone, Debug, Default)]
pub struct CalibReadOptions {
    /// Image size for formats that do not carry one (KITTI object calib: default 1242×375).
    pub image_size_px: Option<(u32, u32)>,
    /// The LiDAR file of a KITTI raw calibration (default: `calib_velo_to_cam.txt` beside it,
    /// when present).
    pub lidar_file: Option<PathBuf>,
    /// The second file of a two-file calibration: the right camera's ROS `camera_info`, or the
    /// `extrinsics.yml` of OpenCV's `stereo_calib` sample.
    pub second_file: Option<PathBuf>,
    /// The unit of OpenCV translations (that of the square size used in calibration).
    pub opencv_length_unit: LengthUnit,
}

/// A KITTI line: `KEY: n n n …` with only numbers after the key.
fn has_numeric_line(text: &str, key: &str) -> bool {
    text.lines().any(|l| {
        l.trim_start().strip_prefix(key).is_some_and(|rest| {
            let mut values = rest.split_whitespace().peekable();
            values.peek().is_some() && values.all(|v| v.parse::<f64>().is_ok())
        })
    })
}

/// Recognises a calibration file's format from its content.
#[must_use]
pub fn sniff_calib_format(bytes: &[u8]) -> Option<CalibFormat> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(16 * 1024)]);
    if head.trim_start().starts_with('{') && head.contains(RIG_SCHEMA) {
        return Some(CalibFormat::Rig);
    }
    if looks_like_mrcal_cameramodel(&head) {
        return Some(CalibFormat::Mrcal);
    }
    if has_numeric_line(&head, "P_rect_02:") {
        return Some(CalibFormat::KittiRaw);
    }
    if has_numeric_line(&head, "P2:") {
        return Some(CalibFormat::KittiObject);
    }
    // ROS first: ROS 1 files written by cvWrite also look like FileStorage.
    if looks_like_ros_camera_info(bytes) {
        return Some(CalibFormat::Ros);
    }
    if looks_like_opencv_storage(bytes) {
        return Some(CalibFormat::Opencv);
    }
    None
}

/// Reads a calibration file of any supported format.
///
/// # Errors
/// [`IoError::UnknownFormat`] when the content is not recognised, else the format's errors.
pub fn read_calibration(
    path: &Path,
    options: &CalibReadOptions,
) -> Result<(Rig, CalibFormat), IoError> {
    // One read, size-capped: the sniffer and the parsers share the text.
    let text = read_calibration_text(path, "calibration")?;
    let format = sniff_calib_format(text.as_bytes()).ok_or_else(|| IoError::UnknownFormat {
        reason: format!(
            "not a calibration file this tool reads ({RIG_SCHEMA}, OpenCV FileStorage, ROS camera_info, KITTI calib, mrcal cameramodel)"
        ),
        path: path.to_path_buf(),
    })?;
    let rig = match format {
        CalibFormat::Rig => rig_file::rig_from_json(text.as_bytes(), path)?.0,
        CalibFormat::KittiObject => {
            let (w, h) = options
                .image_size_px
                .unwrap_or((KITTI_OBJECT_WIDTH_PX, KITTI_OBJECT_HEIGHT_PX));
            parse_kitti_object_calib(&text, path, w, h)?
        }
        CalibFormat::KittiRaw => {
            let sibling = path.with_file_name("calib_velo_to_cam.txt");
            let lidar = options
                .lidar_file
                .clone()
                .or_else(|| sibling.is_file().then_some(sibling));
            let lidar_text = lidar
                .as_deref()
                .map(|p| read_calibration_text(p, "KITTI velo_to_cam"))
                .transpose()?;
            parse_kitti_raw_calib(&text, path, lidar_text.as_deref().zip(lidar.as_deref()))?
        }
        CalibFormat::Opencv => {
            let opts = OpenCvReadOptions {
                length_unit: options.opencv_length_unit,
                image_size_px: options.image_size_px,
            };
            match &options.second_file {
                // The split reader also checks that no key is in both files.
                Some(extrinsics) => read_opencv_rig_split(path, extrinsics, &opts)?,
                None => {
                    rig_from_opencv_storage(&[(&parse_opencv_storage(&text, path)?, path)], &opts)?
                }
            }
        }
        CalibFormat::Ros => {
            let left = parse_ros_camera_info(&text, path)?;
            match &options.second_file {
                Some(right) => rig_from_ros_pair(&left, &read_ros_camera_info(right)?)?,
                None => rig_from_ros_single(&left)?,
            }
        }
        CalibFormat::Mrcal => {
            let left = parse_mrcal_cameramodel(&text, path)?;
            let right = match &options.second_file {
                Some(p) => Some(parse_mrcal_cameramodel(
                    &read_calibration_text(p, "mrcal cameramodel")?,
                    p,
                )?),
                None => None,
            };
            rig_from_mrcal(&left, right.as_ref())
        }
    };
    if let Some(reason) = oversized(&rig) {
        return Err(IoError::format(format.name(), path, None, reason));
    }
    Ok((rig, format))
}

/// Why the rig's image or rectification size is beyond what the tool allocates, if it is:
/// every image and map it leads to is sized by these.
fn oversized(rig: &Rig) -> Option<String> {
    let cams = [Some(&rig.left), rig.right.as_ref()];
    let sizes = cams
        .into_iter()
        .flatten()
        .map(|c| ("camera", c.width, c.height))
        .chain(rig.rectification.map(|r| ("rectified", r.width, r.height)));
    for (what, w, h) in sizes {
        if !crate::camera::map_size_fits(w, h) {
            return Some(format!(
                "{what} image size {w}x{h} is empty or over {} pixels",
                crate::camera::MAX_MAP_PIXELS
            ));
        }
    }
    None
}

/// Writes a rig in the given format. Formats without provenance fields (KITTI, OpenCV, ROS)
/// get none. A stereo rig in ROS format is two files: `path` must then be a directory, which
/// receives `left.yaml` and `right.yaml` (the names ROS stereo drivers' `camera_info_url`s use).
///
/// # Errors
/// [`IoError`] when the rig cannot be expressed in the format or the file cannot be written.
pub fn write_calibration(
    path: &Path,
    rig: &Rig,
    format: CalibFormat,
    provenance: Provenance,
) -> Result<(), IoError> {
    // A file the readers would refuse is not written.
    if let Some(reason) = oversized(rig) {
        return Err(IoError::Unrepresentable {
            format: format.name(),
            reason,
            path: path.to_path_buf(),
        });
    }
    match format {
        CalibFormat::Rig => rig_file::write_rig(path, rig, Some(provenance)),
        CalibFormat::KittiObject => write_kitti_object_calib(path, rig),
        CalibFormat::Opencv => write_opencv_rig(path, rig),
        CalibFormat::Ros if rig.right.is_some() => {
            if !path.is_dir() {
                return Err(IoError::Unrepresentable {
                    format: "ROS camera_info",
                    reason: "a stereo rig is two camera_info files; give an existing directory as the output".into(),
                    path: path.to_path_buf(),
                });
            }
            write_ros_camera_info(&path.join("left.yaml"), rig, Side::Left)?;
            write_ros_camera_info(&path.join("right.yaml"), rig, Side::Right)
        }
        CalibFormat::Ros => write_ros_camera_info(path, rig, Side::Left),
        CalibFormat::Mrcal => Err(IoError::Unrepresentable {
            format: "mrcal cameramodel",
            reason: "writing .cameramodel is not supported".into(),
            path: path.to_path_buf(),
        }),
        CalibFormat::KittiRaw => Err(IoError::Unrepresentable {
            format: "KITTI raw calibration",
            reason: "writing KITTI raw calibration is not supported; write the object format (--to kitti)".into(),
            path: path.to_path_buf(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniffs_each_format() {
        assert_eq!(
            sniff_calib_format(b"{\"schema\": \"lidarstereo/rig/v1\"}"),
            Some(CalibFormat::Rig)
        );
        assert_eq!(
            sniff_calib_format(b"calib_time: x\nP_rect_02: 1 2 3"),
            Some(CalibFormat::KittiRaw)
        );
        assert_eq!(
            sniff_calib_format(b"P0: 1\nP1: 1\nP2: 1"),
            Some(CalibFormat::KittiObject)
        );
        assert_eq!(sniff_calib_format(b"hello"), None);
    }
}
