//! `capture extract` end to end: MCAP files written with the `mcap` crate's writer (in order,
//! and shuffled so that chunks overlap in time), ROS 1 bags and LVX files built byte for byte,
//! with jittered stamps. The captures must be the expected pairs, the clouds the expected
//! messages' floats bit for bit, the images exact; bad inputs exit 2 naming what and where.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::bin;
use crate::support::lvx_fixtures;
use crate::support::recording_fixtures;
use crate::support::rng::seeded;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use lidarstereo::capture::{ExtractError, ExtractOptions, capture_extract};
use lidarstereo::image::AnyImage;
use lidarstereo::io::{read_cloud, read_image};
use rand::RngExt;
use recording_fixtures as fx;
use recording_fixtures::Ser;

const MS: i64 = 1_000_000;
const T0: i64 = 1_700_000_000 * 1_000_000_000;

/// ±3 ms of fixed pseudo-random jitter.
fn jitter(k: i64) -> i64 {
    ((k * 7_919 + 3) % 7 - 3) * MS
}

/// One message: role, ordinal within its topic, header stamp, log time, bytes.
#[derive(Clone)]
struct Msg {
    topic: usize,
    stamp_ns: i64,
    log_ns: u64,
    data: Vec<u8>,
}

const TOPICS: [&str; 3] = ["/zed/left", "/zed/right", "/livox/points"];

fn split(ns: i64) -> (u32, u32) {
    ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn pixels(k: i64, side: u8) -> Vec<u8> {
    (0..4 * 3 * 3)
        .map(|i| (k as u8).wrapping_mul(7) ^ side ^ (i as u8))
        .collect()
}

/// Five points per cloud with arbitrary finite f32 bit patterns (subnormals, −0.0 included).
fn cloud_points(k: i64) -> Vec<[f32; 4]> {
    let mut rng = seeded(k as u64);
    (0..5)
        .map(|i| {
            let mut p = [0.0_f32; 4];
            for c in &mut p {
                loop {
                    let v = f32::from_bits(rng.random::<u32>());
                    if v.is_finite() {
                        *c = v;
                        break;
                    }
                }
            }
            if i == 0 {
                p[0] = -0.0;
                p[1] = f32::from_bits(1);
            }
            p
        })
        .collect()
}

/// Cameras at 10 Hz for 6 s (right 4 ms late, right frames 3 and 17 dropped), clouds at 10 Hz
/// offset by 50 ms. `ros1` picks the serialisation.
fn messages(ros1: bool) -> Vec<Msg> {
    let ser = || if ros1 { Ser::ros1() } else { Ser::cdr() };
    let mut v = Vec::new();
    for k in 0..60_i64 {
        let l = T0 + k * 100 * MS + jitter(k);
        v.push(Msg {
            topic: 0,
            stamp_ns: l,
            log_ns: (l + 2 * MS) as u64,
            data: fx::image(&mut ser(), split(l), 4, 3, "rgb8", 12, &pixels(k, 0)),
        });
        if k != 3 && k != 17 {
            let r = T0 + k * 100 * MS + 4 * MS + jitter(k + 11);
            v.push(Msg {
                topic: 1,
                stamp_ns: r,
                log_ns: (r + 2 * MS) as u64,
                data: fx::image(&mut ser(), split(r), 4, 3, "rgb8", 12, &pixels(k, 1)),
            });
        }
        let c = T0 + k * 100 * MS + 50 * MS;
        let mut bytes = Vec::new();
        for p in cloud_points(k) {
            for f in p {
                bytes.extend(f.to_le_bytes());
            }
        }
        let fields = [
            ("x", 0, 7, 1),
            ("y", 4, 7, 1),
            ("z", 8, 7, 1),
            ("intensity", 12, 7, 1),
        ];
        v.push(Msg {
            topic: 2,
            stamp_ns: c,
            log_ns: (c + MS) as u64,
            data: fx::pointcloud2(&mut ser(), split(c), 1, 5, &fields, false, 16, 80, &bytes),
        });
    }
    v.sort_by_key(|m| m.log_ns);
    v
}

fn defs(ros1: bool) -> [(&'static str, String); 3] {
    let (img, pc) = if ros1 {
        ("sensor_msgs/Image", "sensor_msgs/PointCloud2")
    } else {
        ("sensor_msgs/msg/Image", "sensor_msgs/msg/PointCloud2")
    };
    [
        (img, fx::image_def(ros1)),
        (img, fx::image_def(ros1)),
        (pc, fx::pointcloud2_def(ros1)),
    ]
}

/// An MCAP file of `msgs` in the order given, zstd chunks of about `chunk` bytes.
fn write_mcap(msgs: &[Msg], chunk: u64) -> Vec<u8> {
    let topics: Vec<(&str, &str, String)> = TOPICS
        .iter()
        .zip(defs(false))
        .map(|(t, (ty, def))| (*t, ty, def))
        .collect();
    write_mcap_topics(&topics, msgs, chunk)
}

/// An MCAP file of `topics` (name, type, definition) and `msgs` in the order given.
fn write_mcap_topics(topics: &[(&str, &str, String)], msgs: &[Msg], chunk: u64) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(chunk))
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let mut ids = Vec::new();
        for (t, ty, def) in topics {
            let s = w.add_schema(ty, "ros2msg", def.as_bytes()).unwrap();
            ids.push(w.add_channel(s, t, "cdr", &BTreeMap::new()).unwrap());
        }
        for (seq, m) in msgs.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: ids[m.topic],
                sequence: seq as u32,
                log_time: m.log_ns,
                publish_time: m.log_ns,
            };
            w.write_to_known_channel(&header, &m.data).unwrap();
        }
        w.finish().unwrap();
    }
    out.into_inner()
}

