//! `lidarstereo calib convert IN --out OUT [--to FORMAT]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use super::args::ImageSize;
use super::output;
use crate::io::calib_file::CalibReadOptions;
use crate::io::{self, CalibFormat, Provenance};

/// Output formats of `calib convert`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ToFormat {
    /// rig.json (schema lidarstereo/rig/v1).
    Rig,
    /// KITTI object-benchmark calib.txt (P0..P3, R0_rect, Tr_velo_to_cam); needs a rectification.
    Kitti,
}

impl From<ToFormat> for CalibFormat {
    fn from(t: ToFormat) -> Self {
        match t {
            ToFormat::Rig => CalibFormat::Rig,
            ToFormat::Kitti => CalibFormat::KittiObject,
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
    /// Output format (default: from the extension of --out: .json rig, .txt KITTI).
    #[arg(long, value_enum)]
    pub to: Option<ToFormat>,
    /// Image size for inputs that carry none (KITTI object calib; default 1242x375).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<ImageSize>,
    /// KITTI raw: the LiDAR extrinsics file (default: calib_velo_to_cam.txt beside the input).
    #[arg(long, value_name = "FILE")]
    pub lidar: Option<PathBuf>,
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
    }
}

/// Runs `calib convert`.
pub fn run(args: &ConvertArgs) -> anyhow::Result<ExitCode> {
    let format = output_format(args.to, &args.out)?;
    if args.out.exists() && !args.force {
        bail!(
            "{} exists; give --force to overwrite it",
            args.out.display()
        );
    }
    let options = read_options(args);
    let (rig, from) = io::read_calibration(&args.input, &options).context("calib convert")?;
    let mut inputs = vec![args.input.as_path()];
    inputs.extend(options.lidar_file.as_deref());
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
