//! `lidarstereo detect fruit --image IMG|DIR --out LABELS.txt|DIR [--config TOML] [--json]`:
//! the classical kiwifruit + calyx detector, YOLO labels with confidences.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use rayon::prelude::*;
use serde::Serialize;

use super::output;
use lidarstereo::detect::{
    FruitBox, FruitClass, FruitConfig, TrackConfig, assign_track_ids, colour_input, detect_fruit,
    fruit_luma,
};
use lidarstereo::image::ImageBuf;
use lidarstereo::io::{self, YoloLabel};

/// Arguments of `detect fruit`.
#[derive(Debug, Args)]
pub struct DetectFruitArgs {
    /// An RGB image (PNG or JPEG), or a folder of them (taken in name order as a sequence:
    /// fruits get track ids).
    #[arg(long, value_name = "IMG|DIR")]
    pub image: PathBuf,
    /// The YOLO label file to write (`class cx cy w h conf`, 0 kiwi, 1 calyx), or with a folder
    /// of images the folder to write `<image stem>.txt` into.
    #[arg(long, value_name = "LABELS.txt|DIR")]
    pub out: PathBuf,
    /// Detector settings (TOML, keys as FruitConfig's fields; a `[track]` table for the
    /// tracker); missing keys keep the defaults.
    #[arg(long, value_name = "TOML")]
    pub config: Option<PathBuf>,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::OutputFlags,
}

/// The `--config` file: detector settings plus an optional `[track]` table.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(default)]
struct ConfigFile {
    #[serde(flatten)]
    detector: FruitConfig,
    track: TrackConfig,
}

/// One box of the `--json` report.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct FruitBoxReport {
    /// `kiwi` or `calyx`.
    pub class: FruitClass,
    /// Box `[x_left, y_top, width, height]`, px.
    pub box_px: [f64; 4],
    /// Confidence in [0, 1].
    pub score: f64,
    /// Kiwi: centre of the maximum inscribed circle; calyx: box centre, px.
    pub centre_px: [f64; 2],
    /// Kiwi: inscribed radius; calyx: half its mean side, px.
    pub radius_px: f64,
    /// Kiwi: picking rank (0 first).
    pub pick_rank: Option<usize>,
    /// Calyx: index of its kiwi in this image's list.
    pub fruit: Option<usize>,
    /// Track id over the folder's sequence (folder input only).
    pub track_id: Option<usize>,
}

/// One image of the `--json` report.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct ImageReport {
    /// The image.
    pub image: String,
    /// The label file written.
    pub labels: String,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Kiwi boxes.
    pub kiwis: usize,
    /// Calyx boxes.
    pub calyxes: usize,
    /// Every box, in the label file's order.
    pub boxes: Vec<FruitBoxReport>,
}

/// The report of `detect fruit --json` (schema `lidarstereo/detect-fruit/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct DetectFruitReport {
    /// Always `lidarstereo/detect-fruit/v1`.
    pub schema: &'static str,
    /// Tool version.
    pub tool_version: String,
    /// The detector settings used.
    pub settings: FruitConfig,
    /// The tracker settings used (folder input).
    pub track: Option<TrackConfig>,
    /// Per image, in name order.
    pub images: Vec<ImageReport>,
}

/// One image's detector luminance (for tracking), boxes, width and height.
type Detected = (ImageBuf<f32>, Vec<FruitBox>, u32, u32);

/// Runs `detect fruit`.
pub fn run(args: &DetectFruitArgs) -> anyhow::Result<ExitCode> {
    let file: ConfigFile = match &args.config {
        Some(path) => super::args::read_toml(path)?,
        None => ConfigFile::default(),
    };
    let cfg = file.detector;
    cfg.validate().context("detect fruit: --config")?;
    let sequence = args.image.is_dir();
    let images = if sequence {
        let list = io::list_files(&args.image, &["png", "jpg", "jpeg"])?;
        if list.is_empty() {
            bail!(
                "{}: no PNG or JPEG images in the folder",
                args.image.display()
            );
        }
        list
    } else {
        vec![args.image.clone()]
    };
    let outs: Vec<PathBuf> = if sequence {
        images
            .iter()
            .map(|p| {
                let stem = p.file_stem().unwrap_or_default();
                args.out.join(Path::new(stem).with_extension("txt"))
            })
            .collect()
    } else {
        vec![args.out.clone()]
    };
    super::flags::refuse_existing(outs.iter().map(PathBuf::as_path), args.output.force)?;
    // Every image is read and detected before anything is written.
    let results: Vec<anyhow::Result<Detected>> = images
        .par_iter()
        .map(|path| {
            let rgb = colour_input(io::read_image(path)?)
                .with_context(|| format!("detect fruit: {}", path.display()))?;
            let boxes = detect_fruit(&rgb, &cfg)
                .with_context(|| format!("detect fruit: {}", path.display()))?;
            let luma = if sequence {
                fruit_luma(&rgb, &cfg)
            } else {
                ImageBuf::filled(0, 0, 0.0)
            };
            Ok((luma, boxes, rgb.width(), rgb.height()))
        })
        .collect();
    let mut frames = Vec::with_capacity(results.len());
    let mut sizes = Vec::with_capacity(results.len());
    for r in results {
        let (luma, boxes, w, h) = r?;
        frames.push((luma, boxes));
        sizes.push((w, h));
    }
    if sequence {
        assign_track_ids(&mut frames, &file.track);
        std::fs::create_dir_all(&args.out).map_err(|e| io::IoError::os("create", &args.out, e))?;
    }
    let mut reports = Vec::with_capacity(frames.len());
    for (((_, boxes), &(w, h)), (image, out)) in
        frames.iter().zip(&sizes).zip(images.iter().zip(&outs))
    {
        let labels: Vec<YoloLabel> = boxes
            .iter()
            .map(|b| YoloLabel::from_fruit_box(b, w, h))
            .collect();
        io::write_yolo_labels(out, &labels)?;
        reports.push(ImageReport {
            image: image.display().to_string(),
            labels: out.display().to_string(),
            width: w,
            height: h,
            kiwis: boxes.iter().filter(|b| b.class == FruitClass::Kiwi).count(),
            calyxes: boxes
                .iter()
                .filter(|b| b.class == FruitClass::Calyx)
                .count(),
            boxes: boxes
                .iter()
                .map(|b| FruitBoxReport {
                    class: b.class,
                    box_px: [b.bbox.x, b.bbox.y, b.bbox.w, b.bbox.h],
                    score: b.score,
                    centre_px: b.centre_px,
                    radius_px: b.radius_px,
                    pick_rank: b.pick_rank,
                    fruit: b.fruit,
                    track_id: b.track_id,
                })
                .collect(),
        });
    }
    let report = DetectFruitReport {
        schema: "lidarstereo/detect-fruit/v1",
        tool_version: io::tool_version(),
        settings: cfg,
        track: sequence.then_some(file.track),
        images: reports,
    };
    if args.output.json {
        output::json(&report)?;
    } else {
        for r in &report.images {
            output::line(&format!(
                "{}: {} kiwi, {} calyx -> {}",
                r.image, r.kiwis, r.calyxes, r.labels
            ));
        }
    }
    Ok(ExitCode::SUCCESS)
}
