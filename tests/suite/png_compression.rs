//! `--png-compression`: every level writes the same pixels (only the deflate stream changes),
//! on a `synth field` capture's PNG files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use crate::support::bin;

fn pngs(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = walk(dir)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    out.sort();
    out
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn every_level_writes_the_same_pixels() {
    let tmp = tempfile::tempdir().unwrap();
    let mut sizes = Vec::new();
    let mut images = Vec::new();
    for level in ["fast", "default", "best"] {
        let out = tmp.path().join(level);
        bin()
            .args(["synth", "field", "--out", out.to_str().unwrap()])
            .args(["--captures", "1", "--width-px", "320", "--height-px", "180"])
            .args([
                "--window-s",
                "0.05",
                "--seed",
                "3",
                "--png-compression",
                level,
            ])
            .assert()
            .success();
        let files = pngs(&out);
        assert!(files.len() >= 3, "{files:?}");
        let names: Vec<PathBuf> = files
            .iter()
            .map(|p| p.strip_prefix(&out).unwrap().to_path_buf())
            .collect();
        let pixels: Vec<_> = files
            .iter()
            .map(|p| lidarstereo::io::read_image(p).unwrap())
            .collect();
        sizes.push(
            files
                .iter()
                .map(|p| p.metadata().unwrap().len())
                .sum::<u64>(),
        );
        images.push((names, pixels));
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
    // The levels are not all the same setting: best is the smallest.
    assert!(sizes[2] <= sizes[1] && sizes[1] < sizes[0], "{sizes:?}");
}
