//! Stereo calibration: each camera calibrated alone first, `right_from_left` started from the
//! mean of the per-view `right_from_board · board_from_left`, then one joint
//! Levenberg–Marquardt over both cameras, `right_from_left` and the left board poses (or, with
//! `fix_intrinsics`, OpenCV's recipe: the mono intrinsics held and only the poses refined);
//! then the rectification, its epipolar error and the baseline's σ.

use nalgebra::{DVector, Matrix3, Point2, Point3, Rotation3, Vector3};

use super::mono_calibrate::{
    calibrate_mono, camera_fixed, intrinsics_std, observations, outliers, view_pose,
};
use super::mono_config::{CalibConfig, CalibFixes};
use super::mono_error::CalibError;
use super::mono_problem::{BoardProblem, Layout, camera_at, set_camera, set_pose};
use super::mono_solve::{fit_board, per_view_rms, rms_and_mean};
use super::stereo_epipolar::epipolar_rms_px;
use super::stereo_result::{StereoCalibration, StereoViewQuality};
use crate::calib::board::BoardSpec;
use crate::camera::{Rig, RigQuality};
use crate::geom::rotation::rodrigues_from_rotation;
use crate::geom::{Left, Right, Transform};

/// A stereo calibration failed; `camera` says which side's mono calibration failed, if one did.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{source}", camera.map(|c| format!("{c} camera: ")).unwrap_or_default())]
pub struct StereoCalibError {
    /// `"left"` or `"right"` when a mono calibration failed, `None` for the joint solve.
    pub camera: Option<&'static str>,
    /// What went wrong.
    pub source: CalibError,
}

fn joint(source: CalibError) -> StereoCalibError {
    StereoCalibError {
        camera: None,
        source,
    }
}

/// Chordal mean of rotations (SVD projection of the summed matrices) and mean translation.
fn mean_transform(ts: &[Transform<Right, Left>]) -> Option<Transform<Right, Left>> {
    let mut m = Matrix3::zeros();
    let mut t = Vector3::zeros();
    for x in ts {
        m += x.rotation().matrix();
        t += x.translation_m();
    }
    #[allow(clippy::cast_precision_loss)]
    let n = ts.len().max(1) as f64;
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut r = u * v_t;
    if r.determinant() < 0.0 {
        r = -r;
    }
    Some(Transform::new(Rotation3::from_matrix_unchecked(r), t / n))
}

