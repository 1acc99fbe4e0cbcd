//! Mono and stereo calibration against exact truth: board poses spread over the image, exact
//! corner pixels from known cameras (with distortion), seeded Gaussian corner noise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::calib::{
    BoardSpec, CalibConfig, CalibError, CalibFixes, StereoCalibration, calibrate_mono,
    calibrate_stereo,
};
use lidarstereo::camera::{CameraModel, Distortion, ModelKind, Rig};
use nalgebra::{IsometryMatrix3, Point2, Rotation3, Vector3};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use crate::support::rng::{normal, seeded};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A 16×12 board (192 corners) on 0.75 × 0.6 m, squares of 5/128 m ≈ 39 mm: exactly
/// representable in float32, so OpenCV (float32 object points) sees the same board.
fn board() -> BoardSpec {
    let mut b =
        lidarstereo::io::read_board(&root().join("calib/boards/checker-8x5-80mm.json")).unwrap();
    b.cols = 16;
    b.rows = 12;
    b.square_m = 0.039_062_5;
    b.board_width_m = 0.75;
    b.board_height_m = 0.6;
    b.validate().unwrap();
    b
}

/// The paper's rig (ZED 2i + Mid-70) with distortion given to both cameras.
fn rig(kind: ModelKind) -> Rig {
    let mut rig = lidarstereo::io::read_rig(&root().join("calib/zed2i-mid70.json")).unwrap();
    let (l, r): (Vec<f64>, Vec<f64>) = match kind {
        ModelKind::BrownConrady => (
            vec![-0.12, 0.04, 8e-4, -5e-4, -0.008],
            vec![-0.11, 0.035, -6e-4, 4e-4, -0.006],
        ),
        ModelKind::Rational => (
            vec![-0.12, 0.04, 8e-4, -5e-4, -0.008, 0.05, -0.01, 0.002],
            vec![-0.11, 0.035, -6e-4, 4e-4, -0.006, 0.04, -0.012, 0.001],
        ),
        ModelKind::Fisheye => (
            vec![0.03, -0.012, 0.004, -0.001],
            vec![0.025, -0.01, 0.003, -0.0008],
        ),
    };
    rig.left.distortion = Distortion::from_coefficients(kind, &l).unwrap();
    let mut right = rig.right.unwrap();
    right.distortion = Distortion::from_coefficients(kind, &r).unwrap();
    rig.right = Some(right);
    rig
}

struct Views {
    left: Vec<Vec<Point2<f64>>>,
    right: Vec<Vec<Point2<f64>>>,
    poses: Vec<IsometryMatrix3<f64>>,
}

/// `n` board poses spread over the image (mrcal's advice: close, strongly tilted boards
/// covering the imager): distance 0.35–0.7 m, centre at a uniform pixel, tilted 30–60° about a
/// random in-plane axis; every corner at least 8 px inside both images.
fn poses(rig: &Rig, n: u32, rng: &mut ChaCha8Rng) -> Vec<IsometryMatrix3<f64>> {
    poses_with(rig, n, rng, [0.35, 0.7], [30.0, 60.0])
}

