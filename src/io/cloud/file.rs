//! Point cloud files by extension: `.pcd`, `.ply`, `.bin` (KITTI velodyne), and the description
//! of a file that readers return beside the cloud.

use std::path::Path;

use serde::Serialize;

use crate::cloud::PointCloud;
use crate::io::{IoError, PcdEncoding, PlyEncoding};

/// A point cloud file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CloudFormat {
    /// PCL's Point Cloud Data, `.pcd`.
    Pcd,
    /// Stanford polygon file, `.ply`.
    Ply,
    /// KITTI velodyne scan, `.bin`: little-endian f32 `x y z reflectance` records.
    KittiBin,
}

impl CloudFormat {
    /// The format for a file name's extension (case-insensitive); `None` when unknown.
    #[must_use]
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "pcd" => Some(Self::Pcd),
            "ply" => Some(Self::Ply),
            "bin" => Some(Self::KittiBin),
            _ => None,
        }
    }

    /// The name used in descriptions and JSON: `pcd`, `ply`, `kitti_bin`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Pcd => "pcd",
            Self::Ply => "ply",
            Self::KittiBin => "kitti-bin",
        }
    }
}

/// A PCD file's `VIEWPOINT`: the acquisition pose it records. Stored, never applied to the
/// points (PCL does not apply it either when loading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PcdViewpoint {
    /// `tx ty tz`.
    pub translation_m: [f64; 3],
    /// `qw qx qy qz`.
    pub rotation_wxyz: [f64; 4],
}

/// What a point cloud file holds, as its header describes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CloudFileInfo {
    /// The file format.
    pub format: CloudFormat,
    /// The data encoding as the file names it: PCD `ascii` | `binary` | `binary_compressed`,
    /// PLY `ascii` | `binary_little_endian` | `binary_big_endian`, KITTI `binary`.
    pub encoding: String,
    /// The format version the file states (PCD `VERSION`, PLY `format … 1.0`), if any.
    pub version: Option<String>,
    /// The point fields in file order (PLY: the `vertex` properties), PCD `_` padding left out.
    pub fields: Vec<String>,
    /// Organised width (the number of points when unorganised).
    pub width: u32,
    /// Organised height (1 when unorganised).
    pub height: u32,
    /// The number of points.
    pub points: usize,
    /// The field read as intensity, if any.
    pub intensity_field: Option<String>,
    /// The field read as time, if any.
    pub time_field: Option<String>,
    /// The unit the time field was stored in (`s` or `ns`); `time_s` is always seconds.
    pub time_unit: Option<&'static str>,
    /// The field read as ring, if any.
    pub ring_field: Option<String>,
    /// PCD only: the `VIEWPOINT` line (not applied).
    pub viewpoint: Option<PcdViewpoint>,
}

/// How [`write_cloud`] encodes each format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CloudWriteOptions {
    /// The encoding of `.pcd` files (default binary).
    pub pcd: PcdEncoding,
    /// The encoding of `.ply` files (default binary little-endian).
    pub ply: PlyEncoding,
}

/// Reads the whole file.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::os("read", path, e))
}

/// Reads a point cloud, choosing the format by the file's extension.
///
/// # Errors
/// [`IoError::UnknownFormat`] for an extension other than `.pcd`, `.ply`, `.bin`; otherwise
/// the reader's errors.
pub fn read_cloud(path: &Path) -> Result<(PointCloud, CloudFileInfo), IoError> {
    let format = format_of(path)?;
    let bytes = read_bytes(path)?;
    match format {
        CloudFormat::Pcd => crate::io::decode_pcd(&bytes, path),
        CloudFormat::Ply => crate::io::decode_ply(&bytes, path),
        CloudFormat::KittiBin => crate::io::decode_kitti_bin(&bytes, path),
    }
}

/// Writes a point cloud atomically, choosing the format by the file's extension.
///
/// KITTI `.bin` keeps only `x y z` and intensity (0 where the cloud has none); PLY and KITTI
/// keep no organised shape.
///
/// # Errors
/// [`IoError::UnknownFormat`] for an unknown extension, [`IoError::Unrepresentable`] when the
/// cloud is too large for the format, [`IoError::Os`] when writing fails.
pub fn write_cloud(
    path: &Path,
    cloud: &PointCloud,
    options: &CloudWriteOptions,
) -> Result<(), IoError> {
    match format_of(path)? {
        CloudFormat::Pcd => crate::io::write_pcd(path, cloud, options.pcd),
        CloudFormat::Ply => crate::io::write_ply(path, cloud, options.ply),
        CloudFormat::KittiBin => crate::io::write_kitti_bin(path, cloud),
    }
}

fn format_of(path: &Path) -> Result<CloudFormat, IoError> {
    CloudFormat::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        reason: format!(
            "extension {:?} is not a point cloud format (.pcd .ply .bin)",
            path.extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        path: path.to_path_buf(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatches_by_extension_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let cloud = PointCloud::from_xyz(vec![[1.0, 2.0, 3.0], [-1.5, 0.25, f32::NAN]])
            .unwrap()
            .with_intensity(vec![7.0, 255.0])
            .unwrap();
        for (name, format) in [
            ("a.pcd", CloudFormat::Pcd),
            ("b.PLY", CloudFormat::Ply),
            ("c.bin", CloudFormat::KittiBin),
        ] {
            let p = dir.path().join(name);
            write_cloud(&p, &cloud, &CloudWriteOptions::default()).unwrap();
            let (back, info) = read_cloud(&p).unwrap();
            assert_eq!(info.format, format);
            assert_eq!(info.points, 2);
            assert_eq!(back.intensity(), cloud.intensity());
            assert_eq!(back.xyz_m()[0], [1.0, 2.0, 3.0]);
            assert!(back.xyz_m()[1][2].is_nan());
        }
    }

    #[test]
    fn unknown_extension_is_named() {
        let err = read_cloud(Path::new("/tmp/cloud.xyz")).unwrap_err();
        assert!(matches!(err, IoError::UnknownFormat { .. }), "{err}");
        assert!(err.to_string().contains("cloud.xyz"), "{err}");
        let cloud = PointCloud::from_xyz(vec![]).unwrap();
        assert!(matches!(
            write_cloud(
                Path::new("/tmp/x.las"),
                &cloud,
                &CloudWriteOptions::default()
            ),
            Err(IoError::UnknownFormat { .. })
        ));
    }

    #[test]
    fn missing_file_is_an_os_error_naming_it() {
        let err = read_cloud(Path::new("/nonexistent/scan.pcd")).unwrap_err();
        assert!(matches!(err, IoError::Os { .. }));
        assert!(err.to_string().contains("/nonexistent/scan.pcd"));
    }
}
