//! The points of one Livox package (LVX v1.1 and LVX2): the point layouts of the Livox SDKs'
//! data types, converted to metres with per-point times.
//!
//! LVX v1.1 packages are the SDK 1 Ethernet packets (Livox-SDK `livox_def.h`): the data type
//! fixes the record size and count (the drivers' packet table), spherical records are
//! `depth mm, theta, phi in 0.01°` with `x = r sinθ cosφ, y = r sinθ sinφ, z = r cosθ`, dual and
//! triple records hold 2 or 3 returns of one shot. LVX2 packages (SDK 2) say their length;
//! type 1 is `i32 mm ×3, reflectivity, tag`, type 2 `i16 cm ×3, reflectivity, tag`.

/// Point positions, reflectivity, tag, time and device of decoded Livox points.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LvxPoints {
    /// Positions in the LiDAR's frame (x forward, y left, z up), metres; no-returns at 0.
    pub xyz_m: Vec<[f32; 3]>,
    /// Reflectivity, 0–255.
    pub reflectivity: Vec<u8>,
    /// Livox tag (return and noise flags; 0 where the data type has none).
    pub tag: Vec<u8>,
    /// Time of each point on the device's clock, ns (package time + record index × the
    /// device's point interval; returns of one shot share it).
    pub time_ns: Vec<u64>,
    /// The device index (v1.1) or lidar id (LVX2) of each point.
    pub device: Vec<u32>,
}

impl LvxPoints {
    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.xyz_m.len()
    }

    /// Whether there are no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.xyz_m.is_empty()
    }

    /// Room for `n` more points.
    pub fn reserve(&mut self, n: usize) {
        self.xyz_m.reserve(n);
        self.reflectivity.reserve(n);
        self.tag.reserve(n);
        self.time_ns.reserve(n);
        self.device.reserve(n);
    }

    fn push(&mut self, xyz_m: [f32; 3], reflectivity: u8, tag: u8, time_ns: u64, device: u32) {
        self.xyz_m.push(xyz_m);
        self.reflectivity.push(reflectivity);
        self.tag.push(tag);
        self.time_ns.push(time_ns);
        self.device.push(device);
    }

    /// Appends `other`'s points.
    pub fn append(&mut self, other: &mut Self) {
        self.xyz_m.append(&mut other.xyz_m);
        self.reflectivity.append(&mut other.reflectivity);
        self.tag.append(&mut other.tag);
        self.time_ns.append(&mut other.time_ns);
        self.device.append(&mut other.device);
    }
}

/// The layout of an LVX v1.1 data type: bytes per record, records per package, returns per
/// record; `None` for the IMU type (6), which carries no points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct V1Layout {
    /// Bytes of one record.
    pub record_bytes: usize,
    /// Records in one package.
    pub records: usize,
    /// Returns in one record (points per record); 0 for IMU.
    pub returns: usize,
    /// Whether records are spherical.
    pub spherical: bool,
}

/// The IMU data type of LVX v1.1.
pub const V1_IMU_TYPE: u8 = 6;

/// The layout of v1.1 data type `data_type`, `None` when unknown.
#[must_use]
pub fn v1_layout(data_type: u8) -> Option<V1Layout> {
    let (record_bytes, records, returns, spherical) = match data_type {
        0 => (13, 100, 1, false),
        1 => (9, 100, 1, true),
        2 => (14, 96, 1, false),
        3 => (10, 96, 1, true),
        4 => (28, 48, 2, false),
        5 => (16, 48, 2, true),
        V1_IMU_TYPE => (24, 1, 0, false),
        7 => (42, 30, 3, false),
        8 => (22, 30, 3, true),
        _ => return None,
    };
    Some(V1Layout {
        record_bytes,
        records,
        returns,
        spherical,
    })
}