fn poses_with(
    rig: &Rig,
    n: u32,
    rng: &mut ChaCha8Rng,
    dist: [f64; 2],
    tilt_deg: [f64; 2],
) -> Vec<IsometryMatrix3<f64>> {
    let b = board();
    let right = rig.right.unwrap();
    let rfl = rig.right_from_left.unwrap();
    let centre_board = nalgebra::Point3::new(
        f64::from(b.cols - 1) * b.square_m / 2.0,
        f64::from(b.rows - 1) * b.square_m / 2.0,
        0.0,
    );
    // Inside the image, and inside the region where the lens model is invertible (beyond the
    // fold of the radial polynomial a real lens sees nothing, and unprojection finds another
    // ray).
    let inside = |cam: &CameraModel, p: &nalgebra::Point3<f64>| {
        cam.project(p).is_some_and(|uv| {
            uv.x >= 8.0
                && uv.y >= 8.0
                && uv.x <= f64::from(cam.width) - 9.0
                && uv.y <= f64::from(cam.height) - 9.0
                && cam
                    .undistort_normalized(&uv)
                    .is_ok_and(|n| (n.x - p.x / p.z).abs() + (n.y - p.y / p.z).abs() < 1e-6)
        })
    };
    let mut out = Vec::new();
    while out.len() < n as usize {
        let d = dist[0] + (dist[1] - dist[0]) * rng.random::<f64>();
        let uv = Point2::new(
            f64::from(rig.left.width) * rng.random::<f64>(),
            f64::from(rig.left.height) * rng.random::<f64>(),
        );
        // A pinhole ray is enough to place the board (the lens folds near the image corners).
        let c = &rig.left;
        let ray = Vector3::new((uv.x - c.cx_px) / c.fx_px, (uv.y - c.cy_px) / c.fy_px, 1.0);
        let centre = ray * (d / ray.z);
        let phi = std::f64::consts::TAU * rng.random::<f64>();
        let tilt = (tilt_deg[0] + (tilt_deg[1] - tilt_deg[0]) * rng.random::<f64>()).to_radians();
        let spin = 0.4 * (2.0 * rng.random::<f64>() - 1.0);
        let rot = Rotation3::new(Vector3::new(phi.cos(), phi.sin(), 0.0) * tilt)
            * Rotation3::new(Vector3::z() * spin);
        let t = centre - rot * centre_board.coords;
        let iso = IsometryMatrix3::from_parts(t.into(), rot);
        if b.corners_board_m().iter().all(|p| {
            let q = iso * p;
            inside(&rig.left, &q) && inside(&right, &rfl.transform_point(&q))
        }) {
            out.push(iso);
        }
    }
    out
}

/// `n` board views at [`poses`] (drawn from `seed`), corners projected exactly and perturbed by
/// N(0, σ²) per coordinate (noise drawn from `seed` + 1000).
fn views(rig: &Rig, n: u32, noise_px: f64, seed: u64) -> Views {
    views_at(rig, poses(rig, n, &mut seeded(seed)), noise_px, seed + 1000)
}

fn views_at(rig: &Rig, poses: Vec<IsometryMatrix3<f64>>, noise_px: f64, seed: u64) -> Views {
    let b = board();
    let right = rig.right.unwrap();
    let rfl = rig.right_from_left.unwrap();
    let mut rng = seeded(seed);
    let mut out = Views {
        left: Vec::new(),
        right: Vec::new(),
        poses: Vec::new(),
    };
    for pose in poses {
        let mut project = |cam: &CameraModel, iso: &IsometryMatrix3<f64>| -> Vec<Point2<f64>> {
            b.corners_board_m()
                .iter()
                .map(|p| {
                    let uv = cam.project(&(iso * p)).unwrap();
                    Point2::new(
                        uv.x + noise_px * normal(&mut rng),
                        uv.y + noise_px * normal(&mut rng),
                    )
                })
                .collect()
        };
        out.left.push(project(&rig.left, &pose));
        out.right.push(project(&right, &(rfl.isometry() * pose)));
        out.poses.push(pose);
    }
    out
}

fn rel(got: f64, want: f64) -> f64 {
    (got / want - 1.0).abs()
}

fn assert_intrinsics(got: &CameraModel, want: &CameraModel, tol: f64, what: &str) {
    for (name, g, w) in [
        ("fx", got.fx_px, want.fx_px),
        ("fy", got.fy_px, want.fy_px),
        ("cx", got.cx_px, want.cx_px),
        ("cy", got.cy_px, want.cy_px),
    ] {
        assert!(
            rel(g, w) < tol,
            "{what} {name}: {g} vs {w} ({:.3e} relative)",
            rel(g, w)
        );
    }
}

fn size(c: &CameraModel) -> (u32, u32) {
    (c.width, c.height)
}

