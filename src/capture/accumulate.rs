//! Cloud pieces (one cloud message or LiDAR frame each, with absolute per-point times) and
//! their accumulation over a window into one capture's cloud.

use crate::cloud::PointCloud;
use crate::io::LvxPoints;
use crate::io::ros::LivoxScan;

/// Per-point times above this many seconds are taken as absolute (epoch-based) stamps, below
/// it as offsets from the message stamp (drivers differ: livox_ros_driver2 writes absolute ns,
/// Velodyne and Ouster drivers offsets).
const ABSOLUTE_TIME_S: f64 = 1e6;

/// One cloud message or frame, ready to accumulate.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudPiece {
    /// Positions, metres.
    pub xyz_m: Vec<[f32; 3]>,
    /// Intensity (reflectivity), if the source has it.
    pub intensity: Option<Vec<f32>>,
    /// Ring (laser line), if the source has it.
    pub ring: Option<Vec<u16>>,
    /// Absolute time of each point, ns.
    pub time_ns: Vec<i64>,
    /// Whether points are cut to the window one by one (LVX frames); messages are taken whole.
    pub cut_points: bool,
}

fn seconds_to_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

impl CloudPiece {
    /// A PointCloud2 message stamped `stamp_ns`: per-point times are absolute when they look
    /// like epoch seconds, else offsets from the stamp; without them every point has the stamp.
    #[must_use]
    pub fn from_cloud(cloud: &PointCloud, stamp_ns: i64) -> Self {
        let time_ns = match cloud.time_s() {
            Some(t) if t.iter().any(|v| v.abs() >= ABSOLUTE_TIME_S) => {
                t.iter().map(|&v| seconds_to_ns(v)).collect()
            }
            Some(t) => t
                .iter()
                .map(|&v| stamp_ns.saturating_add(seconds_to_ns(v)))
                .collect(),
            None => vec![stamp_ns; cloud.len()],
        };
        Self {
            xyz_m: cloud.xyz_m().to_vec(),
            intensity: cloud.intensity().map(<[f32]>::to_vec),
            ring: cloud.ring().map(<[u16]>::to_vec),
            time_ns,
            cut_points: false,
        }
    }

    /// A Livox CustomMsg: point times are `timebase + offset_time`.
    #[must_use]
    pub fn from_livox(scan: &LivoxScan) -> Self {
        let base = i64::try_from(scan.timebase_ns).unwrap_or(i64::MAX);
        let mut p = Self::from_cloud(&scan.cloud, 0);
        if let Some(t) = scan.cloud.time_s() {
            p.time_ns = t
                .iter()
                .map(|&v| base.saturating_add(seconds_to_ns(v)))
                .collect();
        }
        p
    }

    /// An LVX frame: intensity = reflectivity, points cut to the window by their own times.
    #[must_use]
    pub fn from_lvx(points: LvxPoints) -> Self {
        Self {
            xyz_m: points.xyz_m,
            intensity: Some(points.reflectivity.iter().map(|&r| f32::from(r)).collect()),
            ring: None,
            time_ns: points
                .time_ns
                .iter()
                .map(|&t| i64::try_from(t).unwrap_or(i64::MAX))
                .collect(),
            cut_points: true,
        }
    }
}

/// Concatenates `pieces` (in the order given) into one cloud whose `time_s` is seconds after
/// `stamp_ns`; points of `cut_points` pieces outside `[lo, hi)` are left out. Intensity and ring
/// are kept when every piece has them.
///
/// # Errors
/// A reason when the cloud cannot be assembled (more than `u32::MAX` points).
pub fn accumulate(
    pieces: &[&CloudPiece],
    [lo, hi]: [i64; 2],
    stamp_ns: i64,
) -> Result<PointCloud, String> {
    let all_intensity = pieces.iter().all(|p| p.intensity.is_some());
    let all_ring = pieces.iter().all(|p| p.ring.is_some());
    let n: usize = pieces.iter().map(|p| p.xyz_m.len()).sum();
    let mut xyz = Vec::with_capacity(n);
    let mut intensity = Vec::with_capacity(if all_intensity { n } else { 0 });
    let mut ring = Vec::with_capacity(if all_ring { n } else { 0 });
    let mut time = Vec::with_capacity(n);
    for p in pieces {
        for (i, (&q, &t)) in p.xyz_m.iter().zip(&p.time_ns).enumerate() {
            if p.cut_points && !(lo..hi).contains(&t) {
                continue;
            }
            xyz.push(q);
            time.push(t.saturating_sub(stamp_ns) as f64 * 1e-9);
            if let (true, Some(v)) = (all_intensity, &p.intensity) {
                intensity.push(v.get(i).copied().unwrap_or(0.0));
            }
            if let (true, Some(v)) = (all_ring, &p.ring) {
                ring.push(v.get(i).copied().unwrap_or(0));
            }
        }
    }
    let w = u32::try_from(xyz.len()).map_err(|_| format!("{} points exceed u32", xyz.len()))?;
    PointCloud::try_new(
        xyz,
        all_intensity.then_some(intensity),
        Some(time),
        all_ring.then_some(ring),
        w,
        1,
    )
    .map_err(|e| e.to_string())
}
