//! Writes 20 noisy stereo views of a 16×12 board (corners rounded to float32, as OpenCV takes
//! them), the truth and our stereo calibration (outlier rejection off, so both tools fit the
//! same corners) to OUT.json, for `bench/peers/opencv_stereo_calibrate.py` to fit with cv2.
//! The views are the calib_solve tests' own (tests/support/calib_views.rs).
//!
//! Usage: `cargo run --release --example opencv_stereo_corners -- OUT.json`
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

#[path = "../tests/support/calib_views.rs"]
mod calib_views;
#[path = "../tests/support/rng.rs"]
mod rng;

use calib_views::{board, rig, stereo, views};
use lidarstereo::calib::CalibConfig;
use lidarstereo::camera::{CameraModel, ModelKind};
use nalgebra::Point2;

fn main() -> anyhow::Result<()> {
    let Some(path) = std::env::args_os().nth(1) else {
        anyhow::bail!("usage: opencv_stereo_corners OUT.json");
    };
    let rig = rig(ModelKind::BrownConrady);
    let mut v = views(&rig, 20, 0.2, 11);
    // OpenCV takes float32 corners: round ours the same way so both fit identical data.
    #[allow(clippy::cast_possible_truncation)]
    for p in v.left.iter_mut().chain(v.right.iter_mut()).flatten() {
        *p = Point2::new(f64::from(p.x as f32), f64::from(p.y as f32));
    }
    let config = CalibConfig {
        outlier_k_sigma: None,
        ..CalibConfig::default()
    };
    let s = stereo(&rig, &v, &config);
    let cam = |c: &CameraModel| {
        serde_json::json!({"fx": c.fx_px, "fy": c.fy_px, "cx": c.cx_px, "cy": c.cy_px,
            "dist": c.distortion.coefficients()})
    };
    let pts = |views: &[Vec<Point2<f64>>]| -> Vec<Vec<[f64; 2]>> {
        views
            .iter()
            .map(|v| v.iter().map(|p| [p.x, p.y]).collect())
            .collect()
    };
    let rt = |t: &lidarstereo::geom::Transform<
        lidarstereo::geom::Right,
        lidarstereo::geom::Left,
    >| {
        let r = t.rotation();
        let m = r.matrix();
        serde_json::json!({
            "R": (0..3).map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "T": t.translation_m().iter().copied().collect::<Vec<_>>(),
        })
    };
    let b = board();
    let doc = serde_json::json!({
        "image_size": [rig.left.width, rig.left.height],
        "object_points": b.corners_board_m().iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
        "left": pts(&v.left),
        "right": pts(&v.right),
        "noise_px": 0.2,
        "truth": {"left": cam(&rig.left), "right": cam(&rig.right.unwrap()), "extrinsic": rt(&rig.right_from_left.unwrap())},
        "ours": {"rms_px": s.rms_px, "left": cam(&s.left), "right": cam(&s.right), "extrinsic": rt(&s.right_from_left),
                 "baseline_m": s.baseline_m, "baseline_std_m": s.baseline_std_m},
    });
    std::fs::write(path, serde_json::to_string(&doc)?)?;
    Ok(())
}
