//! File formats: PCD decode/encode (binary, binary_compressed) and decode (ascii) of the
//! synthetic 300k-point scan, its PLY (binary little-endian) and KITTI .bin decode, KITTI 16-bit PNG disparity write + read and PFM encode + parse of its 1280×720
//! disparity truth, an MCAP recording (1 s: 10 PointCloud2 of 30k points and 10 rgb8
//! 1280×720 images, ROS 2 CDR, chunked, uncompressed) read and decoded, and a Mid-70 LVX v1.1
//! file (1 s: 10 frames, ~100k points) decoded from memory, and `capture extract` of that MCAP
//! recording (pairing, cloud windows, writing the captures). Recordings are built in the bench
//! with the tests' byte-exact builders.
//! Run: `cargo bench --bench io` (add `-- --quick` for a fast look).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
#[path = "../tests/support/lvx_fixtures.rs"]
mod lvx_fixtures;
#[path = "../tests/support/recording_fixtures.rs"]
mod recording_fixtures;
#[path = "../tests/support/rng.rs"]
mod rng;

use std::collections::BTreeMap;
use std::hint::black_box;
use std::io::Cursor;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lidarstereo::capture::{ExtractOptions, capture_extract};
use lidarstereo::io::LvxReader;
use lidarstereo::io::ReadOptions;
use lidarstereo::io::read_mcap;
use lidarstereo::io::ros::SensorMsg;
use lidarstereo::io::{
    KittiOverflow, PcdEncoding, PlyEncoding, decode_kitti_bin, decode_pcd, decode_ply,
    disparity_from_pfm, encode_kitti_bin, encode_pcd, encode_pfm_disparity, encode_ply, parse_pfm,
    read_kitti_disparity, write_kitti_disparity,
};
use recording_fixtures::{PField, Ser};

fn pcd(c: &mut Criterion) {
    let cloud = &common::capture().cloud;
    let mut g = c.benchmark_group("io/pcd_300k");
    for (name, enc) in [
        ("binary", PcdEncoding::Binary),
        ("binary_compressed", PcdEncoding::BinaryCompressed),
    ] {
        let bytes = encode_pcd(cloud, enc).unwrap();
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(format!("decode_{name}"), |b| {
            b.iter(|| decode_pcd(black_box(&bytes), Path::new("mem.pcd")).unwrap());
        });
        g.bench_function(format!("encode_{name}"), |b| {
            b.iter(|| encode_pcd(black_box(cloud), enc).unwrap());
        });
    }
    // The other readers, on the same points: ASCII PCD (what many tools write), PLY, KITTI .bin.
    let ascii = encode_pcd(cloud, PcdEncoding::Ascii).unwrap();
    g.throughput(Throughput::Bytes(ascii.len() as u64));
    g.bench_function("decode_ascii", |b| {
        b.iter(|| decode_pcd(black_box(&ascii), Path::new("mem.pcd")).unwrap());
    });
    g.finish();
    let mut g = c.benchmark_group("io/cloud_300k");
    let ply = encode_ply(cloud, PlyEncoding::BinaryLittleEndian);
    g.throughput(Throughput::Bytes(ply.len() as u64));
    g.bench_function("decode_ply_binary_little_endian", |b| {
        b.iter(|| decode_ply(black_box(&ply), Path::new("mem.ply")).unwrap());
    });
    let bin = encode_kitti_bin(cloud);
    g.throughput(Throughput::Bytes(bin.len() as u64));
    g.bench_function("decode_kitti_bin", |b| {
        b.iter(|| decode_kitti_bin(black_box(&bin), Path::new("mem.bin")).unwrap());
    });
    g.finish();
}

fn disparity(c: &mut Criterion) {
    let d = &common::capture().disparity.disparity_px;
    let px = u64::from(d.width()) * u64::from(d.height());
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("d.png");
    let mut g = c.benchmark_group("io/disparity_1280x720");
    g.throughput(Throughput::Elements(px));
    g.bench_function("kitti_png_write_read", |b| {
        b.iter(|| {
            write_kitti_disparity(&png, black_box(d), KittiOverflow::Drop).unwrap();
            read_kitti_disparity(&png).unwrap()
        });
    });
    g.bench_function("pfm_encode_parse", |b| {
        b.iter(|| {
            let bytes = encode_pfm_disparity(black_box(d));
            let p = Path::new("mem.pfm");
            disparity_from_pfm(parse_pfm(&bytes, p).unwrap(), p).unwrap()
        });
    });
    g.finish();
}

