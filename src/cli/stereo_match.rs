//! `lidarstereo stereo match --left IMG --right IMG --out DISP`: the reference matcher (census
//! and semi-global matching) on one rectified pair, a raw pair rectified through `--rig`, or
//! every pair of two folders.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::output;
use lidarstereo::image::{AnyImage, ImageBuf, LumaWeights, gray8};
use lidarstereo::io::{self, KittiOverflow};
use lidarstereo::project::{PairRectifier, RectifiedGeometry};
use lidarstereo::stereo::{MatchCounts, SgmConfig, match_stereo};

/// Disparity file kind of the outputs in folder mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum DispExt {
    /// PFM, +inf invalid.
    #[default]
    Pfm,
    /// KITTI 16-bit PNG, 0 invalid.
    Png,
}

/// Arguments of `stereo match`.
#[derive(Debug, Args)]
pub struct MatchArgs {
    /// The left image, or a folder of them (pairs are taken in name order).
    #[arg(long, value_name = "IMG|DIR")]
    pub left: PathBuf,
    /// The right image, or a folder with as many images as --left's.
    #[arg(long, value_name = "IMG|DIR")]
    pub right: PathBuf,
    /// The left view's disparity: `.pfm` (+inf invalid) or `.png` (KITTI 16-bit, 0 invalid);
    /// a folder in folder mode (one `<left name>.pfm` or `.png` per pair, see --ext).
    #[arg(long, value_name = "DISP|DIR")]
    pub out: PathBuf,
    /// A rig (rig.json): the pair is raw and is rectified through it first (the rectified
    /// left frame `dataset build` uses); without it the pair is taken as rectified.
    #[arg(long, value_name = "RIG")]
    pub rig: Option<PathBuf>,
    /// Smallest disparity searched, pixels [default: 0].
    #[arg(long, value_name = "N")]
    pub min_disp_px: Option<u32>,
    /// One past the largest disparity searched, pixels (at most the width) [default: 128].
    #[arg(long, value_name = "N")]
    pub max_disp_px: Option<u32>,
    /// Also write the right view's disparity (from the same aggregated costs); one pair only.
    #[arg(long, value_name = "DISP")]
    pub out_right: Option<PathBuf>,
    /// Also write the left view's confidence as an 8-bit PNG (0: no disparity); one pair only.
    #[arg(long, value_name = "PNG")]
    pub confidence: Option<PathBuf>,
    /// Matcher settings as TOML (the keys of the `config` block of --json: `p1 = 10`,
    /// `paths = "four"`, `subpixel = "parabola"`, …); keys left out keep their defaults and
    /// the flags win over the file.
    #[arg(long, value_name = "TOML")]
    pub config: Option<PathBuf>,
    /// Fill pixels without a disparity from their row's background side instead of leaving
    /// them invalid.
    #[arg(long)]
    pub fill: bool,
    /// Output kind in folder mode.
    #[arg(long, value_enum, default_value = "pfm")]
    pub ext: DispExt,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// One matched pair in the report.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct MatchedPair {
    /// The left image.
    pub left: String,
    /// The right image.
    pub right: String,
    /// The disparity written.
    pub out: String,
    /// Rectified width, pixels.
    pub width: u32,
    /// Rectified height, pixels.
    pub height: u32,
    /// Pixel counts per stage.
    pub counts: MatchCounts,
}

/// The report of `stereo match --json` (schema `lidarstereo/stereo-match/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct StereoMatchReport {
    /// Always `lidarstereo/stereo-match/v1`.
    pub schema: &'static str,
    /// The rig the pairs were rectified through, if any.
    pub rig: Option<String>,
    /// The settings.
    pub config: SgmConfig,
    /// The pairs, in order.
    pub pairs: Vec<MatchedPair>,
}

/// The pairs to match: (left, right, out).
fn pairs(args: &MatchArgs) -> anyhow::Result<Vec<(PathBuf, PathBuf, PathBuf)>> {
    if !args.left.is_dir() {
        if args.right.is_dir() {
            bail!(
                "--left {} is a file but --right {} is a folder",
                args.left.display(),
                args.right.display()
            );
        }
        io::DisparityFormat::from_path(&args.out)?;
        return Ok(vec![(
            args.left.clone(),
            args.right.clone(),
            args.out.clone(),
        )]);
    }
    if args.out_right.is_some() || args.confidence.is_some() {
        bail!("--out-right and --confidence take one pair, not folders");
    }
    let exts = ["png", "jpg", "jpeg"];
    let lefts = io::list_files(&args.left, &exts)?;
    let rights = io::list_files(&args.right, &exts)?;
    if lefts.is_empty() {
        bail!("{}: no .png or .jpg images", args.left.display());
    }
    if lefts.len() != rights.len() {
        bail!(
            "{} holds {} images but {} holds {}",
            args.left.display(),
            lefts.len(),
            args.right.display(),
            rights.len()
        );
    }
    let ext = match args.ext {
        DispExt::Pfm => "pfm",
        DispExt::Png => "png",
    };
    Ok(lefts
        .into_iter()
        .zip(rights)
        .map(|(l, r)| {
            let stem = l
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let out = args.out.join(format!("{stem}.{ext}"));
            (l, r, out)
        })
        .collect())
}

