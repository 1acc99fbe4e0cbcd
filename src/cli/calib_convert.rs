//! `lidarstereo calib convert IN --out OUT [--to FORMAT]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use super::args::CalibInputArgs;
use super::output;
use lidarstereo::io::{self, CalibFormat, Provenance};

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
    /// How to read the input.
    #[command(flatten)]
    pub input_options: CalibInputArgs,
    /// Recompute the stereo rectification with this alpha (0: only valid pixels, 1: all source
    /// pixels; fisheye: balance). Without it a missing rectification is computed with alpha 0.
    #[arg(long)]
    pub alpha: Option<f64>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::WriteFlags,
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

/// Runs `calib convert`.
pub fn run(args: &ConvertArgs) -> anyhow::Result<ExitCode> {
    let format = output_format(args.to, &args.out)?;
    let options = args.input_options.read_options();
    let (mut rig, from) = io::read_calibration(&args.input, &options).context("calib convert")?;
    if !rig.images_rectified && (args.alpha.is_some() || rig.rectification.is_none()) {
        let alpha = args.alpha.unwrap_or(0.0);
        if let Some(rect) = rig.derive_rectification(alpha).with_context(|| {
            format!(
                "stereo rectification with alpha {alpha}: {}",
                args.input.display()
            )
        })? {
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
    super::flags::refuse_existing(targets.iter().map(PathBuf::as_path), args.output.force)?;
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(options.lidar_file.as_deref());
    inputs.extend(options.second_file.as_deref());
    let provenance = Provenance::for_run(super::flags::command_line(), &inputs)?;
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
