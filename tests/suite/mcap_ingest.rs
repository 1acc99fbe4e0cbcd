//! MCAP recordings written with the `mcap` crate's writer (ROS 2 CDR and ROS 1 messages) read
//! back through `io::read_mcap` and `io::ros`: floats bit for bit, images exactly, header
//! stamps kept, topics listed from the summary or by streaming; corrupt and truncated files give
//! errors naming the file and the position, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use crate::support::recording_fixtures;
use crate::support::rng::seeded;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use lidarstereo::image::AnyImage;
use lidarstereo::io::ros::SensorMsg;
use lidarstereo::io::{RawMessage, ReadOptions};
use lidarstereo::io::{mcap_topics, read_mcap};
use proptest::prelude::*;
use rand::RngExt;
use recording_fixtures as fx;
use recording_fixtures::Ser;

struct Topic {
    name: &'static str,
    type_name: &'static str,
    schema_encoding: &'static str,
    message_encoding: &'static str,
    def: String,
    messages: Vec<(u64, Vec<u8>)>,
}

fn write_mcap(topics: &[Topic], compression: Option<mcap::Compression>, chunked: bool) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .use_chunks(chunked)
            .chunk_size(Some(4096))
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let mut ids = Vec::new();
        for t in topics {
            let s = w
                .add_schema(t.type_name, t.schema_encoding, t.def.as_bytes())
                .unwrap();
            ids.push(
                w.add_channel(s, t.name, t.message_encoding, &BTreeMap::new())
                    .unwrap(),
            );
        }
        // Interleave topics by log time, as a recorder does.
        let mut all: Vec<(u64, u16, &Vec<u8>)> = Vec::new();
        for (t, id) in topics.iter().zip(&ids) {
            for (time, data) in &t.messages {
                all.push((*time, *id, data));
            }
        }
        all.sort_by_key(|m| m.0);
        for (seq, (time, id, data)) in all.into_iter().enumerate() {
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: seq as u32,
                    log_time: time,
                    publish_time: time,
                },
                data,
            )
            .unwrap();
        }
        w.finish().unwrap();
    }
    out.into_inner()
}

/// Organised 2 × 3 cloud: x y z f32, intensity f32, t u32, ring u16, 2 pad bytes → 24-byte
/// points, rows padded by 8 bytes.
fn cloud_a_points() -> Vec<([f32; 3], f32, u32, u16)> {
    (0..6)
        .map(|i| {
            let f = i as f32;
            (
                [0.1 + f, -2.5e-7 * f, f32::from_bits(0x4049_0fdb + i)],
                10.0 * f,
                1000 * i,
                i as u16 % 2,
            )
        })
        .collect()
}

fn cloud_a(s: &mut Ser, stamp: (u32, u32)) -> Vec<u8> {
    let mut data = Vec::new();
    for (i, (p, inten, t, ring)) in cloud_a_points().into_iter().enumerate() {
        for c in p {
            data.extend(c.to_le_bytes());
        }
        data.extend(inten.to_le_bytes());
        data.extend(t.to_le_bytes());
        data.extend(ring.to_le_bytes());
        data.extend([0xAA, 0xBB]);
        if i % 3 == 2 {
            data.extend([0xCC; 8]);
        }
    }
    let fields: [fx::PField; 6] = [
        ("x", 0, 7, 1),
        ("y", 4, 7, 1),
        ("z", 8, 7, 1),
        ("intensity", 12, 7, 1),
        ("t", 16, 6, 1),
        ("ring", 20, 4, 1),
    ];
    fx::pointcloud2(s, stamp, 2, 3, &fields, false, 24, 80, &data)
}

/// Big-endian f64 xyz + u8 reflectivity, 25-byte points, unorganised.
fn cloud_b(s: &mut Ser) -> Vec<u8> {
    let mut data = Vec::new();
    for i in 0..4 {
        for c in [1.0 + f64::from(i), 2.0, -3.0 * f64::from(i)] {
            data.extend(c.to_be_bytes());
        }
        data.push(200 + i as u8);
    }
    let fields: [fx::PField; 4] = [
        ("x", 0, 8, 1),
        ("y", 8, 8, 1),
        ("z", 16, 8, 1),
        ("reflectivity", 24, 2, 1),
    ];
    fx::pointcloud2(s, (5, 0), 1, 4, &fields, true, 25, 100, &data)
}

