//! SOR and local Otsu on real content against their peers (bench/peers/kitti_real_reference.py,
//! bench/peers/orchard_real_reference.py): Open3D's kept sets on a Velodyne HDL-64 scan,
//! scikit-image's thresholds on a street photo and on orchard photos, equal index for index and
//! pixel for pixel.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeSet;
use std::path::Path;

use lidarstereo::cloud::{NoReturns, SorParams, SorSemantics, statistical_outlier_removal_cloud};
use lidarstereo::image::{AnyImage, ImageBuf, local_otsu};

fn dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/kitti_real")
}

/// Pixels where local Otsu of `img` differs from the thresholds stored at `want`.
fn otsu_mismatches(img: &ImageBuf<u8>, r: u32, want: &Path) -> usize {
    let want = gray(want);
    let got = local_otsu(img, r);
    assert_eq!((got.width(), got.height()), (want.width(), want.height()));
    got.as_slice()
        .iter()
        .zip(want.as_slice())
        .filter(|(a, b)| a != b)
        .count()
}

fn gray(path: &Path) -> ImageBuf<u8> {
    match lidarstereo::io::read_image(path).unwrap() {
        AnyImage::Gray8(g) => g,
        other => panic!("{} is not 8-bit gray: {other:?}", path.display()),
    }
}

#[test]
fn sor_on_a_velodyne_scan_keeps_open3ds_set() {
    let text = std::fs::read_to_string(dir().join("sor_reference.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (cloud, _) = lidarstereo::io::read_cloud(&dir().join("scan_000008.pcd")).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    for case in cases {
        let params = SorParams {
            k: usize::try_from(case["k"].as_u64().unwrap()).unwrap(),
            std_mul: case["std_mul"].as_f64().unwrap(),
            passes: 1,
            semantics: SorSemantics::Open3d,
        };
        let out = statistical_outlier_removal_cloud(&cloud, &params, NoReturns::Drop).unwrap();
        let removed: BTreeSet<u64> = case["removed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let ours: BTreeSet<u64> = (0u64..)
            .zip(&out.keep)
            .filter(|(_, k)| !**k)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(out.keep.len(), 17_238);
        assert_eq!(ours, removed, "k {} std {}", params.k, params.std_mul);
        assert_eq!(out.report.kept as u64, case["kept_count"].as_u64().unwrap());
    }
}

#[test]
fn local_otsu_on_a_street_photo_equals_skimage() {
    let img = gray(&dir().join("street.png"));
    assert_eq!((img.width(), img.height()), (320, 192));
    for r in [3, 7, 15] {
        let bad = otsu_mismatches(&img, r, &dir().join(format!("street_r{r}.png")));
        assert_eq!(bad, 0, "radius {r}: {bad} pixels differ");
    }
}

#[test]
fn local_otsu_on_orchard_photos_equals_skimage() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/orchard_real");
    for name in ["canopy", "wires"] {
        let img = gray(&dir.join(format!("{name}.png")));
        assert_eq!((img.width(), img.height()), (320, 192));
        for r in [7, 15] {
            let bad = otsu_mismatches(&img, r, &dir.join(format!("{name}_r{r}.png")));
            assert_eq!(bad, 0, "{name} radius {r}: {bad} pixels differ");
        }
    }
}