/// A ROS 1 bag record: header fields and data.
fn bag_record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let mut h = Vec::new();
    for (k, v) in fields {
        h.extend(((k.len() + 1 + v.len()) as u32).to_le_bytes());
        h.extend(k.as_bytes());
        h.push(b'=');
        h.extend(*v);
    }
    let mut r = (h.len() as u32).to_le_bytes().to_vec();
    r.extend(h);
    r.extend((data.len() as u32).to_le_bytes());
    r.extend(data);
    r
}

/// An unchunked, unindexed bag (as a recorder killed before closing leaves one).
fn write_bag(msgs: &[Msg]) -> Vec<u8> {
    let mut out = b"#ROSBAG V2.0\n".to_vec();
    for (id, (t, (ty, def))) in TOPICS.iter().zip(defs(true)).enumerate() {
        let mut d = Vec::new();
        for (k, v) in [
            ("topic", t.as_bytes()),
            ("type", ty.as_bytes()),
            ("message_definition", def.as_bytes()),
        ] {
            d.extend(((k.len() + 1 + v.len()) as u32).to_le_bytes());
            d.extend(k.as_bytes());
            d.push(b'=');
            d.extend(v);
        }
        let conn = (id as u32).to_le_bytes();
        out.extend(bag_record(
            &[("op", &[7]), ("conn", &conn), ("topic", t.as_bytes())],
            &d,
        ));
    }
    for m in msgs {
        let mut time = [0_u8; 8];
        time[..4].copy_from_slice(&((m.log_ns / 1_000_000_000) as u32).to_le_bytes());
        time[4..].copy_from_slice(&((m.log_ns % 1_000_000_000) as u32).to_le_bytes());
        let conn = (m.topic as u32).to_le_bytes();
        out.extend(bag_record(
            &[("op", &[2]), ("conn", &conn), ("time", &time)],
            &m.data,
        ));
    }
    out
}

/// What the captures must be: (left k, right k, stamp, cloud ks) for 1 s windows, 20 ms skew,
/// one capture per 0.5 s.
fn expected() -> Vec<(i64, i64, Vec<i64>)> {
    let mut keep = Vec::new();
    let mut last: Option<i64> = None;
    for k in (0..60).filter(|k| *k != 3 && *k != 17) {
        let s = T0 + k * 100 * MS + jitter(k);
        if last.is_none_or(|l| s - l >= 500 * MS) {
            let clouds = (0..60)
                .filter(|c| {
                    let t = T0 + c * 100 * MS + 50 * MS;
                    t >= s - 500 * MS && t < s + 500 * MS
                })
                .collect();
            keep.push((k, s, clouds));
            last = Some(s);
        }
    }
    keep
}

