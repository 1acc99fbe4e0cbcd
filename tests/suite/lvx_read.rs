//! Livox LVX v1.1 and LVX2 files built byte for byte, read back through `io::LvxReader`: positions
//! to the nearest f32 of the stored millimetres, spherical records on their axes, dual returns,
//! IMU packages skipped, GPS time, per-point times; truncation at every byte and random
//! corruption give an error or frames, never a panic; `inspect FILE.lvx --json`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use crate::support::lvx_fixtures;
use crate::support::rng::seeded;

use std::io::Cursor;
use std::path::Path;

use lidarstereo::io::ReadOptions;
use lidarstereo::io::{LvxFrame, LvxReader, LvxVersion, lvx_summary};
use lvx_fixtures::{Device, Package, cartesian, cartesian_ext, half_cartesian, lvx_file, mid70};
use proptest::prelude::*;
use rand::RngExt;

fn read_all(bytes: &[u8], skip_bad: bool) -> Result<(Vec<LvxFrame>, u64), String> {
    let mut r = LvxReader::new(
        Cursor::new(bytes),
        bytes.len() as u64,
        Path::new("mem.lvx"),
        ReadOptions { skip_bad },
    )
    .map_err(|e| e.to_string())?;
    let mut frames = Vec::new();
    for f in r.by_ref() {
        frames.push(f.map_err(|e| e.to_string())?);
    }
    Ok((frames, r.report.bad_messages))
}

fn m(mm: i32) -> f32 {
    (f64::from(mm) / 1000.0) as f32
}

#[test]
fn mid70_file_round_trips_every_point() {
    let (bytes, truth) = mid70(3, 4, 1_000_000_000, 7);
    let (frames, _) = read_all(&bytes, false).unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[1].index, 1);
    let pts: Vec<_> = frames
        .iter()
        .flat_map(|f| {
            let p = &f.points;
            (0..p.len()).map(move |i| (p.xyz_m[i], p.reflectivity[i], p.tag[i], p.time_ns[i]))
        })
        .collect();
    assert_eq!(pts.len(), truth.len());
    for (got, (mm, r, t)) in pts.iter().zip(&truth) {
        assert_eq!(got.0, [m(mm[0]), m(mm[1]), m(mm[2])]);
        assert_eq!((got.1, got.2, got.3), (*r, 0x10, *t));
    }
}

