//! `dataset build`: every capture of a folder (or of one shard of it) into the layout, with
//! resume, `--force`, `--strict`, splits and the manifest.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::capture_problem::CaptureProblem;
use super::frame::{FrameContext, FrameFailure, build_frame, input_hashes, sha256_hex};
use super::journal::{Journal, read_journal, remove_stale_temporaries};
use super::layout::{frame_files, listed_under, tree_root};
use super::manifest::manifest_text;
use super::reframe::Reframe;
use super::split_folders::{in_split, place_frames};
use super::{
    BuildConfig, Capture, DatasetError, FrameRecord, MANIFEST_NAME, MANIFEST_SCHEMA, Manifest,
    SPLIT_FILES, Settings, Shard, SkippedCapture, SplitCounts, assign_splits, list_captures,
    read_manifest,
};
use crate::camera::Rig;
use crate::io::{self, IoError, Provenance};
use crate::project::{PairRectifier, RectifiedGeometry};

/// What to build.
#[derive(Clone, Debug)]
pub struct BuildRequest<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// The rig's file (hashed into the manifest).
    pub rig_path: &'a Path,
    /// The captures folder.
    pub captures: &'a Path,
    /// The output folder.
    pub out: &'a Path,
    /// The settings.
    pub config: &'a BuildConfig,
    /// Build only this shard.
    pub shard: Option<Shard>,
    /// Overwrite a dataset built otherwise (or other files in `out`).
    pub force: bool,
    /// A bad capture is fatal instead of skipped.
    pub strict: bool,
    /// The command line to record (see [`content_command_line`]).
    pub command_line: Vec<String>,
}

/// The result of a build.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOutcome {
    /// The manifest written.
    pub manifest: Manifest,
    /// Frames built now.
    pub built: usize,
    /// Frames kept from an earlier build (unchanged inputs and outputs).
    pub reused: usize,
}

/// The command line as the manifest records it: `lidarstereo` and the arguments, without
/// `--out`, `--shard` and `--force` (where and how the build ran, not what it holds).
#[must_use]
pub fn content_command_line(args: &[String]) -> Vec<String> {
    let mut out = vec!["lidarstereo".to_owned()];
    let mut it = args.iter().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" | "--shard" => {
                it.next();
            }
            "--force" => {}
            s if s.starts_with("--out=") || s.starts_with("--shard=") => {}
            _ => out.push(a.clone()),
        }
    }
    out
}

fn config_sha256(config: &BuildConfig) -> Result<String, DatasetError> {
    let json = serde_json::to_string(config)
        .map_err(|e| DatasetError::Config(format!("serialising the settings: {e}")))?;
    Ok(sha256_hex(
        format!("{}\n{json}", io::tool_version()).as_bytes(),
    ))
}

fn is_nonempty_dir(p: &Path) -> Result<bool, IoError> {
    if !p.exists() {
        return Ok(false);
    }
    let mut it = std::fs::read_dir(p).map_err(|e| IoError::os("read directory", p, e))?;
    Ok(it.next().is_some())
}

/// The paths of `records`' outputs under `out`, every one checked to stay under it (all are
/// checked before any is used).
fn listed_outputs<'a>(
    out: &Path,
    records: impl IntoIterator<Item = &'a FrameRecord>,
) -> Result<Vec<std::path::PathBuf>, DatasetError> {
    let manifest = out.join(MANIFEST_NAME);
    let mut paths = Vec::new();
    for f in records {
        for o in f.variants.iter().flat_map(|v| &v.outputs) {
            paths.push(listed_under(out, &o.path, &manifest)?);
        }
    }
    Ok(paths)
}

/// Removes the files an earlier manifest lists (and its split files and itself).
fn remove_listed(out: &Path, old: &Manifest) -> Result<(), DatasetError> {
    for p in listed_outputs(out, &old.frames)? {
        let _ = std::fs::remove_file(p);
    }
    for v in &old.settings.config.variants {
        let root = tree_root(out, *v, old.settings.config.variants.len());
        for s in SPLIT_FILES {
            let _ = std::fs::remove_file(root.join(s));
        }
    }
    let _ = std::fs::remove_file(out.join(MANIFEST_NAME));
    Ok(())
}

/// True when every output of `rec` is present with its recorded hash (and under `out`).
fn outputs_intact(out: &Path, rec: &FrameRecord) -> bool {
    let manifest = out.join(MANIFEST_NAME);
    rec.variants.iter().flat_map(|v| &v.outputs).all(|o| {
        listed_under(out, &o.path, &manifest)
            .is_ok_and(|p| io::sha256_file(&p).is_ok_and(|h| h == o.sha256))
    })
}

