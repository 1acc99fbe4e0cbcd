//! MCAP recordings (ROS 2 bags from rosbag2, or anything written with the `mcap` crate):
//! topics from the summary section when the file has one, messages streamed in file order
//! through the `mcap` crate's sans-io reader, chunks decompressed (zstd, lz4) and their CRCs
//! checked. Memory stays at one chunk plus one message, whatever the file size.
//!
//! Messages come in file order, which is log-time order in files written as messages arrive
//! (rosbag2, the `mcap` writer); consumers that pair messages work from stamps anyway.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::{
    LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader,
    SummaryReaderOptions,
};

use crate::io::IoError;
use crate::io::recording::messages::{
    RawMessage, ReadOptions, SkipReport, TopicInfo, TopicMeta, TopicSelection,
};

/// The format name in errors.
pub const FORMAT: &str = "MCAP";

/// Whether `bytes` start with the MCAP magic.
#[must_use]
pub fn looks_like_mcap(bytes: &[u8]) -> bool {
    bytes.starts_with(mcap::MAGIC)
}

fn open(path: &Path) -> Result<(File, u64), IoError> {
    let file = File::open(path).map_err(|e| IoError::os("open", path, e))?;
    let len = file
        .metadata()
        .map_err(|e| IoError::os("read", path, e))?
        .len();
    Ok((file, len))
}

fn container_error(path: &Path, offset: u64, e: impl std::fmt::Display) -> IoError {
    IoError::format(FORMAT, path, Some(format!("byte {offset}")), e.to_string())
}

/// The topics of an MCAP file with their types, message counts and log-time ranges: from the
/// summary and message indexes when the file has them, else by reading it through.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be read; [`IoError::Format`] naming the byte offset
/// when it is corrupt or truncated (and has no usable summary).
pub fn mcap_topics(path: &Path) -> Result<Vec<TopicInfo>, IoError> {
    if let Some(t) = topics_from_summary(path)? {
        return Ok(t);
    }
    let mut reader = read_mcap(path, None, ReadOptions::default())?;
    reader.state.copy_data = false;
    let mut stats: HashMap<String, TopicInfo> = HashMap::new();
    for m in reader.by_ref() {
        let m = m?;
        let t = stats
            .entry(m.topic.name.clone())
            .or_insert_with(|| TopicInfo {
                name: m.topic.name.clone(),
                type_name: m.topic.type_name.clone(),
                message_encoding: m.topic.message_encoding.clone(),
                schema_encoding: m.topic.schema_encoding.clone(),
                messages: 0,
                start_ns: None,
                end_ns: None,
            });
        t.messages += 1;
        t.start_ns = Some(t.start_ns.map_or(m.log_time_ns, |s| s.min(m.log_time_ns)));
        t.end_ns = Some(t.end_ns.map_or(m.log_time_ns, |s| s.max(m.log_time_ns)));
    }
    // Channels without messages are topics too.
    for meta in reader.state.channels.values() {
        stats.entry(meta.name.clone()).or_insert_with(|| TopicInfo {
            name: meta.name.clone(),
            type_name: meta.type_name.clone(),
            message_encoding: meta.message_encoding.clone(),
            schema_encoding: meta.schema_encoding.clone(),
            messages: 0,
            start_ns: None,
            end_ns: None,
        });
    }
    let mut v: Vec<TopicInfo> = stats.into_values().collect();
    v.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(v)
}

