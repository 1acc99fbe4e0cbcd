//! `dataset build --split-layout folders`, `--crop`, `--resize`: each split root holds exactly
//! its frames, byte-identical to a default build's; a crop copies the values at its offset; a
//! resize scales the disparity by the width ratio and never turns invalid into valid; bad
//! sizes exit 2.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use lidarstereo::image::{AnyImage, ImageBuf};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_owned()
}

/// Six captures (copies of two 320×180 synth ones) and a default build of them, made once.
fn fixture() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static F: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    F.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let field = tmp.path().join("f");
        bin()
            .args(["synth", "field", "--out", &s(&field), "--captures", "2"])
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
        let caps = tmp.path().join("captures");
        for k in 0..6 {
            let src = field.join("captures").join(format!("{:06}", k % 2));
            let dst = caps.join(format!("cap{k:02}"));
            std::fs::create_dir_all(&dst).unwrap();
            for f in ["left.png", "right.png", "cloud.pcd"] {
                std::fs::copy(src.join(f), dst.join(f)).unwrap();
            }
        }
        let base = tmp.path().join("base");
        build(&caps, &base, &[]).success();
        (tmp, field, caps)
    })
}

fn rig() -> PathBuf {
    fixture().1.join("rig.json")
}

fn caps() -> &'static Path {
    &fixture().2
}

fn base() -> PathBuf {
    fixture().0.path().join("base")
}

fn build(caps: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    let rig = caps.parent().unwrap().join("f").join("rig.json");
    bin()
        .args(["dataset", "build", "--rig", &s(&rig), "--quiet"])
        .args(["--captures", &s(caps), "--out", &s(out)])
        .args(extra)
        .assert()
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

/// Every file under `dir`, relative, `/`-separated.
fn files(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel);
            }
        }
    }
    out
}

/// The frame numbers of a list file (`training/image_2/000003_10.png …` → 3).
fn listed(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let left = l.split(' ').next().unwrap();
            left.rsplit('/').next().unwrap().to_owned()
        })
        .collect()
}

fn gray16(p: &Path) -> ImageBuf<u16> {
    match lidarstereo::io::read_image(p).unwrap() {
        AnyImage::Gray16(b) => b,
        other => panic!("{}: not 16-bit gray: {other:?}", p.display()),
    }
}

#[test]
fn folders_hold_exactly_their_split_with_the_default_builds_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("folders");
    build(caps(), &out, &["--split-layout", "folders"]).success();
    let (b, f) = (manifest(&base()), manifest(&out));
    assert_eq!(b["split"], f["split"]);
    assert_eq!(f["settings"]["config"]["split_layout"], "folders");
    assert!(!out.join("training").exists(), "the one tree is gone");
    let all = files(&out);
    let mut seen = 0;
    for split in ["train", "val", "test"] {
        // The default build's list says which frames; the split root holds exactly those.
        let want: BTreeSet<String> = listed(&base().join(format!("{split}.txt")))
            .into_iter()
            .collect();
        for dir in ["image_2", "image_3", "disp_occ_0", "disp_noc_0"] {
            let got: BTreeSet<String> = all
                .iter()
                .filter_map(|p| p.strip_prefix(&format!("{split}/training/{dir}/")))
                .map(str::to_owned)
                .collect();
            assert_eq!(got, want, "{split}/{dir}");
            for name in &got {
                let a = std::fs::read(base().join("training").join(dir).join(name)).unwrap();
                let c =
                    std::fs::read(out.join(split).join("training").join(dir).join(name)).unwrap();
                assert!(
                    a == c,
                    "{split}/{dir}/{name} differs from the default build's"
                );
            }
        }
        seen += want.len();
        // The list's paths are relative to OUT and exist.
        let text = std::fs::read_to_string(out.join(format!("{split}.txt"))).unwrap();
        assert_eq!(text.lines().count(), want.len());
        for p in text.split_whitespace() {
            assert!(p.starts_with(&format!("{split}/training/")), "{p}");
            assert!(out.join(p).is_file(), "{p}");
        }
    }
    assert_eq!(seen, 6);
    // Every output the manifest lists is where it says, with its hash; no other dataset file.
    let mut listed_paths = BTreeSet::new();
    for fr in f["frames"].as_array().unwrap() {
        for o in fr["variants"][0]["outputs"].as_array().unwrap() {
            let p = o["path"].as_str().unwrap();
            let bytes = std::fs::read(out.join(p)).unwrap();
            let h = lidarstereo::io::sha256_file(&out.join(p)).unwrap();
            assert_eq!(h, o["sha256"].as_str().unwrap(), "{p}");
            assert!(!bytes.is_empty());
            listed_paths.insert(p.to_owned());
        }
    }
    let extra: Vec<_> = all
        .iter()
        .filter(|p| !listed_paths.contains(*p) && !p.ends_with(".txt") && *p != "manifest.json")
        .collect();
    assert!(extra.is_empty(), "{extra:?}");
    // A second run resumes (every frame unchanged) and moves nothing.
    let again = build(caps(), &out, &["--split-layout", "folders"]).success();
    drop(again);
    assert_eq!(files(&out), all);
    assert_eq!(manifest(&out)["frames"], f["frames"]);
}

