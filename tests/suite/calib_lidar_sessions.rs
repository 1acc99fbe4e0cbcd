//! LiDAR–camera calibration on whole synthetic sessions as they are recorded in the field: a
//! 1920 × 1208 fisheye camera, a 7 × 5-corner board of 0.1 m squares on a 0.85 × 0.61 m backing
//! held by a person in a furnished room, rolled up to ±180°, 2–6 m away, 30–40 poses, full
//! clouds with no hand-cut region, a random true extrinsic; the LiDAR a VLP-16 (with and
//! without its ring field), an Ouster OS1-64 or a Livox Mid-70. The camera side takes the exact
//! corners plus 0.1 px noise (the detector is tested on renders elsewhere). Broken sessions —
//! a wrong board size, clouds shuffled between poses — must fail, naming the cause.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)]

use std::path::Path;

use lidarstereo::calib::{
    BoardSpec, DropReason, ExtrinsicOptions, LidarCalibError, LidarCalibInput, LidarCalibration,
    LidarGate, calibrate_lidar, check_gates,
};
use lidarstereo::camera::Rig;
use lidarstereo::cloud::PointCloud;
use lidarstereo::geom::Transform;
use lidarstereo::io;
use lidarstereo::synth::board_holder::Holder;
use lidarstereo::synth::calib_session::{SessionSpec, render_session};
use lidarstereo::synth::hash::{hash_keys, normal_f64, unit_f64};
use lidarstereo::synth::ring_presets::LidarModel;
use nalgebra::{Point2, Rotation3, Vector3};

fn board() -> BoardSpec {
    io::read_board(Path::new("calib/boards/checker-7x5-100mm.json")).unwrap()
}

/// The fisheye rig with the LiDAR turned by up to 3° about each axis and moved by up to 10 cm.
fn rig(seed: u64) -> Rig {
    let mut rig = io::read_rig(Path::new("calib/fisheye1920-vlp16.json")).unwrap();
    let u = |i: u64| 2.0 * unit_f64(hash_keys(seed, &[0xE7, i])) - 1.0;
    let nominal = rig.left_from_lidar.unwrap();
    rig.left_from_lidar = Some(Transform::new(
        Rotation3::new(Vector3::new(u(0), u(1), u(2)) * 3f64.to_radians()) * nominal.rotation(),
        nominal.translation_m() + Vector3::new(u(3), u(4), u(5)) * 0.1,
    ));
    rig
}

struct Session {
    rig: Rig,
    inputs: Vec<LidarCalibInput>,
}

fn session(model: LidarModel, holder: Holder, views: u32, seed: u64) -> Session {
    let rig = rig(seed);
    let mut spec = SessionSpec::new(rig.clone(), board());
    spec.lidar = model;
    spec.holder = holder;
    spec.views = views;
    spec.seed = seed;
    let poses = render_session(&spec).unwrap();
    let inputs = poses
        .into_iter()
        .map(|p| {
            let k = u64::from(p.index);
            let corners = p
                .corners_left_px
                .iter()
                .enumerate()
                .map(|(i, uv)| {
                    let n = |a: u64| 0.1 * normal_f64(hash_keys(seed, &[0xC0, k, i as u64, a]));
                    Point2::new(uv.x + n(0), uv.y + n(1))
                })
                .collect();
            LidarCalibInput {
                name: format!("{k:06}"),
                corners_px: Ok(corners),
                cloud: p.cloud,
            }
        })
        .collect();
    Session { rig, inputs }
}

fn calibrate(s: &Session) -> Result<LidarCalibration, LidarCalibError> {
    calibrate_lidar(
        &s.rig.left,
        &board(),
        &s.inputs,
        None,
        &ExtrinsicOptions::default(),
    )
}

