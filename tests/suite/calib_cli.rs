//! `calib stereo` and `calib compare` end to end on checkerboard pairs rendered here (pinhole
//! cameras, 640×360, 4×4 supersampled: milliseconds per image, where `synth calib` takes
//! seconds), with the exit codes of bad input and of the `--max-rms-px` gate.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::{bin, repo};
use lidarstereo::image::{AnyImage, ImageBuf};

use crate::support::calib_pairs;
use calib_pairs::*;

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

    // The gate: exit 1, nothing written; --no-gate writes anyway.
    std::fs::remove_file(&out).unwrap();
    std::fs::remove_file(&yaml).unwrap();
    let gated = stereo_cmd(&dir, &out)
        .args(["--max-rms-px", "1e-6", "--export-opencv"])
        .arg(&yaml)
        .output()
        .unwrap();
    assert_eq!(gated.status.code(), Some(1));
    let why = String::from_utf8_lossy(&gated.stderr);
    assert!(
        why.contains("exceeds --max-rms-px 0.000001: nothing written"),
        "{why}"
    );
    assert!(!out.exists() && !yaml.exists());
    let forced = stereo_cmd(&dir, &out)
        .args(["--max-rms-px", "1e-6", "--no-gate"])
        .output()
        .unwrap();
    assert_eq!(forced.status.code(), Some(0));
    assert!(out.is_file());

    // A board file without the backing size: the cameras need only the pattern; calib lidar
    // refuses it, naming the file.
    let mut spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo(BOARD)).unwrap()).unwrap();
    let keys = spec.as_object_mut().unwrap();
    keys.remove("board_width_m");
    keys.remove("board_height_m");
    keys.remove("pattern_offset_m");
    let bare = tmp.path().join("pattern-only.json");
    std::fs::write(&bare, spec.to_string()).unwrap();
    let bare_rig = tmp.path().join("bare-rig.json");
    let run = bin()
        .args(["calib", "stereo", "--json", "--board"])
        .arg(&bare)
        .arg("--left")
        .arg(format!("{}/*/left.png", dir.display()))
        .arg("--right")
        .arg(format!("{}/*/right.png", dir.display()))
        .arg("--out")
        .arg(&bare_rig)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let bare_report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(bare_report["rms_px"], report["rms_px"]);
    let lidar = bin()
        .args(["calib", "lidar", "--rig"])
        .arg(&bare_rig)
        .arg("--board")
        .arg(&bare)
        .arg("--captures")
        .arg(&dir)
        .arg("--out")
        .arg(tmp.path().join("lidar-rig.json"))
        .output()
        .unwrap();
    assert_eq!(lidar.status.code(), Some(2));
    let why = String::from_utf8_lossy(&lidar.stderr);
    assert!(
        why.contains("pattern-only.json")
            && why
                .contains("no backing size (board_width_m, board_height_m): calib lidar needs it"),
        "{why}"
    );

    // compare: the calibration against the truth, left camera; identical files give 0.
    let truth_path = tmp.path().join("truth.json");
    lidarstereo::io::write_rig(&truth_path, &truth, None).unwrap();
    let png = tmp.path().join("diff.png");
    let cmp = bin()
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
    let same = bin()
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
