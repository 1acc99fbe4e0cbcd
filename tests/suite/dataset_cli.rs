//! `dataset build` / `dataset merge` from the command line: refusal without --force, resume,
//! bad captures (skipped and named, fatal with --strict), split counts, and shards merged into
//! exactly the unsharded build.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_owned()
}

/// Two small synth captures, rendered once per test binary.
fn field() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        bin()
            .args([
                "synth",
                "field",
                "--out",
                &s(&tmp.path().join("f")),
                "--captures",
                "2",
            ])
            .args([
                "--width-px",
                "320",
                "--height-px",
                "180",
                "--window-s",
                "0.3",
            ])
            .assert()
            .success();
        tmp
    })
    .path()
    .join("f")
    .leak()
}

/// `n` captures made of copies of the two synth ones, in `dir/captures`.
fn captures(dir: &Path, n: usize) -> PathBuf {
    let root = dir.join("captures");
    for k in 0..n {
        let src = field().join("captures").join(format!("{:06}", k % 2));
        let dst = root.join(format!("cap{k:02}"));
        std::fs::create_dir_all(&dst).unwrap();
        for f in ["left.png", "right.png", "cloud.pcd"] {
            std::fs::copy(src.join(f), dst.join(f)).unwrap();
        }
    }
    root
}

fn build(caps: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    bin()
        .args(["dataset", "build", "--rig", &s(&field().join("rig.json"))])
        .args(["--captures", &s(caps), "--out", &s(out)])
        .args(extra)
        .assert()
}

/// `contains` checks on the captured output.
trait Has {
    fn stdout_has(self, text: &str) -> Self;
    fn stderr_has(self, text: &str) -> Self;
}

impl Has for assert_cmd::assert::Assert {
    fn stdout_has(self, text: &str) -> Self {
        let out = String::from_utf8_lossy(&self.get_output().stdout).into_owned();
        assert!(out.contains(text), "stdout lacks {text:?}: {out}");
        self
    }
    fn stderr_has(self, text: &str) -> Self {
        let err = String::from_utf8_lossy(&self.get_output().stderr).into_owned();
        assert!(err.contains(text), "stderr lacks {text:?}: {err}");
        self
    }
}

fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn split_is_seeded_7_2_1_and_resume_skips_unchanged_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = captures(tmp.path(), 10);
    let out = tmp.path().join("ds");
    build(&caps, &out, &["--variant", "nf", "--seed", "5"]).success();
    let lines = |f: &str| {
        std::fs::read_to_string(out.join(f))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(
        [lines("train.txt"), lines("val.txt"), lines("test.txt")],
        [7, 2, 1]
    );
    let first = std::fs::read_to_string(out.join("train.txt")).unwrap();
    let line = first.lines().next().unwrap();
    let cols: Vec<&str> = line.split(' ').collect();
    assert_eq!(cols.len(), 3);
    for c in &cols {
        assert!(out.join(c).is_file(), "{c}");
    }
    assert!(cols[2].starts_with("training/disp_occ_0/"));
    let before = tree(&out);
    // Unchanged: nothing is rebuilt and nothing changes.
    build(&caps, &out, &["--variant", "nf", "--seed", "5"])
        .success()
        .stdout_has("0 built now, 10 unchanged");
    assert_eq!(tree(&out), before);
    // One capture's cloud replaced: only that frame is rebuilt.
    std::fs::copy(caps.join("cap01/cloud.pcd"), caps.join("cap00/cloud.pcd")).unwrap();
    build(&caps, &out, &["--variant", "nf", "--seed", "5"])
        .success()
        .stdout_has("1 built now, 9 unchanged");
    // Other settings: refused (exit 2) without --force, then rebuilt with it.
    build(&caps, &out, &["--variant", "nf", "--seed", "6"])
        .code(2)
        .stderr_has("--force");
    build(&caps, &out, &["--variant", "nf", "--seed", "6", "--force"])
        .success()
        .stdout_has("10 built now");
    // A folder that is not a dataset is not written into.
    let other = tmp.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    build(&caps, &other, &[]).code(2);
    assert_eq!(tree(&other).len(), 1);
}

