//! Captures from a recording: an MCAP file, a ROS 1 bag or a Livox LVX file becomes a captures
//! folder (`NNNNNN/left.png right.png cloud.pcd meta.json`, DESIGN.md).
//!
//! Two streamed passes, so memory stays far below the file size: the first decodes only header
//! stamps and plans the captures ([`super::pairing`]); the second decodes the chosen
//! images (written at once) and the clouds of the planned windows, each kept until the last
//! capture that needs it is written. The plan sorts by stamp, so the captures do not depend on
//! the order the file holds its messages in. `dataset build` calls it with a recording as input.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::capture::accumulate::CloudPiece;
use crate::capture::extract_account::{TopicSeen, cloud_account};
use crate::capture::extract_assembly::Assembly;
use crate::capture::extract_job::{Job, Kind, finish_rest};
use crate::capture::extract_marker::{EXTRACTION_MARKER_NAME, write_marker};
use crate::capture::extract_options::{
    ExtractError, ExtractOptions, ExtractProgress, ExtractReport,
};
use crate::capture::extract_recording::extract_recording;
use crate::capture::pairing::{CloudSpan, PairingOptions, plan_cloud_captures};
use crate::io::{
    IoError, LvxVersion, Provenance, ReadOptions, looks_like_lvx, looks_like_mcap,
    looks_like_rosbag, read_lvx,
};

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
    // Captures go to a sibling folder that replaces `out` only once all are written: a failed
    // run leaves `out` as it was.
    let staging = staging_dir(out);
    remove_if_present(&staging)?;
    let mut job = Job {
        input,
        out: &staging,
        opts,
        provenance,
        report: &mut report,
        progress,
        format: "",
        written: 0,
    };
    let result = match kind {
        Kind::Lvx => extract_lvx(&mut job, &pairing),
        Kind::Mcap | Kind::Bag => extract_recording(&mut job, kind, &pairing).map(|_| ()),
    };
    let provenance = job.provenance.clone();
    let result = result.and_then(|()| {
        let recording_sha256 = provenance
            .inputs
            .first()
            .map(|h| h.sha256.clone())
            .unwrap_or_default();
        std::fs::create_dir_all(&staging)
            .map_err(|e| IoError::os("create directory", &staging, e))?;
        write_marker(&staging, &provenance, &recording_sha256, report.captures)?;
        publish(&staging, out)?;
        Ok(())
    });
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result.map(|()| report)
}

/// `.NAME.partial-PID` beside `out`.
fn staging_dir(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

fn remove_if_present(dir: &Path) -> Result<(), IoError> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| IoError::os("remove", dir, e))?;
    }
    Ok(())
}

/// Moves the finished extraction in `staging` to `out`. An absent or empty `out` is replaced
/// by one rename. A non-empty one (`--force`) loses its marker first, then its capture folders
/// (six-digit names: what an earlier extraction wrote; other files are left alone), then gets
/// the new captures and, last, the new marker.
fn publish(staging: &Path, out: &Path) -> Result<(), IoError> {
    if out.exists() {
        // Fails when not empty, which the per-entry path below handles.
        let _ = std::fs::remove_dir(out);
    }
    if !out.exists() {
        return std::fs::rename(staging, out).map_err(|e| IoError::os("rename into place", out, e));
    }
    let marker = out.join(EXTRACTION_MARKER_NAME);
    if marker.exists() {
        std::fs::remove_file(&marker).map_err(|e| IoError::os("remove", &marker, e))?;
    }
    let entries = std::fs::read_dir(out).map_err(|e| IoError::os("read directory", out, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| IoError::os("read directory", out, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.len() == 6 && name.bytes().all(|b| b.is_ascii_digit()) && entry.path().is_dir() {
            remove_if_present(&entry.path())?;
        }
    }
    let mut names: Vec<_> = std::fs::read_dir(staging)
        .map_err(|e| IoError::os("read directory", staging, e))?
        .filter_map(Result::ok)
        .map(|e| e.file_name())
        .filter(|n| n != EXTRACTION_MARKER_NAME)
        .collect();
    names.sort();
    names.push(EXTRACTION_MARKER_NAME.into());
    for n in names {
        let (from, to) = (staging.join(&n), out.join(&n));
        if to.is_dir() {
            remove_if_present(&to)?;
        }
        std::fs::rename(&from, &to).map_err(|e| IoError::os("rename into place", &to, e))?;
    }
    std::fs::remove_dir(staging).map_err(|e| IoError::os("remove", staging, e))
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
        keep_empty: opts.keep_empty,
    })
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
    } else if looks_like_lvx(head) {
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
    if !pairing.keep_empty {
        job.report.empty_windows_skipped = plan.empty_windows;
    }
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
    finish_rest(job, &mut a, None, type_name)?;
    let seen = TopicSeen {
        topic: None,
        messages: spans.len() as u64,
        bad: 0,
    };
    job.report
        .topics
        .push(cloud_account(&a, &seen, true, pairing));
    Ok(())
}
