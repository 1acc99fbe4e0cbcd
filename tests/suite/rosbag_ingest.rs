//! ROS 1 bags (format 2.0) built byte for byte, with `none`, `bz2` and `lz4` chunks, read back
//! through `io::read_rosbag` and decoded with the connection records' definitions; corrupt and
//! truncated bags give errors naming the file and byte offset, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::support::recording_fixtures;
use crate::support::rng::seeded;

use std::io::Write;
use std::path::Path;

use lidarstereo::image::AnyImage;
use lidarstereo::io::ReadOptions;
use lidarstereo::io::ros::SensorMsg;
use lidarstereo::io::{read_rosbag, rosbag_topics};
use proptest::prelude::*;
use rand::RngExt;
use recording_fixtures as fx;
use recording_fixtures::Ser;

fn record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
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

fn time(ns: u64) -> [u8; 8] {
    let mut t = [0; 8];
    t[..4].copy_from_slice(&((ns / 1_000_000_000) as u32).to_le_bytes());
    t[4..].copy_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
    t
}

struct Conn {
    id: u32,
    topic: &'static str,
    type_name: &'static str,
    def: String,
}

fn connection(c: &Conn) -> Vec<u8> {
    let data = {
        let mut d = Vec::new();
        for (k, v) in [
            ("topic", c.topic.as_bytes()),
            ("type", c.type_name.as_bytes()),
            ("md5sum", b"0123456789abcdef0123456789abcdef".as_slice()),
            ("message_definition", c.def.as_bytes()),
        ] {
            d.extend(((k.len() + 1 + v.len()) as u32).to_le_bytes());
            d.extend(k.as_bytes());
            d.push(b'=');
            d.extend(v);
        }
        d
    };
    record(
        &[
            ("op", &[0x07]),
            ("conn", &c.id.to_le_bytes()),
            ("topic", c.topic.as_bytes()),
        ],
        &data,
    )
}

fn compress(kind: &str, raw: &[u8]) -> Vec<u8> {
    match kind {
        "none" => raw.to_vec(),
        "bz2" => {
            let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::default());
            e.write_all(raw).unwrap();
            e.finish().unwrap()
        }
        "lz4" => {
            let mut e = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
            e.write_all(raw).unwrap();
            let (out, r) = e.finish();
            r.unwrap();
            out
        }
        _ => unreachable!(),
    }
}

/// A bag of two chunks; messages are (conn, time ns, bytes).
fn build_bag(conns: &[Conn], msgs: &[(u32, u64, Vec<u8>)], compression: &str) -> Vec<u8> {
    let mut out = b"#ROSBAG V2.0\n".to_vec();
    let halves = msgs.split_at(msgs.len() / 2);
    let mut index_section = Vec::new();
    let mut body = Vec::new();
    for part in [halves.0, halves.1] {
        let mut raw = Vec::new();
        let mut per_conn: Vec<(u32, Vec<(u64, u32)>)> = Vec::new();
        for c in conns {
            raw.extend(connection(c));
        }
        for (conn, t, data) in part {
            let off = raw.len() as u32;
            raw.extend(record(
                &[
                    ("op", &[0x02]),
                    ("conn", &conn.to_le_bytes()),
                    ("time", &time(*t)),
                ],
                data,
            ));
            match per_conn.iter_mut().find(|(c, _)| c == conn) {
                Some((_, v)) => v.push((*t, off)),
                None => per_conn.push((*conn, vec![(*t, off)])),
            }
        }
        let chunk_pos = (out.len() + 4200 + body.len()) as u64;
        body.extend(record(
            &[
                ("op", &[0x05]),
                ("compression", compression.as_bytes()),
                ("size", &(raw.len() as u32).to_le_bytes()),
            ],
            &compress(compression, &raw),
        ));
        for (conn, entries) in &per_conn {
            let mut d = Vec::new();
            for (t, off) in entries {
                d.extend(time(*t));
                d.extend(off.to_le_bytes());
            }
            body.extend(record(
                &[
                    ("op", &[0x04]),
                    ("ver", &1_u32.to_le_bytes()),
                    ("conn", &conn.to_le_bytes()),
                    ("count", &(entries.len() as u32).to_le_bytes()),
                ],
                &d,
            ));
        }
        index_section.extend(record(
            &[
                ("op", &[0x06]),
                ("ver", &1_u32.to_le_bytes()),
                ("chunk_pos", &chunk_pos.to_le_bytes()),
                ("start_time", &time(part.first().map_or(0, |m| m.1))),
                ("end_time", &time(part.last().map_or(0, |m| m.1))),
                ("count", &(per_conn.len() as u32).to_le_bytes()),
            ],
            &[],
        ));
    }
    for c in conns {
        body.extend(connection(c));
    }
    body.extend(index_section);
    let index_pos = (13 + 4200 + body.len()) as u64;
    let mut bag_header = record(
        &[
            ("op", &[0x03]),
            ("index_pos", &index_pos.to_le_bytes()),
            ("conn_count", &(conns.len() as u32).to_le_bytes()),
            ("chunk_count", &2_u32.to_le_bytes()),
        ],
        &[],
    );
    // Pad the bag header record to 4200 bytes with spaces in its data, as rosbag does.
    let pad = 4200 - bag_header.len();
    let dl = bag_header.len() - 4;
    bag_header.truncate(dl);
    bag_header.extend((pad as u32).to_le_bytes());
    bag_header.extend(vec![b' '; pad]);
    out.extend(bag_header);
    out.extend(body);
    out
}

