//! Calibration files of every supported format: recognition by content, reading into a
//! [`Rig`] and writing from one.

use std::path::Path;

use super::IoError;
use super::provenance::Provenance;
use super::rig_file::{self, RIG_SCHEMA};
use crate::camera::Rig;

/// A calibration file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum CalibFormat {
    /// `rig.json`, schema `lidarstereo/rig/v1`.
    Rig,
}

impl CalibFormat {
    /// The name used on the command line and in `inspect`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rig => "rig",
        }
    }
}

/// Recognises a calibration file's format from its first bytes.
#[must_use]
pub fn sniff_calib_format(bytes: &[u8]) -> Option<CalibFormat> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]);
    if head.trim_start().starts_with('{') && head.contains(RIG_SCHEMA) {
        return Some(CalibFormat::Rig);
    }
    None
}

/// Reads a calibration file of any supported format.
///
/// # Errors
/// [`IoError::UnknownFormat`] when the content is not recognised, else the format's errors.
pub fn read_calibration(path: &Path) -> Result<(Rig, CalibFormat), IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    match sniff_calib_format(&bytes) {
        Some(CalibFormat::Rig) => Ok((rig_file::rig_from_json(&bytes, path)?.0, CalibFormat::Rig)),
        None => Err(IoError::UnknownFormat {
            reason: format!("not a calibration file this tool reads (expected {RIG_SCHEMA})"),
            path: path.to_path_buf(),
        }),
    }
}

/// Writes a rig in the given format.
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
    }
}
