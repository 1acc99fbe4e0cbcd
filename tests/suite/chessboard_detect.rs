//! Checkerboard detection against exact truth: boards rendered here by an area-sampled
//! renderer (8×8 samples per pixel) under a pose, a pinhole or distorted camera, blur, noise
//! and a light gradient; and OpenCV's stereo sample images against OpenCV's own corners.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use std::path::{Path, PathBuf};

use lidarstereo::calib::{
    BOARD_SCHEMA, BoardDetection, BoardKind, BoardSpec, DetectConfig, DetectError, GrayF32,
    detect_checkerboard, detect_checkerboard_f32,
};
use lidarstereo::camera::{CameraModel, Distortion};
use lidarstereo::image::ImageBuf;
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::RngExt;

use crate::support::rng::{normal, seeded};

fn board(cols: u32, rows: u32) -> BoardSpec {
    let square_m = 0.03;
    BoardSpec {
        schema: BOARD_SCHEMA.into(),
        kind: BoardKind::Checkerboard,
        cols,
        rows,
        square_m,
        board_width_m: f64::from(cols + 3) * square_m,
        board_height_m: f64::from(rows + 3) * square_m,
        pattern_offset_m: None,
    }
}

/// A view: camera, board and the board's pose in the camera frame.
#[derive(Clone)]
struct View {
    camera: CameraModel,
    board: BoardSpec,
    cam_from_board: (Rotation3<f64>, Vector3<f64>),
    blur_px: f64,
    noise: f64,
    light_gradient: bool,
    seed: u64,
}

fn camera(distortion: Distortion) -> CameraModel {
    CameraModel {
        distortion,
        ..CameraModel::pinhole(640, 480, 600.0, 600.0, 319.5, 239.5)
    }
}

/// A view of the board's centre at `(dx, dy, z)` m, turned by `roll_deg` in the image plane and
/// tilted by `tilt_x_deg`, `tilt_y_deg`.
fn view(b: BoardSpec, roll_deg: f64, tilt_x_deg: f64, tilt_y_deg: f64, at: [f64; 3]) -> View {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::y_axis(), tilt_y_deg.to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), tilt_x_deg.to_radians());
    let centre = Vector3::new(
        f64::from(b.cols - 1) * b.square_m / 2.0,
        f64::from(b.rows - 1) * b.square_m / 2.0,
        0.0,
    );
    let t = Vector3::new(at[0], at[1], at[2]) - r * centre;
    View {
        camera: camera(Distortion::NONE),
        board: b,
        cam_from_board: (r, t),
        blur_px: 0.0,
        noise: 0.0,
        light_gradient: false,
        seed: 1,
    }
}

/// The board's gray level at a board-frame point (metres): black 40, white 210, background 110.
fn board_value(b: &BoardSpec, x: f64, y: f64) -> f64 {
    let s = b.square_m;
    let [ox, oy] = b.pattern_offset_m();
    let (bx0, by0) = (-(ox + s), -(oy + s));
    if x < bx0 || y < by0 || x > bx0 + b.board_width_m || y > by0 + b.board_height_m {
        return 110.0;
    }
    let (ix, iy) = ((x / s).floor() as i64 + 1, (y / s).floor() as i64 + 1);
    if ix < 0 || iy < 0 || ix > i64::from(b.cols) || iy > i64::from(b.rows) {
        return 210.0;
    }
    if (ix + iy) % 2 == 0 { 40.0 } else { 210.0 }
}

fn blur(img: &mut [f64], w: usize, h: usize, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|d| (-0.5 * (d * d) as f64 / (sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let xx = (x as i64 + i as i64 - r).clamp(0, w as i64 - 1) as usize;
                a += kv * img[y * w + xx];
            }
            tmp[y * w + x] = a / ks;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let yy = (y as i64 + i as i64 - r).clamp(0, h as i64 - 1) as usize;
                a += kv * tmp[yy * w + x];
            }
            img[y * w + x] = a / ks;
        }
    }
}