#[test]
fn every_v1_data_type_decodes() {
    let ts = 5_000_u64.to_le_bytes();
    let p = |data_type: u8, points: Vec<u8>| Package {
        device: 1,
        timestamp_type: 0,
        timestamp: ts,
        data_type,
        points,
    };
    // Type 0: 100 Cartesian points; point 3 at (1, −2, 3.5) m.
    let mut c0: Vec<([i32; 3], u8)> = vec![([0, 0, 0], 0); 100];
    c0[3] = ([1000, -2000, 3500], 200);
    // Type 1: 100 spherical points, all 2 m at theta 90°, phi 45°.
    let mut s1 = Vec::new();
    for _ in 0..100 {
        s1.extend(2000_u32.to_le_bytes());
        s1.extend(9000_u16.to_le_bytes());
        s1.extend(4500_u16.to_le_bytes());
        s1.push(9);
    }
    // Type 4: 48 dual records; both returns kept.
    let mut d4 = Vec::new();
    for k in 0..48 {
        d4.extend(cartesian_ext(&[([k, 0, 0], 1, 0x01), ([0, k, 0], 2, 0x02)]));
    }
    // Type 5: 48 dual spherical: theta 0 → both returns on z at 1 and 3 m.
    let mut d5 = Vec::new();
    for _ in 0..48 {
        d5.extend(0_u16.to_le_bytes());
        d5.extend(0_u16.to_le_bytes());
        d5.extend(1000_u32.to_le_bytes());
        d5.extend([5, 0]);
        d5.extend(3000_u32.to_le_bytes());
        d5.extend([6, 0]);
    }
    // Type 6 IMU: skipped. Type 7: 30 triple records. Type 8: 30 triple spherical.
    let imu = vec![0_u8; 24];
    let mut t7 = Vec::new();
    for _ in 0..30 {
        t7.extend(cartesian_ext(&[
            ([1, 2, 3], 1, 0),
            ([4, 5, 6], 2, 0),
            ([7, 8, 9], 3, 0),
        ]));
    }
    let mut t8 = Vec::new();
    for _ in 0..30 {
        t8.extend(9000_u16.to_le_bytes());
        t8.extend(0_u16.to_le_bytes());
        for d in [1000_u32, 2000, 3000] {
            t8.extend(d.to_le_bytes());
            t8.extend([0, 0]);
        }
    }
    // Type 3: 96 extended spherical, 1 m at theta 90°, phi 90° → +y.
    let mut s3 = Vec::new();
    for _ in 0..96 {
        s3.extend(1000_u32.to_le_bytes());
        s3.extend(9000_u16.to_le_bytes());
        s3.extend(9000_u16.to_le_bytes());
        s3.extend([4, 0x20]);
    }
    let frame = vec![
        p(0, cartesian(&c0)),
        p(1, s1),
        p(3, s3),
        p(4, d4),
        p(5, d5),
        p(6, imu),
        p(7, t7),
        p(8, t8),
    ];
    let dev = Device {
        code: "1PQDH5B00100041",
        id: 1,
        device_type: 3, // Horizon: 4167 ns per record
        extrinsic: Some(([1.0, 2.0, 3.0], [0.1, 0.2, 0.3])),
    };
    let bytes = lvx_file(false, &[dev], &[frame]);
    let (frames, _) = read_all(&bytes, false).unwrap();
    let f = &frames[0];
    assert_eq!((f.packages, f.imu_packages), (7, 1));
    let pts = &f.points;
    assert_eq!(pts.len(), 100 + 100 + 96 + 96 + 96 + 90 + 90);
    assert_eq!(pts.xyz_m[3], [1.0, -2.0, 3.5]);
    assert_eq!(pts.reflectivity[3], 200);
    assert_eq!(pts.time_ns[3], 5_000 + 3 * 4_167);
    let h = 2.0 * std::f64::consts::FRAC_1_SQRT_2;
    let s = pts.xyz_m[100];
    assert!(
        (f64::from(s[0]) - h).abs() < 1e-6
            && (f64::from(s[1]) - h).abs() < 1e-6
            && s[2].abs() < 1e-6
    );
    let y = pts.xyz_m[200];
    assert!(y[0].abs() < 1e-6 && (y[1] - 1.0).abs() < 1e-6 && y[2].abs() < 1e-6);
    assert_eq!(pts.tag[200], 0x20);
    // Dual: record 5's returns are consecutive points with the same time.
    let d = 296 + 2 * 5;
    assert_eq!(pts.xyz_m[d], [0.005, 0.0, 0.0]);
    assert_eq!(pts.xyz_m[d + 1], [0.0, 0.005, 0.0]);
    assert_eq!((pts.tag[d], pts.tag[d + 1]), (1, 2));
    assert_eq!(pts.time_ns[d], pts.time_ns[d + 1]);
    assert_eq!(pts.time_ns[d], 5_000 + 5 * 4_167);
    let z = 392;
    assert!((pts.xyz_m[z][2] - 1.0).abs() < 1e-6 && (pts.xyz_m[z + 1][2] - 3.0).abs() < 1e-6);
    assert_eq!(pts.reflectivity[z + 1], 6);
    let t = 488;
    assert_eq!(
        &pts.xyz_m[t..t + 3],
        &[
            [0.001, 0.002, 0.003],
            [0.004, 0.005, 0.006],
            [0.007, 0.008, 0.009]
        ]
    );
    let t8 = 578;
    for (k, want) in [1.0_f32, 2.0, 3.0].iter().enumerate() {
        assert!((pts.xyz_m[t8 + k][0] - want).abs() < 1e-6);
    }
    assert!(pts.device.iter().all(|&d| d == 1));
}

