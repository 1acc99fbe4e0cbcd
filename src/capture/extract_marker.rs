//! The completion marker of an extraction (`extraction.json`, schema
//! `lidarstereo/capture-extraction/v1`): written last, so its presence says every capture is
//! whole, and its recording hash says which recording they came from.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::io::{IoError, Provenance, sha256_file, write_atomic};

/// Schema id of the completion marker.
pub const EXTRACTION_MARKER_SCHEMA: &str = "lidarstereo/capture-extraction/v1";
/// File name of the completion marker, at the captures folder's root.
pub const EXTRACTION_MARKER_NAME: &str = "extraction.json";
/// The largest marker read back, bytes (it holds a few hashes and a command line).
const MAX_MARKER_BYTES: u64 = 1 << 20;

/// `extraction.json`: a finished extraction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExtractionMarker {
    /// Always `lidarstereo/capture-extraction/v1`.
    pub schema: String,
    /// Tool, command line and the recording's hash.
    pub provenance: Provenance,
    /// Lower-case hex SHA-256 of the recording the captures came from.
    pub recording_sha256: String,
    /// Captures written.
    pub captures: u64,
}

/// What a captures folder holds, as seen by a run that would extract `recording` into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExtractionState {
    /// Nothing (missing or empty folder).
    Empty,
    /// A completed extraction of this very recording.
    Complete,
    /// A completed extraction of another recording (or of an earlier version of this one).
    OtherRecording,
    /// Files without a completion marker: an interrupted extraction or something else.
    Incomplete,
}

/// Writes the marker into `dir` (last, after every capture).
///
/// # Errors
/// [`IoError`] when it cannot be written.
pub(crate) fn write_marker(
    dir: &Path,
    provenance: &Provenance,
    recording_sha256: &str,
    captures: u64,
) -> Result<(), IoError> {
    let marker = ExtractionMarker {
        schema: EXTRACTION_MARKER_SCHEMA.into(),
        provenance: provenance.clone(),
        recording_sha256: recording_sha256.into(),
        captures,
    };
    let path = dir.join(EXTRACTION_MARKER_NAME);
    let mut text = serde_json::to_string_pretty(&marker).map_err(|e| IoError::Unrepresentable {
        format: "extraction marker",
        reason: e.to_string(),
        path: path.clone(),
    })?;
    text.push('\n');
    write_atomic(&path, text.as_bytes())
}

/// What `dir` holds with respect to an extraction of `recording`.
///
/// # Errors
/// [`IoError`] when the folder, its marker or the recording cannot be read.
pub fn extraction_state(dir: &Path, recording: &Path) -> Result<ExtractionState, IoError> {
    if !dir.exists()
        || std::fs::read_dir(dir)
            .map_err(|e| IoError::os("read directory", dir, e))?
            .next()
            .is_none()
    {
        return Ok(ExtractionState::Empty);
    }
    let path = dir.join(EXTRACTION_MARKER_NAME);
    let Ok(meta) = std::fs::metadata(&path) else {
        return Ok(ExtractionState::Incomplete);
    };
    if meta.len() > MAX_MARKER_BYTES {
        return Ok(ExtractionState::Incomplete);
    }
    let bytes = std::fs::read(&path).map_err(|e| IoError::os("read", &path, e))?;
    let Ok(marker) = serde_json::from_slice::<ExtractionMarker>(&bytes) else {
        return Ok(ExtractionState::Incomplete);
    };
    if marker.schema != EXTRACTION_MARKER_SCHEMA {
        return Ok(ExtractionState::Incomplete);
    }
    Ok(if marker.recording_sha256 == sha256_file(recording)? {
        ExtractionState::Complete
    } else {
        ExtractionState::OtherRecording
    })
}
