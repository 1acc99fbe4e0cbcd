//! `lidarstereo project disparity --rig RIG --cloud CLOUD --out DISP [--image LEFT]`: a LiDAR
//! cloud as disparity in the rig's rectified left frame (`.png` KITTI 16-bit or `.pfm`), with
//! TSPFA stage 2 (the sky mask of the left image) when `--image` is given.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::output;
use lidarstereo::image::{LumaWeights, SkyMaskParams, gray8, sky_mask};
use lidarstereo::io::{self, KittiOverflow};
use lidarstereo::project::{
    DensifyConfig, DensifyReport, PairRectifier, ProjectionConfig, ProjectionReport,
    RectifiedGeometry, apply_sky_mask, densify, project_disparity,
};

/// Arguments of `project disparity`.
#[derive(Debug, Args)]
pub struct ProjectArgs {
    /// The rig (rig.json) with `left_from_lidar` and a right camera or rectification block.
    #[arg(long, value_name = "RIG")]
    pub rig: PathBuf,
    /// The cloud in the LiDAR frame (.pcd .ply .bin).
    #[arg(long, value_name = "CLOUD")]
    pub cloud: PathBuf,
    /// The disparity to write: `.png` (KITTI 16-bit) or `.pfm` (+inf invalid).
    #[arg(long, value_name = "DISP")]
    pub out: PathBuf,
    /// Also write the non-occluded disparity (visible in the right image) here.
    #[arg(long, value_name = "DISP")]
    pub out_noc: Option<PathBuf>,
    /// The left image (raw unless the rig says its images are rectified): disparity on its
    /// sky mask is deleted (TSPFA stage 2).
    #[arg(long, value_name = "LEFT")]
    pub image: Option<PathBuf>,
    /// Projection settings as TOML: the keys of the `projection` block that `dataset build`
    /// records in its manifest (`edge_radius_mrad = 6`, `smooth_radius_spacings = 2`, …);
    /// keys left out keep their defaults, and the flags below win over the file.
    #[arg(long, value_name = "TOML")]
    pub config: Option<PathBuf>,
    /// Occlusion test margin, a fraction of the depth [default: 0.05].
    #[arg(long)]
    pub occlusion_margin: Option<f64>,
    /// Surface averaging half-size, pixels (0: each pixel's own points only) [default: 2].
    #[arg(long)]
    pub smooth_radius_px: Option<u32>,
    /// Averaging half-size in local point spacings where points are sparser (0: off)
    /// [default: 0].
    #[arg(long)]
    pub smooth_radius_spacings: Option<f64>,
    /// Points a kept pixel needs in its averaging window (1: no such check) [default: 2].
    #[arg(long)]
    pub min_support_points: Option<u32>,
    /// Foreground-edge test half-size, pixels (0: off) [default: 0].
    #[arg(long)]
    pub edge_radius_px: Option<u32>,
    /// Foreground-edge test half-size as an angle, milliradians (round(fx·angle) px; 0: use
    /// --edge-radius-px) [default: 0; `dataset build`'s recommended preset uses 6].
    #[arg(long)]
    pub edge_radius_mrad: Option<f64>,
    /// Fill between the kept pixels inside Delaunay triangles that are one surface (short
    /// edges, agreeing depths, no grazing normal, no dropped LiDAR hit inside) with the default
    /// densification settings.
    #[arg(long)]
    pub densify: bool,
    /// With --densify: write the mask of filled pixels (8-bit PNG, 255: filled) here.
    #[arg(long, value_name = "PNG", requires = "densify")]
    pub out_fill: Option<PathBuf>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The report of `project disparity --json` (schema `lidarstereo/project-disparity/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct ProjectDisparityReport {
    /// Always `lidarstereo/project-disparity/v1`.
    pub schema: &'static str,
    /// The cloud.
    pub cloud: String,
    /// The left image, when the sky mask was applied.
    pub image: Option<String>,
    /// The disparity written.
    pub out: String,
    /// Rectified width, pixels.
    pub width: u32,
    /// Rectified height, pixels.
    pub height: u32,
    /// The settings.
    pub config: ProjectionConfig,
    /// The counts of every stage.
    pub report: ProjectionReport,
    /// What the densification did (absent without --densify).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub densify: Option<DensifyReport>,
}

/// Runs `project disparity`.
pub fn run(args: &ProjectArgs) -> anyhow::Result<ExitCode> {
    let targets = std::iter::once(&args.out)
        .chain(args.out_noc.as_ref())
        .chain(args.out_fill.as_ref());
    super::flags::refuse_existing(targets.clone().map(PathBuf::as_path), args.output.force)?;
    for t in std::iter::once(&args.out).chain(args.out_noc.as_ref()) {
        io::DisparityFormat::from_path(t)?;
    }
    let rig = io::read_rig(&args.rig)?;
    let rect = RectifiedGeometry::rectification_of(&rig)
        .with_context(|| args.rig.display().to_string())?;
    let geometry =
        RectifiedGeometry::new(&rig, &rect).with_context(|| args.rig.display().to_string())?;
    let (cloud, _) = io::read_cloud(&args.cloud)?;
    let mut config: ProjectionConfig = match &args.config {
        Some(path) => super::args::read_toml(path)?,
        None => ProjectionConfig::default(),
    };
    set! {
        config.occlusion_margin => args.occlusion_margin,
        config.smooth_radius_spacings => args.smooth_radius_spacings,
        config.smooth_radius_px => args.smooth_radius_px,
        config.min_support_points => args.min_support_points,
    }
    config.set_edge_radius(args.edge_radius_px, args.edge_radius_mrad);
    let mut disparity = project_disparity(cloud.xyz_m(), &geometry, &config)?;
    if let Some(path) = &args.image {
        let image = io::read_image(path)?;
        let rectified = PairRectifier::new(&rig, &rect)?
            .rectify(&image, lidarstereo::camera::Side::Left)
            .with_context(|| path.display().to_string())?;
        let mask = sky_mask(
            &gray8(&rectified, &LumaWeights::default()),
            &SkyMaskParams::default(),
        );
        apply_sky_mask(&mut disparity, &mask.sky)?;
    }
    let filled = if args.densify {
        Some(densify(
            &mut disparity,
            &geometry,
            &DensifyConfig::default(),
            None,
            None,
        )?)
    } else {
        None
    };
    if let (Some(path), Some((mask, _))) = (&args.out_fill, &filled) {
        let gray = mask.map(|m| if m { 255u8 } else { 0 });
        io::write_image(path, &lidarstereo::image::AnyImage::Gray8(gray))?;
    }
    io::write_disparity(&args.out, &disparity.disparity_px, KittiOverflow::Refuse)?;
    if let Some(noc) = &args.out_noc {
        io::write_disparity(noc, &disparity.disparity_noc_px, KittiOverflow::Refuse)?;
    }
    let report = ProjectDisparityReport {
        schema: "lidarstereo/project-disparity/v1",
        cloud: args.cloud.display().to_string(),
        image: args.image.as_ref().map(|p| p.display().to_string()),
        out: args.out.display().to_string(),
        width: geometry.width,
        height: geometry.height,
        config,
        report: disparity.report,
        densify: filled.map(|(_, r)| r),
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        let r = &report.report;
        output::line(&format!(
            "{} -> {}: {} points in image, {} px hit, {} occluded, {} over {} px, {} sky, {} valid ({} non-occluded)",
            report.cloud,
            report.out,
            r.points_in_image,
            r.pixels_hit,
            r.occluded_px,
            r.disparity_too_large_px,
            config.max_disparity_px,
            r.sky_px,
            r.valid_px,
            r.noc_px
        ));
    }
    Ok(ExitCode::SUCCESS)
}