fn options() -> ExtractOptions {
    ExtractOptions {
        left_topic: Some(TOPICS[0].into()),
        right_topic: Some(TOPICS[1].into()),
        cloud_topic: Some(TOPICS[2].into()),
        window_s: 1.0,
        max_skew_ms: 20.0,
        every_s: Some(0.5),
        ..ExtractOptions::default()
    }
}

fn rgb(img: &AnyImage) -> Vec<u8> {
    match img {
        AnyImage::Rgb8(b) => b.as_slice().iter().flatten().copied().collect(),
        other => panic!("not rgb8: {other:?}"),
    }
}

/// Checks the captures folder against [`expected`].
fn check_captures(out: &Path) {
    let want = expected();
    // The captures, beside the completion marker.
    let dirs: Vec<_> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert!(out.join("extraction.json").is_file());
    assert_eq!(dirs.len(), want.len());
    for (n, (k, stamp, clouds)) in want.iter().enumerate() {
        let dir = out.join(format!("{n:06}"));
        let left = read_image(&dir.join("left.png")).unwrap();
        let right = read_image(&dir.join("right.png")).unwrap();
        assert_eq!(rgb(&left), pixels(*k, 0), "capture {n}");
        assert_eq!(rgb(&right), pixels(*k, 1), "capture {n}");
        let (cloud, _) = read_cloud(&dir.join("cloud.pcd")).unwrap();
        let pts: Vec<[f32; 4]> = clouds.iter().flat_map(|c| cloud_points(*c)).collect();
        assert_eq!(cloud.len(), pts.len(), "capture {n}");
        for (i, p) in pts.iter().enumerate() {
            let got = cloud.xyz_m()[i];
            for a in 0..3 {
                assert_eq!(got[a].to_bits(), p[a].to_bits(), "capture {n} point {i}");
            }
            assert_eq!(cloud.intensity().unwrap()[i].to_bits(), p[3].to_bits());
            let c = clouds[i / 5];
            let dt = (T0 + c * 100 * MS + 50 * MS - stamp) as f64 * 1e-9;
            assert!((cloud.time_s().unwrap()[i] - dt).abs() < 1e-12);
        }
        let meta: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("meta.json")).unwrap()).unwrap();
        assert_eq!(meta["schema"], "lidarstereo/capture/v1");
        assert_eq!(meta["stamp_ns"], *stamp);
        assert_eq!(meta["extraction"]["left"]["topic"], TOPICS[0]);
        assert_eq!(
            meta["right"]["stamp_ns"],
            T0 + k * 100 * MS + 4 * MS + jitter(k + 11)
        );
        assert_eq!(meta["stereo_skew_ns"], 4 * MS + jitter(k + 11) - jitter(*k));
        assert_eq!(meta["cloud"]["points"], pts.len());
        assert_eq!(meta["cloud"]["time_origin_ns"], *stamp);
        assert_eq!(
            meta["extraction"]["cloud"]["window_ns"][0],
            // The window's true span: clipped to the first cloud at the recording's start.
            (stamp - 500 * MS).max(T0 + 50 * MS)
        );
        assert!(
            meta["provenance"]["inputs"][0]["sha256"]
                .as_str()
                .unwrap()
                .len()
                == 64
        );
    }
}

#[test]
fn mcap_captures_are_the_expected_pairs_and_clouds() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    std::fs::write(&input, write_mcap(&messages(false), 4096)).unwrap();
    let out = dir.path().join("captures");
    let report = capture_extract(&input, &out, &options()).unwrap();
    assert_eq!(report.captures, expected().len() as u64);
    assert_eq!(
        (
            report.left_messages,
            report.right_messages,
            report.cloud_messages
        ),
        (60, 58, 60)
    );
    assert_eq!((report.unpaired_left, report.unpaired_right), (2, 0));
    assert_eq!(report.bad_messages, 0);
    check_captures(&out);
    // The left images' indices are their positions on the topic.
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("000001/meta.json")).unwrap()).unwrap();
    assert_eq!(meta["extraction"]["left"]["message_index"], expected()[1].0);
}