#[test]
fn device_blocks_and_gps_time_are_read() {
    let mut ts = [24, 3, 1, 13, 0, 0, 0, 0];
    ts[4..].copy_from_slice(&1_500_000_u32.to_le_bytes());
    let pk = Package {
        device: 0,
        timestamp_type: 3,
        timestamp: ts,
        data_type: 2,
        points: cartesian_ext(&vec![([1, 2, 3], 4, 0); 96]),
    };
    let dev = Device {
        code: "3GGDJ6K00100101",
        id: 0,
        device_type: 6,
        extrinsic: Some(([0.5, -1.0, 90.0], [0.1, 0.0, -0.2])),
    };
    let bytes = lvx_file(false, &[dev], &[vec![pk]]);
    let r = LvxReader::new(
        Cursor::new(&bytes),
        bytes.len() as u64,
        Path::new("x"),
        ReadOptions::default(),
    )
    .unwrap();
    let h = r.header();
    assert_eq!(h.version, LvxVersion::V1);
    assert_eq!(h.frame_duration_ms, 50);
    let d = &h.devices[0];
    assert_eq!(
        (d.lidar_code.as_str(), d.device_type, d.extrinsic_enabled),
        ("3GGDJ6K00100101", 6, true)
    );
    assert_eq!((d.rpy_deg, d.xyz_m), ([0.5, -1.0, 90.0], [0.1, 0.0, -0.2]));
    let (frames, _) = read_all(&bytes, false).unwrap();
    // 2024-03-01 13:00:01.5 UTC; Mid-70 records 10 µs apart.
    assert_eq!(frames[0].points.time_ns[0], 1_709_298_001_500_000_000);
    assert_eq!(
        frames[0].points.time_ns[95],
        1_709_298_001_500_000_000 + 95 * 10_000
    );
}

#[test]
fn lvx2_types_decode_and_unknown_types_are_skipped() {
    let pk = |data_type: u8, points: Vec<u8>| Package {
        device: 0x0A0B_0C0D,
        timestamp_type: 0,
        timestamp: 77_u64.to_le_bytes(),
        data_type,
        points,
    };
    let frame = vec![
        pk(
            1,
            cartesian_ext(&[([1500, -250, 40], 10, 1), ([0, 0, 0], 0, 0)]),
        ),
        pk(2, half_cartesian(&[([150, -25, 4], 20, 2)])),
        pk(9, vec![1, 2, 3, 4, 5]),
    ];
    let dev = Device {
        code: "47MDL9E0020031",
        id: 0x0A0B_0C0D,
        device_type: 9, // Mid-360: 5 µs
        extrinsic: None,
    };
    let bytes = lvx_file(true, &[dev], &[frame.clone(), frame]);
    let (frames, _) = read_all(&bytes, false).unwrap();
    assert_eq!(frames.len(), 2);
    let f = &frames[1];
    assert_eq!((f.packages, f.unknown_packages), (2, 1));
    assert_eq!(
        f.points.xyz_m,
        vec![[1.5, -0.25, 0.04], [0.0, 0.0, 0.0], [1.5, -0.25, 0.04]]
    );
    assert_eq!(f.points.reflectivity, vec![10, 0, 20]);
    assert_eq!(f.points.time_ns, vec![77, 77 + 5_000, 77]);
    assert_eq!(f.points.device[0], 0x0A0B_0C0D);
}

#[test]
fn truncation_at_every_byte_errors_or_yields_whole_frames() {
    let (bytes, _) = mid70(2, 2, 0, 3);
    let frame_len = 24 + 2 * (19 + 96 * 14);
    let header_len = 24 + 5 + 59;
    for cut in 0..bytes.len() {
        let b = &bytes[..cut];
        match read_all(b, false) {
            Ok((frames, _)) => {
                // Only a cut on a frame boundary reads cleanly.
                assert!(
                    cut >= header_len && (cut - header_len) % frame_len == 0,
                    "cut {cut}"
                );
                assert_eq!(frames.len(), (cut - header_len) / frame_len);
            }
            Err(e) => assert!(
                e.contains("mem.lvx") && e.contains("byte"),
                "cut {cut}: {e}"
            ),
        }
        // Skipping bad data keeps the whole frames before the cut.
        if cut > header_len {
            let (frames, _) = read_all(b, true).unwrap();
            assert_eq!(frames.len(), (cut - header_len) / frame_len, "cut {cut}");
        }
    }
}