#[test]
fn mono_brown_conrady_recovers_the_camera_within_0_1_percent() {
    let rig = rig(ModelKind::BrownConrady);
    let v = views(&rig, 20, 0.2, 1);
    let m = calibrate_mono(&board(), size(&rig.left), &v.left, &CalibConfig::default()).unwrap();
    println!(
        "mono BC: fx {:.3} fy {:.3} cx {:.3} cy {:.3} (σ {:.3} {:.3} {:.3} {:.3}); rms {:.4} mean {:.4}; {:?}",
        m.camera.fx_px,
        m.camera.fy_px,
        m.camera.cx_px,
        m.camera.cy_px,
        m.camera_std.fx_px,
        m.camera_std.fy_px,
        m.camera_std.cx_px,
        m.camera_std.cy_px,
        m.rms_px,
        m.mean_error_px,
        m.camera.distortion
    );
    assert_intrinsics(&m.camera, &rig.left, 1e-3, "left");
    // Euclidean RMS of 2-D N(0, 0.2²) residuals is 0.2·√2 less the fitted share.
    assert!(m.rms_px > 0.25 && m.rms_px < 0.29, "{}", m.rms_px);
    // MATLAB's mean: 0.2·√(π/2) ≈ 0.25.
    assert!(
        m.mean_error_px > 0.22 && m.mean_error_px < 0.26,
        "{}",
        m.mean_error_px
    );
    assert!(m.outliers.is_empty(), "{:?}", m.outliers);
    assert_eq!(m.per_view_rms_px.len(), 20);
    let k1 = m.camera.distortion.coefficients()[0];
    assert!((k1 - -0.12).abs() < 0.01, "k1 {k1}");
    // Pose of view 3.
    let p = m.camera_from_board[3];
    assert!((p.translation_m() - v.poses[3].translation.vector).norm() < 5e-3);
    // Projection uncertainty: small at the centre, larger at a corner of the image.
    let u = m.projection_uncertainty_px(&[Point2::new(640.0, 360.0), Point2::new(5.0, 5.0)]);
    let (c, e) = (u[0].unwrap(), u[1].unwrap());
    assert!(c > 0.0 && c < 1.0 && e > c, "centre {c} corner {e}");
}

#[test]
fn mono_rational_and_fisheye_converge_to_the_noise_floor() {
    for kind in [ModelKind::Rational, ModelKind::Fisheye] {
        let rig = rig(kind);
        let v = views(&rig, 20, 0.2, 2);
        let config = CalibConfig {
            model: kind,
            ..CalibConfig::default()
        };
        let m = calibrate_mono(&board(), size(&rig.left), &v.left, &config).unwrap();
        println!(
            "{kind:?}: fx {:.3} fy {:.3} cx {:.3} cy {:.3} rms {:.4} iterations {}",
            m.camera.fx_px, m.camera.fy_px, m.camera.cx_px, m.camera.cy_px, m.rms_px, m.iterations
        );
        assert!(m.rms_px < 0.29, "{kind:?} rms {}", m.rms_px);
        // The rational model's k4..k6 trade off against k1..k3; the intrinsics stay close.
        let tol = if kind == ModelKind::Rational {
            3e-3
        } else {
            1e-3
        };
        assert_intrinsics(&m.camera, &rig.left, tol, &format!("{kind:?}"));
    }
}

#[test]
fn fix_flags_hold_their_parameters() {
    let rig = rig(ModelKind::BrownConrady);
    let v = views(&rig, 12, 0.1, 3);
    let config = CalibConfig {
        fixes: CalibFixes {
            fy_over_fx: Some(1.2),
            zero_tangential: true,
            fix_k3: true,
            fix_principal_point: true,
            fix_intrinsics: false,
        },
        ..CalibConfig::default()
    };
    let m = calibrate_mono(&board(), size(&rig.left), &v.left, &config).unwrap();
    let c = m.camera;
    assert!((c.fy_px / c.fx_px - 1.2).abs() < 1e-12);
    assert_eq!((c.cx_px, c.cy_px), (639.5, 359.5));
    let d = c.distortion.coefficients();
    assert_eq!((d[2], d[3], d[4]), (0.0, 0.0, 0.0));
    assert_eq!(m.camera_std.cx_px, 0.0);
    assert!((m.camera_std.fy_px / m.camera_std.fx_px - 1.2).abs() < 1e-9);
    // A model that cannot fit the data shows it in the RMS.
    assert!(m.rms_px > 0.4, "{}", m.rms_px);
}

