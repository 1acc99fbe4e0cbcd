//! What a calibration reports: the camera, its parameters' standard deviations, residual
//! figures, outliers, and the projection uncertainty at given pixels.

use nalgebra::{DMatrix, Matrix2, Point2};

use crate::camera::CameraModel;
use crate::geom::{Board, Left, Transform};

/// Standard deviations of a camera's intrinsics (1σ, from the covariance scaled by the residual
/// variance); 0 for held parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct IntrinsicsStd {
    /// σ of fx, px.
    pub fx_px: f64,
    /// σ of fy, px.
    pub fy_px: f64,
    /// σ of cx, px.
    pub cx_px: f64,
    /// σ of cy, px.
    pub cy_px: f64,
    /// σ of each distortion coefficient, OpenCV's order.
    pub distortion: Vec<f64>,
}

/// A corner dropped as an outlier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CornerOutlier {
    /// View index (in the order given).
    pub view: usize,
    /// Camera: 0 left (or the only camera), 1 right.
    pub camera: usize,
    /// Board corner index `r * cols + c`.
    pub corner: usize,
    /// Its residual norm at the final solution, px.
    pub residual_px: f64,
}

/// The result of [`super::calibrate_mono`].
#[derive(Clone, Debug)]
pub struct MonoCalibration {
    /// The calibrated camera.
    pub camera: CameraModel,
    /// Standard deviations of its intrinsics.
    pub camera_std: IntrinsicsStd,
    /// Board pose per view in the camera frame (typed `Left`: the camera calibrated).
    pub camera_from_board: Vec<Transform<Left, Board>>,
    /// RMS of the corner residual norms, px (OpenCV's `calibrateCamera` return value).
    pub rms_px: f64,
    /// Mean of the corner residual norms, px (MATLAB's `MeanReprojectionError`).
    pub mean_error_px: f64,
    /// RMS per view, px.
    pub per_view_rms_px: Vec<f64>,
    /// Corners dropped as outliers.
    pub outliers: Vec<CornerOutlier>,
    /// Per-coordinate residual σ, `√(Σr² / (N − P))`, px.
    pub sigma_px: f64,
    /// Levenberg–Marquardt iterations (all rounds).
    pub iterations: usize,
    /// Covariance of `fx fy cx cy coefficients…` (held ones zero).
    pub intrinsics_covariance: DMatrix<f64>,
}

impl MonoCalibration {
    /// The projection uncertainty (1σ along the worst direction, px) of the ray seen at each
    /// pixel, from the intrinsics' covariance; `None` where the pixel does not unproject.
    #[must_use]
    pub fn projection_uncertainty_px(&self, pixels: &[Point2<f64>]) -> Vec<Option<f64>> {
        pixels
            .iter()
            .map(|uv| projection_std_px(&self.camera, &self.intrinsics_covariance, uv))
            .collect()
    }
}

/// The largest 1σ of the projection of the ray through `uv` under the intrinsics covariance
/// `cov` (`fx fy cx cy coefficients…`): `√λ_max(J Σ Jᵀ)` with `J = ∂uv/∂intrinsics`.
///
/// This counts the intrinsics' uncertainty only: mrcal's estimate also carries the board poses'
/// coupling to the camera frame, which lowers the figure away from the data.
#[must_use]
pub fn projection_std_px(cam: &CameraModel, cov: &DMatrix<f64>, uv: &Point2<f64>) -> Option<f64> {
    let ray = cam.unproject(uv).ok()?;
    let j = cam.project_with_jacobians(&nalgebra::Point3::from(ray))?;
    let n = 4 + j.d_uv_d_distortion.ncols();
    if cov.nrows() != n || cov.ncols() != n {
        return None;
    }
    let mut jm = DMatrix::zeros(2, n);
    jm.view_mut((0, 0), (2, 4)).copy_from(&j.d_uv_d_intrinsics);
    jm.view_mut((0, 4), (2, n - 4))
        .copy_from(&j.d_uv_d_distortion);
    let s = &jm * cov * jm.transpose();
    let m = Matrix2::new(s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]);
    let e = m.symmetric_eigenvalues();
    Some(e.max().max(0.0).sqrt())
}
