//! `lidarstereo calib compare A B [--camera left|right] [--heatmap PNG] [--json]`: the
//! projection difference of one camera of two calibrations, mrcal's way (see
//! [`lidarstereo::calib::projection_diff`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::output;
use lidarstereo::calib::{CompareOptions, ProjectionDiff, projection_diff};
use lidarstereo::camera::CameraModel;
use lidarstereo::image::{AnyImage, ImageBuf};
use lidarstereo::io::{self, CalibReadOptions};

/// Which camera of the rigs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CameraArg {
    /// The left (reference) camera.
    Left,
    /// The right camera.
    Right,
}

/// Arguments of `calib compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// First calibration (rig.json, OpenCV YAML/XML, ROS camera_info, KITTI, mrcal .cameramodel).
    pub a: PathBuf,
    /// Second calibration.
    pub b: PathBuf,
    /// Camera to compare.
    #[arg(long, value_enum, default_value = "left")]
    pub camera: CameraArg,
    /// Grid points across the image.
    #[arg(long, default_value_t = 60)]
    pub grid_cols: usize,
    /// Grid points down the image.
    #[arg(long, default_value_t = 40)]
    pub grid_rows: usize,
    /// Rays within this radius of the centre fit the rotation between the models, px
    /// (default min(width, height)/6 as mrcal; 0: no fit, intrinsics only).
    #[arg(long)]
    pub focus_radius_px: Option<f64>,
    /// Write a heat map of the difference (8 px per grid cell, blue 0 → red at the worst).
    #[arg(long, value_name = "PNG")]
    pub heatmap: Option<PathBuf>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The report of `calib compare --json` (schema `lidarstereo/calib-compare/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct CalibCompareReport {
    /// Always `lidarstereo/calib-compare/v1`.
    pub schema: &'static str,
    /// First file.
    pub a: String,
    /// Second file.
    pub b: String,
    /// `left` or `right`.
    pub camera: String,
    /// Median difference over the grid, px.
    pub median_px: f64,
    /// Worst difference over the grid, px.
    pub worst_px: f64,
    /// Angle of the fitted rotation between the models' frames, degrees.
    pub fitted_rotation_deg: f64,
    /// Rays that took part in the fit.
    pub fit_count: usize,
    /// Grid size `[cols, rows]`.
    pub grid: [usize; 2],
    /// Differences row by row, px (`null` where undefined).
    pub diff_px: Vec<Option<f64>>,
}

fn camera_of(path: &std::path::Path, which: CameraArg) -> anyhow::Result<CameraModel> {
    let (rig, _) = io::read_calibration(path, &CalibReadOptions::default())?;
    match which {
        CameraArg::Left => Ok(rig.left),
        CameraArg::Right => match rig.right {
            Some(r) => Ok(r),
            None => bail!("{}: has no right camera", path.display()),
        },
    }
}

/// Blue → green → red ramp of `t ∈ [0, 1]`.
fn ramp(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let c = |x: f64| (255.0 * x.clamp(0.0, 1.0)).round() as u8;
    [
        c(2.0 * t - 1.0),
        c(1.0 - (2.0 * t - 1.0).abs()),
        c(1.0 - 2.0 * t),
    ]
}

fn heatmap(d: &ProjectionDiff) -> AnyImage {
    const CELL: usize = 8;
    let worst = d.worst_px.max(1e-12);
    #[allow(clippy::cast_possible_truncation)]
    let (w, h) = ((d.grid_cols * CELL) as u32, (d.grid_rows * CELL) as u32);
    AnyImage::Rgb8(ImageBuf::from_fn(w, h, |x, y| {
        let i = (y as usize / CELL) * d.grid_cols + x as usize / CELL;
        d.diff_px
            .get(i)
            .copied()
            .flatten()
            .map_or([0, 0, 0], |v| ramp(v / worst))
    }))
}

/// Runs `calib compare`.
///
/// # Errors
/// Unreadable files, a missing right camera, a failed fit.
pub fn run(args: &CompareArgs) -> anyhow::Result<ExitCode> {
    super::flags::refuse_existing(args.heatmap.as_deref(), args.output.force)?;
    let a = camera_of(&args.a, args.camera)?;
    let b = camera_of(&args.b, args.camera)?;
    let opts = CompareOptions {
        grid_cols: args.grid_cols,
        grid_rows: args.grid_rows,
        focus_radius_px: args.focus_radius_px,
    };
    let d = projection_diff(&a, &b, &opts)?;
    if let Some(png) = &args.heatmap {
        io::write_image(png, &heatmap(&d))?;
    }
    let camera = match args.camera {
        CameraArg::Left => "left",
        CameraArg::Right => "right",
    };
    let report = CalibCompareReport {
        schema: "lidarstereo/calib-compare/v1",
        a: args.a.display().to_string(),
        b: args.b.display().to_string(),
        camera: camera.to_owned(),
        median_px: d.median_px,
        worst_px: d.worst_px,
        fitted_rotation_deg: d.b_from_a.angle().to_degrees(),
        fit_count: d.fit_count,
        grid: [d.grid_cols, d.grid_rows],
        diff_px: d.diff_px.clone(),
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        output::line(&format!(
            "{camera} camera: projection difference median {:.4} px, worst {:.4} px over a {}x{} grid (fitted rotation {:.4} deg from {} rays)",
            report.median_px,
            report.worst_px,
            d.grid_cols,
            d.grid_rows,
            report.fitted_rotation_deg,
            d.fit_count
        ));
    }
    Ok(ExitCode::SUCCESS)
}
