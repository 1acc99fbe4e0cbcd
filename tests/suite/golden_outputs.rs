//! Byte-identity of the main commands' outputs: `synth field`, `synth calib`, `dataset build`
//! and `calib stereo` on the bundled samples, hashed file by file and compared with
//! `tests/data/golden/outputs.sha256`. A refactor that changes one byte of an output fails here.
//!
//! The commands run in a temporary folder with relative paths (the samples reached through
//! symlinks), so the provenance's command line and input paths are the same in every checkout.
//! Regenerate only on purpose: `LIDARSTEREO_BLESS=1 cargo test --release golden`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::{bin, repo, workdir};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

fn golden_file() -> PathBuf {
    repo("tests/data/golden/outputs.sha256")
}

fn run(cwd: &Path, args: &[&str]) {
    let mut c = bin();
    c.current_dir(cwd).args(args).assert().success();
}

#[cfg(unix)]
#[test]
fn golden_outputs_are_byte_identical() {
    let tmp = workdir::with_samples();
    let cwd = tmp.path();

    run(
        cwd,
        &[
            "synth",
            "field",
            "--out",
            "out/field",
            "--captures",
            "2",
            "--seed",
            "7",
            "--width-px",
            "320",
            "--height-px",
            "180",
            "--window-s",
            "0.25",
        ],
    );
    run(
        cwd,
        &[
            "synth",
            "calib",
            "--out",
            "out/calib",
            "--views",
            "3",
            "--seed",
            "7",
            "--width-px",
            "320",
            "--height-px",
            "180",
            "--window-s",
            "0.1",
        ],
    );
    run(
        cwd,
        &[
            "dataset",
            "build",
            "--rig",
            "samples/orchard/rig.json",
            "--captures",
            "samples/orchard/captures",
            "--out",
            "out/kitti",
            "--quiet",
        ],
    );
    std::fs::create_dir_all(cwd.join("out/stereo")).unwrap();
    run(
        cwd,
        &[
            "calib",
            "stereo",
            "--board",
            "calib/boards/checker-8x5-80mm.json",
            "--left",
            "samples/calib/captures/*/left.png",
            "--right",
            "samples/calib/captures/*/right.png",
            "--out",
            "out/stereo/rig.json",
            "--export-opencv",
            "out/stereo/opencv.yaml",
        ],
    );

    let hashes: BTreeMap<String, String> = workdir::files_under(&cwd.join("out"))
        .into_iter()
        .map(|(path, bytes)| {
            let hex = Sha256::digest(bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            (path, hex)
        })
        .collect();
    let text: String = hashes
        .iter()
        .map(|(path, hash)| format!("{hash}  {path}\n"))
        .collect();
    if std::env::var_os("LIDARSTEREO_BLESS").is_some() {
        std::fs::create_dir_all(golden_file().parent().unwrap()).unwrap();
        std::fs::write(golden_file(), &text).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(golden_file()).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; regenerate with LIDARSTEREO_BLESS=1",
            golden_file().display()
        )
    });
    let expected: BTreeMap<&str, &str> = golden
        .lines()
        .filter_map(|l| l.split_once("  "))
        .map(|(h, p)| (p, h))
        .collect();
    let mut diffs = Vec::new();
    for (path, hash) in &hashes {
        match expected.get(path.as_str()) {
            None => diffs.push(format!("new file {path}")),
            Some(h) if h != hash => diffs.push(format!("changed {path}")),
            Some(_) => {}
        }
    }
    for path in expected.keys() {
        if !hashes.contains_key(*path) {
            diffs.push(format!("missing {path}"));
        }
    }
    assert!(
        diffs.is_empty(),
        "outputs differ from {} ({} files):\n{}",
        golden_file().display(),
        hashes.len(),
        diffs.join("\n")
    );
}
