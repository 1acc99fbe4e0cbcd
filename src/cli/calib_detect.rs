//! `lidarstereo calib detect --board BOARD IMAGE... [--json] [--out-dir DIR]`: checkerboard
//! corners per image, or the reason none were found.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use rayon::prelude::*;
use serde::Serialize;

use super::output;
use lidarstereo::calib::{DetectConfig, GrayF32, detect_checkerboard_f32};
use lidarstereo::io;

/// Arguments of `calib detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Board file (calib/boards/*.json, schema lidarstereo/board/v1).
    #[arg(long)]
    pub board: PathBuf,
    /// Images (PNG or JPEG; colour is converted to gray).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
    /// Also write one JSON file per image (`<stem>.corners.json`, the report's entry) here.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
}

/// The report of `calib detect --json` (schema `lidarstereo/calib-detect/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct DetectReport {
    /// Always `lidarstereo/calib-detect/v1`.
    pub schema: &'static str,
    /// Inner corners along x of the board looked for.
    pub cols: u32,
    /// Inner corners along y.
    pub rows: u32,
    /// Images in which the board was found.
    pub found: usize,
    /// One entry per image, in the order given.
    pub images: Vec<ImageDetection>,
}

/// The detection in one image.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ImageDetection {
    /// The image path as given.
    pub path: String,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Whether the whole board was found.
    pub found: bool,
    /// Why not (kebab-case code: no-candidates, no-grid, grid-too-small, partly-out-of-view,
    /// board-continues, wrong-grid-size, colour-check-failed, refinement-failed, …).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The reason in words, with its numbers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Number of corners (cols × rows when found, else 0).
    pub corner_count: usize,
    /// The board's symmetry left the orientation to the image rule: an odd × odd or even ×
    /// even board looks the same turned by 180° (a square board also by 90°), and corner 0 was
    /// chosen so the board's x axis points most nearly up-right in the image (rightwards for a
    /// square board); the same index may be the opposite physical corner in another image.
    pub orientation_ambiguous: bool,
    /// The board's x axis runs nearer the image's vertical: the `cols × rows` board appears as
    /// a `rows × cols` grid (the same board, turned; not an error).
    pub rotated_90: bool,
    /// What was found when it differs from the board file's listing, in words.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// RMS of the corners' refinement residuals, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual_rms_px: Option<f64>,
    /// Largest refinement residual, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual_max_px: Option<f64>,
    /// Corners `[u, v]` in px (pixel centres at integers), index `r * cols + c`.
    pub corners_px: Vec<[f64; 2]>,
    /// Refinement residual per corner, px.
    pub corner_residuals_px: Vec<f64>,
}

fn detect_one(
    path: &Path,
    board: &lidarstereo::calib::BoardSpec,
) -> anyhow::Result<ImageDetection> {
    let img = io::read_image(path)?;
    let gray = GrayF32::from_any(&img);
    let result = detect_checkerboard_f32(&gray, board, &DetectConfig::default());
    let mut entry = ImageDetection {
        path: path.display().to_string(),
        width: img.width(),
        height: img.height(),
        found: false,
        reason: None,
        message: None,
        corner_count: 0,
        orientation_ambiguous: false,
        rotated_90: false,
        note: None,
        residual_rms_px: None,
        residual_max_px: None,
        corners_px: Vec::new(),
        corner_residuals_px: Vec::new(),
    };
    match result {
        Ok(d) => {
            entry.found = true;
            entry.corner_count = d.corners_px.len();
            entry.orientation_ambiguous = d.orientation_ambiguous;
            entry.rotated_90 = d.rotated_90;
            if d.rotated_90 && d.cols != d.rows {
                entry.note = Some(format!(
                    "found a {}x{} grid; the board file says {}x{}: the same board rotated",
                    d.rows, d.cols, d.cols, d.rows
                ));
            }
            entry.residual_rms_px = Some(d.rms_residual_px());
            entry.residual_max_px = Some(d.max_residual_px());
            entry.corners_px = d.corners_px.iter().map(|p| [p.x, p.y]).collect();
            entry.corner_residuals_px = d.quality.iter().map(|q| q.residual_px).collect();
        }
        Err(e) => {
            entry.reason = Some(e.code().to_owned());
            entry.message = Some(e.to_string());
        }
    }
    Ok(entry)
}

/// Runs `calib detect`; exit 2 when no image had the board.
///
/// Output names for `--out-dir`: the file stem, or `<parent>-<stem>` when stems repeat
/// (`captures/000000/left.png`, `captures/000001/left.png`).
fn output_names(paths: &[PathBuf]) -> anyhow::Result<Vec<String>> {
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map_or_else(|| "image".into(), |s| s.to_string_lossy().into_owned())
    };
    let mut names: Vec<String> = paths.iter().map(stem).collect();
    let unique =
        |n: &[String]| n.iter().collect::<std::collections::BTreeSet<_>>().len() == n.len();
    if !unique(&names) {
        names = paths
            .iter()
            .map(|p| {
                let parent = p
                    .parent()
                    .and_then(|d| d.file_name())
                    .map(|d| d.to_string_lossy().into_owned());
                parent.map_or_else(|| stem(p), |d| format!("{d}-{}", stem(p)))
            })
            .collect();
    }
    if !unique(&names) {
        anyhow::bail!(
            "--out-dir: the images' names repeat even with their folder names; give images with distinct names"
        );
    }
    Ok(names)
}

/// # Errors
/// Unreadable board or image files.
pub fn run(args: &DetectArgs) -> anyhow::Result<ExitCode> {
    if let Some(dir) = &args.out_dir {
        super::flags::refuse_nonempty_dir(dir, args.output.force)?;
    }
    let board = io::read_board(&args.board)?;
    // One image per task; the entries keep the order given, and an unreadable image is
    // reported as the first one given.
    let images = args
        .images
        .par_iter()
        .map(|path| detect_one(path, &board))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<anyhow::Result<Vec<_>>>()?;
    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).map_err(|e| io::IoError::os("create directory", dir, e))?;
        let names = output_names(&args.images)?;
        for ((entry, _path), stem) in images.iter().zip(&args.images).zip(&names) {
            let out = dir.join(format!("{stem}.corners.json"));
            let mut text = serde_json::to_string_pretty(entry)?;
            text.push('\n');
            io::write_atomic(&out, text.as_bytes())
                .with_context(|| format!("writing {}", out.display()))?;
        }
    }
    let found = images.iter().filter(|d| d.found).count();
    let report = DetectReport {
        schema: "lidarstereo/calib-detect/v1",
        cols: board.cols,
        rows: board.rows,
        found,
        images,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        for d in &report.images {
            if d.found {
                output::line(&format!(
                    "{}: found {} corners, residual rms {:.3} px (max {:.3}){}{}",
                    d.path,
                    d.corner_count,
                    d.residual_rms_px.unwrap_or(f64::NAN),
                    d.residual_max_px.unwrap_or(f64::NAN),
                    d.note
                        .as_ref()
                        .map_or_else(String::new, |n| format!("; {n}")),
                    if d.orientation_ambiguous {
                        "; orientation ambiguous (the board looks the same turned; corner 0 by the image rule)"
                    } else {
                        ""
                    }
                ));
            } else {
                output::line(&format!(
                    "{}: not found ({}): {}",
                    d.path,
                    d.reason.as_deref().unwrap_or(""),
                    d.message.as_deref().unwrap_or("")
                ));
            }
        }
        output::line(&format!(
            "board {}x{} found in {} of {} images",
            report.cols,
            report.rows,
            found,
            report.images.len()
        ));
    }
    Ok(if found == 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
