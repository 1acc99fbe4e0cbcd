//! Captures from a recording: an MCAP file, a ROS 1 bag or a Livox LVX file becomes a captures
//! folder (`NNNNNN/left.png right.png cloud.pcd meta.json`, DESIGN.md).
//!
//! Two streamed passes, so memory stays far below the file size: the first decodes only header
//! stamps and plans the captures ([`super::recording_pairing`]); the second decodes the chosen
//! images (written at once) and the clouds of the planned windows, each kept until the last
//! capture that needs it is written. The plan sorts by stamp, so the captures do not depend on
//! the order the file holds its messages in. It lives in `io` because it reads recordings and
//! writes capture folders; `dataset build` calls it with a recording as input.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use super::capture_extract_cloud::{
    CAPTURE_SCHEMA, CaptureCloudSource, CaptureImageSource, CaptureMetaFile, CaptureSourceFile,
    CloudPiece, accumulate, write_capture_meta,
};
use super::lvx::{LvxVersion, read_lvx};
use super::mcap_read::{McapMessages, looks_like_mcap, mcap_topics, read_mcap};
use super::provenance::Provenance;
use super::recording::{RawMessage, ReadOptions, SkipReport, message_error};
use super::recording_pairing::{
    CapturePlan, CloudSpan, PairingOptions, PlannedCapture, Stamped, plan_cloud_captures,
    plan_image_captures,
};
use super::ros::{SensorKind, SensorMsg, TopicDecoder};
use super::rosbag_read::{BagMessages, looks_like_rosbag, read_rosbag, rosbag_topics};
use super::{CloudWriteOptions, IoError, write_cloud, write_image};

/// What `capture extract` does.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractOptions {
    /// The left image topic (required unless `cloud_only`).
    pub left_topic: Option<String>,
    /// The right image topic.
    pub right_topic: Option<String>,
    /// The cloud topic (PointCloud2 or Livox CustomMsg); unused for LVX files.
    pub cloud_topic: Option<String>,
    /// Cloud accumulation window centred on each capture's stamp, seconds.
    pub window_s: f64,
    /// Largest left/right stamp difference of a pair, milliseconds.
    pub max_skew_ms: f64,
    /// Keep one capture every this many seconds (`None`: every pair).
    pub every_s: Option<f64>,
    /// Write clouds only (windows stepping by `every_s`, or by the window); LVX files always do.
    pub cloud_only: bool,
    /// Keep the good messages of a recording with bad ones, counting them.
    pub skip_bad: bool,
    /// Write into a folder that is not empty.
    pub force: bool,
    /// The command line, for provenance.
    pub command_line: Vec<String>,
}

