//! `capture extract` windows at the recording's edges, end to end on MCAP files written with the
//! `mcap` crate's writer: cloud-only windows cover the recording from its first stamp to its
//! last inclusive, windows without a message are skipped and counted, every message is
//! accounted for, and an image window running past the data says its true span.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::{bin, recording_fixtures};

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use recording_fixtures as fx;
use recording_fixtures::Ser;

const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;

/// The user's recording: three PointCloud2 messages one second apart.
const POINTS: [usize; 3] = [115_384, 120_268, 126_891];

fn split(ns: i64) -> (u32, u32) {
    ((ns / S) as u32, (ns % S) as u32)
}

/// A PointCloud2 of `n` points x y z (f32).
fn cloud(stamp_ns: i64, n: usize) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(n * 12);
    for i in 0..n {
        for v in [i as f32 * 1e-3, 1.0, 2.0] {
            bytes.extend(v.to_le_bytes());
        }
    }
    let fields = [("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)];
    fx::pointcloud2(
        &mut Ser::cdr(),
        split(stamp_ns),
        1,
        n as u32,
        &fields,
        false,
        12,
        (n * 12) as u32,
        &bytes,
    )
}

fn image(stamp_ns: i64) -> Vec<u8> {
    fx::image(&mut Ser::cdr(), split(stamp_ns), 4, 3, "mono8", 4, &[7; 12])
}

/// An MCAP of (topic index, log time, bytes) on `/velo` (PointCloud2) and `/left` (Image).
fn mcap(msgs: &[(usize, i64, Vec<u8>)]) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let topics = [
            (
                "/velo",
                "sensor_msgs/msg/PointCloud2",
                fx::pointcloud2_def(false),
            ),
            ("/left", "sensor_msgs/msg/Image", fx::image_def(false)),
        ];
        let mut ids = Vec::new();
        for (t, ty, def) in topics {
            let s = w.add_schema(ty, "ros2msg", def.as_bytes()).unwrap();
            ids.push(w.add_channel(s, t, "cdr", &BTreeMap::new()).unwrap());
        }
        for (seq, (topic, log_ns, data)) in msgs.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: ids[*topic],
                sequence: seq as u32,
                log_time: *log_ns as u64,
                publish_time: *log_ns as u64,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
    }
    out.into_inner()
}

fn users_recording(dir: &Path) -> String {
    let msgs: Vec<_> = POINTS
        .iter()
        .enumerate()
        .map(|(k, &n)| {
            let t = T0 + k as i64 * S;
            (0, t, cloud(t, n))
        })
        .collect();
    let path = dir.join("rec.mcap");
    std::fs::write(&path, mcap(&msgs)).unwrap();
    path.to_str().unwrap().into()
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn meta(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("meta.json")).unwrap()).unwrap()
}

