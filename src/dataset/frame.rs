//! One frame: read and check a capture, rectify its pair, run the stages of each variant,
//! encode, and write the files (only once everything of the frame has succeeded).

use std::path::Path;

use sha2::{Digest, Sha256};

use super::capture_problem::CaptureProblem;
use super::layout::{fill_file, frame_files, tree_root, under};
use super::reframe::Reframe;
use super::{
    BuildConfig, Capture, DatasetError, FileHash, FrameRecord, Layout, Stage1Counts, VariantRecord,
};
use crate::cloud::tspfa_filter;
use crate::image::{AnyImage, ImageBuf, LumaWeights, gray8, sky_mask};
use crate::io::{self, KittiOverflow};
use crate::project::{
    DensifyReport, PairRectifier, PhotometricPair, ProjectedDisparity, RectifiedGeometry,
    apply_photometric_check, apply_sky_mask, densify, nearest_depth, project_disparity_behind,
};

/// What the frames share.
pub(crate) struct FrameContext<'a> {
    /// The rectified left camera.
    pub geometry: RectifiedGeometry,
    /// The pair's rectification maps.
    pub rectifier: PairRectifier,
    /// The crop and resize of the written files (none: written as rectified).
    pub reframe: Option<Reframe>,
    /// The settings.
    pub config: &'a BuildConfig,
    /// The output folder.
    pub out: &'a Path,
}

/// Why a frame was not built.
pub(crate) enum FrameFailure {
    /// The capture is bad (reported and skipped, or fatal with `--strict`).
    Bad(CaptureProblem),
    /// Something else (a write failed): always fatal.
    Fatal(DatasetError),
}

/// A bad capture, from any of the problems a capture can have.
fn bad(e: impl Into<CaptureProblem>) -> FrameFailure {
    FrameFailure::Bad(e.into())
}

/// Lower-case hex SHA-256 of bytes.
pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The capture's input files with their hashes (paths `<capture>/<file>`).
pub(crate) fn input_hashes(cap: &Capture) -> Result<Vec<FileHash>, CaptureProblem> {
    let files = [
        ("left image", &cap.left),
        ("right image", &cap.right),
        ("cloud", &cap.cloud),
    ];
    files
        .iter()
        .map(|(what, p)| {
            let p = p.as_ref().ok_or(CaptureProblem::MissingFile(what))?;
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let sha256 = io::sha256_file(p)?;
            Ok(FileHash {
                path: format!("{}/{name}", cap.name),
                sha256,
            })
        })
        .collect()
}

fn finite_range(d: &ImageBuf<f32>) -> Option<[f32; 2]> {
    let mut it = d.as_slice().iter().copied().filter(|v| v.is_finite());
    let first = it.next()?;
    Some(it.fold([first, first], |[lo, hi], v| [lo.min(v), hi.max(v)]))
}

#[allow(clippy::cast_precision_loss)]
fn density(px: usize, w: u32, h: u32) -> f64 {
    px as f64 / (f64::from(w) * f64::from(h)).max(1.0)
}

fn encode_disparity(layout: Layout, rel: &str, d: &ImageBuf<f32>) -> Result<Vec<u8>, DatasetError> {
    match layout {
        Layout::Sceneflow => Ok(io::encode_pfm_disparity(d)),
        Layout::Kitti => {
            // Pixels ≥ 256 px were already dropped (and counted) by the projection.
            let (values, _) = io::kitti_values_from_disparity(d, KittiOverflow::Drop)?;
            Ok(io::encode_image(Path::new(rel), &AnyImage::Gray16(values))?)
        }
    }
}

/// The densification's outcome: the fill mask and its report.
type Densified = Option<(ImageBuf<bool>, DensifyReport)>;