fn cloud(s: &mut Ser, i: u32) -> Vec<u8> {
    let mut data = Vec::new();
    for k in 0..4_u32 {
        for c in [
            i as f32 + 0.1,
            k as f32 * -0.3,
            f32::from_bits(0x3f80_0001 + k),
        ] {
            data.extend(c.to_le_bytes());
        }
        data.extend((k as f32 * 2.0).to_le_bytes());
    }
    let fields: [fx::PField; 4] = [
        ("x", 0, 7, 1),
        ("y", 4, 7, 1),
        ("z", 8, 7, 1),
        ("intensity", 12, 7, 1),
    ];
    fx::pointcloud2(s, (100 + i, 5), 1, 4, &fields, false, 16, 64, &data)
}

/// Messages: connection, time ns, bytes.
type Msgs = Vec<(u32, u64, Vec<u8>)>;

fn fixture() -> (Vec<Conn>, Msgs) {
    let conns = vec![
        Conn {
            id: 0,
            topic: "/velodyne_points",
            type_name: "sensor_msgs/PointCloud2",
            def: fx::pointcloud2_def(true),
        },
        Conn {
            id: 1,
            topic: "/camera/image_raw",
            type_name: "sensor_msgs/Image",
            def: fx::image_def(true),
        },
        Conn {
            id: 2,
            topic: "/livox/lidar",
            type_name: "livox_ros_driver/CustomMsg",
            def: fx::livox_def(true),
        },
    ];
    let t0 = 1_600_000_000_000_000_000_u64;
    let mut msgs = Vec::new();
    for i in 0..4_u32 {
        msgs.push((
            0,
            t0 + u64::from(i) * 100_000_000,
            cloud(&mut Ser::ros1(), i),
        ));
        msgs.push((
            1,
            t0 + u64::from(i) * 100_000_000 + 5,
            fx::image(
                &mut Ser::ros1(),
                (100 + i, 9),
                2,
                2,
                "mono8",
                3,
                &[1, 2, 0, 3, 4, 0],
            ),
        ));
    }
    msgs.push((
        2,
        t0 + 400_000_000,
        fx::livox(
            &mut Ser::ros1(),
            (104, 0),
            77,
            &[(0, 1.0, 2.0, 3.0, 9, 0, 1), (10, 4.0, 5.0, 6.0, 8, 0, 2)],
        ),
    ));
    (conns, msgs)
}

fn temp(bytes: &[u8]) -> tempfile::NamedTempFile {
    let f = tempfile::Builder::new().suffix(".bag").tempfile().unwrap();
    std::fs::write(f.path(), bytes).unwrap();
    f
}

