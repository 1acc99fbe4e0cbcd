//! `lidarstereo calib lidar --rig RIG --board BOARD --captures DIR --out RIG [--initial RIG]
//! [--report DIR] [gates] [--no-gate] [--json]`: the LiDAR–camera extrinsic from board captures
//! (`DIR/NNNNNN/left.png` + `cloud.pcd|ply|bin`), written as `left_from_lidar` with a
//! `quality.lidar_camera` block — only when every quality gate passes (exit 1 otherwise, or
//! when the session is broken: boards not found, poses disagreeing).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use nalgebra::Point2;

use super::calib_lidar_report::write_report;
use super::output;
use lidarstereo::calib::{
    BoardDetection, CornerPair, ExtrinsicOptions, LidarCalibError, LidarCalibInput, LidarGate,
    calibrate_lidar, check_gates, stereo_check,
};
use lidarstereo::io::{self, Provenance};
use rayon::prelude::*;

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
    /// Quality gate: largest point-to-plane RMS, mm (twice a 2 cm range noise).
    #[arg(long, default_value_t = LidarGate::default().max_plane_rms_mm)]
    pub max_rms_mm: f64,
    /// Quality gate: largest RMS reprojection of the camera's board poses, px.
    #[arg(long, default_value_t = LidarGate::default().max_reprojection_px)]
    pub max_reprojection_px: f64,
    /// Quality gate: largest translation std, mm.
    #[arg(long, default_value_t = LidarGate::default().max_translation_std_mm)]
    pub max_std_mm: f64,
    /// Quality gate: largest rotation std, degrees.
    #[arg(long, default_value_t = LidarGate::default().max_rotation_std_deg)]
    pub max_std_deg: f64,
    /// Quality gate: largest LiDAR-to-camera distance, m (a rig is smaller than its scene).
    #[arg(long, default_value_t = LidarGate::default().max_translation_m)]
    pub max_translation_m: f64,
    /// Quality gate: smallest fraction of the poses with corners used.
    #[arg(long, default_value_t = LidarGate::default().min_used_fraction)]
    pub min_used_fraction: f64,
    /// Write the rig even when a quality gate fails (the failures are still reported, exit 0).
    #[arg(long)]
    pub no_gate: bool,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// One capture folder's files.
