//! The command line: the only module that parses flags, prints or shows progress.
//!
//! Exit codes: 0 ok, 1 a quality gate failed, 2 bad input or any other error (the message names
//! the file and what is wrong).

/// `set! { dst => opt, … }`: each `dst` takes the value of its `Option` where it is `Some` (a
/// flag or config key that was given).
macro_rules! set {
    ($($dst:expr => $src:expr),* $(,)?) => {
        $(if let Some(v) = $src { $dst = v; })*
    };
}

mod args;
mod calib_compare;
mod calib_convert;
mod calib_detect;
mod calib_lidar;
mod calib_lidar_report;
mod calib_stereo;
mod calib_stereo_report;
mod capture_extract;
mod cloud_filter;
mod dataset;
mod dataset_settings;
mod detect_fruit;
mod eval_detect;
mod eval_detect_load;
mod eval_inputs;
mod eval_locate;
mod eval_stereo;
mod flags;
mod inspect;
mod inspect_lvx;
mod inspect_recording;
mod locate;
mod mask_sky;
mod output;
mod pr_curve_svg;
mod project_disparity;
mod run;
mod run_report_html;
#[cfg(test)]
mod schemas;
mod stereo_match;
mod synth;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Turns LiDAR + stereo-camera captures into stereo ground truth you can trust: calibration,
/// dataset building, and scores for stereo models, detectors and fruit localisation.
#[derive(Debug, Parser)]
#[command(name = "lidarstereo", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Worker threads [default: one per core]. Outputs are byte-identical at any count.
    #[arg(short = 'j', long, global = true, value_name = "N")]
    pub threads: Option<std::num::NonZeroUsize>,
    /// Deflate effort of every PNG the command writes (the pixels are the same at each).
    #[arg(long, global = true, value_enum, default_value_t = args::PngCompressionArg::Fast)]
    pub png_compression: args::PngCompressionArg,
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
    /// Synthetic captures with exact truth: orchard field captures and calibration views.
    #[command(subcommand)]
    Synth(synth::SynthCommand),
    /// Score stereo disparity, detections and 3D fruit positions against ground truth.
    #[command(subcommand)]
    Eval(EvalCommand),
    /// Point cloud filters.
    #[command(subcommand)]
    Cloud(CloudCommand),
    /// Image masks.
    #[command(subcommand)]
    Mask(MaskCommand),
    /// LiDAR projection into the rectified left camera.
    #[command(subcommand)]
    Project(ProjectCommand),
    /// Stereo training sets from field captures.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
    /// Recordings (MCAP, ROS 1 bags, Livox LVX) turned into capture folders.
    #[command(subcommand)]
    Capture(CaptureCommand),
    /// Stereo matching: the reference matcher.
    #[command(subcommand)]
    Stereo(StereoCommand),
    /// Detectors: the classical kiwifruit and calyx detector.
    #[command(subcommand)]
    Detect(DetectCommand),
    /// 3D fruit positions (left camera frame) from a disparity map and fruit/calyx boxes: the
    /// calyx box centre, else the fruit box centre; a median disparity over the box's central
    /// part; written as a fruit CSV.
    ///
    /// Example: lidarstereo locate --rig rig.json --disparity disp.pfm --detections labels.txt --out fruit.csv
    Locate(locate::LocateArgs),
    /// The full loop over captures: rectify, disparity (built-in SGM, an external command or a
    /// folder of predictions), boxes (built-in detector, a command or label files), locate, and
    /// with --truth the stereo, detection and localisation scores; report.json and report.html.
    ///
    /// Example: lidarstereo run --rig synth/rig.json --captures synth --out run1 --stereo sgm --detector labels:synth/truth --truth synth
    Run(run::RunArgs),
}

/// `lidarstereo detect …`
#[derive(Debug, Subcommand)]
pub enum DetectCommand {
    /// Kiwifruit and calyx boxes by paper 000's classical pipeline (homomorphic filter, colour
    /// threshold, region growing, inscribed circles), written as YOLO labels with confidences;
    /// a folder of images is a sequence whose fruits get NCC track ids (--json).
    ///
    /// Example: lidarstereo detect fruit --image left.png --out labels.txt --json
    Fruit(detect_fruit::DetectFruitArgs),
}

/// `lidarstereo stereo …`
#[derive(Debug, Subcommand)]
pub enum StereoCommand {
    /// Disparity of a rectified pair (or a raw one with --rig, or two folders of them) by
    /// census + semi-global matching: sub-pixel, left–right checked, speckle-filtered; pixels
    /// without a disparity are +inf in PFM, 0 in KITTI PNG.
    ///
    /// Example: lidarstereo stereo match --left left.png --right right.png --out disp.pfm --max-disp-px 192
    Match(stereo_match::MatchArgs),
}

/// `lidarstereo project …`
#[derive(Debug, Subcommand)]
pub enum ProjectCommand {
    /// A cloud as disparity in the rectified left frame (z-buffer, occlusion test, right-view
    /// visibility; with --image the sky mask of TSPFA stage 2).
    ///
    /// Example: lidarstereo project disparity --rig rig.json --cloud cloud.pcd --out disp.png --image left.png
    Disparity(project_disparity::ProjectArgs),
}

