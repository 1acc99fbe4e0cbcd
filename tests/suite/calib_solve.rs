//! Mono and stereo calibration against exact truth: board poses spread over the image, exact
//! corner pixels from known cameras (with distortion), seeded Gaussian corner noise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use lidarstereo::calib::{CalibConfig, CalibError, CalibFixes, calibrate_mono};
use lidarstereo::camera::{CameraModel, ModelKind};
use nalgebra::{IsometryMatrix3, Point2, Rotation3, Vector3};

use crate::support::calib_views::*;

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