/// Renders the view (8×8 samples per pixel, each traced to the board plane) and returns the
/// image with the true inner corners, index `r * cols + c`.
fn render(v: &View) -> (ImageBuf<u8>, Vec<Point2<f64>>) {
    let (w, h) = (v.camera.width as usize, v.camera.height as usize);
    let (r, t) = &v.cam_from_board;
    let n = r.matrix().column(2).into_owned();
    let nt = n.dot(t);
    // Normalised rays at the pixel-corner lattice (x − ½, y − ½), interpolated inside pixels
    // (distortion is smooth: the error is far below 1e-4 px).
    let distorted = !v.camera.distortion.is_zero();
    let lattice: Vec<Point2<f64>> = (0..=h)
        .flat_map(|y| (0..=w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let uv = Point2::new(x as f64 - 0.5, y as f64 - 0.5);
            if distorted {
                v.camera.undistort_normalized(&uv).unwrap()
            } else {
                Point2::new(
                    (uv.x - v.camera.cx_px) / v.camera.fx_px,
                    (uv.y - v.camera.cy_px) / v.camera.fy_px,
                )
            }
        })
        .collect();
    let ss = 8;
    let mut img = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            let l = |dx: usize, dy: usize| lattice[(y + dy) * (w + 1) + x + dx];
            let (p00, p10, p01, p11) = (l(0, 0), l(1, 0), l(0, 1), l(1, 1));
            let mut acc = 0.0;
            for sy in 0..ss {
                let fy = (sy as f64 + 0.5) / ss as f64;
                for sx in 0..ss {
                    let fx = (sx as f64 + 0.5) / ss as f64;
                    let q = p00.coords * (1.0 - fx) * (1.0 - fy)
                        + p10.coords * fx * (1.0 - fy)
                        + p01.coords * (1.0 - fx) * fy
                        + p11.coords * fx * fy;
                    let d = Vector3::new(q.x, q.y, 1.0);
                    let s = nt / n.dot(&d);
                    acc += if s > 0.0 {
                        let pb = r.inverse() * (s * d - t);
                        board_value(&v.board, pb.x, pb.y)
                    } else {
                        110.0
                    };
                }
            }
            img[y * w + x] = acc / (ss * ss) as f64;
        }
    }
    blur(&mut img, w, h, v.blur_px);
    let mut rng = seeded(v.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let bytes: Vec<u8> = img
        .iter()
        .enumerate()
        .map(|(i, &val)| {
            let gain = if v.light_gradient {
                0.55 + 0.6 * (i % w) as f64 / w as f64 + 0.15 * (i / w) as f64 / h as f64
            } else {
                1.0
            };
            (val * gain + v.noise * normal(&mut rng))
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect();
    let truth = v
        .board
        .corners_board_m()
        .iter()
        .map(|p| v.camera.project(&Point3::from(r * p.coords + t)).unwrap())
        .collect();
    (
        ImageBuf::from_vec(w as u32, h as u32, bytes).unwrap(),
        truth,
    )
}

fn rms_error(d: &BoardDetection, truth: &[Point2<f64>]) -> f64 {
    assert_eq!(d.corners_px.len(), truth.len());
    let s: f64 = d
        .corners_px
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b).norm_squared())
        .sum();
    (s / truth.len() as f64).sqrt()
}

fn max_error(d: &BoardDetection, truth: &[Point2<f64>]) -> f64 {
    d.corners_px
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max)
}

fn detect(v: &View) -> (Result<BoardDetection, DetectError>, Vec<Point2<f64>>) {
    let (img, truth) = render(v);
    (
        detect_checkerboard(&img, &v.board, &DetectConfig::default()),
        truth,
    )
}

/// Views used by several tests: moderate tilts and rolls, all of the board in view.
fn sharp_views(b: &BoardSpec) -> Vec<View> {
    vec![
        view(b.clone(), 0.0, 0.0, 0.0, [0.0, 0.0, 0.7]),
        view(b.clone(), 15.0, 20.0, -10.0, [0.03, -0.02, 0.75]),
        view(b.clone(), -40.0, -25.0, 15.0, [-0.04, 0.02, 0.8]),
        view(b.clone(), 100.0, 10.0, 30.0, [0.02, 0.03, 0.85]),
        view(b.clone(), 200.0, 35.0, 0.0, [0.0, 0.0, 0.9]),
    ]
}

#[test]
fn sharp_views_are_within_005_px_rms() {
    for b in [board(9, 6), board(8, 5)] {
        let mut all = Vec::new();
        for v in sharp_views(&b) {
            let (d, truth) = detect(&v);
            let d = d.unwrap();
            assert!(!d.orientation_ambiguous);
            all.push((rms_error(&d, &truth), max_error(&d, &truth)));
        }
        eprintln!("sharp {}x{} (rms, max) per view: {all:.4?}", b.cols, b.rows);
        for (k, (e, m)) in all.iter().enumerate() {
            // View 0 is fronto-parallel with axis-aligned edges, the worst case for sampling a
            // sharp edge (no optical blur at all): a systematic ~0.07 px that OpenCV's
            // cornerSubPix shares (see the report); every other view is within 0.05.
            let (rms_max, max_max) = if k == 0 { (0.08, 0.12) } else { (0.05, 0.1) };
            assert!(
                *e < rms_max && *m < max_max,
                "{}x{} view {k}: rms {e} max {m} px",
                b.cols,
                b.rows
            );
        }
    }
}

