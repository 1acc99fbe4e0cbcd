//! Size and time of PNG writing at each `--png-compression` level: `png_compression PNG...`
//! reads the files (e.g. a `synth field` capture's images), writes each back at every level
//! (best of 3) and prints one line per level: total bytes and milliseconds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use std::path::Path;
use std::time::Instant;

use lidarstereo::io::{PngCompression, read_image, set_png_compression, write_image};

fn main() {
    let images: Vec<_> = std::env::args()
        .skip(1)
        .map(|p| read_image(Path::new(&p)).unwrap())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    for level in [
        PngCompression::Fast,
        PngCompression::Default,
        PngCompression::Best,
    ] {
        set_png_compression(level);
        let mut best = f64::INFINITY;
        let mut bytes = 0;
        for _ in 0..3 {
            bytes = 0;
            let t = Instant::now();
            for (i, img) in images.iter().enumerate() {
                let p = dir.path().join(format!("{i}.png"));
                write_image(&p, img).unwrap();
                bytes += std::fs::metadata(&p).unwrap().len();
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "{level:?}: {} files, {bytes} bytes, {:.1} ms",
            images.len(),
            best * 1e3
        );
    }
}
