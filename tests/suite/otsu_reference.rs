//! Local Otsu and gray conversion against scikit-image 0.26
//! (bench/peers/skimage_otsu_reference.py): every threshold pixel must be equal.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8, local_otsu};
use sha2::{Digest, Sha256};

fn gray(path: &Path) -> ImageBuf<u8> {
    match lidarstereo::io::read_image(path).unwrap() {
        AnyImage::Gray8(g) => g,
        other => panic!("{} is not 8-bit gray: {other:?}", path.display()),
    }
}

#[test]
fn thresholds_equal_skimage_rank_otsu() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tspfa");
    for name in ["sky", "noise", "steps", "tiny"] {
        let img = gray(&dir.join(format!("otsu_{name}.png")));
        for r in [3, 7, 15] {
            let want = gray(&dir.join(format!("otsu_{name}_r{r}.png")));
            let got = local_otsu(&img, r);
            let bad = got
                .as_slice()
                .iter()
                .zip(want.as_slice())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(bad, 0, "{name} radius {r}: {bad} pixels differ");
        }
    }
}

#[test]
fn gray_equals_skimage_except_the_listed_colours() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tspfa");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("gray_reference.json")).unwrap())
            .unwrap();
    let all: Vec<[u8; 3]> = (0..1u32 << 24)
        .map(|i| [(i >> 16) as u8, (i >> 8) as u8, i as u8])
        .collect();
    let img = AnyImage::Rgb8(ImageBuf::from_vec(4096, 4096, all).unwrap());
    let mut table = gray8(&img, &LumaWeights::default()).into_vec();
    let exceptions = doc["exceptions_rgb_skimage"].as_array().unwrap();
    assert!(exceptions.len() <= 200, "{}", exceptions.len());
    for e in exceptions {
        let v: Vec<u64> = e
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        let i = usize::try_from((v[0] << 16) | (v[1] << 8) | v[2]).unwrap();
        assert_eq!(u64::from(table[i]).abs_diff(v[3]), 1, "{v:?}");
        table[i] = u8::try_from(v[3]).unwrap();
    }
    let hash: String = Sha256::digest(&table)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(hash, doc["sha256_all_colours"].as_str().unwrap());
}
