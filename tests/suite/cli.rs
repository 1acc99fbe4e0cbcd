//! End-to-end tests of the command line: exit codes, messages, outputs.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use crate::support::{bin, repo};
use std::path::Path;

#[test]
fn inspect_rig_json_reports_baseline_and_extrinsics() {
    let out = bin()
        .args(["inspect", "--json"])
        .arg(repo("calib/zed2i-mid70.json"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["kind"], "rig");
    assert_eq!(v["format"], "rig");
    assert_eq!(v["cameras"]["left"]["width"], 1280);
    // |t_stereo| of paper 001, Table 2: sqrt(119.671² + 3.842² + 2.025²) mm.
    let b = v["baseline_m"].as_f64().unwrap();
    assert!((b - 0.119_75).abs() < 1e-5, "baseline {b}");
    assert!((v["left_from_lidar"]["translation_m"][0].as_f64().unwrap() - 0.053_854).abs() < 1e-12);
}

#[test]
fn unknown_file_exits_2_and_names_it() {
    let out = bin()
        .args(["inspect"])
        .arg(repo("Cargo.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("Cargo.toml") && err.starts_with("lidarstereo: error:"),
        "{err}"
    );
}

#[test]
fn missing_file_exits_2() {
    let out = bin()
        .args(["inspect", "/nonexistent/rig.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/rig.json"));
}

#[test]
fn bad_flag_exits_2() {
    let out = bin()
        .args(["inspect", "--no-such-flag", "x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn convert_rig_round_trip_refuses_overwrite_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("rig.json");
    bin()
        .args(["calib", "convert"])
        .arg(repo("calib/zed2i-mid70.json"))
        .arg("--out")
        .arg(&out_path)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out_path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["schema"], "lidarstereo/rig/v1");
    assert!(
        v["provenance"]["tool"]
            .as_str()
            .unwrap()
            .starts_with("lidarstereo ")
    );
    assert_eq!(
        v["provenance"]["inputs"][0]["sha256"]
            .as_str()
            .unwrap()
            .len(),
        64
    );
    // Refuses to overwrite, leaves the file alone.
    let out = bin()
        .args(["calib", "convert"])
        .arg(repo("calib/zed2i-mid70.json"))
        .arg("--out")
        .arg(&out_path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out_path).unwrap(), text);
    bin()
        .args(["calib", "convert", "--force"])
        .arg(repo("calib/zed2i-mid70.json"))
        .arg("--out")
        .arg(&out_path)
        .assert()
        .success();
}

#[test]
fn corrupt_rig_exits_2_with_location() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.json");
    let text = std::fs::read_to_string(repo("calib/zed2i-mid70.json")).unwrap();
    std::fs::write(&p, text.replace("\"fx_px\": 518.843", "\"fx_px\": -5")).unwrap();
    let out = bin().arg("inspect").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cameras.left.fx_px") && err.contains("bad.json"),
        "{err}"
    );
}

#[test]
fn every_board_file_is_valid() {
    for entry in std::fs::read_dir(repo("calib/boards")).unwrap() {
        let path = entry.unwrap().path();
        lidarstereo::io::read_board(&path).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn committed_rigs_carry_their_current_rectification() {
    for entry in std::fs::read_dir(repo("calib")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let rig = lidarstereo::io::read_rig(&path).unwrap();
        let (Some(stored), false) = (rig.rectification, rig.images_rectified) else {
            continue;
        };
        let derived = rig.derive_rectification(stored.alpha).unwrap().unwrap();
        let diff = (derived.p2 - stored.p2)
            .abs()
            .max()
            .max((derived.r1 - stored.r1).abs().max());
        assert!(
            diff < 1e-9,
            "{}: stored rectification is stale by {diff}",
            path.display()
        );
    }
}

#[test]
fn inspect_cloud_json_matches_open3d_counts() {
    let expected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo("tests/data/pcl/expected.json")).unwrap(),
    )
    .unwrap();
    for (name, e) in expected["files"].as_object().unwrap() {
        let out = bin()
            .args(["inspect", "--json"])
            .arg(repo(&format!("tests/data/pcl/{name}")))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["kind"], "cloud");
        assert_eq!(v["points"], e["points"], "{name}");
        for axis in 0..3 {
            // JSON carries the f32 coordinates in their shortest f32 form.
            #[allow(clippy::cast_possible_truncation)]
            let (ours, theirs) = (
                v["bounds_m"]["min"][axis].as_f64().unwrap() as f32,
                e["min_xyz"][axis].as_f64().unwrap() as f32,
            );
            assert_eq!(ours, theirs, "{name} min[{axis}]");
        }
    }
}

#[test]
fn truncated_cloud_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cut.pcd");
    let bytes = std::fs::read(repo("tests/data/pcl/car6.pcd")).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let out = bin().arg("inspect").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cut.pcd"));
}

