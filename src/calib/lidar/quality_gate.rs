//! Quality gates of a LiDAR–camera calibration: a result that fails one is not written (the
//! command exits 1 and says which gate and why), because a wrong extrinsic silently poisons
//! every depth map projected with it.

use super::extrinsic::ExtrinsicQuality;
use crate::geom::{Left, Lidar, Transform};

/// The gates. The defaults hold with margin on the synthetic sessions of the test suite
/// (Livox Mid-70, VLP-16, Ouster OS1-64; boards at 2–6 m; 0.1 px corner noise; 1.5–2 cm range
/// noise), which measured reprojection 0.09–0.17 px, plane RMS 13–18 mm, std ≤ 3.1 mm and
/// ≤ 0.12°, and they fail the broken ones (a wrong board size, shuffled clouds, tens of metres
/// of translation).
#[derive(Clone, Debug, PartialEq)]
pub struct LidarGate {
    /// Largest RMS reprojection of the camera's board poses, pixels (1.0: the detector's
    /// corners are good to 0.1–0.3 px; more means a wrong board or camera model).
    pub max_reprojection_px: f64,
    /// Largest point-to-plane RMS, mm (40: twice a 2 cm range noise; a wrong extrinsic puts
    /// the points decimetres off the camera's board).
    pub max_plane_rms_mm: f64,
    /// Largest translation standard deviation (total), mm (20).
    pub max_translation_std_mm: f64,
    /// Largest rotation standard deviation (total), degrees (0.5).
    pub max_rotation_std_deg: f64,
    /// Largest cross-validation RMS of the translation between folds, mm (30: the poses
    /// disagree when leaving some out moves the result more than this).
    pub max_fold_translation_mm: f64,
    /// Largest cross-validation RMS of the rotation, degrees (0.5).
    pub max_fold_rotation_deg: f64,
    /// Largest translation between the LiDAR and the left camera, metres (2: a rig is smaller
    /// than the scene; tens of metres is a failed solve).
    pub max_translation_m: f64,
    /// Smallest fraction of the poses with corners that the estimate uses (0.5).
    pub min_used_fraction: f64,
}

impl Default for LidarGate {
    fn default() -> Self {
        Self {
            max_reprojection_px: 1.0,
            max_plane_rms_mm: 40.0,
            max_translation_std_mm: 20.0,
            max_rotation_std_deg: 0.5,
            max_fold_translation_mm: 30.0,
            max_fold_rotation_deg: 0.5,
            max_translation_m: 2.0,
            min_used_fraction: 0.5,
        }
    }
}

/// A failed gate.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct GateFailure {
    /// What was measured.
    pub what: String,
    /// Its value.
    pub value: f64,
    /// The limit it broke.
    pub limit: f64,
    /// What usually causes it.
    pub hint: String,
}

/// The gates `quality` fails (none: the calibration may be written). `poses_with_corners`:
/// the poses whose image gave the board's corners.
#[must_use]
pub fn check_gates(
    quality: &ExtrinsicQuality,
    left_from_lidar: &Transform<Left, Lidar>,
    poses_with_corners: usize,
    gate: &LidarGate,
) -> Vec<GateFailure> {
    let mut out = Vec::new();
    let mut over = |what: &str, value: f64, limit: f64, hint: &str| {
        // NaN fails too: an unmeasured quality is not a good one.
        if value.is_nan() || value > limit {
            out.push(GateFailure {
                what: what.into(),
                value,
                limit,
                hint: hint.into(),
            });
        }
    };
    over(
        "camera board reprojection RMS (px)",
        quality.board_reprojection_rms_px,
        gate.max_reprojection_px,
        "wrong board file (square size, corner count) or camera model",
    );
    over(
        "point-to-plane RMS (mm)",
        quality.point_to_plane_rms_mm,
        gate.max_plane_rms_mm,
        "the LiDAR boards do not lie on the camera's boards: clouds and images mismatched, or a wrong patch taken for the board",
    );
    over(
        "translation std (mm)",
        quality.translation_std_total_mm,
        gate.max_translation_std_mm,
        "too few poses, or poses all alike: tilt and move the board more",
    );
    over(
        "rotation std (deg)",
        quality.rotation_std_total_deg,
        gate.max_rotation_std_deg,
        "too few poses, or poses all alike: tilt and move the board more",
    );
    if let Some(cv) = &quality.cross_validation {
        over(
            "cross-validation translation RMS (mm)",
            cv.translation_rms_mm,
            gate.max_fold_translation_mm,
            "the poses disagree: some clouds do not belong to their images, or a board was misfound",
        );
        over(
            "cross-validation rotation RMS (deg)",
            cv.rotation_rms_deg,
            gate.max_fold_rotation_deg,
            "the poses disagree: some clouds do not belong to their images, or a board was misfound",
        );
    }
    over(
        "translation (m)",
        left_from_lidar.translation_m().norm(),
        gate.max_translation_m,
        "a failed solve: the LiDAR cannot be that far from the camera",
    );
    #[allow(clippy::cast_precision_loss)]
    let used = quality.views_used as f64 / poses_with_corners.max(1) as f64;
    if used < gate.min_used_fraction {
        out.push(GateFailure {
            what: "fraction of the poses with corners used".into(),
            value: used,
            limit: gate.min_used_fraction,
            hint: "most boards were not found in the clouds or disagreed: see the dropped poses"
                .into(),
        });
    }
    out
}
