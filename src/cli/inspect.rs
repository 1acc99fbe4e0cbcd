//! `lidarstereo inspect FILE [--json]`: what a file holds.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::args::CalibInputArgs;
use super::output;
use lidarstereo::camera::Rig;
use lidarstereo::geom::Frame;
use lidarstereo::geom::rotation::rodrigues_from_rotation;
use lidarstereo::image::AnyImage;
use lidarstereo::io::{self, IoError};
use lidarstereo::io::{CameraFile, RectificationFile, RigFile, TransformFile};

/// Arguments of `inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The file: a point cloud (.pcd .ply .bin), a calibration (rig.json, OpenCV YAML, ROS
    /// camera_info, KITTI calib.txt), a recording (.mcap, .bag).
    pub file: PathBuf,
    /// --force, --json, --quiet.
    #[command(flatten)]
    pub output: super::flags::ReportFlags,
    /// How to read a calibration file.
    #[command(flatten)]
    pub calib: CalibInputArgs,
}

/// `inspect` output for a calibration file (schema `lidarstereo/inspect-rig/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectRig {
    /// Always `rig`.
    pub kind: &'static str,
    /// The file's format (`rig`, `opencv`, `ros`, `kitti`).
    pub format: &'static str,
    /// The cameras, in rig.json's form.
    pub cameras: InspectCameras,
    /// The stereo baseline, metres (from the rectification when present).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_m: Option<f64>,
    /// Pose of the left camera in the right camera's frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right_from_left: Option<InspectTransform>,
    /// Pose of the LiDAR in the left camera's frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_from_lidar: Option<InspectTransform>,
    /// Whether the images are already rectified.
    pub images_rectified: bool,
    /// The stereo rectification.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rectification: Option<RectificationFile>,
}

/// The cameras of an inspected rig.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectCameras {
    /// Left camera.
    pub left: CameraFile,
    /// Right camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right: Option<CameraFile>,
}

/// A transform with its rotation angle, for reading at a glance.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectTransform {
    /// Rotation (rows) and translation in metres.
    #[serde(flatten)]
    pub transform: TransformFile,
    /// Rodrigues vector of the rotation, radians.
    pub rodrigues_rad: [f64; 3],
    /// Rotation angle, degrees.
    pub angle_deg: f64,
    /// Length of the translation, metres.
    pub distance_m: f64,
}

fn inspect_transform<A: Frame, B: Frame>(
    t: &lidarstereo::geom::Transform<A, B>,
    file: Option<&TransformFile>,
) -> Option<InspectTransform> {
    let file = file?.clone();
    let r = rodrigues_from_rotation(&t.rotation());
    Some(InspectTransform {
        transform: file,
        rodrigues_rad: [r.x, r.y, r.z],
        angle_deg: r.norm().to_degrees(),
        distance_m: t.translation_m().norm(),
    })
}

fn inspect_rig(rig: &Rig, format: &'static str) -> InspectRig {
    let file = RigFile::from_rig(rig, None, Vec::new());
    InspectRig {
        kind: "rig",
        format,
        cameras: InspectCameras {
            left: file.cameras.left.clone(),
            right: file.cameras.right.clone(),
        },
        baseline_m: rig.baseline_m(),
        right_from_left: rig
            .right_from_left
            .as_ref()
            .and_then(|t| inspect_transform(t, file.right_from_left.as_ref())),
        left_from_lidar: rig
            .left_from_lidar
            .as_ref()
            .and_then(|t| inspect_transform(t, file.left_from_lidar.as_ref())),
        images_rectified: rig.images_rectified,
        rectification: file.rectification,
    }
}