#[test]
fn shards_merge_into_the_folders_of_an_unsharded_build() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    build(
        caps(),
        &whole,
        &["--split-layout", "folders", "--layout", "sceneflow"],
    )
    .success();
    for k in 1..=2 {
        let shard = tmp.path().join(format!("s{k}"));
        build(
            caps(),
            &shard,
            &[
                "--split-layout",
                "folders",
                "--layout",
                "sceneflow",
                "--shard",
                &format!("{k}/2"),
            ],
        )
        .success();
    }
    let merged = tmp.path().join("merged");
    bin()
        .args(["dataset", "merge", "--quiet", "--out", &s(&merged)])
        .args([s(&tmp.path().join("s1")), s(&tmp.path().join("s2"))])
        .assert()
        .success();
    let all = files(&whole);
    assert_eq!(files(&merged), all);
    assert!(
        all.iter()
            .any(|p| p.starts_with("train/frames_cleanpass/left/"))
    );
    assert!(all.iter().any(|p| p.starts_with("val/disparity/left/")));
    for p in &all {
        if p != "manifest.json" {
            assert!(
                std::fs::read(whole.join(p)).unwrap() == std::fs::read(merged.join(p)).unwrap(),
                "{p}"
            );
        }
    }
    assert_eq!(manifest(&whole)["frames"], manifest(&merged)["frames"]);
}

#[test]
fn a_crop_copies_images_and_disparity_at_its_offset_and_moves_the_principal_point() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("crop");
    build(caps(), &out, &["--crop", "200x100+30+50"]).success();
    let m = manifest(&out);
    let cam = &m["settings"]["output_camera"];
    assert_eq!(cam["crop_px"], serde_json::json!([30, 50, 200, 100]));
    assert_eq!(cam["size_px"], serde_json::json!([200, 100]));
    let b = base();
    for name in ["000000_10.png", "000003_10.png"] {
        for dir in ["disp_occ_0", "disp_noc_0"] {
            let full = gray16(&b.join("training").join(dir).join(name));
            let cut = gray16(&out.join("training").join(dir).join(name));
            assert_eq!((cut.width(), cut.height()), (200, 100));
            let mut valid = 0;
            for y in 0..100 {
                for x in 0..200 {
                    let v = cut.get(x, y).unwrap();
                    assert_eq!(
                        v,
                        full.get(x + 30, y + 50).unwrap(),
                        "{dir}/{name} ({x}, {y})"
                    );
                    valid += usize::from(v > 0);
                }
            }
            assert!(valid > 100, "{dir}/{name}: only {valid} valid pixels");
        }
        for dir in ["image_2", "image_3"] {
            let full =
                lidarstereo::io::read_image(&b.join("training").join(dir).join(name)).unwrap();
            let cut =
                lidarstereo::io::read_image(&out.join("training").join(dir).join(name)).unwrap();
            match (full, cut) {
                (AnyImage::Rgb8(f), AnyImage::Rgb8(c)) => {
                    assert_eq!((c.width(), c.height()), (200, 100));
                    for y in 0..100 {
                        for x in 0..200 {
                            assert_eq!(c.get(x, y), f.get(x + 30, y + 50));
                        }
                    }
                }
                (AnyImage::Gray8(f), AnyImage::Gray8(c)) => {
                    assert_eq!((c.width(), c.height()), (200, 100));
                    for y in 0..100 {
                        for x in 0..200 {
                            assert_eq!(c.get(x, y), f.get(x + 30, y + 50));
                        }
                    }
                }
                (f, c) => panic!("image kinds differ: {f:?} / {c:?}"),
            }
        }
    }
    // K: the principal point moves by the offset, the focal length stays (rig's rectified K
    // from the uncropped manifest is not recorded, so compare against a centred crop's).
    let centred = tmp.path().join("centred");
    build(caps(), &centred, &["--crop", "200x100"]).success();
    let c2 = &manifest(&centred)["settings"]["output_camera"];
    assert_eq!(c2["crop_px"], serde_json::json!([60, 40, 200, 100]));
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert_eq!(f(cam, "fx_px"), f(c2, "fx_px"));
    assert!((f(cam, "cx_px") - (f(c2, "cx_px") + 30.0)).abs() < 1e-9);
    assert!((f(cam, "cy_px") - (f(c2, "cy_px") - 10.0)).abs() < 1e-9);
}

