//! What `capture extract` takes and tells: its options, its errors, its progress and its report.

use std::path::PathBuf;

use serde::Serialize;

use crate::io::{IoError, SkipReport};

/// What `capture extract` does.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractOptions {
    /// The left image topic (required unless `cloud_only`).
    pub left_topic: Option<String>,
    /// The right image topic.
    pub right_topic: Option<String>,
    /// The cloud topic (PointCloud2 or Livox CustomMsg); unused for LVX files.
    pub cloud_topic: Option<String>,
    /// Cloud accumulation window, seconds: centred on each left image's stamp; cloud-only,
    /// windows start at the first cloud and step by `every_s` (or the window) up to the last
    /// cloud inclusive. Windows are clipped to the cloud data.
    pub window_s: f64,
    /// Largest left/right stamp difference of a pair, milliseconds.
    pub max_skew_ms: f64,
    /// Keep one capture every this many seconds (`None`: every pair).
    pub every_s: Option<f64>,
    /// Write clouds only (windows stepping by `every_s`, or by the window); LVX files always do.
    pub cloud_only: bool,
    /// Write captures whose window holds no cloud point too (else they are counted, not written).
    pub keep_empty: bool,
    /// Keep the good messages of a recording with bad ones, counting them.
    pub skip_bad: bool,
    /// Write into a folder that is not empty.
    pub force: bool,
    /// The command line, for provenance.
    pub command_line: Vec<String>,
}

impl Default for ExtractOptions {
    /// No topics, a 3 s window, 20 ms skew, every pair, no empty captures, strict.
    fn default() -> Self {
        Self {
            left_topic: None,
            right_topic: None,
            cloud_topic: None,
            window_s: 3.0,
            max_skew_ms: 20.0,
            every_s: None,
            cloud_only: false,
            keep_empty: false,
            skip_bad: false,
            force: false,
            command_line: Vec::new(),
        }
    }
}

/// `capture extract` could not do its work.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExtractError {
    /// Reading or writing failed, or the recording is bad (the error names file and place).
    #[error(transparent)]
    Io(#[from] IoError),
    /// The options do not make sense.
    #[error("{reason}")]
    BadOptions {
        /// What is wrong.
        reason: String,
    },
    /// The output folder has files and `force` is off.
    #[error("output folder is not empty (use --force to write into it): {path}")]
    OutNotEmpty {
        /// The folder.
        path: PathBuf,
    },
    /// A topic is not in the recording.
    #[error("topic {topic} is not in the recording (it has: {available}): {path}")]
    MissingTopic {
        /// The topic asked for.
        topic: String,
        /// The topics present.
        available: String,
        /// The recording.
        path: PathBuf,
    },
    /// A topic's type is not one the role takes.
    #[error("topic {topic} has type {type_name}, but {role} needs {want}: {path}")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its type.
        type_name: String,
        /// `left`, `right` or `cloud`.
        role: &'static str,
        /// The types that role takes.
        want: &'static str,
        /// The recording.
        path: PathBuf,
    },
    /// Nothing to write: the topics have no messages, or no pair is within the skew.
    #[error("no capture to write: {reason}: {path}")]
    NoCaptures {
        /// Why, with the counts.
        reason: String,
        /// The recording.
        path: PathBuf,
    },
}

/// Where an extraction stands, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtractProgress {
    /// 1 (planning) or 2 (writing).
    pub pass: u8,
    /// Bytes of the file read in this pass.
    pub bytes_read: u64,
    /// The file's size.
    pub file_len: u64,
    /// Captures written so far.
    pub captures_written: u64,
}

/// What an extraction wrote and skipped (schema `lidarstereo/capture-extract/v1`).
#[derive(Debug, Clone, Default, Serialize, schemars::JsonSchema)]
pub struct ExtractReport {
    /// Always `lidarstereo/capture-extract/v1`.
    pub schema: String,
    /// The recording.
    pub input: String,
    /// `mcap`, `bag`, `lvx` or `lvx2`.
    pub format: String,
    /// The output folder.
    pub out: String,
    /// Captures written.
    pub captures: u64,
    /// Captures planned but not written (a message of theirs was bad, with `skip_bad`).
    pub captures_dropped: u64,
    /// Windows (image captures: left images' windows) without a cloud point, not written.
    pub empty_windows_skipped: u64,
    /// Captures without a cloud point written anyway (`keep_empty`).
    pub empty_captures_written: u64,
    /// Left image messages read.
    pub left_messages: u64,
    /// Right image messages read.
    pub right_messages: u64,
    /// Cloud messages (LVX: frames with points) read.
    pub cloud_messages: u64,
    /// Left images without a right image within the skew.
    pub unpaired_left: u64,
    /// Right images not paired.
    pub unpaired_right: u64,
    /// Pairs left out by `every_s`.
    pub thinned: u64,
    /// Points written over all captures.
    pub points: u64,
    /// Bad messages skipped (`skip_bad`).
    pub bad_messages: u64,
    /// The first reasons for skipping.
    pub bad_reasons: Vec<String>,
    /// The container error that ended the read early (`skip_bad`), if any.
    pub stopped_by: Option<String>,
    /// Where the messages of each selected topic went (left, right, cloud).
    pub topics: Vec<TopicAccount>,
}

/// Where the messages of one selected topic went: `messages` is the sum of `used`,
/// `outside_windows`, `unpaired`, `thinned`, `in_empty_windows`, `dropped` and `bad`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct TopicAccount {
    /// `left`, `right` or `cloud`.
    pub role: String,
    /// The topic (none for the frames of an LVX file).
    pub topic: Option<String>,
    /// Messages read (LVX: frames with points).
    pub messages: u64,
    /// In at least one written capture.
    pub used: u64,
    /// Clouds in no capture's window.
    pub outside_windows: u64,
    /// Why clouds are in no window, when some are.
    pub outside_reason: Option<String>,
    /// Images without a partner within the skew.
    pub unpaired: u64,
    /// Images left out by `every_s`.
    pub thinned: u64,
    /// Images whose capture was not written because its window held no cloud point.
    pub in_empty_windows: u64,
    /// Planned for captures that were not written: another message of theirs was bad, the read
    /// stopped early, or (LVX) none of a frame's points fell in the window.
    pub dropped: u64,
    /// Bad messages skipped (`skip_bad`).
    pub bad: u64,
}

impl TopicAccount {
    /// Messages in no written capture.
    #[must_use]
    pub fn lost(&self) -> u64 {
        self.messages.saturating_sub(self.used)
    }
}

impl ExtractReport {
    pub(super) fn absorb(&mut self, r: &SkipReport) {
        self.bad_messages += r.bad_messages;
        for reason in &r.reasons {
            if self.bad_reasons.len() < 10 {
                self.bad_reasons.push(reason.clone());
            }
        }
        if self.stopped_by.is_none() {
            self.stopped_by.clone_from(&r.stopped_by);
        }
    }
}
