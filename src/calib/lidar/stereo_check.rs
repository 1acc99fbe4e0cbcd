//! Are the left and right images the rig's left and right? With both images of a pose, the
//! camera's board poses measure `right_from_left` again; images swapped between the cameras
//! measure it with the baseline reversed. A LiDAR calibration on swapped images would be
//! the right camera's extrinsic written as the left's: a silent, baseline-sized error.

use nalgebra::Point2;

use super::view_pose::board_pose_from_corners;
use crate::calib::board::BoardSpec;
use crate::camera::CameraModel;
use crate::geom::{Left, Right, Transform};

/// One pose's corners in the left and in the right image.
pub type CornerPair = (Vec<Point2<f64>>, Vec<Point2<f64>>);

/// What the stereo views say about the rig's baseline.
#[derive(Clone, Debug, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct StereoCheck {
    /// Poses with the board's corners in both images.
    pub poses: usize,
    /// Median over the poses of the measured baseline projected on the rig's, as a fraction of
    /// the rig's: about 1 when the images are the rig's left and right, about −1 when swapped.
    pub baseline_ratio: f64,
}

impl StereoCheck {
    /// True when the measured baseline points the other way: the images are swapped.
    #[must_use]
    pub fn swapped(&self) -> bool {
        self.baseline_ratio < 0.0
    }
}

/// Measures the baseline from `pairs` of (left, right) corner lists; `None` without a pose
/// whose two board poses could be found, or a zero baseline.
#[must_use]
pub fn stereo_check(
    left: &CameraModel,
    right: &CameraModel,
    right_from_left: &Transform<Right, Left>,
    board: &BoardSpec,
    pairs: &[CornerPair],
) -> Option<StereoCheck> {
    let t = right_from_left.translation_m();
    let b2 = t.norm_squared();
    if b2.is_nan() || b2 <= 0.0 {
        return None;
    }
    let ratios: Vec<f64> = pairs
        .iter()
        .filter_map(|(l, r)| {
            let pl = board_pose_from_corners(left, board, l).ok()?;
            let pr = board_pose_from_corners(right, board, r).ok()?;
            // right_from_left measured = right_from_board · board_from_left.
            let measured = pr.left_from_board * pl.left_from_board.inverse();
            Some(measured.translation_m().dot(&t) / b2)
        })
        .collect();
    Some(StereoCheck {
        poses: ratios.len(),
        baseline_ratio: crate::stats::median(&ratios)?,
    })
}
