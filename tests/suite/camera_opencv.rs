//! The camera module against numbers produced by OpenCV 4.10 (cv2), committed in
//! tests/data/opencv_camera_reference.json by bench/peers/opencv_camera_reference.py.
//!
//! Tolerance: a value agrees when `|ours − opencv| ≤ 1e-6 · |opencv|` (relative) or
//! `|ours − opencv| ≤ 1e-9` (absolute, for values at or near zero). ROIs and 8-bit remap
//! output must be identical. The test prints the largest relative and absolute difference
//! per quantity (`cargo test --release camera_opencv -- --nocapture`).

// Test helpers outside `#[test]` functions: failing loudly is their job.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stdout
)]

use std::collections::BTreeMap;

use lidarstereo::camera::{
    CameraModel, Distortion, ModelKind, Rectification, fisheye_stereo_rectify, stereo_rectify,
    undistort_rectify_map,
};
use lidarstereo::geom::rotation::rotation_from_matrix_checked;
use lidarstereo::geom::{Left, Right, Transform};
use lidarstereo::image::{ImageBuf, remap_bilinear};
use nalgebra::{Matrix3, Point2, Point3, Vector3};
use serde_json::Value;

const REL_TOL: f64 = 1e-6;
const ABS_TOL: f64 = 1e-9;

#[derive(Default)]
struct Stats {
    max_rel: f64,
    max_abs: f64,
    count: usize,
}

#[derive(Default)]
struct Report {
    stats: BTreeMap<String, Stats>,
    failures: Vec<String>,
}

impl Report {
    fn compare(&mut self, what: &str, context: &str, ours: f64, opencv: f64) {
        let d = (ours - opencv).abs();
        let rel = if opencv == 0.0 {
            if d == 0.0 { 0.0 } else { f64::INFINITY }
        } else {
            d / opencv.abs()
        };
        let s = self.stats.entry(what.to_string()).or_default();
        s.count += 1;
        s.max_abs = s.max_abs.max(if d.is_nan() { f64::INFINITY } else { d });
        // Reported over reference values above 1e-6 in size; values at or near zero pass on
        // the absolute tolerance and their relative difference means nothing.
        if opencv.abs() > 1e-6 {
            s.max_rel = s.max_rel.max(rel);
        }
        if !(d <= ABS_TOL || d <= REL_TOL * opencv.abs()) {
            self.failures.push(format!(
                "{what} {context}: ours {ours:.15e} opencv {opencv:.15e}"
            ));
        }
    }

    fn exact(&mut self, what: &str, context: &str, ours: i64, opencv: i64) {
        let s = self.stats.entry(what.to_string()).or_default();
        s.count += 1;
        #[allow(clippy::cast_precision_loss)]
        let d = (ours - opencv).abs() as f64;
        s.max_abs = s.max_abs.max(d);
        if ours != opencv {
            self.failures
                .push(format!("{what} {context}: ours {ours} opencv {opencv}"));
        }
    }

    fn finish(self) {
        println!(
            "{:<44} {:>7} {:>12} {:>12}",
            "quantity", "values", "max rel", "max abs"
        );
        for (k, s) in &self.stats {
            println!(
                "{k:<44} {:>7} {:>12.3e} {:>12.3e}",
                s.count, s.max_rel, s.max_abs
            );
        }
        let n = self.failures.len();
        for f in self.failures.iter().take(40) {
            println!("FAIL {f}");
        }
        assert_eq!(n, 0, "{n} values differ from OpenCV");
    }
}

fn load() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/opencv_camera_reference.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        panic!("{path}: {e}; regenerate it with bench/peers/opencv_camera_reference.py")
    });
    serde_json::from_str(&text).expect("reference JSON parses")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn list<'a>(v: &'a Value, key: &str) -> &'a [Value] {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("missing array {key}"))
        .as_slice()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("matrix")
        .iter()
        .map(|r| r.as_array().expect("row").iter().map(f).collect())
        .collect()
}