/// The variant's disparity of one frame (densified when the build asks for it).
fn variant_disparity(
    ctx: &FrameContext<'_>,
    xyz_m: &[[f32; 3]],
    sky: Option<&ImageBuf<bool>>,
    photometric: Option<&PhotometricPair>,
    unfiltered: Option<&[[f32; 3]]>,
) -> Result<(ProjectedDisparity, Densified), FrameFailure> {
    let pc = &ctx.config.projection;
    // The nearest depth of every return, when a cloud filter ran and a stage asks for it.
    let all = unfiltered
        .filter(|_| pc.occlusion_all_returns || ctx.config.densify.is_some())
        .map(|xyz| nearest_depth(xyz, &ctx.geometry, pc));
    let behind = all.as_ref().filter(|_| pc.occlusion_all_returns);
    // A projection setting out of range fails every frame alike: fatal, not this capture's fault.
    let mut d = project_disparity_behind(xyz_m, behind, &ctx.geometry, pc)
        .map_err(|e| FrameFailure::Fatal(e.into()))?;
    if let Some(s) = sky {
        apply_sky_mask(&mut d, s).map_err(bad)?;
    }
    if let Some(p) = photometric {
        apply_photometric_check(&mut d, p).map_err(bad)?;
    }
    let filled = match &ctx.config.densify {
        Some(dc) => Some(
            densify(&mut d, &ctx.geometry, dc, photometric, all.as_ref())
                .map_err(|e| FrameFailure::Fatal(e.into()))?,
        ),
        None => None,
    };
    Ok((d, filled))
}

/// The fill mask as an 8-bit PNG (255: filled), cropped and resized as the disparity is.
fn encode_fill_mask(
    rel: &str,
    mask: &ImageBuf<bool>,
    reframe: Option<&Reframe>,
) -> Result<Vec<u8>, DatasetError> {
    let mask = match reframe {
        None => mask.clone(),
        Some(r) => r
            .disparity(&mask.map(|m| if m { 1.0f32 } else { f32::NAN }))
            .map(f32::is_finite),
    };
    let gray = mask.map(|m| if m { 255u8 } else { 0 });
    Ok(io::encode_image(Path::new(rel), &AnyImage::Gray8(gray))?)
}

