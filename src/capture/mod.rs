//! The capture folder: `NNNNNN/left.png right.png cloud.pcd meta.json`, with one `meta.json`
//! schema for every writer (synth, extraction) and reader (dataset build); the pairing of image
//! and cloud stamps; the accumulation of clouds over a window; and the extraction of captures
//! from a recording (MCAP, ROS 1 bag, Livox LVX).
//!
//! It sits above `io`: it reads recordings and writes files through `io`, and `io` knows
//! nothing of captures.

mod accumulate;
mod extract;
mod extract_account;
mod extract_assembly;
mod extract_job;
mod extract_marker;
mod extract_options;
mod extract_recording;
mod meta;
mod pairing;
#[cfg(test)]
mod pairing_props;

pub use accumulate::{CloudPiece, accumulate};
pub use extract::{capture_extract, capture_extract_with_progress};
pub use extract_marker::{
    EXTRACTION_MARKER_NAME, EXTRACTION_MARKER_SCHEMA, ExtractionMarker, ExtractionState,
    extraction_state,
};
pub use extract_options::{
    ExtractError, ExtractOptions, ExtractProgress, ExtractReport, TopicAccount,
};
pub use meta::{
    CAPTURE_SCHEMA, CaptureCloud, CaptureCloudSource, CaptureExtraction, CaptureImage,
    CaptureImageSource, CaptureMeta, CaptureSourceFile, OLD_SYNTH_CAPTURE_SCHEMA,
    capture_meta_from_json, read_capture_meta, write_capture_meta,
};
pub use pairing::{
    CapturePlan, CloudSpan, PairingOptions, PlannedCapture, Stamped, clip_window, pair_by_stamp,
    plan_cloud_captures, plan_image_captures, thin_every, window_around,
};
