//! Pure metric functions: stereo disparity errors, detection mAP, 3D localisation error.
//!
//! Nothing here reads files or prints; the readers live in [`crate::io`] and the command line in
//! the binary's `cli`. Each metric follows one reference tool exactly, and the tests compare against
//! numbers those tools (or faithful transcriptions of them) computed:
//!
//! - `stereo/`: EPE, bad-t, D1 with the KITTI devkit's rules (`evaluate_scene_flow.cpp`,
//!   `io_disp.h` `interpolateBackground`), pooled over pixels or averaged per image (GwcNet), and
//!   Middlebury's `evaldisp`; error maps and box-region masks.
//! - `detect/`: pycocotools `COCOeval` for boxes ([`evaluate_coco`]), Ultralytics
//!   `ap_per_class` / `match_predictions` ([`evaluate_ultralytics`]), py-faster-rcnn `voc_eval`
//!   ([`evaluate_voc`]).
//! - `locate`: predicted 3D points matched to truth per frame (Hungarian with a gate).
//! - `pairing`: predictions matched to ground-truth files by stem (shared by stereo and
//!   detection).
//!
//! Fractions are in 0–1. A figure that has no pixels or boxes to be computed over is `None`,
//! never NaN.

mod detect;
mod hungarian;
mod locate;
mod pairing;
mod stereo;

pub use detect::{
    BoxXywh, CocoClassAp, CocoResult, DetBox, DetectionSet, GtBox, UltralyticsResult, VocMetric,
    VocResult, coco_iou_thresholds, coco_recall_points, evaluate_coco, evaluate_ultralytics,
    evaluate_voc,
};
pub use locate::{LocMatch, LocPoint, LocateConfig, LocateResult, evaluate_locate};
pub use pairing::{Pairing, file_stem, pair_by_stem};
pub use stereo::{
    Aggregation, StereoEvalConfig, StereoFrame, StereoFrameCounts, StereoSummary,
    evaluate_stereo_frame, evaluate_stereo_frames, summarize_stereo,
};
pub use stereo::{
    MiddleburyConfig, MiddleburyCounts, box_region_mask, kitti_interpolate_background,
    middlebury_evaldisp, stereo_error_map,
};

/// Why an evaluation could not be computed. Carries the numbers involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// Two images that must have the same size do not.
    #[error("{what} is {got_w}x{got_h}, expected {expected_w}x{expected_h}")]
    SizeMismatch {
        /// Which image (`prediction`, `mask`).
        what: &'static str,
        /// The size it should have (the ground truth's).
        expected_w: u32,
        /// The height it should have.
        expected_h: u32,
        /// Its width.
        got_w: u32,
        /// Its height.
        got_h: u32,
    },
    /// A ground-truth map is not an exact multiple (1, 2 or 4) of the prediction's size
    /// (Middlebury `evaldisp` upsamples low-resolution results by these factors only).
    #[error("GT disparity {gt_w}x{gt_h} is not 1, 2 or 4 times the prediction's {pred_w}x{pred_h}")]
    BadScale {
        /// GT width.
        gt_w: u32,
        /// GT height.
        gt_h: u32,
        /// Prediction width.
        pred_w: u32,
        /// Prediction height.
        pred_h: u32,
    },
    /// A box, score or point holds a value that is not finite, or a box has negative size.
    #[error("{what} #{index} is invalid: {reason}")]
    BadValue {
        /// `ground-truth box`, `detection`, `predicted point`, `true point`, `config`.
        what: &'static str,
        /// Its position in the input list.
        index: usize,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A box names an image or class outside the declared ranges.
    #[error("{what} #{index} has {field} {value}, but there are only {count}")]
    OutOfRange {
        /// `ground-truth box` or `detection`.
        what: &'static str,
        /// Its position in the input list.
        index: usize,
        /// `image` or `class`.
        field: &'static str,
        /// The index it names.
        value: usize,
        /// How many there are.
        count: usize,
    },
}

/// Mean of `values` that are present; `None` when there are none.
fn mean_present(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0_f64, 0_usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}