/// Checks what can be checked cheaply before anything is written (for `--strict`).
fn precheck(cap: &Capture, rectifier: &PairRectifier, rig: &Rig) -> Result<(), CaptureProblem> {
    let files = [
        ("left image", &cap.left),
        ("right image", &cap.right),
        ("cloud", &cap.cloud),
    ];
    for (what, p) in files {
        if p.is_none() {
            return Err(CaptureProblem::MissingFile(what));
        }
    }
    let sizes = [
        (&cap.left, rectifier.raw_size(crate::camera::Side::Left)),
        (&cap.right, rectifier.raw_size(crate::camera::Side::Right)),
    ];
    for (p, expected) in sizes {
        if let Some(p) = p {
            let got = io::read_image_size(p)?;
            let expected = if rig.images_rectified {
                (rig.left.width, rig.left.height)
            } else {
                expected
            };
            if got != expected {
                return Err(CaptureProblem::ImageSize {
                    got_width: got.0,
                    got_height: got.1,
                    width: expected.0,
                    height: expected.1,
                    path: p.clone(),
                });
            }
        }
    }
    Ok(())
}

enum Outcome {
    Built(FrameRecord),
    Reused(FrameRecord),
    Skipped(u32, CaptureProblem),
}

/// Builds the dataset: `out` gets the layout's files for every capture of `captures` (or of one
/// shard), then the split files (whole builds) and `manifest.json`. Frames run in parallel;
/// the output is the same at any thread count. `progress(done, total)` is called after each
/// frame.
///
/// A non-empty `out` is resumed when its manifest has the same settings, rig and shard (frames
/// whose inputs and outputs are unchanged are kept), and refused otherwise unless `force`.
///
/// # Errors
/// [`DatasetError::Exists`], [`DatasetError::BadCapture`] (with `strict`),
/// [`DatasetError::Projection`] for a rig without LiDAR pose or rectification,
/// [`DatasetError::Config`] for bad settings, and io errors.
pub fn build(
    req: &BuildRequest<'_>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BuildOutcome, DatasetError> {
    let cfg = req.config;
    let mut seen = cfg.variants.clone();
    seen.sort_unstable();
    seen.dedup();
    if cfg.variants.is_empty() || seen.len() != cfg.variants.len() {
        return Err(DatasetError::Config(format!(
            "variants must be distinct and at least one: {:?}",
            cfg.variants
        )));
    }
    let bad_rig = |source| DatasetError::Projection {
        source,
        rig: Some(req.rig_path.to_path_buf()),
    };
    let rect = RectifiedGeometry::rectification_of(req.rig).map_err(bad_rig)?;
    let geometry = RectifiedGeometry::new(req.rig, &rect).map_err(bad_rig)?;
    let rectifier = PairRectifier::new(req.rig, &rect).map_err(bad_rig)?;
    let reframe = Reframe::new(geometry.width, geometry.height, cfg.crop, cfg.resize)
        .map_err(|e| DatasetError::Config(format!("{e} of the rig: {}", req.rig_path.display())))?;
    let settings = Settings {
        config: cfg.clone(),
        config_sha256: config_sha256(cfg)?,
        rig_sha256: io::sha256_file(req.rig_path)?,
        image_size_px: [geometry.width, geometry.height],
        output_camera: reframe.map(|r| r.camera(&geometry)),
    };
    let provenance = Provenance::for_run(req.command_line.clone(), &[req.rig_path])?;
    let captures = list_captures(req.captures)?;

    let manifest_path = req.out.join(MANIFEST_NAME);
    let mut prior: BTreeMap<u32, FrameRecord> = BTreeMap::new();
    let old = match read_manifest(&manifest_path) {
        Ok(m) => Some(m),
        // A manifest listing paths outside `out` is refused, --force or not.
        Err(e @ DatasetError::Io(IoError::UnsafePath { .. })) => return Err(e),
        Err(_) => None,
    };
    // Frames a killed build of the same settings completed.
    let journalled = read_journal(req.out, &settings, req.shard)?;
    if is_nonempty_dir(req.out)? {
        let same = old.as_ref().is_some_and(|m| {
            m.schema == MANIFEST_SCHEMA && m.settings == settings && m.shard == req.shard
        });
        match (&old, same, req.force) {
            (Some(m), true, false) => {
                prior = m.frames.iter().map(|f| (f.frame, f.clone())).collect()
            }
            (_, _, false) if journalled.is_some() => {}
            (_, _, false) => {
                return Err(DatasetError::Exists {
                    reason: if old.is_some() {
                        "the output holds a dataset built with other settings, rig or shard".into()
                    } else {
                        "the output is not empty and holds no dataset manifest".into()
                    },
                    path: req.out.to_path_buf(),
                });
            }
            (Some(m), _, true) => remove_listed(req.out, m)?,
            (None, _, true) => {}
        }
    }
    std::fs::create_dir_all(req.out).map_err(|e| IoError::os("create directory", req.out, e))?;
    let carried = journalled.unwrap_or_default();
    if !carried.is_empty() {
        remove_stale_temporaries(req.out, cfg);
    }
    let journal = Journal::start(req.out, &provenance, &settings, req.shard, &carried)?;
    prior.extend(carried.into_iter().map(|f| (f.frame, f)));

    let mine: Vec<(u32, &Capture)> = captures
        .iter()
        .enumerate()
        .filter_map(|(k, c)| u32::try_from(k).ok().map(|k| (k, c)))
        .filter(|(k, _)| req.shard.is_none_or(|s| s.owns(*k)))
        .collect();
    if req.strict {
        for (_, cap) in &mine {
            precheck(cap, &rectifier, req.rig).map_err(|problem| DatasetError::BadCapture {
                capture: cap.name.clone(),
                problem,
            })?;
        }
    }
    let ctx = FrameContext {
        geometry,
        rectifier,
        reframe,
        config: cfg,
        out: req.out,
    };
    let done = AtomicUsize::new(0);
    let total = mine.len();
    let results: Vec<Result<Outcome, DatasetError>> = mine
        .par_iter()
        .with_max_len(1)
        .map(|&(k, cap)| {
            let skipped = |problem| Ok(Outcome::Skipped(k, problem));
            let r = match input_hashes(cap) {
                Err(problem) => skipped(problem),
                Ok(inputs) => match prior.get(&k) {
                    Some(p)
                        if p.capture == cap.name
                            && p.inputs == inputs
                            && outputs_intact(req.out, p) =>
                    {
                        Ok(Outcome::Reused(p.clone()))
                    }
                    _ => match build_frame(&ctx, cap, k, inputs) {
                        Ok(rec) => journal.record(&rec).map(|()| Outcome::Built(rec)),
                        Err(FrameFailure::Bad(problem)) => skipped(problem),
                        Err(FrameFailure::Fatal(e)) => Err(e),
                    },
                },
            };
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            r
        })
        .collect();

    let mut frames = Vec::new();
    let mut skipped = Vec::new();
    let (mut built, mut reused) = (0, 0);
    for (r, (_, cap)) in results.into_iter().zip(&mine) {
        match r? {
            Outcome::Built(f) => {
                built += 1;
                frames.push(f);
            }
            Outcome::Reused(f) => {
                reused += 1;
                frames.push(f);
            }
            Outcome::Skipped(_, problem) if req.strict => {
                return Err(DatasetError::BadCapture {
                    capture: cap.name.clone(),
                    problem,
                });
            }
            // The manifest records the reason as text: its readers are people and scripts.
            Outcome::Skipped(frame, problem) => skipped.push(SkippedCapture {
                frame,
                capture: cap.name.clone(),
                reason: problem.to_string(),
            }),
        }
    }
    // Frames of an earlier build that are not part of this one.
    let kept: std::collections::BTreeSet<u32> = frames.iter().map(|f| f.frame).collect();
    let gone = prior
        .iter()
        .filter(|(k, _)| !kept.contains(k))
        .map(|(_, r)| r);
    for p in listed_outputs(req.out, gone)? {
        let _ = std::fs::remove_file(p);
    }
    let mut manifest = Manifest {
        schema: MANIFEST_SCHEMA.to_owned(),
        provenance,
        settings,
        shard: req.shard,
        captures_found: captures.len(),
        frames,
        skipped,
        split: None,
    };
    finish(req.out, &mut manifest)?;
    journal.remove()?;
    Ok(BuildOutcome {
        manifest,
        built,
        reused,
    })
}