/// Calibrates a stereo pair from paired full-board views: `left[v]` and `right[v]` hold view
/// `v`'s corners in board order. Image sizes `(width, height)` per camera.
///
/// # Errors
/// [`StereoCalibError`]: the side whose mono calibration failed, or the joint solve's error;
/// views that differ in number between the cameras are [`CalibError::BadInput`].
pub fn calibrate_stereo(
    board: &BoardSpec,
    left_size: (u32, u32),
    right_size: (u32, u32),
    left: &[Vec<Point2<f64>>],
    right: &[Vec<Point2<f64>>],
    config: &CalibConfig,
) -> Result<StereoCalibration, StereoCalibError> {
    if left.len() != right.len() {
        return Err(joint(CalibError::BadInput {
            reason: format!(
                "{} left views and {} right views: views must be paired",
                left.len(),
                right.len()
            ),
        }));
    }
    let mono_config = CalibConfig {
        fixes: CalibFixes {
            fix_intrinsics: false,
            ..config.fixes
        },
        ..*config
    };
    let mono_l = calibrate_mono(board, left_size, left, &mono_config).map_err(|source| {
        StereoCalibError {
            camera: Some("left"),
            source,
        }
    })?;
    let mono_r = calibrate_mono(board, right_size, right, &mono_config).map_err(|source| {
        StereoCalibError {
            camera: Some("right"),
            source,
        }
    })?;
    let candidates: Vec<Transform<Right, Left>> = mono_l
        .camera_from_board
        .iter()
        .zip(&mono_r.camera_from_board)
        .map(|(l, r)| r.cast_frames::<Right, crate::geom::Board>() * l.inverse())
        .collect();
    let start_ext = mean_transform(&candidates).ok_or_else(|| {
        joint(CalibError::Degenerate {
            reason: "no mean right_from_left".into(),
        })
    })?;

    let board_m: Vec<Point3<f64>> = board.corners_board_m();
    let mut obs = observations(left, 0);
    obs.extend(observations(right, 1));
    let layout = Layout {
        kind: config.model,
        n_cameras: 2,
        n_views: left.len(),
    };
    let mut start = DVector::zeros(layout.param_count());
    set_camera(&mut start, layout.camera_offset(0), &mono_l.camera);
    set_camera(&mut start, layout.camera_offset(1), &mono_r.camera);
    let ext_at = layout.stereo_extrinsic_offset();
    set_pose(
        &mut start,
        ext_at,
        &rodrigues_from_rotation(&start_ext.rotation()),
        &start_ext.translation_m(),
    );
    for (v, p) in mono_l.camera_from_board.iter().enumerate() {
        set_pose(
            &mut start,
            layout.view_offset(v),
            &rodrigues_from_rotation(&p.rotation()),
            &p.translation_m(),
        );
    }
    // Every corner takes part again: the joint solve's own rounds judge the outliers.
    let active = vec![true; obs.len()];
    let problem = BoardProblem {
        layout,
        sizes: vec![left_size, right_size],
        board_m: &board_m,
        obs: &obs,
        active,
        fy_over_fx: vec![config.fixes.fy_over_fx; 2],
    };
    let mut fixed = camera_fixed(&layout, 0, config);
    fixed.extend(camera_fixed(&layout, 1, config));
    // The mono results are a close start: no distortion-held first stage.
    let fit = fit_board(
        problem,
        start,
        &fixed,
        config.outlier_k_sigma,
        config.max_outlier_rounds,
        config.max_iterations,
    )
    .map_err(joint)?;
    let bad = || joint(CalibError::NonFiniteCamera);
    let cam_l =
        camera_at(&fit.params, &layout, 0, left_size, config.fixes.fy_over_fx).ok_or_else(bad)?;
    let cam_r =
        camera_at(&fit.params, &layout, 1, right_size, config.fixes.fy_over_fx).ok_or_else(bad)?;
    let right_from_left: Transform<Right, Left> = view_pose(&fit.params, ext_at);
    let t = right_from_left.translation_m();
    let baseline_m = t.norm();
    let g = t / baseline_m.max(f64::MIN_POSITIVE);
    let cov_t = fit
        .covariance
        .view((ext_at + 3, ext_at + 3), (3, 3))
        .into_owned();
    let baseline_std_m = (g.transpose() * cov_t * g)[(0, 0)].max(0.0).sqrt();
    let rig = Rig {
        left: cam_l,
        right: Some(cam_r),
        right_from_left: Some(right_from_left),
        left_from_lidar: None,
        images_rectified: false,
        rectification: None,
        quality: RigQuality::default(),
    };
    let rectification = rig.derive_rectification(0.0).ok().flatten();
    let epipolar = rectification
        .as_ref()
        .and_then(|rect| epipolar_rms_px(&cam_l, &cam_r, rect, &obs, &fit.active, left.len()));
    let (rms_px, mean_error_px) = rms_and_mean(&obs, &fit, None);
    let (left_rms_px, _) = rms_and_mean(&obs, &fit, Some(0));
    let (right_rms_px, _) = rms_and_mean(&obs, &fit, Some(1));
    let pl = per_view_rms(&obs, &fit, left.len(), Some(0));
    let pr = per_view_rms(&obs, &fit, left.len(), Some(1));
    let pb = per_view_rms(&obs, &fit, left.len(), None);
    let per_view = pl
        .iter()
        .zip(&pr)
        .zip(&pb)
        .map(|((l, r), b)| StereoViewQuality {
            left_rms_px: *l,
            right_rms_px: *r,
            rms_px: *b,
        })
        .collect();
    let n = layout.intrinsics_len();
    let ext_std: [f64; 6] = std::array::from_fn(|i| fit.std(ext_at + i));
    Ok(StereoCalibration {
        left: cam_l,
        right: cam_r,
        left_std: intrinsics_std(&fit, &layout, 0, config.fixes.fy_over_fx),
        right_std: intrinsics_std(&fit, &layout, 1, config.fixes.fy_over_fx),
        left_covariance: fit.covariance.view((0, 0), (n, n)).into_owned(),
        right_covariance: fit.covariance.view((n, n), (n, n)).into_owned(),
        right_from_left,
        right_from_left_std: ext_std,
        baseline_m,
        baseline_std_m,
        left_from_board: (0..left.len())
            .map(|v| view_pose(&fit.params, layout.view_offset(v)))
            .collect(),
        rms_px,
        mean_error_px,
        left_rms_px,
        right_rms_px,
        mono_left_rms_px: mono_l.rms_px,
        mono_right_rms_px: mono_r.rms_px,
        per_view,
        outliers: outliers(&fit, &obs),
        sigma_px: fit.sigma_px,
        epipolar_rms_px: epipolar,
        rectification,
        iterations: fit.iterations + mono_l.iterations + mono_r.iterations,
        fix_intrinsics: config.fixes.fix_intrinsics,
    })
}
