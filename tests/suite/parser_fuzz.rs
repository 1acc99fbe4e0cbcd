//! Every parser that takes bytes, fed truncated and byte-flipped versions of real files:
//! each must answer Ok or Err, never panic, and allocate only what the input backs (the cases
//! run under the limits the readers check before allocating). A bounded number of cases per
//! parser keeps it to seconds; a new parser belongs in `PARSERS`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use proptest::prelude::*;

use crate::support::repo;

/// A parser: name, seed file (repository path), entry point on bytes.
type Parser = (&'static str, &'static str, fn(&[u8]));

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Entry points on a path write the bytes to a temporary file first.
fn via_file(b: &[u8], ext: &str, read: impl FnOnce(&Path)) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(format!("fuzz.{ext}"));
    std::fs::write(&p, b).unwrap();
    read(&p);
}

const P: &str = "fuzz-input";

const PARSERS: &[Parser] = &[
    ("pcd ascii", "tests/data/cloud/ours_ascii.pcd", |b| {
        let _ = lidarstereo::io::decode_pcd(b, Path::new(P));
    }),
    ("pcd binary", "tests/data/cloud/ours_binary.pcd", |b| {
        let _ = lidarstereo::io::decode_pcd(b, Path::new(P));
    }),
    (
        "pcd compressed",
        "tests/data/cloud/ours_binary_compressed.pcd",
        |b| {
            let _ = lidarstereo::io::decode_pcd(b, Path::new(P));
        },
    ),
    ("ply ascii", "tests/data/cloud/ours_ascii.ply", |b| {
        let _ = lidarstereo::io::decode_ply(b, Path::new(P));
    }),
    ("ply binary", "tests/data/cloud/ours_binary_le.ply", |b| {
        let _ = lidarstereo::io::decode_ply(b, Path::new(P));
    }),
    ("kitti bin", "tests/data/cloud/ours_kitti.bin", |b| {
        let _ = lidarstereo::io::decode_kitti_bin(b, Path::new(P));
    }),
    ("rig json", "calib/zed2i-mid70.json", |b| {
        let _ = lidarstereo::io::rig_from_json(b, Path::new(P));
    }),
    ("board json", "calib/boards/checker-9x6-25mm.json", |b| {
        let _ = lidarstereo::io::board_from_json(b, Path::new(P));
    }),
    ("opencv yaml", "tests/data/opencv/stereo_full_mm.yml", |b| {
        let _ = lidarstereo::io::parse_opencv_storage(&text(b), Path::new(P));
    }),
    ("opencv xml", "tests/data/opencv/stereo_full_mm.xml", |b| {
        let _ = lidarstereo::io::parse_opencv_storage(&text(b), Path::new(P));
    }),
    ("ros camera_info", "tests/data/ros/left.yaml", |b| {
        let _ = lidarstereo::io::parse_ros_camera_info(&text(b), Path::new(P));
    }),
    (
        "kitti object calib",
        "tests/data/kitti/object_2011_09_26.txt",
        |b| {
            let _ = lidarstereo::io::parse_kitti_object_calib(&text(b), Path::new(P), 1242, 375);
        },
    ),
    (
        "kitti raw calib",
        "tests/data/kitti/2011_09_26/calib_cam_to_cam.txt",
        |b| {
            let _ = lidarstereo::io::parse_kitti_raw_calib(&text(b), Path::new(P), None);
        },
    ),
    ("coco json", "tests/data/eval/coco_reference.json", |b| {
        let _ = lidarstereo::io::parse_coco_gt(&text(b), Path::new(P));
    }),
    (
        "png",
        "data-samples/orchard/captures/000000/left.png",
        |b| {
            via_file(b, "png", |p| {
                let _ = lidarstereo::io::read_image_size(p);
                let _ = lidarstereo::io::read_image(p);
            });
        },
    ),
    (
        "capture meta",
        "data-samples/orchard/captures/000000/meta.json",
        |b| {
            let _ = lidarstereo::capture::capture_meta_from_json(b, Path::new(P));
        },
    ),
    (
        "rig as any calibration",
        "data-samples/orchard/rig.json",
        |b| {
            via_file(b, "json", |p| {
                let _ = lidarstereo::io::read_calibration(p, &Default::default());
            });
        },
    ),
];

/// The seed's bytes, cut to keep a case fast (the headers and first records are what the
/// parsers check before allocating).
fn seed(path: &str) -> Vec<u8> {
    let mut b = std::fs::read(repo(path)).unwrap();
    if !path.ends_with(".png") {
        b.truncate(64 * 1024);
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn truncated_inputs_never_panic(which in 0..PARSERS.len(), cut in 0.0..1.0_f64) {
        let (_, file, parse) = PARSERS[which];
        let b = seed(file);
        let n = (b.len() as f64 * cut) as usize;
        parse(&b[..n]);
    }

    #[test]
    fn flipped_bytes_never_panic(
        which in 0..PARSERS.len(),
        flips in proptest::collection::vec((0.0..1.0_f64, any::<u8>()), 1..8),
    ) {
        let (_, file, parse) = PARSERS[which];
        let mut b = seed(file);
        for (at, v) in flips {
            let i = ((b.len() as f64 * at) as usize).min(b.len().saturating_sub(1));
            if let Some(x) = b.get_mut(i) {
                *x = v;
            }
        }
        parse(&b);
    }
}

/// The header bytes of every seed flipped to each of a few extreme values in turn: the
/// counts and sizes a header claims are where a parser would over-allocate.
#[test]
fn extreme_header_values_never_panic() {
    for (name, file, parse) in PARSERS {
        let b = seed(file);
        for i in (0..b.len().min(256)).step_by(7) {
            for v in [0_u8, b'9', 0xff] {
                let mut c = b.clone();
                c[i] = v;
                let r = std::panic::catch_unwind(|| parse(&c));
                assert!(r.is_ok(), "{name}: byte {i} set to {v} panicked");
            }
        }
    }
}
