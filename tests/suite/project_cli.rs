//! `project disparity` on a `synth field` capture against its exact truth: the default settings,
//! a `--config` TOML of projection keys (the foreground-edge test as an angle, spacing-scaled
//! averaging) with flags over it, and its refusals (unknown key, existing output).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use crate::support::bin;
use crate::support::field_cli;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_owned()
}

/// Mean |truth − GT| over the GT's valid pixels, and how many there are.
fn epe(gt: &Path, truth: &Path) -> (f64, usize) {
    let gt = lidarstereo::io::read_disparity(gt).unwrap();
    let truth = lidarstereo::io::read_disparity(truth).unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    for (&g, &t) in gt.as_slice().iter().zip(truth.as_slice()) {
        if g.is_finite() && t.is_finite() {
            sum += f64::from((g - t).abs());
            n += 1;
        }
    }
    (sum / n as f64, n)
}

#[test]
fn project_disparity_default_config_file_and_refusals() {
    let tmp = tempfile::tempdir().unwrap();
    let field = tmp.path().join("field");
    field_cli::synth_one_small(&field, 2);
    let cap = field.join("captures/000000");
    let truth = field.join("truth/000000/disparity.pfm");
    let run = |out: &Path, extra: &[&str]| {
        let mut c = bin();
        c.args(["project", "disparity", "--rig", &s(&field.join("rig.json"))])
            .args(["--cloud", &s(&cap.join("cloud.pcd")), "--out", &s(out)])
            .args(["--image", &s(&cap.join("left.png")), "--json"])
            .args(extra);
        c
    };
    let plain = tmp.path().join("plain.pfm");
    run(&plain, &[]).assert().success();
    let cfg = tmp.path().join("proj.toml");
    std::fs::write(
        &cfg,
        "edge_radius_mrad = 6.0\nsmooth_radius_spacings = 2.0\nmin_support_points = 3\n",
    )
    .unwrap();
    let tuned = tmp.path().join("tuned.pfm");
    let out = run(&tuned, &["--config", &s(&cfg), "--min-support-points", "2"])
        .assert()
        .success();
    let report: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(report["config"]["edge_radius_mrad"], 6.0, "from the file");
    assert_eq!(report["config"]["min_support_points"], 2, "the flag wins");
    assert_eq!(report["config"]["occlusion_margin"], 0.05, "a default");
    assert!(report["report"]["edge_px"].as_u64().unwrap() > 1000);
    // A radius in pixels given as a flag replaces the file's angle (which would otherwise win).
    let px = run(
        &tmp.path().join("px.pfm"),
        &["--config", &s(&cfg), "--edge-radius-px", "3"],
    )
    .assert()
    .success();
    let px: serde_json::Value = serde_json::from_slice(&px.get_output().stdout).unwrap();
    assert_eq!(px["config"]["edge_radius_px"], 3);
    assert_eq!(px["config"]["edge_radius_mrad"], 0.0);
    // Against the exact truth (measured: default 0.358 px on 43k px, with the file 0.149 px on
    // 30k px): the edge test removes the rims the beam and the wind paint too wide.
    let (e0, n0) = epe(&plain, &truth);
    let (e1, n1) = epe(&tuned, &truth);
    eprintln!("default EPE {e0:.3} px on {n0} px; with the file {e1:.3} px on {n1} px");
    assert!(e0 < 0.5 && n0 > 30_000, "default: EPE {e0} on {n0} px");
    assert!(
        e1 < 0.2 && e1 < 0.6 * e0 && n1 > 20_000,
        "tuned: EPE {e1} on {n1} px"
    );
    // Refusals, exit 2, naming what is wrong.
    std::fs::write(&cfg, "edge_radius_mrad = 6.0\nedge_radius_deg = 1\n").unwrap();
    let bad = run(&tmp.path().join("bad.pfm"), &["--config", &s(&cfg)])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&bad.get_output().stderr).into_owned();
    assert!(
        err.contains("edge_radius_deg") && err.contains("proj.toml"),
        "{err}"
    );
    assert!(!tmp.path().join("bad.pfm").exists());
    let again = run(&plain, &[]).assert().code(2);
    assert!(String::from_utf8_lossy(&again.get_output().stderr).contains("--force"));
}