/// livox_ros_driver2 layout: x y z intensity f32, tag u8 @16, line u8 @17, timestamp f64 @18.
fn cloud_livox2(s: &mut Ser) -> Vec<u8> {
    let mut data = Vec::new();
    for i in 0..3_u8 {
        for c in [1.5_f32, f32::from(i), 0.0, 7.0] {
            data.extend(c.to_le_bytes());
        }
        data.extend([0x10, i]);
        data.extend((1.7e18_f64 + f64::from(i) * 1e4).to_le_bytes());
    }
    let fields: [fx::PField; 7] = [
        ("x", 0, 7, 1),
        ("y", 4, 7, 1),
        ("z", 8, 7, 1),
        ("intensity", 12, 7, 1),
        ("tag", 16, 2, 1),
        ("line", 17, 2, 1),
        ("timestamp", 18, 8, 1),
    ];
    fx::pointcloud2(s, (6, 0), 1, 3, &fields, false, 26, 78, &data)
}

fn bgr_image() -> (Vec<u8>, Vec<[u8; 3]>) {
    // 3 × 2 bgr8 with 2 bytes of row padding.
    let px: Vec<[u8; 3]> = (0..6).map(|i| [i * 10, i * 10 + 1, i * 10 + 2]).collect();
    let mut data = Vec::new();
    for (i, p) in px.iter().enumerate() {
        data.extend([p[2], p[1], p[0]]);
        if i % 3 == 2 {
            data.extend([9, 9]);
        }
    }
    (data, px)
}

fn png_bytes() -> (Vec<u8>, Vec<u16>) {
    let px: Vec<u16> = (0..20).map(|i| i * 3000).collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(5, 4, px.clone()).unwrap();
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    (out.into_inner(), px)
}

const K: [f64; 9] = [700.0, 0.0, 640.5, 0.0, 701.0, 360.25, 0.0, 0.0, 1.0];
const P: [f64; 12] = [
    690.0, 0.0, 630.0, -83.0, 0.0, 690.0, 350.0, 0.0, 0.0, 0.0, 1.0, 0.0,
];
const D: [f64; 5] = [-0.1, 0.01, 0.001, -0.002, 0.0005];

fn livox_points() -> Vec<(u32, f32, f32, f32, u8, u8, u8)> {
    (0..5)
        .map(|i| {
            (
                i * 10_000,
                10.0 + i as f32,
                -1.25,
                0.5,
                40 + i as u8,
                0x10,
                (i % 4) as u8,
            )
        })
        .collect()
}

fn fixture_topics() -> Vec<Topic> {
    let t0 = 1_700_000_000_000_000_000_u64;
    vec![
        Topic {
            name: "/cloud_a",
            type_name: "sensor_msgs/msg/PointCloud2",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::pointcloud2_def(false),
            messages: (0..3)
                .map(|i| {
                    (
                        t0 + i * 100_000_000,
                        cloud_a(&mut Ser::cdr(), (10 + i as u32, 7)),
                    )
                })
                .collect(),
        },
        Topic {
            name: "/cloud_b",
            type_name: "sensor_msgs/msg/PointCloud2",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::pointcloud2_def(false),
            messages: vec![(t0 + 5, cloud_b(&mut Ser::cdr_be()))],
        },
        Topic {
            name: "/livox/points",
            type_name: "sensor_msgs/msg/PointCloud2",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::pointcloud2_def(false),
            messages: vec![(t0 + 6, cloud_livox2(&mut Ser::cdr()))],
        },
        Topic {
            name: "/left/image_raw",
            type_name: "sensor_msgs/msg/Image",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::image_def(false),
            messages: vec![(
                t0 + 7,
                fx::image(&mut Ser::cdr(), (1, 2), 3, 2, "bgr8", 11, &bgr_image().0),
            )],
        },
        Topic {
            name: "/left/compressed",
            type_name: "sensor_msgs/msg/CompressedImage",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::compressed_image_def(false),
            messages: vec![(
                t0 + 8,
                fx::compressed_image(
                    &mut Ser::cdr(),
                    (1, 3),
                    "mono16; png compressed",
                    &png_bytes().0,
                ),
            )],
        },
        Topic {
            name: "/left/camera_info",
            type_name: "sensor_msgs/msg/CameraInfo",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::camera_info_def(false),
            messages: vec![(t0 + 9, fx::camera_info(&mut Ser::cdr(), (1, 4), K, &D, P))],
        },
        Topic {
            name: "/livox/lidar",
            type_name: "livox_ros_driver2/msg/CustomMsg",
            schema_encoding: "ros2msg",
            message_encoding: "cdr",
            def: fx::livox_def(false),
            messages: vec![(
                t0 + 10,
                fx::livox(&mut Ser::cdr(), (2, 5), 123_456_789, &livox_points()),
            )],
        },
        Topic {
            name: "/ros1/image",
            type_name: "sensor_msgs/Image",
            schema_encoding: "ros1msg",
            message_encoding: "ros1",
            def: fx::image_def(true),
            messages: vec![(
                t0 + 11,
                fx::image(&mut Ser::ros1(), (3, 6), 3, 2, "bgr8", 11, &bgr_image().0),
            )],
        },
    ]
}

