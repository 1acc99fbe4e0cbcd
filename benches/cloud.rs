//! Point-cloud filters on the synthetic capture's 300k-point Mid-70 rosette scan (and its first
//! 100k points): SOR with Open3D's and PCL's semantics at k = 50, α = 0.5, one pass; TSPFA
//! stage 1 with paper 001's settings (`TspfaConfig::default()`).
//! Run: `cargo bench --bench cloud` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use lidarstereo::cloud::{
    SorParams, SorSemantics, TspfaConfig, statistical_outlier_removal, tspfa_filter,
};

fn sor(c: &mut Criterion) {
    let all = common::cloud_xyz_m();
    let mut g = c.benchmark_group("cloud/sor_k50");
    g.sampling_mode(SamplingMode::Flat);
    for (name, semantics) in [("open3d", SorSemantics::Open3d), ("pcl", SorSemantics::Pcl)] {
        let params = SorParams {
            k: 50,
            std_mul: 0.5,
            passes: 1,
            semantics,
        };
        for n in [100_000usize, 300_000] {
            let xyz = &all[..n.min(all.len())];
            g.throughput(Throughput::Elements(xyz.len() as u64));
            g.bench_with_input(BenchmarkId::new(name, xyz.len()), xyz, |b, xyz| {
                b.iter(|| statistical_outlier_removal(black_box(xyz), &params).unwrap());
            });
        }
    }
    g.finish();
}

fn tspfa(c: &mut Criterion) {
    let xyz = common::cloud_xyz_m();
    let cfg = TspfaConfig::default();
    let mut g = c.benchmark_group("cloud/tspfa_stage1");
    g.sampling_mode(SamplingMode::Flat);
    g.throughput(Throughput::Elements(xyz.len() as u64));
    g.bench_with_input(BenchmarkId::new("paper", xyz.len()), xyz, |b, xyz| {
        b.iter(|| tspfa_filter(black_box(xyz), &cfg).unwrap());
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(10).measurement_time(Duration::from_secs(4));
    targets = sor, tspfa
}
criterion_main!(benches);
