//! The dataset writer: field captures → rectified stereo pairs and LiDAR disparity in the
//! KITTI-2015 (or SceneFlow) layout, per TSPFA variant, with seeded splits, a manifest, resume,
//! shards and their merge.
//!
//! [`build`] takes a folder of captures (`DIR/<id>/left.png right.png cloud.{pcd,ply,bin}`, or
//! a `synth field` folder holding `captures/`); [`merge`] joins shard builds.

mod build;
mod capture_problem;
mod captures;
mod config;
mod error;
mod frame;
mod journal;
mod layout;
mod manifest;
mod merge;
mod reframe;
mod split;
mod split_folders;

pub use build::{BuildOutcome, BuildRequest, build, content_command_line};
pub use capture_problem::CaptureProblem;
pub use captures::{Capture, list_captures};
pub use config::{BuildConfig, Layout, Shard, SplitLayout, SplitRatio, Variant};
pub use error::DatasetError;
pub use layout::{frame_name, tree_root};
pub use manifest::{
    FileHash, FrameRecord, MANIFEST_NAME, MANIFEST_SCHEMA, Manifest, Settings, SkippedCapture,
    SplitCounts, Stage1Counts, VariantRecord, read_manifest,
};
pub use merge::merge;
pub use reframe::{Crop, FrameSize, MAX_SIDE_PX, OutputCamera};
pub use split::{SPLIT_FILES, SPLIT_NAMES, assign_splits};
