//! The state of one extraction, shared by the LVX path and the MCAP/bag path: writing a
//! capture once all it needs has arrived.

use std::path::{Path, PathBuf};

use crate::capture::accumulate::{CloudPiece, accumulate};
use crate::capture::extract_assembly::{Assembly, Outcome};
use crate::capture::extract_options::{
    ExtractError, ExtractOptions, ExtractProgress, ExtractReport,
};
use crate::capture::meta::{
    CAPTURE_SCHEMA, CaptureCloud, CaptureCloudSource, CaptureExtraction, CaptureMeta,
    CaptureSourceFile, write_capture_meta,
};
use crate::io::{CloudWriteOptions, IoError, Provenance, write_cloud};

/// The kind of recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Mcap,
    Bag,
    Lvx,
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
        if cloud.is_empty() {
            if !self.opts.keep_empty {
                // Its images may be written already: leave no half capture.
                if dir.exists() {
                    std::fs::remove_dir_all(&dir).map_err(|e| IoError::os("remove", &dir, e))?;
                }
                if ordered.is_empty() && !c.clouds.is_empty() {
                    // Every cloud of the window was bad: dropped, as for a bad image.
                    a.set_outcome(k, Outcome::Dropped);
                    self.report.captures_dropped += 1;
                } else {
                    a.set_outcome(k, Outcome::Empty);
                    self.report.empty_windows_skipped += 1;
                }
                return Ok(());
            }
            self.report.empty_captures_written += 1;
        }
        a.used_clouds.extend(pieces.keys().copied());
        a.set_outcome(k, Outcome::Written);
        create_dir(&dir)?;
        write_cloud(&cloud_path, &cloud, &CloudWriteOptions::default())?;
        let no_return = cloud.xyz_m().iter().filter(|q| **q == [0.0; 3]).count() as u64;
        self.report.points += cloud.len() as u64;
        let (left, left_source) = left.unzip();
        let (right, right_source) = right.unzip();
        let meta: CaptureMeta = CaptureMeta {
            schema: CAPTURE_SCHEMA.into(),
            provenance: self.provenance.clone(),
            capture: u32::try_from(k).unwrap_or(u32::MAX),
            stamp_ns: c.stamp_ns,
            stereo_skew_ns: c
                .left
                .zip(c.right)
                .map(|(l, r)| r.stamp_ns.saturating_sub(l.stamp_ns)),
            left,
            right,
            cloud: CaptureCloud {
                file: "cloud.pcd".into(),
                // accumulate() writes times as seconds after the capture's stamp.
                time_origin_ns: c.stamp_ns,
                points: cloud.len() as u64,
                no_return_points: no_return,
            },
            extraction: Some(CaptureExtraction {
                source: CaptureSourceFile {
                    path: self.input.display().to_string(),
                    format: self.format.into(),
                },
                left: left_source,
                right: right_source,
                cloud: CaptureCloudSource {
                    topic: cloud_topic.map(str::to_string),
                    type_name: cloud_type.into(),
                    window_ns: c.window_ns,
                    message_indices: c.clouds.clone(),
                },
            }),
            synth: None,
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
            a.set_outcome(k, Outcome::Dropped);
            job.report.captures_dropped += 1;
        }
    }
    Ok(())
}
