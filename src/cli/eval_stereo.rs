//! `lidarstereo eval stereo`: EPE, bad-N, D1 and density of predicted disparity maps against
//! ground truth, with the KITTI devkit's rules (see [`lidarstereo::eval::stereo`]).
//!
//! Frames are read, scored and dropped one at a time on rayon's pool (decoding dominates), so
//! memory stays at a few frames whatever the count; results are per frame and summed in name
//! order, so they do not depend on the thread count.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use rayon::prelude::*;
use serde::Serialize;

use super::eval_inputs::{Problems, disparity_files, file_name};
use super::output;
use lidarstereo::eval::{
    Aggregation, BoxXywh, StereoEvalConfig, StereoFrame, StereoFrameCounts, StereoSummary,
    box_region_mask, evaluate_stereo_frame, kitti_interpolate_background, pair_by_stem,
    stereo_error_map,
};
use lidarstereo::image::{AnyImage, ImageBuf};
use lidarstereo::io;

/// Arguments of `eval stereo`.
#[derive(Debug, Args)]
pub struct EvalStereoArgs {
    /// Predicted disparity: a folder of .png (KITTI 16-bit) / .pfm files, or one file.
    #[arg(long, value_name = "DIR|FILE")]
    pub pred: PathBuf,
    /// Ground-truth disparity: a folder (e.g. KITTI `disp_occ_0` for all pixels, `disp_noc_0`
    /// for non-occluded ones) or one file. Paired with --pred by file stem.
    #[arg(long, value_name = "DIR|FILE")]
    pub gt: PathBuf,
    /// Masks (PNG, paired by stem): only white pixels (255, or 65535 in 16-bit) are scored, as
    /// Middlebury's `mask0nocc.png` marks non-occluded pixels.
    #[arg(long, value_name = "DIR|FILE")]
    pub mask: Option<PathBuf>,
    /// Region labels (YOLO .txt or VOC .xml, paired by stem): only pixels inside a box (fruit,
    /// calyx, …) are scored; combines with --mask.
    #[arg(long, value_name = "DIR")]
    pub regions: Option<PathBuf>,
    /// GT at or above this disparity is left out, as the trainers do (`gt < maxdisp`).
    #[arg(long, value_name = "PX", default_value_t = 192.0)]
    pub max_disp_px: f64,
    /// Average the per-frame figures (GwcNet) instead of pooling all pixels (KITTI devkit).
    #[arg(long)]
    pub per_image: bool,
    /// Fill missing predictions as the KITTI devkit does and score every valid-GT pixel.
    #[arg(long)]
    pub kitti_fill: bool,
    /// Write a colour error map per frame (KITTI's log colour scale) into this folder.
    #[arg(long, value_name = "DIR")]
    pub error_maps: Option<PathBuf>,
    /// Score what can be scored when files are missing, unpaired or of different sizes (they
    /// are still listed on stderr): GT without a prediction counts as all missing; the rest is
    /// left out.
    #[arg(long)]
    pub allow_missing: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The figures of a frame or of all frames; fractions in 0–1, `null` where nothing was scored.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct StereoFigures {
    /// Mean |pred − gt| over scored pixels, px.
    pub epe_px: Option<f64>,
    /// Fraction with error > 0.5 px.
    pub bad_0_5: Option<f64>,
    /// Fraction with error > 1 px.
    pub bad_1: Option<f64>,
    /// Fraction with error > 2 px.
    pub bad_2: Option<f64>,
    /// Fraction with error > 3 px.
    pub bad_3: Option<f64>,
    /// Fraction with error > 4 px.
    pub bad_4: Option<f64>,
    /// Fraction with error > 3 px and > 5 % of the GT (KITTI D1).
    pub d1_all: Option<f64>,
    /// Valid-GT pixels (under the cap, inside the mask).
    pub valid_px: u64,
    /// Fraction of valid-GT pixels with a prediction.
    pub density: Option<f64>,
}

/// One frame's figures.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct StereoFrameFigures {
    /// The frame's file stem.
    pub name: String,
    /// Its figures.
    #[serde(flatten)]
    pub figures: StereoFigures,
}

/// `eval stereo --json` (schema `lidarstereo/eval-stereo/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct EvalStereoReport {
    /// Always `lidarstereo/eval-stereo/v1`.
    pub schema: &'static str,
    /// Frames scored.
    pub frames: usize,
    /// All frames: pooled over pixels, or averaged over frames with `--per-image`.
    pub summary: StereoFigures,
    /// Each frame, in name order.
    pub per_frame: Vec<StereoFrameFigures>,
}

