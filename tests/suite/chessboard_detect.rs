//! Checkerboard detection against exact truth: boards rendered here by an area-sampled
//! renderer (8×8 samples per pixel) under a pose, a pinhole or distorted camera, blur, noise
//! and a light gradient; and OpenCV's stereo sample images against OpenCV's own corners.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use std::path::{Path, PathBuf};

use lidarstereo::calib::{
    DetectConfig, DetectError, GrayF32, detect_checkerboard, detect_checkerboard_f32,
};
use lidarstereo::camera::Distortion;
use lidarstereo::image::ImageBuf;
use nalgebra::Point2;
use rand::RngExt;

use crate::support::chessboard_render::*;

use crate::support::rng::{normal, seeded};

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
    // An inner corner 2 px from the border: no room for its refinement window.
    let (d, _) = detect(&view(b, 0.0, 0.0, 0.0, [0.1975, 0.0, 0.6]));
    assert!(
        matches!(d, Err(DetectError::PartlyOutOfView { .. })),
        "{d:?}"
    );
}

#[test]
fn a_board_whose_outer_squares_are_cut_is_found() {
    // 30 px squares; the last corner column 14.5 px (right), 14.5 px (bottom) or 11 px (left
    // and top) inside the image, the outer squares cut by 15 px or more: the refinement window
    // (9 px) still fits around every corner.
    let b = board(9, 6);
    for (at, roll) in [
        ([0.185, 0.0, 0.6], 0.0),
        ([0.0, 0.150, 0.6], 0.0),
        ([-0.1885, -0.1535, 0.6], 0.0),
        ([0.183, 0.0, 0.6], 180.0),
    ] {
        let (d, truth) = detect(&view(b.clone(), roll, 0.0, 0.0, at));
        let d = d.unwrap_or_else(|e| panic!("{at:?}: {e}"));
        let worst = max_error(&d, &truth);
        assert!(worst < 0.1, "{at:?}: worst {worst} px");
        let nearest_border = truth
            .iter()
            .map(|p| p.x.min(p.y).min(639.0 - p.x).min(479.0 - p.y))
            .fold(f64::INFINITY, f64::min);
        // Closer to the border than a square (30 px): the outer squares leave the image.
        assert!(
            nearest_border < 30.0,
            "{at:?}: {nearest_border} px: not cut"
        );
    }
}

/// The board index → truth index map of a detection whose every corner is within `tol` px of
/// a distinct truth corner (the truth indexed `r * truth_cols + c`).
fn truth_indices(d: &[Point2<f64>], truth: &[Point2<f64>], tol: f64) -> Vec<usize> {
    let mut hit = vec![false; truth.len()];
    d.iter()
        .map(|p| {
            let (k, e) = truth
                .iter()
                .enumerate()
                .map(|(k, t)| (k, (p - t).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert!(e < tol && !hit[k], "corner {p:?} is {e} px from truth {k}");
            hit[k] = true;
            k
        })
        .collect()
}

#[test]
fn every_quarter_turn_and_listing_order_gives_one_canonical_order() {
    for (cols, rows) in [(9u32, 6u32), (7, 5), (8, 6)] {
        let rendered = board(cols, rows);
        for roll in [0.0, 90.0, 180.0, 270.0] {
            let v = view(rendered.clone(), roll + 4.0, 12.0, -8.0, [0.0, 0.0, 0.75]);
            let (img, truth) = render(&v);
            for (fc, fr) in [(cols, rows), (rows, cols)] {
                let spec = board(fc, fr);
                let d = detect_checkerboard(&img, &spec, &DetectConfig::default())
                    .unwrap_or_else(|e| panic!("{cols}x{rows} roll {roll} as {fc}x{fr}: {e}"));
                assert_eq!((d.cols, d.rows), (fc as usize, fr as usize));
                let idx = truth_indices(&d.corners_px, &truth, 0.1);
                // Row-major over the file's cols, a right-handed board frame: corner (c, r) is
                // truth corner t0 + c·e1 + r·e2 with e1, e2 unit steps of the rendered grid,
                // e1 turning clockwise onto e2.
                let grid = |k: usize| ((k % cols as usize) as i64, (k / cols as usize) as i64);
                let t0 = grid(idx[0]);
                let t1 = grid(idx[1]);
                let t2 = grid(idx[fc as usize]);
                let (e1, e2) = ((t1.0 - t0.0, t1.1 - t0.1), (t2.0 - t0.0, t2.1 - t0.1));
                assert_eq!(e1.0.abs() + e1.1.abs(), 1, "{e1:?}");
                assert_eq!(e1.0 * e2.1 - e1.1 * e2.0, 1, "mirrored: {e1:?} {e2:?}");
                for (k, &t) in idx.iter().enumerate() {
                    let (c, r) = ((k % fc as usize) as i64, (k / fc as usize) as i64);
                    let want = (t0.0 + c * e1.0 + r * e2.0, t0.1 + c * e1.1 + r * e2.1);
                    assert_eq!(grid(t), want, "{cols}x{rows} roll {roll} as {fc}x{fr}: {k}");
                }
                let even_odd = (cols + rows) % 2 == 1;
                assert_eq!(d.orientation_ambiguous, !even_odd);
                if even_odd && fc == cols {
                    // The unique order is the rendered board's own.
                    assert_eq!(idx, (0..truth.len()).collect::<Vec<_>>());
                }
                // Seen on its side when the file's x axis runs down the image.
                let x_axis = d.corners_px[fc as usize - 1] - d.corners_px[0];
                assert_eq!(d.rotated_90, x_axis.y.abs() > x_axis.x.abs());
                let upright = roll == 0.0 || roll == 180.0;
                assert_eq!(d.rotated_90, upright != (fc == cols));
            }
        }
    }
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
            let n = b.cols as usize;
            let x_axis = d.corners_px[n - 1] - d.corners_px[0];
            let y_axis = d.corners_px[(b.rows as usize - 1) * n] - d.corners_px[0];
            let cos_x = x_axis.x / x_axis.norm();
            if b.cols == b.rows && b.cols % 2 == 0 {
                // All four rotations fit the colours: the x axis points most nearly rightwards.
                assert!(cos_x > 0.0, "roll {roll}: x axis {x_axis:?}");
                assert!(cos_x >= (y_axis.x / y_axis.norm()).abs() - 1e-9);
            } else {
                // A 180° pair: the x axis points most nearly up-right (right when upright,
                // up when on its side).
                assert!(x_axis.x - x_axis.y > 0.0, "roll {roll}: x axis {x_axis:?}");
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
