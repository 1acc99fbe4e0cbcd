//! Calibration files of every supported format: recognition by content, reading into a
//! [`Rig`] and writing from one.

use std::path::{Path, PathBuf};

use super::IoError;
use super::kitti_calib_object::{
    KITTI_OBJECT_HEIGHT_PX, KITTI_OBJECT_WIDTH_PX, read_kitti_object_calib,
    write_kitti_object_calib,
};
use super::kitti_calib_raw::read_kitti_raw_calib;
use super::provenance::Provenance;
use super::rig_file::{self, RIG_SCHEMA};
use crate::camera::Rig;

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
}

impl CalibFormat {
    /// The name used on the command line and in `inspect`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rig => "rig",
            Self::KittiObject => "kitti-object",
            Self::KittiRaw => "kitti-raw",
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
}

fn has_line_starting(text: &str, key: &str) -> bool {
    text.lines().any(|l| l.trim_start().starts_with(key))
}

/// Recognises a calibration file's format from its content.
#[must_use]
pub fn sniff_calib_format(bytes: &[u8]) -> Option<CalibFormat> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(16 * 1024)]);
    if head.trim_start().starts_with('{') && head.contains(RIG_SCHEMA) {
        return Some(CalibFormat::Rig);
    }
    if has_line_starting(&head, "P_rect_02:") {
        return Some(CalibFormat::KittiRaw);
    }
    if has_line_starting(&head, "P2:") {
        return Some(CalibFormat::KittiObject);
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
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    let format = sniff_calib_format(&bytes).ok_or_else(|| IoError::UnknownFormat {
        reason: format!("not a calibration file this tool reads ({RIG_SCHEMA}, KITTI calib)"),
        path: path.to_path_buf(),
    })?;
    let rig = match format {
        CalibFormat::Rig => rig_file::rig_from_json(&bytes, path)?.0,
        CalibFormat::KittiObject => {
            let (w, h) = options
                .image_size_px
                .unwrap_or((KITTI_OBJECT_WIDTH_PX, KITTI_OBJECT_HEIGHT_PX));
            read_kitti_object_calib(path, w, h)?
        }
        CalibFormat::KittiRaw => {
            let sibling = path.with_file_name("calib_velo_to_cam.txt");
            let lidar = options
                .lidar_file
                .clone()
                .or_else(|| sibling.is_file().then_some(sibling));
            read_kitti_raw_calib(path, lidar.as_deref())?
        }
    };
    Ok((rig, format))
}

/// Writes a rig in the given format. Formats without provenance fields (KITTI) get none.
///
/// # Errors
/// [`IoError`] when the rig cannot be expressed in the format or the file cannot be written.
pub fn write_calibration(
    path: &Path,
    rig: &Rig,
    format: CalibFormat,
    provenance: Provenance,
) -> Result<(), IoError> {
    match format {
        CalibFormat::Rig => rig_file::write_rig(path, rig, Some(provenance)),
        CalibFormat::KittiObject => write_kitti_object_calib(path, rig),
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