#[test]
fn blur_noise_and_uneven_light_stay_within_01_px_rms() {
    let b = board(9, 6);
    let mut all = Vec::new();
    for (k, mut v) in sharp_views(&b).into_iter().enumerate() {
        v.blur_px = 1.5;
        v.noise = 2.0;
        v.light_gradient = true;
        v.seed = k as u64 + 10;
        let (d, truth) = detect(&v);
        let e = rms_error(&d.unwrap(), &truth);
        assert!(e < 0.1, "view {k}: rms {e} px");
        all.push(e);
    }
    eprintln!("blur 1.5 noise 2 gradient rms per view: {all:.4?}");
}

#[test]
fn every_in_plane_rotation_gives_the_same_physical_indices() {
    for b in [board(9, 6), board(8, 5)] {
        for step in 0..12 {
            let roll = 30.0 * f64::from(step);
            let v = view(b.clone(), roll, 12.0, -8.0, [0.01, 0.0, 0.75]);
            let (d, truth) = detect(&v);
            let d = d.unwrap_or_else(|e| panic!("{}x{} roll {roll}: {e}", b.cols, b.rows));
            // Every corner lands on its own truth corner: the index is the physical corner.
            let worst = max_error(&d, &truth);
            assert!(
                worst < 0.15,
                "{}x{} roll {roll}: worst {worst} px",
                b.cols,
                b.rows
            );
        }
    }
}

#[test]
fn strong_perspective_and_lens_distortion() {
    let b = board(9, 6);
    // 60° tilt: the far side's squares are a third the size of the near side's.
    let v = view(b.clone(), 10.0, 0.0, 60.0, [0.0, 0.0, 0.55]);
    let (d, truth) = detect(&v);
    let e = rms_error(&d.unwrap(), &truth);
    assert!(e < 0.08, "60° tilt: rms {e}");
    let mut v = view(b.clone(), -20.0, 15.0, 20.0, [0.05, 0.04, 0.6]);
    v.camera = camera(Distortion::BrownConrady {
        k: [-0.3, 0.1, 0.0],
        p: [0.001, -0.0005],
    });
    let (d, truth) = detect(&v);
    let e = rms_error(&d.unwrap(), &truth);
    assert!(e < 0.08, "distorted: rms {e}");
}

#[test]
fn a_board_cut_by_the_image_border_is_rejected() {
    let b = board(9, 6);
    // Board centre near the right edge: about two columns outside the image.
    for at in [[0.28, 0.0, 0.7], [0.0, 0.22, 0.7], [-0.3, -0.22, 0.7]] {
        let (d, _) = detect(&view(b.clone(), 5.0, 0.0, 0.0, at));
        let e = d.unwrap_err();
        assert!(
            matches!(
                e,
                DetectError::PartlyOutOfView { .. } | DetectError::GridTooSmall { .. }
            ),
            "{e}"
        );
    }
    // Only the outer squares cut: all inner corners in view, still rejected.
    let (d, _) = detect(&view(b, 0.0, 0.0, 0.0, [0.185, 0.0, 0.6]));
    assert!(
        matches!(d, Err(DetectError::PartlyOutOfView { .. })),
        "{d:?}"
    );
}

#[test]
fn occlusion_and_wrong_spec_are_rejected() {
    let b = board(9, 6);
    let v = view(b.clone(), 10.0, 10.0, 0.0, [0.0, 0.0, 0.7]);
    let (mut img, truth) = render(&v);
    // A gray blob over corner (4, 2).
    let c = truth[2 * 9 + 4];
    for y in 0..480u32 {
        for x in 0..640u32 {
            if (Point2::new(f64::from(x), f64::from(y)) - c).norm() < 9.0 {
                *img.get_mut(x, y).unwrap() = 128;
            }
        }
    }
    let e = detect_checkerboard(&img, &b, &DetectConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            DetectError::GridTooSmall { .. } | DetectError::BoardContinues { .. }
        ),
        "{e}"
    );
    // The same 9x6 board looked for as 8x5 or 10x7.
    let (img, _) = render(&v);
    for spec in [board(8, 5), board(10, 7), board(9, 5)] {
        let e = detect_checkerboard(&img, &spec, &DetectConfig::default()).unwrap_err();
        assert!(
            matches!(
                e,
                DetectError::WrongGridSize { .. }
                    | DetectError::GridTooSmall { .. }
                    | DetectError::BoardContinues { .. }
            ),
            "{}x{}: {e}",
            spec.cols,
            spec.rows
        );
    }
}

