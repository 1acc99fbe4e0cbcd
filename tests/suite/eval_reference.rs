//! The evaluator against numbers computed by the reference tools (or faithful transcriptions
//! of them) in `bench/peers/`. Every file is required: a missing reference fails the test.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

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
        assert_eq!(thr, lidarstereo::eval::coco_iou_thresholds().to_vec());
        let rp: Vec<f64> = exp["recall_points"]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        assert_eq!(rp, lidarstereo::eval::coco_recall_points().to_vec());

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

fn map_f32(v: &Value) -> ImageBuf<f32> {
    let rows = v.as_array().expect("rows");
    let h = rows.len() as u32;
    let w = rows[0].as_array().expect("row").len() as u32;
    let data: Vec<f32> = rows
        .iter()
        .flat_map(|r| r.as_array().expect("row").iter())
        .map(|x| x.as_f64().map_or(f32::NAN, |d| d as f32))
        .collect();
    ImageBuf::from_vec(w, h, data).expect("size")
}

fn map_bool(v: &Value) -> ImageBuf<bool> {
    let rows = v.as_array().expect("rows");
    let h = rows.len() as u32;
    let w = rows[0].as_array().expect("row").len() as u32;
    let data: Vec<bool> = rows
        .iter()
        .flat_map(|r| r.as_array().expect("row").iter())
        .map(|x| x.as_i64() == Some(1))
        .collect();
    ImageBuf::from_vec(w, h, data).expect("size")
}

fn close(a: f64, b: f64, tol: f64, what: &str, max_diff: &mut f64) {
    let d = (a - b).abs();
    *max_diff = max_diff.max(d);
    assert!(d <= tol, "{what}: ours {a} vs reference {b} (diff {d:e})");
}

