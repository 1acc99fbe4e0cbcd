//! `calib stereo` and `calib compare` end to end on checkerboard pairs rendered here (pinhole
//! cameras, 640×360, 4×4 supersampled: milliseconds per image, where `synth calib` takes
//! seconds), with the exit codes of bad input and of the `--max-rms-px` gate.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use lidarstereo::camera::{CameraModel, Rig, RigQuality};
use lidarstereo::geom::{Left, Right, Transform};
use lidarstereo::image::{AnyImage, ImageBuf};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Vector3};

const BOARD: &str = "calib/boards/checker-8x5-80mm.json";

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn lidarstereo() -> Command {
    Command::cargo_bin("lidarstereo").unwrap()
}

fn truth_rig() -> Rig {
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
fn render(cam: &CameraModel, cam_from_board: &IsometryMatrix3<f64>) -> AnyImage {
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
fn poses(parallel: bool) -> Vec<IsometryMatrix3<f64>> {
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
fn write_pairs(dir: &Path, poses: &[IsometryMatrix3<f64>]) {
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

fn stereo_cmd(dir: &Path, out: &Path) -> Command {
    let mut cmd = lidarstereo();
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

#[test]
fn calib_stereo_writes_the_rig_quality_block_and_opencv_yaml() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pairs");
    write_pairs(&dir, &poses(false));
    let out = tmp.path().join("rig.json");
    let yaml = tmp.path().join("stereo.yml");
    let run = stereo_cmd(&dir, &out)
        .args([
            "--export-opencv",
            yaml.to_str().unwrap(),
            "--json",
            "--max-rms-px",
            "0.5",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["views_used"], 9, "{report}");
    assert_eq!(report["gate_passed"], true);
    let rig = lidarstereo::io::read_rig(&out).unwrap();
    let truth = truth_rig();
    println!("calib stereo on rendered pairs: {report}");
    for (got, want) in [
        (rig.left.fx_px, truth.left.fx_px),
        (rig.left.cx_px, truth.left.cx_px),
        (rig.right.unwrap().fy_px, truth.right.unwrap().fy_px),
    ] {
        assert!((got / want - 1.0).abs() < 5e-3, "{got} vs {want}");
    }
    let b = rig.right_from_left.unwrap().translation_m().norm();
    assert!((b / 0.100_025 - 1.0).abs() < 1e-2, "baseline {b}");
    let q = &rig.quality.entries;
    for key in [
        "rms_px",
        "views_used",
        "left_rms_px",
        "right_rms_px",
        "per_view",
        "outliers",
        "stds",
        "epipolar_rms_px",
        "mean_reprojection_error_px",
        "baseline_std_m",
    ] {
        assert!(q.contains_key(key), "quality.{key} missing");
    }
    assert_eq!(q["per_view"].as_array().unwrap().len(), 9);
    assert!(
        q["per_view"][0]["images"]
            .as_str()
            .unwrap()
            .contains("00/left.png")
    );
    assert!(q["rms_px"].as_f64().unwrap() < 0.2, "{}", q["rms_px"]);
    assert!(rig.rectification.is_some());
    // The OpenCV file holds the stereo keys and rms.
    let fs = lidarstereo::io::read_opencv_storage(&yaml).unwrap();
    for key in [
        "M1",
        "D1",
        "M2",
        "D2",
        "R",
        "T",
        "R1",
        "R2",
        "P1",
        "P2",
        "Q",
        "image_width",
        "image_height",
        "rms",
    ] {
        assert!(fs.get(key).is_some(), "{key} missing from the OpenCV YAML");
    }

    // The gate: exit 1, the rig still written.
    std::fs::remove_file(&out).unwrap();
    let gated = stereo_cmd(&dir, &out)
        .args(["--max-rms-px", "1e-6"])
        .output()
        .unwrap();
    assert_eq!(gated.status.code(), Some(1));
    assert!(out.is_file());

    // compare: the calibration against the truth, left camera; identical files give 0.
    let truth_path = tmp.path().join("truth.json");
    lidarstereo::io::write_rig(&truth_path, &truth, None).unwrap();
    let png = tmp.path().join("diff.png");
    let cmp = lidarstereo()
        .args([
            "calib",
            "compare",
            out.to_str().unwrap(),
            truth_path.to_str().unwrap(),
            "--json",
            "--heatmap",
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        cmp.status.success(),
        "{}",
        String::from_utf8_lossy(&cmp.stderr)
    );
    let c: serde_json::Value = serde_json::from_slice(&cmp.stdout).unwrap();
    println!(
        "calib compare vs truth: median {} worst {}",
        c["median_px"], c["worst_px"]
    );
    assert!(c["median_px"].as_f64().unwrap() < 0.3, "{c}");
    assert!(png.is_file());
    let same = lidarstereo()
        .args([
            "calib",
            "compare",
            truth_path.to_str().unwrap(),
            truth_path.to_str().unwrap(),
            "--json",
            "--camera",
            "right",
        ])
        .output()
        .unwrap();
    let s: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert!(s["worst_px"].as_f64().unwrap() < 1e-6, "{s}");
}

#[test]
fn bad_input_exits_2_naming_images_and_reasons() {
    let tmp = tempfile::tempdir().unwrap();
    // Parallel boards: the closed form cannot find the intrinsics.
    let dir = tmp.path().join("parallel");
    write_pairs(&dir, &poses(true)[..4]);
    let out = tmp.path().join("rig.json");
    let run = stereo_cmd(&dir, &out).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("degenerate") && err.contains("00/left.png"),
        "{err}"
    );
    assert!(!out.exists());

    // Too few pairs, with blank images that name why they were left out.
    let dir = tmp.path().join("few");
    write_pairs(&dir, &poses(false)[..2]);
    let blank = dir.join("02");
    std::fs::create_dir_all(&blank).unwrap();
    let gray = AnyImage::Gray8(ImageBuf::from_fn(640, 360, |_, _| 128));
    lidarstereo::io::write_image(&blank.join("left.png"), &gray).unwrap();
    lidarstereo::io::write_image(&blank.join("right.png"), &gray).unwrap();
    let run = stereo_cmd(&dir, &out).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("2 usable image pairs") && err.contains("02/left.png: board not found"),
        "{err}"
    );

    // Unequal counts.
    std::fs::remove_file(blank.join("right.png")).unwrap();
    let run = stereo_cmd(&dir, &out).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--left matches 3 images and --right 2"),
        "{err}"
    );

    // A pattern that matches nothing.
    let run = stereo_cmd(&tmp.path().join("none"), &out).output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("no file matches"));
}