/// A ROS 2 MCAP recording of 1 s: 10 clouds of 30k points (x y z intensity, f32) and 10 rgb8
/// images of 1280×720, interleaved by time.
fn mcap_recording() -> Vec<u8> {
    let xyz = common::cloud_xyz_m();
    let fields: [PField; 4] = [
        ("x", 0, 7, 1),
        ("y", 4, 7, 1),
        ("z", 8, 7, 1),
        ("intensity", 12, 7, 1),
    ];
    let left = &common::capture().left;
    let img: Vec<u8> = left.as_slice().iter().flatten().copied().collect();
    let (w, h) = (left.width(), left.height());
    let mut out = Cursor::new(Vec::new());
    {
        let mut wr = mcap::WriteOptions::new()
            .compression(None)
            .profile("ros2")
            .create(&mut out)
            .unwrap();
        let pc = wr
            .add_schema(
                "sensor_msgs/msg/PointCloud2",
                "ros2msg",
                recording_fixtures::pointcloud2_def(false).as_bytes(),
            )
            .unwrap();
        let im = wr
            .add_schema(
                "sensor_msgs/msg/Image",
                "ros2msg",
                recording_fixtures::image_def(false).as_bytes(),
            )
            .unwrap();
        let pc = wr
            .add_channel(pc, "/livox/points", "cdr", &BTreeMap::new())
            .unwrap();
        let im = wr
            .add_channel(im, "/left/image_raw", "cdr", &BTreeMap::new())
            .unwrap();
        let t0 = 1_700_000_000_000_000_000_u64;
        for k in 0..10u32 {
            let t = t0 + u64::from(k) * 100_000_000;
            let chunk = &xyz[(k as usize * 30_000)..((k as usize + 1) * 30_000).min(xyz.len())];
            let mut data = Vec::with_capacity(chunk.len() * 16);
            for p in chunk {
                for v in [p[0], p[1], p[2], 10.0] {
                    data.extend(v.to_le_bytes());
                }
            }
            let n = u32::try_from(chunk.len()).unwrap();
            let cloud = recording_fixtures::pointcloud2(
                &mut Ser::cdr(),
                (k, 0),
                1,
                n,
                &fields,
                false,
                16,
                16 * n,
                &data,
            );
            let image =
                recording_fixtures::image(&mut Ser::cdr(), (k, 0), w, h, "rgb8", 3 * w, &img);
            for (seq, (ch, bytes)) in [(pc, cloud), (im, image)].into_iter().enumerate() {
                let header = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: 2 * k + u32::try_from(seq).unwrap(),
                    log_time: t,
                    publish_time: t,
                };
                wr.write_to_known_channel(&header, &bytes).unwrap();
            }
        }
        wr.finish().unwrap();
    }
    out.into_inner()
}

fn recordings(c: &mut Criterion) {
    let bytes = mcap_recording();
    let file = tempfile::Builder::new().suffix(".mcap").tempfile().unwrap();
    std::fs::write(file.path(), &bytes).unwrap();
    let path = file.path().to_path_buf();
    let mut g = c.benchmark_group("io/recording");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("mcap_1s_read_decode", |b| {
        b.iter(|| {
            let mut points = 0usize;
            for m in read_mcap(&path, None, ReadOptions::default()).unwrap() {
                let m = m.unwrap();
                let msg = m
                    .topic
                    .decoder()
                    .unwrap()
                    .decode_sensor(&m.data, &path, &m.topic.name)
                    .unwrap();
                if let SensorMsg::Cloud(_, cloud) = msg {
                    points += cloud.len();
                }
            }
            assert_eq!(points, 300_000);
            points
        });
    });

    let (lvx, truth) = lvx_fixtures::mid70(10, 105, 1_000_000_000, 7);
    g.throughput(Throughput::Bytes(lvx.len() as u64));
    g.bench_function("lvx_mid70_1s_decode", |b| {
        b.iter(|| {
            let r = LvxReader::new(
                Cursor::new(black_box(&lvx)),
                lvx.len() as u64,
                Path::new("mem.lvx"),
                ReadOptions::default(),
            )
            .unwrap();
            let points: usize = r.map(|f| f.unwrap().points.len()).sum();
            assert_eq!(points, truth.len());
            points
        });
    });
    g.finish();
}

/// `capture extract` of the 1 s MCAP recording: two captures (one every 0.5 s), each with its
/// left image and the clouds of a 0.2 s window, written to a folder.
fn extract(c: &mut Criterion) {
    let bytes = mcap_recording();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("run.mcap");
    std::fs::write(&input, &bytes).unwrap();
    let out = dir.path().join("out");
    let opts = ExtractOptions {
        left_topic: Some("/left/image_raw".into()),
        cloud_topic: Some("/livox/points".into()),
        window_s: 0.2,
        every_s: Some(0.5),
        force: true,
        ..ExtractOptions::default()
    };
    let mut g = c.benchmark_group("io/extract");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("capture_extract_mcap_1s", |b| {
        b.iter(|| {
            let r = capture_extract(&input, &out, &opts).unwrap();
            assert!(r.captures > 0);
            r
        });
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion(20);
    targets = pcd, disparity, recordings, extract
}
criterion_main!(benches);