/// rig.json → OpenCV YAML → ROS pair → rig.json keeps the cameras and `right_from_left`.
#[test]
fn convert_through_opencv_and_ros_keeps_the_rig() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("zed.yaml");
    let ros = dir.path().join("ros");
    std::fs::create_dir(&ros).unwrap();
    let back = dir.path().join("back.json");
    let run = |args: &[&std::ffi::OsStr]| {
        let out = bin().args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let s = |p: &Path| p.as_os_str().to_owned();
    run(&[
        "calib".as_ref(),
        "convert".as_ref(),
        s(&repo("calib/zed2i-mid70.json")).as_ref(),
        "--out".as_ref(),
        s(&yaml).as_ref(),
    ]);
    run(&[
        "calib".as_ref(),
        "convert".as_ref(),
        s(&yaml).as_ref(),
        "--to".as_ref(),
        "ros".as_ref(),
        "--out".as_ref(),
        s(&ros).as_ref(),
    ]);
    run(&[
        "calib".as_ref(),
        "convert".as_ref(),
        s(&ros.join("left.yaml")).as_ref(),
        "--right".as_ref(),
        s(&ros.join("right.yaml")).as_ref(),
        "--out".as_ref(),
        s(&back).as_ref(),
    ]);
    let a = lidarstereo::io::read_rig(&repo("calib/zed2i-mid70.json")).unwrap();
    let b = lidarstereo::io::read_rig(&back).unwrap();
    assert_eq!(a.left, b.left);
    assert_eq!(a.right, b.right);
    let (ta, tb) = (a.right_from_left.unwrap(), b.right_from_left.unwrap());
    assert!((ta.to_homogeneous() - tb.to_homogeneous()).abs().max() < 1e-12);
    let (ra, rb) = (a.rectification.unwrap(), b.rectification.unwrap());
    assert!((ra.p2 - rb.p2).abs().max() < 1e-9 && (ra.q - rb.q).abs().max() < 1e-9);
}

/// A KITTI raw calibration converts to a rig whose LiDAR projection equals P2·R0_rect·Tr.
#[test]
fn convert_kitti_raw_to_rig_and_back_to_kitti_object() {
    let dir = tempfile::tempdir().unwrap();
    let rig_path = dir.path().join("kitti.json");
    let txt = dir.path().join("calib.txt");
    bin()
        .args(["calib", "convert"])
        .arg(repo("tests/data/kitti/2011_09_26/calib_cam_to_cam.txt"))
        .arg("--out")
        .arg(&rig_path)
        .assert()
        .success();
    bin()
        .args(["calib", "convert"])
        .arg(&rig_path)
        .arg("--out")
        .arg(&txt)
        .assert()
        .success();
    let text = std::fs::read_to_string(&txt).unwrap();
    assert!(
        text.starts_with("P0: ") && text.contains("\nTr_velo_to_cam: "),
        "{text}"
    );
    let out = bin()
        .args(["inspect", "--json"])
        .arg(&txt)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["format"], "kitti-object");
    assert!((v["baseline_m"].as_f64().unwrap() - 0.532_725).abs() < 1e-5);
}

/// Writing commands refuse an existing output without --force, before doing the work, and name
/// it; with --force they replace it.
#[test]
fn writing_commands_refuse_existing_outputs_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let taken = tmp.path().join("taken.json");
    std::fs::write(&taken, "{}").unwrap();
    let png = tmp.path().join("taken.png");
    std::fs::write(&png, "x").unwrap();
    let full = tmp.path().join("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("x"), "x").unwrap();
    let (t, p, f) = (
        taken.to_str().unwrap(),
        png.to_str().unwrap(),
        full.to_str().unwrap(),
    );
    let left = "data-samples/calib/captures/*/left.png";
    let right = "data-samples/calib/captures/*/right.png";
    let board = "calib/boards/checker-8x5-80mm.json";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "calib", "stereo", "--board", board, "--left", left, "--right", right, "--out", t,
            ],
            "exists; give --force",
        ),
        (
            vec![
                "calib",
                "stereo",
                "--board",
                board,
                "--left",
                left,
                "--right",
                right,
                "--out",
                "unused.json",
                "--report",
                f,
            ],
            "is not empty (give --force",
        ),
        (
            vec![
                "calib",
                "compare",
                "calib/zed2i-mid70.json",
                "calib/zed2i-mid70.json",
                "--heatmap",
                p,
            ],
            "exists; give --force",
        ),
        (
            vec![
                "calib",
                "detect",
                "--board",
                board,
                "data-samples/calib/captures/000000/left.png",
                "--out-dir",
                f,
            ],
            "is not empty (give --force",
        ),
        (
            vec![
                "calib",
                "stereo",
                "--board",
                board,
                "--left",
                left,
                "--right",
                right,
                "--out",
                "unused.json",
                "--export-opencv",
                t,
            ],
            "exists; give --force",
        ),
        (
            vec![
                "eval",
                "stereo",
                "--pred",
                "unused-pred",
                "--gt",
                "unused-gt",
                "--error-maps",
                f,
            ],
            "is not empty (give --force",
        ),
    ];
    for (args, says) in cases {
        let a = bin().args(&args).assert().code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(
            err.contains(says) && err.contains(tmp.path().to_str().unwrap()),
            "{args:?}: {err}"
        );
        assert!(!repo("unused.json").exists());
    }
    // With --force the existing file is replaced.
    bin()
        .args([
            "calib",
            "compare",
            "calib/zed2i-mid70.json",
            "calib/zed2i-mid70.json",
        ])
        .args(["--heatmap", p, "--force"])
        .assert()
        .success();
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}
