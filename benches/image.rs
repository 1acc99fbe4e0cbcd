//! Image kernels on the synthetic 1280×720 capture: local Otsu (r = 15) and the whole sky mask
//! on the rectified left gray image, bilinear rectification of the raw RGB pair (maps built
//! once, as the pipeline does) and the building of those maps; local Otsu also on the real
//! orchard crop of `tests/data/orchard_real` (real texture prunes the scan less).
//! Run: `cargo bench --bench image` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::image::{AnyImage, SkyMaskParams, local_otsu, sky_mask};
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
    let crop =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/orchard_real/canopy.png");
    let AnyImage::Gray8(canopy) = lidarstereo::io::read_image(&crop).unwrap() else {
        panic!("{} is not 8-bit gray", crop.display());
    };
    g.throughput(Throughput::Elements(
        u64::from(canopy.width()) * u64::from(canopy.height()),
    ));
    g.bench_function("local_otsu_r15_orchard_320x192", |b| {
        b.iter(|| local_otsu(black_box(&canopy), 15));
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