#[test]
fn stereo_equals_kitti_devkit_rules_and_transcription() {
    let r = load("stereo_reference.json");
    let frames: Vec<(ImageBuf<f32>, ImageBuf<f32>, ImageBuf<bool>)> = r["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .map(|f| (map_f32(&f["pred"]), map_f32(&f["gt"]), map_bool(&f["mask"])))
        .collect();
    assert_eq!(frames.len(), 4);
    let mut max_diff = 0.0_f64;
    let mut devkit_counts = None;
    for cfg_v in r["configs"].as_array().expect("configs") {
        let name = cfg_v["name"].as_str().unwrap();
        let cfg = StereoEvalConfig {
            max_disp_px: opt(&cfg_v["max_disp_px"]),
            thresholds_px: cfg_v["thresholds_px"]
                .as_array()
                .unwrap()
                .iter()
                .map(f)
                .collect(),
            kitti_fill: cfg_v["kitti_fill"].as_bool().unwrap(),
            ..StereoEvalConfig::default()
        };
        let use_mask = cfg_v["use_mask"].as_bool().unwrap();
        let counts: Vec<_> = frames
            .iter()
            .map(|(p, g, m)| {
                evaluate_stereo_frame(
                    StereoFrame {
                        pred: p,
                        gt: g,
                        mask: use_mask.then_some(m),
                    },
                    &cfg,
                )
                .expect("sizes match")
            })
            .collect();
        for (i, (c, e)) in counts
            .iter()
            .zip(cfg_v["per_frame"].as_array().unwrap())
            .enumerate()
        {
            let what = format!("{name} frame {i}");
            assert_eq!(c.gt_valid_px, e["gt_valid_px"].as_u64().unwrap(), "{what}");
            assert_eq!(
                c.predicted_px,
                e["predicted_px"].as_u64().unwrap(),
                "{what}"
            );
            assert_eq!(c.scored_px, e["scored_px"].as_u64().unwrap(), "{what}");
            assert_eq!(c.d1_px, e["d1_px"].as_u64().unwrap(), "{what} d1");
            let bad: Vec<u64> = e["bad_px"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.as_u64().unwrap())
                .collect();
            assert_eq!(c.bad_px, bad, "{what} bad");
            let sum = f(&e["abs_err_sum_px"]);
            close(c.abs_err_sum_px, sum, 1e-12 * sum.max(1.0), &what, &mut 0.0);
            let sq = f(&e["sq_err_sum_px2"]);
            close(c.sq_err_sum_px2, sq, 1e-12 * sq.max(1.0), &what, &mut 0.0);
        }
        for (agg, key) in [
            (lidarstereo::eval::Aggregation::Pooled, "pooled"),
            (lidarstereo::eval::Aggregation::PerImage, "per_image"),
        ] {
            let s = summarize_stereo(&counts, agg);
            let e = &cfg_v["summary"][key];
            let what = format!("{name} {key}");
            assert_close(
                s.epe_px,
                opt(&e["epe_px"]),
                &format!("{what} epe"),
                &mut max_diff,
            );
            assert_close(
                s.rmse_px,
                opt(&e["rmse_px"]),
                &format!("{what} rmse"),
                &mut max_diff,
            );
            assert_close(s.d1, opt(&e["d1"]), &format!("{what} d1"), &mut max_diff);
            assert_close(
                s.density,
                opt(&e["density"]),
                &format!("{what} density"),
                &mut max_diff,
            );
            for (i, b) in e["bad"].as_array().unwrap().iter().enumerate() {
                assert_close(s.bad[i], opt(b), &format!("{what} bad[{i}]"), &mut max_diff);
            }
        }
        if name == "kitti_devkit" {
            devkit_counts = Some(counts);
        }
    }

    // The devkit's own D1-all, D1-all (result) and density, from the transcription.
    let counts = devkit_counts.expect("kitti_devkit config present");
    let dk = &r["devkit"];
    let sum =
        |g: fn(&lidarstereo::eval::StereoFrameCounts) -> u64| counts.iter().map(g).sum::<u64>();
    assert_eq!(sum(|c| c.d1_px), dk["num_errors_all"].as_u64().unwrap());
    assert_eq!(sum(|c| c.scored_px), dk["num_pixels_all"].as_u64().unwrap());
    assert_eq!(
        sum(|c| c.d1_predicted_px),
        dk["num_errors_all_result"].as_u64().unwrap()
    );
    assert_eq!(
        sum(|c| c.predicted_px),
        dk["num_pixels_all_result"].as_u64().unwrap()
    );
    let s = summarize_stereo(&counts, lidarstereo::eval::Aggregation::Pooled);
    assert_close(s.d1, opt(&dk["d1_all"]), "devkit D1-all", &mut max_diff);
    assert_close(
        s.d1_predicted,
        opt(&dk["d1_all_result"]),
        "devkit D1-all(r)",
        &mut max_diff,
    );
    assert_close(
        s.density,
        opt(&dk["density"]),
        "devkit density",
        &mut max_diff,
    );

    // interpolateBackground, pixel for pixel (bit-exact; NaN where the devkit leaves −1).
    for ((p, _, _), exp) in frames.iter().zip(r["devkit_filled"].as_array().unwrap()) {
        let ours = kitti_interpolate_background(p);
        let theirs = map_f32(exp);
        for (a, b) in ours.as_slice().iter().zip(theirs.as_slice()) {
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{a} vs {b}"
            );
        }
    }
    eprintln!("stereo: max |ours − reference| = {max_diff:e}");
}

