//! Evaluation: stereo metrics (EPE, RMSE, bad-x, D1) of a 1280×720 prediction against the
//! synthetic capture's disparity truth, and detection mAP (COCO, VOC all-point @0.5,
//! Ultralytics) on 200 images × 15 GT boxes (3000) with ~4000 seeded detections.
//! Run: `cargo bench --bench eval` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::eval::{
    BoxXywh, DetBox, DetectionSet, GtBox, StereoEvalConfig, StereoFrame, VocMetric, evaluate_coco,
    evaluate_stereo_frame, evaluate_ultralytics, evaluate_voc,
};
use lidarstereo::synth::hash::{hash_keys, normal_f64, unit_f64};

fn stereo(c: &mut Criterion) {
    let gt = &common::capture().disparity.disparity_px;
    // Prediction: truth + N(0, 1 px) noise, 2 % gross errors of +10 px, 5 % missing.
    let mut i = 0u64;
    let pred = gt.map(|d| {
        i += 1;
        let u = unit_f64(hash_keys(7, &[i, 0]));
        if u < 0.05 {
            f32::NAN
        } else if u < 0.07 {
            d + 10.0
        } else {
            d + normal_f64(hash_keys(7, &[i, 1])) as f32
        }
    });
    let frame = StereoFrame {
        pred: &pred,
        gt,
        mask: None,
    };
    let cfg = StereoEvalConfig::default();
    let mut g = c.benchmark_group("eval");
    g.throughput(Throughput::Elements(
        u64::from(gt.width()) * u64::from(gt.height()),
    ));
    g.bench_function("stereo_metrics_1280x720", |b| {
        b.iter(|| evaluate_stereo_frame(black_box(frame), &cfg).unwrap());
    });
    // The devkit fill (interpolateBackground over the 5 % missing pixels) on top.
    let fill = StereoEvalConfig {
        kitti_fill: true,
        ..StereoEvalConfig::default()
    };
    g.bench_function("stereo_metrics_kitti_fill_1280x720", |b| {
        b.iter(|| evaluate_stereo_frame(black_box(frame), &fill).unwrap());
    });
    g.finish();
}

/// 200 images, 3 classes, 15 GT boxes each; every GT found with probability 0.85 with a
/// jittered box, plus 5 false positives per image.
fn detection_set() -> DetectionSet {
    let mut set = DetectionSet {
        num_images: 200,
        num_classes: 3,
        ..DetectionSet::default()
    };
    let u = |keys: &[u64]| unit_f64(hash_keys(11, keys));
    for img in 0..200u64 {
        for j in 0..15u64 {
            let (w, h) = (20.0 + 80.0 * u(&[img, j, 0]), 20.0 + 80.0 * u(&[img, j, 1]));
            let bbox = BoxXywh::new(1180.0 * u(&[img, j, 2]), 620.0 * u(&[img, j, 3]), w, h);
            let class = (hash_keys(11, &[img, j, 4]) % 3) as usize;
            set.gt.push(GtBox {
                image: img as usize,
                class,
                bbox,
                area: None,
                iscrowd: false,
                difficult: false,
            });
            if u(&[img, j, 5]) < 0.85 {
                let jit = |a: u64| 0.08 * normal_f64(hash_keys(11, &[img, j, a]));
                set.dets.push(DetBox {
                    image: img as usize,
                    class,
                    bbox: BoxXywh::new(
                        bbox.x + w * jit(6),
                        bbox.y + h * jit(7),
                        w * (1.0 + jit(8)).abs(),
                        h * (1.0 + jit(9)).abs(),
                    ),
                    score: 0.3 + 0.7 * u(&[img, j, 10]),
                });
            }
        }
        for j in 0..5u64 {
            let k = 100 + j;
            set.dets.push(DetBox {
                image: img as usize,
                class: (hash_keys(11, &[img, k, 4]) % 3) as usize,
                bbox: BoxXywh::new(
                    1180.0 * u(&[img, k, 2]),
                    620.0 * u(&[img, k, 3]),
                    50.0,
                    50.0,
                ),
                score: 0.6 * u(&[img, k, 10]),
            });
        }
    }
    set
}

fn detection(c: &mut Criterion) {
    let set = detection_set();
    let mut g = c.benchmark_group("eval/detection");
    g.throughput(Throughput::Elements((set.gt.len() + set.dets.len()) as u64));
    g.bench_function("coco_map", |b| {
        b.iter(|| evaluate_coco(black_box(&set)).unwrap())
    });
    g.bench_function("voc_allpoint_iou50", |b| {
        b.iter(|| evaluate_voc(black_box(&set), VocMetric::AllPoint, 0.5).unwrap());
    });
    g.bench_function("ultralytics_map", |b| {
        b.iter(|| evaluate_ultralytics(black_box(&set)).unwrap());
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(20);
    targets = stereo, detection
}
criterion_main!(benches);