#[test]
fn bad_frames_and_headers_name_the_byte() {
    let (mut bytes, _) = mid70(2, 1, 0, 5);
    // Unknown data type in the first package of frame 0 (byte 88 + 24 + 10).
    bytes[88 + 24 + 10] = 42;
    let e = read_all(&bytes, false).unwrap_err();
    assert!(e.contains("byte 112") && e.contains("data type 42"), "{e}");
    // Skipping bad data drops that frame's points, keeps frame 1.
    let (frames, bad) = read_all(&bytes, true).unwrap();
    assert_eq!((frames.len(), bad), (2, 1));
    assert!(frames[0].points.is_empty() && frames[1].points.len() == 96);
    // A next_offset past the end.
    let (mut bytes, _) = mid70(1, 1, 0, 5);
    bytes[88 + 8..88 + 16].copy_from_slice(&1_000_000_u64.to_le_bytes());
    let e = read_all(&bytes, false).unwrap_err();
    assert!(e.contains("byte 88") && e.contains("past the end"), "{e}");
    // Version 1.0 and a bad magic.
    let (mut bytes, _) = mid70(1, 1, 0, 5);
    bytes[17] = 0;
    assert!(
        read_all(&bytes, false)
            .unwrap_err()
            .contains("version 1.0.0.0")
    );
    bytes[17] = 1;
    bytes[20] ^= 0xFF;
    assert!(read_all(&bytes, false).unwrap_err().contains("magic"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn random_corruption_never_panics(seed in any::<u64>(), n in 1_usize..8, v2 in any::<bool>()) {
        let bytes = if v2 {
            let frame = vec![Package {
                device: 0,
                timestamp_type: 0,
                timestamp: [0; 8],
                data_type: 1,
                points: cartesian_ext(&vec![([1, 2, 3], 4, 5); 20]),
            }];
            let dev = Device { code: "x", id: 0, device_type: 9, extrinsic: None };
            lvx_file(true, &[dev], &[frame.clone(), frame])
        } else {
            mid70(2, 2, 0, seed).0
        };
        let mut b = bytes.clone();
        let mut rng = seeded(seed);
        for _ in 0..n {
            let i = rng.random_range(0..b.len());
            b[i] = rng.random::<u8>();
        }
        let _ = read_all(&b, false);
        let _ = read_all(&b, true);
    }
}

#[test]
fn inspect_reports_frames_devices_points_duration() {
    let (bytes, truth) = mid70(4, 3, 2_000_000_000, 11);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scan.lvx");
    std::fs::write(&path, &bytes).unwrap();
    let out = bin()
        .args(["inspect", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["kind"], "lvx");
    assert_eq!(v["format"], "lvx");
    assert_eq!(v["frames"], 4);
    assert_eq!(v["points"], truth.len() as u64);
    assert_eq!(v["devices"][0]["device_type"], 6);
    assert_eq!(v["devices"][0]["lidar_code"], "3GGDJ6K00100101");
    let no_return = truth.iter().filter(|p| p.0 == [0, 0, 0]).count() as u64;
    assert_eq!(v["no_return_points"], no_return);
    let span = truth.last().unwrap().2 - truth[0].2;
    assert_eq!(v["start_ns"], truth[0].2);
    assert!((v["duration_s"].as_f64().unwrap() - span as f64 * 1e-9).abs() < 1e-12);
    let s = lvx_summary(&path).unwrap();
    assert_eq!(s.counts.packages, 12);
    // A truncated file: exit 2 naming the file and the byte.
    std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
    let out = bin()
        .args(["inspect", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("scan.lvx") && err.contains("byte"), "{err}");
}
