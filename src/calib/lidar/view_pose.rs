//! The board's pose in the left camera from its detected corners, with the calibrated
//! (distorted) camera model (through [`refine_view_pose`]: no undistort-then-pinhole shortcut),
//! and the corner residual with its pose Jacobian that the extrinsic's joint fit uses.

use nalgebra::{DVector, Point2, Point3, Vector3};

use super::error::LidarCalibError;
use crate::calib::board::BoardSpec;
use crate::calib::camera::refine_view_pose;
use crate::camera::{CameraModel, d_point_d_pose};
use crate::geom::rotation::rodrigues_from_rotation;
use crate::geom::{Board, Left, Transform};

/// A board pose from one image.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardViewPose {
    /// Pose of the board in the left camera frame.
    pub left_from_board: Transform<Left, Board>,
    /// RMS reprojection error of the corners, px.
    pub rms_px: f64,
    /// Reprojection error per corner (Euclidean), px.
    pub residuals_px: Vec<f64>,
}

/// The reprojection residual `π(R X + t) − uv` (px) of a board point under the pose
/// `(rvec, t)` and its 2×6 Jacobian (row-major) with respect to `(rvec, t)`; `None` behind the
/// camera.
pub(crate) fn corner_residual(
    camera: &CameraModel,
    rvec: &Vector3<f64>,
    t: &Vector3<f64>,
    board_point: &Point3<f64>,
    uv: &Point2<f64>,
) -> Option<([f64; 2], [f64; 12])> {
    let (p_cam, d_p) = d_point_d_pose(rvec, t, board_point);
    let pj = camera.project_with_jacobians(&p_cam)?;
    let j = pj.d_uv_d_point * d_p;
    let mut jac = [0.0; 12];
    for r in 0..2 {
        for c in 0..6 {
            jac[r * 6 + c] = j[(r, c)];
        }
    }
    Some(([pj.uv.x - uv.x, pj.uv.y - uv.y], jac))
}

/// `(rvec, t)` of a pose as a 6-vector.
pub(crate) fn pose_params<A: crate::geom::Frame, B: crate::geom::Frame>(
    t: &Transform<A, B>,
) -> [f64; 6] {
    let r = rodrigues_from_rotation(&t.rotation());
    let tr = t.translation_m();
    [r.x, r.y, r.z, tr.x, tr.y, tr.z]
}

/// The 6 parameters `(rvec, t)` starting at `at`. The joint problem's vectors are laid out
/// once, by its solve (extrinsic, then 6 per pose), and the solver keeps their length: a
/// shorter vector is a bug, not data, and indexing past it panics rather than reading zeros.
pub(crate) fn params6(p: &DVector<f64>, at: usize) -> [f64; 6] {
    debug_assert!(
        at + 6 <= p.len(),
        "parameters {at}..{} of {}",
        at + 6,
        p.len()
    );
    std::array::from_fn(|i| p[at + i])
}

/// The pose of 6 parameters starting at `at`.
pub(crate) fn pose_from_params<A: crate::geom::Frame, B: crate::geom::Frame>(
    p: &DVector<f64>,
    at: usize,
) -> Transform<A, B> {
    let g = params6(p, at);
    Transform::from_rodrigues(
        Vector3::new(g[0], g[1], g[2]),
        Vector3::new(g[3], g[4], g[5]),
    )
}

/// The board pose from its detected corners (index `r * cols + c`, as the detector orders them)
/// with the camera's full model: [`refine_view_pose`] (the stereo calibration's single-view
/// fit), plus the per-corner residuals the extrinsic's report lists.
///
/// # Errors
/// [`LidarCalibError::ViewPose`] when the corner count does not match the board, a corner
/// cannot be undistorted, or the closed form or the refinement fails;
/// [`LidarCalibError::CornerBehindCamera`] when the pose puts a corner behind the camera.
pub fn board_pose_from_corners(
    camera: &CameraModel,
    board: &BoardSpec,
    corners_px: &[Point2<f64>],
) -> Result<BoardViewPose, LidarCalibError> {
    let view = refine_view_pose(camera, board, corners_px).map_err(LidarCalibError::ViewPose)?;
    let left_from_board = view.camera_from_board;
    let residuals_px: Vec<f64> = board
        .corners_board_m()
        .iter()
        .zip(corners_px)
        .map(|(x, uv)| {
            camera
                .project(&left_from_board.transform_point(x))
                .map_or(f64::INFINITY, |p| (p - uv).norm())
        })
        .collect();
    if residuals_px.iter().any(|r| !r.is_finite()) {
        return Err(LidarCalibError::CornerBehindCamera);
    }
    Ok(BoardViewPose {
        left_from_board,
        rms_px: view.rms_px,
        residuals_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::{BOARD_SCHEMA, BoardKind};
    use crate::camera::Distortion;

    fn board() -> BoardSpec {
        BoardSpec {
            schema: BOARD_SCHEMA.into(),
            kind: BoardKind::Checkerboard,
            cols: 8,
            rows: 5,
            square_m: 0.08,
            board_width_m: Some(0.9),
            board_height_m: Some(0.7),
            pattern_offset_m: None,
        }
    }

    #[test]
    fn recovers_the_pose_through_strong_distortion() {
        let mut cam = CameraModel::pinhole(1280, 720, 520.0, 520.0, 640.0, 360.0);
        for distortion in [
            Distortion::BrownConrady {
                k: [-0.3, 0.12, -0.02],
                p: [0.001, -0.0005],
            },
            Distortion::Fisheye {
                k: [0.05, -0.01, 0.002, 0.0],
            },
        ] {
            cam.distortion = distortion;
            let b = board();
            let truth: Transform<Left, Board> = Transform::from_rodrigues(
                Vector3::new(0.3, -0.5, 0.2),
                Vector3::new(-0.4, -0.1, 1.8),
            );
            let corners: Vec<Point2<f64>> = b
                .corners_board_m()
                .iter()
                .map(|p| cam.project(&truth.transform_point(p)).unwrap())
                .collect();
            let pose = board_pose_from_corners(&cam, &b, &corners).unwrap();
            let d = pose.left_from_board.inverse() * truth;
            assert!(d.translation_m().norm() < 1e-7, "{distortion:?}");
            assert!(d.rotation().angle() < 1e-8);
            assert!(pose.rms_px < 1e-6);
        }
    }
}
