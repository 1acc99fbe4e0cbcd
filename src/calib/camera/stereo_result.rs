//! What a stereo calibration reports, and the rig (with its `quality` block) made from it.

use nalgebra::DMatrix;
use serde_json::{Value, json};

use super::mono_result::{CornerOutlier, IntrinsicsStd};
use crate::camera::{CameraModel, Rectification, Rig, RigQuality};
use crate::geom::{Board, Left, Right, Transform};

/// Residual figures of one view, px.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StereoViewQuality {
    /// RMS of the left corners' residual norms.
    pub left_rms_px: f64,
    /// RMS of the right corners'.
    pub right_rms_px: f64,
    /// RMS over both.
    pub rms_px: f64,
}

/// The result of [`super::calibrate_stereo`].
#[derive(Clone, Debug)]
pub struct StereoCalibration {
    /// The left camera.
    pub left: CameraModel,
    /// The right camera.
    pub right: CameraModel,
    /// σ of the left intrinsics.
    pub left_std: IntrinsicsStd,
    /// σ of the right intrinsics.
    pub right_std: IntrinsicsStd,
    /// Covariance of the left `fx fy cx cy coefficients…`.
    pub left_covariance: DMatrix<f64>,
    /// Covariance of the right intrinsics.
    pub right_covariance: DMatrix<f64>,
    /// Pose of the left camera in the right camera's frame (OpenCV's `R, T`).
    pub right_from_left: Transform<Right, Left>,
    /// σ of `right_from_left` as `rvec` (rad) then `t` (m).
    pub right_from_left_std: [f64; 6],
    /// `‖T‖`, m.
    pub baseline_m: f64,
    /// σ of the baseline, m (first order: `ĝᵀ Σ_T ĝ`, `ĝ = T/‖T‖`).
    pub baseline_std_m: f64,
    /// Board pose per view in the left camera.
    pub left_from_board: Vec<Transform<Left, Board>>,
    /// RMS of all corner residual norms (both cameras), px: OpenCV's `stereoCalibrate` value.
    pub rms_px: f64,
    /// Mean of the corner residual norms (both cameras), px: MATLAB's `MeanReprojectionError`.
    pub mean_error_px: f64,
    /// RMS of the left corners, px.
    pub left_rms_px: f64,
    /// RMS of the right corners, px.
    pub right_rms_px: f64,
    /// RMS of the left camera calibrated alone, px.
    pub mono_left_rms_px: f64,
    /// RMS of the right camera calibrated alone, px.
    pub mono_right_rms_px: f64,
    /// Per view.
    pub per_view: Vec<StereoViewQuality>,
    /// Corners dropped as outliers (mono rounds first, then the joint solve's).
    pub outliers: Vec<CornerOutlier>,
    /// Per-coordinate residual σ, px.
    pub sigma_px: f64,
    /// RMS row difference of corresponding corners after rectification, px.
    pub epipolar_rms_px: Option<f64>,
    /// The rectification (alpha 0); `None` when it could not be derived.
    pub rectification: Option<Rectification>,
    /// Levenberg–Marquardt iterations, all fits.
    pub iterations: usize,
    /// Whether the intrinsics were held at the mono results (OpenCV's recipe).
    pub fix_intrinsics: bool,
}

/// A JSON number, `null` when not finite.
fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn std_json(s: &IntrinsicsStd) -> Value {
    json!({
        "fx_px": num(s.fx_px),
        "fy_px": num(s.fy_px),
        "cx_px": num(s.cx_px),
        "cy_px": num(s.cy_px),
        "distortion": s.distortion.iter().map(|v| num(*v)).collect::<Vec<_>>(),
    })
}

impl StereoCalibration {
    /// The `quality` block: `rms_px`, `views_used`, `mean_reprojection_error_px` (MATLAB's
    /// mean), each camera's RMS, `per_view` (with `view_names` when given), `outliers`,
    /// `stds`, `baseline_m`/`baseline_std_m`, `epipolar_rms_px`.
    #[must_use]
    pub fn quality(&self, view_names: &[String]) -> RigQuality {
        let mut e = std::collections::BTreeMap::new();
        e.insert("rms_px".to_owned(), num(self.rms_px));
        e.insert("views_used".to_owned(), json!(self.per_view.len()));
        e.insert(
            "mean_reprojection_error_px".to_owned(),
            num(self.mean_error_px),
        );
        e.insert("left_rms_px".to_owned(), num(self.left_rms_px));
        e.insert("right_rms_px".to_owned(), num(self.right_rms_px));
        e.insert("mono_left_rms_px".to_owned(), num(self.mono_left_rms_px));
        e.insert("mono_right_rms_px".to_owned(), num(self.mono_right_rms_px));
        e.insert("sigma_px".to_owned(), num(self.sigma_px));
        e.insert("fix_intrinsics".to_owned(), json!(self.fix_intrinsics));
        let per_view: Vec<Value> = self
            .per_view
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let mut v = json!({
                    "view": i,
                    "rms_px": num(q.rms_px),
                    "left_rms_px": num(q.left_rms_px),
                    "right_rms_px": num(q.right_rms_px),
                });
                if let (Some(name), Some(obj)) = (view_names.get(i), v.as_object_mut()) {
                    obj.insert("images".to_owned(), json!(name));
                }
                v
            })
            .collect();
        e.insert("per_view".to_owned(), Value::Array(per_view));
        let outliers: Vec<Value> = self
            .outliers
            .iter()
            .map(|o| {
                json!({
                    "view": o.view,
                    "camera": if o.camera == 0 { "left" } else { "right" },
                    "corner": o.corner,
                    "residual_px": num(o.residual_px),
                })
            })
            .collect();
        e.insert("outliers".to_owned(), Value::Array(outliers));
        let s = &self.right_from_left_std;
        e.insert(
            "stds".to_owned(),
            json!({
                "left": std_json(&self.left_std),
                "right": std_json(&self.right_std),
                "right_from_left": {
                    "rvec_rad": [num(s[0]), num(s[1]), num(s[2])],
                    "translation_m": [num(s[3]), num(s[4]), num(s[5])],
                },
            }),
        );
        e.insert("baseline_m".to_owned(), num(self.baseline_m));
        e.insert("baseline_std_m".to_owned(), num(self.baseline_std_m));
        e.insert(
            "epipolar_rms_px".to_owned(),
            self.epipolar_rms_px.map_or(Value::Null, num),
        );
        RigQuality { entries: e }
    }

    /// The rig: both cameras, `right_from_left`, the rectification and the quality block.
    #[must_use]
    pub fn rig(&self, view_names: &[String]) -> Rig {
        Rig {
            left: self.left,
            right: Some(self.right),
            right_from_left: Some(self.right_from_left),
            left_from_lidar: None,
            images_rectified: false,
            rectification: self.rectification,
            quality: self.quality(view_names),
        }
    }
}
