//! `synth field` and `dataset build` runs for the dataset tests, shared through `#[path]` by
//! tests/dataset_accuracy.rs and tests/dataset_photometric.rs.
#![allow(dead_code)]

use std::path::Path;

use assert_cmd::Command;

/// The binary, run from the repository root.
pub fn bin() -> Command {
    let mut c = Command::cargo_bin("lidarstereo").unwrap();
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `synth field --out field` with `args` (captures, seed, size).
pub fn synth_field(field: &Path, args: &[&str]) {
    bin()
        .args(["synth", "field", "--out", s(field)])
        .args(args)
        .assert()
        .success();
}

/// `dataset build` of the `synth field` folder `field` into `out`, quietly, with `extra`.
pub fn dataset_build(field: &Path, out: &Path, extra: &[&str]) {
    bin()
        .args(["dataset", "build", "--rig", s(&field.join("rig.json"))])
        .args(["--captures", s(field), "--out", s(out), "--quiet"])
        .args(extra)
        .assert()
        .success();
}
