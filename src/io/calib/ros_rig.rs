//! [`Rig`] ⇄ ROS camera_info: one file gives a left-only rig, a left/right pair a stereo rig.
//!
//! A pair carries the rectification (`R1`, `R2` = the rectification matrices, `P1`, `P2` = the
//! projection matrices) but not the extrinsics, which are rebuilt from it. The rectified frames
//! differ by a translation only: `P2 = K'·[I | t]` gives `t = K'⁻¹·P2[:, 3]`, i.e.
//! `t = (Tx, Ty, 0)` with `Tx = P2[0][3] / P2[0][0]` for `stereoRectify`'s output. With
//! `x_rect_left = R1·x_left` and `x_rect_right = R2·x_right = x_rect_left + t`:
//! `x_right = R2ᵀ·R1·x_left + R2ᵀ·t`, so `right_from_left = (R2ᵀ·R1, R2ᵀ·t)`.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Vector3};

use crate::camera::{
    CameraModel, Distortion, ModelKind, Rectification, Rig, RigQuality, Side, q_from_projections,
};
use crate::geom::rotation::{FILE_ROTATION_TOL, rotation_from_matrix_checked};
use crate::geom::{Left, Right, Transform};
use crate::io::IoError;
use crate::io::atomic::write_atomic;
use crate::io::calib::opencv_rig::{camera_from_k, distortion_from_coefficients, model_from_name};
use crate::io::calib::ros_camera_info::{
    ROS_CAMERA_INFO, RosCameraInfo, read_ros_camera_info, ros_camera_info_yaml,
};

/// A rig cannot be written as camera_info.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RosExportError {
    /// The right camera was asked of a left-only rig.
    #[error("the rig has no right camera")]
    NoRightCamera,
    /// A stereo rig without a rectification block: camera_info's R and P would be meaningless.
    #[error(
        "the stereo rig has no rectification (R1 R2 P1 P2); compute it before exporting to ROS"
    )]
    NoRectification,
}

fn bad(info: &RosCameraInfo, key: &str, reason: impl Into<String>) -> IoError {
    IoError::format(
        ROS_CAMERA_INFO,
        &info.source,
        Some(format!("key {key}")),
        reason,
    )
}

fn camera(info: &RosCameraInfo) -> Result<CameraModel, IoError> {
    let kind = model_from_name(&info.distortion_model).ok_or_else(|| {
        bad(
            info,
            "distortion_model",
            format!(
                "unsupported distortion model `{}` (expected plumb_bob, rational_polynomial or equidistant)",
                info.distortion_model
            ),
        )
    })?;
    let distortion = if info.d.is_empty() {
        // camera_info allows an empty D for an undistorted camera.
        Distortion::from_coefficients(kind, &vec![0.0; kind.coefficient_count()])
            .unwrap_or(Distortion::NONE)
    } else {
        distortion_from_coefficients(&info.d, Some(kind))
            .map_err(|r| bad(info, "distortion_coefficients", r))?
    };
    camera_from_k(&info.k, info.width, info.height, distortion)
        .map_err(|r| bad(info, "camera_matrix", r))
}

/// A left-only rig from one camera_info. Its `R` and `P` stay in [`RosCameraInfo`]: the rig's
/// rectification is a stereo block (`R2`, `P2`, `Q`) that one camera cannot fill.
///
/// # Errors
/// [`IoError::Format`] naming the file and key when the camera is not representable.
pub fn rig_from_ros_single(info: &RosCameraInfo) -> Result<Rig, IoError> {
    Ok(Rig {
        left: camera(info)?,
        right: None,
        right_from_left: None,
        left_from_lidar: None,
        images_rectified: false,
        rectification: None,
        quality: RigQuality::default(),
    })
}