/// Time between successive records of a device type, ns (the drivers' product table: Mid-40,
/// Mid-70 and the hub sample at 100 kHz, Mid-360 at 200 kHz, the others at 240 kHz).
#[must_use]
pub fn point_interval_ns(device_type: u8) -> u64 {
    match device_type {
        0 | 1 | 4 | 5 | 6 => 10_000,
        9 => 5_000,
        _ => 4_167,
    }
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    let mut a = [0_u8; 2];
    if let Some(s) = b.get(at..at + 2) {
        a.copy_from_slice(s);
    }
    u16::from_le_bytes(a)
}

fn i16_at(b: &[u8], at: usize) -> i16 {
    u16_at(b, at).cast_signed()
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0_u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        a.copy_from_slice(s);
    }
    u32::from_le_bytes(a)
}

fn i32_at(b: &[u8], at: usize) -> i32 {
    u32_at(b, at).cast_signed()
}

fn u8_at(b: &[u8], at: usize) -> u8 {
    b.get(at).copied().unwrap_or(0)
}

/// Millimetres to metres, through f64 (a correctly rounded division) so that the result is the
/// f32 nearest to the stored value.
fn mm(v: i32) -> f32 {
    (f64::from(v) / 1000.0) as f32
}

fn spherical_m(depth_mm: u32, theta_centideg: u16, phi_centideg: u16) -> [f32; 3] {
    let r = f64::from(depth_mm) * 1e-3;
    let theta = (f64::from(theta_centideg) * 0.01).to_radians();
    let phi = (f64::from(phi_centideg) * 0.01).to_radians();
    [
        (r * theta.sin() * phi.cos()) as f32,
        (r * theta.sin() * phi.sin()) as f32,
        (r * theta.cos()) as f32,
    ]
}

/// Decodes the records of a v1.1 package into `out`. `data` must hold exactly
/// `record_bytes × records` bytes of its [`v1_layout`] (the caller checked it); `time0_ns` is the package time.
pub fn decode_v1_points(
    layout: V1Layout,
    data: &[u8],
    time0_ns: u64,
    interval_ns: u64,
    device: u32,
    out: &mut LvxPoints,
) {
    for (i, r) in data
        .chunks_exact(layout.record_bytes)
        .take(layout.records)
        .enumerate()
    {
        let t = time0_ns.saturating_add(interval_ns.saturating_mul(i as u64));
        if layout.spherical {
            // theta and phi come first in dual and triple records, depth first otherwise.
            if layout.returns == 1 {
                let xyz = spherical_m(u32_at(r, 0), u16_at(r, 4), u16_at(r, 6));
                let tag = if layout.record_bytes >= 10 {
                    u8_at(r, 9)
                } else {
                    0
                };
                out.push(xyz, u8_at(r, 8), tag, t, device);
            } else {
                let (theta, phi) = (u16_at(r, 0), u16_at(r, 2));
                for k in 0..layout.returns {
                    let at = 4 + 6 * k;
                    let xyz = spherical_m(u32_at(r, at), theta, phi);
                    out.push(xyz, u8_at(r, at + 4), u8_at(r, at + 5), t, device);
                }
            }
        } else if layout.record_bytes == 13 {
            let xyz = [mm(i32_at(r, 0)), mm(i32_at(r, 4)), mm(i32_at(r, 8))];
            out.push(xyz, u8_at(r, 12), 0, t, device);
        } else {
            for k in 0..layout.returns {
                let at = 14 * k;
                let xyz = [
                    mm(i32_at(r, at)),
                    mm(i32_at(r, at + 4)),
                    mm(i32_at(r, at + 8)),
                ];
                out.push(xyz, u8_at(r, at + 12), u8_at(r, at + 13), t, device);
            }
        }
    }
}

/// Bytes of one point of LVX2 data type `data_type`, `None` when unknown.
#[must_use]
pub fn v2_point_bytes(data_type: u8) -> Option<usize> {
    match data_type {
        1 => Some(14),
        2 => Some(8),
        _ => None,
    }
}

