//! `lidarstereo calib stereo --board BOARD --left GLOB --right GLOB --out RIG …`: checkerboard
//! detection in every image (in parallel), pairing by sorted name, stereo calibration, the rig
//! with its quality block, optional OpenCV YAML, and the `--max-rms-px` gate (on by default:
//! a failed gate writes nothing).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use serde::Serialize;

use super::calib_stereo_report::{ReportInput, write_report};
use super::output;
use lidarstereo::calib::{
    BoardDetection, BoardSpec, CalibConfig, CalibError, CalibFixes, DetectConfig, GrayF32,
    MIN_VIEWS, StereoCalibration, calibrate_stereo, detect_checkerboard_f32,
};
use lidarstereo::camera::ModelKind;
use lidarstereo::io::{self, Provenance};

/// Lens models on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Brown–Conrady, 5 coefficients k1 k2 p1 p2 k3 (OpenCV's default).
    BrownConrady,
    /// Rational, 8 coefficients (OpenCV's CALIB_RATIONAL_MODEL).
    Rational,
    /// Fisheye (Kannala–Brandt) k1..k4.
    Fisheye,
}

impl From<ModelArg> for ModelKind {
    fn from(m: ModelArg) -> Self {
        match m {
            ModelArg::BrownConrady => Self::BrownConrady,
            ModelArg::Rational => Self::Rational,
            ModelArg::Fisheye => Self::Fisheye,
        }
    }
}

/// Arguments of `calib stereo`.
#[derive(Debug, Args)]
pub struct StereoArgs {
    /// Board file (calib/boards/*.json).
    #[arg(long)]
    pub board: PathBuf,
    /// Left images: quoted glob patterns (expanded here) or files; paired with --right by
    /// sorted name.
    #[arg(long, required = true, num_args = 1..)]
    pub left: Vec<String>,
    /// Right images, as --left.
    #[arg(long, required = true, num_args = 1..)]
    pub right: Vec<String>,
    /// Output rig.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Lens model of both cameras.
    #[arg(long, value_enum, default_value = "brown-conrady")]
    pub model: ModelArg,
    /// OpenCV's recipe: calibrate each camera alone, then hold the intrinsics and refine only
    /// right_from_left and the board poses.
    #[arg(long)]
    pub fix_intrinsics: bool,
    /// Hold fy/fx at this ratio (OpenCV's CALIB_FIX_ASPECT_RATIO).
    #[arg(long, value_name = "FY_OVER_FX")]
    pub fix_aspect_ratio: Option<f64>,
    /// Hold p1 = p2 = 0.
    #[arg(long)]
    pub zero_tangential: bool,
    /// Hold k3 = 0.
    #[arg(long)]
    pub fix_k3: bool,
    /// Hold the principal point at the image centre.
    #[arg(long)]
    pub fix_principal_point: bool,
    /// Drop corners whose residual exceeds K·σ and refit (0: keep every corner).
    #[arg(long, default_value_t = 5.0, value_name = "K")]
    pub outlier_k_sigma: f64,
    /// Also write OpenCV FileStorage YAML (M1 D1 M2 D2 R T R1 R2 P1 P2 Q image_width
    /// image_height rms).
    #[arg(long, value_name = "YAML")]
    pub export_opencv: Option<PathBuf>,
    /// Write an HTML report here: index.html (residual scatter, per-view RMS bars, corner
    /// coverage, quality numbers) and rectified.png.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Quality gate: exit 1 and write nothing when the stereo RMS exceeds this, px. The
    /// default, 1 px, is five times what OpenCV's own 13 sample pairs give (0.20 px) and six
    /// times the bundled synthetic captures' (0.16 px): sharp, well-detected boards stay far
    /// below it, while a wrong board spec, mismatched pairs or the wrong lens model go far
    /// above.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub max_rms_px: f64,
    /// Write the rig (and exit 0) even when the --max-rms-px gate fails.
    #[arg(long)]
    pub no_gate: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// A pair left out of the calibration.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct DroppedPair {
    /// Left image.
    pub left: String,
    /// Right image.
    pub right: String,
    /// Why, naming the image(s) where the board was not found.
    pub reason: String,
}

