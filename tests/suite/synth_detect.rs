//! The checkerboard detector on `synth calib` renders: the detected corners, in canonical order,
//! land on the renderer's exact corners. This ties the renderer's truth to the detector.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use crate::support::{bin, repo};

#[test]
fn detected_corners_match_synth_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib");
    bin()
        .args([
            "synth",
            "calib",
            "--views",
            "2",
            "--seed",
            "5",
            "--width-px",
            "640",
            "--height-px",
            "360",
            "--window-s",
            "0.2",
        ])
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let det_dir = dir.path().join("det");
    let images: Vec<_> = (0..2)
        .map(|i| out.join(format!("captures/{i:06}/left.png")))
        .collect();
    bin()
        .args(["calib", "detect", "--board"])
        .arg(repo("calib/boards/checker-8x5-80mm.json"))
        .args(&images)
        .arg("--out-dir")
        .arg(&det_dir)
        .assert()
        .success();
    let mut found = 0;
    for i in 0..2 {
        let det: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(det_dir.join(format!("{i:06}-left.corners.json"))).unwrap(),
        )
        .unwrap();
        // A board seen from afar (squares of ~5 px at this size) may be missed; one found must be right.
        if det["found"] != true {
            continue;
        }
        found += 1;
        let corners = det["corners_px"]
            .as_array()
            .unwrap_or_else(|| panic!("no corners_px in {det}"));
        let truth =
            std::fs::read_to_string(out.join(format!("truth/{i:06}/corners_left.csv"))).unwrap();
        let truth: Vec<(f64, f64)> = truth
            .lines()
            .skip(1)
            .map(|l| {
                let c: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
                (c[3], c[4])
            })
            .collect();
        assert_eq!(corners.len(), truth.len(), "view {i}: {det}");
        let sq: f64 = corners
            .iter()
            .zip(&truth)
            .map(|(c, t)| {
                (c[0].as_f64().unwrap() - t.0).powi(2) + (c[1].as_f64().unwrap() - t.1).powi(2)
            })
            .sum();
        #[allow(clippy::cast_precision_loss)]
        let rms = (sq / truth.len() as f64).sqrt();
        // Blurred, noisy 640x360 renders: a wrong order would be off by whole squares (> 10 px).
        assert!(
            rms < 0.3,
            "view {i}: detected corners are {rms:.3} px RMS from the truth"
        );
    }
    assert!(
        found >= 1,
        "the detector found the board in none of the views"
    );
}