pub(crate) struct Capture {
    pub name: String,
    pub image: PathBuf,
    pub cloud: PathBuf,
    /// The right image, when the folder has one: checks that the images are not swapped.
    pub right: Option<PathBuf>,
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
            (Some(image), Some(cloud)) => out.push(Capture {
                name,
                image,
                cloud,
                right: find_file(&d, "right", &["png", "jpg", "jpeg"]),
            }),
            _ => missing.push(name),
        }
    }
    Ok((out, missing))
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
    let loaded = captures
        .par_iter()
        .map(|c| load_input(c, &rig, &board))
        .collect::<anyhow::Result<Vec<(LidarCalibInput, Option<Corners>)>>>()?;
    let (inputs, rights): (Vec<LidarCalibInput>, Vec<Option<Corners>>) = loaded.into_iter().unzip();
    if let Some(check) = swapped_images(&rig, &board, &inputs, &rights) {
        output::warn(&format!(
            "calib lidar: {}: left and right images appear swapped: in {} poses the camera's board poses measure the baseline at {:.2} times the rig's right_from_left (about -1: reversed); nothing written",
            a.captures.display(),
            check.poses,
            check.baseline_ratio
        ));
        return Ok(ExitCode::from(1));
    }
    let cal = match calibrate_lidar(
        &cam,
        &board,
        &inputs,
        initial.as_ref(),
        &ExtrinsicOptions::default(),
    ) {
        Ok(c) => c,
        // A broken session, not bad input: say why and write nothing.
        Err(
            e @ (LidarCalibError::BoardNotFound { .. }
            | LidarCalibError::NoConsensus { .. }
            | LidarCalibError::TooFewPoses { .. }
            | LidarCalibError::Degenerate { .. }),
        ) => {
            output::warn(&format!(
                "calib lidar: {}: {e}; nothing written",
                a.captures.display()
            ));
            return Ok(ExitCode::from(1));
        }
        Err(e) => return Err(anyhow::Error::new(e).context("calibrating the LiDAR")),
    };
    let mut quality = cal.solution.quality.clone();
    for m in missing {
        quality.dropped.push(lidarstereo::calib::DroppedPose {
            name: m,
            reason: lidarstereo::calib::DropReason::BadInput,
            message: "the folder lacks left.png or cloud.pcd|ply|bin".into(),
        });
    }
    let gate = LidarGate {
        max_reprojection_px: a.max_reprojection_px,
        max_plane_rms_mm: a.max_rms_mm,
        max_translation_std_mm: a.max_std_mm,
        max_rotation_std_deg: a.max_std_deg,
        max_translation_m: a.max_translation_m,
        min_used_fraction: a.min_used_fraction,
        ..LidarGate::default()
    };
    let with_corners = inputs.iter().filter(|i| i.corners_px.is_ok()).count();
    let failures = check_gates(&quality, &cal.solution.left_from_lidar, with_corners, &gate);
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
    let gated = !failures.is_empty() && !a.no_gate;
    if !gated {
        io::write_rig(&a.out, &out, Some(provenance))?;
    }
    // The report is diagnostics: written whatever the gates say, to show why one failed.
    if let Some(dir) = &a.report {
        write_report(dir, &cam, &captures, &inputs, &cal, &quality)?;
    }
    if a.output.json {
        // The quality block as in the rig, plus what the gates said.
        let mut v = serde_json::to_value(&quality)?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert("gate_failures".into(), serde_json::to_value(&failures)?);
            obj.insert("written".into(), serde_json::Value::Bool(!gated));
        }
        output::json(&v)?;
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
    for f in &failures {
        output::warn(&format!(
            "quality gate: {} is {:.3}, the limit is {} ({})",
            f.what, f.value, f.limit, f.hint
        ));
    }
    if gated {
        output::warn(&format!(
            "calib lidar: {} quality gate(s) failed; {} not written (--no-gate writes it anyway)",
            failures.len(),
            a.out.display()
        ));
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

type Corners = Vec<Point2<f64>>;

/// The stereo check when the images are swapped (`None` when they are not, or cannot tell).
fn swapped_images(
    rig: &lidarstereo::camera::Rig,
    board: &lidarstereo::calib::BoardSpec,
    inputs: &[LidarCalibInput],
    rights: &[Option<Corners>],
) -> Option<lidarstereo::calib::StereoCheck> {
    let (right, right_from_left) = (rig.right.as_ref()?, rig.right_from_left?);
    let pairs: Vec<CornerPair> = inputs
        .iter()
        .zip(rights)
        .filter_map(|(i, r)| Some((i.corners_px.clone().ok()?, r.clone()?)))
        .collect();
    let check = stereo_check(&rig.left, right, &right_from_left, board, &pairs)?;
    (check.poses >= 3 && check.swapped()).then_some(check)
}

/// One image's board (as `calib stereo` detects it), its size checked against `cam`.
fn detect_for(
    path: &Path,
    cam: &lidarstereo::camera::CameraModel,
    board: &lidarstereo::calib::BoardSpec,
) -> anyhow::Result<Result<BoardDetection, String>> {
    let ((w, h), found) = super::calib_stereo::detect(path, board)?;
    if (w, h) != (cam.width, cam.height) {
        anyhow::bail!(
            "{}: image is {w}x{h}, the rig's camera is {}x{}",
            path.display(),
            cam.width,
            cam.height
        );
    }
    Ok(found)
}

fn corners(d: &BoardDetection) -> Corners {
    d.corners_px.iter().map(|p| Point2::new(p.x, p.y)).collect()
}

/// Reads one capture: the left image's corners (or why there are none), the cloud, and the
/// right image's corners when there is a right image and camera (a symmetric board's labelling
/// follows the left image's, as in `calib stereo`).
fn load_input(
    c: &Capture,
    rig: &lidarstereo::camera::Rig,
    board: &lidarstereo::calib::BoardSpec,
) -> anyhow::Result<(LidarCalibInput, Option<Corners>)> {
    let left = detect_for(&c.image, &rig.left, board)?;
    let right = match (&c.right, &rig.right, &left) {
        (Some(p), Some(cam), Ok(l)) => detect_for(p, cam, board)?
            .ok()
            .map(|r| corners(&r.aligned_to(l))),
        _ => None,
    };
    let corners_px = left.as_ref().map(corners).map_err(Clone::clone);
    let (cloud, _) = io::read_cloud(&c.cloud)?;
    Ok((
        LidarCalibInput {
            name: c.name.clone(),
            corners_px,
            cloud,
        },
        right,
    ))
}
