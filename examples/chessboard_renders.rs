//! Writes checkerboard renders (sharp, blurred with noise and uneven light, tilted 60°), their
//! truth and our detector's corners to OUT_DIR (default `target/chessboard-synth`), for
//! `bench/peers/opencv_chessboard_reference.py synth OUT_DIR` to set OpenCV beside them. The
//! renders are the chessboard_detect tests' own (tests/support/chessboard_render.rs).
//!
//! Usage: `cargo run --release --example chessboard_renders -- [OUT_DIR]`
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr,
    missing_docs
)]

#[path = "../tests/support/chessboard_render.rs"]
mod chessboard_render;
#[path = "../tests/support/rng.rs"]
mod rng;

use std::path::{Path, PathBuf};

use chessboard_render::{View, board, render, rms_error, sharp_views, view};
use lidarstereo::calib::{DetectConfig, detect_checkerboard};
use nalgebra::Point2;

fn main() -> anyhow::Result<()> {
    let out = std::env::args_os().nth(1).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("target/chessboard-synth"),
        PathBuf::from,
    );
    std::fs::create_dir_all(&out).unwrap();
    let b = board(9, 6);
    let mut entries = serde_json::Map::new();
    let mut views: Vec<(String, View)> = Vec::new();
    for (k, v) in sharp_views(&b).into_iter().enumerate() {
        views.push((format!("sharp{k}"), v.clone()));
        let mut n = v;
        n.blur_px = 1.5;
        n.noise = 2.0;
        n.light_gradient = true;
        n.seed = k as u64 + 10;
        views.push((format!("blur{k}"), n));
    }
    views.push((
        "tilt60".into(),
        view(b.clone(), 10.0, 0.0, 60.0, [0.0, 0.0, 0.55]),
    ));
    for (name, v) in views {
        let (img, truth) = render(&v);
        let file = format!("{name}.png");
        lidarstereo::io::write_image(
            &out.join(&file),
            &lidarstereo::image::AnyImage::Gray8(img.clone()),
        )
        .unwrap();
        let d = detect_checkerboard(&img, &b, &DetectConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let pts = |p: &[Point2<f64>]| p.iter().map(|q| vec![q.x, q.y]).collect::<Vec<_>>();
        entries.insert(
            file,
            serde_json::json!({ "truth": pts(&truth), "ours": pts(&d.corners_px), "rms_ours_px": rms_error(&d, &truth) }),
        );
    }
    std::fs::write(
        out.join("truth.json"),
        serde_json::to_string_pretty(
            &serde_json::json!({ "cols": 9, "rows": 6, "images": entries }),
        )
        .unwrap(),
    )
    .unwrap();
    eprintln!("wrote {}", out.display());
    Ok(())
}
