//! The sensor rig: left (and right) camera, their relative pose, the LiDAR's pose, and the
//! stereo rectification derived from them.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Matrix3x4, Matrix4};

use super::model::CameraModel;
use crate::geom::{Left, Lidar, Right, Transform};

/// Stereo rectification exactly as OpenCV's `stereoRectify` defines it.
///
/// `R1` rotates the left camera frame into the rectified left frame ([`crate::geom::LeftRect`]),
/// `R2` the right one into the rectified right frame; `P1`, `P2` project rectified points to
/// rectified pixels (`P2[0][3] = −fx·B` for a horizontal rig); `Q` maps `(u, v, d, 1)` to
/// homogeneous 3D points in the rectified left frame.
///
/// As in OpenCV, `P2` takes points in the *rectified left* frame (its last column carries the
/// baseline), not in the rectified right frame. For a fisheye rig, `alpha` holds OpenCV's
/// fisheye `balance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rectification {
    /// OpenCV's free scaling parameter: 0 keeps only valid pixels, 1 keeps every source pixel.
    pub alpha: f64,
    /// Width of the rectified images, pixels.
    pub width: u32,
    /// Height of the rectified images, pixels.
    pub height: u32,
    /// `left_rect_from_left` rotation.
    pub r1: Matrix3<f64>,
    /// `right_rect_from_right` rotation.
    pub r2: Matrix3<f64>,
    /// Projection matrix of the rectified left camera.
    pub p1: Matrix3x4<f64>,
    /// Projection matrix of the rectified right camera.
    pub p2: Matrix3x4<f64>,
    /// Disparity-to-depth matrix.
    pub q: Matrix4<f64>,
}

impl Rectification {
    /// The rectified focal length `fx` in pixels (`P1[0][0]`).
    #[must_use]
    pub fn fx_px(&self) -> f64 {
        self.p1[(0, 0)]
    }

    /// The rectified baseline in metres, from `P2`: `B = −P2[0][3] / P2[0][0]` (horizontal rigs)
    /// or `−P2[1][3] / P2[1][1]` (vertical rigs).
    #[must_use]
    pub fn baseline_m(&self) -> f64 {
        let tx = self.p2[(0, 3)] / self.p2[(0, 0)];
        let ty = self.p2[(1, 3)] / self.p2[(1, 1)];
        (tx * tx + ty * ty).sqrt()
    }
}

/// Calibration quality figures carried with a rig (filled by the calibration commands; unknown
/// keys are kept so that a rig round-trips unchanged).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RigQuality {
    /// The figures, by name (`rms_px`, `per_view`, …), as JSON values.
    pub entries: BTreeMap<String, serde_json::Value>,
}

/// A stereo camera with an optional LiDAR.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// The left camera (the reference of every transform).
    pub left: CameraModel,
    /// The right camera; absent for a left-only rig (LiDAR–camera calibration needs no right).
    pub right: Option<CameraModel>,
    /// Pose of the left camera in the right camera's frame (OpenCV's `R, T` of `stereoCalibrate`).
    pub right_from_left: Option<Transform<Right, Left>>,
    /// Pose of the LiDAR in the left camera's frame.
    pub left_from_lidar: Option<Transform<Left, Lidar>>,
    /// True when the images are already rectified (KITTI): the cameras are the rectified ones
    /// and no remap is applied.
    pub images_rectified: bool,
    /// The stereo rectification; derived from the calibration.
    pub rectification: Option<Rectification>,
    /// Calibration quality figures.
    pub quality: RigQuality,
}

impl Rig {
    /// The stereo baseline in metres: from the rectification when present, else the length of
    /// `right_from_left`'s translation.
    #[must_use]
    pub fn baseline_m(&self) -> Option<f64> {
        if let Some(r) = &self.rectification {
            return Some(r.baseline_m());
        }
        self.right_from_left.map(|t| t.translation_m().norm())
    }
}

/// `Q` exactly as OpenCV's `stereoRectify` builds it from the rectified projections:
/// `[1 0 0 −cx1; 0 1 0 −cy1; 0 0 0 f; 0 0 −1/T (c1 − c2)/T]`, where `T = P2[i][3] / P2[i][i]` and
/// `c` is the principal point's x (`i = 0`, horizontal rig) or y (`i = 1`, vertical rig).
///
/// Returns `None` for a zero baseline or a non-positive focal length.
#[must_use]
pub fn q_from_projections(p1: &Matrix3x4<f64>, p2: &Matrix3x4<f64>) -> Option<Matrix4<f64>> {
    let f = p1[(0, 0)];
    if !(f > 0.0 && p2[(0, 0)] > 0.0 && p2[(1, 1)] > 0.0) {
        return None;
    }
    let idx = usize::from(p2[(1, 3)].abs() > p2[(0, 3)].abs());
    let t = p2[(idx, 3)] / p2[(idx, idx)];
    if t == 0.0 || !t.is_finite() {
        return None;
    }
    let (cx1, cy1) = (p1[(0, 2)], p1[(1, 2)]);
    let dc = p1[(idx, 2)] - p2[(idx, 2)];
    Some(Matrix4::new(
        1.0,
        0.0,
        0.0,
        -cx1,
        0.0,
        1.0,
        0.0,
        -cy1,
        0.0,
        0.0,
        0.0,
        f,
        0.0,
        0.0,
        -1.0 / t,
        dc / t,
    ))
}