fn figures(s: &StereoSummary) -> StereoFigures {
    let bad = |i: usize| s.bad.get(i).copied().flatten();
    StereoFigures {
        epe_px: s.epe_px,
        bad_0_5: bad(0),
        bad_1: bad(1),
        bad_2: bad(2),
        bad_3: bad(3),
        bad_4: bad(4),
        d1_all: s.d1,
        valid_px: s.valid_px,
        density: s.density,
    }
}

/// One frame's files.
struct FrameFiles {
    name: String,
    pred: Option<PathBuf>,
    gt: PathBuf,
    mask: Option<PathBuf>,
    regions: Option<PathBuf>,
}

/// A mask image: white pixels (the type's largest value) are scored.
fn read_mask(path: &Path) -> anyhow::Result<ImageBuf<bool>> {
    Ok(match io::read_image(path)? {
        AnyImage::Gray8(m) => m.map(|v| v == u8::MAX),
        AnyImage::Gray16(m) => m.map(|v| v == u16::MAX),
        _ => bail!(
            "mask must be a gray PNG (white = scored): {}",
            path.display()
        ),
    })
}

/// The region mask of a label file, at the GT's size.
fn read_regions(path: &Path, width: u32, height: u32) -> anyhow::Result<ImageBuf<bool>> {
    let is_xml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    let boxes: Vec<BoxXywh> = if is_xml {
        io::read_voc_xml(path)?
            .objects
            .iter()
            .map(|o| {
                let [x0, y0, x1, y1] = o.bndbox.map(|v| v as f64);
                // Inclusive integer corners → pixel edges.
                BoxXywh::new(x0, y0, x1 - x0 + 1.0, y1 - y0 + 1.0)
            })
            .collect()
    } else {
        io::read_yolo_labels(path)?
            .iter()
            .map(|l| {
                let [x, y, w, h] = l.to_xywh_px(width, height);
                BoxXywh::new(x, y, w, h)
            })
            .collect()
    };
    Ok(box_region_mask(width, height, &boxes))
}

/// What happened to one frame.
enum Outcome {
    Scored(StereoFrameCounts),
    /// A size mismatch, in words.
    Mismatch(String),
}

fn score_frame(
    f: &FrameFiles,
    cfg: &StereoEvalConfig,
    maps: Option<&Path>,
) -> anyhow::Result<Outcome> {
    let gt = io::read_disparity(&f.gt)?;
    let pred = match &f.pred {
        Some(p) => io::read_disparity(p)?,
        None => ImageBuf::filled(gt.width(), gt.height(), f32::NAN),
    };
    let mut mask = f.mask.as_deref().map(read_mask).transpose()?;
    let size = |w: u32, h: u32| format!("{w}x{h}");
    let gt_size = size(gt.width(), gt.height());
    if (pred.width(), pred.height()) != (gt.width(), gt.height()) {
        return Ok(Outcome::Mismatch(format!(
            "{}: prediction is {}, GT is {gt_size}",
            f.name,
            size(pred.width(), pred.height())
        )));
    }
    if let Some(m) = &mask
        && (m.width(), m.height()) != (gt.width(), gt.height())
    {
        return Ok(Outcome::Mismatch(format!(
            "{}: mask is {}, GT is {gt_size}",
            f.name,
            size(m.width(), m.height())
        )));
    }
    if let Some(r) = &f.regions {
        let region = read_regions(r, gt.width(), gt.height())?;
        mask = Some(match mask {
            Some(m) => ImageBuf::from_fn(gt.width(), gt.height(), |x, y| {
                m.get(x, y).unwrap_or(false) && region.get(x, y).unwrap_or(false)
            }),
            None => region,
        });
    }
    let counts = evaluate_stereo_frame(
        StereoFrame {
            pred: &pred,
            gt: &gt,
            mask: mask.as_ref(),
        },
        cfg,
    )?;
    if let Some(dir) = maps {
        let shown = if cfg.kitti_fill {
            kitti_interpolate_background(&pred)
        } else {
            pred
        };
        let cap = cfg.max_disp_px.unwrap_or(f64::INFINITY);
        let (g, m) = (gt.as_slice(), mask.as_ref().map(ImageBuf::as_slice));
        let valid = |i: usize| {
            g.get(i).is_some_and(|&d| f64::from(d) < cap && d > 0.0)
                && m.is_none_or(|m| m.get(i).copied().unwrap_or(false))
        };
        let picture = stereo_error_map(&shown, &gt, Some(&valid));
        let path = dir.join(format!("{}.png", f.name));
        io::write_image(&path, &AnyImage::Rgb8(picture))?;
    }
    Ok(Outcome::Scored(counts))
}