#[test]
fn overlapping_chunks_give_the_same_captures() {
    // Blocks of 40 messages written in reverse order: every chunk overlaps others in time.
    let mut msgs = messages(false);
    let blocks: Vec<Vec<Msg>> = msgs.chunks(40).map(<[Msg]>::to_vec).collect();
    msgs = blocks.into_iter().rev().flatten().collect();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("shuffled.mcap");
    std::fs::write(&input, write_mcap(&msgs, 2048)).unwrap();
    let out = dir.path().join("captures");
    capture_extract(&input, &out, &options()).unwrap();
    check_captures(&out);
}

#[test]
fn bag_captures_match_the_mcap_ones() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run.bag");
    std::fs::write(&bag, write_bag(&messages(true))).unwrap();
    let out = dir.path().join("from_bag");
    let report = capture_extract(&bag, &out, &options()).unwrap();
    assert_eq!(report.format, "bag");
    check_captures(&out);
    let mcap = dir.path().join("run.mcap");
    std::fs::write(&mcap, write_mcap(&messages(false), 4096)).unwrap();
    let out2 = dir.path().join("from_mcap");
    capture_extract(&mcap, &out2, &options()).unwrap();
    for f in ["000002/cloud.pcd", "000002/left.png", "000005/right.png"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn left_only_and_cloud_only_plans() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    std::fs::write(&input, write_mcap(&messages(false), 1 << 20)).unwrap();
    let mut o = options();
    o.right_topic = None;
    o.every_s = None;
    let r = capture_extract(&input, &dir.path().join("left"), &o).unwrap();
    assert_eq!(r.captures, 60);
    assert!(!dir.path().join("left/000000/right.png").exists());
    o.cloud_only = true;
    o.every_s = Some(2.0);
    let r = capture_extract(&input, &dir.path().join("clouds"), &o).unwrap();
    // Clouds span 5.9 s: 1 s windows every 2 s start at 0, 2, 4 s.
    assert_eq!(r.captures, 3);
    let (c, _) = read_cloud(&dir.path().join("clouds/000001/cloud.pcd")).unwrap();
    assert_eq!(c.len(), 10 * 5);
}

#[test]
fn lvx_cloud_only_accumulates_points_in_the_window() {
    // 26 frames of 100 packages of 0.96 ms: 2.496 s of points.
    let (bytes, truth) = lvx_fixtures::mid70(26, 100, 5_000_000_000, 9);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scan.lvx");
    std::fs::write(&input, &bytes).unwrap();
    let out = dir.path().join("captures");
    let o = ExtractOptions {
        cloud_only: true,
        window_s: 1.0,
        ..ExtractOptions::default()
    };
    let with_images = ExtractOptions {
        left_topic: Some("/left".into()),
        ..o.clone()
    };
    let e = capture_extract(&input, &out, &with_images).unwrap_err();
    assert!(matches!(e, ExtractError::BadOptions { .. }), "{e}");
    let r = capture_extract(&input, &out, &o).unwrap();
    // The file's last half second is the third window (it used to be dropped unreported).
    assert_eq!((r.format.as_str(), r.captures), ("lvx", 3));
    for n in 0..2_u64 {
        let lo = 5_000_000_000 + n * 1_000_000_000;
        let want: Vec<_> = truth
            .iter()
            .filter(|p| p.2 >= lo && p.2 < lo + 1_000_000_000)
            .collect();
        let (c, _) = read_cloud(&out.join(format!("{n:06}/cloud.pcd"))).unwrap();
        assert_eq!(c.len(), want.len());
        for (i, (mm, r, t)) in want.iter().enumerate() {
            let m = |v: i32| (f64::from(v) / 1000.0) as f32;
            assert_eq!(c.xyz_m()[i], [m(mm[0]), m(mm[1]), m(mm[2])]);
            assert_eq!(c.intensity().unwrap()[i], f32::from(*r));
            let dt = (*t as i64 - (lo as i64 + 500_000_000)) as f64 * 1e-9;
            assert!((c.time_s().unwrap()[i] - dt).abs() < 1e-12);
        }
    }
}

