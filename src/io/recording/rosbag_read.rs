//! ROS 1 bags (format 2.0): records streamed in file order, chunks decompressed one at a time
//! (`none`, `bz2`, `lz4` — roslz4 writes the standard LZ4 frame format), connection records
//! giving each topic its type and message definition (`ros1msg`), which `io::ros` decodes.
//!
//! Every record is `u32 header_len, header, u32 data_len, data`; a header is a list of
//! `u32 len, name=value` fields, `op` naming the record: 0x02 message data, 0x03 bag header,
//! 0x04 index data, 0x05 chunk, 0x06 chunk info, 0x07 connection.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::io::IoError;
use crate::io::recording::messages::{
    RawMessage, ReadOptions, SkipReport, TopicInfo, TopicMeta, TopicSelection,
};

/// The format name in errors.
pub const FORMAT: &str = "ROS bag";

/// The first line of a version 2.0 bag.
pub const BAG_MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// The largest decompressed chunk accepted, bytes.
pub const MAX_CHUNK_BYTES: u64 = 1 << 32;

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// Whether `bytes` start like a ROS bag.
#[must_use]
pub fn looks_like_rosbag(bytes: &[u8]) -> bool {
    bytes.starts_with(b"#ROSBAG V")
}

/// A record header's fields.
struct Header<'a>(Vec<(&'a str, &'a [u8])>);

impl<'a> Header<'a> {
    fn parse(b: &'a [u8]) -> Result<Self, String> {
        let mut fields = Vec::new();
        let mut rest = b;
        while !rest.is_empty() {
            let Some((len, tail)) = rest.split_first_chunk::<4>() else {
                return Err(format!(
                    "header field length cut short ({} bytes)",
                    rest.len()
                ));
            };
            let len = u32::from_le_bytes(*len) as usize;
            let Some((field, tail)) = tail.split_at_checked(len) else {
                return Err(format!(
                    "header field claims {len} bytes, {} remain",
                    tail.len()
                ));
            };
            let eq = field
                .iter()
                .position(|&c| c == b'=')
                .ok_or("header field without `=`")?;
            let (name, value) = field.split_at(eq);
            let name = std::str::from_utf8(name).map_err(|_| "header field name not UTF-8")?;
            fields.push((name, value.get(1..).unwrap_or_default()));
            rest = tail;
        }
        Ok(Self(fields))
    }

    fn get(&self, name: &str) -> Option<&'a [u8]> {
        self.0.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }

    fn need(&self, name: &str) -> Result<&'a [u8], String> {
        self.get(name)
            .ok_or_else(|| format!("record header has no `{name}` field"))
    }

    fn op(&self) -> Result<u8, String> {
        match self.need("op")? {
            [op] => Ok(*op),
            other => Err(format!("`op` field has {} bytes, expected 1", other.len())),
        }
    }

    fn u32(&self, name: &str) -> Result<u32, String> {
        let v = self.need(name)?;
        <[u8; 4]>::try_from(v)
            .map(u32::from_le_bytes)
            .map_err(|_| format!("`{name}` has {} bytes, expected 4", v.len()))
    }

    /// A ROS `time` (u32 sec, u32 nsec) as ns.
    fn time_ns(&self, name: &str) -> Result<u64, String> {
        let v = self.need(name)?;
        let b = <[u8; 8]>::try_from(v)
            .map_err(|_| format!("`{name}` has {} bytes, expected 8", v.len()))?;
        let sec = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        let nsec = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
        Ok(u64::from(sec) * 1_000_000_000 + u64::from(nsec))
    }

    fn string(&self, name: &str) -> Result<String, String> {
        Ok(String::from_utf8_lossy(self.need(name)?).into_owned())
    }
}

