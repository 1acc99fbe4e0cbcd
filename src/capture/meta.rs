//! The capture folder's `meta.json` (schema `lidarstereo/capture/v1`): one type for every
//! writer and reader. The common part says when the capture was taken, what the cloud's `time`
//! field counts from and what wrote it; a writer adds the section only it knows (`extraction`:
//! the recording, topics and window; `synth`: the scene and the run's options).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::io::{IoError, Provenance, write_atomic};

/// Schema id of a capture's `meta.json`.
pub const CAPTURE_SCHEMA: &str = "lidarstereo/capture/v1";

/// Schema id `synth field` and `synth calib` wrote before the one schema; still read.
pub const OLD_SYNTH_CAPTURE_SCHEMA: &str = "lidarstereo/synth-capture/v1";

/// An image of a capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureImage {
    /// The file, relative to the capture folder.
    pub file: String,
    /// Exposure time, ns (on the clock of the capture's `stamp_ns`).
    pub stamp_ns: i64,
    /// Image size `[width, height]`, pixels.
    pub size_px: [u32; 2],
}

/// The cloud of a capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureCloud {
    /// The file, relative to the capture folder.
    pub file: String,
    /// What the cloud's per-point `time` field counts from: it holds seconds after this, ns.
    pub time_origin_ns: i64,
    /// Points written, no-returns (0, 0, 0) included.
    pub points: u64,
    /// No-return points.
    pub no_return_points: u64,
}

/// The recording a capture was extracted from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureSourceFile {
    /// The path as given.
    pub path: String,
    /// `mcap`, `bag`, `lvx` or `lvx2`.
    pub format: String,
}

/// The message an extracted image came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureImageSource {
    /// The topic.
    pub topic: String,
    /// The message type.
    #[serde(rename = "type")]
    pub type_name: String,
    /// The message's index among the topic's messages in the file (0-based).
    pub message_index: u64,
}

/// The messages an extracted cloud was accumulated from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureCloudSource {
    /// The topic (none for LVX files).
    pub topic: Option<String>,
    /// The message type, or `lvx` / `lvx2` frames.
    #[serde(rename = "type")]
    pub type_name: String,
    /// The accumulation window `[start, end)`, ns, clipped to the cloud data (a window running
    /// past the recording's first or last cloud says where the data stops): messages whose stamp
    /// falls in it (LVX: points whose time does).
    pub window_ns: [i64; 2],
    /// Indices of the messages (LVX: frames) accumulated, by time.
    pub message_indices: Vec<u64>,
}

/// What only extraction from a recording knows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CaptureExtraction {
    /// The recording.
    pub source: CaptureSourceFile,
    /// Where the left image came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<CaptureImageSource>,
    /// Where the right image came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<CaptureImageSource>,
    /// Where the cloud came from.
    pub cloud: CaptureCloudSource,
}

/// `NNNNNN/meta.json` of a capture (schema `lidarstereo/capture/v1`). `S` is the type of the
/// `synth` section: `synth` writes its own; readers below it take it as plain JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[schemars(rename = "CaptureMeta")]
pub struct CaptureMeta<S = serde_json::Value> {
    /// Always `lidarstereo/capture/v1`.
    pub schema: String,
    /// What wrote it: tool, command line, input hashes.
    pub provenance: Provenance,
    /// Capture number (the folder's name).
    pub capture: u32,
    /// The capture's time: the left image's stamp, or the window centre without images, ns.
    pub stamp_ns: i64,
    /// Right stamp minus left stamp, ns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stereo_skew_ns: Option<i64>,
    /// The left image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<CaptureImage>,
    /// The right image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<CaptureImage>,
    /// The cloud.
    pub cloud: CaptureCloud,
    /// Written by `capture extract`: the recording and its messages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extraction: Option<CaptureExtraction>,
    /// Written by `synth`: the scene and the run's options.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synth: Option<S>,
}

/// Writes `meta.json` atomically (pretty JSON and a final newline).
///
/// # Errors
/// [`IoError`] when it cannot be written.
pub fn write_capture_meta<S: Serialize>(path: &Path, meta: &CaptureMeta<S>) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(meta).map_err(|e| IoError::Unrepresentable {
        format: "JSON",
        reason: e.to_string(),
        path: path.to_path_buf(),
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

const FORMAT: &str = "capture meta.json";

/// Reads a capture's `meta.json`: schema `lidarstereo/capture/v1`, or the older
/// `lidarstereo/synth-capture/v1` of `synth`, converted (its scene and options become the
/// `synth` section).
///
/// # Errors
/// [`IoError::Os`] when it cannot be read, [`IoError::Format`] when it is not such a file.
pub fn read_capture_meta(path: &Path) -> Result<CaptureMeta, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    capture_meta_from_json(&bytes, path)
}

/// [`read_capture_meta`] on bytes already read (`path` names them in errors).
///
/// # Errors
/// [`IoError::Format`] when they are not a capture's `meta.json`.
pub fn capture_meta_from_json(bytes: &[u8], path: &Path) -> Result<CaptureMeta, IoError> {
    let bad = |reason: String| IoError::format(FORMAT, path, None, reason);
    let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| bad(e.to_string()))?;
    match value.get("schema").and_then(serde_json::Value::as_str) {
        Some(CAPTURE_SCHEMA) => serde_json::from_value(value).map_err(|e| bad(e.to_string())),
        Some(OLD_SYNTH_CAPTURE_SCHEMA) => {
            let old: OldSynthMeta =
                serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
            Ok(old.into_meta())
        }
        Some(other) => Err(bad(format!("schema is {other}, expected {CAPTURE_SCHEMA}"))),
        None => Err(bad("no \"schema\" field".into())),
    }
}

