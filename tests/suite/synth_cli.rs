//! `lidarstereo synth field|calib` writes the fixed layout, refuses a non-empty --out, and the
//! calibration corners file lists every corner.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;

#[test]
fn field_writes_the_layout_and_refuses_a_non_empty_out() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("orchard");
    let args = [
        "synth",
        "field",
        "--out",
        out.to_str().unwrap(),
        "--captures",
        "2",
        "--width-px",
        "160",
        "--height-px",
        "90",
        "--window-s",
        "0.05",
        "--seed",
        "3",
    ];
    bin().args(args).assert().success();
    for k in ["000000", "000001"] {
        for f in ["left.png", "right.png", "cloud.pcd", "meta.json"] {
            assert!(out.join("captures").join(k).join(f).is_file(), "{k}/{f}");
        }
        for f in [
            "depth.pfm",
            "disparity.pfm",
            "disparity_noc.pfm",
            "labels.txt",
            "fruit.csv",
            "sky_mask.png",
            "instances.png",
            "objects.csv",
        ] {
            assert!(out.join("truth").join(k).join(f).is_file(), "{k}/{f}");
        }
    }
    let rig: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("rig.json")).unwrap()).unwrap();
    assert_eq!(rig["schema"], "lidarstereo/rig/v1");
    assert_eq!(rig["rectification"]["width"], 160);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("captures/000001/meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["schema"], "lidarstereo/capture/v1");
    assert_eq!(meta["synth"]["kind"], "field");
    assert!(
        meta["provenance"]["tool"]
            .as_str()
            .unwrap()
            .starts_with("lidarstereo")
    );
    // The cloud has the 0.05 s × 100 000 points/s of the window.
    assert_eq!(meta["cloud"]["points"], 5000);
    bin().args(args).assert().code(2);
    bin().args(args).arg("--force").assert().success();
}

#[test]
fn calib_writes_corners_and_poses() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("calib");
    bin()
        .args([
            "synth",
            "calib",
            "--out",
            out.to_str().unwrap(),
            "--views",
            "1",
            "--width-px",
            "320",
            "--height-px",
            "180",
            "--window-s",
            "0.05",
        ])
        .assert()
        .success();
    let corners = std::fs::read_to_string(out.join("truth/000000/corners_left.csv")).unwrap();
    let lines: Vec<_> = corners.lines().collect();
    assert_eq!(lines[0], "index,row,col,u_px,v_px");
    assert_eq!(lines.len(), 1 + 8 * 5);
    assert!(
        !corners.contains("NaN"),
        "every corner is in view by construction"
    );
    let pose: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("truth/000000/board_pose.json")).unwrap())
            .unwrap();
    assert_eq!(pose["schema"], "lidarstereo/board-pose/v1");
    // In front of the camera; at 320×180 the range is pulled in to fx·square/12 px ≈ 0.86 m.
    assert!(
        pose["left_from_board"]["translation_m"][2]
            .as_f64()
            .unwrap()
            > 0.5
    );
    assert!(out.join("truth/000000/corners_right.csv").is_file());
    assert!(out.join("captures/000000/cloud.pcd").is_file());
}

#[test]
fn defaults_are_built_in_so_synth_runs_from_any_directory() {
    // The default rig and board used to be paths relative to the repository root, so
    // `synth` failed anywhere else. Run from an empty directory, the built-in defaults must
    // give the same bytes as the repository's files named explicitly.
    let tmp = tempfile::tempdir().unwrap();
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = |cwd: &std::path::Path, what: &str, out: &str, extra: &[&str]| {
        let (count, size) = match what {
            "field" => (
                ["--captures", "1"],
                ["--width-px", "160", "--height-px", "90"],
            ),
            _ => (
                ["--views", "1"],
                ["--width-px", "320", "--height-px", "180"],
            ),
        };
        let out = tmp.path().join(out);
        bin()
            .current_dir(cwd)
            .args(["synth", what, "--out", out.to_str().unwrap()])
            .args(["--window-s", "0.05", "--seed", "2"])
            .args(count)
            .args(size)
            .args(extra)
            .assert()
            .success();
    };
    run(tmp.path(), "field", "f_default", &[]);
    run(
        repo,
        "field",
        "f_file",
        &["--rig", "calib/zed2i-mid70.json"],
    );
    run(tmp.path(), "calib", "c_default", &[]);
    let board = "calib/boards/checker-8x5-80mm.json";
    run(repo, "calib", "c_file", &["--board", board]);
    for (a, b, f) in [
        ("f_default", "f_file", "captures/000000/left.png"),
        ("f_default", "f_file", "captures/000000/cloud.pcd"),
        ("c_default", "c_file", "captures/000000/left.png"),
        ("c_default", "c_file", "truth/000000/corners_left.csv"),
    ] {
        let read = |d: &str| std::fs::read(tmp.path().join(d).join(f)).unwrap();
        assert!(
            read(a) == read(b),
            "{f}: built-in default differs from the file"
        );
    }
}
