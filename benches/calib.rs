//! Calibration: checkerboard detection on one synthetic 1280×720 calibration view (the
//! 8×5 80 mm board of `calib/boards`, rendered as `lidarstereo synth calib` renders view 0),
//! and the stereo calibration solve on 10 and 55 views of exact projected corners with seeded
//! 0.1 px Gaussian noise (zero-distortion Brown–Conrady, the paper's rig), and the LiDAR–camera
//! extrinsic (`calibrate_lidar`: board segmentation, plane and edge fits, the joint solve with
//! cross-validation) on the same 10 views with 1 s rosette scans of the board scene (2 cm
//! range noise, tailing), as tests/suite/calib_lidar.rs builds them.
//! Run: `cargo bench --bench calib` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use lidarstereo::calib::{
    BoardSpec, CalibConfig, DetectConfig, ExtrinsicOptions, LidarCalibInput, calibrate_lidar,
    calibrate_stereo, detect_checkerboard,
};
use lidarstereo::image::{AnyImage, LumaWeights, gray8};
use lidarstereo::synth::calib_scene::{CalibOptions, board_pose, calib_scene, room_from_left};
use lidarstereo::synth::hash::{hash_keys, normal_f64};
use lidarstereo::synth::lidar_effects::scan;
use lidarstereo::synth::render_camera::{Exposure, render_image};
use lidarstereo::synth::{Effects, LidarConfig};
use nalgebra::Point2;

fn board() -> BoardSpec {
    lidarstereo::io::read_board(&common::repo("calib/boards/checker-8x5-80mm.json")).unwrap()
}

fn detect(c: &mut Criterion) {
    let rig = common::rig();
    let board = board();
    let opts = CalibOptions::default();
    let left_from_board = board_pose(rig, &board, &opts, 0).unwrap();
    let room_from_left = room_from_left();
    let scene = calib_scene(&board, &(room_from_left * left_from_board), opts.seed).unwrap();
    let exposure = Exposure {
        gain: 1.0,
        noise_sigma_dn: opts.render.noise_sigma_dn as f32,
        noise_seed: 1,
        supersample: opts.render.supersample,
        blur_px: opts.render.blur_px as f32,
    };
    let rgb = render_image(&scene, &rig.left, &room_from_left, &exposure);
    let gray = gray8(&AnyImage::Rgb8(rgb), &LumaWeights::default());
    let cfg = DetectConfig::default();
    let found = detect_checkerboard(&gray, &board, &cfg).unwrap();
    assert_eq!(found.corners_px.len(), board.corner_count());
    let mut g = c.benchmark_group("calib");
    g.throughput(Throughput::Elements(
        u64::from(gray.width()) * u64::from(gray.height()),
    ));
    g.bench_function("detect_checkerboard_8x5_1280x720", |b| {
        b.iter(|| detect_checkerboard(black_box(&gray), &board, &cfg).unwrap());
    });
    g.finish();
}

fn stereo(c: &mut Criterion) {
    let rig = common::rig();
    let board = board();
    let opts = CalibOptions::default();
    let right = rig.right.as_ref().unwrap();
    let right_from_left = *rig.right_from_left.unwrap().isometry();
    let noise = |k: u32, i: usize, axis: u64| {
        0.1 * normal_f64(hash_keys(42, &[u64::from(k), i as u64, axis]))
    };
    let views = |n: u32| {
        let (mut left_px, mut right_px) = (Vec::new(), Vec::new());
        for k in 0..n {
            let left_from_board = board_pose(rig, &board, &opts, k).unwrap();
            let mut l = Vec::new();
            let mut r = Vec::new();
            for (i, p) in board.corners_board_m().iter().enumerate() {
                let pl = left_from_board * p;
                let a = rig.left.project(&pl).unwrap();
                let b = right.project(&(right_from_left * pl)).unwrap();
                l.push(Point2::new(a.x + noise(k, i, 0), a.y + noise(k, i, 1)));
                r.push(Point2::new(b.x + noise(k, i, 2), b.y + noise(k, i, 3)));
            }
            left_px.push(l);
            right_px.push(r);
        }
        (left_px, right_px)
    };
    let size_l = (rig.left.width, rig.left.height);
    let size_r = (right.width, right.height);
    let cfg = CalibConfig::default();
    let mut g = c.benchmark_group("calib");
    g.sampling_mode(SamplingMode::Flat);
    // 55 views: the size of a real calibration session, where the solve's cost shows.
    for n in [10, 55] {
        let (left_px, right_px) = views(n);
        g.throughput(Throughput::Elements(u64::from(n)));
        g.bench_function(format!("stereo_solve_{n}_views_8x5"), |b| {
            b.iter(|| {
                calibrate_stereo(
                    &board,
                    size_l,
                    size_r,
                    black_box(&left_px),
                    black_box(&right_px),
                    &cfg,
                )
                .unwrap()
            });
        });
    }
    g.finish();
}

fn lidar_extrinsic(c: &mut Criterion) {
    let rig = common::rig();
    let board = board();
    let opts = CalibOptions::default();
    let room_from_left = room_from_left();
    let scene_from_lidar = room_from_left * rig.left_from_lidar.unwrap().isometry();
    let lidar = LidarConfig {
        window_s: 1.0,
        ..LidarConfig::default()
    };
    let effects = Effects {
        noise: true,
        tailing: true,
        wind: false,
    };
    let inputs: Vec<LidarCalibInput> = (0..10u32)
        .map(|k| {
            let left_from_board = board_pose(rig, &board, &opts, k).unwrap();
            let scene =
                calib_scene(&board, &(room_from_left * left_from_board), opts.seed).unwrap();
            let cloud = scan(
                &scene,
                &scene_from_lidar,
                &lidar,
                &effects,
                hash_keys(9, &[u64::from(k)]),
            )
            .unwrap();
            let corners_px = board
                .corners_board_m()
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let uv = rig.left.project(&(left_from_board * p)).unwrap();
                    let n = |a: u64| 0.1 * normal_f64(hash_keys(9, &[u64::from(k), i as u64, a]));
                    Point2::new(uv.x + n(0), uv.y + n(1))
                })
                .collect();
            LidarCalibInput {
                name: format!("{k:06}"),
                corners_px: Ok(corners_px),
                cloud,
            }
        })
        .collect();
    let points: usize = inputs.iter().map(|i| i.cloud.len()).sum();
    let eopts = ExtrinsicOptions::default();
    let mut g = c.benchmark_group("calib");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(points as u64));
    g.bench_function("lidar_extrinsic_10_views_rosette_1s", |b| {
        b.iter(|| calibrate_lidar(&rig.left, &board, black_box(&inputs), None, &eopts).unwrap());
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(10);
    targets = detect, stereo, lidar_extrinsic
}
criterion_main!(benches);
