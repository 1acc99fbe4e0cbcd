//! `manifest.json` (schema `lidarstereo/dataset/v1`): what was built from what, frame by frame.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{BuildConfig, DatasetError, OutputCamera, Shard, Variant};
use crate::io::{IoError, Provenance};
use crate::project::{DensifyReport, ProjectionReport};

/// Schema id of the manifest.
pub const MANIFEST_SCHEMA: &str = "lidarstereo/dataset/v1";
/// File name of the manifest, at the output's root.
pub const MANIFEST_NAME: &str = "manifest.json";
/// The largest manifest read back, bytes.
const MAX_MANIFEST_BYTES: u64 = 1 << 30;

/// A file and its SHA-256.
#[derive(
    Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct FileHash {
    /// Path: inputs relative to the captures folder, outputs relative to the output folder,
    /// `/`-separated.
    pub path: String,
    /// Lower-case hex SHA-256.
    pub sha256: String,
}

/// Stage 1's counts on one cloud.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Stage1Counts {
    /// Valid points given (no-returns and non-finite points already dropped).
    pub points_in: usize,
    /// Points of the dense centre.
    pub centre_points: usize,
    /// Of those, kept.
    pub centre_kept: usize,
    /// Points of the sparse edge.
    pub edge_points: usize,
    /// Of those, kept.
    pub edge_kept: usize,
    /// Points kept.
    pub kept: usize,
}

/// One variant of one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VariantRecord {
    /// The variant.
    pub variant: Variant,
    /// Points given to the projection (after stage 1 when it runs).
    pub points_projected: usize,
    /// The projection's counts per stage (and the sky mask's).
    pub projection: ProjectionReport,
    /// Fraction of the image with ground truth (`disp_occ`).
    pub gt_density: f64,
    /// Fraction of the image with non-occluded ground truth (`disp_noc`).
    pub noc_density: f64,
    /// Smallest and largest disparity written, pixels (absent when none).
    pub disparity_range_px: Option<[f32; 2]>,
    /// The files written, with their hashes (a densified build's fifth is the fill mask).
    pub outputs: Vec<FileHash>,
    /// What the densification did: pixels from points, filled, and their share of the pixels
    /// the LiDAR hit (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub densify: Option<DensifyReport>,
}

/// One built frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    /// Frame number (the capture's position in sorted name order).
    pub frame: u32,
    /// The capture folder's name.
    pub capture: String,
    /// Its input files, with their hashes.
    pub inputs: Vec<FileHash>,
    /// Points in the cloud file.
    pub cloud_points: usize,
    /// LiDAR no-returns (0, 0, 0) dropped.
    pub no_return_points: usize,
    /// Non-finite points dropped.
    pub non_finite_points: usize,
    /// Stage 1's counts (absent when no variant runs it).
    pub stage1: Option<Stage1Counts>,
    /// Sky pixels of the rectified left image (absent when no variant runs stage 2).
    pub sky_px: Option<u64>,
    /// The variants, in the build's order.
    pub variants: Vec<VariantRecord>,
}

/// A capture that was not built.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SkippedCapture {
    /// Frame number it would have had.
    pub frame: u32,
    /// The capture folder's name.
    pub capture: String,
    /// Why.
    pub reason: String,
}

/// Frames per split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SplitCounts {
    /// Frames in train.txt.
    pub train: usize,
    /// Frames in val.txt.
    pub val: usize,
    /// Frames in test.txt.
    pub test: usize,
}

/// The settings and what they were applied to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The build's settings.
    pub config: BuildConfig,
    /// SHA-256 of the settings' JSON (with the tool version): a change rebuilds every frame.
    pub config_sha256: String,
    /// SHA-256 of the rig file.
    pub rig_sha256: String,
    /// Rectified image size `[width, height]`, pixels (before any crop or resize).
    pub image_size_px: [u32; 2],
    /// The camera of the written files when they are cropped or resized: crop window, size,
    /// scale and the new rectified K (absent: the rectified camera itself).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_camera: Option<OutputCamera>,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always `lidarstereo/dataset/v1`.
    pub schema: String,
    /// Tool, command line (without `--out`, `--shard`, `--force`: they say where and how the
    /// build ran, not what it holds, so a merged sharded build equals an unsharded one) and the
    /// rig's hash.
    pub provenance: Provenance,
    /// The settings.
    pub settings: Settings,
    /// The shard this build is (absent for a whole build or a merge).
    pub shard: Option<Shard>,
    /// Capture folders found (all shards).
    pub captures_found: usize,
    /// Built frames, by frame number.
    pub frames: Vec<FrameRecord>,
    /// Captures not built, by frame number.
    pub skipped: Vec<SkippedCapture>,
    /// Frames per split (absent in a shard: the merge splits).
    pub split: Option<SplitCounts>,
}

/// Reads a manifest.
///
/// # Errors
/// [`DatasetError::Io`] when it cannot be read or parsed, or lists a path that is not a plain
/// relative path ([`IoError::UnsafePath`]).
pub fn read_manifest(path: &Path) -> Result<Manifest, DatasetError> {
    let meta = std::fs::metadata(path).map_err(|e| IoError::os("read", path, e))?;
    if meta.len() > MAX_MANIFEST_BYTES {
        return Err(IoError::TooLarge {
            format: "manifest",
            what: "bytes",
            claimed: meta.len(),
            limit: format!("the limit is {MAX_MANIFEST_BYTES}"),
            path: path.into(),
        }
        .into());
    }
    let text = std::fs::read_to_string(path).map_err(|e| IoError::os("read", path, e))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| IoError::Format {
        format: "manifest JSON",
        location: Some(format!("line {}", e.line())),
        reason: e.to_string(),
        path: path.into(),
    })?;
    // Its paths are later read, written or deleted: none may point outside its folder.
    for f in &m.frames {
        let outputs = f.variants.iter().flat_map(|v| &v.outputs);
        for h in f.inputs.iter().chain(outputs) {
            crate::io::check_relative(&h.path, path)?;
        }
    }
    Ok(m)
}

/// The manifest as written: pretty JSON, trailing newline.
pub(crate) fn manifest_text(m: &Manifest) -> Result<String, DatasetError> {
    let mut s = serde_json::to_string_pretty(m)
        .map_err(|e| DatasetError::Config(format!("serialising the manifest: {e}")))?;
    s.push('\n');
    Ok(s)
}