/// Writes the split files (whole builds and merges) and the manifest.
pub(crate) fn finish(out: &Path, manifest: &mut Manifest) -> Result<(), DatasetError> {
    manifest.frames.sort_by_key(|f| f.frame);
    manifest.skipped.sort_by_key(|s| s.frame);
    if manifest.shard.is_none() {
        let cfg = &manifest.settings.config;
        let numbers: Vec<u32> = manifest.frames.iter().map(|f| f.frame).collect();
        let parts = assign_splits(&numbers, cfg.split, cfg.seed);
        place_frames(out, manifest, &parts)?;
        let cfg = &manifest.settings.config;
        for &v in &cfg.variants {
            let root = tree_root(out, v, cfg.variants.len());
            std::fs::create_dir_all(&root)
                .map_err(|e| IoError::os("create directory", &root, e))?;
            for (split, (name, part)) in SPLIT_FILES.iter().zip(&parts).enumerate() {
                let text: String = part
                    .iter()
                    .map(|&k| {
                        let f = frame_files(cfg.layout, k);
                        let f = f.each_ref().map(|f| in_split(cfg.split_layout, split, f));
                        format!("{} {} {}\n", f[0], f[1], f[2])
                    })
                    .collect();
                io::write_atomic(&root.join(name), text.as_bytes())?;
            }
        }
        manifest.split = Some(SplitCounts {
            train: parts[0].len(),
            val: parts[1].len(),
            test: parts[2].len(),
        });
    }
    io::write_atomic(
        &out.join(MANIFEST_NAME),
        manifest_text(manifest)?.as_bytes(),
    )?;
    Ok(())
}