#[test]
fn middlebury_equals_evaldisp_transcription() {
    let r = load("stereo_reference.json");
    let frames: Vec<(ImageBuf<f32>, ImageBuf<f32>, ImageBuf<bool>)> = r["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .map(|f| (map_f32(&f["pred"]), map_f32(&f["gt"]), map_bool(&f["mask"])))
        .collect();
    let check =
        |pred: &ImageBuf<f32>, gt: &ImageBuf<f32>, mask: Option<&ImageBuf<bool>>, e: &Value| {
            let cfg = lidarstereo::eval::MiddleburyConfig {
                bad_thresh_px: f(&e["badthresh"]) as f32,
                max_disp_px: e["maxdisp"].as_i64().unwrap() as i32,
                round_disp: e["rounddisp"].as_bool().unwrap(),
            };
            let c = middlebury_evaldisp(pred, gt, mask, &cfg).expect("evaluates");
            let x = &e["result"];
            assert_eq!(c.n, x["n"].as_u64().unwrap());
            assert_eq!(c.bad, x["bad"].as_u64().unwrap());
            assert_eq!(c.invalid, x["invalid"].as_u64().unwrap());
            // float arithmetic as in the C++: equal to the bit.
            assert_eq!(c.err_sum_px, f(&x["serr"]) as f32);
            assert_eq!(c.avg_err_px(), Some(f(&x["avg_err"]) as f32));
            assert_eq!(c.bad_pct(), Some(f(&x["bad_pct"]) as f32));
            assert_eq!(c.invalid_pct(), Some(f(&x["invalid_pct"]) as f32));
            assert_eq!(c.total_bad_pct(), Some(f(&x["total_bad_pct"]) as f32));
            assert!((c.mask_pct().unwrap() - f(&x["mask_pct"])).abs() < 1e-12);
        };
    let entries = r["middlebury"].as_array().unwrap();
    assert_eq!(entries.len(), 12);
    for e in entries {
        let (p, g, m) = &frames[e["frame"].as_u64().unwrap() as usize];
        check(p, g, e["use_mask"].as_bool().unwrap().then_some(m), e);
    }
    let half = &r["middlebury_half"];
    check(&map_f32(&half["pred_half"]), &frames[0].1, None, half);
}

#[test]
fn ultralytics_and_voc_equal_their_transcriptions() {
    let r = load("ultralytics_voc_reference.json");
    let cases = r["cases"].as_array().expect("cases");
    assert!(cases.len() >= 4);
    let mut max_diff = 0.0_f64;
    for case in cases {
        let seed = &case["seed"];
        let set = detection_set(case);
        let exp = &case["expected"];

        let u = evaluate_ultralytics(&set).expect("evaluates");
        let eu = &exp["ultralytics"];
        close(
            u.map50_95,
            f(&eu["map50_95"]),
            TOL,
            &format!("seed {seed} map50_95"),
            &mut max_diff,
        );
        close(
            u.map50,
            f(&eu["map50"]),
            TOL,
            &format!("seed {seed} map50"),
            &mut max_diff,
        );
        close(
            u.map75,
            f(&eu["map75"]),
            TOL,
            &format!("seed {seed} map75"),
            &mut max_diff,
        );
        for (k, pc) in eu["per_class"].as_array().unwrap().iter().enumerate() {
            match (u.per_class[k], pc.as_array()) {
                (Some(ours), Some(theirs)) => {
                    for (j, t) in theirs.iter().enumerate() {
                        close(
                            ours[j],
                            f(t),
                            TOL,
                            &format!("seed {seed} class {k} ap[{j}]"),
                            &mut max_diff,
                        );
                    }
                }
                (None, None) => {}
                (o, t) => panic!("seed {seed} class {k}: ours {o:?} vs {t:?}"),
            }
        }

        for (metric, key) in [(VocMetric::Voc07, "voc07"), (VocMetric::AllPoint, "voc")] {
            let v = evaluate_voc(&set, metric, 0.5).expect("evaluates");
            let ev = &exp[key];
            assert_close(
                v.map,
                opt(&ev["map"]),
                &format!("seed {seed} {key} map"),
                &mut max_diff,
            );
            for (k, pc) in ev["per_class"].as_array().unwrap().iter().enumerate() {
                assert_close(
                    v.per_class[k],
                    opt(pc),
                    &format!("seed {seed} {key} class {k}"),
                    &mut max_diff,
                );
            }
        }
    }
    eprintln!("ultralytics/voc: max |ours − reference| = {max_diff:e}");
}
