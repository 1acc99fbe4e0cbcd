//! LiDAR → disparity projection of the synthetic capture's 300k-point scan into the rectified
//! 1280×720 left camera with the default settings (z-buffer, occlusion test, edge and smoothing
//! stages), stage 3's census photometric check on the rectified pair, and variant ks's whole
//! per-frame pipeline (stage 1, projection, rectifying the left image, stage 2's sky mask; goal
//! ≤ 0.5 s on 2 cores), and `--densify`'s fill of the ks-filtered disparity (goal ≤ 100 ms per
//! 1280×720 frame on 2 cores; the unfiltered nearest-depth map it checks against is timed apart).
//! Run: `cargo bench --bench project` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::camera::Side;
use lidarstereo::cloud::{TspfaConfig, tspfa_filter};
use lidarstereo::image::{LumaWeights, SkyMaskParams, gray8, sky_mask};
use lidarstereo::project::{
    DensifyConfig, PairRectifier, PhotometricConfig, PhotometricPair, ProjectionConfig,
    RectifiedGeometry, apply_photometric_check, apply_sky_mask, densify, nearest_depth,
    project_disparity,
};

fn project(c: &mut Criterion) {
    let xyz = common::cloud_xyz_m();
    let geometry = RectifiedGeometry::new(common::rig(), &common::rectification()).unwrap();
    let cfg = ProjectionConfig::default();
    let mut g = c.benchmark_group("project");
    g.throughput(Throughput::Elements(xyz.len() as u64));
    g.bench_function("disparity_300k_pts_1280x720", |b| {
        b.iter(|| project_disparity(black_box(xyz), &geometry, &cfg).unwrap());
    });
    g.finish();

    let (left, right) = common::rectified_gray_pair();
    let pcfg = PhotometricConfig::default();
    let disparity = project_disparity(xyz, &geometry, &cfg).unwrap();
    let px = u64::from(left.width()) * u64::from(left.height());
    let mut g = c.benchmark_group("project/photometric");
    g.throughput(Throughput::Elements(px));
    g.bench_function("census_pair_r3_1280x720", |b| {
        b.iter(|| PhotometricPair::new(black_box(left), black_box(right), &pcfg).unwrap());
    });
    let pair = PhotometricPair::new(left, right, &pcfg).unwrap();
    g.bench_function("check_1280x720", |b| {
        b.iter_batched_ref(
            || disparity.clone(),
            |d| apply_photometric_check(d, &pair).unwrap(),
            BatchSize::LargeInput,
        );
    });
    g.finish();
}

/// One 1280×720 frame with its 300k-point scan through ks, the stages in `dataset build`'s order.
fn ks_pipeline(c: &mut Criterion) {
    let xyz = common::cloud_xyz_m();
    let rig = common::rig();
    let rect = common::rectification();
    let geometry = RectifiedGeometry::new(rig, &rect).unwrap();
    let rectifier = PairRectifier::new(rig, &rect).unwrap();
    let (left, _) = common::raw_pair();
    let mut g = c.benchmark_group("project/ks");
    g.throughput(Throughput::Elements(xyz.len() as u64));
    g.bench_function("ks_pipeline_300k_pts_1280x720", |b| {
        b.iter(|| {
            let pts = kept_points(black_box(xyz));
            let mut d = project_disparity(&pts, &geometry, &ProjectionConfig::default()).unwrap();
            let l = rectifier.rectify(&left, Side::Left).unwrap();
            let mask = sky_mask(
                &gray8(&l, &LumaWeights::default()),
                &SkyMaskParams::default(),
            );
            apply_sky_mask(&mut d, &mask.sky).unwrap();
            d
        });
    });
    g.finish();
}

/// The points stage 1 (TSPFA, defaults) keeps, as `dataset build` projects them.
fn kept_points(xyz: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let kept = tspfa_filter(xyz, &TspfaConfig::default()).unwrap();
    xyz.iter()
        .zip(&kept.keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect()
}

/// `--densify` on one frame as `dataset build` runs it: the stage-1-filtered disparity filled
/// where a triangle is one surface, checked against the unfiltered cloud's nearest depths and
/// the photometric pair.
fn densify_frame(c: &mut Criterion) {
    let xyz = common::cloud_xyz_m();
    let geometry = RectifiedGeometry::new(common::rig(), &common::rectification()).unwrap();
    let cfg = ProjectionConfig::default();
    let pts = kept_points(xyz);
    let disparity = project_disparity(&pts, &geometry, &cfg).unwrap();
    let (left, right) = common::rectified_gray_pair();
    let pair = PhotometricPair::new(left, right, &PhotometricConfig::default()).unwrap();
    let dcfg = DensifyConfig::default();
    let mut g = c.benchmark_group("project/densify");
    g.throughput(Throughput::Elements(
        u64::from(left.width()) * u64::from(left.height()),
    ));
    g.bench_function("nearest_depth_300k_pts_1280x720", |b| {
        b.iter(|| nearest_depth(black_box(xyz), &geometry, &cfg));
    });
    let all = nearest_depth(xyz, &geometry, &cfg);
    g.bench_function("fill_1280x720", |b| {
        b.iter_batched_ref(
            || disparity.clone(),
            |d| densify(d, &geometry, &dcfg, Some(&pair), Some(&all)).unwrap(),
            BatchSize::LargeInput,
        );
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(10);
    targets = project, ks_pipeline, densify_frame
}
criterion_main!(benches);