fn mat3(v: &Value) -> Matrix3<f64> {
    let m = matrix(v);
    Matrix3::from_fn(|i, j| m[i][j])
}

fn u32_of(v: &Value) -> u32 {
    u32::try_from(v.as_u64().expect("integer")).expect("u32")
}

fn camera(rig: &Value, side: &str) -> CameraModel {
    let kind = match rig["model"].as_str().expect("model") {
        "brown-conrady" => ModelKind::BrownConrady,
        "rational" => ModelKind::Rational,
        "fisheye" => ModelKind::Fisheye,
        m => panic!("model {m}"),
    };
    let k = mat3(&rig[side]["K"]);
    let d: Vec<f64> = list(&rig[side], "D").iter().map(f).collect();
    CameraModel {
        width: u32_of(&rig["width"]),
        height: u32_of(&rig["height"]),
        fx_px: k[(0, 0)],
        fy_px: k[(1, 1)],
        cx_px: k[(0, 2)],
        cy_px: k[(1, 2)],
        distortion: Distortion::from_coefficients(kind, &d).expect("coefficients fit the model"),
    }
}

fn right_from_left(rig: &Value, report: &mut Report) -> Transform<Right, Left> {
    let r = mat3(&rig["R"]);
    if !rig["R_printed"].is_null() {
        // The paper's printed matrix, projected here as the script projected it for OpenCV.
        let ours = rotation_from_matrix_checked(&mat3(&rig["R_printed"]), 1e-3).expect("rotation");
        for (a, b) in ours.matrix().iter().zip(r.iter()) {
            report.compare("paper R projection", "", *a, *b);
        }
    }
    let t: Vec<f64> = list(rig, "T").iter().map(f).collect();
    Transform::from_matrix_checked(&r, Vector3::new(t[0], t[1], t[2]), 1e-9).expect("rotation")
}

fn compare_matrix<const R: usize, const C: usize>(
    report: &mut Report,
    what: &str,
    context: &str,
    ours: &nalgebra::SMatrix<f64, R, C>,
    opencv: &Value,
) {
    let m = matrix(opencv);
    assert_eq!((m.len(), m[0].len()), (R, C), "{what} shape");
    for i in 0..R {
        for j in 0..C {
            report.compare(
                what,
                &format!("{context} [{i}][{j}]"),
                ours[(i, j)],
                m[i][j],
            );
        }
    }
}

fn compare_rectification(
    report: &mut Report,
    name: &str,
    ctx: &str,
    r: &Rectification,
    case: &Value,
) {
    compare_matrix(report, &format!("{name}: R1"), ctx, &r.r1, &case["R1"]);
    compare_matrix(report, &format!("{name}: R2"), ctx, &r.r2, &case["R2"]);
    compare_matrix(report, &format!("{name}: P1"), ctx, &r.p1, &case["P1"]);
    compare_matrix(report, &format!("{name}: P2"), ctx, &r.p2, &case["P2"]);
    compare_matrix(report, &format!("{name}: Q"), ctx, &r.q, &case["Q"]);
}

fn compare_maps(
    report: &mut Report,
    name: &str,
    ctx: &str,
    cams: [&CameraModel; 2],
    r: &Rectification,
    case: &Value,
) {
    for (side, cam, rr, p) in [
        ("left", cams[0], &r.r1, &r.p1),
        ("right", cams[1], &r.r2, &r.p2),
    ] {
        let key = format!("map_{side}");
        if case[&key].is_null() {
            continue;
        }
        let p3: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
        let (mx, my) = undistort_rectify_map(cam, rr, &p3, r.width, r.height).expect("map");
        for s in list(case, &key) {
            let (x, y) = (u32_of(&s[0]), u32_of(&s[1]));
            let c = format!("{ctx} {side} ({x}, {y})");
            report.compare(
                &format!("{name}: map"),
                &c,
                f64::from(mx.get(x, y).expect("in map")),
                f(&s[2]),
            );
            report.compare(
                &format!("{name}: map"),
                &c,
                f64::from(my.get(x, y).expect("in map")),
                f(&s[3]),
            );
        }
    }
}

