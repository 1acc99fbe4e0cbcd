//! `lidarstereo eval stereo|detect|locate` end to end, on small files the tests write: figures
//! worked out by hand (stereo, locate) or computed by pycocotools (detect, through YOLO, VOC
//! and COCO files), exit codes and the JSON shapes (deserialised with unknown fields refused).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use crate::support::bin;
use std::path::{Path, PathBuf};

use lidarstereo::image::{AnyImage, ImageBuf};
use lidarstereo::io::{self, KittiOverflow, VocAnnotation, VocObject};
use serde::Deserialize;
use serde_json::Value;

const TOL: f64 = 1e-9;
const N: f32 = f32::NAN;

/// Runs the tool; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn close(a: Option<f64>, b: f64, what: &str) {
    let a = a.unwrap_or_else(|| panic!("{what}: null"));
    assert!((a - b).abs() <= TOL, "{what}: {a} vs {b}");
}

// ---------------------------------------------------------------- stereo

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StereoFigures {
    epe_px: Option<f64>,
    bad_0_5: Option<f64>,
    bad_1: Option<f64>,
    bad_2: Option<f64>,
    bad_3: Option<f64>,
    bad_4: Option<f64>,
    d1_all: Option<f64>,
    valid_px: u64,
    density: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StereoFrame {
    name: String,
    #[serde(flatten)]
    fig: StereoFigures,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StereoReport {
    schema: String,
    frames: usize,
    summary: StereoFigures,
    per_frame: Vec<StereoFrame>,
}

fn img(w: u32, h: u32, v: Vec<f32>) -> ImageBuf<f32> {
    ImageBuf::from_vec(w, h, v).unwrap()
}

/// Frame A (4 × 3): worked out in `eval::stereo`'s unit test — 10 valid GT (200 ≥ 192 is out),
/// 8 predicted, errors 0.5, 4, 4, 4, 0, 1, 0, 1 (sum 14.5), bad 5/3/3/3/0, D1 2.
/// Frame B (2 × 2): GT 50 everywhere, pred 50, 51 / 56, missing: errors 0, 1, 6 (sum 7),
/// bad-0.5 2, bad-1..4 1, D1 1 (6 > 3 and 12 % > 5 %).
fn stereo_frames() -> Vec<(&'static str, ImageBuf<f32>, ImageBuf<f32>)> {
    let gt_a = img(
        4,
        3,
        vec![
            10.0, 20.0, 100.0, N, 50.0, 200.0, 60.0, 5.0, 80.0, 30.0, 40.0, 1.0,
        ],
    );
    let pred_a = img(
        4,
        3,
        vec![
            10.5, 24.0, 104.0, 7.0, N, 150.0, 60.0, 9.0, 79.0, 30.0, N, 0.0,
        ],
    );
    let gt_b = img(2, 2, vec![50.0; 4]);
    let pred_b = img(2, 2, vec![50.0, 51.0, 56.0, N]);
    vec![("000000_10", gt_a, pred_a), ("000001_10", gt_b, pred_b)]
}

/// GT as KITTI PNG in `gt/`, predictions as PFM in `pred/`.
fn write_stereo(dir: &Path) -> (PathBuf, PathBuf) {
    let (gt, pred) = (dir.join("gt"), dir.join("pred"));
    std::fs::create_dir_all(&gt).unwrap();
    std::fs::create_dir_all(&pred).unwrap();
    for (name, g, p) in stereo_frames() {
        io::write_kitti_disparity(&gt.join(format!("{name}.png")), &g, KittiOverflow::Refuse)
            .unwrap();
        io::write_pfm_disparity(&pred.join(format!("{name}.pfm")), &p).unwrap();
    }
    (pred, gt)
}

fn stereo_json(args: &[&str]) -> StereoReport {
    let (code, out, err) = run(args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

#[test]
fn stereo_png_gt_and_pfm_pred_give_the_hand_worked_figures() {
    let dir = tempfile::tempdir().unwrap();
    let (pred, gt) = write_stereo(dir.path());
    let base = [
        "eval",
        "stereo",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--json",
    ];
    let r = stereo_json(&base);
    assert_eq!(r.schema, "lidarstereo/eval-stereo/v1");
    assert_eq!(r.frames, 2);
    assert_eq!(r.per_frame[0].name, "000000_10");
    assert_eq!(r.per_frame[1].name, "000001_10");
    let a = &r.per_frame[0].fig;
    close(a.epe_px, 14.5 / 8.0, "A epe");
    close(a.bad_0_5, 5.0 / 8.0, "A bad-0.5");
    close(a.bad_4, 0.0, "A bad-4");
    close(a.d1_all, 0.25, "A d1");
    assert_eq!(a.valid_px, 10);
    close(a.density, 0.8, "A density");
    // Pooled: 11 scored pixels of 14 valid.
    let t = &r.summary;
    close(t.epe_px, 21.5 / 11.0, "epe");
    close(t.bad_0_5, 7.0 / 11.0, "bad-0.5");
    close(t.bad_1, 4.0 / 11.0, "bad-1");
    close(t.bad_2, 4.0 / 11.0, "bad-2");
    close(t.bad_3, 4.0 / 11.0, "bad-3");
    close(t.bad_4, 1.0 / 11.0, "bad-4");
    close(t.d1_all, 3.0 / 11.0, "d1");
    assert_eq!(t.valid_px, 14);
    close(t.density, 11.0 / 14.0, "density");

    // Byte-identical output at any thread count.
    let at = |threads: &str| {
        let out = bin()
            .env("RAYON_NUM_THREADS", threads)
            .args(base)
            .arg("--kitti-fill")
            .output()
            .unwrap();
        assert!(out.status.success());
        out.stdout
    };
    assert_eq!(at("1"), at("4"));

    // GwcNet: mean of the frames' figures.
    let mut per = base.to_vec();
    per.push("--per-image");
    let r = stereo_json(&per);
    close(
        r.summary.epe_px,
        (14.5 / 8.0 + 7.0 / 3.0) / 2.0,
        "per-image epe",
    );
    close(r.summary.d1_all, (0.25 + 1.0 / 3.0) / 2.0, "per-image d1");
    close(r.summary.density, (0.8 + 0.75) / 2.0, "per-image density");

    // Devkit fill: A gains errors 100 and 40 (both D1); B's missing pixel copies 56 (e 6, D1).
    let mut fill = base.to_vec();
    fill.push("--kitti-fill");
    let r = stereo_json(&fill);
    close(r.summary.epe_px, (154.5 + 13.0) / 14.0, "filled epe");
    close(r.summary.d1_all, 6.0 / 14.0, "filled d1");
    close(r.summary.density, 11.0 / 14.0, "filled density");

    // A cap of 60 px drops GT 60, 80, 100 and 200 from A (7 valid) and nothing from B.
    let mut cap = base.to_vec();
    cap.extend(["--max-disp-px", "60"]);
    let r = stereo_json(&cap);
    assert_eq!(r.per_frame[0].fig.valid_px, 7);
    // Single files are paired whatever their names.
    let r = stereo_json(&[
        "eval",
        "stereo",
        "--pred",
        s(&pred.join("000001_10.pfm")),
        "--gt",
        s(&gt.join("000001_10.png")),
        "--json",
    ]);
    close(r.summary.epe_px, 7.0 / 3.0, "single epe");
}

#[test]
fn stereo_table_masks_and_error_maps() {
    let dir = tempfile::tempdir().unwrap();
    let (pred, gt) = write_stereo(dir.path());
    // Masks: only A's first row is white; all of B.
    let masks = dir.path().join("mask");
    std::fs::create_dir_all(&masks).unwrap();
    let ma = ImageBuf::from_fn(4, 3, |_, y| if y == 0 { 255u8 } else { 128 });
    io::write_image(&masks.join("000000_10.png"), &AnyImage::Gray8(ma)).unwrap();
    io::write_image(
        &masks.join("000001_10.png"),
        &AnyImage::Gray8(ImageBuf::filled(2, 2, 255u8)),
    )
    .unwrap();
    let maps = dir.path().join("maps");
    let r = stereo_json(&[
        "eval",
        "stereo",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--mask",
        s(&masks),
        "--error-maps",
        s(&maps),
        "--json",
    ]);
    assert_eq!(r.per_frame[0].fig.valid_px, 3);
    close(r.per_frame[0].fig.epe_px, 8.5 / 3.0, "masked epe");
    let AnyImage::Rgb8(b) = io::read_image(&maps.join("000001_10.png")).unwrap() else {
        panic!("error map is not RGB");
    };
    assert_eq!((b.width(), b.height()), (2, 2));
    // e = 0 → deepest blue; e = 1: min(1/3, 0.4) → [0.25, 0.5); e = 6: min(2, 2.4) = 2 → [2, 4);
    // missing → grey.
    assert_eq!(
        b.as_slice(),
        &[
            [49, 54, 149],
            [171, 217, 233],
            [253, 174, 97],
            [128, 128, 128]
        ]
    );

    // Region labels: A's first row as a YOLO box; B's pixel (1, 0) as a VOC box (inclusive
    // corners 1..=1, 0..=0), where the error is 1.
    let regions = dir.path().join("regions");
    std::fs::create_dir_all(&regions).unwrap();
    std::fs::write(
        regions.join("000000_10.txt"),
        "0 0.5 0.1666666666666667 1 0.3333333333333333\n",
    )
    .unwrap();
    let voc = VocAnnotation {
        filename: String::new(),
        size: None,
        objects: vec![VocObject {
            name: "kiwi".into(),
            bndbox: [1, 0, 1, 0],
            difficult: false,
            truncated: false,
            score: None,
        }],
    };
    io::write_voc_xml(&regions.join("000001_10.xml"), &voc).unwrap();
    let with_regions = [
        "eval",
        "stereo",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--regions",
        s(&regions),
    ];
    let r = stereo_json(&[&with_regions[..], &["--json"]].concat());
    assert_eq!(r.per_frame[0].fig.valid_px, 3);
    close(r.per_frame[0].fig.epe_px, 8.5 / 3.0, "region epe A");
    assert_eq!(r.per_frame[1].fig.valid_px, 1);
    close(r.per_frame[1].fig.epe_px, 1.0, "region epe B");
    std::fs::remove_file(regions.join("000001_10.xml")).unwrap();
    let (code, _, err) = run(&with_regions);
    assert_eq!(code, 2);
    assert!(
        err.contains("frame without region labels") && err.contains("000001_10"),
        "{err}"
    );

    let (code, out, err) = run(&["eval", "stereo", "--pred", s(&pred), "--gt", s(&gt)]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("EPE px") && out.contains("000001_10") && out.contains("all"),
        "{out}"
    );
    assert!(out.contains("27.27%"), "D1 3/11 in the table: {out}");
}

#[test]
fn stereo_unpaired_missing_and_mismatched_files_exit_2_and_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let (pred, gt) = write_stereo(dir.path());
    io::write_pfm_disparity(&pred.join("000009_10.pfm"), &img(1, 1, vec![1.0])).unwrap();
    io::write_kitti_disparity(
        &gt.join("000002_10.png"),
        &img(2, 1, vec![5.0, 6.0]),
        KittiOverflow::Refuse,
    )
    .unwrap();
    let args = [
        "eval",
        "stereo",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--json",
    ];
    let (code, out, err) = run(&args);
    assert_eq!(code, 2, "{out}");
    assert!(out.is_empty());
    assert!(
        err.contains("000009_10") && err.contains("000002_10"),
        "{err}"
    );
    assert!(err.contains("--allow-missing"), "{err}");
    // Allowed: the GT frame without prediction counts as all missing (2 more valid pixels).
    let mut allow = args.to_vec();
    allow.push("--allow-missing");
    let r = stereo_json(&allow);
    assert_eq!(r.frames, 3);
    assert_eq!(r.summary.valid_px, 16);
    close(
        r.summary.density,
        11.0 / 16.0,
        "density with the missing frame",
    );
    close(r.summary.epe_px, 21.5 / 11.0, "epe unchanged");

    // A prediction of another size.
    std::fs::remove_file(pred.join("000009_10.pfm")).unwrap();
    std::fs::remove_file(gt.join("000002_10.png")).unwrap();
    io::write_pfm_disparity(&pred.join("000001_10.pfm"), &img(3, 2, vec![1.0; 6])).unwrap();
    let (code, _, err) = run(&args);
    assert_eq!(code, 2);
    assert!(
        err.contains("sizes differ") && err.contains("000001_10") && err.contains("3x2"),
        "{err}"
    );
    let r = stereo_json(&allow);
    assert_eq!(r.frames, 1);
    // A folder without disparity files, and a corrupt file: exit 2 naming it.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(empty.join("disp_occ_0")).unwrap();
    let (code, _, err) = run(&["eval", "stereo", "--pred", s(&pred), "--gt", s(&empty)]);
    assert_eq!(code, 2);
    assert!(err.contains("disp_occ_0"), "{err}");
    std::fs::write(pred.join("000000_10.pfm"), b"Pf\n4 3\n-1\n").unwrap();
    let (code, _, err) = run(&args);
    assert_eq!(code, 2);
    assert!(err.contains("000000_10.pfm"), "{err}");
}

// ---------------------------------------------------------------- detect

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ClassAp {
    ap50: Option<f64>,
    ap50_95: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectReport {
    schema: String,
    method: String,
    map50_95: Option<f64>,
    map50: Option<f64>,
    map75: Option<f64>,
    per_class: std::collections::BTreeMap<String, ClassAp>,
}

fn reference_cases() -> Vec<Value> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/eval/coco_formats_reference.json");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["cases"].as_array().unwrap().clone()
}

struct Obj {
    image: usize,
    class: usize,
    bbox: [f64; 4],
    score: Option<f64>,
}

fn objects(case: &Value, key: &str) -> Vec<Obj> {
    case[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            let b: Vec<f64> = o["bbox"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            Obj {
                image: o["image"].as_u64().unwrap() as usize,
                class: o["class"].as_u64().unwrap() as usize,
                bbox: [b[0], b[1], b[2], b[3]],
                score: o["score"].as_f64(),
            }
        })
        .collect()
}

fn stem(i: usize) -> String {
    format!("img_{i:03}")
}

/// YOLO label files with full-precision normalised coordinates (6 decimals would move boxes).
fn write_yolo(dir: &Path, n_images: usize, objs: &[Obj], w: f64, h: f64) {
    std::fs::create_dir_all(dir).unwrap();
    for i in 0..n_images {
        let mut text = String::new();
        for o in objs.iter().filter(|o| o.image == i) {
            let [x, y, bw, bh] = o.bbox;
            text.push_str(&format!(
                "{} {} {} {} {}",
                o.class,
                (x + bw / 2.0) / w,
                (y + bh / 2.0) / h,
                bw / w,
                bh / h
            ));
            if let Some(c) = o.score {
                text.push_str(&format!(" {c}"));
            }
            text.push('\n');
        }
        std::fs::write(dir.join(format!("{}.txt", stem(i))), text).unwrap();
    }
}

fn write_voc(dir: &Path, n_images: usize, objs: &[Obj], w: u32, h: u32) {
    std::fs::create_dir_all(dir).unwrap();
    for i in 0..n_images {
        let ann = VocAnnotation {
            filename: format!("{}.png", stem(i)),
            size: Some((w, h)),
            objects: objs
                .iter()
                .filter(|o| o.image == i)
                .map(|o| {
                    let [x, y, bw, bh] = o.bbox.map(|v| v as i64);
                    VocObject {
                        name: format!("c{}", o.class),
                        bndbox: [x, y, x + bw, y + bh],
                        difficult: false,
                        truncated: false,
                        score: o.score,
                    }
                })
                .collect(),
        };
        io::write_voc_xml(&dir.join(format!("{}.xml", stem(i))), &ann).unwrap();
    }
}

fn write_coco(dir: &Path, case: &Value, gt: &[Obj], dets: &[Obj]) -> (PathBuf, PathBuf) {
    let n = case["num_images"].as_u64().unwrap() as usize;
    let k = case["num_classes"].as_u64().unwrap() as usize;
    let images: Vec<Value> = (0..n)
        .map(|i| serde_json::json!({"id": i + 1, "file_name": format!("{}.png", stem(i)), "width": 640, "height": 480}))
        .collect();
    let anns: Vec<Value> = gt
        .iter()
        .enumerate()
        .map(|(j, g)| serde_json::json!({"id": j + 1, "image_id": g.image + 1, "category_id": g.class + 1, "bbox": g.bbox, "iscrowd": 0}))
        .collect();
    // Categories listed out of id order: the reader must sort them.
    let cats: Vec<Value> = (0..k)
        .rev()
        .map(|c| serde_json::json!({"id": c + 1, "name": format!("c{c}")}))
        .collect();
    let res: Vec<Value> = dets
        .iter()
        .map(|d| serde_json::json!({"image_id": d.image + 1, "category_id": d.class + 1, "bbox": d.bbox, "score": d.score}))
        .collect();
    let (g, r) = (dir.join("gt.json"), dir.join("dets.json"));
    std::fs::write(
        &g,
        serde_json::json!({"images": images, "annotations": anns, "categories": cats}).to_string(),
    )
    .unwrap();
    std::fs::write(&r, Value::Array(res).to_string()).unwrap();
    (g, r)
}

fn detect_json(args: &[&str]) -> DetectReport {
    let (code, out, err) = run(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn check_against(r: &DetectReport, expected: &Value, what: &str) {
    assert_eq!(r.schema, "lidarstereo/eval-detect/v1");
    assert_eq!(r.method, "coco");
    close(
        r.map50_95,
        expected["map50_95"].as_f64().unwrap(),
        &format!("{what} map50_95"),
    );
    close(
        r.map50,
        expected["map50"].as_f64().unwrap(),
        &format!("{what} map50"),
    );
    close(
        r.map75,
        expected["map75"].as_f64().unwrap(),
        &format!("{what} map75"),
    );
    for (k, e) in expected["per_class"].as_array().unwrap().iter().enumerate() {
        let ours = &r.per_class[&format!("c{k}")];
        match e["ap50"].as_f64() {
            Some(v) => close(ours.ap50, v, &format!("{what} c{k} ap50")),
            None => assert!(
                ours.ap50.is_none(),
                "{what} c{k}: class without GT has an AP"
            ),
        }
        match e["ap50_95"].as_f64() {
            Some(v) => close(ours.ap50_95, v, &format!("{what} c{k} ap50_95")),
            None => assert!(ours.ap50_95.is_none()),
        }
    }
}

/// Every reference case through YOLO, VOC and COCO files (and mixes of them) gives
/// pycocotools' figures to 1e-9.
#[test]
fn detect_equals_pycocotools_through_every_input_format() {
    for case in reference_cases() {
        let n = case["num_images"].as_u64().unwrap() as usize;
        let k = case["num_classes"].as_u64().unwrap() as usize;
        let names: Vec<String> = (0..k).map(|c| format!("c{c}")).collect();
        let names = names.join(",");
        let (gt, dets) = (objects(&case, "gt"), objects(&case, "dets"));
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        write_yolo(&d.join("labels/val"), n, &gt, 640.0, 480.0);
        write_yolo(&d.join("pred_yolo"), n, &dets, 640.0, 480.0);
        write_voc(&d.join("voc_gt"), n, &gt, 640, 480);
        write_voc(&d.join("voc_pred"), n, &dets, 640, 480);
        let (coco_gt, coco_res) = write_coco(d, &case, &gt, &dets);
        // Images for the YOLO sizes, where Ultralytics keeps them.
        std::fs::create_dir_all(d.join("images/val")).unwrap();
        for i in 0..n {
            io::write_image(
                &d.join(format!("images/val/{}.png", stem(i))),
                &AnyImage::Gray8(ImageBuf::filled(640, 480, 0u8)),
            )
            .unwrap();
        }
        let expected = &case["expected"];
        let combos: [(&str, PathBuf, PathBuf, bool); 6] = [
            (
                "yolo/yolo sizes from images",
                d.join("labels/val"),
                d.join("pred_yolo"),
                false,
            ),
            (
                "yolo/yolo --image-size",
                d.join("labels/val"),
                d.join("pred_yolo"),
                true,
            ),
            ("voc/voc", d.join("voc_gt"), d.join("voc_pred"), false),
            ("coco/coco", coco_gt.clone(), coco_res.clone(), false),
            (
                "coco gt / yolo pred",
                coco_gt.clone(),
                d.join("pred_yolo"),
                false,
            ),
            (
                "voc gt / yolo pred",
                d.join("voc_gt"),
                d.join("pred_yolo"),
                false,
            ),
        ];
        for (what, g, p, fixed) in combos {
            let mut args = vec![
                "eval",
                "detect",
                "--gt",
                s(&g),
                "--pred",
                s(&p),
                "--names",
                &names,
                "--json",
            ];
            if fixed {
                args.extend(["--image-size", "640x480"]);
            }
            check_against(&detect_json(&args), expected, what);
        }
    }
}

#[test]
fn detect_methods_curves_and_bad_input() {
    let case = &reference_cases()[0];
    let n = case["num_images"].as_u64().unwrap() as usize;
    let (gt, dets) = (objects(case, "gt"), objects(case, "dets"));
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_voc(&d.join("gt"), n, &gt, 640, 480);
    write_voc(&d.join("pred"), n, &dets, 640, 480);
    let (gt_dir, pred_dir) = (d.join("gt"), d.join("pred"));
    let base = ["eval", "detect", "--gt", s(&gt_dir), "--pred", s(&pred_dir)];
    // The VOC and Ultralytics definitions differ from COCO's and from each other, and give no
    // AP50-95 (VOC).
    let mut voc = base.to_vec();
    voc.extend(["--method", "voc", "--json"]);
    let v = detect_json(&voc);
    assert_eq!(v.method, "voc");
    assert!(v.map50_95.is_none() && v.map75.is_none() && v.map50.is_some());
    let mut u = base.to_vec();
    u.extend(["--method", "ultralytics", "--json"]);
    let u = detect_json(&u);
    assert!(u.map50_95.is_some() && u.map50 != v.map50);
    // P-R curves: one SVG per class with GT.
    let curves = d.join("curves");
    let mut c = base.to_vec();
    c.extend(["--pr-curves", s(&curves)]);
    let (code, out, err) = run(&c);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("mAP50") && out.contains("c0"), "{out}");
    let svg = std::fs::read_to_string(curves.join("pr_c0.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    assert!(
        !curves.join("pr_c2.svg").exists(),
        "class without GT has no curve"
    );
    // The curves folder now holds files: refused without --force, replaced with it.
    let (code, _, err) = run(&c);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not empty (give --force"), "{err}");
    c.push("--force");
    let (code, _, err) = run(&c);
    assert_eq!(code, 0, "{err}");

    // A GT image without a prediction file: exit 2 naming it; allowed, it has no detections.
    std::fs::remove_file(d.join("pred/img_001.xml")).unwrap();
    let (code, _, err) = run(&base);
    assert_eq!(code, 2);
    assert!(err.contains("img_001"), "{err}");
    let mut allow = base.to_vec();
    allow.extend(["--allow-missing", "--json"]);
    detect_json(&allow);
    // Unknown class name, and a YOLO prediction without confidences.
    let mut bad = base.to_vec();
    bad.extend(["--names", "c0,c1", "--allow-missing"]);
    let (code, _, err) = run(&bad);
    assert_eq!(code, 2);
    assert!(err.contains("c2") && err.contains(".xml"), "{err}");
    write_yolo(&d.join("ygt"), n, &gt, 640.0, 480.0);
    write_yolo(&d.join("ypred"), n, &gt, 640.0, 480.0);
    let (code, _, err) = run(&[
        "eval",
        "detect",
        "--gt",
        s(&d.join("ygt")),
        "--pred",
        s(&d.join("ypred")),
        "--image-size",
        "640x480",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("confidence") && err.contains("img_000.txt"),
        "{err}"
    );
    // YOLO without any way to size the images.
    let (code, _, err) = run(&[
        "eval",
        "detect",
        "--gt",
        s(&d.join("ygt")),
        "--pred",
        s(&d.join("ypred")),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--image-size"), "{err}");
}

// ---------------------------------------------------------------- locate

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LocateReport {
    schema: String,
    max_match_mm: f64,
    by_class: bool,
    matched: usize,
    misses: usize,
    false_positives: usize,
    mae_mm: Option<Xyz>,
    rmse_mm: Option<Xyz>,
    median_mm: Option<Xyz>,
    bias_mm: Option<Xyz>,
    mean_3d_mm: Option<f64>,
}

#[test]
fn locate_gives_the_hand_worked_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (gt, pred) = (dir.path().join("gt.csv"), dir.path().join("pred.csv"));
    let h = io::FRUIT_CSV_HEADER;
    // Truth: 1 and 2 are matched with errors (2, −1, 3) and (0, 4, −4) mm; 3 is missed. The
    // prediction 9 is 1.2 m away from everything: a false positive.
    std::fs::write(
        &gt,
        format!("{h}\n1,0,kiwi,0,0,0,0,1\n2,0,kiwi,0,0,0.1,0,1\n3,0,kiwi,0,0,1,1,1\n"),
    )
    .unwrap();
    std::fs::write(
        &pred,
        format!("{h}\n7,0,kiwi,0,0,0.1,0.004,0.996\n8,0,kiwi,0,0,0.002,-0.001,1.003\n9,0,kiwi,0,0,0.5,0.5,2\n"),
    )
    .unwrap();
    let (code, out, err) = run(&[
        "eval",
        "locate",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let r: LocateReport = serde_json::from_str(&out).unwrap();
    assert_eq!(r.schema, "lidarstereo/eval-locate/v1");
    assert_eq!((r.matched, r.misses, r.false_positives), (2, 1, 1));
    assert!(!r.by_class && r.max_match_mm == 30.0);
    let tol = 1e-9;
    let mae = r.mae_mm.unwrap();
    assert!(
        (mae.x - 1.0).abs() < tol && (mae.y - 2.5).abs() < tol && (mae.z - 3.5).abs() < tol,
        "{mae:?}"
    );
    let rmse = r.rmse_mm.unwrap();
    assert!((rmse.x - 2f64.sqrt()).abs() < tol, "{rmse:?}");
    assert!((rmse.y - 8.5f64.sqrt()).abs() < tol && (rmse.z - 12.5f64.sqrt()).abs() < tol);
    let med = r.median_mm.unwrap();
    assert!((med.z - 3.5).abs() < tol);
    let bias = r.bias_mm.unwrap();
    assert!((bias.x - 1.0).abs() < tol && (bias.y - 1.5).abs() < tol && (bias.z + 0.5).abs() < tol);
    let d3 = ((4.0f64 + 1.0 + 9.0).sqrt() + 32f64.sqrt()) / 2.0;
    assert!((r.mean_3d_mm.unwrap() - d3).abs() < tol);
    // A 3 mm gate matches nothing; the table names the figures.
    let (code, out, _) = run(&[
        "eval",
        "locate",
        "--pred",
        s(&pred),
        "--gt",
        s(&gt),
        "--max-match-mm",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0);
    let r: LocateReport = serde_json::from_str(&out).unwrap();
    assert_eq!((r.matched, r.misses, r.false_positives), (0, 3, 3));
    assert!(r.mae_mm.is_none());
    let (_, out, _) = run(&["eval", "locate", "--pred", s(&pred), "--gt", s(&gt)]);
    assert!(
        out.contains("MAE") && out.contains("2.500") && out.contains("misses 1"),
        "{out}"
    );
    // A bad row: exit 2 naming file and line.
    std::fs::write(&pred, format!("{h}\n1,0,kiwi,0,0,x,0,1\n")).unwrap();
    let (code, _, err) = run(&["eval", "locate", "--pred", s(&pred), "--gt", s(&gt)]);
    assert_eq!(code, 2);
    assert!(err.contains("line 2") && err.contains("pred.csv"), "{err}");
}