/// One record inside a buffer (a decompressed chunk): header bytes, data bytes, bytes used.
fn split_record(b: &[u8]) -> Result<(&[u8], &[u8], usize), String> {
    let take = |b: &[u8], at: usize, what: &str| -> Result<(usize, usize), String> {
        let len = b
            .get(at..at + 4)
            .and_then(|l| <[u8; 4]>::try_from(l).ok())
            .map(u32::from_le_bytes)
            .ok_or_else(|| format!("{what} length cut short"))? as usize;
        if len > b.len().saturating_sub(at + 4) {
            return Err(format!(
                "{what} claims {len} bytes, {} remain",
                b.len().saturating_sub(at + 4)
            ));
        }
        Ok((at + 4, len))
    };
    let (h0, hl) = take(b, 0, "record header")?;
    let (d0, dl) = take(b, h0 + hl, "record data")?;
    Ok((
        b.get(h0..h0 + hl).unwrap_or_default(),
        b.get(d0..d0 + dl).unwrap_or_default(),
        d0 + dl,
    ))
}

fn decompress(compression: &[u8], data: &[u8], size: u64) -> Result<Vec<u8>, String> {
    if size > MAX_CHUNK_BYTES {
        return Err(format!(
            "chunk claims {size} uncompressed bytes, more than the limit of {MAX_CHUNK_BYTES}"
        ));
    }
    let out = match compression {
        b"none" => data.to_vec(),
        b"bz2" | b"lz4" => {
            let mut out = Vec::new();
            let limit = size + 1;
            let r = if compression == b"bz2" {
                bzip2::read::BzDecoder::new(data)
                    .take(limit)
                    .read_to_end(&mut out)
            } else {
                lz4::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out))
            };
            r.map_err(|e| {
                format!(
                    "{} chunk does not decompress: {e}",
                    String::from_utf8_lossy(compression)
                )
            })?;
            out
        }
        other => {
            return Err(format!(
                "chunk compression `{}` is not supported (none, bz2, lz4)",
                String::from_utf8_lossy(other)
            ));
        }
    };
    if out.len() as u64 != size {
        return Err(format!(
            "chunk decompresses to {} bytes, its header says {size}",
            out.len()
        ));
    }
    Ok(out)
}

/// A connection record's topic metadata (its data is a header of `topic`, `type`,
/// `message_definition`, …).
fn connection(h: &Header, data: &[u8]) -> Result<(u32, TopicMeta), String> {
    let conn = h.u32("conn")?;
    let d = Header::parse(data)?;
    Ok((
        conn,
        TopicMeta {
            name: h.string("topic")?,
            type_name: d.string("type")?,
            message_encoding: "ros1".into(),
            schema_encoding: "ros1msg".into(),
            schema_text: d.string("message_definition")?,
        },
    ))
}

/// Streams the messages of `topics` (all when `None`) in file order.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be opened; [`IoError::Format`] when it does not start
/// with `#ROSBAG V2.0`. Errors met later come from the iterator, naming the byte offset.
pub fn read_rosbag(
    path: &Path,
    topics: Option<&[String]>,
    options: ReadOptions,
) -> Result<BagMessages, IoError> {
    let file = File::open(path).map_err(|e| IoError::os("open", path, e))?;
    let file_len = file
        .metadata()
        .map_err(|e| IoError::os("read", path, e))?
        .len();
    let mut file = BufReader::with_capacity(1 << 20, file);
    let mut magic = [0_u8; 13];
    if file.read_exact(&mut magic).is_err() || magic != BAG_MAGIC {
        return Err(IoError::format(
            FORMAT,
            path,
            Some("byte 0".into()),
            "does not start with `#ROSBAG V2.0` (only bag format 2.0 is read)",
        ));
    }
    Ok(BagMessages {
        path: path.to_path_buf(),
        file,
        file_len,
        offset: BAG_MAGIC.len() as u64,
        conns: HashMap::new(),
        topics: TopicSelection::new(topics),
        options,
        skip_chunks: false,
        index_times: HashMap::new(),
        chunk: None,
        done: false,
        report: SkipReport::default(),
    })
}

/// The messages of a bag, streamed (see [`read_rosbag`]).
pub struct BagMessages {
    path: PathBuf,
    file: BufReader<File>,
    file_len: u64,
    offset: u64,
    conns: HashMap<u32, Arc<TopicMeta>>,
    topics: TopicSelection,
    options: ReadOptions,
    /// Topic listing: read index records instead of decompressing chunks.
    skip_chunks: bool,
    index_times: HashMap<u32, Vec<u64>>,
    /// The chunk being read: its bytes, the read position and its file offset.
    chunk: Option<(Vec<u8>, usize, u64)>,
    done: bool,
    /// What was skipped under [`ReadOptions::skip_bad`].
    pub report: SkipReport,
}