#[test]
fn symmetric_boards_are_flagged_and_ordered_by_the_image_rule() {
    for b in [board(8, 6), board(7, 7), board(6, 6)] {
        for roll in [0.0, 170.0, 80.0, 260.0] {
            let v = view(b.clone(), roll, 10.0, 5.0, [0.0, 0.0, 0.7]);
            let (d, truth) = detect(&v);
            let d = d.unwrap();
            assert!(d.orientation_ambiguous);
            // The corners are the true corners under one of the board's symmetries...
            let mut hit = vec![false; truth.len()];
            for p in &d.corners_px {
                let (k, e) = truth
                    .iter()
                    .enumerate()
                    .map(|(k, t)| (k, (p - t).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                assert!(
                    e < 0.15 && !hit[k],
                    "{}x{} roll {roll}: {p:?}",
                    b.cols,
                    b.rows
                );
                hit[k] = true;
            }
            // ...and the x axis points most nearly rightwards.
            let n = b.cols as usize;
            let x_axis = d.corners_px[n - 1] - d.corners_px[0];
            let y_axis = d.corners_px[(b.rows as usize - 1) * n] - d.corners_px[0];
            let cos_x = x_axis.x / x_axis.norm();
            assert!(cos_x > 0.0, "roll {roll}: x axis {x_axis:?}");
            if b.cols == b.rows && b.cols % 2 == 0 {
                // All four rotations fit the colours.
                assert!(cos_x >= (y_axis.x / y_axis.norm()).abs() - 1e-9);
            }
        }
    }
}

#[test]
fn images_without_a_board_are_rejected() {
    let b = board(9, 6);
    let mut rng = seeded(7);
    let noise = ImageBuf::from_fn(320, 240, |_, _| (128.0 + 30.0 * normal(&mut rng)) as u8);
    let e = detect_checkerboard(&noise, &b, &DetectConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            DetectError::NoCandidates { .. } | DetectError::NoGrid { .. }
        ),
        "{e}"
    );
    let blank = ImageBuf::filled(4000, 3000, 77u8);
    let t0 = std::time::Instant::now();
    let e = detect_checkerboard(&blank, &b, &DetectConfig::default()).unwrap_err();
    assert!(matches!(e, DetectError::NoCandidates { found: 0 }), "{e}");
    let s = t0.elapsed().as_secs_f64();
    assert!(s < 5.0, "blank 12 Mpx image took {s} s");
    eprintln!("blank 4000x3000: {:.0} ms", s * 1e3);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    #[test]
    fn random_images_never_panic(w in 1u32..90, h in 1u32..90, seed in 0u64..1000, rects in 0usize..12) {
        let mut rng = seeded(seed * 2 + 1);
        let mut img = ImageBuf::from_fn(w, h, |_, _| (rng.random::<f64>() * 255.0) as u8);
        for _ in 0..rects {
            let (x0, y0) = ((rng.random::<f64>() * f64::from(w)) as u32, (rng.random::<f64>() * f64::from(h)) as u32);
            let (rw, rh) = ((rng.random::<f64>() * 30.0) as u32, (rng.random::<f64>() * 30.0) as u32);
            let v = if rng.random::<f64>() < 0.5 { 0 } else { 255 };
            for y in y0..(y0 + rh).min(h) {
                for x in x0..(x0 + rw).min(w) {
                    *img.get_mut(x, y).unwrap() = v;
                }
            }
        }
        let _ = detect_checkerboard(&img, &board(3, 3), &DetectConfig::default());
        let _ = detect_checkerboard(&img, &board(2, 2), &DetectConfig::default());
    }
}

#[test]
fn detection_is_the_same_at_any_thread_count() {
    let v = view(board(9, 6), 33.0, 20.0, 10.0, [0.0, 0.0, 0.7]);
    let (img, _) = render(&v);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| detect_checkerboard(&img, &v.board, &DetectConfig::default()).unwrap())
    };
    assert_eq!(run(1), run(3));
}

