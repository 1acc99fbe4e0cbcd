//! LiDAR–camera extrinsic calibration on `synth calib` scenes: a random true extrinsic, 2 cm
//! range noise, the camera side from the exact corners plus 0.1 px noise (the detector on
//! renders is tested by the CLI test), a Livox-like rosette and a 16-ring LiDAR.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::calib::{
    BoardSpec, ExtrinsicOptions, LidarCalibError, LidarCalibInput, calibrate_lidar,
};
use lidarstereo::camera::Rig;
use lidarstereo::cloud::PointCloud;
use lidarstereo::geom::{Left, Lidar, Transform};
use lidarstereo::io;
use lidarstereo::synth::calib_scene::{CalibOptions, board_pose, calib_scene, room_from_left};
use lidarstereo::synth::hash::{hash_keys, normal_f64, unit_f64};
use lidarstereo::synth::lidar_effects::scan;
use lidarstereo::synth::rig_size::rig_for_render;
use lidarstereo::synth::ring_lidar::{RingLidarConfig, scan_rings};
use lidarstereo::synth::{Effects, LidarConfig};
use nalgebra::{IsometryMatrix3, Point2, Rotation3, Translation3, Vector3};

#[derive(Clone, Copy, PartialEq)]
enum Sensor {
    Rosette,
    Rings,
}

fn board() -> BoardSpec {
    io::read_board(Path::new("calib/boards/checker-8x5-80mm.json")).unwrap()
}

/// The paper's rig (1280 × 720; nothing is rendered here) with a random LiDAR pose: each rotation axis ±3°, each
/// translation ±10 cm about the nominal.
fn rig(seed: u64) -> Rig {
    let rig = io::read_rig(Path::new("calib/zed2i-mid70.json")).unwrap();
    let mut rig = rig_for_render(&rig, None).unwrap();
    let u = |i: u64| 2.0 * unit_f64(hash_keys(seed, &[0xE7, i])) - 1.0;
    let nominal = rig.left_from_lidar.unwrap();
    let delta = Rotation3::new(Vector3::new(u(0), u(1), u(2)) * 3f64.to_radians());
    rig.left_from_lidar = Some(Transform::new(
        delta * nominal.rotation(),
        nominal.translation_m() + Vector3::new(u(3), u(4), u(5)) * 0.1,
    ));
    rig
}

/// `views` poses: exact corners plus 0.1 px Gaussian noise, and the LiDAR's cloud (1 s).
fn inputs(rig: &Rig, b: &BoardSpec, views: u32, seed: u64, sensor: Sensor) -> Vec<LidarCalibInput> {
    let opts = CalibOptions {
        seed,
        ..CalibOptions::default()
    };
    let left_from_lidar = rig.left_from_lidar.unwrap();
    let room_from_left = room_from_left();
    let scene_from_lidar = room_from_left * left_from_lidar.isometry();
    (0..views)
        .map(|k| {
            let left_from_board = board_pose(rig, b, &opts, k).unwrap();
            let scene = calib_scene(b, &(room_from_left * left_from_board), seed).unwrap();
            let cloud = match sensor {
                Sensor::Rosette => scan(
                    &scene,
                    &scene_from_lidar,
                    &LidarConfig {
                        window_s: 1.0,
                        ..LidarConfig::default()
                    },
                    &Effects {
                        noise: true,
                        tailing: true,
                        wind: false,
                    },
                    hash_keys(seed, &[u64::from(k)]),
                )
                .unwrap(),
                Sensor::Rings => scan_rings(
                    &scene,
                    &scene_from_lidar,
                    &RingLidarConfig::default(),
                    true,
                    hash_keys(seed, &[u64::from(k)]),
                )
                .unwrap(),
            };
            let corners = b
                .corners_board_m()
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let uv = rig.left.project(&(left_from_board * p)).unwrap();
                    let n = |a: u64| {
                        0.1 * normal_f64(hash_keys(seed, &[0xC0, u64::from(k), i as u64, a]))
                    };
                    Point2::new(uv.x + n(0), uv.y + n(1))
                })
                .collect();
            LidarCalibInput {
                name: format!("{k:06}"),
                corners_px: Ok(corners),
                cloud,
            }
        })
        .collect()
}