/// Rotation (deg) and translation (mm) errors against the truth.
fn errors(s: &Session, cal: &LidarCalibration) -> (f64, f64) {
    let est = cal.solution.left_from_lidar;
    let truth = s.rig.left_from_lidar.unwrap();
    let d = (est.inverse() * truth).rotation();
    let angle = ((d.matrix().trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    (
        angle.to_degrees(),
        (est.translation_m() - truth.translation_m()).norm() * 1e3,
    )
}

fn check_session(label: &str, s: &Session) {
    let cal = calibrate(s).unwrap();
    let (er, et) = errors(s, &cal);
    let q = &cal.solution.quality;
    let not_found: Vec<_> = q
        .dropped
        .iter()
        .filter(|d| d.reason == DropReason::BoardNotFound)
        .collect();
    eprintln!(
        "{label}: rot {er:.4} deg, trans {et:.2} mm, std {:.4} deg {:.2} mm, plane {:.1} mm, used {}/{}, dropped {:?}, notes {:?}",
        q.rotation_std_total_deg,
        q.translation_std_total_mm,
        q.point_to_plane_rms_mm,
        q.views_used,
        s.inputs.len(),
        q.dropped
            .iter()
            .map(|d| (&d.name, d.reason, &d.message))
            .collect::<Vec<_>>(),
        q.notes
    );
    assert!(er <= 0.2, "{label}: rotation error {er} deg");
    assert!(et <= 10.0, "{label}: translation error {et} mm");
    assert!(
        not_found.is_empty(),
        "{label}: boards not found {not_found:?}"
    );
    let failures = check_gates(
        q,
        &cal.solution.left_from_lidar,
        s.inputs.len(),
        &LidarGate::default(),
    );
    assert!(failures.is_empty(), "{label}: {failures:?}");
}

#[test]
fn vlp16_with_a_person_holding_the_board() {
    check_session("vlp16", &session(LidarModel::Vlp16, Holder::Person, 40, 3));
}

#[test]
fn vlp16_without_a_ring_field_recovers_the_rings() {
    let mut s = session(LidarModel::Vlp16, Holder::Person, 30, 4);
    for input in &mut s.inputs {
        input.cloud = PointCloud::from_xyz(input.cloud.xyz_m().to_vec()).unwrap();
    }
    check_session("vlp16-no-ring", &s);
    let cal = calibrate(&s).unwrap();
    assert!(
        cal.solution
            .quality
            .notes
            .iter()
            .any(|n| n.contains("rings recovered")),
        "{:?}",
        cal.solution.quality.notes
    );
}

#[test]
fn ouster64_with_a_board_on_a_stand_near_a_wall() {
    check_session(
        "os1-64",
        &session(LidarModel::Ouster64, Holder::Stand, 30, 5),
    );
}

#[test]
fn mid70_with_a_person_holding_the_board() {
    check_session("mid70", &session(LidarModel::Mid70, Holder::Person, 30, 6));
}

#[test]
fn broken_sessions_fail_naming_the_cause() {
    let s = session(LidarModel::Vlp16, Holder::Person, 24, 7);
    // The board file gives a backing a third the size of the real one.
    let mut small = board();
    small.board_width_m = Some(0.5);
    small.board_height_m = Some(0.35);
    small.square_m = 0.05;
    match calibrate_lidar(
        &s.rig.left,
        &small,
        &s.inputs,
        None,
        &ExtrinsicOptions::default(),
    ) {
        // Nothing board-sized, or board-sized clutter that agrees on nothing.
        Err(e @ LidarCalibError::BoardNotFound { .. }) => {
            assert!(e.to_string().contains("board_width_m"), "{e}");
        }
        Err(e @ LidarCalibError::NoConsensus { .. }) => {
            assert!(e.to_string().contains("backing size"), "{e}");
        }
        other => panic!("expected BoardNotFound or NoConsensus, got {other:?}"),
    }
    // Clouds shuffled between poses: no extrinsic agrees with the camera's boards.
    let mut shuffled = Session {
        rig: s.rig.clone(),
        inputs: s.inputs.clone(),
    };
    let n = shuffled.inputs.len();
    for (i, input) in shuffled.inputs.iter_mut().enumerate() {
        input.cloud = s.inputs[(i * 7 + 5) % n].cloud.clone();
    }
    match calibrate(&shuffled) {
        Err(e @ LidarCalibError::NoConsensus { .. }) => {
            assert!(e.to_string().contains("shuffled"), "{e}");
        }
        Ok(cal) => {
            let f = check_gates(
                &cal.solution.quality,
                &cal.solution.left_from_lidar,
                n,
                &LidarGate::default(),
            );
            assert!(!f.is_empty(), "shuffled clouds passed every gate");
        }
        Err(e) => panic!("expected NoConsensus or failed gates, got {e}"),
    }
}
