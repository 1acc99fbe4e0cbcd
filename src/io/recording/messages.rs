//! What MCAP files and ROS 1 bags share: their topics, the raw messages they yield, and how a
//! reader treats bad data.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;
use std::sync::Arc;

use crate::io::IoError;
use crate::io::recording::ros::{MsgError, TopicDecoder};

/// One topic of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic name.
    pub name: String,
    /// The message type as the recording names it (`sensor_msgs/msg/PointCloud2`).
    pub type_name: String,
    /// How messages are serialised: `cdr` (ROS 2) or `ros1`.
    pub message_encoding: String,
    /// How the definition is written: `ros2msg`, `ros1msg`, …
    pub schema_encoding: String,
    /// Number of messages.
    pub messages: u64,
    /// Log time of the first message, ns.
    pub start_ns: Option<u64>,
    /// Log time of the last message, ns.
    pub end_ns: Option<u64>,
}

/// A topic's type and definition, shared by its messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicMeta {
    /// The topic name.
    pub name: String,
    /// The message type.
    pub type_name: String,
    /// `cdr` or `ros1`.
    pub message_encoding: String,
    /// `ros2msg` or `ros1msg`.
    pub schema_encoding: String,
    /// The message definition text.
    pub schema_text: String,
}

impl TopicMeta {
    /// A decoder for this topic's messages.
    ///
    /// # Errors
    /// As [`TopicDecoder::new`].
    pub fn decoder(&self) -> Result<TopicDecoder, MsgError> {
        TopicDecoder::new(
            &self.type_name,
            &self.schema_encoding,
            &self.schema_text,
            &self.message_encoding,
        )
    }
}

/// One message as stored: its topic, time and serialised bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// The topic.
    pub topic: Arc<TopicMeta>,
    /// When it was recorded, ns.
    pub log_time_ns: u64,
    /// Its index among the messages of its topic read so far (0-based).
    pub index: u64,
    /// Bytes of the file read when it was yielded (where to look when it is bad).
    pub file_offset: u64,
    /// The serialised message.
    pub data: Vec<u8>,
}

/// How readers treat bad data.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Keep going past bad messages and count them; a corrupt container (bad CRC, a length
    /// past the end) ends the read there, keeping what came before, instead of failing it.
    pub skip_bad: bool,
}

/// What a read skipped under [`ReadOptions::skip_bad`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SkipReport {
    /// Messages that failed to decode.
    pub bad_messages: u64,
    /// The first few reasons, each naming the topic and message.
    pub reasons: Vec<String>,
    /// The container error that ended the read early, if any.
    pub stopped_by: Option<String>,
}

impl SkipReport {
    /// Records a skipped message (keeping the first 10 reasons).
    pub fn skip(&mut self, reason: String) {
        self.bad_messages += 1;
        if self.reasons.len() < 10 {
            self.reasons.push(reason);
        }
    }
}

/// The error of a message that does not decode: names the file (`format` = `MCAP`, `ROS bag`),
/// the topic, the message's index within it and where in the file it was read.
#[must_use]
pub fn message_error(format: &'static str, path: &Path, msg: &RawMessage, e: &MsgError) -> IoError {
    IoError::format(
        format,
        path,
        Some(format!(
            "topic {}, message {}, byte {}",
            msg.topic.name, msg.index, msg.file_offset
        )),
        e.to_string(),
    )
}

/// Which topics a reader yields, and the per-connection message counter that gives each yielded
/// message its index (shared by the MCAP and bag readers).
#[derive(Debug, Default)]
pub(crate) struct TopicSelection {
    wanted: Option<BTreeSet<String>>,
    counts: HashMap<u32, u64>,
}

impl TopicSelection {
    /// All topics (`None`) or only these.
    pub(crate) fn new(topics: Option<&[String]>) -> Self {
        Self {
            wanted: topics.map(|t| t.iter().cloned().collect()),
            counts: HashMap::new(),
        }
    }

    /// The index of the next message on connection `conn` of `topic`, or `None` when the topic
    /// is not wanted (and then nothing is counted).
    pub(crate) fn admit(&mut self, conn: u32, topic: &str) -> Option<u64> {
        if self.wanted.as_ref().is_some_and(|w| !w.contains(topic)) {
            return None;
        }
        let count = self.counts.entry(conn).or_insert(0);
        let index = *count;
        *count += 1;
        Some(index)
    }
}
