//! The command line: the only module that parses flags, prints or shows progress.
//!
//! Exit codes: 0 ok, 1 a quality gate failed, 2 bad input or any other error (the message names
//! the file and what is wrong).

mod args;
mod calib_convert;
mod calib_detect;
mod inspect;
mod output;
pub mod schemas;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Turns LiDAR + stereo-camera captures into stereo ground truth you can trust: calibration,
/// dataset building, and scores for stereo models, detectors and fruit localisation.
#[derive(Debug, Parser)]
#[command(name = "lidarstereo", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands (noun verb).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show what a file holds: a point cloud, a rig or calibration file, an image or disparity map.
    ///
    /// Example: lidarstereo inspect data-samples/cloud/board.pcd --json
    Inspect(inspect::InspectArgs),
    /// Calibration files and calibration.
    #[command(subcommand)]
    Calib(CalibCommand),
}

/// `lidarstereo calib …`
#[derive(Debug, Subcommand)]
pub enum CalibCommand {
    /// Convert a calibration between rig.json, OpenCV FileStorage YAML, ROS camera_info and KITTI.
    ///
    /// The input's format is recognised from its content; the output's from --to, else from the
    /// extension of --out (.json: rig, .yaml/.yml: OpenCV).
    ///
    /// Example: lidarstereo calib convert calib/zed2i-mid70.json --out zed.yaml
    Convert(calib_convert::ConvertArgs),
    /// Find a checkerboard's inner corners in images: per image found or not (with the
    /// reason), corner count and refinement residual. Exit 2 when no image had the board.
    ///
    /// Example: lidarstereo calib detect --board calib/boards/checker-9x6-25mm.json left*.png --json
    Detect(calib_detect::DetectArgs),
}

/// Runs the command line and returns the process exit code (0 ok, 1 quality gate, 2 error).
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Inspect(args) => inspect::run(args),
        Command::Calib(CalibCommand::Convert(args)) => calib_convert::run(args),
        Command::Calib(CalibCommand::Detect(args)) => calib_detect::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            output::error(&err);
            ExitCode::from(2)
        }
    }
}
