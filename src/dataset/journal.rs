//! The build journal (`.build-journal.jsonl`, schema `lidarstereo/dataset-journal/v1`): one
//! JSON line per frame as it completes, so a build killed before its manifest is written
//! resumes instead of starting over. Removed once the manifest is written.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::layout::{frame_files, tree_root};
use super::{BuildConfig, DatasetError, FrameRecord, Settings, Shard};
use crate::io::{IoError, Provenance};

/// File name of the journal, at the output's root (hidden: it is not part of the dataset).
pub(crate) const JOURNAL_NAME: &str = ".build-journal.jsonl";
/// Schema id of the journal's first line.
const JOURNAL_SCHEMA: &str = "lidarstereo/dataset-journal/v1";
/// The largest journal read back, bytes (as the manifest).
const MAX_JOURNAL_BYTES: u64 = 1 << 30;

/// The journal's first line: what build the frames after it belong to.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JournalHeader {
    schema: String,
    provenance: Provenance,
    settings: Settings,
    shard: Option<Shard>,
}

/// An open journal, appended to as frames complete (from any thread).
pub(crate) struct Journal {
    file: Mutex<std::fs::File>,
    path: PathBuf,
}

fn encode<T: Serialize>(v: &T, path: &Path) -> Result<String, DatasetError> {
    let mut s = serde_json::to_string(v).map_err(|e| IoError::Unrepresentable {
        format: "build journal",
        reason: e.to_string(),
        path: path.to_path_buf(),
    })?;
    s.push('\n');
    Ok(s)
}

impl Journal {
    /// A new journal in `out` for this build, holding `carried` (frames of an earlier journal
    /// still valid) from the start.
    pub(crate) fn start(
        out: &Path,
        provenance: &Provenance,
        settings: &Settings,
        shard: Option<Shard>,
        carried: &[FrameRecord],
    ) -> Result<Self, DatasetError> {
        let path = out.join(JOURNAL_NAME);
        let header = JournalHeader {
            schema: JOURNAL_SCHEMA.into(),
            provenance: provenance.clone(),
            settings: settings.clone(),
            shard,
        };
        let mut text = encode(&header, &path)?;
        for f in carried {
            text.push_str(&encode(f, &path)?);
        }
        crate::io::write_atomic(&path, text.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| IoError::os("open", &path, e))?;
        Ok(Self {
            file: Mutex::new(file),
            path,
        })
    }

    /// Appends a completed frame (its files are written already), one whole line at a time.
    pub(crate) fn record(&self, rec: &FrameRecord) -> Result<(), DatasetError> {
        let line = encode(rec, &self.path)?;
        let mut f = self
            .file
            .lock()
            .map_err(|_| DatasetError::Config("the build journal's lock was poisoned".into()))?;
        f.write_all(line.as_bytes())
            .and_then(|()| f.sync_data())
            .map_err(|e| IoError::os("write", &self.path, e).into())
    }

    /// Removes the journal (the manifest now says everything it did).
    pub(crate) fn remove(self) -> Result<(), DatasetError> {
        drop(self.file);
        std::fs::remove_file(&self.path).map_err(|e| IoError::os("remove", &self.path, e).into())
    }
}

/// The frames of `out`'s journal when it belongs to a build of these `settings` and `shard`
/// (else none). A torn last line, from a build killed while writing it, is ignored.
///
/// # Errors
/// [`IoError::UnsafePath`] when a frame lists a path that is not a plain relative one; io
/// errors.
pub(crate) fn read_journal(
    out: &Path,
    settings: &Settings,
    shard: Option<Shard>,
) -> Result<Option<Vec<FrameRecord>>, DatasetError> {
    let path = out.join(JOURNAL_NAME);
    let Ok(meta) = std::fs::metadata(&path) else {
        return Ok(None);
    };
    if meta.len() > MAX_JOURNAL_BYTES {
        return Ok(None);
    }
    let text = std::fs::read(&path).map_err(|e| IoError::os("read", &path, e))?;
    let text = String::from_utf8_lossy(&text);
    // Only whole lines: the part after the last newline may be cut short.
    let whole = text.rfind('\n').map_or("", |i| &text[..i]);
    let mut lines = whole.lines();
    let same = lines
        .next()
        .and_then(|l| serde_json::from_str::<JournalHeader>(l).ok())
        .is_some_and(|h| h.schema == JOURNAL_SCHEMA && h.settings == *settings && h.shard == shard);
    if !same {
        return Ok(None);
    }
    let mut frames = Vec::new();
    for line in lines {
        let Ok(f) = serde_json::from_str::<FrameRecord>(line) else {
            break;
        };
        for h in f.variants.iter().flat_map(|v| &v.outputs) {
            crate::io::check_relative(&h.path, &path)?;
        }
        frames.push(f);
    }
    Ok(Some(frames))
}

/// Removes the temporary files a killed build left (`.NAME.tmp-PID`, see
/// [`crate::io::write_atomic`]) in the folders a build of `cfg` writes to.
pub(crate) fn remove_stale_temporaries(out: &Path, cfg: &BuildConfig) {
    let mut dirs = vec![out.to_path_buf()];
    for &v in &cfg.variants {
        let root = tree_root(out, v, cfg.variants.len());
        for f in frame_files(cfg.layout, 0) {
            if let Some(parent) = super::layout::under(&root, &f).parent() {
                dirs.push(parent.to_path_buf());
            }
        }
        dirs.push(root);
    }
    dirs.sort();
    dirs.dedup();
    for d in dirs {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") && e.path().is_file() {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