fn write_temp(bytes: &[u8]) -> tempfile::NamedTempFile {
    let f = tempfile::Builder::new().suffix(".mcap").tempfile().unwrap();
    std::fs::write(f.path(), bytes).unwrap();
    f
}

fn decode(path: &Path, m: &RawMessage) -> SensorMsg {
    m.topic
        .decoder()
        .unwrap()
        .decode_sensor(&m.data, path, &m.topic.name)
        .unwrap_or_else(|e| panic!("{}: {e}", m.topic.name))
}

fn check_all(path: &Path) {
    let msgs: Vec<RawMessage> = read_mcap(path, None, ReadOptions::default())
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(msgs.len(), 10);
    let mut seen = 0;
    for m in &msgs {
        let s = decode(path, m);
        match (m.topic.name.as_str(), s) {
            ("/cloud_a", SensorMsg::Cloud(h, c)) => {
                assert_eq!(h.stamp.sec, 10 + m.index as i64);
                assert_eq!(h.stamp.nanosec, 7);
                assert_eq!(h.frame_id, "lidar");
                assert_eq!((c.width(), c.height()), (3, 2));
                let want = cloud_a_points();
                for (i, (p, inten, t, ring)) in want.iter().enumerate() {
                    assert_eq!(
                        c.xyz_m()[i].map(f32::to_bits),
                        p.map(f32::to_bits),
                        "point {i}"
                    );
                    assert_eq!(c.intensity().unwrap()[i], *inten);
                    assert!((c.time_s().unwrap()[i] - f64::from(*t) * 1e-9).abs() < 1e-15);
                    assert_eq!(c.ring().unwrap()[i], *ring);
                }
                seen |= 1;
            }
            ("/cloud_b", SensorMsg::Cloud(_, c)) => {
                assert_eq!((c.width(), c.height()), (4, 1));
                assert_eq!(c.xyz_m()[3], [4.0, 2.0, -9.0]);
                assert_eq!(c.intensity().unwrap(), &[200.0, 201.0, 202.0, 203.0]);
                assert!(c.time_s().is_none());
                seen |= 2;
            }
            ("/livox/points", SensorMsg::Cloud(_, c)) => {
                assert_eq!(c.ring().unwrap(), &[0, 1, 2]);
                let t = c.time_s().unwrap();
                assert!((t[2] - t[0] - 2e-5).abs() < 1e-6, "{t:?}");
                assert!((t[0] - 1.7e9).abs() < 1e-3);
                seen |= 4;
            }
            ("/left/image_raw" | "/ros1/image", SensorMsg::Image(h, AnyImage::Rgb8(img))) => {
                assert_eq!(img.as_slice(), bgr_image().1.as_slice());
                assert!(h.stamp.sec == 1 || h.stamp.sec == 3);
                seen |= if h.stamp.sec == 1 { 8 } else { 128 };
            }
            ("/left/compressed", SensorMsg::Image(_, AnyImage::Gray16(img))) => {
                assert_eq!(img.as_slice(), png_bytes().1.as_slice());
                seen |= 16;
            }
            ("/left/camera_info", SensorMsg::CameraInfo(ci)) => {
                let cam = ci.camera.unwrap();
                assert_eq!(
                    (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px),
                    (700.0, 701.0, 640.5, 360.25)
                );
                assert_eq!((cam.width, cam.height), (1280, 720));
                assert_eq!(ci.info.d, D.to_vec());
                assert_eq!(ci.info.p[(0, 3)], -83.0);
                assert_eq!(ci.header.stamp.nanosec, 4);
                seen |= 32;
            }
            ("/livox/lidar", SensorMsg::Livox(l)) => {
                assert_eq!(l.timebase_ns, 123_456_789);
                let want = livox_points();
                for (i, p) in want.iter().enumerate() {
                    assert_eq!(l.cloud.xyz_m()[i], [p.1, p.2, p.3]);
                    assert_eq!(l.cloud.intensity().unwrap()[i], f32::from(p.4));
                    assert_eq!(l.cloud.ring().unwrap()[i], u16::from(p.6));
                    assert!((l.cloud.time_s().unwrap()[i] - f64::from(p.0) * 1e-9).abs() < 1e-15);
                    assert_eq!(l.tag[i], p.5);
                }
                seen |= 64;
            }
            (t, other) => panic!("{t}: unexpected {other:?}"),
        }
    }
    assert_eq!(seen, 255);
}

