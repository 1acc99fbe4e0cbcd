//! The stereo matcher on the synthetic 1280×720 rectified pair with 128 and 256 disparities
//! (census 9×7, 8 paths, the default filters): the whole `match_stereo` call.
//! Run: `cargo bench --bench stereo_match` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::stereo::{SgmConfig, match_stereo};

fn stereo_match(c: &mut Criterion) {
    let (left, right) = common::rectified_gray_pair();
    let px = u64::from(left.width()) * u64::from(left.height());
    let mut g = c.benchmark_group("stereo");
    g.sample_size(10);
    for max_disp_px in [128, 256] {
        let config = SgmConfig {
            max_disp_px,
            ..SgmConfig::default()
        };
        g.throughput(Throughput::Elements(px * u64::from(max_disp_px)));
        g.bench_function(format!("match_1280x720_d{max_disp_px}"), |b| {
            b.iter(|| match_stereo(black_box(left), black_box(right), &config).unwrap());
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(10);
    targets = stereo_match
}
criterion_main!(benches);
