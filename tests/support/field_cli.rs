//! `synth field` and `dataset build` runs for the CLI tests (dataset_accuracy, dataset_photometric,
//! project_cli).

use std::path::Path;

use super::bin;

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

/// One 640×360 `synth field` capture of `seed`.
pub fn synth_one_small(field: &Path, seed: u32) {
    let seed = seed.to_string();
    synth_field(
        field,
        &[
            "--captures",
            "1",
            "--seed",
            &seed,
            "--width-px",
            "640",
            "--height-px",
            "360",
        ],
    );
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