impl BagMessages {
    fn bad(&self, at: u64, reason: impl Into<String>) -> IoError {
        IoError::format(FORMAT, &self.path, Some(format!("byte {at}")), reason)
    }

    fn stop(&mut self, e: IoError) -> Option<Result<RawMessage, IoError>> {
        self.done = true;
        self.chunk = None;
        if self.options.skip_bad {
            self.report.stopped_by = Some(e.to_string());
            None
        } else {
            Some(Err(e))
        }
    }

    /// Reads `n` bytes of the file, `n` checked against what the file holds.
    fn read_bytes(&mut self, n: u64, what: &str) -> Result<Vec<u8>, IoError> {
        if n > self.file_len.saturating_sub(self.offset) {
            return Err(self.bad(
                self.offset,
                format!(
                    "{what} claims {n} bytes, the file has {} left",
                    self.file_len.saturating_sub(self.offset)
                ),
            ));
        }
        let mut v = vec![0_u8; n as usize];
        self.file
            .read_exact(&mut v)
            .map_err(|e| self.bad(self.offset, format!("{what} cut short: {e}")))?;
        self.offset += n;
        Ok(v)
    }

    fn read_u32(&mut self, what: &str) -> Result<u32, IoError> {
        let b = self.read_bytes(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Handles one record (from the file or a chunk); a message record gives a message.
    fn on_record(
        &mut self,
        header: &[u8],
        data: &[u8],
        at: u64,
    ) -> Result<Option<RawMessage>, String> {
        let h = Header::parse(header)?;
        match h.op()? {
            OP_CONNECTION => {
                let (conn, meta) = connection(&h, data)?;
                self.conns.entry(conn).or_insert_with(|| Arc::new(meta));
            }
            OP_MSG_DATA => {
                let conn = h.u32("conn")?;
                let time = h.time_ns("time")?;
                let topic = self
                    .conns
                    .get(&conn)
                    .ok_or_else(|| format!("message of connection {conn}, which is not defined"))?;
                let Some(index) = self.topics.admit(conn, &topic.name) else {
                    return Ok(None);
                };
                return Ok(Some(RawMessage {
                    topic: Arc::clone(topic),
                    log_time_ns: time,
                    index,
                    file_offset: at,
                    data: data.to_vec(),
                }));
            }
            OP_INDEX_DATA if self.skip_chunks => {
                let conn = h.u32("conn")?;
                let times = self.index_times.entry(conn).or_default();
                for e in data.chunks_exact(12) {
                    let sec = u32::from_le_bytes([e[0], e[1], e[2], e[3]]);
                    let nsec = u32::from_le_bytes([e[4], e[5], e[6], e[7]]);
                    times.push(u64::from(sec) * 1_000_000_000 + u64::from(nsec));
                }
            }
            _ => {}
        }
        Ok(None)
    }

    /// The next message from the chunk being read, if any remain in it.
    fn next_in_chunk(&mut self) -> Option<Result<RawMessage, IoError>> {
        while let Some((buf, pos, chunk_at)) = self.chunk.take() {
            let rest = buf.get(pos..).filter(|r| !r.is_empty())?;
            let (header, data, used) = match split_record(rest) {
                Ok(r) => r,
                Err(e) => {
                    let e = self.bad(chunk_at, format!("chunk, at its byte {pos}: {e}"));
                    return self.stop(e);
                }
            };
            let result = self.on_record(header, data, chunk_at);
            self.chunk = Some((buf, pos + used, chunk_at));
            match result {
                Ok(Some(m)) => return Some(Ok(m)),
                Ok(None) => {}
                Err(e) => {
                    let e = self.bad(chunk_at, format!("chunk, at its byte {pos}: {e}"));
                    return self.stop(e);
                }
            }
        }
        None
    }

    /// Reads the next top-level record; `Ok(None)` at the end of the file.
    fn next_record(&mut self) -> Result<Option<RawMessage>, IoError> {
        let at = self.offset;
        if at >= self.file_len {
            self.done = true;
            return Ok(None);
        }
        let hl = self.read_u32("record header length")?;
        let header = self.read_bytes(u64::from(hl), "record header")?;
        let h = Header::parse(&header).map_err(|e| self.bad(at, e))?;
        let op = h.op().map_err(|e| self.bad(at, e))?;
        let dl = self.read_u32("record data length")?;
        if op == OP_CHUNK && self.skip_chunks || op == OP_BAG_HEADER {
            // Padding or chunk data not needed: skip it, checking it is there.
            if u64::from(dl) > self.file_len.saturating_sub(self.offset) {
                return Err(self.bad(at, format!("record data claims {dl} bytes past the end")));
            }
            self.file
                .seek(SeekFrom::Current(i64::from(dl)))
                .map_err(|e| IoError::os("seek", &self.path, e))?;
            self.offset += u64::from(dl);
            return Ok(None);
        }
        let data = self.read_bytes(u64::from(dl), "record data")?;
        if op == OP_CHUNK {
            let compression = h.need("compression").map_err(|e| self.bad(at, e))?;
            let size = h.u32("size").map_err(|e| self.bad(at, e))?;
            let raw =
                decompress(compression, &data, u64::from(size)).map_err(|e| self.bad(at, e))?;
            self.chunk = Some((raw, 0, at));
            return Ok(None);
        }
        self.on_record(&header, &data, at)
            .map_err(|e| self.bad(at, e))
    }
}

impl Iterator for BagMessages {
    type Item = Result<RawMessage, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(m) = self.next_in_chunk() {
                return Some(m);
            }
            if self.done {
                return None;
            }
            match self.next_record() {
                Ok(Some(m)) => return Some(Ok(m)),
                Ok(None) => {}
                Err(e) => return self.stop(e),
            }
        }
    }
}

