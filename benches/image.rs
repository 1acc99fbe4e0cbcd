//! Image kernels on the synthetic 1280×720 capture: local Otsu (r = 15) and the whole sky mask
//! on the rectified left gray image, bilinear rectification of the raw RGB pair (maps built
//! once, as the pipeline does) and the building of those maps.
//! Run: `cargo bench --bench image` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::image::{SkyMaskParams, local_otsu, sky_mask};
use lidarstereo::project::PairRectifier;

fn otsu_and_sky(c: &mut Criterion) {
    let (gray, _) = common::rectified_gray_pair();
    let px = u64::from(gray.width()) * u64::from(gray.height());
    let mut g = c.benchmark_group("image");
    g.sample_size(10);
    g.throughput(Throughput::Elements(px));
    g.bench_function("local_otsu_r15_1280x720", |b| {
        b.iter(|| local_otsu(black_box(gray), 15));
    });
    let params = SkyMaskParams::default();
    g.bench_function("sky_mask_1280x720", |b| {
        b.iter(|| sky_mask(black_box(gray), &params));
    });
    g.finish();
}

fn rectify(c: &mut Criterion) {
    let rig = common::rig();
    let rect = common::rectification();
    let (left, right) = common::raw_pair();
    let rectifier = PairRectifier::new(rig, &rect).unwrap();
    let px = u64::from(left.width()) * u64::from(left.height());
    let mut g = c.benchmark_group("image/rectify");
    g.throughput(Throughput::Elements(2 * px));
    g.bench_function("remap_bilinear_rgb8_pair_1280x720", |b| {
        b.iter(|| {
            rectifier
                .rectify_pair(black_box(&left), black_box(&right))
                .unwrap()
        });
    });
    g.bench_function("maps_pair_1280x720", |b| {
        b.iter(|| PairRectifier::new(black_box(rig), &rect).unwrap());
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(20);
    targets = otsu_and_sky, rectify
}
criterion_main!(benches);