fn cli(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_bad_inputs_exit_2_naming_what_and_where() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    let bytes = write_mcap(&messages(false), 4096);
    std::fs::write(&input, &bytes).unwrap();
    let i = input.to_str().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let base = |o: &str| {
        vec![
            "capture".to_string(),
            "extract".into(),
            "--input".into(),
            i.into(),
            "--out".into(),
            o.to_string(),
            "--left-topic".into(),
            TOPICS[0].into(),
        ]
    };
    let run = |v: Vec<String>| cli(&v.iter().map(String::as_str).collect::<Vec<_>>());
    // Missing topic.
    let mut a = base(&out("a"));
    a.extend([
        "--right-topic".into(),
        TOPICS[1].into(),
        "--cloud-topic".into(),
        "/nope".into(),
    ]);
    let (code, _, err) = run(a);
    assert_eq!(code, 2);
    assert!(
        err.contains("/nope") && err.contains("run.mcap") && err.contains("/livox/points"),
        "{err}"
    );
    // Wrong type.
    let mut a = base(&out("b"));
    a.extend(["--cloud-topic".into(), TOPICS[1].into()]);
    let (code, _, err) = run(a);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/zed/right") && err.contains("sensor_msgs/msg/Image"),
        "{err}"
    );
    // Truncated file: the byte offset is named.
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let mut a = base(&out("c"));
    a[3] = cut.to_str().unwrap().into();
    a.extend([
        "--right-topic".into(),
        TOPICS[1].into(),
        "--cloud-topic".into(),
        TOPICS[2].into(),
    ]);
    let (code, _, err) = run(a);
    assert_eq!(code, 2);
    assert!(err.contains("cut.mcap") && err.contains("byte"), "{err}");
    // Non-empty output without --force.
    let mut a = base(&out("a"));
    std::fs::create_dir_all(out("a")).unwrap();
    std::fs::write(dir.path().join("a/x"), b"x").unwrap();
    a.extend([
        "--right-topic".into(),
        TOPICS[1].into(),
        "--cloud-topic".into(),
        TOPICS[2].into(),
    ]);
    let (code, _, err) = run(a.clone());
    assert_eq!(code, 2);
    assert!(err.contains("--force"), "{err}");
    a.extend([
        "--force".into(),
        "--json".into(),
        "--every-s".into(),
        "0.5".into(),
        "--window-s".into(),
        "1".into(),
    ]);
    let (code, stdout, err) = run(a);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["captures"], expected().len());
}

