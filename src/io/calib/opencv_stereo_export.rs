//! OpenCV FileStorage YAML of a stereo calibration: the rig's keys (`M1 D1 M2 D2 R T R1 R2 P1
//! P2 Q image_width image_height`, see [`crate::io::opencv_storage_from_rig`]) plus `rms`, the value
//! `cv2.stereoCalibrate` returns.

use std::path::Path;

use crate::camera::Rig;
use crate::io::calib::opencv_nodes::{FsNode, FsScalar};
use crate::io::calib::opencv_rig::opencv_storage_from_rig;
use crate::io::calib::opencv_yaml_write::{format_opencv_double, opencv_yaml_from_storage};
use crate::io::{IoError, write_atomic};

/// The YAML text: the rig's FileStorage keys and `rms` (px).
#[must_use]
pub fn opencv_stereo_yaml(rig: &Rig, rms_px: f64) -> String {
    let mut m = opencv_storage_from_rig(rig);
    m.insert(
        "rms",
        FsNode::Scalar(FsScalar::plain(format_opencv_double(rms_px))),
    );
    opencv_yaml_from_storage(&m)
}

/// Writes [`opencv_stereo_yaml`] atomically; a `.xml` path is refused (only YAML is written).
///
/// # Errors
/// [`IoError::Unrepresentable`] for `.xml`, [`IoError::Os`] when the write fails.
pub fn write_opencv_stereo(path: &Path, rig: &Rig, rms_px: f64) -> Result<(), IoError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
    {
        return Err(IoError::Unrepresentable {
            format: "OpenCV XML",
            reason: "only OpenCV FileStorage YAML is written; use a .yml or .yaml name".into(),
            path: path.to_path_buf(),
        });
    }
    write_atomic(path, opencv_stereo_yaml(rig, rms_px).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::parse_opencv_storage;

    #[test]
    fn rms_is_written_beside_the_rig_keys() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/calib/zed2i-mid70.json"
        ));
        let rig = crate::io::read_rig(path).unwrap();
        let text = opencv_stereo_yaml(&rig, 0.1234);
        let map = parse_opencv_storage(&text, Path::new("x.yml")).unwrap();
        for key in [
            "M1", "D1", "M2", "D2", "R", "T", "R1", "R2", "P1", "P2", "Q",
        ] {
            assert!(map.get(key).and_then(FsNode::as_matrix).is_some(), "{key}");
        }
        let rms = map
            .get("rms")
            .and_then(FsNode::as_scalar)
            .and_then(FsScalar::as_f64);
        assert_eq!(rms, Some(0.1234));
        assert!(write_opencv_stereo(Path::new("/tmp/x.xml"), &rig, 0.1).is_err());
    }
}
