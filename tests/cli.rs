//! End-to-end tests of the command line: exit codes, messages, outputs.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::{Path, PathBuf};

use assert_cmd::Command;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn lidarstereo() -> Command {
    Command::cargo_bin("lidarstereo").unwrap()
}

#[test]
fn inspect_rig_json_reports_baseline_and_extrinsics() {
    let out = lidarstereo()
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
    let out = lidarstereo()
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
    let out = lidarstereo()
        .args(["inspect", "/nonexistent/rig.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/rig.json"));
}

#[test]
fn bad_flag_exits_2() {
    let out = lidarstereo()
        .args(["inspect", "--no-such-flag", "x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn convert_rig_round_trip_refuses_overwrite_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("rig.json");
    lidarstereo()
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
    let out = lidarstereo()
        .args(["calib", "convert"])
        .arg(repo("calib/zed2i-mid70.json"))
        .arg("--out")
        .arg(&out_path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out_path).unwrap(), text);
    lidarstereo()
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
    let out = lidarstereo().arg("inspect").arg(&p).output().unwrap();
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