#[test]
fn corrupted_corners_are_reported_and_dropped() {
    let rig = rig(ModelKind::BrownConrady);
    let mut v = views(&rig, 15, 0.15, 40);
    let bad = [(2usize, 7usize), (5, 30), (11, 0)];
    for &(view, corner) in &bad {
        v.left[view][corner].x += 4.0;
        v.left[view][corner].y -= 3.0;
    }
    let m = calibrate_mono(&board(), size(&rig.left), &v.left, &CalibConfig::default()).unwrap();
    let found: Vec<(usize, usize)> = m.outliers.iter().map(|o| (o.view, o.corner)).collect();
    assert_eq!(found, bad.to_vec(), "{:?}", m.outliers);
    assert!(m.outliers.iter().all(|o| (o.residual_px - 5.0).abs() < 0.5));
    assert_intrinsics(&m.camera, &rig.left, 1e-3, "with outliers dropped");
    assert!(m.rms_px < 0.22, "{}", m.rms_px);
}

#[test]
fn degenerate_and_short_view_sets_are_refused() {
    let rig = rig(ModelKind::BrownConrady);
    let v = views(&rig, 6, 0.1, 5);
    let err = calibrate_mono(
        &board(),
        size(&rig.left),
        &v.left[..2],
        &CalibConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            CalibError::TooFewViews {
                found: 2,
                needed: 3
            }
        ),
        "{err}"
    );
    // All boards parallel (the same rotation, moved): Zhang's system is degenerate.
    let b = board();
    let rot = Rotation3::from_euler_angles(0.2, -0.1, 0.05);
    let parallel: Vec<Vec<Point2<f64>>> = [1.2, 1.5, 1.8, 2.1]
        .iter()
        .map(|&z| {
            let iso = IsometryMatrix3::from_parts(Vector3::new(-0.3, -0.2, z).into(), rot);
            b.corners_board_m()
                .iter()
                .map(|p| rig.left.project(&(iso * p)).unwrap())
                .collect()
        })
        .collect();
    let err = calibrate_mono(&b, size(&rig.left), &parallel, &CalibConfig::default()).unwrap_err();
    assert!(matches!(err, CalibError::Degenerate { .. }), "{err}");
    // A view with the wrong corner count names the view.
    let mut short = v.left.clone();
    short[4].pop();
    let err = calibrate_mono(&b, size(&rig.left), &short, &CalibConfig::default()).unwrap_err();
    assert!(matches!(err, CalibError::BadView { view: 4, .. }), "{err}");
}

fn stereo(rig: &Rig, v: &Views, config: &CalibConfig) -> StereoCalibration {
    calibrate_stereo(
        &board(),
        size(&rig.left),
        size(&rig.right.unwrap()),
        &v.left,
        &v.right,
        config,
    )
    .unwrap()
}