/// `lidarstereo capture …`
#[derive(Debug, Subcommand)]
pub enum CaptureCommand {
    /// Pair left/right images by stamp, accumulate the cloud over a window around each, and
    /// write NNNNNN/left.png right.png cloud.pcd meta.json.
    ///
    /// Example: lidarstereo capture extract --input run.mcap --out captures --left-topic /zed/left --right-topic /zed/right --cloud-topic /livox/lidar
    Extract(capture_extract::ExtractArgs),
}

/// `lidarstereo cloud …`
#[derive(Debug, Subcommand)]
pub enum CloudCommand {
    /// Statistical Outlier Removal (PCL or Open3D rules) or TSPFA stage 1 (SOR per density part).
    ///
    /// Example: lidarstereo cloud filter --in scan.pcd --out clean.pcd --method sor --k 50 --std-mul 0.5
    Filter(cloud_filter::FilterArgs),
}

/// `lidarstereo mask …`
#[derive(Debug, Subcommand)]
pub enum MaskCommand {
    /// Sky mask by local Otsu (scikit-image's rank.otsu) and morphological clean-up.
    ///
    /// Example: lidarstereo mask sky --image left.png --out sky.png --thresholds-out t.png
    Sky(mask_sky::SkyArgs),
}

/// `lidarstereo eval …`
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// EPE, bad-0.5/1/2/3/4, D1 and density of disparity maps (KITTI devkit rules).
    ///
    /// Example: lidarstereo eval stereo --pred results/ --gt training/disp_occ_0 --json
    Stereo(eval_stereo::EvalStereoArgs),
    /// mAP50-95, mAP50, mAP75 of boxes as pycocotools (or Ultralytics, VOC) computes them.
    ///
    /// Example: lidarstereo eval detect --pred runs/labels --gt labels/val --names kiwi,calyx
    Detect(eval_detect::EvalDetectArgs),
    /// MAE, RMSE and median error per axis (mm) of fruit positions, matched per frame.
    ///
    /// Example: lidarstereo eval locate --pred fruit.csv --gt truth.csv --max-match-mm 30
    Locate(eval_locate::EvalLocateArgs),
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
    /// Stereo calibration from checkerboard image pairs (paired by sorted name): both cameras,
    /// right_from_left, the rectification and a quality block (RMS, MATLAB mean, per-view RMS,
    /// outliers, standard deviations, epipolar error). Exit 1, writing nothing, when the stereo
    /// RMS exceeds --max-rms-px (default 1 px; --no-gate writes anyway). The board file needs
    /// only the pattern (no backing size).
    ///
    /// Example: lidarstereo calib stereo --board calib/boards/checker-9x6-25mm.json --left 'cal/*/left.png' --right 'cal/*/right.png' --out rig.json
    Stereo(calib_stereo::StereoArgs),
    /// Projection difference of two calibrations' camera over the image, as mrcal computes it
    /// (rotation between the models fitted near the centre): median and worst px, heat map.
    ///
    /// Example: lidarstereo calib compare rig.json zed.yaml --heatmap diff.png
    Compare(calib_compare::CompareArgs),
    /// LiDAR–camera extrinsic from board captures: board found automatically in each cloud,
    /// robust joint fit, covariance, cross-validation. Exit 1 when --max-rms-mm fails, 2 on
    /// bad input (too few or near-parallel poses).
    ///
    /// Example: lidarstereo calib lidar --rig rig.json --board calib/boards/checker-8x5-80mm.json --captures synth/captures --out rig-lidar.json
    Lidar(calib_lidar::CalibLidarArgs),
}

/// Runs the command line and returns the process exit code (0 ok, 1 quality gate, 2 error).
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n.get())
            .build_global()
    {
        output::error(&anyhow::anyhow!("--threads {n}: {e}"));
        return ExitCode::from(2);
    }
    lidarstereo::io::set_png_compression(cli.png_compression.into());
    let result = match &cli.command {
        Command::Inspect(args) => inspect::run(args),
        Command::Calib(CalibCommand::Convert(args)) => calib_convert::run(args),
        Command::Synth(cmd) => synth::run(cmd),
        Command::Eval(EvalCommand::Stereo(args)) => eval_stereo::run(args),
        Command::Eval(EvalCommand::Detect(args)) => eval_detect::run(args),
        Command::Eval(EvalCommand::Locate(args)) => eval_locate::run(args),
        Command::Cloud(CloudCommand::Filter(args)) => cloud_filter::run(args),
        Command::Mask(MaskCommand::Sky(args)) => mask_sky::run(args),
        Command::Project(ProjectCommand::Disparity(args)) => project_disparity::run(args),
        Command::Dataset(cmd) => dataset::run(cmd),
        Command::Calib(CalibCommand::Detect(args)) => calib_detect::run(args),
        Command::Capture(CaptureCommand::Extract(args)) => capture_extract::run(args),
        Command::Calib(CalibCommand::Stereo(args)) => calib_stereo::run(args),
        Command::Calib(CalibCommand::Compare(args)) => calib_compare::run(args),
        Command::Calib(CalibCommand::Lidar(args)) => calib_lidar::run(args),
        Command::Stereo(StereoCommand::Match(args)) => stereo_match::run(args),
        Command::Detect(DetectCommand::Fruit(args)) => detect_fruit::run(args),
        Command::Locate(args) => locate::run(args),
        Command::Run(args) => run::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            output::error(&err);
            ExitCode::from(2)
        }
    }
}