/// Runs `eval stereo`.
///
/// # Errors
/// Unreadable inputs, or (without `--allow-missing`) unpaired, missing or mismatched files.
pub fn run(args: &EvalStereoArgs) -> anyhow::Result<ExitCode> {
    if let Some(dir) = &args.error_maps {
        super::flags::refuse_nonempty_dir(dir, args.output.force)?;
    }
    if args.max_disp_px.is_nan() || args.max_disp_px <= 0.0 {
        bail!("--max-disp-px must be positive, got {}", args.max_disp_px);
    }
    let mut problems = Problems::default();
    let frames = frame_files(args, &mut problems)?;
    let cfg = StereoEvalConfig {
        max_disp_px: Some(args.max_disp_px),
        kitti_fill: args.kitti_fill,
        ..StereoEvalConfig::default()
    };
    if let Some(dir) = &args.error_maps {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let outcomes: Vec<anyhow::Result<Outcome>> = frames
        .par_iter()
        .map(|f| score_frame(f, &cfg, args.error_maps.as_deref()))
        .collect();
    let mut scored: Vec<(String, StereoFrameCounts)> = Vec::new();
    for (f, o) in frames.iter().zip(outcomes) {
        match o? {
            Outcome::Scored(c) => scored.push((f.name.clone(), c)),
            Outcome::Mismatch(m) => problems.push("sizes differ", m),
        }
    }
    if let Some(code) = problems.report(args.allow_missing) {
        return Ok(code);
    }
    let counts: Vec<StereoFrameCounts> = scored.iter().map(|(_, c)| c.clone()).collect();
    let agg = if args.per_image {
        Aggregation::PerImage
    } else {
        Aggregation::Pooled
    };
    let report = EvalStereoReport {
        schema: "lidarstereo/eval-stereo/v1",
        frames: scored.len(),
        summary: figures(&lidarstereo::eval::summarize_stereo(&counts, agg)),
        per_frame: scored
            .iter()
            .map(|(name, c)| StereoFrameFigures {
                name: name.clone(),
                figures: figures(&c.summary()),
            })
            .collect(),
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        print_table(&report, args);
    }
    Ok(ExitCode::SUCCESS)
}

/// Pairs prediction, GT and mask files; unpaired ones go to `problems`.
fn frame_files(args: &EvalStereoArgs, problems: &mut Problems) -> anyhow::Result<Vec<FrameFiles>> {
    let pred = disparity_files(&args.pred, "--pred")?;
    let gt = disparity_files(&args.gt, "--gt")?;
    let single = args.gt.is_file() && args.pred.is_file();
    let names = |v: &[PathBuf]| v.iter().map(|p| file_name(p)).collect::<Vec<_>>();
    let (pred_names, gt_names) = (names(&pred), names(&gt));
    let mut frames = Vec::new();
    if single {
        // One file each: paired whatever their names.
        frames.push(FrameFiles {
            name: lidarstereo::eval::file_stem(&gt_names.first().cloned().unwrap_or_default())
                .to_owned(),
            pred: pred.first().cloned(),
            gt: args.gt.clone(),
            mask: None,
            regions: None,
        });
    } else {
        let pairing = pair_by_stem(&pred_names, &gt_names);
        problems.extend("prediction without ground truth", &pairing.only_first);
        problems.extend("ground truth without prediction", &pairing.only_second);
        problems.extend("stem used by several files", &pairing.ambiguous);
        let mut rows: Vec<(usize, Option<usize>)> =
            pairing.pairs.iter().map(|&(p, g)| (g, Some(p))).collect();
        if args.allow_missing {
            // GT without a prediction is scored as all missing (it lowers the density).
            rows.extend(
                gt_names
                    .iter()
                    .enumerate()
                    .filter(|(_, n)| {
                        pairing
                            .only_second
                            .iter()
                            .any(|s| s == lidarstereo::eval::file_stem(n))
                    })
                    .map(|(g, _)| (g, None)),
            );
        }
        rows.sort_by(|a, b| gt_names.get(a.0).cmp(&gt_names.get(b.0)));
        for (g, p) in rows {
            let (Some(gt_path), Some(gt_name)) = (gt.get(g), gt_names.get(g)) else {
                continue;
            };
            frames.push(FrameFiles {
                name: lidarstereo::eval::file_stem(gt_name).to_owned(),
                pred: p.and_then(|p| pred.get(p).cloned()),
                gt: gt_path.clone(),
                mask: None,
                regions: None,
            });
        }
    }
    if let Some(mask) = &args.mask {
        let found = side_files(mask, &["png"], "mask", &mut frames, problems)?;
        for (f, m) in frames.iter_mut().zip(found) {
            f.mask = m;
        }
    }
    if let Some(dir) = &args.regions {
        let found = side_files(dir, &["txt", "xml"], "region labels", &mut frames, problems)?;
        for (f, r) in frames.iter_mut().zip(found) {
            f.regions = r;
        }
    }
    if frames.is_empty() && problems.is_empty() {
        bail!(
            "no frames to score: {} and {} hold no paired .png/.pfm disparity files",
            args.pred.display(),
            args.gt.display()
        );
    }
    Ok(frames)
}

/// The file of each frame in `path` (one file for all, or a folder paired by stem). Frames
/// without one are listed in `problems` and removed: scoring them over all pixels would be
/// wrong. Returns one path per remaining frame, in order.
fn side_files(
    path: &Path,
    exts: &[&str],
    what: &'static str,
    frames: &mut Vec<FrameFiles>,
    problems: &mut Problems,
) -> anyhow::Result<Vec<Option<PathBuf>>> {
    if path.is_file() {
        return Ok(vec![Some(path.to_owned()); frames.len()]);
    }
    let files: Vec<PathBuf> = io::list_files(path, exts)?
        .into_iter()
        .filter(|p| file_name(p) != "classes.txt")
        .collect();
    let names: Vec<String> = files.iter().map(|p| file_name(p)).collect();
    let frame_names: Vec<&str> = frames.iter().map(|f| f.name.as_str()).collect();
    let pairing = pair_by_stem(&names, &frame_names);
    let (missing_kind, ambiguous_kind) = match what {
        "mask" => ("frame without mask", "stem used by several masks"),
        _ => (
            "frame without region labels",
            "stem used by several region files",
        ),
    };
    problems.extend(missing_kind, &pairing.only_second);
    problems.extend(ambiguous_kind, &pairing.ambiguous);
    let mut found = vec![None; frames.len()];
    for (file, frame) in pairing.pairs {
        if let (Some(slot), Some(p)) = (found.get_mut(frame), files.get(file)) {
            *slot = Some(p.clone());
        }
    }
    let mut kept = Vec::new();
    let mut keep = Vec::new();
    for (f, p) in frames.drain(..).zip(found) {
        if p.is_some() {
            kept.push(f);
            keep.push(p);
        }
    }
    *frames = kept;
    Ok(keep)
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{:.2}%", 100.0 * v))
}

fn row(name: &str, f: &StereoFigures) -> String {
    format!(
        "{name:<16} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>11} {:>8}",
        f.epe_px
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.4}")),
        pct(f.bad_0_5),
        pct(f.bad_1),
        pct(f.bad_2),
        pct(f.bad_3),
        pct(f.bad_4),
        pct(f.d1_all),
        f.valid_px,
        pct(f.density),
    )
}

/// Per-frame rows are shown up to this many frames (all are in `--json`).
const MAX_ROWS: usize = 50;

fn print_table(r: &EvalStereoReport, args: &EvalStereoArgs) {
    let how = if args.per_image {
        "mean over frames (GwcNet)"
    } else {
        "pooled over pixels (KITTI devkit)"
    };
    let fill = if args.kitti_fill {
        ", missing predictions filled as the devkit does"
    } else {
        ""
    };
    output::line(&format!(
        "{} frames, GT {}, GT < {} px, {how}{fill}",
        r.frames,
        args.gt.display(),
        args.max_disp_px
    ));
    output::line(&format!(
        "{:<16} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>11} {:>8}",
        "frame",
        "EPE px",
        "bad-0.5",
        "bad-1",
        "bad-2",
        "bad-3",
        "bad-4",
        "D1-all",
        "valid px",
        "density"
    ));
    if r.per_frame.len() <= MAX_ROWS {
        for f in &r.per_frame {
            output::line(&row(&f.name, &f.figures));
        }
    } else {
        output::line(&format!(
            "({} frames: per-frame figures with --json)",
            r.per_frame.len()
        ));
    }
    output::line(&row("all", &r.summary));
}