impl Default for ExtractOptions {
    /// No topics, a 3 s window, 20 ms skew, every pair, strict.
    fn default() -> Self {
        Self {
            left_topic: None,
            right_topic: None,
            cloud_topic: None,
            window_s: 3.0,
            max_skew_ms: 20.0,
            every_s: None,
            cloud_only: false,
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
}

impl ExtractReport {
    fn absorb(&mut self, r: &SkipReport) {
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

/// Extracts captures from `input` into `out` (see the module docs).
///
/// # Errors
/// [`ExtractError`]: bad options, a missing topic or one of the wrong type, a bad recording
/// (naming the file, topic, message index or byte offset; with `skip_bad` bad messages are
/// counted instead), a folder that cannot be written.
pub fn capture_extract(
    input: &Path,
    out: &Path,
    opts: &ExtractOptions,
) -> Result<ExtractReport, ExtractError> {
    capture_extract_with_progress(input, out, opts, &mut |_| {})
}

/// [`capture_extract`], calling `progress` as it reads.
///
/// # Errors
/// As [`capture_extract`].
pub fn capture_extract_with_progress(
    input: &Path,
    out: &Path,
    opts: &ExtractOptions,
    progress: &mut dyn FnMut(&ExtractProgress),
) -> Result<ExtractReport, ExtractError> {
    let pairing = pairing_options(opts)?;
    let kind = recording_kind(input)?;
    check_out(out, opts.force)?;
    let provenance = Provenance::for_run(opts.command_line.clone(), &[input])?;
    let mut report = ExtractReport {
        schema: "lidarstereo/capture-extract/v1".into(),
        input: input.display().to_string(),
        out: out.display().to_string(),
        ..ExtractReport::default()
    };
    let mut job = Job {
        input,
        out,
        opts,
        provenance,
        report: &mut report,
        progress,
        format: "",
        written: 0,
    };
    match kind {
        Kind::Lvx => extract_lvx(&mut job, &pairing)?,
        Kind::Mcap | Kind::Bag => extract_recording(&mut job, kind, &pairing)?,
    }
    Ok(report)
}

fn ms_to_ns(v: f64) -> i64 {
    (v * 1e6).round() as i64
}

fn pairing_options(opts: &ExtractOptions) -> Result<PairingOptions, ExtractError> {
    let bad = |reason: String| Err(ExtractError::BadOptions { reason });
    if !(opts.window_s.is_finite() && opts.window_s > 0.0) {
        return bad(format!(
            "--window-s must be positive, got {}",
            opts.window_s
        ));
    }
    if !(opts.max_skew_ms.is_finite() && opts.max_skew_ms >= 0.0) {
        return bad(format!(
            "--max-skew-ms must be ≥ 0, got {}",
            opts.max_skew_ms
        ));
    }
    if let Some(e) = opts.every_s.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return bad(format!("--every-s must be positive, got {e}"));
    }
    Ok(PairingOptions {
        max_skew_ns: ms_to_ns(opts.max_skew_ms),
        window_ns: ms_to_ns(opts.window_s * 1e3),
        every_ns: opts.every_s.map(|e| ms_to_ns(e * 1e3)),
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Mcap,
    Bag,
    Lvx,
}

fn recording_kind(path: &Path) -> Result<Kind, ExtractError> {
    use std::io::Read;
    let mut head = [0_u8; 16];
    let mut f = std::fs::File::open(path).map_err(|e| IoError::os("open", path, e))?;
    let n = f
        .read(&mut head)
        .map_err(|e| IoError::os("read", path, e))?;
    let head = head.get(..n).unwrap_or_default();
    if looks_like_mcap(head) {
        Ok(Kind::Mcap)
    } else if looks_like_rosbag(head) {
        Ok(Kind::Bag)
    } else if super::lvx::looks_like_lvx(head) {
        Ok(Kind::Lvx)
    } else {
        Err(IoError::UnknownFormat {
            reason: "not an MCAP file, a ROS bag or a Livox LVX file".into(),
            path: path.to_path_buf(),
        }
        .into())
    }
}

/// Refuses a non-empty `out` without `force`; the folder itself is made with the first capture,
/// so a run that fails on its input leaves nothing behind.
fn check_out(out: &Path, force: bool) -> Result<(), ExtractError> {
    if out.exists() {
        let mut entries =
            std::fs::read_dir(out).map_err(|e| IoError::os("read directory", out, e))?;
        if entries.next().is_some() && !force {
            return Err(ExtractError::OutNotEmpty { path: out.into() });
        }
    }
    Ok(())
}

/// The state shared by both kinds of input.
struct Job<'a> {
    input: &'a Path,
    out: &'a Path,
    opts: &'a ExtractOptions,
    provenance: Provenance,
    report: &'a mut ExtractReport,
    progress: &'a mut dyn FnMut(&ExtractProgress),
    format: &'static str,
    written: u64,
}

/// What the second pass has gathered for one capture.
#[derive(Default)]
struct Pending {
    left: Option<CaptureImageSource>,
    right: Option<CaptureImageSource>,
    pieces: HashMap<u64, Arc<CloudPiece>>,
    clouds_left: usize,
    dropped: bool,
}

/// The second pass's bookkeeping: which message goes to which capture.
struct Assembly {
    plan: CapturePlan,
    pending: Vec<Pending>,
    left_of: HashMap<u64, usize>,
    right_of: HashMap<u64, usize>,
    cloud_of: HashMap<u64, Vec<usize>>,
    done: HashSet<usize>,
}

impl Assembly {
    fn new(plan: CapturePlan) -> Self {
        let mut a = Self {
            pending: plan
                .captures
                .iter()
                .map(|c| Pending {
                    clouds_left: c.clouds.len(),
                    ..Pending::default()
                })
                .collect(),
            left_of: HashMap::new(),
            right_of: HashMap::new(),
            cloud_of: HashMap::new(),
            done: HashSet::new(),
            plan: CapturePlan::default(),
        };
        for (k, c) in plan.captures.iter().enumerate() {
            if let Some(l) = c.left {
                a.left_of.insert(l.ordinal, k);
            }
            if let Some(r) = c.right {
                a.right_of.insert(r.ordinal, k);
            }
            for &o in &c.clouds {
                a.cloud_of.entry(o).or_default().push(k);
            }
        }
        a.plan = plan;
        a
    }

    fn capture(&self, k: usize) -> Option<&PlannedCapture> {
        self.plan.captures.get(k)
    }

    fn is_complete(&self, k: usize) -> bool {
        let (Some(c), Some(p)) = (self.plan.captures.get(k), self.pending.get(k)) else {
            return false;
        };
        !p.dropped
            && !self.done.contains(&k)
            && p.clouds_left == 0
            && (c.left.is_none() || p.left.is_some())
            && (c.right.is_none() || p.right.is_some())
    }

    /// A cloud message arrived (`None`: it was bad and skipped).
    fn add_cloud(&mut self, ordinal: u64, piece: Option<Arc<CloudPiece>>) -> Vec<usize> {
        let ks = self.cloud_of.remove(&ordinal).unwrap_or_default();
        for &k in &ks {
            if let Some(p) = self.pending.get_mut(k) {
                p.clouds_left = p.clouds_left.saturating_sub(1);
                if let Some(piece) = &piece {
                    p.pieces.insert(ordinal, Arc::clone(piece));
                }
            }
        }
        ks
    }

    fn drop_capture(&mut self, k: usize) {
        if let Some(p) = self.pending.get_mut(k) {
            *p = Pending {
                dropped: true,
                ..Pending::default()
            };
        }
    }
}

impl Job<'_> {
    fn tick(&mut self, pass: u8, bytes_read: u64, file_len: u64) {
        (self.progress)(&ExtractProgress {
            pass,
            bytes_read,
            file_len,
            captures_written: self.written,
        });
    }

    /// Writes capture `k` when everything it needs has arrived.
    fn finish_if_complete(
        &mut self,
        a: &mut Assembly,
        k: usize,
        cloud_topic: Option<&str>,
        cloud_type: &str,
    ) -> Result<(), ExtractError> {
        if !a.is_complete(k) {
            return Ok(());
        }
        let Some(c) = a.capture(k).cloned() else {
            return Ok(());
        };
        let Some(p) = a.pending.get_mut(k) else {
            return Ok(());
        };
        let pieces = std::mem::take(&mut p.pieces);
        let (left, right) = (p.left.take(), p.right.take());
        a.done.insert(k);
        let ordered: Vec<&CloudPiece> = c
            .clouds
            .iter()
            .filter_map(|o| pieces.get(o).map(AsRef::as_ref))
            .collect();
        let dir = capture_dir(self.out, k);
        let cloud_path = dir.join("cloud.pcd");
        let cloud = accumulate(&ordered, c.window_ns, c.stamp_ns).map_err(|reason| {
            IoError::Unrepresentable {
                format: "PCD",
                reason,
                path: cloud_path.clone(),
            }
        })?;
        create_dir(&dir)?;
        write_cloud(&cloud_path, &cloud, &CloudWriteOptions::default())?;
        let no_return = cloud.xyz_m().iter().filter(|q| **q == [0.0; 3]).count() as u64;
        self.report.points += cloud.len() as u64;
        let meta = CaptureMetaFile {
            schema: CAPTURE_SCHEMA.into(),
            provenance: self.provenance.clone(),
            capture: u32::try_from(k).unwrap_or(u32::MAX),
            source: CaptureSourceFile {
                path: self.input.display().to_string(),
                format: self.format.into(),
            },
            stamp_ns: c.stamp_ns,
            stereo_skew_ns: c
                .left
                .zip(c.right)
                .map(|(l, r)| r.stamp_ns.saturating_sub(l.stamp_ns)),
            left,
            right,
            cloud: CaptureCloudSource {
                file: "cloud.pcd".into(),
                topic: cloud_topic.map(str::to_string),
                type_name: cloud_type.into(),
                window_ns: c.window_ns,
                message_indices: c.clouds.clone(),
                points: cloud.len() as u64,
                no_return_points: no_return,
                time_field: "seconds after stamp_ns".into(),
            },
        };
        // meta.json last: its presence says the capture is whole.
        write_capture_meta(&dir.join("meta.json"), &meta)?;
        self.written += 1;
        self.report.captures += 1;
        Ok(())
    }
}

fn capture_dir(out: &Path, k: usize) -> PathBuf {
    out.join(format!("{k:06}"))
}

fn create_dir(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::os("create directory", dir, e))
}

/// An MCAP or bag message stream.
enum Messages {
    Mcap(Box<McapMessages>),
    Bag(Box<BagMessages>),
}

impl Messages {
    fn open(kind: Kind, path: &Path, topics: &[String], skip_bad: bool) -> Result<Self, IoError> {
        let o = ReadOptions { skip_bad };
        Ok(if kind == Kind::Bag {
            Self::Bag(Box::new(read_rosbag(path, Some(topics), o)?))
        } else {
            Self::Mcap(Box::new(read_mcap(path, Some(topics), o)?))
        })
    }

    fn report(&self) -> &SkipReport {
        match self {
            Self::Mcap(m) => &m.report,
            Self::Bag(b) => &b.report,
        }
    }
}

impl Iterator for Messages {
    type Item = Result<RawMessage, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Self::Mcap(m) => m.next(),
            Self::Bag(b) => b.next(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Left,
    Right,
    Cloud,
}

/// The roles' topics and their decoders.
struct Topics {
    names: Vec<(Role, String)>,
    decoders: HashMap<String, TopicDecoder>,
    counts: [u64; 3],
    format: &'static str,
    path: PathBuf,
    skip_bad: bool,
}

impl Topics {
    fn role(&self, topic: &str) -> Option<Role> {
        self.names.iter().find(|(_, n)| n == topic).map(|(r, _)| *r)
    }

    /// The message's role and ordinal (counted whether it decodes or not).
    fn next_ordinal(&mut self, msg: &RawMessage) -> Option<(Role, u64)> {
        let role = self.role(&msg.topic.name)?;
        let slot = self.counts.get_mut(role as usize)?;
        let o = *slot;
        *slot += 1;
        Some((role, o))
    }

    fn decoder(&mut self, msg: &RawMessage) -> Result<&TopicDecoder, IoError> {
        let name = &msg.topic.name;
        if !self.decoders.contains_key(name) {
            let d = msg
                .topic
                .decoder()
                .map_err(|e| message_error(self.format, &self.path, msg, &e))?;
            self.decoders.insert(name.clone(), d);
        }
        self.decoders.get(name).ok_or_else(|| {
            IoError::format(
                self.format,
                &self.path,
                None,
                format!("no decoder for {name}"),
            )
        })
    }

    /// Decodes `msg` with `f`; a failure is an error, or with `skip_bad` a skip (`Ok(None)`).
    fn decode<T>(
        &mut self,
        msg: &RawMessage,
        report: &mut SkipReport,
        f: impl FnOnce(&TopicDecoder, &[u8], &Path) -> Result<T, super::ros::MsgError>,
    ) -> Result<Option<T>, IoError> {
        let path = self.path.clone();
        let (format, skip_bad) = (self.format, self.skip_bad);
        let d = self.decoder(msg)?;
        match f(d, &msg.data, &path) {
            Ok(v) => Ok(Some(v)),
            Err(e) => {
                let err = message_error(format, &path, msg, &e);
                if skip_bad {
                    report.skip(err.to_string());
                    Ok(None)
                } else {
                    Err(err)
                }
            }
        }
    }
}

fn check_topics(
    path: &Path,
    kind: Kind,
    names: &[(Role, String)],
) -> Result<HashMap<String, String>, ExtractError> {
    let listed = if kind == Kind::Bag {
        rosbag_topics(path)?
    } else {
        mcap_topics(path)?
    };
    let types: HashMap<String, String> = listed
        .iter()
        .map(|t| (t.name.clone(), t.type_name.clone()))
        .collect();
    for (role, name) in names {
        let Some(type_name) = types.get(name) else {
            let mut available: Vec<&str> = listed.iter().map(|t| t.name.as_str()).collect();
            available.sort_unstable();
            return Err(ExtractError::MissingTopic {
                topic: name.clone(),
                available: available.join(", "),
                path: path.into(),
            });
        };
        let kind = SensorKind::of_type(type_name);
        let (ok, role_name, want) = match role {
            Role::Left | Role::Right => (
                matches!(kind, Some(SensorKind::Image | SensorKind::CompressedImage)),
                if *role == Role::Left { "left" } else { "right" },
                "sensor_msgs/Image or sensor_msgs/CompressedImage",
            ),
            Role::Cloud => (
                matches!(
                    kind,
                    Some(SensorKind::PointCloud2 | SensorKind::LivoxCustom)
                ),
                "cloud",
                "sensor_msgs/PointCloud2 or a Livox CustomMsg",
            ),
        };
        if !ok {
            return Err(ExtractError::WrongType {
                topic: name.clone(),
                type_name: type_name.clone(),
                role: role_name,
                want,
                path: path.into(),
            });
        }
    }
    Ok(types)
}

fn role_names(opts: &ExtractOptions) -> Result<Vec<(Role, String)>, ExtractError> {
    let bad = |reason: &str| {
        Err(ExtractError::BadOptions {
            reason: reason.into(),
        })
    };
    let Some(cloud) = opts.cloud_topic.clone() else {
        return bad("--cloud-topic is needed for an MCAP file or a bag");
    };
    let mut names = vec![(Role::Cloud, cloud)];
    if !opts.cloud_only {
        let Some(left) = opts.left_topic.clone() else {
            return bad("--left-topic is needed (or --cloud-only)");
        };
        names.push((Role::Left, left));
        if let Some(r) = &opts.right_topic {
            names.push((Role::Right, r.clone()));
        }
    }
    let mut seen = HashSet::new();
    for (_, n) in &names {
        if !seen.insert(n.as_str()) {
            return bad(&format!("topic {n} is given for two roles"));
        }
    }
    Ok(names)
}

fn file_len(path: &Path) -> Result<u64, IoError> {
    Ok(std::fs::metadata(path)
        .map_err(|e| IoError::os("read", path, e))?
        .len())
}

fn extract_recording(
    job: &mut Job,
    kind: Kind,
    pairing: &PairingOptions,
) -> Result<(), ExtractError> {
    let path = job.input;
    job.format = if kind == Kind::Bag { "bag" } else { "mcap" };
    job.report.format = job.format.into();
    let names = role_names(job.opts)?;
    let types = check_topics(path, kind, &names)?;
    let topic_list: Vec<String> = names.iter().map(|(_, n)| n.clone()).collect();
    let len = file_len(path)?;
    let container = if kind == Kind::Bag {
        super::rosbag_read::FORMAT
    } else {
        super::mcap_read::FORMAT
    };
    let mut topics = Topics {
        names: names.clone(),
        decoders: HashMap::new(),
        counts: [0; 3],
        format: container,
        path: path.to_path_buf(),
        skip_bad: job.opts.skip_bad,
    };

    // Pass 1: header stamps.
    let (mut left, mut right, mut clouds) = (Vec::new(), Vec::new(), Vec::new());
    let mut skips = SkipReport::default();
    let mut stream = Messages::open(kind, path, &topic_list, job.opts.skip_bad)?;
    for msg in stream.by_ref() {
        let msg = msg?;
        let Some((role, ordinal)) = topics.next_ordinal(&msg) else {
            continue;
        };
        let stamp = topics.decode(&msg, &mut skips, |d, data, _| {
            let v = d.decode(data)?;
            Ok(v.header()?.stamp.ns())
        })?;
        job.tick(1, msg.file_offset, len);
        let Some(stamp_ns) = stamp else { continue };
        let s = Stamped { stamp_ns, ordinal };
        match role {
            Role::Left => left.push(s),
            Role::Right => right.push(s),
            Role::Cloud => clouds.push(CloudSpan {
                ordinal,
                start_ns: stamp_ns,
                end_ns: stamp_ns,
            }),
        }
    }
    job.report.absorb(&skips);
    job.report.absorb(stream.report());
    job.report.left_messages = topics.counts[Role::Left as usize];
    job.report.right_messages = topics.counts[Role::Right as usize];
    job.report.cloud_messages = topics.counts[Role::Cloud as usize];
    let plan = if job.opts.cloud_only {
        plan_cloud_captures(&clouds, pairing)
    } else {
        plan_image_captures(
            &left,
            job.opts.right_topic.as_ref().map(|_| right.as_slice()),
            &clouds,
            pairing,
        )
    };
    job.report.unpaired_left = plan.unpaired_left;
    job.report.unpaired_right = plan.unpaired_right;
    job.report.thinned = plan.thinned;
    if plan.captures.is_empty() {
        return Err(ExtractError::NoCaptures {
            reason: format!(
                "{} left, {} right and {} cloud messages, {} left images unpaired within \
                 {} ms",
                left.len(),
                right.len(),
                clouds.len(),
                plan.unpaired_left,
                job.opts.max_skew_ms
            ),
            path: path.into(),
        });
    }

    // Pass 2: decode and write.
    let name_of = |role: Role| {
        names
            .iter()
            .find(|(r, _)| *r == role)
            .map(|(_, n)| n.clone())
            .unwrap_or_default()
    };
    let cloud_topic = name_of(Role::Cloud);
    let cloud_type = types.get(&cloud_topic).cloned().unwrap_or_default();
    let mut a = Assembly::new(plan);
    topics.counts = [0; 3];
    let mut skips = SkipReport::default();
    let mut stream = Messages::open(kind, path, &topic_list, job.opts.skip_bad)?;
    for msg in stream.by_ref() {
        let msg = msg?;
        let Some((role, ordinal)) = topics.next_ordinal(&msg) else {
            continue;
        };
        job.tick(2, msg.file_offset, len);
        let touched = match role {
            Role::Left | Role::Right => {
                let map = if role == Role::Left {
                    &a.left_of
                } else {
                    &a.right_of
                };
                let Some(&k) = map.get(&ordinal) else {
                    continue;
                };
                let topic = msg.topic.name.clone();
                let image = topics.decode(&msg, &mut skips, |d, data, src| {
                    match d.decode_sensor(data, src, &topic)? {
                        SensorMsg::Image(h, img) => Ok((h.stamp.ns(), img)),
                        _ => Err(super::ros::MsgError::Invalid("not an image".into())),
                    }
                })?;
                let Some((stamp_ns, img)) = image else {
                    a.drop_capture(k);
                    job.report.captures_dropped += 1;
                    continue;
                };
                let file = if role == Role::Left {
                    "left.png"
                } else {
                    "right.png"
                };
                let dir = capture_dir(job.out, k);
                create_dir(&dir)?;
                write_image(&dir.join(file), &img)?;
                let src = CaptureImageSource {
                    file: file.into(),
                    topic: msg.topic.name.clone(),
                    type_name: msg.topic.type_name.clone(),
                    message_index: ordinal,
                    stamp_ns,
                    size_px: [img.width(), img.height()],
                };
                if let Some(p) = a.pending.get_mut(k) {
                    if role == Role::Left {
                        p.left = Some(src);
                    } else {
                        p.right = Some(src);
                    }
                }
                vec![k]
            }
            Role::Cloud => {
                if !a.cloud_of.contains_key(&ordinal) {
                    continue;
                }
                let topic = msg.topic.name.clone();
                let piece = topics.decode(&msg, &mut skips, |d, data, src| {
                    match d.decode_sensor(data, src, &topic)? {
                        SensorMsg::Cloud(h, c) => Ok(CloudPiece::from_cloud(&c, h.stamp.ns())),
                        SensorMsg::Livox(scan) => Ok(CloudPiece::from_livox(&scan)),
                        _ => Err(super::ros::MsgError::Invalid("not a point cloud".into())),
                    }
                })?;
                a.add_cloud(ordinal, piece.map(Arc::new))
            }
        };
        for k in touched {
            job.finish_if_complete(&mut a, k, Some(&cloud_topic), &cloud_type)?;
        }
    }
    // The container's own report was taken in pass 1, which met the same bytes.
    job.report.absorb(&skips);
    finish_rest(job, &mut a, Some(&cloud_topic), &cloud_type)
}

/// Captures still pending when the stream ended (cut short under `skip_bad`): written when
/// only cloud messages are missing, dropped when an image is.
fn finish_rest(
    job: &mut Job,
    a: &mut Assembly,
    cloud_topic: Option<&str>,
    cloud_type: &str,
) -> Result<(), ExtractError> {
    for k in 0..a.pending.len() {
        if a.done.contains(&k) || a.pending.get(k).is_some_and(|p| p.dropped) {
            continue;
        }
        if let Some(p) = a.pending.get_mut(k) {
            p.clouds_left = 0;
        }
        if a.is_complete(k) {
            job.finish_if_complete(a, k, cloud_topic, cloud_type)?;
        } else {
            job.report.captures_dropped += 1;
        }
    }
    Ok(())
}

fn extract_lvx(job: &mut Job, pairing: &PairingOptions) -> Result<(), ExtractError> {
    let path = job.input;
    let o = ReadOptions {
        skip_bad: job.opts.skip_bad,
    };
    // Pass 1: the time span of each frame.
    let mut reader = read_lvx(path, o)?;
    let version = reader.header().version;
    job.format = version.name();
    job.report.format = job.format.into();
    let len = reader.file_len();
    let mut spans = Vec::new();
    let mut ordinal = 0_u64;
    while let Some(frame) = reader.next() {
        let f = frame?;
        job.tick(1, reader.bytes_read(), len);
        let t = &f.points.time_ns;
        if let (Some(lo), Some(hi)) = (t.iter().min(), t.iter().max()) {
            spans.push(CloudSpan {
                ordinal,
                start_ns: i64::try_from(*lo).unwrap_or(i64::MAX),
                end_ns: i64::try_from(*hi).unwrap_or(i64::MAX),
            });
        }
        ordinal += 1;
    }
    job.report.absorb(&reader.report);
    job.report.cloud_messages = spans.len() as u64;
    let plan = plan_cloud_captures(&spans, pairing);
    if plan.captures.is_empty() {
        return Err(ExtractError::NoCaptures {
            reason: format!("{ordinal} frames, none with points"),
            path: path.into(),
        });
    }
    // Pass 2: accumulate.
    let type_name = match version {
        LvxVersion::V1 => "lvx frames",
        LvxVersion::V2 => "lvx2 frames",
    };
    let mut a = Assembly::new(plan);
    let mut reader = read_lvx(path, o)?;
    let mut ordinal = 0_u64;
    while let Some(frame) = reader.next() {
        let f = frame?;
        job.tick(2, reader.bytes_read(), len);
        if a.cloud_of.contains_key(&ordinal) {
            let piece = Arc::new(CloudPiece::from_lvx(&f.points));
            for k in a.add_cloud(ordinal, Some(piece)) {
                job.finish_if_complete(&mut a, k, None, type_name)?;
            }
        }
        ordinal += 1;
    }
    finish_rest(job, &mut a, None, type_name)
}
