//! Stereo calibration views against exact truth: the paper's rig with distortion, a 16×12
//! board, poses spread over the image and seeded Gaussian corner noise. Shared by the
//! calib_solve tests and examples/opencv_stereo_corners.rs (which reaches it by `#[path]`,
//! with support/rng.rs beside it).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::calib::{BoardSpec, CalibConfig, StereoCalibration, calibrate_stereo};
use lidarstereo::camera::{CameraModel, Distortion, ModelKind, Rig};
use nalgebra::{IsometryMatrix3, Point2, Rotation3, Vector3};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::rng::{normal, seeded};

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A 16×12 board (192 corners) on 0.75 × 0.6 m, squares of 5/128 m ≈ 39 mm: exactly
/// representable in float32, so OpenCV (float32 object points) sees the same board.
pub fn board() -> BoardSpec {
    let mut b =
        lidarstereo::io::read_board(&root().join("calib/boards/checker-8x5-80mm.json")).unwrap();
    b.cols = 16;
    b.rows = 12;
    b.square_m = 0.039_062_5;
    b.board_width_m = Some(0.75);
    b.board_height_m = Some(0.6);
    b.validate().unwrap();
    b
}

/// The paper's rig (ZED 2i + Mid-70) with distortion given to both cameras.
pub fn rig(kind: ModelKind) -> Rig {
    let mut rig = lidarstereo::io::read_rig(&root().join("calib/zed2i-mid70.json")).unwrap();
    let (l, r): (Vec<f64>, Vec<f64>) = match kind {
        ModelKind::BrownConrady => (
            vec![-0.12, 0.04, 8e-4, -5e-4, -0.008],
            vec![-0.11, 0.035, -6e-4, 4e-4, -0.006],
        ),
        ModelKind::Rational => (
            vec![-0.12, 0.04, 8e-4, -5e-4, -0.008, 0.05, -0.01, 0.002],
            vec![-0.11, 0.035, -6e-4, 4e-4, -0.006, 0.04, -0.012, 0.001],
        ),
        ModelKind::Fisheye => (
            vec![0.03, -0.012, 0.004, -0.001],
            vec![0.025, -0.01, 0.003, -0.0008],
        ),
    };
    rig.left.distortion = Distortion::from_coefficients(kind, &l).unwrap();
    let mut right = rig.right.unwrap();
    right.distortion = Distortion::from_coefficients(kind, &r).unwrap();
    rig.right = Some(right);
    rig
}

pub struct Views {
    pub left: Vec<Vec<Point2<f64>>>,
    pub right: Vec<Vec<Point2<f64>>>,
    pub poses: Vec<IsometryMatrix3<f64>>,
}

/// `n` board poses spread over the image (mrcal's advice: close, strongly tilted boards
/// covering the imager): distance 0.35–0.7 m, centre at a uniform pixel, tilted 30–60° about a
/// random in-plane axis; every corner at least 8 px inside both images.
pub fn poses(rig: &Rig, n: u32, rng: &mut ChaCha8Rng) -> Vec<IsometryMatrix3<f64>> {
    poses_with(rig, n, rng, [0.35, 0.7], [30.0, 60.0])
}

pub fn poses_with(
    rig: &Rig,
    n: u32,
    rng: &mut ChaCha8Rng,
    dist: [f64; 2],
    tilt_deg: [f64; 2],
) -> Vec<IsometryMatrix3<f64>> {
    let b = board();
    let right = rig.right.unwrap();
    let rfl = rig.right_from_left.unwrap();
    let centre_board = nalgebra::Point3::new(
        f64::from(b.cols - 1) * b.square_m / 2.0,
        f64::from(b.rows - 1) * b.square_m / 2.0,
        0.0,
    );
    // Inside the image, and inside the region where the lens model is invertible (beyond the
    // fold of the radial polynomial a real lens sees nothing, and unprojection finds another
    // ray).
    let inside = |cam: &CameraModel, p: &nalgebra::Point3<f64>| {
        cam.project(p).is_some_and(|uv| {
            uv.x >= 8.0
                && uv.y >= 8.0
                && uv.x <= f64::from(cam.width) - 9.0
                && uv.y <= f64::from(cam.height) - 9.0
                && cam
                    .undistort_normalized(&uv)
                    .is_ok_and(|n| (n.x - p.x / p.z).abs() + (n.y - p.y / p.z).abs() < 1e-6)
        })
    };
    let mut out = Vec::new();
    while out.len() < n as usize {
        let d = dist[0] + (dist[1] - dist[0]) * rng.random::<f64>();
        let uv = Point2::new(
            f64::from(rig.left.width) * rng.random::<f64>(),
            f64::from(rig.left.height) * rng.random::<f64>(),
        );
        // A pinhole ray is enough to place the board (the lens folds near the image corners).
        let c = &rig.left;
        let ray = Vector3::new((uv.x - c.cx_px) / c.fx_px, (uv.y - c.cy_px) / c.fy_px, 1.0);
        let centre = ray * (d / ray.z);
        let phi = std::f64::consts::TAU * rng.random::<f64>();
        let tilt = (tilt_deg[0] + (tilt_deg[1] - tilt_deg[0]) * rng.random::<f64>()).to_radians();
        let spin = 0.4 * (2.0 * rng.random::<f64>() - 1.0);
        let rot = Rotation3::new(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt)
            * Rotation3::new(Vector3::z() * spin);
        let t = centre - rot * centre_board.coords;
        let iso = IsometryMatrix3::from_parts(t.into(), rot);
        if b.corners_board_m().iter().all(|p| {
            let q = iso * p;
            inside(&rig.left, &q) && inside(&right, &rfl.transform_point(&q))
        }) {
            out.push(iso);
        }
    }
    out
}

/// `n` board views at [`poses`] (drawn from `seed`), corners projected exactly and perturbed by
/// N(0, σ²) per coordinate (noise drawn from `seed` + 1000).
pub fn views(rig: &Rig, n: u32, noise_px: f64, seed: u64) -> Views {
    views_at(rig, poses(rig, n, &mut seeded(seed)), noise_px, seed + 1000)
}

pub fn views_at(rig: &Rig, poses: Vec<IsometryMatrix3<f64>>, noise_px: f64, seed: u64) -> Views {
    let b = board();
    let right = rig.right.unwrap();
    let rfl = rig.right_from_left.unwrap();
    let mut rng = seeded(seed);
    let mut out = Views {
        left: Vec::new(),
        right: Vec::new(),
        poses: Vec::new(),
    };
    for pose in poses {
        let mut project = |cam: &CameraModel, iso: &IsometryMatrix3<f64>| -> Vec<Point2<f64>> {
            b.corners_board_m()
                .iter()
                .map(|p| {
                    let uv = cam.project(&(iso * p)).unwrap();
                    Point2::new(
                        uv.x + noise_px * normal(&mut rng),
                        uv.y + noise_px * normal(&mut rng),
                    )
                })
                .collect()
        };
        out.left.push(project(&rig.left, &pose));
        out.right.push(project(&right, &(rfl.isometry() * pose)));
        out.poses.push(pose);
    }
    out
}

pub fn size(c: &CameraModel) -> (u32, u32) {
    (c.width, c.height)
}

pub fn stereo(rig: &Rig, v: &Views, config: &CalibConfig) -> StereoCalibration {
    calibrate_stereo(
        &board(),
        size(&rig.left),
        size(&rig.right.unwrap()),
        &v.left,
        &v.right,
        config,
    )
    .unwrap()
}
