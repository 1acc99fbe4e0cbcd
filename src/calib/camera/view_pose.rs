//! One board view's pose in a calibrated camera: the homography of the undistorted corners
//! with the camera's `K` (Zhang's decomposition) as the start, then Levenberg–Marquardt on the
//! six pose parameters with the camera held.

use nalgebra::{DVector, Point2};

use super::homography::homography_from_plane;
use super::mono_calibrate::{observations, view_pose};
use super::mono_error::CalibError;
use super::mono_problem::{BoardProblem, Layout, set_camera, set_pose};
use super::mono_solve::{fit_board, rms_and_mean};
use super::zhang::{ZhangIntrinsics, zhang_pose};
use crate::calib::board::BoardSpec;
use crate::camera::CameraModel;
use crate::geom::rotation::rodrigues_from_rotation;
use crate::geom::{Board, Left, Transform};

/// The refined pose of one view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewPose {
    /// The board in the camera frame (typed `Left`: the camera given).
    pub camera_from_board: Transform<Left, Board>,
    /// RMS of the corner residual norms at the pose, px.
    pub rms_px: f64,
}

/// Refines the pose of the board whose corners (board order, px) `camera` saw.
///
/// # Errors
/// [`CalibError::BadView`] when the corner count is not the board's, a corner does not
/// undistort, or no homography fits; the solver's errors.
pub fn refine_view_pose(
    camera: &CameraModel,
    board: &BoardSpec,
    corners: &[Point2<f64>],
) -> Result<ViewPose, CalibError> {
    let bad = |reason: String| CalibError::BadView { view: 0, reason };
    let board_m = board.corners_board_m();
    if corners.len() != board_m.len() {
        return Err(bad(format!(
            "{} corners given, the board has {}",
            corners.len(),
            board_m.len()
        )));
    }
    let ideal = corners
        .iter()
        .map(|uv| {
            let n = camera
                .undistort_normalized(uv)
                .map_err(|e| bad(format!("corner at ({:.1}, {:.1}) px: {e}", uv.x, uv.y)))?;
            Ok(Point2::new(
                camera.fx_px * n.x + camera.cx_px,
                camera.fy_px * n.y + camera.cy_px,
            ))
        })
        .collect::<Result<Vec<_>, CalibError>>()?;
    let plane: Vec<Point2<f64>> = board_m.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let h =
        homography_from_plane(&plane, &ideal).map_err(|e| bad(format!("no homography: {e}")))?;
    let k = ZhangIntrinsics {
        fx_px: camera.fx_px,
        fy_px: camera.fy_px,
        cx_px: camera.cx_px,
        cy_px: camera.cy_px,
    };
    let start_pose = zhang_pose(&h, &k).map_err(|e| bad(format!("no pose: {e}")))?;
    let layout = Layout {
        kind: camera.kind(),
        n_cameras: 1,
        n_views: 1,
    };
    let mut start = DVector::zeros(layout.param_count());
    set_camera(&mut start, 0, camera);
    set_pose(
        &mut start,
        layout.view_offset(0),
        &rodrigues_from_rotation(&start_pose.rotation()),
        &start_pose.translation_m(),
    );
    let views = [corners.to_vec()];
    let obs = observations(&views, 0);
    let problem = BoardProblem {
        layout,
        sizes: vec![(camera.width, camera.height)],
        board_m: &board_m,
        obs: &obs,
        active: vec![true; obs.len()],
        fy_over_fx: vec![None],
    };
    let fixed: Vec<usize> = (0..layout.intrinsics_len()).collect();
    let fit = fit_board(problem, start, &fixed, None, 0, 100)?;
    Ok(ViewPose {
        camera_from_board: view_pose(&fit.params, layout.view_offset(0)),
        rms_px: rms_and_mean(&obs, &fit, None).0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::BoardKind;
    use crate::camera::Distortion;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn recovers_a_pose_through_a_distorted_lens() {
        let board = BoardSpec {
            schema: crate::calib::BOARD_SCHEMA.into(),
            kind: BoardKind::Checkerboard,
            cols: 9,
            rows: 6,
            square_m: 0.05,
            board_width_m: Some(0.6),
            board_height_m: Some(0.45),
            pattern_offset_m: None,
        };
        let cam = CameraModel {
            distortion: Distortion::BrownConrady {
                k: [-0.2, 0.05, -0.004],
                p: [5e-4, -3e-4],
            },
            ..CameraModel::pinhole(1280, 720, 700.0, 702.0, 641.0, 359.0)
        };
        let truth = Transform::<Left, Board>::new(
            Rotation3::from_euler_angles(0.4, -0.3, 0.2),
            Vector3::new(-0.15, -0.1, 1.2),
        );
        let corners: Vec<Point2<f64>> = board
            .corners_board_m()
            .iter()
            .map(|p| cam.project(&(truth * *p)).unwrap())
            .collect();
        let got = refine_view_pose(&cam, &board, &corners).unwrap();
        assert!(got.rms_px < 1e-8, "{}", got.rms_px);
        let d = got.camera_from_board.to_homogeneous() - truth.to_homogeneous();
        assert!(d.abs().max() < 1e-9, "{d}");
        assert!(matches!(
            refine_view_pose(&cam, &board, &corners[1..]),
            Err(CalibError::BadView { .. })
        ));
    }
}
