//! `-j/--threads N` changes only the speed: every output of synth, dataset build, calib stereo,
//! cloud filter, mask sky and stereo match is byte-identical at 1 and 3 threads (3: uneven work
//! splits on a 2-core machine), provenance included (the flag is left out of the recorded command line).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;

use crate::support::{bin, workdir};

/// Runs the commands in a fresh folder with `-j threads` and returns every file written.
fn outputs(threads: &str) -> BTreeMap<String, Vec<u8>> {
    let tmp = workdir::with_samples();
    let cwd = tmp.path();
    let run = |args: &[&str]| {
        bin()
            .current_dir(cwd)
            .args(["-j", threads])
            .args(args)
            .assert()
            .success();
    };
    run(&[
        "synth",
        "field",
        "--out",
        "out/field",
        "--captures",
        "2",
        "--seed",
        "11",
        "--width-px",
        "320",
        "--height-px",
        "180",
        "--window-s",
        "0.5",
    ]);
    run(&[
        "dataset",
        "build",
        "--rig",
        "out/field/rig.json",
        "--captures",
        "out/field",
        "--out",
        "out/kitti",
        "--variant",
        "all",
        "--quiet",
    ]);
    run(&[
        "cloud",
        "filter",
        "--in",
        "samples/orchard/captures/000000/cloud.pcd",
        "--out",
        "out/tspfa.pcd",
        "--method",
        "tspfa",
    ]);
    run(&[
        "mask",
        "sky",
        "--image",
        "samples/orchard/captures/000000/left.png",
        "--out",
        "out/sky.png",
        "--thresholds-out",
        "out/thresholds.png",
    ]);
    run(&[
        "stereo",
        "match",
        "--rig",
        "out/field/rig.json",
        "--left",
        "out/field/captures/000000/left.png",
        "--right",
        "out/field/captures/000000/right.png",
        "--out",
        "out/sgm.pfm",
        "--out-right",
        "out/sgm_right.png",
        "--confidence",
        "out/sgm_confidence.png",
        "--max-disp-px",
        "64",
    ]);
    std::fs::create_dir_all(cwd.join("out/stereo")).unwrap();
    run(&[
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
    ]);
    workdir::files_under(&cwd.join("out"))
}

#[cfg(unix)]
#[test]
fn outputs_are_identical_at_any_thread_count() {
    let one = outputs("1");
    let three = outputs("3");
    assert!(one.len() > 30, "{} files", one.len());
    assert_eq!(
        one.keys().collect::<Vec<_>>(),
        three.keys().collect::<Vec<_>>()
    );
    let differ: Vec<&String> = one
        .iter()
        .filter(|(k, v)| three.get(*k) != Some(v))
        .map(|(k, _)| k)
        .collect();
    assert!(
        differ.is_empty(),
        "differ between -j 1 and -j 3: {differ:?}"
    );
}

#[test]
fn a_zero_thread_count_is_refused() {
    bin()
        .args(["-j", "0", "inspect", "calib/zed2i-mid70.json"])
        .assert()
        .code(2);
}