// ---------------------------------------------------------------------------------------------
// OpenCV's stereo sample images (9x6), against OpenCV's findChessboardCorners + cornerSubPix.

fn opencv_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/opencv_chessboard")
}

#[test]
fn opencv_samples_match_opencv_corners() {
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(opencv_dir().join("opencv_corners.json")).unwrap(),
    )
    .unwrap();
    let b = board(9, 6);
    let mut report = Vec::new();
    let images = json["images"].as_object().unwrap();
    assert_eq!(images.len(), 26);
    for (name, entry) in images {
        let img = lidarstereo::io::read_image(&opencv_dir().join(name)).unwrap();
        let d = detect_checkerboard_f32(&GrayF32::from_any(&img), &b, &DetectConfig::default());
        let Some(cv) = entry["subpix"].as_array() else {
            continue; // OpenCV found no board: nothing to compare.
        };
        let d = d.unwrap_or_else(|e| panic!("{name}: OpenCV finds the board, we do not: {e}"));
        let cv: Vec<Point2<f64>> = cv
            .iter()
            .map(|p| Point2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        assert_eq!(cv.len(), 54);
        // OpenCV's order is ours or ours reversed, depending on the view.
        let dist = |ours: &[Point2<f64>]| -> Vec<f64> {
            cv.iter().zip(ours).map(|(a, b)| (a - b).norm()).collect()
        };
        let direct = dist(&d.corners_px);
        let rev: Vec<Point2<f64>> = d.corners_px.iter().rev().copied().collect();
        let reversed = dist(&rev);
        let med = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        };
        let is_reversed = med(&reversed) < med(&direct);
        let (e, ours) = if is_reversed {
            (reversed, rev)
        } else {
            (direct, d.corners_px.clone())
        };
        // The same physical corners: every corner near OpenCV's, most within a tenth of a pixel.
        assert!(
            med(&e) < 0.15,
            "{name}: median {} px from OpenCV's",
            med(&e)
        );
        // cornerSubPix has outliers of several pixels on some of these images (its 11x11 window
        // slides along an edge where squares barely touch); findChessboardCornersSB locates
        // those corners where we do. Compare on the corners where OpenCV's two detectors agree.
        let sb: Vec<Point2<f64>> = entry["sb"].as_array().map_or_else(Vec::new, |a| {
            a.iter()
                .map(|p| Point2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
                .collect()
        });
        let sb_near = |p: &Point2<f64>| {
            sb.iter()
                .map(|q| (p - q).norm())
                .fold(f64::INFINITY, f64::min)
        };
        let agreed: Vec<usize> = (0..54)
            .filter(|&k| sb.is_empty() || sb_near(&cv[k]) < 1.0)
            .collect();
        let rms_all = (e.iter().map(|x| x * x).sum::<f64>() / 54.0).sqrt();
        let rms = (agreed.iter().map(|&k| e[k] * e[k]).sum::<f64>() / agreed.len() as f64).sqrt();
        let worst_ours_vs_sb = ours.iter().map(sb_near).fold(0.0, f64::max);
        assert!(
            rms < 0.15,
            "{name}: rms {rms} px from cornerSubPix where OpenCV agrees with itself"
        );
        if !sb.is_empty() {
            assert!(
                worst_ours_vs_sb < 2.0,
                "{name}: a corner {worst_ours_vs_sb} px from SB's"
            );
        }
        report.push(format!(
            "{name} rms {rms:.3} px on {} corners (all 54: {rms_all:.3}){}",
            agreed.len(),
            if is_reversed {
                ", OpenCV order reversed"
            } else {
                ""
            }
        ));
    }
    eprintln!(
        "rms vs OpenCV cornerSubPix per image:\n{}",
        report.join("\n")
    );
}