fn errors(est: &Transform<Left, Lidar>, truth: &Transform<Left, Lidar>) -> (f64, f64) {
    let d = est.inverse() * *truth;
    (
        d.rotation().angle().to_degrees(),
        (est.translation_m() - truth.translation_m()).norm() * 1e3,
    )
}

fn run(seed: u64, views: u32, sensor: Sensor) -> (f64, f64, lidarstereo::calib::LidarCalibration) {
    let rig = rig(seed);
    let b = board();
    let ins = inputs(&rig, &b, views, seed, sensor);
    let cal = calibrate_lidar(&rig.left, &b, &ins, None, &ExtrinsicOptions::default()).unwrap();
    let (er, et) = errors(&cal.solution.left_from_lidar, &rig.left_from_lidar.unwrap());
    (er, et, cal)
}

#[test]
fn rosette_recovers_a_random_extrinsic_within_0_1_deg_and_5_mm() {
    let (er, et, cal) = run(11, 16, Sensor::Rosette);
    let q = &cal.solution.quality;
    eprintln!(
        "rosette: rot {er:.4} deg, trans {et:.2} mm, std {:.4} deg {:.2} mm, reproj {:.3} px, plane {:.1} mm, edge {:.1} mm, livox {:?} {:?}, cv {:?}",
        q.rotation_std_total_deg,
        q.translation_std_total_mm,
        q.board_reprojection_rms_px,
        q.point_to_plane_rms_mm,
        q.edge_rms_mm,
        q.livox_mean_abs_du_px,
        q.livox_mean_abs_dv_px,
        q.cross_validation
            .as_ref()
            .map(|c| (c.rotation_rms_deg, c.translation_rms_mm))
    );
    assert!(er <= 0.1, "rotation error {er} deg");
    assert!(et <= 5.0, "translation error {et} mm");
    assert!(q.board_reprojection_rms_px <= 0.5);
    assert_eq!(q.views_used, 16, "{:?}", q.dropped);
    // The plane residual is the range noise seen along the board normal: about 2 cm.
    assert!(
        (10.0..30.0).contains(&q.point_to_plane_rms_mm),
        "{}",
        q.point_to_plane_rms_mm
    );
    assert!(q.livox_mean_abs_du_px.unwrap() < 3.0 && q.livox_mean_abs_dv_px.unwrap() < 3.0);
    assert!(q.cross_validation.as_ref().unwrap().folds.len() == 5);
}

