//! Cloud pieces (one cloud message or LiDAR frame each, with absolute per-point times) and
//! their accumulation into one capture's cloud, and the capture's `meta.json`.

use std::path::Path;

use serde::Serialize;

use super::provenance::Provenance;
use crate::cloud::PointCloud;
use crate::io::recording::lvx_packets::LvxPoints;
use crate::io::recording::ros::LivoxScan;

/// Schema id of an extracted capture's `meta.json`.
pub const CAPTURE_SCHEMA: &str = "lidarstereo/capture/v1";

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

/// An image of a capture: where it came from.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CaptureImageSource {
    /// The file written, relative to the capture folder.
    pub file: String,
    /// The topic.
    pub topic: String,
    /// The message type.
    #[serde(rename = "type")]
    pub type_name: String,
    /// The message's index among the topic's messages in the file (0-based).
    pub message_index: u64,
    /// Header stamp, ns.
    pub stamp_ns: i64,
    /// Image size `[width, height]`, pixels.
    pub size_px: [u32; 2],
}

/// The cloud of a capture: where it came from.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CaptureCloudSource {
    /// The file written, relative to the capture folder.
    pub file: String,
    /// The topic (none for LVX files).
    pub topic: Option<String>,
    /// The message type, or `lvx` / `lvx2` frames.
    #[serde(rename = "type")]
    pub type_name: String,
    /// The accumulation window `[start, end)`, ns: messages whose stamp falls in it (LVX: points
    /// whose time does).
    pub window_ns: [i64; 2],
    /// Indices of the messages (LVX: frames) accumulated, by time.
    pub message_indices: Vec<u64>,
    /// Points written, no-returns (0, 0, 0) included.
    pub points: u64,
    /// No-return points.
    pub no_return_points: u64,
    /// What the cloud's `time` field holds.
    pub time_field: String,
}

/// The recording a capture came from.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CaptureSourceFile {
    /// The path as given.
    pub path: String,
    /// `mcap`, `bag`, `lvx` or `lvx2`.
    pub format: String,
}

/// `NNNNNN/meta.json` of an extracted capture (schema `lidarstereo/capture/v1`).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CaptureMetaFile {
    /// Always `lidarstereo/capture/v1`.
    pub schema: String,
    /// Where it came from: tool, command line, input hash.
    pub provenance: Provenance,
    /// Capture number (the folder's name).
    pub capture: u32,
    /// The recording.
    pub source: CaptureSourceFile,
    /// The capture's time: the left image stamp, or the window centre without images, ns.
    pub stamp_ns: i64,
    /// Right stamp minus left stamp, ns.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stereo_skew_ns: Option<i64>,
    /// The left image.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left: Option<CaptureImageSource>,
    /// The right image.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right: Option<CaptureImageSource>,
    /// The accumulated cloud.
    pub cloud: CaptureCloudSource,
}

/// Writes `meta.json` atomically.
///
/// # Errors
/// [`super::IoError`] when it cannot be written.
pub fn write_capture_meta(path: &Path, meta: &CaptureMetaFile) -> Result<(), super::IoError> {
    let mut text =
        serde_json::to_string_pretty(meta).map_err(|e| super::IoError::Unrepresentable {
            format: "JSON",
            reason: e.to_string(),
            path: path.to_path_buf(),
        })?;
    text.push('\n');
    super::write_atomic(path, text.as_bytes())
}
