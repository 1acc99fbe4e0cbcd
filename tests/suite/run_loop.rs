//! `run`: the loop over captures with the `dir:`, `labels:` and `cmd:` adapters, scored against
//! `synth field` truth; failing, missing and overrunning inputs name the capture and leave
//! nothing behind.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::Path;

use crate::support::bin;
use crate::support::locate_field::field_720;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run(out: &Path, stereo: &str, detector: &str, extra: &[&str]) -> assert_cmd::assert::Assert {
    let field = field_720();
    bin()
        .args(["run", "--rig", s(&field.join("rig.json"))])
        .args(["--captures", s(field), "--out", s(out)])
        .args(["--stereo", stereo, "--detector", detector, "--quiet"])
        .args(extra)
        .assert()
}

fn stderr(a: &assert_cmd::assert::Assert) -> String {
    String::from_utf8_lossy(&a.get_output().stderr).into_owned()
}

/// Only `out`'s parent's entries other than `keep`: a failed run leaves no staging folder.
fn leftovers(parent: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn truth_adapters_locate_within_half_a_millimetre() {
    let field = field_720();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let truth = field.join("truth");
    let stereo = format!("dir:{}", truth.display());
    let labels = format!("labels:{}", truth.display());
    run(&out, &stereo, &labels, &["--truth", s(field)]).success();
    for cap in ["000000", "000001"] {
        for f in ["disparity.pfm", "labels.txt", "fruit.csv"] {
            assert!(out.join(cap).join(f).is_file(), "{cap}/{f}");
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("data:image/png;base64,"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["schema"], "lidarstereo/run/v1");
    assert!(
        report.get("timing").is_none(),
        "timings stay out of the file"
    );
    let l = &report["evaluation"]["locate"];
    // At the calyx (paper 001's point) within half a millimetre per axis; the fruit-box
    // fallback estimates a centre from the seen surface and the box's size, a few mm.
    for axis in ["x", "y", "z"] {
        let calyx = l["mae_calyx_mm"][axis].as_f64().unwrap();
        assert!(calyx <= 0.5, "MAE at the calyx {axis} {calyx} mm: {l}");
        let all = l["mae_mm"][axis].as_f64().unwrap();
        assert!(all <= 1.0, "MAE {axis} {all} mm: {l}");
    }
    assert_eq!(l["false_positives"], 0, "{l}");
    // The rectified view (alpha 0) crops the raw image's sides: fruits seen only there have
    // no disparity; the rest are located.
    assert!(l["located_share"].as_f64().unwrap() >= 0.5, "{l}");
    let e = &report["evaluation"];
    assert!(e["stereo"]["epe_px"].as_f64().unwrap() < 1e-6, "{e}");
    // Not 1: COCO scores at most 100 detections per image and class.
    assert!(e["detect"]["map50"].as_f64().unwrap() > 0.9, "{e}");
    // An existing output is refused without --force, kept as it was.
    let again = run(&out, &stereo, &labels, &[]).code(2);
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    assert!(out.join("report.html").is_file());
}

#[test]
fn command_adapters_match_the_folder_adapters() {
    let field = field_720();
    let t = field.join("truth").join("000000");
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("cmd"), tmp.path().join("dir"));
    // Every capture gets capture 000000's truth; capture 000000 must come out the same both ways.
    let stereo = format!(
        "cmd:test -s {{left}} && test -s {{right}} && cp '{}' {{out}}",
        t.join("disparity.pfm").display()
    );
    let detector = format!(
        "cmd:test -s {{image}} && cp '{}' {{out}}",
        t.join("labels.txt").display()
    );
    run(&a, &stereo, &detector, &[]).success();
    let truth = field.join("truth");
    run(
        &b,
        &format!("dir:{}", truth.display()),
        &format!("labels:{}", truth.display()),
        &[],
    )
    .success();
    let csv = |d: &Path| std::fs::read(d.join("000000").join("fruit.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b));
    assert!(!a.join(".work").exists(), "the commands' folder is removed");
}

#[test]
fn a_failing_command_names_the_capture_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let field = field_720();
    let labels = format!("labels:{}", field.join("truth").display());
    let a = run(
        &out,
        "cmd:echo broken >&2; exit 3 # {left} {right} {out}",
        &labels,
        &[],
    )
    .code(2);
    let err = stderr(&a);
    assert!(
        err.contains("000000") && err.contains("exit status 3") && err.contains("broken"),
        "{err}"
    );
    assert!(
        leftovers(tmp.path(), &[]).is_empty(),
        "{:?}",
        leftovers(tmp.path(), &[])
    );
}

#[test]
fn a_missing_prediction_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let preds = tmp.path().join("preds");
    std::fs::create_dir(&preds).unwrap();
    let field = field_720();
    std::fs::copy(
        field.join("truth/000000/disparity.pfm"),
        preds.join("000000.pfm"),
    )
    .unwrap();
    let out = tmp.path().join("run");
    let labels = format!("labels:{}", field.join("truth").display());
    let a = run(&out, &format!("dir:{}", preds.display()), &labels, &[]).code(2);
    let err = stderr(&a);
    assert!(
        err.contains("000001")
            && err.contains("disparity prediction")
            && err.contains("000001.pfm"),
        "{err}"
    );
    assert_eq!(leftovers(tmp.path(), &["preds"]), Vec::<String>::new());
}

#[test]
fn an_overrunning_command_is_killed_at_the_timeout() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let field = field_720();
    let stereo = format!("dir:{}", field.join("truth").display());
    let start = std::time::Instant::now();
    let a = run(
        &out,
        &stereo,
        "cmd:sleep 30 # {image} {out}",
        &["--timeout-s", "0.5"],
    )
    .code(2);
    let err = stderr(&a);
    assert!(err.contains("000000") && err.contains("timeout"), "{err}");
    // Killed, not waited for (a loose bound: this is no timing test).
    assert!(start.elapsed().as_secs() < 25);
    assert!(leftovers(tmp.path(), &[]).is_empty());
}

#[test]
fn the_classical_detector_plugs_into_the_loop() {
    // Truth disparity, built-in boxes: the detector's own share of the error. On this field
    // (seed 3, 2 captures) kiwi AP50 measured 0.887, 53.6 % of the fruits located, MAE
    // 1.01 / 0.65 / 1.48 mm; a detector that found nothing or boxed leaves fails these bounds.
    let tmp = tempfile::tempdir().unwrap();
    let field = field_720();
    let stereo = format!("dir:{}", field.join("truth").display());
    let out = tmp.path().join("run");
    run(&out, &stereo, "classical", &["--truth", s(field)]).success();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let e = &report["evaluation"];
    let kiwi = e["detect"]["kiwi_ap50"].as_f64().unwrap();
    assert!(kiwi > 0.8, "kiwi AP50 {kiwi}: {e}");
    let l = &e["locate"];
    assert!(l["located_share"].as_f64().unwrap() >= 0.45, "{l}");
    for axis in ["x", "y", "z"] {
        let mae = l["mae_mm"][axis].as_f64().unwrap();
        assert!(mae <= 3.0, "MAE {axis} {mae} mm: {l}");
    }
    let labels = std::fs::read_to_string(out.join("000000").join("labels.txt")).unwrap();
    assert!(
        labels.lines().all(|l| l.split_whitespace().count() == 6),
        "prediction labels carry a confidence: {labels}"
    );
}
