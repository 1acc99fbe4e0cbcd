//! `calib lidar` end to end on `synth calib` renders (640 × 360, 12 poses, a random true
//! extrinsic): the detector's corners, the board found in each rosette cloud, the output rig's
//! extrinsic against the truth, the quality block, the report, the gate and bad input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use std::path::Path;

use lidarstereo::geom::Transform;
use lidarstereo::io;
use nalgebra::{Rotation3, Vector3};

#[test]
fn calib_lidar_recovers_the_synthetic_extrinsic_and_gates() {
    let tmp = tempfile::tempdir().unwrap();
    let mut rig = io::read_rig(Path::new("calib/zed2i-mid70.json")).unwrap();
    let nominal = rig.left_from_lidar.unwrap();
    rig.left_from_lidar = Some(Transform::new(
        Rotation3::new(Vector3::new(0.02, -0.035, 0.03)) * nominal.rotation(),
        nominal.translation_m() + Vector3::new(-0.07, 0.04, 0.09),
    ));
    rig.rectification = None;
    let rig_path = tmp.path().join("true-rig.json");
    io::write_rig(&rig_path, &rig, None).unwrap();
    let synth = tmp.path().join("synth");
    bin()
        .args([
            "synth",
            "calib",
            "--views",
            "12",
            "--width-px",
            "640",
            "--height-px",
            "360",
        ])
        .args(["--window-s", "1", "--seed", "5", "--rig"])
        .arg(&rig_path)
        .arg("--out")
        .arg(&synth)
        .assert()
        .success();
    let out = tmp.path().join("out.json");
    let report = tmp.path().join("report");
    let run = |extra: &[&str]| {
        let mut c = bin();
        c.args([
            "calib",
            "lidar",
            "--board",
            "calib/boards/checker-8x5-80mm.json",
            "--rig",
        ])
        .arg(synth.join("rig.json"))
        .arg("--captures")
        .arg(synth.join("captures"))
        .arg("--out")
        .arg(&out)
        .args(extra);
        c
    };
    run(&["--report", report.to_str().unwrap(), "--max-rms-mm", "40"])
        .assert()
        .success();
    let got = io::read_rig(&out).unwrap();
    let truth = rig.left_from_lidar.unwrap();
    let est = got.left_from_lidar.unwrap();
    let d = est.inverse() * truth;
    let rot_deg = d.rotation().angle().to_degrees();
    let tr_mm = (est.translation_m() - truth.translation_m()).norm() * 1e3;
    let q = &got.quality.entries["lidar_camera"];
    eprintln!("cli: rot {rot_deg:.4} deg, trans {tr_mm:.2} mm, quality {q}");
    // At 640 × 360 the detector's corners are the weak side: bounds looser than the
    // library tests', and the errors within three reported standard deviations.
    assert!(rot_deg < 0.2 && tr_mm < 10.0, "{rot_deg} {tr_mm}");
    assert!(rot_deg < 3.0 * q["rotation_std_total_deg"].as_f64().unwrap());
    assert!(tr_mm < 3.0 * q["translation_std_total_mm"].as_f64().unwrap());
    // The detector misses 5 of the 12 boards at this size (grid-too-small, refinement-failed).
    assert!(q["views_used"].as_u64().unwrap() >= 6, "{q}");
    assert!(q["board_reprojection_rms_px"].as_f64().unwrap() < 0.5);
    assert!(q["livox_mean_abs_du_px"].as_f64().unwrap() < 3.0);
    assert!(report.join("index.html").is_file() && report.join("overlay_000000.png").is_file());
    // An existing --out is refused without --force, before any work.
    let a = run(&["--max-rms-mm", "1"]).assert().code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(err.contains("exists; give --force"), "{err}");
    // The gate: exit 1 naming the gate, nothing written; --no-gate writes it anyway.
    std::fs::remove_file(&out).unwrap();
    let a = run(&["--max-rms-mm", "1"]).assert().code(1);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        err.contains("point-to-plane RMS (mm)") && err.contains("not written"),
        "{err}"
    );
    assert!(!out.exists());
    run(&["--max-rms-mm", "1", "--no-gate"]).assert().success();
    assert!(out.is_file());
    // Left and right images swapped: exit 1 naming the cause, nothing written.
    let swapped = tmp.path().join("swapped");
    for entry in std::fs::read_dir(synth.join("captures")).unwrap() {
        let src = entry.unwrap().path();
        let dst = swapped.join(src.file_name().unwrap());
        std::fs::create_dir_all(&dst).unwrap();
        std::fs::copy(src.join("left.png"), dst.join("right.png")).unwrap();
        std::fs::copy(src.join("right.png"), dst.join("left.png")).unwrap();
        std::fs::copy(src.join("cloud.pcd"), dst.join("cloud.pcd")).unwrap();
    }
    let out2 = tmp.path().join("swapped.json");
    let a = bin()
        .args([
            "calib",
            "lidar",
            "--board",
            "calib/boards/checker-8x5-80mm.json",
            "--rig",
        ])
        .arg(synth.join("rig.json"))
        .arg("--captures")
        .arg(&swapped)
        .arg("--out")
        .arg(&out2)
        .assert()
        .code(1);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(err.contains("appear swapped"), "{err}");
    assert!(!out2.exists());
    // Bad input: an empty captures folder, exit 2 naming it.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let a = bin()
        .args([
            "calib",
            "lidar",
            "--board",
            "calib/boards/checker-8x5-80mm.json",
            "--rig",
        ])
        .arg(synth.join("rig.json"))
        .arg("--captures")
        .arg(&empty)
        .arg("--out")
        .arg(tmp.path().join("x.json"))
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(err.contains("no capture folders"), "{err}");
}