#[test]
fn skip_bad_keeps_the_good_messages_and_counts_the_bad() {
    let mut msgs = messages(false);
    // Cloud message 10: row_step says more points than data holds.
    let bad = msgs
        .iter()
        .position(|m| m.topic == 2 && m.stamp_ns == T0 + 1050 * MS)
        .unwrap();
    let mut s = Ser::cdr();
    let fields = [("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)];
    msgs[bad].data = fx::pointcloud2(
        &mut s,
        split(msgs[bad].stamp_ns),
        1,
        50,
        &fields,
        false,
        12,
        600,
        &[0; 24],
    );
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("bad.mcap");
    std::fs::write(&input, write_mcap(&msgs, 4096)).unwrap();
    let err = capture_extract(&input, &dir.path().join("strict"), &options()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ExtractError::Io(_)));
    assert!(
        text.contains("bad.mcap") && text.contains("/livox/points") && text.contains("message 10"),
        "{text}"
    );
    let mut o = options();
    o.skip_bad = true;
    let r = capture_extract(&input, &dir.path().join("lenient"), &o).unwrap();
    assert_eq!(r.bad_messages, 1);
    assert_eq!(r.captures, expected().len() as u64);
    assert!(r.bad_reasons[0].contains("message 10"));
}

/// The recording of `messages` with cloud message `k` corrupt (row_step claims more points
/// than its data holds): reading fails there, after earlier captures are complete.
fn recording_with_bad_cloud(k: i64) -> Vec<u8> {
    let mut msgs = messages(false);
    let bad = msgs
        .iter()
        .position(|m| m.topic == 2 && m.stamp_ns == T0 + (k * 100 + 50) * MS)
        .unwrap();
    let fields = [("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)];
    let stamp = split(msgs[bad].stamp_ns);
    msgs[bad].data = fx::pointcloud2(
        &mut Ser::cdr(),
        stamp,
        1,
        50,
        &fields,
        false,
        12,
        600,
        &[0; 24],
    );
    write_mcap(&msgs, 4096)
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|it| {
            it.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn a_failed_extraction_leaves_nothing_and_only_a_completed_one_is_reused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    let out = dir.path().join("caps");
    // Message 40 of the clouds is bad: the captures of the first 4 s are complete by then.
    std::fs::write(&input, recording_with_bad_cloud(40)).unwrap();
    let err = capture_extract(&input, &out, &options()).unwrap_err();
    assert!(err.to_string().contains("message 40"), "{err}");
    assert!(!out.exists(), "partial output: {:?}", entries(&out));
    assert_eq!(
        entries(dir.path()),
        ["run.mcap"],
        "a staging folder was left"
    );
    // The same through dataset build: exit 2, and nothing a rerun could mistake for captures.
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/zed2i-mid70.json");
    let ds = dir.path().join("ds");
    let build = |force: bool| {
        let mut args = vec![
            "dataset".to_string(),
            "build".into(),
            "--rig".into(),
            rig.to_str().unwrap().into(),
            "--captures".into(),
            input.to_str().unwrap().into(),
            "--out".into(),
            ds.to_str().unwrap().into(),
        ];
        for (f, v) in [
            ("--left-topic", 0),
            ("--right-topic", 1),
            ("--cloud-topic", 2),
        ] {
            args.push(f.into());
            args.push(TOPICS[v].into());
        }
        args.extend(["--window-s".into(), "0.5".into(), "--quiet".into()]);
        if force {
            args.push("--force".into());
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        cli(&refs)
    };
    let (code, _, stderr) = build(false);
    assert_eq!(code, 2, "{stderr}");
    assert!(entries(&dir.path().join("ds-captures")).is_empty());
    // A rerun on the repaired recording works, and marks its extraction complete.
    std::fs::write(&input, write_mcap(&messages(false), 4096)).unwrap();
    let r = capture_extract(&input, &out, &options()).unwrap();
    assert_eq!(r.captures, expected().len() as u64);
    assert!(entries(&out).contains(&"extraction.json".to_string()));
    check_captures(&out);
    build(false);
    let (_, _, again) = build(false);
    assert!(again.contains("reusing the captures"), "{again}");
    // Another recording at the same path is not mistaken for the extracted one.
    let mut other = messages(false);
    other.truncate(other.len() / 2);
    std::fs::write(&input, write_mcap(&other, 4096)).unwrap();
    let (code, _, stderr) = build(false);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("another recording"), "{stderr}");
    // A captures folder without the marker is not reused either.
    std::fs::remove_file(dir.path().join("ds-captures").join("extraction.json")).unwrap();
    let (code, _, stderr) = build(false);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("no completed extraction"), "{stderr}");
    let (_, _, forced) = build(true);
    assert!(!forced.contains("reusing"), "{forced}");
    assert!(
        dir.path()
            .join("ds-captures")
            .join("extraction.json")
            .exists()
    );
}

#[test]
fn livox_custom_clouds_keep_point_times_and_lines() {
    // Left images at 2 Hz; CustomMsg scans at 10 Hz whose timebase is 3 ms before the stamp.
    let mut msgs = Vec::new();
    for k in 0..10_i64 {
        let l = T0 + k * 500 * MS;
        msgs.push(Msg {
            topic: 0,
            stamp_ns: l,
            log_ns: l as u64,
            data: fx::image(&mut Ser::cdr(), split(l), 4, 3, "rgb8", 12, &pixels(k, 0)),
        });
    }
    let scan = |k: i64| -> Vec<(u32, f32, f32, f32, u8, u8, u8)> {
        (0..3)
            .map(|i| {
                (
                    i * 1000,
                    k as f32,
                    i as f32,
                    0.5,
                    10,
                    0,
                    (i + k as u32) as u8 % 6,
                )
            })
            .collect()
    };
    for k in 0..50_i64 {
        let c = T0 + k * 100 * MS + 20 * MS;
        let base = (c - 3 * MS) as u64;
        msgs.push(Msg {
            topic: 1,
            stamp_ns: c,
            log_ns: c as u64,
            data: fx::livox(&mut Ser::cdr(), split(c), base, &scan(k)),
        });
    }
    msgs.sort_by_key(|m| m.log_ns);
    let topics = [
        ("/cam/left", "sensor_msgs/msg/Image", fx::image_def(false)),
        (
            "/livox/lidar",
            "livox_ros_driver2/msg/CustomMsg",
            fx::livox_def(false),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("livox.mcap");
    std::fs::write(&input, write_mcap_topics(&topics, &msgs, 4096)).unwrap();
    let o = ExtractOptions {
        left_topic: Some("/cam/left".into()),
        cloud_topic: Some("/livox/lidar".into()),
        window_s: 0.4,
        ..ExtractOptions::default()
    };
    let out = dir.path().join("captures");
    let r = capture_extract(&input, &out, &o).unwrap();
    assert_eq!(r.captures, 10);
    // Capture 3 (stamp 1.5 s): scans stamped in [1.3, 1.7) s are k = 13 … 16.
    let (c, _) = read_cloud(&out.join("000003/cloud.pcd")).unwrap();
    assert_eq!(c.len(), 4 * 3);
    let s = T0 + 1500 * MS;
    for (j, k) in (13..17_i64).enumerate() {
        for i in 0..3_usize {
            let n = 3 * j + i;
            let p = scan(k)[i];
            assert_eq!(c.xyz_m()[n], [p.1, p.2, p.3]);
            assert_eq!(c.ring().unwrap()[n], u16::from(p.6));
            let t = T0 + k * 100 * MS + 17 * MS + i64::from(p.0);
            assert!((c.time_s().unwrap()[n] - (t - s) as f64 * 1e-9).abs() < 1e-12);
        }
    }
}

#[test]
fn dataset_build_takes_a_recording_through_capture_extract() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    std::fs::write(&input, write_mcap(&messages(false), 4096)).unwrap();
    let out = dir.path().join("ds");
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/zed2i-mid70.json");
    let args = [
        "dataset",
        "build",
        "--rig",
        rig.to_str().unwrap(),
        "--captures",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--left-topic",
        TOPICS[0],
        "--right-topic",
        TOPICS[1],
        "--cloud-topic",
        TOPICS[2],
        "--window-s",
        "0.5",
        "--quiet",
    ];
    let (code, stdout, stderr) = cli(&args);
    // The recording's captures land beside the output, the same as `capture extract` writes.
    let extracted = dir.path().join("ds-captures");
    let mut names: Vec<String> = std::fs::read_dir(&extracted)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".json"))
        .collect();
    names.sort();
    let direct = dir.path().join("direct");
    let opts = ExtractOptions {
        window_s: 0.5,
        every_s: None,
        ..options()
    };
    let report = capture_extract(&input, &direct, &opts).unwrap();
    assert_eq!(names.len() as u64, report.captures, "{stdout}{stderr}");
    for n in &names {
        assert_eq!(
            std::fs::read(extracted.join(n).join("left.png")).unwrap(),
            std::fs::read(direct.join(n).join("left.png")).unwrap()
        );
    }
    // The 4×3 test images do not match the 1280×720 rig: every capture is skipped by name.
    assert!(
        stderr.contains("skipped capture"),
        "{code} {stdout}{stderr}"
    );
    // A second run reuses the extracted captures instead of extracting again.
    let (_, _, stderr2) = cli(&args);
    assert!(stderr2.contains("reusing the captures"), "{stderr2}");
}