fn compare_projections(report: &mut Report, name: &str, rig: &Value, cams: [&CameraModel; 2]) {
    let pts = matrix(&rig["points_cam"]);
    for (side, cam) in [("left", cams[0]), ("right", cams[1])] {
        let want = matrix(&rig[format!("project_{side}").as_str()]);
        for (p, w) in pts.iter().zip(&want) {
            let uv = cam
                .project(&Point3::new(p[0], p[1], p[2]))
                .expect("in front");
            report.compare(
                &format!("{name}: project"),
                &format!("{side} {p:?}"),
                uv.x,
                w[0],
            );
            report.compare(
                &format!("{name}: project"),
                &format!("{side} {p:?}"),
                uv.y,
                w[1],
            );
        }
    }
}

fn compare_undistort(
    report: &mut Report,
    name: &str,
    rig: &Value,
    cams: [&CameraModel; 2],
    first: &Rectification,
) {
    let pix = matrix(&rig["undistort_pixels"]);
    for (side, cam, rr, p) in [
        ("left", cams[0], &first.r1, &first.p1),
        ("right", cams[1], &first.r2, &first.p2),
    ] {
        let p3: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
        let default = matrix(&rig[format!("undistort_default_{side}").as_str()]);
        let with_rp = matrix(&rig[format!("undistort_rp_{side}").as_str()]);
        for (i, px) in pix.iter().enumerate() {
            let uv = Point2::new(px[0], px[1]);
            let ctx = format!("{side} {px:?}");
            let got = cam.undistort_point_opencv(&uv, None, None);
            let got_rp = cam.undistort_point_opencv(&uv, Some(rr), Some(&p3));
            for (what, got, want) in [
                ("undistortPoints", got, &default[i]),
                ("undistortPoints R P", got_rp, &with_rp[i]),
            ] {
                if want[0] == -1e6 && want[1] == -1e6 {
                    report.exact(
                        &format!("{name}: {what} invalid"),
                        &ctx,
                        i64::from(got.is_none()),
                        1,
                    );
                    continue;
                }
                let got = got.unwrap_or_else(|| panic!("{name} {what} {ctx}: ours invalid"));
                report.compare(&format!("{name}: {what}"), &ctx, got.x, want[0]);
                report.compare(&format!("{name}: {what}"), &ctx, got.y, want[1]);
            }
        }
        let key = format!("undistort_converged_{side}");
        if rig[key.as_str()].is_null() {
            continue;
        }
        // Our Newton inverse against OpenCV's fixed-point iteration run to convergence.
        for (px, want) in pix.iter().zip(matrix(&rig[key.as_str()])) {
            let xy = cam
                .undistort_normalized(&Point2::new(px[0], px[1]))
                .expect("converges");
            report.compare(
                &format!("{name}: unproject vs converged"),
                &format!("{side} {px:?}"),
                xy.x,
                want[0],
            );
            report.compare(
                &format!("{name}: unproject vs converged"),
                &format!("{side} {px:?}"),
                xy.y,
                want[1],
            );
        }
    }
}