/// Builds frame `frame` from `cap` and writes its files.
pub(crate) fn build_frame(
    ctx: &FrameContext<'_>,
    cap: &Capture,
    frame: u32,
    inputs: Vec<FileHash>,
) -> Result<FrameRecord, FrameFailure> {
    let file = |p: &Option<std::path::PathBuf>, what| {
        p.clone()
            .ok_or(FrameFailure::Bad(CaptureProblem::MissingFile(what)))
    };
    let left_path = file(&cap.left, "left image")?;
    let right_path = file(&cap.right, "right image")?;
    let cloud_path = file(&cap.cloud, "cloud")?;
    let left = io::read_image(&left_path).map_err(bad)?;
    let right = io::read_image(&right_path).map_err(bad)?;
    let (left, right) = ctx.rectifier.rectify_pair(&left, &right).map_err(bad)?;
    let (cloud, _) = io::read_cloud(&cloud_path).map_err(bad)?;
    let xyz = cloud.xyz_m();
    let valid = crate::cloud::valid_points(xyz);
    if valid.indices.is_empty() {
        return Err(bad(CaptureProblem::NoValidPoints {
            points: xyz.len(),
            no_returns: valid.no_return,
            non_finite: valid.non_finite,
            path: cloud_path,
        }));
    }
    let cfg = ctx.config;
    let left_gray = gray8(&left, &LumaWeights::default());
    let sky = if cfg.variants.iter().any(|v| v.stage2()) {
        Some(sky_mask(&left_gray, &cfg.sky))
    } else {
        None
    };
    let photometric = match &cfg.photometric {
        Some(p) => Some(
            PhotometricPair::new(&left_gray, &gray8(&right, &LumaWeights::default()), p)
                .map_err(bad)?,
        ),
        None => None,
    };
    let stage1 = if cfg.variants.iter().any(|v| v.stage1()) {
        let outcome = tspfa_filter(xyz, &cfg.tspfa).map_err(bad)?;
        let kept: Vec<[f32; 3]> = xyz
            .iter()
            .zip(&outcome.keep)
            .filter(|&(_, &k)| k)
            .map(|(p, _)| *p)
            .collect();
        let r = &outcome.report;
        Some((
            kept,
            Stage1Counts {
                points_in: r.points_in - r.dropped_no_return - r.dropped_non_finite,
                centre_points: r.centre.points,
                centre_kept: r.centre.kept,
                edge_points: r.edge.points,
                edge_kept: r.edge.kept,
                kept: r.kept,
            },
        ))
    } else {
        None
    };
    let (w, h) = (ctx.geometry.width, ctx.geometry.height);
    let n_variants = cfg.variants.len();
    let image_names = frame_files(cfg.layout, frame);
    let (left, right) = match &ctx.reframe {
        None => (left, right),
        Some(r) => {
            let reframed = |img: &AnyImage| {
                r.image(img).ok_or_else(|| {
                    FrameFailure::Fatal(DatasetError::Config(format!(
                        "frame {frame}: an image buffer disagrees with its {}x{} size",
                        img.width(),
                        img.height()
                    )))
                })
            };
            (reframed(&left)?, reframed(&right)?)
        }
    };
    let left_png = io::encode_image(Path::new(&image_names[0]), &left).map_err(bad)?;
    let right_png = io::encode_image(Path::new(&image_names[1]), &right).map_err(bad)?;
    let mut writes: Vec<(String, Vec<u8>)> = Vec::new();
    let mut variants = Vec::with_capacity(n_variants);
    for &v in &cfg.variants {
        let pts: &[[f32; 3]] = match (&stage1, v.stage1()) {
            (Some((kept, _)), true) => kept,
            _ => xyz,
        };
        let (mut d, filled) = variant_disparity(
            ctx,
            pts,
            sky.as_ref().filter(|_| v.stage2()).map(|s| &s.sky),
            photometric.as_ref(),
            Some(xyz).filter(|_| v.stage1()),
        )?;
        // Densities of the written maps: the projection's counts are of the rectified image.
        let (gt_density, noc_density) = match &ctx.reframe {
            None => (
                density(d.report.valid_px, w, h),
                density(d.report.noc_px, w, h),
            ),
            Some(r) => {
                d.disparity_px = r.disparity(&d.disparity_px);
                d.disparity_noc_px = r.disparity(&d.disparity_noc_px);
                let (ow, oh) = r.size();
                let valid =
                    |m: &ImageBuf<f32>| m.as_slice().iter().filter(|v| v.is_finite()).count();
                (
                    density(valid(&d.disparity_px), ow, oh),
                    density(valid(&d.disparity_noc_px), ow, oh),
                )
            }
        };
        let root = tree_root(Path::new(""), v, n_variants);
        let prefix = root.to_string_lossy().into_owned();
        let rel = |f: &str| {
            if prefix.is_empty() {
                f.to_owned()
            } else {
                format!("{prefix}/{f}")
            }
        };
        let files = frame_files(cfg.layout, frame);
        let occ = encode_disparity(cfg.layout, &files[2], &d.disparity_px)
            .map_err(FrameFailure::Fatal)?;
        let noc = encode_disparity(cfg.layout, &files[3], &d.disparity_noc_px)
            .map_err(FrameFailure::Fatal)?;
        let mut outputs = Vec::with_capacity(4);
        for (f, bytes) in files
            .iter()
            .zip([left_png.clone(), right_png.clone(), occ, noc])
        {
            outputs.push(FileHash {
                path: rel(f),
                sha256: sha256_hex(&bytes),
            });
            writes.push((rel(f), bytes));
        }
        if let Some((mask, _)) = &filled {
            let f = fill_file(cfg.layout, frame);
            let bytes =
                encode_fill_mask(&f, mask, ctx.reframe.as_ref()).map_err(FrameFailure::Fatal)?;
            outputs.push(FileHash {
                path: rel(&f),
                sha256: sha256_hex(&bytes),
            });
            writes.push((rel(&f), bytes));
        }
        variants.push(VariantRecord {
            variant: v,
            points_projected: pts.len(),
            gt_density,
            noc_density,
            disparity_range_px: finite_range(&d.disparity_px),
            projection: d.report,
            outputs,
            densify: filled.map(|(_, r)| r),
        });
    }
    for (rel, bytes) in &writes {
        let path = under(ctx.out, rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| {
                FrameFailure::Fatal(io::IoError::os("create directory", dir, e).into())
            })?;
        }
        io::write_atomic(&path, bytes).map_err(|e| FrameFailure::Fatal(e.into()))?;
    }
    Ok(FrameRecord {
        frame,
        capture: cap.name.clone(),
        inputs,
        cloud_points: xyz.len(),
        no_return_points: valid.no_return,
        non_finite_points: valid.non_finite,
        stage1: stage1.map(|(_, c)| c),
        sky_px: sky.map(|s| s.sky_px),
        variants,
    })
}