#[test]
fn every_sensor_type_round_trips_in_every_container_variant() {
    let topics = fixture_topics();
    for (compression, chunked) in [
        (Some(mcap::Compression::Zstd), true),
        (Some(mcap::Compression::Lz4), true),
        (None, true),
        (None, false),
    ] {
        let bytes = write_mcap(&topics, compression, chunked);
        let f = write_temp(&bytes);
        check_all(f.path());
        let listed = mcap_topics(f.path()).unwrap();
        assert_eq!(listed.len(), 8);
        let a = listed.iter().find(|t| t.name == "/cloud_a").unwrap();
        assert_eq!(a.messages, 3);
        assert_eq!(a.type_name, "sensor_msgs/msg/PointCloud2");
        assert_eq!(a.start_ns, Some(1_700_000_000_000_000_000));
        assert_eq!(a.end_ns, Some(1_700_000_000_200_000_000));
        // Only the chosen topics, each message's index within its topic.
        let only: Vec<_> = read_mcap(
            f.path(),
            Some(&["/cloud_a".to_string()]),
            ReadOptions::default(),
        )
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
        assert_eq!(
            only.iter().map(|m| m.index).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
    }
}

#[test]
fn corrupt_files_name_the_file_and_position() {
    let topics = fixture_topics();
    // Uncompressed chunks: flip a byte of a message inside a chunk → chunk CRC mismatch.
    let bytes = write_mcap(&topics, None, true);
    let mut bad = bytes.clone();
    let at = bytes.windows(5).position(|w| w == b"lidar").unwrap();
    bad[at] ^= 0x20;
    let f = write_temp(&bad);
    let err = read_mcap(f.path(), None, ReadOptions::default())
        .unwrap()
        .find_map(Result::err)
        .expect("CRC error");
    let msg = err.to_string();
    assert!(msg.contains("CRC") && msg.contains("byte"), "{msg}");
    assert!(msg.contains(&f.path().display().to_string()), "{msg}");
    // Truncated: the messages before the cut are kept with skip_bad, the error is reported.
    let livox_at = bytes
        .windows(11)
        .rposition(|w| w == b"livox_frame")
        .unwrap();
    let cut = &bytes[..livox_at + 3];
    let f = write_temp(cut);
    let err = read_mcap(f.path(), None, ReadOptions::default())
        .unwrap()
        .find_map(Result::err)
        .unwrap();
    assert!(err.to_string().contains("byte"), "{err}");
    let mut r = read_mcap(f.path(), None, ReadOptions { skip_bad: true }).unwrap();
    let kept = r.by_ref().filter_map(Result::ok).count();
    assert!(kept > 0 && kept < 10, "{kept}");
    assert!(r.report.stopped_by.is_some());
    // A chunk whose length runs past the end of the file.
    let mut long = bytes.clone();
    let chunk = long.iter().position(|&b| b == 0x06).unwrap();
    long[chunk + 1..chunk + 9].copy_from_slice(&(1_u64 << 40).to_le_bytes());
    let f = write_temp(&long);
    let err = read_mcap(f.path(), None, ReadOptions::default())
        .unwrap()
        .find_map(Result::err)
        .unwrap();
    assert!(err.to_string().contains("byte"), "{err}");
}

#[test]
fn a_message_shorter_than_its_definition_names_topic_and_index() {
    let mut topics = fixture_topics();
    let short = topics[0].messages[1].1[..60].to_vec();
    topics[0].messages[1].1 = short;
    let bytes = write_mcap(&topics, Some(mcap::Compression::Zstd), true);
    let f = write_temp(&bytes);
    let mut bad = 0;
    for m in read_mcap(f.path(), None, ReadOptions::default()).unwrap() {
        let m = m.unwrap();
        if let Err(e) = m
            .topic
            .decoder()
            .unwrap()
            .decode_sensor(&m.data, f.path(), &m.topic.name)
        {
            let e = lidarstereo::io::message_error("MCAP", f.path(), &m, &e).to_string();
            assert!(e.contains("topic /cloud_a, message 1"), "{e}");
            assert!(e.contains("field fields[") || e.contains("at byte"), "{e}");
            bad += 1;
        }
    }
    assert_eq!(bad, 1);
}

/// Reads and decodes everything, ignoring errors: the property is that nothing panics.
fn read_everything(path: &Path) {
    let Ok(r) = read_mcap(path, None, ReadOptions { skip_bad: true }) else {
        return;
    };
    for m in r.flatten() {
        if let Ok(d) = m.topic.decoder() {
            let _ = d.decode_sensor(&m.data, path, &m.topic.name);
        }
    }
    let _ = mcap_topics(path);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn corruption_never_panics(seed in any::<u64>(), n in 1_usize..8) {
        let topics = fixture_topics();
        let mut bytes = write_mcap(&topics, if seed % 2 == 0 { None } else { Some(mcap::Compression::Zstd) }, true);
        let mut rng = seeded(seed);
        for _ in 0..n {
            let at = rng.random_range(0..bytes.len());
            bytes[at] = rng.random::<u8>();
        }
        let f = write_temp(&bytes);
        read_everything(f.path());
    }

    #[test]
    fn truncation_never_panics(frac in 0.0_f64..1.0) {
        let bytes = write_mcap(&fixture_topics(), None, true);
        let cut = (bytes.len() as f64 * frac) as usize;
        let f = write_temp(&bytes[..cut]);
        read_everything(f.path());
    }
}

#[test]
fn inspect_lists_topics_as_json_and_exits_2_on_corruption() {
    let bytes = write_mcap(&fixture_topics(), Some(mcap::Compression::Zstd), true);
    let f = write_temp(&bytes);
    let out = bin()
        .args(["inspect", f.path().to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["kind"], "recording");
    assert_eq!(v["format"], "mcap");
    let topics = v["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 8);
    let a = topics.iter().find(|t| t["name"] == "/cloud_a").unwrap();
    assert_eq!(a["type"], "sensor_msgs/msg/PointCloud2");
    assert_eq!(a["messages"], 3);
    assert_eq!(a["start_ns"], 1_700_000_000_000_000_000_u64);
    assert_eq!(a["end_ns"], 1_700_000_000_200_000_000_u64);
    // Truncated, summary gone: streaming reports where it broke.
    let livox_at = bytes.windows(5).rposition(|w| w == b"/left").unwrap();
    let f = write_temp(&bytes[..livox_at]);
    let out = bin()
        .args(["inspect", f.path().to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("byte") && err.contains(&f.path().display().to_string()),
        "{err}"
    );
}
