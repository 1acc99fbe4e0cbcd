//! Disparity files of either kind, chosen by extension: `.png` KITTI 16-bit, `.pfm` float.

use std::path::Path;

use crate::image::ImageBuf;
use crate::io::IoError;
use crate::io::image::disparity_kitti::{
    KittiOverflow, read_kitti_disparity, write_kitti_disparity,
};
use crate::io::image::pfm::{read_pfm_disparity, write_pfm_disparity};

/// The disparity file kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DisparityFormat {
    /// KITTI 16-bit PNG (`d·256`, 0 invalid).
    KittiPng,
    /// 1-channel PFM (`+inf` invalid).
    Pfm,
}

impl DisparityFormat {
    /// The kind a file name asks for: `.png` or `.pfm` (case-insensitive).
    ///
    /// # Errors
    /// [`IoError::UnknownFormat`] for any other extension.
    pub fn from_path(path: &Path) -> Result<Self, IoError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "png" => Ok(Self::KittiPng),
            "pfm" => Ok(Self::Pfm),
            _ => Err(IoError::UnknownFormat {
                reason: format!(
                    "extension '{ext}': disparity files are .png (KITTI 16-bit) or .pfm"
                ),
                path: path.into(),
            }),
        }
    }
}

/// Reads a disparity map in pixels (NaN = invalid) from a `.png` or `.pfm` file.
///
/// # Errors
/// [`IoError::UnknownFormat`] for another extension, and the reader's errors.
pub fn read_disparity(path: &Path) -> Result<ImageBuf<f32>, IoError> {
    match DisparityFormat::from_path(path)? {
        DisparityFormat::KittiPng => read_kitti_disparity(path),
        DisparityFormat::Pfm => read_pfm_disparity(path),
    }
}

/// Writes a disparity map in pixels (NaN = invalid) as `.png` or `.pfm`, atomically. Returns
/// how many pixels could not be stored and were written as invalid (only a KITTI PNG under
/// [`KittiOverflow::Drop`] drops any; `policy` is unused for PFM).
///
/// # Errors
/// [`IoError::UnknownFormat`] for another extension, and the writer's errors.
pub fn write_disparity(
    path: &Path,
    disparity_px: &ImageBuf<f32>,
    policy: KittiOverflow,
) -> Result<usize, IoError> {
    match DisparityFormat::from_path(path)? {
        DisparityFormat::KittiPng => write_kitti_disparity(path, disparity_px, policy),
        DisparityFormat::Pfm => write_pfm_disparity(path, disparity_px).map(|()| 0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatches_by_extension() {
        let dir = tempfile::tempdir().unwrap();
        let d = ImageBuf::from_vec(3, 1, vec![1.5, f32::NAN, 300.0]).unwrap();
        let pfm = dir.path().join("d.PFM");
        assert_eq!(write_disparity(&pfm, &d, KittiOverflow::Refuse).unwrap(), 0);
        assert_eq!(&std::fs::read(&pfm).unwrap()[..2], b"Pf");
        let back = read_disparity(&pfm).unwrap();
        assert_eq!(back.get(2, 0), Some(300.0));
        let png = dir.path().join("d.png");
        assert_eq!(write_disparity(&png, &d, KittiOverflow::Drop).unwrap(), 1);
        let back = read_disparity(&png).unwrap();
        assert_eq!(back.get(0, 0), Some(1.5));
        assert!(back.get(2, 0).unwrap().is_nan());
        let err = read_disparity(&dir.path().join("d.tiff")).unwrap_err();
        assert!(matches!(err, IoError::UnknownFormat { .. }), "{err}");
    }
}