#[test]
fn left_and_right_images_give_the_same_physical_order() {
    // In a stereo pair the same corner index must be the same physical corner: the right
    // camera sits beside the left one, so corner k moves mostly along the rows.
    let b = board(9, 6);
    for k in [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14] {
        let read = |side: &str| {
            let img = lidarstereo::io::read_image(&opencv_dir().join(format!("{side}{k:02}.jpg")))
                .unwrap();
            detect_checkerboard_f32(&GrayF32::from_any(&img), &b, &DetectConfig::default()).unwrap()
        };
        let (l, r) = (read("left"), read("right"));
        let dy: Vec<f64> = l
            .corners_px
            .iter()
            .zip(&r.corners_px)
            .map(|(a, b)| (a.y - b.y).abs())
            .collect();
        let worst = dy.iter().fold(0.0f64, |a, &b| a.max(b));
        assert!(
            worst < 25.0,
            "pair {k}: corner rows differ by up to {worst} px"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Side-by-side with OpenCV and timing (run by hand, see bench/peers/opencv_chessboard_reference.py).

/// Writes renders, their truth and our corners to `$LIDARSTEREO_CB_OUT` (default
/// `target/chessboard-synth`).
#[test]
#[ignore]
fn export_synthetic_renders() {
    let out = std::env::var_os("LIDARSTEREO_CB_OUT").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("target/chessboard-synth"),
        PathBuf::from,
    );
    std::fs::create_dir_all(&out).unwrap();
    let b = board(9, 6);
    let mut entries = serde_json::Map::new();
    let mut views: Vec<(String, View)> = Vec::new();
    for (k, v) in sharp_views(&b).into_iter().enumerate() {
        views.push((format!("sharp{k}"), v.clone()));
        let mut n = v;
        n.blur_px = 1.5;
        n.noise = 2.0;
        n.light_gradient = true;
        n.seed = k as u64 + 10;
        views.push((format!("blur{k}"), n));
    }
    views.push((
        "tilt60".into(),
        view(b.clone(), 10.0, 0.0, 60.0, [0.0, 0.0, 0.55]),
    ));
    for (name, v) in views {
        let (img, truth) = render(&v);
        let file = format!("{name}.png");
        lidarstereo::io::write_image(
            &out.join(&file),
            &lidarstereo::image::AnyImage::Gray8(img.clone()),
        )
        .unwrap();
        let d = detect_checkerboard(&img, &b, &DetectConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let pts = |p: &[Point2<f64>]| p.iter().map(|q| vec![q.x, q.y]).collect::<Vec<_>>();
        entries.insert(
            file,
            serde_json::json!({ "truth": pts(&truth), "ours": pts(&d.corners_px), "rms_ours_px": rms_error(&d, &truth) }),
        );
    }
    std::fs::write(
        out.join("truth.json"),
        serde_json::to_string_pretty(
            &serde_json::json!({ "cols": 9, "rows": 6, "images": entries }),
        )
        .unwrap(),
    )
    .unwrap();
    eprintln!("wrote {}", out.display());
}

/// Detection time on a 1280×720 render (release build).
#[test]
#[ignore]
fn timing_1280x720() {
    let b = board(9, 6);
    let mut v = view(b.clone(), 20.0, 15.0, 10.0, [0.0, 0.0, 0.8]);
    v.camera = CameraModel::pinhole(1280, 720, 1000.0, 1000.0, 639.5, 359.5);
    v.blur_px = 0.8;
    v.noise = 2.0;
    let (img, _) = render(&v);
    let cfg = DetectConfig::default();
    detect_checkerboard(&img, &b, &cfg).unwrap();
    let n = 20;
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        detect_checkerboard(&img, &b, &cfg).unwrap();
    }
    let ms = t0.elapsed().as_secs_f64() * 1e3 / f64::from(n);
    eprintln!(
        "1280x720: {ms:.1} ms per image ({} threads)",
        rayon::current_num_threads()
    );
}

#[test]
fn cli_reports_each_image_and_exits_2_without_any_board() {
    let board = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/boards/checker-9x6-25mm.json");
    let dir = tempfile::tempdir().unwrap();
    let blank = dir.path().join("blank.png");
    lidarstereo::io::write_image(
        &blank,
        &lidarstereo::image::AnyImage::Gray8(ImageBuf::filled(64, 48, 90)),
    )
    .unwrap();
    let out = bin()
        .args(["calib", "detect", "--json", "--out-dir"])
        .arg(dir.path().join("corners"))
        .arg("--board")
        .arg(&board)
        .arg(opencv_dir().join("left01.jpg"))
        .arg(&blank)
        .output()
        .unwrap();
    assert!(out.status.success());
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["schema"], "lidarstereo/calib-detect/v1");
    assert_eq!(report["found"], 1);
    assert_eq!(report["images"][0]["corner_count"], 54);
    assert_eq!(report["images"][1]["reason"], "no-candidates");
    assert!(dir.path().join("corners/left01.corners.json").exists());
    let out = bin()
        .args(["calib", "detect", "--board"])
        .arg(&board)
        .arg(&blank)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains("not found (no-candidates)"));
}