/// Topics from the summary section and the message index records it points to; `None` when
/// the file has no summary, no chunk indexes or chunks without message indexes.
fn topics_from_summary(path: &Path) -> Result<Option<Vec<TopicInfo>>, IoError> {
    let (mut file, len) = open(path)?;
    let mut sr = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(len)
            .with_record_length_limit(usize::try_from(len).unwrap_or(usize::MAX)),
    );
    while let Some(event) = sr.next_event() {
        let Ok(event) = event else {
            return Ok(None); // no usable summary: read the file through instead
        };
        match event {
            SummaryReadEvent::ReadRequest(n) => {
                let got = file
                    .read(sr.insert(n))
                    .map_err(|e| IoError::os("read", path, e))?;
                sr.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to).map_err(|e| IoError::os("seek", path, e))?;
                sr.notify_seeked(pos);
            }
        }
    }
    let Some(summary) = sr.finish() else {
        return Ok(None);
    };
    if summary.chunk_indexes.is_empty()
        || summary
            .chunk_indexes
            .iter()
            .any(|c| c.message_index_offsets.is_empty() && c.uncompressed_size > 0)
    {
        return Ok(None);
    }
    let mut per_channel: HashMap<u16, (u64, Option<u64>, Option<u64>)> = HashMap::new();
    for ci in &summary.chunk_indexes {
        for (&channel, &offset) in &ci.message_index_offsets {
            let entries = read_message_index(&mut file, path, offset, len)?;
            let e = per_channel.entry(channel).or_insert((0, None, None));
            e.0 += entries.len() as u64;
            for t in entries {
                e.1 = Some(e.1.map_or(t, |s: u64| s.min(t)));
                e.2 = Some(e.2.map_or(t, |s: u64| s.max(t)));
            }
        }
    }
    let mut topics: Vec<TopicInfo> = summary
        .channels
        .iter()
        .map(|(id, ch)| {
            let (messages, start_ns, end_ns) = per_channel.get(id).copied().unwrap_or_default();
            TopicInfo {
                name: ch.topic.clone(),
                type_name: ch
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                message_encoding: ch.message_encoding.clone(),
                schema_encoding: ch
                    .schema
                    .as_ref()
                    .map(|s| s.encoding.clone())
                    .unwrap_or_default(),
                messages,
                start_ns,
                end_ns,
            }
        })
        .collect();
    topics.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(Some(topics))
}

/// The log times of a message index record at `offset`.
fn read_message_index(
    file: &mut File,
    path: &Path,
    offset: u64,
    file_len: u64,
) -> Result<Vec<u64>, IoError> {
    let bad = |reason: String| container_error(path, offset, reason);
    file.seek(std::io::SeekFrom::Start(offset))
        .map_err(|e| IoError::os("seek", path, e))?;
    let mut head = [0_u8; 9];
    file.read_exact(&mut head)
        .map_err(|e| bad(format!("message index record cut short: {e}")))?;
    let [opcode, l @ ..] = head;
    let n = u64::from_le_bytes(l);
    if opcode != op::MESSAGE_INDEX || n > file_len.saturating_sub(offset) {
        return Err(bad(format!(
            "the summary points to a record of opcode {opcode:#04x} and {n} bytes, not a \
             message index"
        )));
    }
    let mut body = vec![0_u8; n as usize];
    file.read_exact(&mut body)
        .map_err(|e| bad(format!("message index record cut short: {e}")))?;
    match mcap::parse_record(op::MESSAGE_INDEX, &body) {
        Ok(Record::MessageIndex(mi)) => Ok(mi.records.iter().map(|r| r.log_time).collect()),
        Ok(_) => Err(bad("not a message index".into())),
        Err(e) => Err(bad(e.to_string())),
    }
}

/// Streams the messages of `topics` (all when `None`) in file order.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be opened. Errors met while reading come from the
/// iterator, naming the byte offset.
pub fn read_mcap(
    path: &Path,
    topics: Option<&[String]>,
    options: ReadOptions,
) -> Result<McapMessages, IoError> {
    let (file, len) = open(path)?;
    // No record can be longer than the file; a chunk's content may be, by its compression
    // ratio, so records inside chunks get room for a generous ratio.
    let limit = usize::try_from(len.saturating_mul(16).max(64 << 20)).unwrap_or(usize::MAX);
    let reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_record_length_limit(limit),
    );
    Ok(McapMessages {
        file: BufReader::with_capacity(1 << 20, file),
        reader,
        offset: 0,
        state: State {
            path: path.to_path_buf(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            topics: TopicSelection::new(topics),
            copy_data: true,
        },
        options,
        done: false,
        report: SkipReport::default(),
    })
}

/// A schema record: name, encoding, text.
type SchemaRec = (String, String, String);

