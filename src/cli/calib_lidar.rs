//! `lidarstereo calib lidar --rig RIG --board BOARD --captures DIR --out RIG [--initial RIG]
//! [--report DIR] [--max-rms-mm X] [--json]`: the LiDAR–camera extrinsic from board captures
//! (`DIR/NNNNNN/left.png` + `cloud.pcd|ply|bin`), written as `left_from_lidar` with a
//! `quality.lidar_camera` block.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use nalgebra::Point2;
use rayon::prelude::*;

use super::calib_lidar_report::write_report;
use super::output;
use lidarstereo::calib::{
    DetectConfig, ExtrinsicOptions, GrayF32, LidarCalibInput, calibrate_lidar,
    detect_checkerboard_f32,
};
use lidarstereo::io::{self, Provenance};

/// Arguments of `calib lidar`.
#[derive(Debug, Args)]
pub struct CalibLidarArgs {
    /// Rig whose left camera is calibrated (a left-only rig is valid).
    #[arg(long)]
    pub rig: PathBuf,
    /// Board file with the backing board's size (board_width_m, board_height_m).
    #[arg(long)]
    pub board: PathBuf,
    /// Captures folder: one subfolder per board pose with left.png (or .jpg) and
    /// cloud.pcd|ply|bin.
    #[arg(long)]
    pub captures: PathBuf,
    /// Output rig (the input rig with left_from_lidar and quality.lidar_camera).
    #[arg(long)]
    pub out: PathBuf,
    /// A rig whose left_from_lidar is a coarse prior: the board is searched for near where it
    /// predicts.
    #[arg(long)]
    pub initial: Option<PathBuf>,
    /// Write an HTML report with an overlay PNG per pose here.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Quality gate: exit 1 when the point-to-plane RMS exceeds this, mm.
    #[arg(long)]
    pub max_rms_mm: Option<f64>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// One capture folder's files.
pub(crate) struct Capture {
    pub name: String,
    pub image: PathBuf,
    pub cloud: PathBuf,
}

fn find_file(dir: &Path, stem: &str, exts: &[&str]) -> Option<PathBuf> {
    exts.iter()
        .map(|e| dir.join(format!("{stem}.{e}")))
        .find(|p| p.is_file())
}

/// The capture folders, sorted; folders lacking an image or a cloud are listed in `missing`.
fn list_captures(dir: &Path) -> anyhow::Result<(Vec<Capture>, Vec<String>)> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("reading captures folder {}", dir.display()))?;
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let mut out = Vec::new();
    let mut missing = Vec::new();
    for d in dirs {
        let name = d
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        match (
            find_file(&d, "left", &["png", "jpg", "jpeg"]),
            find_file(&d, "cloud", &["pcd", "ply", "bin"]),
        ) {
            (Some(image), Some(cloud)) => out.push(Capture { name, image, cloud }),
            _ => missing.push(name),
        }
    }
    Ok((out, missing))
}

/// The board's corners in one capture's image, or why not; an error when the image is unreadable
/// or not the camera's size.
fn detect_capture(
    c: &Capture,
    cam: &lidarstereo::camera::CameraModel,
    board: &lidarstereo::calib::BoardSpec,
) -> anyhow::Result<Result<Vec<Point2<f64>>, String>> {
    let img = io::read_image(&c.image)?;
    if (img.width(), img.height()) != (cam.width, cam.height) {
        anyhow::bail!(
            "{}: image is {}x{}, the rig's left camera is {}x{}",
            c.image.display(),
            img.width(),
            img.height(),
            cam.width,
            cam.height
        );
    }
    Ok(
        detect_checkerboard_f32(&GrayF32::from_any(&img), board, &DetectConfig::default())
            .map(|d| d.corners_px.iter().map(|p| Point2::new(p.x, p.y)).collect())
            .map_err(|e| format!("{}: {e}", e.code())),
    )
}

