//! Speed of the whole ks pipeline on one 1280×720 capture with a 300k-point cloud (goal
//! ≤ 0.5 s on 2 cores). Ignored by default; run it with
//! `RAYON_NUM_THREADS=2 cargo test --release --test dataset_speed -- --ignored --nocapture`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use std::time::Instant;

use lidarstereo::cloud::{TspfaConfig, tspfa_filter};
use lidarstereo::dataset::{BuildConfig, BuildRequest, build};
use lidarstereo::image::{LumaWeights, SkyMaskParams, gray8, sky_mask};
use lidarstereo::io;
use lidarstereo::project::{
    PairRectifier, ProjectionConfig, RectifiedGeometry, Side, apply_sky_mask, project_disparity,
};

#[test]
#[ignore = "timing: run by hand with --ignored --nocapture"]
fn one_1280x720_capture_through_ks() {
    let tmp = tempfile::tempdir().unwrap();
    let field = tmp.path().join("f");
    bin()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "synth",
            "field",
            "--out",
            field.to_str().unwrap(),
            "--captures",
            "1",
        ])
        .assert()
        .success();
    let rig = io::read_rig(&field.join("rig.json")).unwrap();
    let cap = field.join("captures/000000");
    let left = io::read_image(&cap.join("left.png")).unwrap();
    let (cloud, _) = io::read_cloud(&cap.join("cloud.pcd")).unwrap();
    assert_eq!(cloud.len(), 300_000);
    let rect = RectifiedGeometry::rectification_of(&rig).unwrap();
    let geometry = RectifiedGeometry::new(&rig, &rect).unwrap();
    let rectifier = PairRectifier::new(&rig, &rect).unwrap();
    let mut best = f64::INFINITY;
    let mut stages = [0.0f64; 4];
    for _ in 0..3 {
        let t0 = Instant::now();
        let kept = tspfa_filter(cloud.xyz_m(), &TspfaConfig::default()).unwrap();
        let pts: Vec<[f32; 3]> = cloud
            .xyz_m()
            .iter()
            .zip(&kept.keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        let t1 = Instant::now();
        let mut d = project_disparity(&pts, &geometry, &ProjectionConfig::default()).unwrap();
        let t2 = Instant::now();
        let l = rectifier.rectify(&left, Side::Left).unwrap();
        let mask = sky_mask(
            &gray8(&l, &LumaWeights::default()),
            &SkyMaskParams::default(),
        );
        apply_sky_mask(&mut d, &mask.sky).unwrap();
        let t3 = Instant::now();
        let total = (t3 - t0).as_secs_f64();
        if total < best {
            best = total;
            stages = [
                (t1 - t0).as_secs_f64(),
                (t2 - t1).as_secs_f64(),
                (t3 - t2).as_secs_f64(),
                total,
            ];
        }
    }
    // Rectification alone: both images of the pair, maps built once above.
    let right = lidarstereo::io::read_image(&cap.join("right.png")).unwrap();
    let mut rect_best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let _pair = rectifier.rectify_pair(&left, &right).unwrap();
        rect_best = rect_best.min(t.elapsed().as_secs_f64());
    }
    eprintln!("rectifying both 1280x720 images: {rect_best:.3} s");
    eprintln!(
        "ks pipeline, {} threads: stage 1 {:.3} s, projection {:.3} s, rectify + sky mask {:.3} s, total {:.3} s",
        rayon::current_num_threads(),
        stages[0],
        stages[1],
        stages[2],
        stages[3]
    );
    let out = tmp.path().join("ds");
    let config = BuildConfig::default();
    let t = Instant::now();
    build(
        &BuildRequest {
            rig: &rig,
            rig_path: &field.join("rig.json"),
            captures: &field,
            out: &out,
            config: &config,
            shard: None,
            force: false,
            strict: true,
            command_line: vec![],
        },
        &|_, _| {},
    )
    .unwrap();
    eprintln!(
        "dataset build of that frame (reading, rectifying both images, PNG encoding, writing): {:.3} s",
        t.elapsed().as_secs_f64()
    );
}