/// A stereo rig from the left and right camera_info of a stereo calibration: rectification
/// from their R and P, `right_from_left` rebuilt from it (see the module docs), `Q` as
/// `stereoRectify` defines it.
///
/// # Errors
/// [`IoError::Format`] naming the file and key when a matrix is not what it should be.
pub fn rig_from_ros_pair(left: &RosCameraInfo, right: &RosCameraInfo) -> Result<Rig, IoError> {
    let left_cam = camera(left)?;
    let right_cam = camera(right)?;
    let rot = |info: &RosCameraInfo| {
        rotation_from_matrix_checked(&info.r, FILE_ROTATION_TOL)
            .map_err(|e| bad(info, "rectification_matrix", e.to_string()))
    };
    let r1 = rot(left)?;
    let r2 = rot(right)?;
    let offset = |info: &RosCameraInfo| -> Result<Vector3<f64>, IoError> {
        let k_rect: Matrix3<f64> = info.p.fixed_view::<3, 3>(0, 0).into_owned();
        let inv = k_rect
            .try_inverse()
            .ok_or_else(|| bad(info, "projection_matrix", "its left 3×3 block is singular"))?;
        Ok(inv * info.p.column(3))
    };
    let t_rect = offset(right)? - offset(left)?;
    if t_rect.norm() == 0.0 {
        return Err(bad(
            right,
            "projection_matrix",
            "P[0][3] and P[1][3] are 0: no baseline",
        ));
    }
    let q = q_from_projections(&left.p, &right.p).ok_or_else(|| {
        bad(
            right,
            "projection_matrix",
            "cannot build Q: zero baseline or focal length",
        )
    })?;
    let right_from_left = Transform::<Right, Left>::new(r2.inverse() * r1, r2.inverse() * t_rect);
    Ok(Rig {
        left: left_cam,
        right: Some(right_cam),
        right_from_left: Some(right_from_left),
        left_from_lidar: None,
        images_rectified: false,
        rectification: Some(Rectification {
            alpha: 0.0,
            width: left.width,
            height: left.height,
            r1: *r1.matrix(),
            r2: *r2.matrix(),
            p1: left.p,
            p2: right.p,
            q,
        }),
        quality: RigQuality::default(),
    })
}

/// Reads a left/right camera_info pair into a stereo rig.
///
/// # Errors
/// As [`read_ros_camera_info`] and [`rig_from_ros_pair`].
pub fn read_ros_rig_pair(left: &Path, right: &Path) -> Result<Rig, IoError> {
    rig_from_ros_pair(&read_ros_camera_info(left)?, &read_ros_camera_info(right)?)
}

/// The ROS name of a distortion model.
#[must_use]
pub fn ros_distortion_model(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::BrownConrady => "plumb_bob",
        ModelKind::Rational => "rational_polynomial",
        ModelKind::Fisheye => "equidistant",
    }
}

/// One camera of a rig as camera_info: R and P from the rig's rectification (identity and
/// `[K | 0]` for a left-only rig without one).
///
/// # Errors
/// [`RosExportError`] when the side is absent or a stereo rig has no rectification.
pub fn ros_camera_info_from_rig(rig: &Rig, side: Side) -> Result<RosCameraInfo, RosExportError> {
    let cam = match side {
        Side::Left => &rig.left,
        Side::Right => rig.right.as_ref().ok_or(RosExportError::NoRightCamera)?,
    };
    let (r, p) = match (&rig.rectification, side, rig.right.is_some()) {
        (Some(rect), Side::Left, _) => (rect.r1, rect.p1),
        (Some(rect), Side::Right, _) => (rect.r2, rect.p2),
        (None, Side::Left, false) => (Matrix3::identity(), cam.k_matrix().insert_column(3, 0.0)),
        (None, _, _) => return Err(RosExportError::NoRectification),
    };
    Ok(RosCameraInfo {
        source: std::path::PathBuf::new(),
        camera_name: match side {
            Side::Left => "left".into(),
            Side::Right => "right".into(),
        },
        width: cam.width,
        height: cam.height,
        k: cam.k_matrix(),
        distortion_model: ros_distortion_model(cam.kind()).into(),
        d: cam.distortion.coefficients(),
        r,
        p: Matrix3x4::from(p),
    })
}

/// One camera of a rig as camera_info YAML text.
///
/// # Errors
/// As [`ros_camera_info_from_rig`].
pub fn camera_info_from_rig(rig: &Rig, side: Side) -> Result<String, RosExportError> {
    Ok(ros_camera_info_yaml(&ros_camera_info_from_rig(rig, side)?))
}

/// Writes one camera of a rig as a camera_info YAML file (atomically).
///
/// # Errors
/// [`IoError::Unrepresentable`] as [`ros_camera_info_from_rig`]; [`IoError::Os`] on a failed
/// write.
pub fn write_ros_camera_info(path: &Path, rig: &Rig, side: Side) -> Result<(), IoError> {
    let text = camera_info_from_rig(rig, side).map_err(|e| IoError::Unrepresentable {
        format: ROS_CAMERA_INFO,
        reason: e.to_string(),
        path: path.to_path_buf(),
    })?;
    write_atomic(path, text.as_bytes())
}
