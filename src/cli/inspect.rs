//! `lidarstereo inspect FILE [--json]`: what a file holds.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::output;
use crate::camera::Rig;
use crate::geom::Frame;
use crate::geom::rotation::rodrigues_from_rotation;
use crate::io::rig_file::{CameraFile, RectificationFile, RigFile, TransformFile};
use crate::io::{self, IoError};

/// Arguments of `inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The file: a point cloud (.pcd .ply .bin), a calibration (rig.json, OpenCV YAML, ROS
    /// camera_info, KITTI calib.txt).
    pub file: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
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
    t: &crate::geom::Transform<A, B>,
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

/// Runs `inspect`.
pub fn run(args: &InspectArgs) -> anyhow::Result<ExitCode> {
    let path = &args.file;
    match io::read_calibration(path) {
        Ok((rig, format)) => {
            let report = inspect_rig(&rig, format.name());
            if args.json {
                output::json(&report)?;
            } else {
                print_rig(&report, path);
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(IoError::UnknownFormat { .. }) => Err(IoError::UnknownFormat {
            reason: "not a point cloud, image, disparity map or calibration file".into(),
            path: path.clone(),
        })
        .context("inspect"),
        Err(e) => Err(e).context("inspect"),
    }
}
