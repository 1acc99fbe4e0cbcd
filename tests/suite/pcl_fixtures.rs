//! PCL's own sample clouds (tests/data/pcl/, files written by PCL) read by our PCD reader agree
//! with Open3D 0.20's reading of them (tests/data/pcl/expected.json, made by
//! bench/peers/pcl_fixture_reference.py): counts exactly, bounds bit-exactly, float64 sums of
//! the float32 values to 1e-12 relative (summation order differs).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code: failures should panic

use std::path::Path;

use lidarstereo::io::{CloudFormat, read_cloud};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn pcl_samples_match_open3d() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/pcl");
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    let files = expected["files"].as_object().unwrap();
    assert_eq!(files.len(), 5);
    for (name, want) in files {
        let (cloud, info) = read_cloud(&dir.join(name)).unwrap();
        assert_eq!(info.format, CloudFormat::Pcd);
        assert_eq!(
            cloud.len() as u64,
            want["points"].as_u64().unwrap(),
            "{name}"
        );
        let finite: Vec<[f32; 3]> = cloud
            .xyz_m()
            .iter()
            .copied()
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect();
        assert_eq!(
            finite.len() as u64,
            want["finite_points"].as_u64().unwrap(),
            "{name}"
        );
        let (lo, hi) = cloud.bounds_m().unwrap();
        for k in 0..3 {
            assert_eq!(
                f64::from(lo[k]),
                want["min_xyz"][k].as_f64().unwrap(),
                "{name} min {k}"
            );
            assert_eq!(
                f64::from(hi[k]),
                want["max_xyz"][k].as_f64().unwrap(),
                "{name} max {k}"
            );
            let sum: f64 = finite.iter().map(|p| f64::from(p[k])).sum();
            let w = want["sum_xyz"][k].as_f64().unwrap();
            assert!(close(sum, w), "{name} sum {k}: {sum} vs {w}");
        }
        match want.get("sum_intensity") {
            Some(w) => {
                let sum: f64 = cloud
                    .intensity()
                    .unwrap()
                    .iter()
                    .map(|&v| f64::from(v))
                    .sum();
                assert!(
                    close(sum, w.as_f64().unwrap()),
                    "{name} intensity {sum} vs {w}"
                );
            }
            None => assert!(cloud.intensity().is_none(), "{name}"),
        }
    }
    // The organised one keeps its grid, and the encodings are those SOURCE.md lists.
    let (c, info) = read_cloud(&dir.join("erosion_binary.pcd")).unwrap();
    assert_eq!(
        (c.width(), c.height(), info.encoding.as_str()),
        (256, 256, "binary_compressed")
    );
    let (_, info) = read_cloud(&dir.join("bunny.pcd")).unwrap();
    assert_eq!(
        (info.encoding.as_str(), info.version.as_deref()),
        ("ascii", Some(".5"))
    );
    let (_, info) = read_cloud(&dir.join("office1_keypoints.pcd")).unwrap();
    assert_eq!(info.encoding, "binary");
}
