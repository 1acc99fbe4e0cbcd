//! The capture folder's `meta.json`: what each capture holds and where it came from.

use std::path::Path;

use serde::Serialize;

use crate::io::{IoError, Provenance, write_atomic};

/// Schema id of an extracted capture's `meta.json`.
pub const CAPTURE_SCHEMA: &str = "lidarstereo/capture/v1";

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
/// [`IoError`] when it cannot be written.
pub fn write_capture_meta(path: &Path, meta: &CaptureMetaFile) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(meta).map_err(|e| IoError::Unrepresentable {
        format: "JSON",
        reason: e.to_string(),
        path: path.to_path_buf(),
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