fn print_camera(name: &str, c: &CameraFile) {
    output::line(&format!(
        "{name:<6} {}x{} {:<13} fx {:.3} fy {:.3} cx {:.3} cy {:.3} px  distortion [{}]",
        c.width,
        c.height,
        serde_json::to_value(c.model)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default(),
        c.fx_px,
        c.fy_px,
        c.cx_px,
        c.cy_px,
        c.distortion
            .iter()
            .map(|d| format!("{d:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
}

fn print_transform(name: &str, t: &InspectTransform) {
    let tr = t.transform.translation_m;
    output::line(&format!(
        "{name:<16} rotation {:.4} deg  translation [{:.6}, {:.6}, {:.6}] m ({:.6} m)",
        t.angle_deg, tr[0], tr[1], tr[2], t.distance_m
    ));
}

fn print_rig(r: &InspectRig, path: &std::path::Path) {
    output::line(&format!("{}: calibration ({})", path.display(), r.format));
    print_camera("left", &r.cameras.left);
    if let Some(c) = &r.cameras.right {
        print_camera("right", c);
    }
    if let Some(b) = r.baseline_m {
        output::line(&format!("baseline         {:.6} m ({:.3} mm)", b, b * 1e3));
    }
    if let Some(t) = &r.right_from_left {
        print_transform("right_from_left", t);
    }
    if let Some(t) = &r.left_from_lidar {
        print_transform("left_from_lidar", t);
    }
    output::line(&format!("images_rectified {}", r.images_rectified));
    if let Some(rect) = &r.rectification {
        output::line(&format!(
            "rectification    alpha {} {}x{} fx {:.3} px",
            rect.alpha, rect.width, rect.height, rect.p1[0][0]
        ));
    }
}

/// `inspect` output for an image (schema `lidarstereo/inspect-image/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectImage {
    /// Always `image`.
    pub kind: &'static str,
    /// `png` or `jpeg`.
    pub format: &'static str,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `gray8`, `gray16`, `rgb8` or `rgb16`.
    pub pixel: &'static str,
    /// For a 16-bit gray PNG: its content read as a KITTI disparity map.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub as_kitti_disparity: Option<DisparityStats>,
}

/// `inspect` output for a disparity map (schema `lidarstereo/inspect-disparity/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectDisparity {
    /// Always `disparity`.
    pub kind: &'static str,
    /// `pfm`.
    pub format: &'static str,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The values.
    #[serde(flatten)]
    pub stats: DisparityStats,
}

/// Statistics of a disparity map's valid pixels.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct DisparityStats {
    /// Pixels with a disparity.
    pub valid_px: u64,
    /// Fraction of pixels with a disparity.
    pub density: f64,
    /// Smallest disparity, pixels.
    pub min_px: Option<f64>,
    /// Largest disparity, pixels.
    pub max_px: Option<f64>,
    /// Mean disparity, pixels.
    pub mean_px: Option<f64>,
}

fn disparity_stats(d: &lidarstereo::image::ImageBuf<f32>) -> DisparityStats {
    let valid: Vec<f64> = d
        .as_slice()
        .iter()
        .filter(|v| v.is_finite())
        .map(|&v| f64::from(v))
        .collect();
    let total = d.as_slice().len().max(1);
    #[allow(clippy::cast_precision_loss)]
    DisparityStats {
        valid_px: valid.len() as u64,
        density: valid.len() as f64 / total as f64,
        min_px: valid.iter().copied().reduce(f64::min),
        max_px: valid.iter().copied().reduce(f64::max),
        mean_px: lidarstereo::stats::mean(&valid),
    }
}

fn print_disparity_stats(s: &DisparityStats) {
    let f = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |x| format!("{x:.3}"));
    output::line(&format!(
        "valid {} px ({:.2} %)  min {}  max {}  mean {} px",
        s.valid_px,
        s.density * 100.0,
        f(s.min_px),
        f(s.max_px),
        f(s.mean_px)
    ));
}

fn inspect_image(path: &Path) -> Result<InspectImage, IoError> {
    let image = io::read_image(path)?;
    let pixel = match &image {
        AnyImage::Gray8(_) => "gray8",
        AnyImage::Gray16(_) => "gray16",
        AnyImage::Rgb8(_) => "rgb8",
        AnyImage::Rgb16(_) => "rgb16",
    };
    let mut magic = [0u8; 4];
    let png = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok()
        && &magic == b"\x89PNG";
    let as_kitti_disparity = match (&image, png) {
        (AnyImage::Gray16(values), true) => {
            Some(disparity_stats(&io::disparity_from_kitti_values(values)))
        }
        _ => None,
    };
    Ok(InspectImage {
        kind: "image",
        format: if png { "png" } else { "jpeg" },
        width: image.width(),
        height: image.height(),
        pixel,
        as_kitti_disparity,
    })
}

/// `inspect` output for a point cloud (schema `lidarstereo/inspect-cloud/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectCloud {
    /// Always `cloud`.
    pub kind: &'static str,
    /// `pcd`, `ply` or `kitti-bin`.
    pub format: &'static str,
    /// The data encoding as the file names it (`binary_compressed`, `binary_little_endian`, …).
    pub encoding: String,
    /// Number of points (records) in the file.
    pub points: usize,
    /// Organised width (the number of points when unorganised).
    pub width: u32,
    /// Organised height (1 when unorganised).
    pub height: u32,
    /// The point fields in file order.
    pub fields: Vec<String>,
    /// Bounds of the finite points, metres; absent when there are none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds_m: Option<Bounds>,
    /// Points at exactly (0, 0, 0): LiDAR no-returns, which the pipeline drops first.
    pub no_return_points: usize,
    /// Points with a NaN or infinite coordinate.
    pub non_finite_points: usize,
    /// The field read as intensity, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intensity_field: Option<String>,
    /// The field read as per-point time, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_field: Option<String>,
    /// The field read as ring (laser line), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ring_field: Option<String>,
    /// Span of the per-point times, seconds, when the cloud has them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_span_s: Option<f64>,
}