#[test]
fn camera_module_agrees_with_opencv() {
    let doc = load();
    assert_eq!(doc["schema"], "lidarstereo/opencv-camera-reference/v1");
    println!("reference: cv2 {} ({})", doc["cv2_version"], doc["command"]);
    let mut report = Report::default();
    let rigs = list(&doc, "rigs");
    assert_eq!(rigs.len(), 5);
    for rig in rigs {
        let name = rig["name"].as_str().expect("name").to_string();
        let (left, right) = (camera(rig, "left"), camera(rig, "right"));
        let rfl = right_from_left(rig, &mut report);
        compare_projections(&mut report, &name, rig, [&left, &right]);
        let fisheye = left.kind() == ModelKind::Fisheye;
        let mut first = None;
        for case in list(rig, "stereo_rectify") {
            let new_size = case["new_size"]
                .as_array()
                .map(|s| (u32_of(&s[0]), u32_of(&s[1])));
            let (r, ctx) = if fisheye {
                let (b, fs) = (f(&case["balance"]), f(&case["fov_scale"]));
                let r =
                    fisheye_stereo_rectify(&left, &right, &rfl, b, fs, new_size).expect("rectify");
                (r, format!("balance {b} fov_scale {fs} size {new_size:?}"))
            } else {
                let a = f(&case["alpha"]);
                let out = stereo_rectify(&left, &right, &rfl, a, new_size).expect("rectify");
                let ctx = format!("alpha {a} size {new_size:?}");
                for (which, roi) in [("roi1", out.roi_left), ("roi2", out.roi_right)] {
                    let want: Vec<i64> = list(case, which)
                        .iter()
                        .map(|v| v.as_i64().expect("int"))
                        .collect();
                    let got = [roi.x, roi.y, roi.width, roi.height].map(i64::from);
                    for (g, w) in got.iter().zip(&want) {
                        report.exact(&format!("{name}: ROI"), &format!("{ctx} {which}"), *g, *w);
                    }
                }
                (out.rectification, ctx)
            };
            compare_rectification(&mut report, &name, &ctx, &r, case);
            compare_maps(&mut report, &name, &ctx, [&left, &right], &r, case);
            first.get_or_insert(r);
        }
        let first = first.expect("at least one rectification case");
        compare_undistort(&mut report, &name, rig, [&left, &right], &first);
    }
    compare_remap(&mut report, &doc["remap"]);
    report.finish();
}

fn compare_remap(report: &mut Report, doc: &Value) {
    let (sw, sh) = (u32_of(&doc["src_width"]), u32_of(&doc["src_height"]));
    let (dw, dh) = (u32_of(&doc["dst_width"]), u32_of(&doc["dst_height"]));
    let gray = ImageBuf::from_fn(sw, sh, |x, y| {
        u8::try_from((x * 37 + y * 91 + (x * y) % 29) % 256).expect("u8")
    });
    let rgb = ImageBuf::from_fn(sw, sh, |x, y| {
        let g = gray.get(x, y).expect("in image");
        let c1 = u8::try_from((x * 53 + y * 17) % 256).expect("u8");
        let c2 = u8::try_from((255 + 256 * 4 - x * 11 + y * 7) % 256).expect("u8");
        [g, c1, c2]
    });
    let flt = gray.map(|v| f32::from(v) / 7.0);
    #[allow(clippy::cast_possible_truncation)]
    let to_map = |key: &str| {
        let v: Vec<f32> = list(doc, key).iter().map(|x| f(x) as f32).collect();
        ImageBuf::from_vec(dw, dh, v).expect("map size")
    };
    let (mx, my) = (to_map("map_x"), to_map("map_y"));
    let out = remap_bilinear(&gray, &mx, &my).expect("remap");
    for (i, (g, w)) in out.as_slice().iter().zip(list(doc, "gray")).enumerate() {
        report.exact(
            "remap u8 gray (identical)",
            &format!("pixel {i}"),
            i64::from(*g),
            w.as_i64().expect("int"),
        );
    }
    let out = remap_bilinear(&rgb, &mx, &my).expect("remap");
    let flat: Vec<u8> = out.as_slice().iter().flatten().copied().collect();
    for (i, (g, w)) in flat.iter().zip(list(doc, "rgb")).enumerate() {
        report.exact(
            "remap u8 rgb (identical)",
            &format!("value {i}"),
            i64::from(*g),
            w.as_i64().expect("int"),
        );
    }
    let out = remap_bilinear(&flt, &mx, &my).expect("remap");
    for (i, (g, w)) in out.as_slice().iter().zip(list(doc, "float")).enumerate() {
        report.compare("remap f32", &format!("pixel {i}"), f64::from(*g), f(w));
    }
}
