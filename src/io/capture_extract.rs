//! Captures from a recording: an MCAP file, a ROS 1 bag or a Livox LVX file becomes a captures
//! folder (`NNNNNN/left.png right.png cloud.pcd meta.json`, DESIGN.md).
//!
//! Two streamed passes, so memory stays far below the file size: the first decodes only header
//! stamps and plans the captures ([`super::recording_pairing`]); the second decodes the chosen
//! images (written at once) and the clouds of the planned windows, each kept until the last
//! capture that needs it is written. The plan sorts by stamp, so the captures do not depend on
//! the order the file holds its messages in. It lives in `io` because it reads recordings and
//! writes capture folders; `dataset build` calls it with a recording as input.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use super::capture_extract_assembly::Assembly;
use super::capture_extract_cloud::{
    CAPTURE_SCHEMA, CaptureCloudSource, CaptureMetaFile, CaptureSourceFile, CloudPiece, accumulate,
    write_capture_meta,
};
use super::provenance::Provenance;
use super::recording_pairing::{CloudSpan, PairingOptions, plan_cloud_captures};
use super::{CloudWriteOptions, IoError, write_cloud};
use crate::io::recording::lvx::{LvxVersion, read_lvx};
use crate::io::recording::mcap_read::looks_like_mcap;
use crate::io::recording::messages::{ReadOptions, SkipReport};
use crate::io::recording::rosbag_read::looks_like_rosbag;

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
        Kind::Mcap | Kind::Bag => {
            super::capture_extract_recording::extract_recording(&mut job, kind, &pairing)?;
        }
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
pub(super) enum Kind {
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
    } else if crate::io::recording::lvx::looks_like_lvx(head) {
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
pub(super) struct Job<'a> {
    pub(super) input: &'a Path,
    pub(super) out: &'a Path,
    pub(super) opts: &'a ExtractOptions,
    pub(super) provenance: Provenance,
    pub(super) report: &'a mut ExtractReport,
    pub(super) progress: &'a mut dyn FnMut(&ExtractProgress),
    pub(super) format: &'static str,
    pub(super) written: u64,
}

impl Job<'_> {
    pub(super) fn tick(&mut self, pass: u8, bytes_read: u64, file_len: u64) {
        (self.progress)(&ExtractProgress {
            pass,
            bytes_read,
            file_len,
            captures_written: self.written,
        });
    }

    /// Writes capture `k` when everything it needs has arrived.
    pub(super) fn finish_if_complete(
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

pub(super) fn capture_dir(out: &Path, k: usize) -> PathBuf {
    out.join(format!("{k:06}"))
}

pub(super) fn create_dir(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::os("create directory", dir, e))
}

/// Captures still pending when the stream ended (cut short under `skip_bad`): written when
/// only cloud messages are missing, dropped when an image is.
pub(super) fn finish_rest(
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
    if job.opts.left_topic.is_some() || job.opts.right_topic.is_some() {
        return Err(ExtractError::BadOptions {
            reason: format!(
                "{} is a Livox LVX file, which holds no images: drop the image topics \
                 (LVX input writes accumulated clouds, as --cloud-only)",
                path.display()
            ),
        });
    }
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
            let piece = Arc::new(CloudPiece::from_lvx(f.points));
            for k in a.add_cloud(ordinal, Some(piece)) {
                job.finish_if_complete(&mut a, k, None, type_name)?;
            }
        }
        ordinal += 1;
    }
    finish_rest(job, &mut a, None, type_name)
}