/// The `lidarstereo/synth-capture/v1` layout, for reading only.
#[derive(Deserialize)]
struct OldSynthMeta {
    provenance: Provenance,
    kind: String,
    capture: u32,
    camera_time_s: f64,
    lidar_window_s: [f64; 2],
    scene_from_left: serde_json::Value,
    image_size_px: [u32; 2],
    cloud_points: [u64; 2],
    #[serde(default)]
    field: Option<serde_json::Value>,
    #[serde(default)]
    calib: Option<serde_json::Value>,
}

fn seconds_to_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

impl OldSynthMeta {
    /// Synth wrote left.png, right.png and cloud.pcd, both images at `camera_time_s`, and the
    /// cloud's `time` field in seconds on the LiDAR clock (whose zero is its origin).
    fn into_meta(self) -> CaptureMeta {
        let stamp_ns = seconds_to_ns(self.camera_time_s);
        let image = |file: &str| CaptureImage {
            file: file.into(),
            stamp_ns,
            size_px: self.image_size_px,
        };
        let mut synth = serde_json::Map::new();
        synth.insert("kind".into(), self.kind.clone().into());
        synth.insert("scene_from_left".into(), self.scene_from_left.clone());
        synth.insert("lidar_window_s".into(), self.lidar_window_s.to_vec().into());
        if let Some(f) = &self.field {
            synth.insert("field".into(), f.clone());
        }
        if let Some(c) = &self.calib {
            synth.insert("calib".into(), c.clone());
        }
        CaptureMeta {
            schema: CAPTURE_SCHEMA.into(),
            provenance: self.provenance,
            capture: self.capture,
            stamp_ns,
            stereo_skew_ns: None,
            left: Some(image("left.png")),
            right: Some(image("right.png")),
            cloud: CaptureCloud {
                file: "cloud.pcd".into(),
                time_origin_ns: 0,
                points: self.cloud_points[0],
                no_return_points: self.cloud_points[1],
            },
            extraction: None,
            synth: Some(serde_json::Value::Object(synth)),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // test code: failures should panic
    use super::*;

    #[test]
    fn the_bundled_old_synth_meta_is_read() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data-samples/orchard/captures/000000/meta.json");
        let meta = read_capture_meta(&path).unwrap();
        assert_eq!(meta.schema, CAPTURE_SCHEMA);
        assert_eq!(meta.capture, 0);
        assert_eq!(meta.stamp_ns, 0);
        assert_eq!(meta.cloud.points, 100_000);
        assert_eq!(meta.cloud.no_return_points, 53_961);
        assert_eq!(meta.left.unwrap().size_px, [1280, 720]);
        let synth = meta.synth.unwrap();
        assert_eq!(synth["kind"], "field");
        assert_eq!(synth["lidar_window_s"][1], 1.0);
        assert_eq!(synth["field"]["seed"], 1);
    }

    #[test]
    fn a_meta_reads_back_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("meta.json");
        let meta: CaptureMeta = CaptureMeta {
            schema: CAPTURE_SCHEMA.into(),
            provenance: Provenance::default(),
            capture: 3,
            stamp_ns: 1_700_000_000_000_000_000,
            stereo_skew_ns: Some(4_000_000),
            left: None,
            right: None,
            cloud: CaptureCloud {
                file: "cloud.pcd".into(),
                time_origin_ns: 1_700_000_000_000_000_000,
                points: 10,
                no_return_points: 2,
            },
            extraction: None,
            synth: None,
        };
        write_capture_meta(&path, &meta).unwrap();
        assert_eq!(read_capture_meta(&path).unwrap(), meta);
    }

    #[test]
    fn other_schemas_are_refused() {
        let e = capture_meta_from_json(br#"{"schema": "lidarstereo/rig/v1"}"#, Path::new("m.json"))
            .unwrap_err();
        assert!(e.to_string().contains("lidarstereo/rig/v1"), "{e}");
    }
}
