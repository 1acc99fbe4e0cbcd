//! `lidarstereo calib convert IN --out OUT [--to FORMAT]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use super::args::ImageSize;
use super::output;
use crate::io::LengthUnit;
use crate::io::calib_file::CalibReadOptions;
use crate::io::{self, CalibFormat, Provenance};

/// Output formats of `calib convert`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ToFormat {
    /// rig.json (schema lidarstereo/rig/v1).
    Rig,
    /// KITTI object-benchmark calib.txt (P0..P3, R0_rect, Tr_velo_to_cam).
    Kitti,
    /// OpenCV FileStorage YAML with the stereo sample's keys (M1 D1 M2 D2 R T R1 R2 P1 P2 Q).
    Opencv,
    /// ROS camera_info YAML: one file, or left.yaml + right.yaml in the --out directory for a
    /// stereo rig.
    Ros,
}

impl From<ToFormat> for CalibFormat {
    fn from(t: ToFormat) -> Self {
        match t {
            ToFormat::Rig => CalibFormat::Rig,
            ToFormat::Kitti => CalibFormat::KittiObject,
            ToFormat::Opencv => CalibFormat::Opencv,
            ToFormat::Ros => CalibFormat::Ros,
        }
    }
}

/// Units of OpenCV translations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LengthUnitArg {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
}

/// Arguments of `calib convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input calibration file (format recognised from its content).
    pub input: PathBuf,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
    /// Output format (default: from the extension of --out: .json rig, .yaml/.yml OpenCV,
    /// .txt KITTI).
    #[arg(long, value_enum)]
    pub to: Option<ToFormat>,
    /// Image size for inputs that carry none (KITTI object calib; default 1242x375).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<ImageSize>,
    /// KITTI raw: the LiDAR extrinsics file (default: calib_velo_to_cam.txt beside the input).
    #[arg(long, value_name = "FILE")]
    pub lidar: Option<PathBuf>,
    /// ROS input: the right camera's camera_info (the positional input is the left one).
    #[arg(long, value_name = "FILE", conflicts_with = "extrinsics")]
    pub right: Option<PathBuf>,
    /// OpenCV input: the extrinsics.yml of OpenCV's stereo_calib sample (the positional input is
    /// its intrinsics.yml).
    #[arg(long, value_name = "FILE")]
    pub extrinsics: Option<PathBuf>,
    /// OpenCV input: the unit of T, P1/P2 and Q (that of the square size used in calibration).
    #[arg(long, value_enum, default_value = "m")]
    pub length_unit: LengthUnitArg,
    /// Recompute the stereo rectification with this alpha (0: only valid pixels, 1: all source
    /// pixels; fisheye: balance). Without it a missing rectification is computed with alpha 0.
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    pub force: bool,
}

/// The output format from `--to`, else from the extension.
fn output_format(to: Option<ToFormat>, out: &Path) -> anyhow::Result<CalibFormat> {
    if let Some(t) = to {
        return Ok(t.into());
    }
    match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("json") => Ok(CalibFormat::Rig),
        Some("txt") => Ok(CalibFormat::KittiObject),
        Some("yaml" | "yml" | "xml") => Ok(CalibFormat::Opencv),
        _ => bail!(
            "cannot tell the output format from the name {}; give --to",
            out.display()
        ),
    }
}

/// The reader options from the flags.
fn read_options(args: &ConvertArgs) -> CalibReadOptions {
    CalibReadOptions {
        image_size_px: args.image_size.map(|s| (s.width, s.height)),
        lidar_file: args.lidar.clone(),
        second_file: args.right.clone().or_else(|| args.extrinsics.clone()),
        opencv_length_unit: match args.length_unit {
            LengthUnitArg::M => LengthUnit::Metres,
            LengthUnitArg::Mm => LengthUnit::Millimetres,
        },
    }
}

/// Runs `calib convert`.
pub fn run(args: &ConvertArgs) -> anyhow::Result<ExitCode> {
    let format = output_format(args.to, &args.out)?;
    let options = read_options(args);
    let (mut rig, from) = io::read_calibration(&args.input, &options).context("calib convert")?;
    if !rig.images_rectified && (args.alpha.is_some() || rig.rectification.is_none()) {
        let alpha = args.alpha.unwrap_or(0.0);
        if let Some(rect) = rig
            .derive_rectification(alpha)
            .context("stereo rectification")?
        {
            rig.rectification = Some(rect);
            output::line(&format!("Rectification computed with alpha {alpha}"));
        }
    }
    // A stereo rig in ROS format is left.yaml + right.yaml in the --out directory.
    let targets = if format == CalibFormat::Ros && rig.right.is_some() {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot create {}", args.out.display()))?;
        vec![args.out.join("left.yaml"), args.out.join("right.yaml")]
    } else {
        vec![args.out.clone()]
    };
    if let Some(existing) = targets.iter().find(|t| t.exists()).filter(|_| !args.force) {
        bail!(
            "{} exists; give --force to overwrite it",
            existing.display()
        );
    }
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(options.lidar_file.as_deref());
    inputs.extend(options.second_file.as_deref());
    let provenance = Provenance::for_run(std::env::args().collect(), &inputs)?;
    io::write_calibration(&args.out, &rig, format, provenance)?;
    output::line(&format!(
        "Wrote {} ({} from {})",
        args.out.display(),
        format.name(),
        from.name()
    ));
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension() {
        assert_eq!(
            output_format(None, Path::new("a/b.JSON")).unwrap(),
            CalibFormat::Rig
        );
        assert_eq!(
            output_format(None, Path::new("s.yml")).unwrap(),
            CalibFormat::Opencv
        );
        assert_eq!(
            output_format(None, Path::new("calib.txt")).unwrap(),
            CalibFormat::KittiObject
        );
        assert_eq!(
            output_format(Some(ToFormat::Rig), Path::new("x.txt")).unwrap(),
            CalibFormat::Rig
        );
        assert!(output_format(None, Path::new("x")).is_err());
    }
}
