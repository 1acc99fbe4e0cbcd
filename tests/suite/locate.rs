//! `locate` against `synth field`'s exact truth: with the truth disparity and the truth boxes,
//! every fruit is placed within half a millimetre per axis on average (paper 001's method: the
//! calyx box centre, the fruit box as the fallback; median disparity over the box's centre).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::Path;

use crate::support::bin;
use crate::support::locate_field::field_720;
use lidarstereo::eval::{LocPoint, LocateConfig, evaluate_locate};
use lidarstereo::io::{FruitRow, read_fruit_csv};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn points(rows: &[FruitRow]) -> Vec<LocPoint> {
    rows.iter()
        .map(|r| LocPoint {
            id: r.id,
            frame: r.frame,
            class: 0,
            xyz_m: r.xyz_m,
        })
        .collect()
}

#[test]
fn truth_disparity_and_boxes_locate_within_half_a_millimetre() {
    let field = field_720();
    let out = tempfile::tempdir().unwrap();
    let (mut pred, mut truth) = (Vec::new(), Vec::new());
    for (frame, cap) in ["000000", "000001"].iter().enumerate() {
        let t = field.join("truth").join(cap);
        let csv = out.path().join(format!("{cap}.csv"));
        let json = bin()
            .args(["locate", "--rig", s(&field.join("rig.json"))])
            .args(["--disparity", s(&t.join("disparity.pfm"))])
            .args(["--detections", s(&t.join("labels.txt"))])
            .args(["--out", s(&csv), "--frame", &frame.to_string(), "--json"])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let report: serde_json::Value = serde_json::from_slice(&json).unwrap();
        assert_eq!(report["schema"], "lidarstereo/locate/v1");
        let first = &report["fruits"][0];
        assert!(first["valid_px"].as_u64().unwrap() >= 3, "{first}");
        assert!(first["disparity_mad_px"].as_f64().unwrap() < 1.0, "{first}");
        pred.extend(read_fruit_csv(&csv).unwrap());
        truth.extend(read_fruit_csv(&t.join("fruit.csv")).unwrap());
    }
    let kiwis = truth.iter().filter(|r| r.class == "kiwi").count();
    let calyx: Vec<FruitRow> = pred
        .iter()
        .filter(|r| r.class == "calyx")
        .cloned()
        .collect();
    let cfg = LocateConfig::default();
    let r = evaluate_locate(&points(&pred), &points(&truth), &cfg).unwrap();
    let rc = evaluate_locate(&points(&calyx), &points(&truth), &cfg).unwrap();
    let (mae, mae_calyx) = (r.mae_mm.unwrap(), rc.mae_mm.unwrap());
    eprintln!(
        "{kiwis} truth fruits, {} located ({} at the calyx), matched {}, fp {}, MAE {mae:?} mm, at the calyx {mae_calyx:?} mm",
        pred.len(),
        calyx.len(),
        r.matched,
        r.false_positives
    );
    // Every prediction matches a truth point; most fruits are located at their calyx (the
    // rest of the truth fruits lie outside the rectified view and have no disparity).
    assert!(kiwis >= 40, "{kiwis} truth fruits");
    assert!(calyx.len() >= 20 && calyx.len() * 2 >= pred.len(), "{r:?}");
    assert_eq!(r.false_positives, 0, "{r:?}");
    // At the calyx within half a millimetre per axis (the truth boxes' pixel edges limit the
    // centre to ~0.2 px); with the fruit-box fallback (a centre estimated from the surface and
    // the box's size) within a millimetre.
    assert!(
        mae_calyx.iter().all(|&e| e <= 0.5),
        "MAE at the calyx {mae_calyx:?} mm"
    );
    assert!(mae.iter().all(|&e| e <= 1.0), "MAE {mae:?} mm");
}

#[test]
fn bad_inputs_are_named() {
    let field = field_720();
    let t = field.join("truth").join("000000");
    let out = tempfile::tempdir().unwrap();
    let labels = out.path().join("bad.txt");
    std::fs::write(&labels, "0 0.5 0.5 x 0.1\n").unwrap();
    let err = bin()
        .args(["locate", "--rig", s(&field.join("rig.json"))])
        .args(["--disparity", s(&t.join("disparity.pfm"))])
        .args(["--detections", s(&labels)])
        .args(["--out", s(&out.path().join("f.csv"))])
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    let err = String::from_utf8_lossy(&err);
    assert!(err.contains("bad.txt"), "{err}");
    assert!(!out.path().join("f.csv").exists());
}

#[test]
fn boxes_under_the_score_are_skipped_and_counted() {
    let field = field_720();
    let out = tempfile::tempdir().unwrap();
    let t = field.join("truth").join("000000");
    let truth = std::fs::read_to_string(t.join("labels.txt")).unwrap();
    // The same boxes with confidences: the first kiwi at 0.1, the rest at 1.
    let with_conf = |first: &str| -> String {
        truth
            .lines()
            .enumerate()
            .map(|(i, l)| format!("{l} {}\n", if i == 0 { first } else { "1" }))
            .collect()
    };
    assert!(truth.starts_with("0 "), "line 0 is a kiwi");
    let locate = |labels: &str, name: &str, extra: &[&str]| -> (serde_json::Value, String) {
        let path = out.path().join(format!("{name}.txt"));
        std::fs::write(&path, labels).unwrap();
        let csv = out.path().join(format!("{name}.csv"));
        let json = bin()
            .args(["locate", "--rig", s(&field.join("rig.json"))])
            .args(["--disparity", s(&t.join("disparity.pfm"))])
            .args(["--detections", s(&path), "--out", s(&csv), "--json"])
            .args(extra)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        (
            serde_json::from_slice(&json).unwrap(),
            std::fs::read_to_string(&csv).unwrap(),
        )
    };
    let (plain, plain_csv) = locate(&truth, "plain", &[]);
    let (ones, ones_csv) = locate(&with_conf("1"), "ones", &[]);
    assert_eq!(plain["skipped_count"], 0);
    assert_eq!(ones["skipped_count"], 0);
    assert_eq!(
        plain_csv, ones_csv,
        "labels without or with confidence 1 locate alike"
    );
    let (low, _) = locate(&with_conf("0.1"), "low", &[]);
    assert_eq!(low["config"]["min_score"], 0.2);
    let skipped = low["skipped"].as_array().unwrap();
    assert_eq!(
        low["skipped_count"].as_u64().unwrap() as usize,
        skipped.len()
    );
    assert_eq!(skipped[0]["line"], 0);
    assert_eq!(skipped[0]["score"], 0.1);
    let lines = |r: &serde_json::Value| -> Vec<u64> {
        r["fruits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["fruit_line"].as_u64().unwrap())
            .collect()
    };
    let (all, kept) = (lines(&plain), lines(&low));
    assert!(all.contains(&0) && !kept.contains(&0), "{kept:?}");
    assert_eq!(kept.len() + 1, all.len());
    // A calyx box skipped with its fruit is not reported as a calyx in no fruit.
    let skipped_lines: Vec<u64> = skipped
        .iter()
        .map(|b| b["line"].as_u64().unwrap())
        .collect();
    for u in low["unlocated"].as_array().unwrap() {
        assert!(!skipped_lines.contains(&u["line"].as_u64().unwrap()), "{u}");
    }
    let (zero, _) = locate(&with_conf("0.1"), "zero", &["--min-score", "0"]);
    assert_eq!(zero["skipped_count"], 0);
    assert_eq!(lines(&zero), all);
}