#[test]
fn a_resize_scales_disparity_by_the_width_ratio_and_keeps_invalid_invalid() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("resize");
    // Half width, two thirds height: the disparity scales with the width only.
    build(caps(), &out, &["--resize", "160x120"]).success();
    let cam = manifest(&out)["settings"]["output_camera"].clone();
    assert_eq!(cam["scale"][0].as_f64().unwrap(), 0.5);
    let b = base();
    for name in ["000000_10.png", "000001_10.png"] {
        let full = gray16(&b.join("training/disp_occ_0").join(name));
        let small = gray16(&out.join("training/disp_occ_0").join(name));
        assert_eq!((small.width(), small.height()), (160, 120));
        let mut valid = 0;
        for y in 0..120u32 {
            for x in 0..160u32 {
                // The nearest source pixel centre: (x + 0.5) · 2 − 0.5 → 2x (+0.5), y · 1.5.
                let (sx, sy) = (2 * x + 1, (2 * y + 1) * 180 / 240);
                let src = full.get(sx, sy).unwrap();
                let v = small.get(x, y).unwrap();
                assert_eq!(v == 0, src == 0, "validity at ({x}, {y}) of {name}");
                if v > 0 {
                    valid += 1;
                    // Stored at 1/256 px: the scaled value re-rounded, within one step.
                    let diff = (f64::from(v) - f64::from(src) * 0.5).abs();
                    assert!(diff <= 1.0, "({x}, {y}) {v} vs {src}/2");
                }
            }
        }
        assert!(valid > 100, "{name}: {valid}");
        let img = lidarstereo::io::read_image(&out.join("training/image_2").join(name)).unwrap();
        assert_eq!((img.width(), img.height()), (160, 120));
    }
}

#[test]
fn crop_and_resize_from_the_config_file_and_bad_sizes_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let toml = tmp.path().join("c.toml");
    std::fs::write(
        &toml,
        "crop = \"256x128\"\nresize = \"128x64\"\nsplit-layout = \"folders\"\n",
    )
    .unwrap();
    let out = tmp.path().join("toml");
    build(caps(), &out, &["--config", &s(&toml)]).success();
    let m = manifest(&out);
    assert_eq!(
        m["settings"]["output_camera"]["size_px"],
        serde_json::json!([128, 64])
    );
    assert_eq!(m["settings"]["config"]["crop"]["size"]["width"], 256);
    assert!(out.join("train/training/image_2").is_dir());

    for (flags, says) in [
        (
            ["--crop", "400x100"],
            "crop 400x100 is larger than the rectified image, 320x180",
        ),
        (
            ["--crop", "300x100+50+0"],
            "reaches outside the rectified image",
        ),
        (["--crop", "0x100"], "crop: expected WIDTHxHEIGHT"),
        (["--resize", "0x0"], "resize: expected WIDTHxHEIGHT"),
        (["--resize", "128"], "resize: expected WIDTHxHEIGHT"),
    ] {
        let bad = tmp.path().join("bad");
        let a = build(caps(), &bad, &flags).code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(err.contains(says), "{flags:?}: {err}");
        if flags[1].starts_with("400") {
            assert!(err.contains(&s(&rig())), "names the rig: {err}");
        }
        assert!(!bad.join("manifest.json").exists());
    }
}

#[test]
fn the_default_layout_records_no_new_settings() {
    let m = std::fs::read_to_string(base().join("manifest.json")).unwrap();
    for key in ["split_layout", "output_camera", "\"crop\"", "\"resize\""] {
        assert!(!m.contains(key), "{key} in a default manifest");
    }
    assert!(base().join("training/image_2").is_dir());
}
