//! The epipolar error of a rectification: RMS of the row difference of corresponding corners
//! after undistortion and rectification (ROS camera_calibration's `epipolar_error`).

use nalgebra::{Matrix3, Point2, Vector3};

use super::mono_problem::Observation;
use crate::camera::{CameraModel, Rectification};

/// The rectified pixel of `uv`: converged undistortion, then `P · R · (x, y, 1)`.
fn rectified_px(
    cam: &CameraModel,
    r: &Matrix3<f64>,
    p: &Matrix3<f64>,
    uv: &Point2<f64>,
) -> Option<Point2<f64>> {
    let n = cam.undistort_normalized(uv).ok()?;
    let q = p * r * Vector3::new(n.x, n.y, 1.0);
    (q.z > 0.0).then(|| Point2::new(q.x / q.z, q.y / q.z))
}

/// RMS over corners seen (and kept) in both cameras of `v_left − v_right` after rectification,
/// px; `None` when no corner is seen by both.
pub(crate) fn epipolar_rms_px(
    left: &CameraModel,
    right: &CameraModel,
    rect: &Rectification,
    obs: &[Observation],
    active: &[bool],
    n_views: usize,
) -> Option<f64> {
    let p1 = rect.p1.fixed_view::<3, 3>(0, 0).into_owned();
    let p2 = rect.p2.fixed_view::<3, 3>(0, 0).into_owned();
    // Per view, the left corners' rectified rows by corner index.
    let mut left_rows: Vec<std::collections::BTreeMap<usize, f64>> =
        vec![Default::default(); n_views];
    for (o, _) in obs.iter().zip(active).filter(|(o, a)| **a && o.camera == 0) {
        if let (Some(map), Some(q)) = (
            left_rows.get_mut(o.view),
            rectified_px(left, &rect.r1, &p1, &o.uv_px),
        ) {
            map.insert(o.corner, q.y);
        }
    }
    let diffs: Vec<f64> = obs
        .iter()
        .zip(active)
        .filter(|(o, a)| **a && o.camera == 1)
        .filter_map(|(o, _)| {
            let vl = left_rows.get(o.view)?.get(&o.corner)?;
            let q = rectified_px(right, &rect.r2, &p2, &o.uv_px)?;
            Some(vl - q.y)
        })
        .collect();
    crate::stats::rms(&diffs)
}