#[test]
fn three_clouds_a_second_apart_make_three_captures_with_every_point() {
    let dir = tempfile::tempdir().unwrap();
    let input = users_recording(dir.path());
    let out = dir.path().join("ex");
    let o = out.to_str().unwrap();
    let base = [
        "capture",
        "extract",
        "--input",
        &input,
        "--out",
        o,
        "--cloud-topic",
        "/velo",
        "--window-s",
        "0.5",
        "--cloud-only",
    ];
    let (code, stdout, stderr) = run(&base);
    assert_eq!(code, 0, "{stderr}");
    let total: usize = POINTS.iter().sum();
    assert!(
        stdout.contains(&format!(
            "3 captures written to {o} ({total} points); 2 empty windows skipped"
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("cloud /velo: 3 messages: 3 used"),
        "{stdout}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    for (k, n) in POINTS.iter().enumerate() {
        let m = meta(&out.join(format!("{k:06}")));
        assert_eq!(m["cloud"]["points"], *n as u64, "capture {k}");
        assert_eq!(m["extraction"]["cloud"]["message_indices"][0], k as u64);
    }
    assert!(!out.join("000003").exists());
    // The last window is clipped to the data: it ends just after the last stamp.
    let last = meta(&out.join("000002"));
    assert_eq!(
        last["extraction"]["cloud"]["window_ns"],
        serde_json::json!([T0 + 2 * S, T0 + 2 * S + 1])
    );

    // The JSON report accounts for every message.
    let mut json = base.to_vec();
    json.extend(["--force", "--json"]);
    let (code, stdout, stderr) = run(&json);
    assert_eq!(code, 0, "{stderr}");
    let r: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(r["captures"], 3);
    assert_eq!(r["points"], total as u64);
    assert_eq!(r["empty_windows_skipped"], 2);
    let t = &r["topics"][0];
    assert_eq!(
        (t["role"].as_str(), t["topic"].as_str()),
        (Some("cloud"), Some("/velo"))
    );
    assert_eq!(
        (t["messages"].as_u64(), t["used"].as_u64()),
        (Some(3), Some(3))
    );

    // --keep-empty writes the empty windows and counts them.
    let mut keep = base.to_vec();
    keep.extend(["--force", "--keep-empty"]);
    let (code, stdout, stderr) = run(&keep);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("5 captures written"), "{stdout}");
    assert!(stdout.contains("2 empty windows written"), "{stdout}");
    assert_eq!(meta(&out.join("000001"))["cloud"]["points"], 0);
    assert_eq!(
        meta(&out.join("000004"))["cloud"]["points"],
        POINTS[2] as u64
    );
}

#[test]
fn clouds_between_windows_are_counted_and_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let input = users_recording(dir.path());
    let out = dir.path().join("ex");
    let (code, stdout, stderr) = run(&[
        "capture",
        "extract",
        "--input",
        &input,
        "--out",
        out.to_str().unwrap(),
        "--cloud-topic",
        "/velo",
        "--window-s",
        "0.5",
        "--every-s",
        "2",
        "--cloud-only",
    ]);
    assert_eq!(code, 0, "{stderr}");
    // Windows at 0 and 2 s: the cloud at 1 s falls between them.
    assert!(stdout.contains("2 captures written"), "{stdout}");
    assert!(stdout.contains("1 outside every window"), "{stdout}");
    assert!(
        stderr.contains("warning: 1 of 3 messages of cloud /velo are in no capture"),
        "{stderr}"
    );
    assert!(stderr.contains("between windows"), "{stderr}");
}

#[test]
fn an_image_window_past_the_end_holds_what_exists_and_says_its_span() {
    // Clouds at 0, 0.1 … 1.0 s; left images at 0.5 s and 1.0 s (window 1 s: ±0.5 s).
    let mut msgs: Vec<_> = (0..=10_i64)
        .map(|k| {
            let t = T0 + k * S / 10;
            (0, t, cloud(t, 10))
        })
        .collect();
    for t in [T0 + S / 2, T0 + S] {
        msgs.push((1, t, image(t)));
    }
    msgs.sort_by_key(|m| m.1);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("img.mcap");
    std::fs::write(&input, mcap(&msgs)).unwrap();
    let out = dir.path().join("ex");
    let (code, stdout, stderr) = run(&[
        "capture",
        "extract",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--cloud-topic",
        "/velo",
        "--left-topic",
        "/left",
        "--window-s",
        "1",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let r: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(r["captures"], 2);
    let last = meta(&out.join("000001"));
    // Clouds at 0.5 … 1.0 s: six messages, the window cut at the last one.
    assert_eq!(last["cloud"]["points"], 60);
    assert_eq!(
        last["extraction"]["cloud"]["window_ns"],
        serde_json::json!([T0 + S / 2, T0 + S + 1])
    );
    let first = meta(&out.join("000000"));
    assert_eq!(
        first["extraction"]["cloud"]["window_ns"],
        serde_json::json!([T0, T0 + S])
    );
    let cloud = r["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["role"] == "cloud")
        .unwrap();
    assert_eq!(
        (cloud["messages"].as_u64(), cloud["used"].as_u64()),
        (Some(11), Some(11))
    );
}