/// The report of `calib stereo --json` (schema `lidarstereo/calib-stereo/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct CalibStereoReport {
    /// Always `lidarstereo/calib-stereo/v1`.
    pub schema: &'static str,
    /// The rig written.
    pub rig: String,
    /// Image pairs given.
    pub pairs: usize,
    /// Pairs used (board found in both).
    pub views_used: usize,
    /// Pairs left out.
    pub dropped: Vec<DroppedPair>,
    /// Lens model.
    pub model: String,
    /// RMS of all corner residual norms, px (OpenCV's stereoCalibrate value).
    pub rms_px: f64,
    /// Mean corner residual norm, px (MATLAB's MeanReprojectionError).
    pub mean_reprojection_error_px: f64,
    /// Left camera RMS, px.
    pub left_rms_px: f64,
    /// Right camera RMS, px.
    pub right_rms_px: f64,
    /// Baseline, m.
    pub baseline_m: f64,
    /// Its σ, m.
    pub baseline_std_m: f64,
    /// RMS row difference after rectification, px.
    pub epipolar_rms_px: Option<f64>,
    /// Corners dropped as outliers.
    pub outlier_count: usize,
    /// Whether the stereo RMS is within the `--max-rms-px` gate (when not, nothing was written
    /// unless `--no-gate`).
    pub gate_passed: bool,
}

