//! Stage 3 (`dataset build --photometric-check`) on a `synth field` capture whose cloud has a
//! deliberately corrupted region (the points within a 9° square around the LiDAR's boresight
//! pulled 12 % nearer, so their disparity is several pixels too large while their geometry
//! stays a smooth, well-supported surface that no geometric test can doubt): the right image
//! contradicts them, and stage 3 must drop most of them while sparing the sound pixels, and
//! count what it dropped in the manifest.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use lidarstereo::cloud::PointCloud;
use lidarstereo::dataset::read_manifest;
use lidarstereo::io::{CloudWriteOptions, read_cloud, read_disparity, write_cloud};

use crate::support::field_cli;

#[test]
fn stage_3_drops_a_corrupted_region_and_spares_the_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let field = tmp.path().join("field");
    field_cli::synth_one_small(&field, 3);
    let cloud_path = field.join("captures/000000/cloud.pcd");
    let (cloud, _) = read_cloud(&cloud_path).unwrap();
    let mut corrupted = 0;
    let xyz: Vec<[f32; 3]> = cloud
        .xyz_m()
        .iter()
        .map(|&[x, y, z]| {
            if x > 0.0 && (y / x).abs() < 0.08 && (z / x).abs() < 0.08 {
                corrupted += 1;
                [x * 0.88, y * 0.88, z * 0.88]
            } else {
                [x, y, z]
            }
        })
        .collect();
    assert!(corrupted > 5000, "{corrupted} points corrupted");
    let bad_cloud = PointCloud::from_xyz(xyz).unwrap();
    write_cloud(&cloud_path, &bad_cloud, &CloudWriteOptions::default()).unwrap();
    let build = |out: &Path, extra: &[&str]| field_cli::dataset_build(&field, out, extra);
    let (plain, checked) = (tmp.path().join("plain"), tmp.path().join("checked"));
    // Without densify, whose fill would start from the pixels stage 3 kept: stage 3 alone.
    build(
        &plain,
        &["--photometric-check", "false", "--densify", "false"],
    );
    build(&checked, &["--photometric-check", "--densify", "false"]);
    let name = "training/disp_occ_0/000000_10.png";
    let a = read_disparity(&plain.join(name)).unwrap();
    let b = read_disparity(&checked.join(name)).unwrap();
    let truth = read_disparity(&field.join("truth/000000/disparity.pfm")).unwrap();
    let (mut wrong, mut wrong_dropped, mut sound, mut sound_dropped) = (0u32, 0u32, 0u32, 0u32);
    for ((&da, &db), &t) in a.as_slice().iter().zip(b.as_slice()).zip(truth.as_slice()) {
        if !(da.is_finite() && t.is_finite()) {
            continue;
        }
        assert!(db.is_nan() || db == da, "stage 3 only deletes");
        let e = (da - t).abs();
        if e > 3.0 {
            wrong += 1;
            wrong_dropped += u32::from(db.is_nan());
        } else if e < 1.0 {
            sound += 1;
            sound_dropped += u32::from(db.is_nan());
        }
    }
    let caught = f64::from(wrong_dropped) / f64::from(wrong);
    let spared = 1.0 - f64::from(sound_dropped) / f64::from(sound);
    eprintln!("wrong {wrong}: caught {caught:.3}; sound {sound}: spared {spared:.3}");
    assert!(wrong > 1000, "the corruption gives {wrong} wrong pixels");
    assert!(
        caught >= 0.8,
        "stage 3 caught {caught:.3} of the wrong pixels"
    );
    // Measured 0.851 and 0.991 at the defaults (5 × 5 sums of 7 × 7 census costs, margin 4
    // bits per pixel).
    assert!(
        spared >= 0.97,
        "stage 3 spared {spared:.3} of the sound pixels"
    );
    let m = read_manifest(&checked.join("manifest.json")).unwrap();
    let r = &m.frames[0].variants[0].projection;
    assert_eq!(
        r.photometric_px as u32,
        wrong_dropped + sound_dropped + {
            // Pixels between 1 and 3 px off, and pixels on the truth's sky.
            let mut other = 0u32;
            for ((&da, &db), &t) in a.as_slice().iter().zip(b.as_slice()).zip(truth.as_slice()) {
                let e = (da - t).abs();
                if da.is_finite() && db.is_nan() && (!t.is_finite() || (1.0..=3.0).contains(&e)) {
                    other += 1;
                }
            }
            other
        }
    );
    let plain_m = read_manifest(&plain.join("manifest.json")).unwrap();
    assert_eq!(plain_m.frames[0].variants[0].projection.photometric_px, 0);
    assert_eq!(
        plain_m.frames[0].variants[0].projection.valid_px,
        r.valid_px + r.photometric_px
    );
    assert!(m.settings.config.photometric.is_some());
}