#[test]
fn bags_round_trip_with_every_chunk_compression() {
    let (conns, msgs) = fixture();
    for compression in ["none", "bz2", "lz4"] {
        let bag = build_bag(&conns, &msgs, compression);
        let f = temp(&bag);
        let read: Vec<_> = read_rosbag(f.path(), None, ReadOptions::default())
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(read.len(), msgs.len(), "{compression}");
        for (m, (_, t, data)) in read.iter().zip(&msgs) {
            assert_eq!(m.log_time_ns, *t);
            assert_eq!(&m.data, data);
            let s = m
                .topic
                .decoder()
                .unwrap()
                .decode_sensor(&m.data, f.path(), &m.topic.name)
                .unwrap();
            match s {
                SensorMsg::Cloud(h, c) => {
                    let i = m.index as u32;
                    assert_eq!(h.stamp.sec, i64::from(100 + i));
                    assert_eq!(c.xyz_m()[3][2].to_bits(), 0x3f80_0004);
                    assert_eq!(c.xyz_m()[0][0], i as f32 + 0.1);
                    assert_eq!(c.intensity().unwrap()[2], 4.0);
                }
                SensorMsg::Image(h, AnyImage::Gray8(img)) => {
                    assert_eq!(img.as_slice(), &[1, 2, 3, 4]);
                    assert_eq!(h.stamp.nanosec, 9);
                }
                SensorMsg::Livox(l) => {
                    assert_eq!(l.timebase_ns, 77);
                    assert_eq!(l.cloud.ring().unwrap(), &[1, 2]);
                    assert_eq!(l.cloud.xyz_m()[1], [4.0, 5.0, 6.0]);
                }
                other => panic!("{other:?}"),
            }
        }
        let topics = rosbag_topics(f.path()).unwrap();
        assert_eq!(topics.len(), 3);
        let v = &topics[2];
        assert_eq!(v.name, "/velodyne_points");
        assert_eq!(v.messages, 4);
        assert_eq!(v.type_name, "sensor_msgs/PointCloud2");
        assert_eq!(v.start_ns, Some(1_600_000_000_000_000_000));
        assert_eq!(v.end_ns, Some(1_600_000_000_300_000_000));
        let only: Vec<_> = read_rosbag(
            f.path(),
            Some(&["/livox/lidar".into()]),
            ReadOptions::default(),
        )
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
        assert_eq!(only.len(), 1);
    }
}

#[test]
fn corrupt_bags_name_file_and_offset() {
    let (conns, msgs) = fixture();
    let bag = build_bag(&conns, &msgs, "bz2");
    // Chunk data length past the end of the file.
    let chunk = bag.windows(13).position(|w| w == b"compression=b").unwrap();
    let mut bad = bag.clone();
    let hl_at = bag[..chunk].windows(3).rposition(|w| w == b"op=").unwrap() - 8;
    let hl = u32::from_le_bytes(bad[hl_at..hl_at + 4].try_into().unwrap()) as usize;
    let dl_at = hl_at + 4 + hl;
    bad[dl_at..dl_at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let f = temp(&bad);
    let e = read_rosbag(f.path(), None, ReadOptions::default())
        .unwrap()
        .find_map(Result::err)
        .unwrap()
        .to_string();
    assert!(
        e.contains(&format!("byte {hl_at}")) && e.contains("past the end") || e.contains("claims"),
        "{e}"
    );
    assert!(e.contains(&f.path().display().to_string()), "{e}");
    // Truncated inside the second chunk: skip_bad keeps the first chunk's messages.
    let second = bag.windows(12).rposition(|w| w == b"compression=").unwrap();
    let f = temp(&bag[..second + 40]);
    let mut r = read_rosbag(f.path(), None, ReadOptions { skip_bad: true }).unwrap();
    let kept = r.by_ref().filter_map(Result::ok).count();
    assert_eq!(kept, msgs.len() / 2);
    assert!(r.report.stopped_by.as_deref().unwrap().contains("byte"));
    // Not a bag.
    let f = temp(b"#ROSBAG V1.2\n");
    assert!(read_rosbag(f.path(), None, ReadOptions::default()).is_err());
}

fn read_everything(path: &Path) {
    if let Ok(r) = read_rosbag(path, None, ReadOptions { skip_bad: true }) {
        for m in r.flatten() {
            if let Ok(d) = m.topic.decoder() {
                let _ = d.decode_sensor(&m.data, path, &m.topic.name);
            }
        }
    }
    let _ = rosbag_topics(path);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn corrupt_bags_never_panic(seed in any::<u64>(), n in 1_usize..6, which in 0_usize..3) {
        let (conns, msgs) = fixture();
        let mut bag = build_bag(&conns, &msgs, ["none", "bz2", "lz4"][which]);
        let mut rng = seeded(seed);
        for _ in 0..n {
            let at = rng.random_range(0..bag.len());
            bag[at] = rng.random::<u8>();
        }
        read_everything(temp(&bag).path());
    }

    #[test]
    fn truncated_bags_never_panic(frac in 0.0_f64..1.0) {
        let (conns, msgs) = fixture();
        let bag = build_bag(&conns, &msgs, "none");
        read_everything(temp(&bag[..(bag.len() as f64 * frac) as usize]).path());
    }
}
