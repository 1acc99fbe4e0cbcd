//! `detect fruit` on `synth field` captures, scored by `eval detect` against the truth labels,
//! and its handling of bad input.
//!
//! Bounds from measurement: on seed 1's first two 1280×720 captures the detector scores kiwi
//! AP50 0.948 and calyx AP50 0.573 (COCO rules); a detector that misses the colour, splits or
//! places boxes badly, boxes the sky or pads the calyx box by a pixel falls below both.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::Path;

use serde_json::Value;

use crate::support::bin;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn synth_field_boxes_reach_the_measured_map50_and_get_track_ids() {
    let tmp = tempfile::tempdir().unwrap();
    let field = tmp.path().join("field");
    bin()
        .args([
            "synth",
            "field",
            "--out",
            s(&field),
            "--captures",
            "2",
            "--seed",
            "1",
        ])
        .assert()
        .success();
    let (img, gt, pred) = (
        tmp.path().join("img"),
        tmp.path().join("gt"),
        tmp.path().join("pred"),
    );
    std::fs::create_dir_all(&img).unwrap();
    std::fs::create_dir_all(&gt).unwrap();
    for c in ["000000", "000001"] {
        std::fs::copy(
            field.join("captures").join(c).join("left.png"),
            img.join(format!("{c}.png")),
        )
        .unwrap();
        std::fs::copy(
            field.join("truth").join(c).join("labels.txt"),
            gt.join(format!("{c}.txt")),
        )
        .unwrap();
    }
    let out = bin()
        .args([
            "detect",
            "fruit",
            "--image",
            s(&img),
            "--out",
            s(&pred),
            "--json",
        ])
        .assert()
        .success();
    let report: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(report["schema"], "lidarstereo/detect-fruit/v1");
    let images = report["images"].as_array().unwrap();
    assert_eq!(images.len(), 2);
    for im in images {
        for b in im["boxes"].as_array().unwrap() {
            assert!(b["track_id"].is_u64(), "{b}");
            if b["class"] == "kiwi" {
                assert!(b["pick_rank"].is_u64() && b["radius_px"].as_f64().unwrap() >= 4.0);
            }
        }
    }
    let eval = bin()
        .args(["eval", "detect", "--pred", s(&pred), "--gt", s(&gt)])
        .args([
            "--names",
            "kiwi,calyx",
            "--image-size",
            "1280x720",
            "--json",
        ])
        .assert()
        .success();
    let m: Value = serde_json::from_slice(&eval.get_output().stdout).unwrap();
    let kiwi = m["per_class"]["kiwi"]["ap50"].as_f64().unwrap();
    let calyx = m["per_class"]["calyx"]["ap50"].as_f64().unwrap();
    assert!(kiwi > 0.88, "kiwi AP50 {kiwi}");
    assert!(calyx > 0.45, "calyx AP50 {calyx}");
}

#[test]
fn bad_images_exit_2_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let junk = tmp.path().join("junk.png");
    std::fs::write(&junk, b"not an image").unwrap();
    let gray = tmp.path().join("gray.png");
    let g = lidarstereo::image::ImageBuf::filled(32, 32, 100u8);
    lidarstereo::io::write_image(&gray, &lidarstereo::image::AnyImage::Gray8(g)).unwrap();
    for (img, needle) in [(&junk, "junk.png"), (&gray, "colour")] {
        let out = tmp.path().join("l.txt");
        let a = bin()
            .args(["detect", "fruit", "--image", s(img), "--out", s(&out)])
            .assert()
            .code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(err.contains(needle), "{err}");
        assert!(!out.exists());
    }
}