/// Expands quoted globs (patterns with `*`, `?` or `[`) and keeps plain paths; sorted by name.
fn expand(patterns: &[String], flag: &str) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in patterns {
        if p.contains(['*', '?', '[']) {
            let before = out.len();
            for entry in glob::glob(p).with_context(|| format!("{flag}: bad pattern {p:?}"))? {
                let path = entry.with_context(|| format!("{flag}: reading a match of {p:?}"))?;
                if path.is_file() {
                    out.push(path);
                }
            }
            if out.len() == before {
                bail!("{flag}: no file matches {p:?}");
            }
        } else {
            out.push(PathBuf::from(p));
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// An image's size and its board, or why the board was not found (naming the image).
pub(super) type Detection = ((u32, u32), Result<BoardDetection, String>);

/// Detects the board in one image (`calib lidar` detects its images the same way).
pub(super) fn detect(path: &Path, board: &BoardSpec) -> anyhow::Result<Detection> {
    let img = io::read_image(path)?;
    let gray = GrayF32::from_any(&img);
    let found = detect_checkerboard_f32(&gray, board, &DetectConfig::default())
        .map_err(|e| format!("{}: board not found ({}): {e}", path.display(), e.code()));
    Ok(((img.width(), img.height()), found))
}

fn names(pair: (&PathBuf, &PathBuf)) -> String {
    format!("{} + {}", pair.0.display(), pair.1.display())
}

/// The calibration error in words, naming the images of the view at fault.
fn explain(err: &lidarstereo::calib::StereoCalibError, used: &[(PathBuf, PathBuf)]) -> String {
    let side = err
        .camera
        .map(|c| format!("{c} camera: "))
        .unwrap_or_default();
    match &err.source {
        CalibError::BadView { view, reason } => {
            let who = used
                .get(*view)
                .map_or_else(|| format!("view {view}"), |(l, r)| names((l, r)));
            format!("{side}{who}: {reason}")
        }
        CalibError::Degenerate { reason } => format!(
            "{side}the {} views are degenerate ({reason}): {}",
            used.len(),
            used.iter()
                .map(|(l, r)| names((l, r)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => format!("{side}{other}"),
    }
}

/// Runs `calib stereo`: 0 ok, 1 the --max-rms-px gate failed, 2 bad input.
///
/// # Errors
/// Unreadable files, too few views, a degenerate view set, no convergence.
pub fn run(args: &StereoArgs) -> anyhow::Result<ExitCode> {
    let files = std::iter::once(&args.out).chain(&args.export_opencv);
    super::flags::refuse_existing(files.map(PathBuf::as_path), args.output.force)?;
    if let Some(dir) = &args.report {
        super::flags::refuse_nonempty_dir(dir, args.output.force)?;
    }
    let board = io::read_board(&args.board)?;
    let left = expand(&args.left, "--left")?;
    let right = expand(&args.right, "--right")?;
    if left.len() != right.len() {
        bail!(
            "--left matches {} images and --right {}: they are paired by sorted name and must be as many",
            left.len(),
            right.len()
        );
    }
    let all: Vec<&PathBuf> = left.iter().chain(&right).collect();
    let detections = all
        .par_iter()
        .map(|p| detect(p, &board))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (dl, dr) = detections.split_at(left.len());
    let size_l = dl.first().map(|d| d.0).unwrap_or_default();
    let size_r = dr.first().map(|d| d.0).unwrap_or_default();
    for (paths, dets, want) in [(&left, dl, size_l), (&right, dr, size_r)] {
        for (path, d) in paths.iter().zip(dets) {
            if d.0 != want {
                bail!(
                    "{}: image is {}x{}, the first image of its camera is {}x{}",
                    path.display(),
                    d.0.0,
                    d.0.1,
                    want.0,
                    want.1
                );
            }
        }
    }
    let mut used = Vec::new();
    let (mut views_l, mut views_r) = (Vec::new(), Vec::new());
    let mut dropped = Vec::new();
    for (((lp, rp), a), b) in left.iter().zip(&right).zip(dl).zip(dr) {
        match (&a.1, &b.1) {
            (Ok(cl), Ok(cr)) => {
                used.push((lp.clone(), rp.clone()));
                views_l.push(cl.corners_px.clone());
                // A symmetric board's labelling follows an image rule that can tie between
                // the two cameras: the right one is labelled as the left one is.
                views_r.push(cr.aligned_to(cl).corners_px);
            }
            (l, r) => dropped.push(DroppedPair {
                left: lp.display().to_string(),
                right: rp.display().to_string(),
                reason: [l.as_ref().err(), r.as_ref().err()]
                    .into_iter()
                    .flatten()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("; "),
            }),
        }
    }
    if used.len() < MIN_VIEWS {
        let why: Vec<String> = dropped.iter().map(|d| d.reason.clone()).collect();
        bail!(
            "{} usable image pairs (board found in both images), at least {MIN_VIEWS} needed; {}",
            used.len(),
            why.join("; ")
        );
    }
    let config = CalibConfig {
        model: args.model.into(),
        fixes: CalibFixes {
            fy_over_fx: args.fix_aspect_ratio,
            zero_tangential: args.zero_tangential,
            fix_k3: args.fix_k3,
            fix_principal_point: args.fix_principal_point,
            fix_intrinsics: args.fix_intrinsics,
        },
        outlier_k_sigma: (args.outlier_k_sigma > 0.0).then_some(args.outlier_k_sigma),
        ..CalibConfig::default()
    };
    let calib: StereoCalibration =
        calibrate_stereo(&board, size_l, size_r, &views_l, &views_r, &config)
            .map_err(|e| anyhow::anyhow!(explain(&e, &used)))?;
    let gate_passed = calib.rms_px <= args.max_rms_px;
    let write = gate_passed || args.no_gate;
    let view_names: Vec<String> = used.iter().map(|(l, r)| names((l, r))).collect();
    let rig = calib.rig(&view_names);
    let mut inputs: Vec<&Path> = vec![args.board.as_path()];
    inputs.extend(used.iter().flat_map(|(l, r)| [l.as_path(), r.as_path()]));
    let provenance = Provenance::for_run(super::flags::command_line(), &inputs)?;
    if write {
        io::write_rig(&args.out, &rig, Some(provenance))?;
    }
    if let Some(yaml) = &args.export_opencv
        && write
    {
        io::write_opencv_stereo(yaml, &rig, calib.rms_px)?;
    }
    if let Some(dir) = &args.report
        && write
    {
        write_report(
            dir,
            &ReportInput {
                board: &board,
                calib: &calib,
                views_left: &views_l,
                views_right: &views_r,
                pairs: &used,
            },
        )?;
    }
    let report = CalibStereoReport {
        schema: "lidarstereo/calib-stereo/v1",
        rig: args.out.display().to_string(),
        pairs: left.len(),
        views_used: used.len(),
        dropped,
        model: ModelKind::from(args.model).name().to_owned(),
        rms_px: calib.rms_px,
        mean_reprojection_error_px: calib.mean_error_px,
        left_rms_px: calib.left_rms_px,
        right_rms_px: calib.right_rms_px,
        baseline_m: calib.baseline_m,
        baseline_std_m: calib.baseline_std_m,
        epipolar_rms_px: calib.epipolar_rms_px,
        outlier_count: calib.outliers.len(),
        gate_passed,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        for d in &report.dropped {
            output::warn(&format!("left out: {}", d.reason));
        }
        output::line(&format!(
            "{} of {} pairs used; rms {:.4} px (left {:.4}, right {:.4}; MATLAB mean {:.4}); baseline {:.6} m ± {:.2e}; epipolar rms {}; {} outliers; {} {}",
            report.views_used,
            report.pairs,
            report.rms_px,
            report.left_rms_px,
            report.right_rms_px,
            report.mean_reprojection_error_px,
            report.baseline_m,
            report.baseline_std_m,
            report
                .epipolar_rms_px
                .map_or_else(|| "n/a".into(), |e| format!("{e:.4} px")),
            report.outlier_count,
            if write { "wrote" } else { "did not write" },
            report.rig
        ));
    }
    if !gate_passed {
        if args.no_gate {
            output::warn(&format!(
                "quality gate: rms {:.4} px exceeds --max-rms-px {}; written anyway (--no-gate)",
                calib.rms_px, args.max_rms_px
            ));
        } else {
            output::warn(&format!(
                "quality gate: rms {:.4} px exceeds --max-rms-px {}: nothing written (check the board file's size and square, the pairing of left and right images and the lens model; --no-gate writes anyway)",
                calib.rms_px, args.max_rms_px
            ));
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ExitCode::SUCCESS)
}
