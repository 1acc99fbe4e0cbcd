//! Checkerboard stereo pairs rendered in the test (pinhole cameras, 640×360, 4×4 supersampled)
//! and the `calib stereo` command on them: shared by the calib_cli and
//! calib_report tests.

use std::path::Path;

use assert_cmd::Command;

use super::{bin, repo};
use lidarstereo::camera::{CameraModel, Rig, RigQuality};
use lidarstereo::geom::{Left, Right, Transform};
use lidarstereo::image::{AnyImage, ImageBuf};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Vector3};

pub const BOARD: &str = "calib/boards/checker-8x5-80mm.json";

pub fn truth_rig() -> Rig {
    let left = CameraModel::pinhole(640, 360, 450.0, 452.0, 322.0, 178.5);
    let right = CameraModel::pinhole(640, 360, 451.0, 451.5, 318.0, 181.0);
    Rig {
        left,
        right: Some(right),
        right_from_left: Some(Transform::<Right, Left>::new(
            Rotation3::from_euler_angles(0.004, -0.01, 0.002),
            Vector3::new(-0.1, 0.001, 0.002),
        )),
        left_from_lidar: None,
        images_rectified: false,
        rectification: None,
        quality: RigQuality::default(),
    }
}

/// The board image seen by `cam` at `cam_from_board`: squares of 80 mm, the pattern's corner
/// square dark, a white border of one square, gray beyond.
pub fn render(cam: &CameraModel, cam_from_board: &IsometryMatrix3<f64>) -> AnyImage {
    let (cols, rows, sq) = (8.0, 5.0, 0.08);
    let r = cam_from_board.rotation.matrix();
    let t = cam_from_board.translation.vector;
    let h = cam.k_matrix() * Matrix3::from_columns(&[r.column(0).into(), r.column(1).into(), t]);
    let h_inv = h.try_inverse().unwrap();
    let shade = |u: f64, v: f64| -> f64 {
        let p = h_inv * Vector3::new(u, v, 1.0);
        let (x, y) = (p.x / p.z, p.y / p.z);
        let inside = |lo: f64, hi: f64, a: f64| a >= lo && a < hi;
        if inside(-sq, cols * sq, x) && inside(-sq, rows * sq, y) {
            let parity = ((x / sq).floor() as i64 + (y / sq).floor() as i64).rem_euclid(2);
            if parity == 0 { 30.0 } else { 220.0 }
        } else if inside(-2.0 * sq, (cols + 1.0) * sq, x) && inside(-2.0 * sq, (rows + 1.0) * sq, y)
        {
            220.0
        } else {
            120.0
        }
    };
    let n = 4;
    AnyImage::Gray8(ImageBuf::from_fn(cam.width, cam.height, |px, py| {
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                let du = (f64::from(i) + 0.5) / f64::from(n) - 0.5;
                let dv = (f64::from(j) + 0.5) / f64::from(n) - 0.5;
                s += shade(f64::from(px) + du, f64::from(py) + dv);
            }
        }
        (s / f64::from(n * n)).round() as u8
    }))
}

/// Board poses in the left camera: 1.1–1.6 m away, tilted up to ~35°, spread over the image.
pub fn poses(parallel: bool) -> Vec<IsometryMatrix3<f64>> {
    let mut out = Vec::new();
    let centre = Vector3::new(3.5 * 0.08, 2.0 * 0.08, 0.0);
    for k in 0..9 {
        let a = f64::from(k);
        let (rx, ry, rz) = if parallel {
            (0.3, -0.2, 0.05)
        } else {
            (
                0.5 * (1.3 * a).sin(),
                0.5 * (0.9 * a + 1.0).cos(),
                0.15 * (2.1 * a).sin(),
            )
        };
        let rot = Rotation3::from_euler_angles(rx, ry, rz);
        let c = Vector3::new(
            0.25 * (1.7 * a).sin(),
            0.12 * (2.3 * a).cos(),
            1.1 + 0.06 * a,
        );
        out.push(IsometryMatrix3::from_parts((c - rot * centre).into(), rot));
    }
    out
}

/// Writes the pairs under `dir/NN/{left,right}.png`.
pub fn write_pairs(dir: &Path, poses: &[IsometryMatrix3<f64>]) {
    let rig = truth_rig();
    let right = rig.right.unwrap();
    let rfl = rig.right_from_left.unwrap();
    for (k, p) in poses.iter().enumerate() {
        let d = dir.join(format!("{k:02}"));
        std::fs::create_dir_all(&d).unwrap();
        lidarstereo::io::write_image(&d.join("left.png"), &render(&rig.left, p)).unwrap();
        lidarstereo::io::write_image(&d.join("right.png"), &render(&right, &(rfl.isometry() * p)))
            .unwrap();
    }
}

pub fn stereo_cmd(dir: &Path, out: &Path) -> Command {
    let mut cmd = bin();
    cmd.current_dir(repo("")).args([
        "calib",
        "stereo",
        "--board",
        BOARD,
        "--left",
        &format!("{}/*/left.png", dir.display()),
        "--right",
        &format!("{}/*/right.png", dir.display()),
        "--out",
        out.to_str().unwrap(),
    ]);
    cmd
}