/// Runs `calib lidar`.
///
/// # Errors
/// Unreadable rig, board or captures; too few usable or degenerate poses.
pub fn run(a: &CalibLidarArgs) -> anyhow::Result<ExitCode> {
    super::flags::refuse_existing([a.out.as_path()], a.output.force)?;
    if let Some(dir) = &a.report {
        super::flags::refuse_nonempty_dir(dir, a.output.force)?;
    }
    let rig = io::read_rig(&a.rig)?;
    let board = io::read_board(&a.board)?;
    board
        .backing_m("calib lidar")
        .with_context(|| format!("{}", a.board.display()))?;
    let initial = match &a.initial {
        Some(p) => Some(io::read_rig(p)?.left_from_lidar.with_context(|| {
            format!("--initial {}: the rig has no left_from_lidar", p.display())
        })?),
        None => None,
    };
    let (captures, missing) = list_captures(&a.captures)?;
    if captures.is_empty() {
        anyhow::bail!(
            "{}: no capture folders with left.png and cloud.pcd|ply|bin",
            a.captures.display()
        );
    }
    let cam = rig.left;
    // The board in every image, one image per task (the first bad image in capture order is
    // the one reported).
    let detections = captures
        .par_iter()
        .map(|c| detect_capture(c, &cam, &board))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut inputs = Vec::new();
    for (c, corners_px) in captures.iter().zip(detections) {
        let (cloud, _) = io::read_cloud(&c.cloud)?;
        inputs.push(LidarCalibInput {
            name: c.name.clone(),
            corners_px,
            cloud,
        });
    }
    let cal = calibrate_lidar(
        &cam,
        &board,
        &inputs,
        initial.as_ref(),
        &ExtrinsicOptions::default(),
    )
    .context("calibrating the LiDAR")?;
    let mut quality = cal.solution.quality.clone();
    for m in missing {
        quality.dropped.push(lidarstereo::calib::DroppedPose {
            name: m,
            reason: lidarstereo::calib::DropReason::BadInput,
            message: "the folder lacks left.png or cloud.pcd|ply|bin".into(),
        });
    }
    let mut out = rig.clone();
    out.left_from_lidar = Some(cal.solution.left_from_lidar);
    out.quality
        .entries
        .insert("lidar_camera".into(), serde_json::to_value(&quality)?);
    let mut inputs_hashed: Vec<&Path> = vec![a.rig.as_path(), a.board.as_path()];
    inputs_hashed.extend(
        captures
            .iter()
            .flat_map(|c| [c.image.as_path(), c.cloud.as_path()]),
    );
    let provenance = Provenance::for_run(super::flags::command_line(), &inputs_hashed)?;
    io::write_rig(&a.out, &out, Some(provenance))?;
    if let Some(dir) = &a.report {
        write_report(dir, &cam, &captures, &inputs, &cal, &quality)?;
    }
    if a.output.json {
        output::json(&quality)?;
    } else {
        let t = cal.solution.left_from_lidar.translation_m();
        output::line(&format!(
            "left_from_lidar from {} poses: t = [{:.4}, {:.4}, {:.4}] m, std {:.3} deg / {:.1} mm; point-to-plane RMS {:.1} mm, reprojection {:.3} px, Livox |du| {:.2} |dv| {:.2} px; {} dropped",
            quality.views_used,
            t.x,
            t.y,
            t.z,
            quality.rotation_std_total_deg,
            quality.translation_std_total_mm,
            quality.point_to_plane_rms_mm,
            quality.board_reprojection_rms_px,
            quality.livox_mean_abs_du_px.unwrap_or(f64::NAN),
            quality.livox_mean_abs_dv_px.unwrap_or(f64::NAN),
            quality.dropped.len()
        ));
        for d in &quality.dropped {
            output::warn(&format!("dropped {}: {} ({})", d.name, d.reason, d.message));
        }
        for n in &quality.notes {
            output::warn(n);
        }
    }
    if let Some(max) = a.max_rms_mm
        && quality.point_to_plane_rms_mm > max
    {
        output::warn(&format!(
            "quality gate: point-to-plane RMS {:.2} mm exceeds --max-rms-mm {max}",
            quality.point_to_plane_rms_mm
        ));
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
