//! Deriving a rig's rectification block from its calibration.

use super::error::CameraError;
use super::fisheye_rectify::fisheye_stereo_rectify;
use super::model::ModelKind;
use super::rectify::stereo_rectify;
use super::rig::{Rectification, Rig};

impl Rig {
    /// The stereo rectification of this rig's calibration, as OpenCV computes it: `stereoRectify`
    /// with `CALIB_ZERO_DISPARITY` and the given `alpha` (0 keeps only valid pixels, DESIGN.md's
    /// default), or for fisheye rigs `fisheye.stereoRectify` with `balance = alpha` and
    /// `fov_scale = 1`; the rectified size is the left image's.
    ///
    /// Returns `Ok(None)` for a rig without a right camera.
    ///
    /// # Errors
    /// [`CameraError`] when the cameras mix fisheye and pinhole models, differ in size, have a
    /// zero baseline, or the result is not finite.
    pub fn derive_rectification(&self, alpha: f64) -> Result<Option<Rectification>, CameraError> {
        let (Some(right), Some(right_from_left)) = (&self.right, &self.right_from_left) else {
            return Ok(None);
        };
        let fisheye = self.left.kind() == ModelKind::Fisheye;
        let rect = if fisheye {
            fisheye_stereo_rectify(&self.left, right, right_from_left, alpha, 1.0, None)?
        } else {
            stereo_rectify(&self.left, right, right_from_left, alpha, None)?.rectification
        };
        Ok(Some(rect))
    }
}

#[cfg(test)]
mod tests {
    use crate::camera::{CameraModel, Rig, RigQuality};
    use crate::geom::{Left, Right, Transform};
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn rectified_rows_agree_and_baseline_is_kept() {
        let cam = CameraModel::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0);
        let rig = Rig {
            left: cam,
            right: Some(cam),
            right_from_left: Some(Transform::<Right, Left>::new(
                Rotation3::from_euler_angles(0.01, 0.02, -0.005),
                Vector3::new(-0.12, 0.002, 0.001),
            )),
            left_from_lidar: None,
            images_rectified: false,
            rectification: None,
            quality: RigQuality::default(),
        };
        let rect = rig.derive_rectification(0.0).unwrap().unwrap();
        assert!(
            (rect.baseline_m() - Vector3::<f64>::new(-0.12, 0.002, 0.001).norm()).abs() < 1e-12
        );
        // A point seen by both rectified cameras lands on the same row.
        let p_left = nalgebra::Point3::new(0.3, -0.2, 2.5);
        let p_rect = rect.r1 * p_left.coords;
        let h = |p: &nalgebra::Matrix3x4<f64>| -> (f64, f64) {
            let x: Vector3<f64> = p * p_rect.push(1.0);
            (x[0] / x[2], x[1] / x[2])
        };
        let (ul, vl) = h(&rect.p1);
        let (ur, vr) = h(&rect.p2);
        assert!((vl - vr).abs() < 1e-9);
        // Disparity = fx·B/z in the rectified frame.
        assert!(((ul - ur) - rect.fx_px() * rect.baseline_m() / p_rect.z).abs() < 1e-9);
        let no_right = Rig {
            right: None,
            right_from_left: None,
            ..rig
        };
        assert!(no_right.derive_rectification(0.0).unwrap().is_none());
    }
}