/// Axis-aligned bounds.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct Bounds {
    /// Smallest x, y, z.
    pub min: [f32; 3],
    /// Largest x, y, z.
    pub max: [f32; 3],
}

fn inspect_cloud(path: &Path) -> Result<InspectCloud, IoError> {
    let (cloud, info) = io::read_cloud(path)?;
    let xyz = cloud.xyz_m();
    let non_finite_points = xyz
        .iter()
        .filter(|p| p.iter().any(|c| !c.is_finite()))
        .count();
    let no_return_points = xyz.iter().filter(|p| p.iter().all(|&c| c == 0.0)).count();
    let time_span_s = cloud.time_s().and_then(|t| {
        let finite = t.iter().copied().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        (lo <= hi).then_some(hi - lo)
    });
    Ok(InspectCloud {
        kind: "cloud",
        format: info.format.name(),
        encoding: info.encoding,
        points: info.points,
        width: info.width,
        height: info.height,
        fields: info.fields,
        bounds_m: cloud.bounds_m().map(|(min, max)| Bounds { min, max }),
        no_return_points,
        non_finite_points,
        intensity_field: info.intensity_field,
        time_field: info.time_field,
        ring_field: info.ring_field,
        time_span_s,
    })
}

fn print_cloud(r: &InspectCloud, path: &Path) {
    output::line(&format!(
        "{}: point cloud ({} {}) {} points ({}x{})",
        path.display(),
        r.format,
        r.encoding,
        r.points,
        r.width,
        r.height
    ));
    output::line(&format!("fields           {}", r.fields.join(" ")));
    if let Some(b) = &r.bounds_m {
        output::line(&format!(
            "bounds           x [{:.3}, {:.3}]  y [{:.3}, {:.3}]  z [{:.3}, {:.3}] m",
            b.min[0], b.max[0], b.min[1], b.max[1], b.min[2], b.max[2]
        ));
    }
    output::line(&format!(
        "no-return (0,0,0) {}  non-finite {}",
        r.no_return_points, r.non_finite_points
    ));
    for (name, field) in [
        ("intensity", &r.intensity_field),
        ("time", &r.time_field),
        ("ring", &r.ring_field),
    ] {
        if let Some(f) = field {
            output::line(&format!("{name:<16} from field `{f}`"));
        }
    }
    if let Some(span) = r.time_span_s {
        output::line(&format!("time span        {span:.6} s"));
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// Runs `inspect`.
pub fn run(args: &InspectArgs) -> anyhow::Result<ExitCode> {
    let path = args.file.as_path();
    match extension(path).as_str() {
        "pcd" | "ply" | "bin" => {
            let report = inspect_cloud(path).context("inspect")?;
            if args.output.json {
                output::json(&report)?;
            } else {
                print_cloud(&report, path);
            }
        }
        "png" | "jpg" | "jpeg" => {
            let report = inspect_image(path).context("inspect")?;
            if args.output.json {
                output::json(&report)?;
            } else {
                output::line(&format!(
                    "{}: image ({}) {}x{} {}",
                    path.display(),
                    report.format,
                    report.width,
                    report.height,
                    report.pixel
                ));
                if let Some(s) = &report.as_kitti_disparity {
                    output::line("as a KITTI disparity map (value/256 px, 0 invalid):");
                    print_disparity_stats(s);
                }
            }
        }
        "lvx" | "lvx2" => super::inspect_lvx::run_lvx(path, args.output.json)?,
        ext @ ("mcap" | "bag") => {
            let format = if ext == "bag" { "bag" } else { "mcap" };
            let report =
                super::inspect_recording::inspect_recording(path, format).context("inspect")?;
            if args.output.json {
                output::json(&report)?;
            } else {
                super::inspect_recording::print_recording(&report, path);
            }
        }
        "pfm" => {
            let d = io::read_pfm_disparity(path).context("inspect")?;
            let report = InspectDisparity {
                kind: "disparity",
                format: "pfm",
                width: d.width(),
                height: d.height(),
                stats: disparity_stats(&d),
            };
            if args.output.json {
                output::json(&report)?;
            } else {
                output::line(&format!(
                    "{}: disparity (pfm) {}x{}",
                    path.display(),
                    report.width,
                    report.height
                ));
                print_disparity_stats(&report.stats);
            }
        }
        _ => {
            let (rig, format) = io::read_calibration(path, &args.calib.read_options())
                .map_err(|e| match e {
                    IoError::UnknownFormat { path, .. } => IoError::UnknownFormat {
                        reason: "not a point cloud, image, disparity map or calibration file"
                            .into(),
                        path,
                    },
                    e => e,
                })
                .context("inspect")?;
            let report = inspect_rig(&rig, format.name());
            if args.output.json {
                output::json(&report)?;
            } else {
                print_rig(&report, path);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