#[test]
fn reported_standard_deviations_agree_with_the_actual_errors() {
    let (mut zr, mut zt) = (Vec::new(), Vec::new());
    for seed in [21, 22, 23, 24] {
        let (er, et, cal) = run(seed, 12, Sensor::Rosette);
        let q = &cal.solution.quality;
        eprintln!(
            "seed {seed}: rot {er:.4}/{:.4} deg, trans {et:.2}/{:.2} mm",
            q.rotation_std_total_deg, q.translation_std_total_mm
        );
        zr.push(er / q.rotation_std_total_deg);
        zt.push(et / q.translation_std_total_mm);
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    // The total error over its predicted std has RMS 1 when the std is right; over four seeds
    // 0.35–2.5 allows sampling scatter but fails a tenfold over- or under-statement.
    assert!((0.35..2.5).contains(&rms(&zr)), "rotation z {zr:?}");
    assert!((0.35..2.5).contains(&rms(&zt)), "translation z {zt:?}");
}

#[test]
fn sixteen_ring_lidar_within_measured_bounds() {
    let (er, et, cal) = run(31, 14, Sensor::Rings);
    let q = &cal.solution.quality;
    eprintln!(
        "rings: rot {er:.4} deg, trans {et:.2} mm, std {:.4} deg {:.2} mm, edges {:?}, dropped {:?}",
        q.rotation_std_total_deg,
        q.translation_std_total_mm,
        cal.prepared
            .iter()
            .map(|p| (p.pose.observation.edge_points_m.len(), p.edge_order))
            .collect::<Vec<_>>(),
        q.dropped
    );
    assert!(
        cal.prepared
            .iter()
            .all(|p| p.edge_order == lidarstereo::calib::ScanOrder::Rings)
    );
    assert!(er <= 0.3, "rotation error {er} deg");
    assert!(et <= 15.0, "translation error {et} mm");
}

#[test]
fn millimetre_clouds_are_recognised_and_missing_boards_reported() {
    let seed = 41;
    let rig = rig(seed);
    let b = board();
    let mut ins = inputs(&rig, &b, 8, seed, Sensor::Rosette);
    // Pose 0 in millimetres.
    let mm: Vec<[f32; 3]> = ins[0]
        .cloud
        .xyz_m()
        .iter()
        .map(|p| p.map(|c| c * 1000.0))
        .collect();
    ins[0].cloud = PointCloud::from_xyz(mm).unwrap();
    // Pose 1 without its board: the points near the true board plane removed.
    let opts = CalibOptions {
        seed,
        ..CalibOptions::default()
    };
    let lidar_from_board: IsometryMatrix3<f64> =
        rig.left_from_lidar.unwrap().inverse().isometry() * board_pose(&rig, &b, &opts, 1).unwrap();
    let keep: Vec<bool> = ins[1]
        .cloud
        .xyz_m()
        .iter()
        .map(|p| {
            let q = lidar_from_board.inverse_transform_point(&nalgebra::Point3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            ));
            q.z.abs() > 0.1 || q.x.abs() > 2.0 || q.y.abs() > 2.0
        })
        .collect();
    ins[1].cloud = ins[1].cloud.select(&keep).unwrap();
    ins[2].corners_px = Err("wrong-grid-size".into());
    let cal = calibrate_lidar(&rig.left, &b, &ins, None, &ExtrinsicOptions::default()).unwrap();
    let q = &cal.solution.quality;
    assert!(
        q.notes
            .iter()
            .any(|n| n.contains("millimetres") && n.contains("000000")),
        "{:?}",
        q.notes
    );
    let reasons: Vec<(&str, &str)> = q
        .dropped
        .iter()
        .map(|d| (d.name.as_str(), d.reason.as_str()))
        .collect();
    assert!(
        reasons.contains(&("000001", "board-not-found")),
        "{reasons:?}"
    );
    assert!(reasons.contains(&("000002", "no-corners")), "{reasons:?}");
    assert_eq!(q.views_used, 6, "{:?}", q.dropped);
    let (er, et) = errors(&cal.solution.left_from_lidar, &rig.left_from_lidar.unwrap());
    assert!(er < 0.15 && et < 8.0, "{er} {et}");
    let _ = Translation3::new(0.0, 0.0, 0.0);
}

#[test]
fn near_parallel_boards_are_refused() {
    let seed = 51;
    let rig = rig(seed);
    let b = board();
    let mut ins = inputs(&rig, &b, 4, seed, Sensor::Rosette);
    // Every pose's corners replaced by a board facing the camera at a different place.
    let room_from_left = room_from_left();
    let scene_from_lidar = room_from_left * rig.left_from_lidar.unwrap().isometry();
    for (k, input) in ins.iter_mut().enumerate() {
        let x = -0.5 + 0.2 * k as f64;
        let left_from_board = IsometryMatrix3::from_parts(
            Translation3::new(x, -0.2, 2.2 + 0.2 * k as f64),
            Rotation3::new(Vector3::new(0.01 * k as f64, 0.0, 0.0)),
        );
        let scene = calib_scene(&b, &(room_from_left * left_from_board), seed).unwrap();
        input.cloud = scan(
            &scene,
            &scene_from_lidar,
            &LidarConfig {
                window_s: 0.5,
                ..LidarConfig::default()
            },
            &Effects::default(),
            k as u64,
        )
        .unwrap();
        input.corners_px = Ok(b
            .corners_board_m()
            .iter()
            .map(|p| rig.left.project(&(left_from_board * p)).unwrap())
            .collect());
    }
    match calibrate_lidar(&rig.left, &b, &ins, None, &ExtrinsicOptions::default()) {
        Err(LidarCalibError::Degenerate {
            poses, spread_deg, ..
        }) => {
            assert!(poses >= 3 && spread_deg < 2.0, "{poses} {spread_deg}");
        }
        other => panic!("expected a degenerate error, got {other:?}"),
    }
}
