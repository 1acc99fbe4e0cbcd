//! Mono calibration: Zhang's closed-form start (homographies → intrinsics → poses, distortion
//! zero), a first fit with the distortion held, then Levenberg–Marquardt over intrinsics,
//! distortion and per-view poses with k·σ outlier rounds.
//!
//! Fisheye start: Zhang's pinhole intrinsics on all corners with `k = 0` (the equidistant
//! model, `r = f·θ`, which matches the pinhole `f·tan θ` to 2 % up to 14° and is pulled in by
//! the first fit).

use nalgebra::{DVector, Point2, Point3};

use super::homography::homography_from_plane;
use super::init_error::CalibInitError;
use super::mono_config::CalibConfig;
use super::mono_error::CalibError;
use super::mono_problem::{BoardProblem, Layout, Observation, camera_at, set_camera, set_pose};
use super::mono_result::{CornerOutlier, IntrinsicsStd, MonoCalibration};
use super::mono_solve::{BoardFit, fit_board, per_view_rms, rms_and_mean};
use super::zhang::{zhang_intrinsics, zhang_pose};
use crate::calib::board::BoardSpec;
use crate::camera::{CameraModel, Distortion};
use crate::geom::rotation::rodrigues_from_rotation;
use crate::geom::{Board, Left, Transform};

/// Fewest views a calibration accepts.
pub const MIN_VIEWS: usize = 3;

/// The observations of one camera's views.
pub(crate) fn observations(views: &[Vec<Point2<f64>>], camera: usize) -> Vec<Observation> {
    views
        .iter()
        .enumerate()
        .flat_map(|(view, corners)| {
            corners
                .iter()
                .enumerate()
                .filter(|(_, uv)| uv.x.is_finite() && uv.y.is_finite())
                .map(move |(corner, uv)| Observation {
                    view,
                    camera,
                    corner,
                    uv_px: *uv,
                })
        })
        .collect()
}

fn init_error(e: CalibInitError) -> CalibError {
    match e {
        CalibInitError::TooFewPoints { found, needed } => CalibError::TooFewViews { found, needed },
        CalibInitError::Degenerate { reason } => CalibError::Degenerate { reason },
    }
}