/// Decodes the points of an LVX2 package of `data_type` (1 or 2) into `out`; `data` holds a
/// whole number of points (the caller checked it).
pub fn decode_v2_points(
    data_type: u8,
    data: &[u8],
    time0_ns: u64,
    interval_ns: u64,
    device: u32,
    out: &mut LvxPoints,
) {
    let Some(size) = v2_point_bytes(data_type) else {
        return;
    };
    for (i, r) in data.chunks_exact(size).enumerate() {
        let t = time0_ns.saturating_add(interval_ns.saturating_mul(i as u64));
        if data_type == 1 {
            let xyz = [mm(i32_at(r, 0)), mm(i32_at(r, 4)), mm(i32_at(r, 8))];
            out.push(xyz, u8_at(r, 12), u8_at(r, 13), t, device);
        } else {
            let cm = |v: i16| (f64::from(v) / 100.0) as f32;
            let xyz = [cm(i16_at(r, 0)), cm(i16_at(r, 2)), cm(i16_at(r, 4))];
            out.push(xyz, u8_at(r, 6), u8_at(r, 7), t, device);
        }
    }
}

/// A package's 8 timestamp bytes as ns. Type 3 (PPS + GPS) holds UTC `year − 2000, month,
/// day, hour` and a u32 of microseconds into the hour (the Livox drivers' `RawLdsStampToNs`);
/// the others hold u64 ns. `None` for a type-3 date that does not exist.
#[must_use]
pub fn timestamp_ns(timestamp_type: u8, b: [u8; 8]) -> Option<u64> {
    if timestamp_type != 3 {
        return Some(u64::from_le_bytes(b));
    }
    let [year, month, day, hour, us @ ..] = b;
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) || hour > 23 {
        return None;
    }
    let days = days_from_civil(2000 + i64::from(year), i64::from(month), i64::from(day));
    let s = days * 86_400 + i64::from(hour) * 3_600;
    let ns = u64::try_from(s).ok()?.checked_mul(1_000_000_000)?;
    ns.checked_add(u64::from(u32::from_le_bytes(us)) * 1_000)
}

/// Days from 1970-01-01 to a proleptic Gregorian date (Howard Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn spherical_points_land_on_their_axes() {
        let mut out = LvxPoints::default();
        let layout = v1_layout(1).unwrap();
        let mut data = vec![0_u8; 900];
        // 2 m along z (theta 0), 3 m along x (theta 90°, phi 0), 4 m along y (90°, 90°).
        let rec = |d: u32, t: u16, p: u16| {
            let mut v = d.to_le_bytes().to_vec();
            v.extend(t.to_le_bytes());
            v.extend(p.to_le_bytes());
            v.push(7);
            v
        };
        data[..9].copy_from_slice(&rec(2000, 0, 0));
        data[9..18].copy_from_slice(&rec(3000, 9000, 0));
        data[18..27].copy_from_slice(&rec(4000, 9000, 9000));
        decode_v1_points(layout, &data, 100, 10, 0, &mut out);
        assert_eq!(out.len(), 100);
        let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(close(out.xyz_m[0], [0.0, 0.0, 2.0]));
        assert!(close(out.xyz_m[1], [3.0, 0.0, 0.0]));
        assert!(close(out.xyz_m[2], [0.0, 4.0, 0.0]));
        assert_eq!(out.reflectivity[2], 7);
        assert_eq!(&out.time_ns[..3], &[100, 110, 120]);
    }

    #[test]
    fn gps_timestamps_are_utc() {
        // 2024-03-01 13:00 UTC is 1709298000 s; plus 1.5 s into the hour.
        let mut b = [24, 3, 1, 13, 0, 0, 0, 0];
        b[4..].copy_from_slice(&1_500_000_u32.to_le_bytes());
        assert_eq!(timestamp_ns(3, b), Some(1_709_298_001_500_000_000));
        assert_eq!(timestamp_ns(3, [24, 13, 1, 0, 0, 0, 0, 0]), None);
        assert_eq!(timestamp_ns(0, 42_u64.to_le_bytes()), Some(42));
    }
}
