//! `lidarstereo mask sky --image IMG --out MASK.png [--radius-px R] [--thresholds-out IMG]`:
//! TSPFA stage 2's sky mask of a (left) image.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::output;
use lidarstereo::image::{AnyImage, LumaWeights, SkyMaskParams, gray8, sky_mask};
use lidarstereo::io;

/// Arguments of `mask sky`.
#[derive(Debug, Args)]
pub struct SkyArgs {
    /// The image (PNG or JPEG; colour is turned to gray with scikit-image's luma weights).
    #[arg(long, value_name = "IMG")]
    pub image: PathBuf,
    /// The mask to write: 8-bit PNG, 255 on sky, 0 elsewhere.
    #[arg(long, value_name = "MASK.png")]
    pub out: PathBuf,
    /// Radius of the local Otsu disk, pixels.
    #[arg(long, default_value_t = SkyMaskParams::default().radius_px)]
    pub radius_px: u32,
    /// Write the per-pixel local Otsu thresholds here (8-bit PNG; scikit-image's
    /// `rank.otsu(gray, disk(R))` values).
    #[arg(long, value_name = "IMG")]
    pub thresholds_out: Option<PathBuf>,
    /// Windows whose Otsu classes' means differ by less than this many gray levels use the
    /// image's global Otsu threshold (0: pure local Otsu).
    #[arg(long, default_value_t = SkyMaskParams::default().min_class_gap)]
    pub min_class_gap: u8,
    /// Opening radius of the sky, pixels (0: none).
    #[arg(long, default_value_t = SkyMaskParams::default().open_radius_px)]
    pub open_radius_px: u8,
    /// Closing radius of the sky, pixels (0: none; a closing erases wires seen against the sky).
    #[arg(long, default_value_t = SkyMaskParams::default().close_radius_px)]
    pub close_radius_px: u8,
    /// Sky components smaller than this become canopy, pixels.
    #[arg(long, default_value_t = SkyMaskParams::default().min_sky_component_px)]
    pub min_sky_component_px: u32,
    /// Canopy components smaller than this become sky, pixels (0: none).
    #[arg(long, default_value_t = SkyMaskParams::default().min_canopy_component_px)]
    pub min_canopy_component_px: u32,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The report of `mask sky --json` (schema `lidarstereo/mask-sky/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct MaskSkyReport {
    /// Always `lidarstereo/mask-sky/v1`.
    pub schema: &'static str,
    /// The input image.
    pub image: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The settings used.
    pub settings: SkyMaskParams,
    /// The luma weights used for colour input.
    pub luma: LumaWeights,
    /// Sky pixels before the clean-up.
    pub raw_sky_px: u64,
    /// Sky pixels in the mask.
    pub sky_px: u64,
    /// Fraction of the image that is sky.
    pub sky_fraction: f64,
}

/// Runs `mask sky`.
pub fn run(args: &SkyArgs) -> anyhow::Result<ExitCode> {
    let targets = std::iter::once(&args.out).chain(args.thresholds_out.as_ref());
    super::flags::refuse_existing(targets.clone().map(PathBuf::as_path), args.output.force)?;
    let image = io::read_image(&args.image).context("mask sky")?;
    let luma = LumaWeights::default();
    let gray = gray8(&image, &luma);
    let settings = SkyMaskParams {
        radius_px: args.radius_px,
        min_class_gap: args.min_class_gap,
        open_radius_px: args.open_radius_px,
        close_radius_px: args.close_radius_px,
        min_sky_component_px: args.min_sky_component_px,
        min_canopy_component_px: args.min_canopy_component_px,
    };
    let mask = sky_mask(&gray, &settings);
    let png = mask.sky.map(|s| if s { 255u8 } else { 0 });
    // The two PNG encodings are independent and each a few percent of the command: they run
    // side by side (each file's bytes are those of a lone write).
    let (written, thresholds_written) = rayon::join(
        || io::write_image(&args.out, &AnyImage::Gray8(png)),
        || {
            args.thresholds_out.as_ref().map_or(Ok(()), |t| {
                io::write_image(t, &AnyImage::Gray8(mask.thresholds.clone()))
            })
        },
    );
    written.context("mask sky")?;
    thresholds_written.context("mask sky")?;
    let total = u64::from(gray.width()) * u64::from(gray.height());
    #[allow(clippy::cast_precision_loss)]
    let report = MaskSkyReport {
        schema: "lidarstereo/mask-sky/v1",
        image: args.image.display().to_string(),
        width: gray.width(),
        height: gray.height(),
        settings,
        luma,
        raw_sky_px: mask.raw_sky_px,
        sky_px: mask.sky_px,
        sky_fraction: mask.sky_px as f64 / total.max(1) as f64,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        output::line(&format!(
            "{}: {}x{}  sky {} px ({:.2} %), {} before clean-up  radius {} px",
            report.image,
            report.width,
            report.height,
            report.sky_px,
            report.sky_fraction * 100.0,
            report.raw_sky_px,
            settings.radius_px
        ));
    }
    Ok(ExitCode::SUCCESS)
}