#[test]
fn stereo_recovers_cameras_and_baseline_within_0_1_percent() {
    let rig = rig(ModelKind::BrownConrady);
    let truth_b = rig.right_from_left.unwrap().translation_m().norm();
    for noise in [0.1, 0.3] {
        let v = views(&rig, 20, noise, 6);
        let s = stereo(&rig, &v, &CalibConfig::default());
        println!(
            "stereo σ {noise}: rms {:.4} (left {:.4} right {:.4}, MATLAB mean {:.4}), baseline {:.6} ± {:.2e} (truth {truth_b:.6}), epipolar {:?}, fx {:.3}/{:.3}, {} iterations",
            s.rms_px,
            s.left_rms_px,
            s.right_rms_px,
            s.mean_error_px,
            s.baseline_m,
            s.baseline_std_m,
            s.epipolar_rms_px,
            s.left.fx_px,
            s.right.fx_px,
            s.iterations
        );
        assert_intrinsics(&s.left, &rig.left, 1e-3, "left");
        assert_intrinsics(&s.right, &rig.right.unwrap(), 1e-3, "right");
        assert!(
            rel(s.baseline_m, truth_b) < 1e-3,
            "baseline {}",
            s.baseline_m
        );
        let rot_err = (s.right_from_left.rotation().inverse()
            * rig.right_from_left.unwrap().rotation())
        .angle();
        assert!(rot_err < 1e-3, "rotation error {rot_err} rad");
        // Rows agree after rectification to about the noise (√2·σ for the difference of two rows).
        let epi = s.epipolar_rms_px.unwrap();
        // (Rectified pixels are zoomed by alpha 0's crop, so allow 2σ rather than √2σ.)
        assert!(epi < 2.0 * noise, "epipolar {epi}");
        assert!(s.mean_error_px < s.rms_px);
        assert!(
            (s.rms_px / (noise * std::f64::consts::SQRT_2) - 1.0).abs() < 0.1,
            "{}",
            s.rms_px
        );
        let q = s.rig(&[]).quality;
        for key in [
            "rms_px",
            "views_used",
            "per_view",
            "outliers",
            "stds",
            "epipolar_rms_px",
            "mean_reprojection_error_px",
            "left_rms_px",
            "right_rms_px",
            "baseline_std_m",
        ] {
            assert!(q.entries.contains_key(key), "{key}");
        }
        // OpenCV's recipe holds the mono intrinsics; the joint solve can only do better.
        let fixed = stereo(
            &rig,
            &v,
            &CalibConfig {
                fixes: CalibFixes {
                    fix_intrinsics: true,
                    ..CalibFixes::default()
                },
                ..CalibConfig::default()
            },
        );
        assert!(
            fixed.rms_px >= s.rms_px - 1e-9,
            "{} < {}",
            fixed.rms_px,
            s.rms_px
        );
        assert!(
            rel(fixed.baseline_m, truth_b) < 2e-3,
            "fixed baseline {}",
            fixed.baseline_m
        );
        assert_eq!(fixed.left_std.fx_px, 0.0);
    }
}