/// The rectifier of `--rig`.
fn rectifier(rig_path: &Path) -> anyhow::Result<PairRectifier> {
    let rig = io::read_rig(rig_path)?;
    let ctx = || rig_path.display().to_string();
    let rect = RectifiedGeometry::rectification_of(&rig).with_context(ctx)?;
    PairRectifier::new(&rig, &rect).with_context(ctx)
}

fn gray_pair(
    left: &Path,
    right: &Path,
    rectifier: Option<&PairRectifier>,
) -> anyhow::Result<(ImageBuf<u8>, ImageBuf<u8>)> {
    let (l, r) = rayon::join(|| io::read_image(left), || io::read_image(right));
    let (mut l, mut r): (AnyImage, AnyImage) = (l?, r?);
    if let Some(rect) = rectifier {
        (l, r) = rect
            .rectify_pair(&l, &r)
            .with_context(|| format!("rectifying {} and {}", left.display(), right.display()))?;
    }
    let luma = LumaWeights::default();
    Ok((gray8(&l, &luma), gray8(&r, &luma)))
}

fn write(path: &Path, disparity: &ImageBuf<f32>) -> anyhow::Result<()> {
    let dropped = io::write_disparity(path, disparity, KittiOverflow::Drop)?;
    if dropped > 0 {
        output::warn(&format!(
            "{}: {dropped} pixels at 256 px or more were written as invalid (KITTI PNG limit; use .pfm)",
            path.display()
        ));
    }
    Ok(())
}

/// Runs `stereo match`.
pub fn run(args: &MatchArgs) -> anyhow::Result<ExitCode> {
    let mut config: SgmConfig = match &args.config {
        Some(path) => super::args::read_toml(path)?,
        None => SgmConfig::default(),
    };
    set! {
        config.min_disp_px => args.min_disp_px,
        config.max_disp_px => args.max_disp_px,
    }
    config.fill |= args.fill;
    config.validate(u32::MAX)?;
    let pairs = pairs(args)?;
    let folder = args.left.is_dir();
    let extra = args.out_right.iter().chain(args.confidence.iter());
    if folder {
        super::flags::refuse_existing(pairs.iter().map(|p| p.2.as_path()), args.output.force)?;
        std::fs::create_dir_all(&args.out).map_err(|e| io::IoError::os("create", &args.out, e))?;
    } else {
        let outs = std::iter::once(&args.out).chain(extra);
        super::flags::refuse_existing(outs.map(PathBuf::as_path), args.output.force)?;
        if let Some(p) = &args.out_right {
            io::DisparityFormat::from_path(p)?;
        }
    }
    let rect = args.rig.as_deref().map(rectifier).transpose()?;
    let bar = super::flags::progress_bar(
        "{prefix} [{bar:30}] {pos}/{len} pairs {elapsed}",
        args.output.quiet || !folder,
    );
    bar.set_prefix("stereo match");
    bar.set_length(pairs.len() as u64);
    let mut matched = Vec::with_capacity(pairs.len());
    for (left, right, out) in &pairs {
        let (l, r) = gray_pair(left, right, rect.as_ref())?;
        let m = match_stereo(&l, &r, &config)
            .with_context(|| format!("matching {} with {}", left.display(), right.display()))?;
        write(out, &m.disparity_px)?;
        if let Some(p) = &args.out_right {
            write(p, &m.right_disparity_px)?;
        }
        if let Some(p) = &args.confidence {
            io::write_image(p, &AnyImage::Gray8(m.confidence.clone()))?;
        }
        matched.push(MatchedPair {
            left: left.display().to_string(),
            right: right.display().to_string(),
            out: out.display().to_string(),
            width: l.width(),
            height: l.height(),
            counts: m.counts,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let report = StereoMatchReport {
        schema: "lidarstereo/stereo-match/v1",
        rig: args.rig.as_ref().map(|p| p.display().to_string()),
        config,
        pairs: matched,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        for p in &report.pairs {
            let c = &p.counts;
            #[allow(clippy::cast_precision_loss)]
            let pct = |n: u64| 100.0 * n as f64 / c.pixels.max(1) as f64;
            output::line(&format!(
                "{} -> {}: {}x{}, {:.1} % valid ({:.1} % left-right, {:.1} % ambiguous, {:.1} % speckle, {:.1} % border)",
                p.left,
                p.out,
                p.width,
                p.height,
                pct(c.valid_px),
                pct(c.left_right_px),
                pct(c.ambiguous_px),
                pct(c.speckle_px),
                pct(c.border_px)
            ));
        }
    }
    Ok(ExitCode::SUCCESS)
}
