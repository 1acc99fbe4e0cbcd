//! `lidarstereo locate`: a disparity map and fruit/calyx boxes to 3D fruit positions in the left
//! camera frame ([`lidarstereo::locate::locate_fruits`]), written as a fruit CSV.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::output;
use lidarstereo::io::{self, Provenance};
use lidarstereo::locate::{LocateFruitConfig, RectView, locate_fruits};
use lidarstereo::project::RectifiedGeometry;
use lidarstereo::runner::{
    FruitRecord, SkippedRecord, UnlocatedRecord, fruit_records, fruit_rows, locate_boxes_from_yolo,
};

/// Arguments of `locate`.
#[derive(Debug, Args)]
pub struct LocateArgs {
    /// The rig (rig.json) the disparity was computed in: its rectification places the points.
    #[arg(long, value_name = "RIG")]
    pub rig: PathBuf,
    /// Disparity in the rig's rectified left frame (.pfm, or KITTI 16-bit .png).
    #[arg(long, value_name = "DISP")]
    pub disparity: PathBuf,
    /// YOLO labels of the raw left image (class 0 kiwi, 1 calyx; `class cx cy w h [conf]`).
    #[arg(long, value_name = "LABELS.txt")]
    pub detections: PathBuf,
    /// The fruit CSV to write (`id,frame,class,u_px,v_px,x_m,y_m,z_m`; u/v in the raw left
    /// image, positions in the left camera frame).
    #[arg(long, value_name = "FRUIT.csv")]
    pub out: PathBuf,
    /// The frame number written in the CSV's `frame` column.
    #[arg(long, default_value_t = 0)]
    pub frame: u64,
    /// Settings (TOML, the keys of the `config` block that --json prints).
    #[arg(long, value_name = "TOML")]
    pub config: Option<PathBuf>,
    /// Skip fruit boxes whose confidence is under S, with their calyx box (the config's
    /// `min_score`; boxes without a confidence always count).
    #[arg(long, value_name = "S")]
    pub min_score: Option<f64>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// `locate --json` (schema `lidarstereo/locate/v1`): every fruit with the disparity it was
/// located with, and the boxes that gave no position.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct LocateReport {
    /// Always `lidarstereo/locate/v1`.
    pub schema: &'static str,
    /// Where it came from.
    pub provenance: Provenance,
    /// The settings used.
    pub config: LocateFruitConfig,
    /// The fruit CSV written.
    pub out: String,
    /// Located fruits, in fruit-box order.
    pub fruits: Vec<FruitRecord>,
    /// Boxes without a position and why.
    pub unlocated: Vec<UnlocatedRecord>,
    /// How many boxes were under `min_score` (fruit boxes with their calyx box).
    pub skipped_count: usize,
    /// Those boxes, not located.
    pub skipped: Vec<SkippedRecord>,
}

/// Runs `locate`.
///
/// # Errors
/// Unreadable or malformed inputs (named), a rig without a rectification, a disparity map of
/// the wrong size.
pub fn run(args: &LocateArgs) -> anyhow::Result<ExitCode> {
    super::flags::refuse_existing([args.out.as_path()], args.output.force)?;
    let mut config: LocateFruitConfig = match &args.config {
        Some(path) => super::args::read_toml(path)?,
        None => LocateFruitConfig::default(),
    };
    if let Some(s) = args.min_score {
        config.min_score = s;
    }
    config.validate()?;
    let rig = io::read_rig(&args.rig)?;
    let rig_ctx = || args.rig.display().to_string();
    let rect = RectifiedGeometry::rectification_of(&rig).with_context(rig_ctx)?;
    let view = RectView::new(&rig, &rect).with_context(rig_ctx)?;
    let disparity = io::read_disparity(&args.disparity)?;
    let labels = io::read_yolo_labels(&args.detections)?;
    let (boxes, lines) = locate_boxes_from_yolo(&labels, rig.left.width, rig.left.height);
    let outcome = locate_fruits(&view, &disparity, &boxes, &config)
        .with_context(|| args.disparity.display().to_string())?;
    let records = fruit_records(&outcome, &lines);
    io::write_fruit_csv(&args.out, &fruit_rows(&records.fruits, args.frame))?;
    let report = LocateReport {
        schema: "lidarstereo/locate/v1",
        provenance: Provenance::for_run(
            super::flags::command_line(),
            &[&args.rig, &args.disparity, &args.detections],
        )?,
        config,
        out: args.out.display().to_string(),
        fruits: records.fruits,
        unlocated: records.unlocated,
        skipped_count: records.skipped.len(),
        skipped: records.skipped,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        let calyx = report
            .fruits
            .iter()
            .filter(|f| f.class == lidarstereo::locate::FruitBoxClass::Calyx)
            .count();
        output::line(&format!(
            "located {} fruits ({calyx} at their calyx, {} at the fruit box centre); {} boxes without a position; {} under the score; wrote {}",
            report.fruits.len(),
            report.fruits.len() - calyx,
            report.unlocated.len(),
            report.skipped_count,
            report.out
        ));
    }
    Ok(ExitCode::SUCCESS)
}
