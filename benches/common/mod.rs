//! Seeded inputs shared by the benches, made in-process: the paper's rig (ZED 2i + Mid-70,
//! 1280×720) and one synthetic orchard capture rendered with the `synth` defaults (seed 0):
//! raw RGB pair, disparity truth and a 300k-point rosette scan. Rendering takes ~1.5 s once per
//! bench binary.
#![allow(dead_code, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use criterion::Criterion;

use lidarstereo::camera::Side;
use lidarstereo::camera::{Rectification, Rig};
use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8};
use lidarstereo::project::{PairRectifier, RectifiedGeometry};
use lidarstereo::synth::rig_size::rig_for_render;
use lidarstereo::synth::{FieldCapture, FieldOptions, build_orchard, render_field_capture};

/// A path inside the repository.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The rig the synthetic captures are rendered with (with its rectification).
pub fn rig() -> &'static Rig {
    static RIG: OnceLock<Rig> = OnceLock::new();
    RIG.get_or_init(|| {
        let rig = lidarstereo::io::read_rig(&repo("calib/zed2i-mid70.json")).expect("rig");
        rig_for_render(&rig, None).expect("render rig")
    })
}

/// The rig's rectification.
pub fn rectification() -> Rectification {
    RectifiedGeometry::rectification_of(rig()).expect("rectification")
}

/// Capture 0 of a one-capture synthetic orchard (seed 0, default effects).
pub fn capture() -> &'static FieldCapture {
    static CAP: OnceLock<FieldCapture> = OnceLock::new();
    CAP.get_or_init(|| {
        let opts = FieldOptions::default();
        let orchard = build_orchard(&opts.scene, opts.seed, 1, opts.effects.wind).expect("orchard");
        render_field_capture(&orchard, rig(), &opts, 0).expect("capture")
    })
}

/// The capture's raw left and right images.
pub fn raw_pair() -> (AnyImage, AnyImage) {
    let c = capture();
    (
        AnyImage::Rgb8(c.left.clone()),
        AnyImage::Rgb8(c.right.clone()),
    )
}

/// The capture's rectified pair as 8-bit gray.
pub fn rectified_gray_pair() -> &'static (ImageBuf<u8>, ImageBuf<u8>) {
    static PAIR: OnceLock<(ImageBuf<u8>, ImageBuf<u8>)> = OnceLock::new();
    PAIR.get_or_init(|| {
        let rectifier = PairRectifier::new(rig(), &rectification()).expect("rectifier");
        let (l, r) = raw_pair();
        let w = LumaWeights::default();
        let l = rectifier.rectify(&l, Side::Left).expect("rectify left");
        let r = rectifier.rectify(&r, Side::Right).expect("rectify right");
        (gray8(&l, &w), gray8(&r, &w))
    })
}

/// The capture's LiDAR points (LiDAR frame, metres; no-returns included as zeros).
pub fn cloud_xyz_m() -> &'static [[f32; 3]] {
    capture().cloud.xyz_m()
}

/// The criterion settings of every bench: `samples` samples, 0.5 s warm-up, 3 s measurement
/// (small on purpose: the whole `cargo bench` runs in a few minutes on 2 cores).
pub fn criterion(samples: usize) -> Criterion {
    Criterion::default()
        .sample_size(samples)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}
