//! Byte-exact builders of Livox LVX v1.1 and LVX2 files (layouts of livox_ros_driver's and
//! livox_ros_driver2's `lvx_file.h`), shared by the LVX and capture tests.

#![allow(dead_code)]

use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::rng::seeded;

/// One device info block.
pub struct Device {
    pub code: &'static str,
    pub id: u32,
    pub device_type: u8,
    pub extrinsic: Option<([f32; 3], [f32; 3])>,
}

/// One package: device, timestamp type and bytes, data type and the point bytes.
#[derive(Clone)]
pub struct Package {
    pub device: u32,
    pub timestamp_type: u8,
    pub timestamp: [u8; 8],
    pub data_type: u8,
    pub points: Vec<u8>,
}

fn code16(s: &str) -> [u8; 16] {
    let mut c = [0_u8; 16];
    c[..s.len()].copy_from_slice(s.as_bytes());
    c
}

/// An LVX file: `v2` picks LVX2; frames are lists of packages.
pub fn lvx_file(v2: bool, devices: &[Device], frames: &[Vec<Package>]) -> Vec<u8> {
    let mut out = b"livox_tech\0\0\0\0\0\0".to_vec();
    out.extend(if v2 { [2, 0, 0, 0] } else { [1, 1, 0, 0] });
    out.extend(0xAC0E_A767_u32.to_le_bytes());
    out.extend(50_u32.to_le_bytes());
    out.push(devices.len() as u8);
    for d in devices {
        out.extend(code16(d.code));
        out.extend(code16(""));
        if v2 {
            out.extend(d.id.to_le_bytes());
            out.push(8); // lidar type
        } else {
            out.push(d.id as u8);
        }
        out.push(d.device_type);
        let (rpy, xyz) = d.extrinsic.unwrap_or(([0.0; 3], [0.0; 3]));
        out.push(u8::from(d.extrinsic.is_some()));
        for v in rpy.iter().chain(&xyz) {
            out.extend(v.to_le_bytes());
        }
    }
    for (k, frame) in frames.iter().enumerate() {
        let mut body = Vec::new();
        for p in frame {
            if v2 {
                body.push(0); // version
                body.extend(p.device.to_le_bytes());
                body.push(8);
                body.push(p.timestamp_type);
                body.extend(p.timestamp);
                body.extend((k as u16).to_le_bytes()); // udp counter
                body.push(p.data_type);
                body.extend((p.points.len() as u32).to_le_bytes());
                body.push(k as u8);
                body.extend([0; 4]);
            } else {
                body.push(p.device as u8);
                body.push(5); // version
                body.push(1); // port
                body.push(0); // lidar index
                body.push(0); // reserved
                body.extend(0_u32.to_le_bytes()); // error code
                body.push(p.timestamp_type);
                body.push(p.data_type);
                body.extend(p.timestamp);
            }
            body.extend(&p.points);
        }
        let current = out.len() as u64;
        let next = current + 24 + body.len() as u64;
        out.extend(current.to_le_bytes());
        out.extend(next.to_le_bytes());
        out.extend((k as u64).to_le_bytes());
        out.extend(body);
    }
    out
}

/// Extended Cartesian records (data type 2, 14 bytes): mm and reflectivity, tag.
pub fn cartesian_ext(points: &[([i32; 3], u8, u8)]) -> Vec<u8> {
    let mut v = Vec::new();
    for (p, r, t) in points {
        for c in p {
            v.extend(c.to_le_bytes());
        }
        v.push(*r);
        v.push(*t);
    }
    v
}

/// Cartesian records (data type 0, 13 bytes).
pub fn cartesian(points: &[([i32; 3], u8)]) -> Vec<u8> {
    let mut v = Vec::new();
    for (p, r) in points {
        for c in p {
            v.extend(c.to_le_bytes());
        }
        v.push(*r);
    }
    v
}

/// LVX2 type 2 points (8 bytes): cm and reflectivity, tag.
pub fn half_cartesian(points: &[([i16; 3], u8, u8)]) -> Vec<u8> {
    let mut v = Vec::new();
    for (p, r, t) in points {
        for c in p {
            v.extend(c.to_le_bytes());
        }
        v.push(*r);
        v.push(*t);
    }
    v
}

/// A coordinate in mm, uniform in ±20 m.
pub fn mm(rng: &mut ChaCha8Rng) -> i32 {
    rng.random_range(-20_000..20_000)
}

/// A point as written: mm, reflectivity, time ns.
pub type TruePoint = ([i32; 3], u8, u64);

/// A Mid-70 recording: `frames` frames of `per_frame` type-2 packages (96 points each),
/// packages 96 × 10 µs apart starting at `t0_ns`. Returns the file and, per point, its
/// position in mm, reflectivity and time.
pub fn mid70(frames: usize, per_frame: usize, t0_ns: u64, seed: u64) -> (Vec<u8>, Vec<TruePoint>) {
    let mut rng = seeded(seed);
    let mut truth = Vec::new();
    let mut fr = Vec::new();
    let mut t = t0_ns;
    for _ in 0..frames {
        let mut pk = Vec::new();
        for _ in 0..per_frame {
            let pts: Vec<([i32; 3], u8, u8)> = (0..96)
                .map(|i| {
                    // Every 17th point a no-return.
                    let p = if i % 17 == 5 {
                        [0, 0, 0]
                    } else {
                        [mm(&mut rng), mm(&mut rng), mm(&mut rng)]
                    };
                    (p, rng.random::<u8>(), 0x10)
                })
                .collect();
            for (i, (p, r, _)) in pts.iter().enumerate() {
                truth.push((*p, *r, t + 10_000 * i as u64));
            }
            pk.push(Package {
                device: 0,
                timestamp_type: 0,
                timestamp: t.to_le_bytes(),
                data_type: 2,
                points: cartesian_ext(&pts),
            });
            t += 96 * 10_000;
        }
        fr.push(pk);
    }
    let dev = Device {
        code: "3GGDJ6K00100101",
        id: 0,
        device_type: 6,
        extrinsic: None,
    };
    (lvx_file(false, &[dev], &fr), truth)
}
