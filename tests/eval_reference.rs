//! The evaluator against numbers computed by the reference tools (or faithful transcriptions
//! of them) in `bench/peers/`. Every file is required: a missing reference fails the test.

use std::path::PathBuf;

use lidarstereo::eval::{
    BoxXywh, DetBox, DetectionSet, GtBox, StereoEvalConfig, StereoFrame, VocMetric, evaluate_coco,
    evaluate_stereo_frame, evaluate_ultralytics, evaluate_voc, kitti_interpolate_background,
    middlebury_evaldisp, summarize_stereo,
};
use lidarstereo::image::ImageBuf;
use serde_json::Value;

const TOL: f64 = 1e-9;

fn load(name: &str) -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/eval")
        .join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reference file {} is required: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON parses")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn opt(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn bbox(v: &Value) -> BoxXywh {
    let a: Vec<f64> = v.as_array().expect("bbox").iter().map(f).collect();
    BoxXywh::new(a[0], a[1], a[2], a[3])
}

/// Builds a [`DetectionSet`] from a case written by the peer scripts.
fn detection_set(case: &Value) -> DetectionSet {
    let gt = case["gt"]
        .as_array()
        .expect("gt")
        .iter()
        .map(|g| GtBox {
            image: g["image"].as_u64().expect("image") as usize,
            class: g["class"].as_u64().expect("class") as usize,
            bbox: bbox(&g["bbox"]),
            area: opt(&g["area"]),
            iscrowd: g["iscrowd"].as_bool().unwrap_or(false),
            difficult: g["difficult"].as_bool().unwrap_or(false),
        })
        .collect();
    let dets = case["dets"]
        .as_array()
        .expect("dets")
        .iter()
        .map(|d| DetBox {
            image: d["image"].as_u64().expect("image") as usize,
            class: d["class"].as_u64().expect("class") as usize,
            bbox: bbox(&d["bbox"]),
            score: f(&d["score"]),
        })
        .collect();
    DetectionSet {
        num_images: case["num_images"].as_u64().expect("num_images") as usize,
        num_classes: case["num_classes"].as_u64().expect("num_classes") as usize,
        gt,
        dets,
    }
}

/// Compares `Option`s where the reference writes pycocotools' −1 / Python's None.
fn assert_close(ours: Option<f64>, theirs: Option<f64>, what: &str, max_diff: &mut f64) {
    match (ours, theirs) {
        (Some(a), Some(b)) => {
            let d = (a - b).abs();
            *max_diff = max_diff.max(d);
            assert!(d <= TOL, "{what}: ours {a} vs reference {b} (diff {d:e})");
        }
        (None, None) => {}
        _ => panic!("{what}: ours {ours:?} vs reference {theirs:?}"),
    }
}

#[test]
fn coco_equals_pycocotools() {
    let r = load("coco_reference.json");
    let cases = r["cases"].as_array().expect("cases");
    assert!(cases.len() >= 5);
    let mut max_diff = 0.0_f64;
    let mut compared = 0;
    for case in cases {
        let seed = &case["seed"];
        let exp = &case["expected"];
        // The thresholds are bit-identical to numpy's linspace.
        let thr: Vec<f64> = exp["iou_thresholds"]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        assert_eq!(
            thr,
            lidarstereo::eval::detection_coco::coco_iou_thresholds().to_vec()
        );
        let rp: Vec<f64> = exp["recall_points"]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        assert_eq!(
            rp,
            lidarstereo::eval::detection_coco::coco_recall_points().to_vec()
        );

        let ours = evaluate_coco(&detection_set(case)).expect("evaluates");
        for (i, s) in exp["stats"].as_array().unwrap().iter().enumerate() {
            let theirs = Some(f(s)).filter(|&v| v > -1.0);
            assert_close(
                ours.stats[i],
                theirs,
                &format!("seed {seed} stats[{i}]"),
                &mut max_diff,
            );
            compared += 1;
        }
        for (i, v) in exp["recall"].as_array().unwrap().iter().enumerate() {
            let d = (ours.recall[i] - f(v)).abs();
            max_diff = max_diff.max(d);
            assert!(
                d <= TOL,
                "seed {seed} recall[{i}]: {} vs {}",
                ours.recall[i],
                f(v)
            );
            compared += 1;
        }
        for (k, pc) in exp["per_class"].as_array().unwrap().iter().enumerate() {
            let o = ours.per_class[k];
            let name = format!("seed {seed} class {k}");
            assert_close(
                o.ap50_95,
                opt(&pc["ap50_95"]),
                &format!("{name} ap50_95"),
                &mut max_diff,
            );
            assert_close(
                o.ap50,
                opt(&pc["ap50"]),
                &format!("{name} ap50"),
                &mut max_diff,
            );
            assert_close(
                o.ap75,
                opt(&pc["ap75"]),
                &format!("{name} ap75"),
                &mut max_diff,
            );
            assert_close(
                o.ar100,
                opt(&pc["ar100"]),
                &format!("{name} ar100"),
                &mut max_diff,
            );
            compared += 4;
        }
    }
    eprintln!("coco: {compared} figures, max |ours − pycocotools| = {max_diff:e}");
}