#[test]
fn reported_standard_deviations_match_the_actual_errors() {
    // 30 seeds of corner noise on the same 20 poses: z = (estimate − truth)/σ must have RMS ≈ 1.
    let rig = rig(ModelKind::BrownConrady);
    let right = rig.right.unwrap();
    let truth_b = rig.right_from_left.unwrap().translation_m().norm();
    let names = [
        "fx_l", "fy_l", "cx_l", "cy_l", "fx_r", "fy_r", "cx_r", "cy_r", "baseline",
    ];
    let mut z2 = vec![0.0; names.len()];
    let seeds = 30;
    for seed in 0..seeds {
        let v = views(&rig, 20, 0.2, 100 + seed);
        let s = stereo(&rig, &v, &CalibConfig::default());
        let z = [
            (s.left.fx_px - rig.left.fx_px) / s.left_std.fx_px,
            (s.left.fy_px - rig.left.fy_px) / s.left_std.fy_px,
            (s.left.cx_px - rig.left.cx_px) / s.left_std.cx_px,
            (s.left.cy_px - rig.left.cy_px) / s.left_std.cy_px,
            (s.right.fx_px - right.fx_px) / s.right_std.fx_px,
            (s.right.fy_px - right.fy_px) / s.right_std.fy_px,
            (s.right.cx_px - right.cx_px) / s.right_std.cx_px,
            (s.right.cy_px - right.cy_px) / s.right_std.cy_px,
            (s.baseline_m - truth_b) / s.baseline_std_m,
        ];
        for (acc, zi) in z2.iter_mut().zip(z) {
            *acc += zi * zi;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let rms: Vec<f64> = z2.iter().map(|s| (s / seeds as f64).sqrt()).collect();
    println!(
        "RMS of z over {seeds} seeds: {:?}",
        names.iter().zip(&rms).collect::<Vec<_>>()
    );
    for (n, r) in names.iter().zip(&rms) {
        assert!((0.6..=1.6).contains(r), "{n}: RMS z {r}");
    }
}

#[test]
#[ignore = "timing: cargo test --release --test calib_solve -- --ignored --nocapture"]
fn speed_55_view_stereo_calibration() {
    let rig = rig(ModelKind::BrownConrady);
    let v = views(&rig, 55, 0.2, 7);
    let t0 = std::time::Instant::now();
    let m = calibrate_mono(&board(), size(&rig.left), &v.left, &CalibConfig::default()).unwrap();
    println!(
        "55-view mono: {:.3} s, {} iterations",
        t0.elapsed().as_secs_f64(),
        m.iterations
    );
    let t0 = std::time::Instant::now();
    let s = stereo(&rig, &v, &CalibConfig::default());
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "55-view stereo calibration: {dt:.3} s on {} threads ({} LM iterations, rms {:.4})",
        rayon::current_num_threads(),
        s.iterations,
        s.rms_px
    );
    assert!(dt < 2.0, "{dt} s");
}

/// Writes 20 noisy views (rounded to float32, as OpenCV takes them), the truth and our stereo
/// calibration (outlier rejection off, so both tools fit the same corners) to `$LIDARSTEREO_STEREO_CORNERS` for
/// `bench/peers/opencv_stereo_calibrate.py`.
#[test]
#[ignore = "run by bench/peers/opencv_stereo_calibrate.py"]
fn export_corners_for_opencv() {
    let Some(path) = std::env::var_os("LIDARSTEREO_STEREO_CORNERS") else {
        return;
    };
    let rig = rig(ModelKind::BrownConrady);
    let mut v = views(&rig, 20, 0.2, 11);
    // OpenCV takes float32 corners: round ours the same way so both fit identical data.
    #[allow(clippy::cast_possible_truncation)]
    for p in v.left.iter_mut().chain(v.right.iter_mut()).flatten() {
        *p = Point2::new(f64::from(p.x as f32), f64::from(p.y as f32));
    }
    let config = CalibConfig {
        outlier_k_sigma: None,
        ..CalibConfig::default()
    };
    let s = stereo(&rig, &v, &config);
    let cam = |c: &CameraModel| {
        serde_json::json!({"fx": c.fx_px, "fy": c.fy_px, "cx": c.cx_px, "cy": c.cy_px,
            "dist": c.distortion.coefficients()})
    };
    let pts = |views: &[Vec<Point2<f64>>]| -> Vec<Vec<[f64; 2]>> {
        views
            .iter()
            .map(|v| v.iter().map(|p| [p.x, p.y]).collect())
            .collect()
    };
    let rt = |t: &lidarstereo::geom::Transform<
        lidarstereo::geom::Right,
        lidarstereo::geom::Left,
    >| {
        let r = t.rotation();
        let m = r.matrix();
        serde_json::json!({
            "R": (0..3).map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "T": t.translation_m().iter().copied().collect::<Vec<_>>(),
        })
    };
    let b = board();
    let doc = serde_json::json!({
        "image_size": [rig.left.width, rig.left.height],
        "object_points": b.corners_board_m().iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
        "left": pts(&v.left),
        "right": pts(&v.right),
        "noise_px": 0.2,
        "truth": {"left": cam(&rig.left), "right": cam(&rig.right.unwrap()), "extrinsic": rt(&rig.right_from_left.unwrap())},
        "ours": {"rms_px": s.rms_px, "left": cam(&s.left), "right": cam(&s.right), "extrinsic": rt(&s.right_from_left),
                 "baseline_m": s.baseline_m, "baseline_std_m": s.baseline_std_m},
    });
    std::fs::write(path, serde_json::to_string(&doc).unwrap()).unwrap();
}
