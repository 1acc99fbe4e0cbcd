//! Flag value types shared by several subcommands.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use clap::{Args, ValueEnum};

use lidarstereo::camera::{MAX_MAP_PIXELS, map_size_fits};
use lidarstereo::io::CalibReadOptions;
use lidarstereo::io::LengthUnit;

/// An image size given as `WIDTHxHEIGHT` in pixels (`1242x375`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl FromStr for ImageSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("expected WIDTHxHEIGHT, got \"{s}\""))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| n > 0 && n <= 1 << 16)
        };
        match (parse(w), parse(h)) {
            // The bound every image or map of the tool is allocated under.
            (Some(width), Some(height)) if map_size_fits(width, height) => {
                Ok(Self { width, height })
            }
            (Some(_), Some(_)) => Err(format!(
                "{s} is over {MAX_MAP_PIXELS} pixels, the largest image this tool allocates"
            )),
            _ => Err(format!(
                "expected WIDTHxHEIGHT with sides in 1..=65536, got \"{s}\""
            )),
        }
    }
}

/// `--png-compression`: written PNG files' deflate effort.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum PngCompressionArg {
    /// Fast deflate (fdeflate): several times faster to write, files about 1.2× larger.
    #[default]
    Fast,
    /// zlib level 6.
    Default,
    /// Smallest files, slowest.
    Best,
}

impl From<PngCompressionArg> for lidarstereo::io::PngCompression {
    fn from(a: PngCompressionArg) -> Self {
        match a {
            PngCompressionArg::Fast => Self::Fast,
            PngCompressionArg::Default => Self::Default,
            PngCompressionArg::Best => Self::Best,
        }
    }
}

/// Units of OpenCV translations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum LengthUnitArg {
    /// Metres.
    #[default]
    M,
    /// Millimetres.
    Mm,
}

/// What reading a calibration file may need beyond the file (shared by `inspect` and
/// `calib convert`).
#[derive(Clone, Debug, Default, Args)]
pub struct CalibInputArgs {
    /// Image size for calibrations that carry none (KITTI object calib, default 1242x375;
    /// OpenCV's stereo_calib files).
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
}

impl CalibInputArgs {
    /// The reader options these flags ask for.
    #[must_use]
    pub fn read_options(&self) -> CalibReadOptions {
        CalibReadOptions {
            image_size_px: self.image_size.map(|s| (s.width, s.height)),
            lidar_file: self.lidar.clone(),
            second_file: self.right.clone().or_else(|| self.extrinsics.clone()),
            opencv_length_unit: match self.length_unit {
                LengthUnitArg::M => LengthUnit::Metres,
                LengthUnitArg::Mm => LengthUnit::Millimetres,
            },
        }
    }
}

/// Reads a `--config` settings file (TOML) into `T`; the error names the file and the bad key.
///
/// # Errors
/// When the file cannot be read or does not parse as `T`.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path)
        .map_err(|e| lidarstereo::io::IoError::os("read", path, e))
        .context("config")?;
    toml::from_str(&text).with_context(|| format!("config {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_sizes() {
        assert_eq!(
            "1242x375".parse::<ImageSize>(),
            Ok(ImageSize {
                width: 1242,
                height: 375
            })
        );
        assert!("1242".parse::<ImageSize>().is_err());
        assert!("0x5".parse::<ImageSize>().is_err());
        assert!("100000x5".parse::<ImageSize>().is_err());
    }
}
