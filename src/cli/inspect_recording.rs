//! `lidarstereo inspect FILE` for recordings: an MCAP file or a ROS 1 bag lists its topics with
//! their types, message counts and log-time ranges.

use std::path::Path;

use serde::Serialize;

use super::output;
use lidarstereo::io::TopicInfo;
use lidarstereo::io::{IoError, mcap_topics, rosbag_topics};

/// `inspect` output for a recording (schema `lidarstereo/inspect-recording/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectRecording {
    /// Always `recording`.
    pub kind: &'static str,
    /// `mcap` or `bag`.
    pub format: &'static str,
    /// The topics, by name.
    pub topics: Vec<InspectTopic>,
}

/// One topic of a recording.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectTopic {
    /// Topic name.
    pub name: String,
    /// Message type as recorded (`sensor_msgs/msg/PointCloud2`).
    #[serde(rename = "type")]
    pub type_name: String,
    /// Message encoding: `cdr` (ROS 2) or `ros1`.
    pub encoding: String,
    /// Number of messages.
    pub messages: u64,
    /// Log time of the first message, ns.
    pub start_ns: Option<u64>,
    /// Log time of the last message, ns.
    pub end_ns: Option<u64>,
}

impl From<TopicInfo> for InspectTopic {
    fn from(t: TopicInfo) -> Self {
        Self {
            name: t.name,
            type_name: t.type_name,
            encoding: t.message_encoding,
            messages: t.messages,
            start_ns: t.start_ns,
            end_ns: t.end_ns,
        }
    }
}

/// The report for an `.mcap` or `.bag` file (`format` says which).
///
/// # Errors
/// As the readers report: the file, and the byte offset where it is corrupt.
pub fn inspect_recording(path: &Path, format: &'static str) -> Result<InspectRecording, IoError> {
    let topics = if format == "bag" {
        rosbag_topics(path)?
    } else {
        mcap_topics(path)?
    };
    Ok(InspectRecording {
        kind: "recording",
        format,
        topics: topics.into_iter().map(InspectTopic::from).collect(),
    })
}

/// Prints the report as a table.
pub fn print_recording(r: &InspectRecording, path: &Path) {
    output::line(&format!(
        "{}: recording ({}), {} topics",
        path.display(),
        r.format,
        r.topics.len()
    ));
    for t in &r.topics {
        let span = match (t.start_ns, t.end_ns) {
            (Some(a), Some(b)) => format!("{:.3} s", b.saturating_sub(a) as f64 * 1e-9),
            _ => "-".into(),
        };
        output::line(&format!(
            "  {:<32} {:<36} {:>8} msgs  {span}",
            t.name, t.type_name, t.messages
        ));
    }
}