/// The messages of an MCAP file, streamed (see [`read_mcap`]).
pub struct McapMessages {
    file: BufReader<File>,
    reader: LinearReader,
    offset: u64,
    state: State,
    options: ReadOptions,
    done: bool,
    /// What was skipped under [`ReadOptions::skip_bad`].
    pub report: SkipReport,
}

/// The schemas and channels seen so far, and which topics are wanted.
struct State {
    path: PathBuf,
    schemas: HashMap<u16, SchemaRec>,
    channels: HashMap<u16, Arc<TopicMeta>>,
    topics: TopicSelection,
    copy_data: bool,
}

impl McapMessages {
    /// The file being read.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.state.path
    }

    /// Ends the read with `e`, or (skipping bad data) records it and ends quietly.
    fn stop(&mut self, e: IoError) -> Option<Result<RawMessage, IoError>> {
        self.done = true;
        if self.options.skip_bad {
            self.report.stopped_by = Some(e.to_string());
            None
        } else {
            Some(Err(e))
        }
    }
}

impl State {
    fn on_record(
        &mut self,
        opcode: u8,
        data: &[u8],
        offset: u64,
    ) -> Result<Option<RawMessage>, IoError> {
        let bad = |e: &dyn std::fmt::Display| container_error(&self.path, offset, e);
        match opcode {
            op::SCHEMA => {
                if let Ok(Record::Schema { header, data }) = mcap::parse_record(opcode, data) {
                    let text = String::from_utf8_lossy(&data).into_owned();
                    self.schemas
                        .insert(header.id, (header.name, header.encoding, text));
                } else {
                    return Err(bad(&"unreadable schema record"));
                }
            }
            op::CHANNEL => {
                let Ok(Record::Channel(ch)) = mcap::parse_record(opcode, data) else {
                    return Err(bad(&"unreadable channel record"));
                };
                let (type_name, schema_encoding, schema_text) = if ch.schema_id == 0 {
                    Default::default()
                } else {
                    self.schemas.get(&ch.schema_id).cloned().ok_or_else(|| {
                        bad(&format!(
                            "channel {} (topic {}) references schema {} before it is defined",
                            ch.id, ch.topic, ch.schema_id
                        ))
                    })?
                };
                self.channels.insert(
                    ch.id,
                    Arc::new(TopicMeta {
                        name: ch.topic,
                        type_name,
                        message_encoding: ch.message_encoding,
                        schema_encoding,
                        schema_text,
                    }),
                );
            }
            op::MESSAGE => {
                let Some((head, body)) = data.split_at_checked(22) else {
                    return Err(bad(&"message record shorter than its 22-byte header"));
                };
                let channel = u16::from_le_bytes([head[0], head[1]]);
                let mut t = [0_u8; 8];
                t.copy_from_slice(&head[6..14]);
                let log_time_ns = u64::from_le_bytes(t);
                let Some(topic) = self.channels.get(&channel) else {
                    return Err(bad(&format!(
                        "message references channel {channel}, which is not defined"
                    )));
                };
                let Some(index) = self.topics.admit(u32::from(channel), &topic.name) else {
                    return Ok(None);
                };
                return Ok(Some(RawMessage {
                    topic: Arc::clone(topic),
                    log_time_ns,
                    index,
                    file_offset: offset,
                    data: if self.copy_data {
                        body.to_vec()
                    } else {
                        Vec::new()
                    },
                }));
            }
            _ => {}
        }
        Ok(None)
    }
}

impl Iterator for McapMessages {
    type Item = Result<RawMessage, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    let e = container_error(&self.state.path, self.offset, e);
                    return self.stop(e);
                }
                Some(Ok(ev)) => ev,
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let buf = self.reader.insert(n);
                    match self.file.read(buf) {
                        Ok(got) => {
                            self.reader.notify_read(got);
                            self.offset += got as u64;
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => {
                            let e = IoError::os("read", &self.state.path, e);
                            return self.stop(e);
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    match self.state.on_record(opcode, data, self.offset) {
                        Ok(Some(m)) => return Some(Ok(m)),
                        Ok(None) => {}
                        Err(e) => return self.stop(e),
                    }
                }
            }
        }
        None
    }
}