#[test]
fn bad_captures_are_named_and_skipped_or_fatal_with_strict() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = captures(tmp.path(), 4);
    std::fs::remove_file(caps.join("cap01/right.png")).unwrap();
    // An image of the wrong size (the other capture's left, cropped by re-encoding smaller).
    let small = lidarstereo::image::ImageBuf::filled(100, 50, [10u8, 20, 30]);
    lidarstereo::io::write_image(
        &caps.join("cap02/left.png"),
        &lidarstereo::image::AnyImage::Rgb8(small),
    )
    .unwrap();
    // A cloud of no-returns only.
    let empty = lidarstereo::cloud::PointCloud::from_xyz(vec![[0.0; 3]; 10]).unwrap();
    lidarstereo::io::write_cloud(
        &caps.join("cap03/cloud.pcd"),
        &empty,
        &lidarstereo::io::CloudWriteOptions::default(),
    )
    .unwrap();
    let out = tmp.path().join("ds");
    build(&caps, &out, &["--variant", "sf"])
        .success()
        .stderr_has("cap01")
        .stderr_has("cap02")
        .stderr_has("cap03");
    let m = manifest(&out);
    assert_eq!(m["frames"].as_array().unwrap().len(), 1);
    let skipped = m["skipped"].as_array().unwrap();
    let why: Vec<(&str, &str)> = skipped
        .iter()
        .map(|s| {
            (
                s["capture"].as_str().unwrap(),
                s["reason"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(why[0].0, "cap01");
    assert!(why[0].1.contains("right image"), "{why:?}");
    assert!(why[1].1.contains("100x50"), "{why:?}");
    assert!(why[2].1.contains("no valid points"), "{why:?}");
    // Frame numbers follow the sorted capture names, gaps included.
    assert!(out.join("training/disp_occ_0/000000_10.png").is_file());
    assert!(!out.join("training/disp_occ_0/000001_10.png").exists());
    let strict = tmp.path().join("strict");
    build(&caps, &strict, &["--variant", "sf", "--strict"])
        .code(2)
        .stderr_has("cap01");
    assert!(!strict.join("manifest.json").exists());
    assert!(
        !strict.join("training").exists(),
        "nothing written before the strict check"
    );
}

#[test]
fn shards_merge_into_the_unsharded_build_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = captures(tmp.path(), 5);
    let whole = tmp.path().join("whole");
    build(
        &caps,
        &whole,
        &["--variant", "all", "--layout", "sceneflow"],
    )
    .success();
    let mut shard_dirs = Vec::new();
    for k in [2, 1] {
        let d = tmp.path().join(format!("shard{k}"));
        build(
            &caps,
            &d,
            &[
                "--variant",
                "all",
                "--layout",
                "sceneflow",
                "--shard",
                &format!("{k}/2"),
            ],
        )
        .success();
        shard_dirs.push(d);
    }
    let merged = tmp.path().join("merged");
    bin()
        .args([
            "dataset",
            "merge",
            &s(&shard_dirs[0]),
            &s(&shard_dirs[1]),
            "--out",
            &s(&merged),
        ])
        .assert()
        .success();
    let (a, b) = (tree(&whole), tree(&merged));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(b[k] == *v, "{k} differs");
    }
    assert!(a.contains_key("ks/disparity/left/000004.pfm"));
    // One shard alone is refused.
    bin()
        .args([
            "dataset",
            "merge",
            &s(&shard_dirs[0]),
            "--out",
            &s(&tmp.path().join("m2")),
        ])
        .assert()
        .code(2)
        .stderr_has("missing");
}

#[test]
fn settings_come_from_flags_over_the_config_file_and_land_in_the_manifest() {
    let tmp = tempfile::tempdir().unwrap();
    let caps = captures(tmp.path(), 1);
    let cfg = tmp.path().join("build.toml");
    std::fs::write(
        &cfg,
        "# comments are fine\ncentre-passes = 1\nedge-k = 8\nedge-radius-px = 3\n\
         surface-fit = \"plane\"\nsky-radius-px = 9\npartition = \"range\"\n\
         photometric-check = true\nphotometric-margin-bits = 5.5\nsplit = \"1:1:0\"\n",
    )
    .unwrap();
    let out = tmp.path().join("ds");
    build(
        &caps,
        &out,
        &["--config", &s(&cfg), "--edge-k", "7", "--quiet"],
    )
    .success();
    let c = &manifest(&out)["settings"]["config"];
    assert_eq!(c["tspfa"]["centre"]["passes"], 1, "from the file");
    assert_eq!(c["tspfa"]["edge"]["k"], 7, "the flag wins");
    assert_eq!(c["tspfa"]["edge"]["passes"], 1, "the recommended preset's");
    assert_eq!(
        c["projection"]["edge_radius_mrad"], 0.0,
        "an edge radius in pixels replaces the preset's angle"
    );
    assert_eq!(c["tspfa"]["partition"], "range");
    assert_eq!(c["projection"]["edge_radius_px"], 3);
    assert_eq!(c["projection"]["surface_fit"], "plane");
    assert_eq!(c["sky"]["radius_px"], 9);
    assert_eq!(c["photometric"]["margin_bits"], 5.5);
    assert_eq!(c["photometric"]["census_radius_px"], 3);
    assert_eq!(c["split"], serde_json::json!([1, 1, 0]));
    let v = &manifest(&out)["frames"][0]["variants"][0]["projection"];
    assert!(v["photometric_px"].is_u64() && v["edge_px"].is_u64());
    // An unknown key, a bad value and a stage-3 key without the check are refused by name.
    for (text, says) in [
        ("centre-passe = 1\n", "centre-passe"),
        ("smooth-radius-px = 99\n", "smooth"),
        (
            "census-radius-px = 2\nphotometric-check = false\n",
            "photometric-check",
        ),
    ] {
        std::fs::write(&cfg, text).unwrap();
        build(&caps, &tmp.path().join("bad"), &["--config", &s(&cfg)])
            .failure()
            .stderr_has(says);
    }
}
