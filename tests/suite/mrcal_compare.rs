//! `calib compare` reads a hand-written mrcal `.cameramodel`: against the same camera as a
//! rig.json the difference is zero, against one with fx 1 % larger it is not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use lidarstereo::camera::{CameraModel, Distortion, Rig, RigQuality};

const MODEL: &str = "# hand-written\n{\n    'lensmodel': 'LENSMODEL_OPENCV5',\n    'intrinsics': [ 450.0, 452.0, 322.0, 178.5, -0.12, 0.05, 0.001, -0.0005, 0.0 ],\n    'extrinsics': [ 0, 0, 0, 0, 0, 0 ],\n    'imagersize': [ 640, 360 ],\n}\n";

fn rig(fx: f64) -> Rig {
    let mut left = CameraModel::pinhole(640, 360, fx, 452.0, 322.0, 178.5);
    left.distortion = Distortion::BrownConrady {
        k: [-0.12, 0.05, 0.0],
        p: [0.001, -0.0005],
    };
    Rig {
        left,
        right: None,
        right_from_left: None,
        left_from_lidar: None,
        images_rectified: false,
        rectification: None,
        quality: RigQuality::default(),
    }
}

fn compare(a: &std::path::Path, b: &std::path::Path) -> serde_json::Value {
    let out = bin()
        .args([
            "calib",
            "compare",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn compare_reads_a_cameramodel() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("left.cameramodel");
    std::fs::write(&model, MODEL).unwrap();
    let same = tmp.path().join("same.json");
    lidarstereo::io::write_rig(&same, &rig(450.0), None).unwrap();
    let s = compare(&model, &same);
    assert!(s["worst_px"].as_f64().unwrap() < 1e-6, "{s}");
    // fx 1 % larger: at the image edge (~320 px from cx) up to ~3 px before the rotation fit.
    let other = tmp.path().join("other.json");
    lidarstereo::io::write_rig(&other, &rig(454.5), None).unwrap();
    let d = compare(&model, &other);
    let worst = d["worst_px"].as_f64().unwrap();
    println!("fx +1 %: worst {worst} px, median {}", d["median_px"]);
    assert!(worst > 0.3 && worst < 10.0, "{d}");
}