/// The topics of a bag with their types, message counts and time ranges, from its connection
/// and index records (chunks are decompressed only when the bag has no index records).
///
/// # Errors
/// As [`read_rosbag`] and its iterator.
pub fn rosbag_topics(path: &Path) -> Result<Vec<TopicInfo>, IoError> {
    let mut r = read_rosbag(path, None, ReadOptions::default())?;
    r.skip_chunks = true;
    for m in r.by_ref() {
        m?;
    }
    let mut times = std::mem::take(&mut r.index_times);
    if times.is_empty() {
        // No index: count the messages themselves.
        let mut r2 = read_rosbag(path, None, ReadOptions::default())?;
        while let Some(m) = r2.next() {
            let m = m?;
            let conn = r2
                .conns
                .iter()
                .find(|(_, t)| Arc::ptr_eq(t, &m.topic))
                .map(|(c, _)| *c);
            if let Some(c) = conn {
                times.entry(c).or_default().push(m.log_time_ns);
            }
        }
        r.conns = r2.conns;
    }
    let mut by_topic: HashMap<String, TopicInfo> = HashMap::new();
    for (conn, meta) in &r.conns {
        let t = times.get(conn).map(Vec::as_slice).unwrap_or_default();
        let e = by_topic
            .entry(meta.name.clone())
            .or_insert_with(|| TopicInfo {
                name: meta.name.clone(),
                type_name: meta.type_name.clone(),
                message_encoding: meta.message_encoding.clone(),
                schema_encoding: meta.schema_encoding.clone(),
                messages: 0,
                start_ns: None,
                end_ns: None,
            });
        e.messages += t.len() as u64;
        if let (Some(lo), Some(hi)) = (t.iter().min(), t.iter().max()) {
            e.start_ns = Some(e.start_ns.map_or(*lo, |s| s.min(*lo)));
            e.end_ns = Some(e.end_ns.map_or(*hi, |s| s.max(*hi)));
        }
    }
    let mut v: Vec<TopicInfo> = by_topic.into_values().collect();
    v.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(v)
}