/// Zhang's start: the camera (distortion zero, fixes applied) and each view's board pose.
pub(crate) fn zhang_start(
    board: &BoardSpec,
    size: (u32, u32),
    views: &[Vec<Point2<f64>>],
    config: &CalibConfig,
) -> Result<(CameraModel, Vec<Transform<Left, Board>>), CalibError> {
    if views.len() < MIN_VIEWS {
        return Err(CalibError::TooFewViews {
            found: views.len(),
            needed: MIN_VIEWS,
        });
    }
    let plane: Vec<Point2<f64>> = board
        .corners_board_m()
        .iter()
        .map(|p| Point2::new(p.x, p.y))
        .collect();
    let mut hs = Vec::with_capacity(views.len());
    for (view, corners) in views.iter().enumerate() {
        if corners.len() != plane.len() {
            return Err(CalibError::BadView {
                view,
                reason: format!(
                    "{} corners given, the board has {}",
                    corners.len(),
                    plane.len()
                ),
            });
        }
        let h = homography_from_plane(&plane, corners).map_err(|e| CalibError::BadView {
            view,
            reason: format!("no homography: {e}"),
        })?;
        hs.push(h);
    }
    let mut k = zhang_intrinsics(&hs, size.0, size.1).map_err(|e| match init_error(e) {
        CalibError::Degenerate { reason } => CalibError::Degenerate {
            reason: format!("{reason}; tilt the board differently between views"),
        },
        other => other,
    })?;
    if let Some(a) = config.fixes.fy_over_fx {
        let f = 0.5 * (k.fx_px + k.fy_px / a);
        k.fx_px = f;
        k.fy_px = a * f;
    }
    if config.fixes.fix_principal_point {
        k.cx_px = (f64::from(size.0) - 1.0) / 2.0;
        k.cy_px = (f64::from(size.1) - 1.0) / 2.0;
    }
    let poses = hs
        .iter()
        .enumerate()
        .map(|(view, h)| {
            zhang_pose(h, &k).map_err(|e| CalibError::BadView {
                view,
                reason: format!("no pose: {e}"),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let distortion =
        Distortion::from_coefficients(config.model, &vec![0.0; config.model.coefficient_count()])
            .ok_or_else(|| CalibError::BadInput {
            reason: "no zero distortion for the model".into(),
        })?;
    let cam = CameraModel {
        width: size.0,
        height: size.1,
        fx_px: k.fx_px,
        fy_px: k.fy_px,
        cx_px: k.cx_px,
        cy_px: k.cy_px,
        distortion,
    };
    Ok((cam, poses))
}

/// The σ of camera `c`'s intrinsics from a fit.
pub(crate) fn intrinsics_std(
    fit: &BoardFit,
    layout: &Layout,
    c: usize,
    fy_over_fx: Option<f64>,
) -> IntrinsicsStd {
    let at = layout.camera_offset(c);
    let n = layout.intrinsics_len();
    let fx = fit.std(at);
    IntrinsicsStd {
        fx_px: fx,
        fy_px: fy_over_fx.map_or_else(|| fit.std(at + 1), |a| a * fx),
        cx_px: fit.std(at + 2),
        cy_px: fit.std(at + 3),
        distortion: (4..n).map(|i| fit.std(at + i)).collect(),
    }
}

/// The outliers of a fit, with their residuals.
pub(crate) fn outliers(fit: &BoardFit, obs: &[Observation]) -> Vec<CornerOutlier> {
    fit.outliers
        .iter()
        .filter_map(|&i| {
            let o = obs.get(i)?;
            let r = fit.residuals.get(i).copied().flatten();
            Some(CornerOutlier {
                view: o.view,
                camera: o.camera,
                corner: o.corner,
                residual_px: r.map_or(f64::INFINITY, |r| r[0].hypot(r[1])),
            })
        })
        .collect()
}

/// The fixed parameters of camera `c` under `config`.
pub(crate) fn camera_fixed(layout: &Layout, c: usize, config: &CalibConfig) -> Vec<usize> {
    let at = layout.camera_offset(c);
    config
        .fixes
        .fixed_intrinsics(layout.kind)
        .into_iter()
        .map(|i| at + i)
        .collect()
}

/// Distortion parameters of camera `c`.
pub(crate) fn distortion_params(layout: &Layout, c: usize) -> Vec<usize> {
    let at = layout.camera_offset(c);
    (at + 4..at + layout.intrinsics_len()).collect()
}

/// Calibrates one camera from full-board views (`views[v][i]` = corner `i` of view `v` in
/// board order, pixels). Image size `size = (width, height)`.
///
/// # Errors
/// [`CalibError`]: too few views, a view whose corners give no homography, a degenerate set
/// (all boards parallel), no convergence, singular normal equations.
pub fn calibrate_mono(
    board: &BoardSpec,
    size: (u32, u32),
    views: &[Vec<Point2<f64>>],
    config: &CalibConfig,
) -> Result<MonoCalibration, CalibError> {
    let (cam, poses) = zhang_start(board, size, views, config)?;
    let board_m: Vec<Point3<f64>> = board.corners_board_m();
    let obs = observations(views, 0);
    let layout = Layout {
        kind: config.model,
        n_cameras: 1,
        n_views: views.len(),
    };
    let mut start = DVector::zeros(layout.param_count());
    set_camera(&mut start, 0, &cam);
    for (v, p) in poses.iter().enumerate() {
        set_pose(
            &mut start,
            layout.view_offset(v),
            &rodrigues_from_rotation(&p.rotation()),
            &p.translation_m(),
        );
    }
    let problem = BoardProblem {
        layout,
        sizes: vec![size],
        board_m: &board_m,
        obs: &obs,
        active: vec![true; obs.len()],
        fy_over_fx: vec![config.fixes.fy_over_fx],
    };
    let fixed = camera_fixed(&layout, 0, config);
    let fit = fit_staged(problem, start, &fixed, &layout, config)?;
    let camera = camera_at(&fit.params, &layout, 0, size, config.fixes.fy_over_fx)
        .ok_or(CalibError::NonFiniteCamera)?;
    let n = layout.intrinsics_len();
    let (rms_px, mean_error_px) = rms_and_mean(&obs, &fit, None);
    Ok(MonoCalibration {
        camera,
        camera_std: intrinsics_std(&fit, &layout, 0, config.fixes.fy_over_fx),
        camera_from_board: (0..views.len())
            .map(|v| view_pose(&fit.params, layout.view_offset(v)))
            .collect(),
        rms_px,
        mean_error_px,
        per_view_rms_px: per_view_rms(&obs, &fit, views.len(), None),
        outliers: outliers(&fit, &obs),
        sigma_px: fit.sigma_px,
        iterations: fit.iterations,
        intrinsics_covariance: fit.covariance.view((0, 0), (n, n)).into_owned(),
    })
}

/// A first fit with the distortion held at its start (no outlier rounds), then the full fit.
pub(crate) fn fit_staged(
    problem: BoardProblem<'_>,
    start: DVector<f64>,
    fixed: &[usize],
    layout: &Layout,
    config: &CalibConfig,
) -> Result<BoardFit, CalibError> {
    let mut first_fixed = fixed.to_vec();
    for c in 0..layout.n_cameras {
        first_fixed.extend(distortion_params(layout, c));
    }
    let start = match fit_board(
        problem.clone(),
        start.clone(),
        &first_fixed,
        None,
        0,
        config.max_iterations,
    ) {
        Ok(first) => first.params,
        // The staged start is a help, not a requirement.
        Err(_) => start,
    };
    fit_board(
        problem,
        start,
        fixed,
        config.outlier_k_sigma,
        config.max_outlier_rounds,
        config.max_iterations,
    )
}

/// The pose stored at `at`.
pub(crate) fn view_pose<A: crate::geom::Frame, B: crate::geom::Frame>(
    params: &DVector<f64>,
    at: usize,
) -> Transform<A, B> {
    let (r, t) = super::mono_problem::pose_at(params, at);
    Transform::from_rodrigues(r, t)
}
