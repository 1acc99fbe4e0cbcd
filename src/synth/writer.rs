//! Writes captures in the fixed `synth` layout:
//!
//! ```text
//! DIR/rig.json                                   the true rig (with its rectification block)
//! DIR/captures/NNNNNN/left.png right.png cloud.pcd meta.json
//! DIR/truth/NNNNNN/depth.pfm disparity.pfm disparity_noc.pfm labels.txt fruit.csv sky_mask.png
//! DIR/truth/NNNNNN/instances.png objects.csv     instance ids (16-bit) and per-object visibility
//! DIR/truth/NNNNNN/corners_left.csv corners_right.csv board_pose.json      (synth calib only)
//! ```
//!
//! `objects.csv` (`instance_id,class,label_line,visible_fraction,visible_px,silhouette_px,u_px,v_px`)
//! lists every fruit and calyx whose point projects into the image; `label_line` is its 0-based
//! line in `labels.txt` (−1: not labelled, less than [`MIN_VISIBLE_FRACTION`] visible). Labels
//! keep YOLO's five columns because trainers refuse more. Every file is written atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::IsometryMatrix3;
use serde::Serialize;

use super::SynthError;
use super::field::{FieldCapture, FieldOptions};
use super::labels::ObjectLabel;
use super::truth::{DisparityTruth, LeftTruth};
use crate::camera::Rig;
use crate::capture::{CAPTURE_SCHEMA, CaptureCloud, CaptureImage, CaptureMeta, write_capture_meta};
use crate::image::{AnyImage, ImageBuf};
use crate::io::TransformFile;
use crate::io::{self, CloudWriteOptions, FruitRow, PcdEncoding, Provenance, YoloLabel};

/// A fruit or calyx is labelled when at least this fraction of its silhouette is visible.
pub const MIN_VISIBLE_FRACTION: f64 = 0.1;

/// The `synth` section of a synthetic capture's `meta.json` (schema `lidarstereo/capture/v1`).
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct SynthCaptureInfo {
    /// `field` or `calib`.
    pub kind: String,
    /// The LiDAR window `[start, end]`, seconds on the cloud's `time` clock (the camera
    /// exposes at 0).
    pub lidar_window_s: [f64; 2],
    /// Pose of the left camera in the scene frame (z up, ground at z = 0).
    pub scene_from_left: TransformFile,
    /// The options of the run (field captures).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<FieldOptions>,
    /// The options of the run (calibration captures).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calib: Option<super::calib_scene::CalibOptions>,
}

/// A synthetic capture's `meta.json`.
pub type SynthCaptureMeta = CaptureMeta<SynthCaptureInfo>;

/// The `meta.json` of synthetic capture `capture`: both images and the truth at time 0, the
/// cloud's `time` field in seconds from 0 (synth writes `left.png right.png cloud.pcd`).
#[must_use]
pub fn synth_capture_meta(
    provenance: &Provenance,
    capture: u32,
    image_size_px: [u32; 2],
    cloud: &crate::cloud::PointCloud,
    info: SynthCaptureInfo,
) -> SynthCaptureMeta {
    let no_return = cloud.xyz_m().iter().filter(|p| **p == [0.0; 3]).count();
    let image = |file: &str| CaptureImage {
        file: file.into(),
        stamp_ns: 0,
        size_px: image_size_px,
    };
    CaptureMeta {
        schema: CAPTURE_SCHEMA.into(),
        provenance: provenance.clone(),
        capture,
        stamp_ns: 0,
        stereo_skew_ns: Some(0),
        left: Some(image("left.png")),
        right: Some(image("right.png")),
        cloud: CaptureCloud {
            file: "cloud.pcd".into(),
            time_origin_ns: 0,
            points: cloud.len() as u64,
            no_return_points: no_return as u64,
        },
        extraction: None,
        synth: Some(info),
    }
}

/// The file form of a pose.
#[must_use]
pub fn transform_file(iso: &IsometryMatrix3<f64>) -> TransformFile {
    let m = iso.rotation.matrix();
    TransformFile {
        rotation: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])),
        translation_m: iso.translation.vector.into(),
    }
}

/// Checks that `out` is absent or empty (or `force`), and creates it.
///
/// # Errors
/// [`SynthError::OutNotEmpty`]; [`SynthError::Io`] when it cannot be read or created.
pub fn prepare_out_dir(out: &Path, force: bool) -> Result<(), SynthError> {
    if out.exists() {
        let mut entries =
            std::fs::read_dir(out).map_err(|e| io::IoError::os("read directory", out, e))?;
        if entries.next().is_some() && !force {
            return Err(SynthError::OutNotEmpty { path: out.into() });
        }
    }
    std::fs::create_dir_all(out).map_err(|e| io::IoError::os("create directory", out, e))?;
    Ok(())
}

/// `DIR/captures/NNNNNN` and `DIR/truth/NNNNNN`, created.
///
/// # Errors
/// [`SynthError::Io`] when they cannot be created.
pub fn capture_dirs(out: &Path, k: u32) -> Result<(PathBuf, PathBuf), SynthError> {
    let cap = out.join("captures").join(format!("{k:06}"));
    let truth = out.join("truth").join(format!("{k:06}"));
    for d in [&cap, &truth] {
        std::fs::create_dir_all(d).map_err(|e| io::IoError::os("create directory", d, e))?;
    }
    Ok((cap, truth))
}

/// Writes `DIR/rig.json`.
///
/// # Errors
/// [`SynthError::Io`].
pub fn write_rig_file(out: &Path, rig: &Rig, provenance: &Provenance) -> Result<(), SynthError> {
    io::write_rig(&out.join("rig.json"), rig, Some(provenance.clone()))?;
    Ok(())
}

/// Writes `cap_dir/meta.json`.
///
/// # Errors
/// [`SynthError::Io`].
pub fn write_meta(cap_dir: &Path, meta: &SynthCaptureMeta) -> Result<(), SynthError> {
    write_capture_meta(&cap_dir.join("meta.json"), meta)?;
    Ok(())
}

/// Writes pretty JSON atomically.
///
/// # Errors
/// [`SynthError::Io`].
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SynthError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| SynthError::BadConfig {
        reason: format!("cannot serialise {}: {e}", path.display()),
    })?;
    text.push('\n');
    io::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// How files are written (not part of the scene: the same capture either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// The cloud's PCD encoding (binary; `binary_compressed` is LZF, about half the size).
    pub pcd: PcdEncoding,
    /// Write `depth.pfm`, `disparity.pfm`, `disparity_noc.pfm` and `instances.png` (true);
    /// calibration sets that only need corners and poses can leave them out.
    pub dense_truth: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            pcd: PcdEncoding::Binary,
            dense_truth: true,
        }
    }
}

/// One file to write (a closure, so that independent files are encoded in parallel).
pub type WriteJob<'a> = Box<dyn FnOnce() -> Result<(), SynthError> + Send + 'a>;

/// Runs write jobs in parallel (PNG compression dominates); the first error in job order is
/// returned, so the message does not depend on scheduling.
///
/// # Errors
/// The first job's error.
pub fn run_write_jobs(jobs: Vec<WriteJob<'_>>) -> Result<(), SynthError> {
    use rayon::prelude::*;
    let results: Vec<Result<(), SynthError>> = jobs.into_par_iter().map(|job| job()).collect();
    results.into_iter().collect()
}

/// The jobs that write a stereo pair and the cloud into `captures/NNNNNN`.
pub fn sensor_write_jobs<'a>(
    cap_dir: &'a Path,
    left: &'a ImageBuf<[u8; 3]>,
    right: &'a ImageBuf<[u8; 3]>,
    cloud: &'a crate::cloud::PointCloud,
    pcd: PcdEncoding,
) -> Vec<WriteJob<'a>> {
    let image = |name: &'static str, img: &'a ImageBuf<[u8; 3]>| -> WriteJob<'a> {
        Box::new(move || {
            io::write_image(&cap_dir.join(name), &AnyImage::Rgb8(img.clone()))?;
            Ok(())
        })
    };
    vec![
        image("left.png", left),
        image("right.png", right),
        Box::new(move || {
            io::write_cloud(
                &cap_dir.join("cloud.pcd"),
                cloud,
                &CloudWriteOptions {
                    pcd,
                    ..CloudWriteOptions::default()
                },
            )?;
            Ok(())
        }),
    ]
}

/// The jobs that write a capture's sky mask and (with `dense`) depth, disparities and
/// instance ids into `truth/NNNNNN`.
pub fn truth_image_jobs<'a>(
    truth_dir: &'a Path,
    left_truth: &'a LeftTruth,
    disparity: &'a DisparityTruth,
    dense: bool,
) -> Vec<WriteJob<'a>> {
    let pfm = |name: &'static str, img: &'a ImageBuf<f32>| -> WriteJob<'a> {
        Box::new(move || {
            io::write_pfm_disparity(&truth_dir.join(name), img)?;
            Ok(())
        })
    };
    let mut jobs: Vec<WriteJob<'a>> = vec![Box::new(move || {
        io::write_image(
            &truth_dir.join("sky_mask.png"),
            &AnyImage::Gray8(left_truth.sky_mask.clone()),
        )?;
        Ok(())
    })];
    if dense {
        jobs.push(pfm("depth.pfm", &left_truth.depth_m));
        jobs.push(pfm("disparity.pfm", &disparity.disparity_px));
        jobs.push(pfm("disparity_noc.pfm", &disparity.disparity_noc_px));
        jobs.push(Box::new(move || {
            io::write_image(
                &truth_dir.join("instances.png"),
                &AnyImage::Gray16(left_truth.instance.clone()),
            )?;
            Ok(())
        }));
    }
    jobs
}

/// Writes one field capture and its truth.
///
/// # Errors
/// [`SynthError::Io`].
pub fn write_field_capture(
    out: &Path,
    rig: &Rig,
    cap: &FieldCapture,
    opts: &FieldOptions,
    provenance: &Provenance,
    files: &WriteOptions,
) -> Result<(), SynthError> {
    let (cap_dir, truth_dir) = capture_dirs(out, cap.index)?;
    let meta = synth_capture_meta(
        provenance,
        cap.index,
        [rig.left.width, rig.left.height],
        &cap.cloud,
        SynthCaptureInfo {
            kind: "field".into(),
            lidar_window_s: [0.0, opts.lidar.window_s],
            scene_from_left: transform_file(&cap.scene_from_left),
            field: Some(opts.clone()),
            calib: None,
        },
    );
    let mut jobs = sensor_write_jobs(&cap_dir, &cap.left, &cap.right, &cap.cloud, files.pcd);
    jobs.extend(truth_image_jobs(
        &truth_dir,
        &cap.left_truth,
        &cap.disparity,
        files.dense_truth,
    ));
    jobs.push(Box::new(|| write_meta(&cap_dir, &meta)));
    jobs.push(Box::new(|| {
        write_labels(
            &truth_dir,
            &cap.labels,
            cap.index,
            rig.left.width,
            rig.left.height,
        )
    }));
    run_write_jobs(jobs)
}

/// Writes `labels.txt`, `fruit.csv` and `objects.csv` for a capture's labels.
///
/// # Errors
/// [`SynthError::Io`].
pub fn write_labels(
    truth_dir: &Path,
    labels: &[ObjectLabel],
    frame: u32,
    width: u32,
    height: u32,
) -> Result<(), SynthError> {
    let mut yolo = Vec::new();
    let mut fruit = Vec::new();
    let mut objects = String::from(
        "instance_id,class,label_line,visible_fraction,visible_px,silhouette_px,u_px,v_px\n",
    );
    for l in labels {
        let labelled = l.visible_fraction() >= MIN_VISIBLE_FRACTION;
        let line = if labelled { yolo.len() as i64 } else { -1 };
        if labelled {
            let b = l.box_px;
            yolo.push(YoloLabel::from_xywh_px(
                l.class.yolo_class(),
                [b[0], b[1], b[2] - b[0], b[3] - b[1]],
                width,
                height,
            ));
            fruit.push(FruitRow {
                id: u64::from(l.instance_id),
                frame: u64::from(frame),
                class: l.class.name().into(),
                u_px: l.uv_px.x,
                v_px: l.uv_px.y,
                xyz_m: l.point_left_m.coords.into(),
            });
        }
        let _ = writeln!(
            objects,
            "{},{},{line},{:.6},{},{},{:.4},{:.4}",
            l.instance_id,
            l.class.name(),
            l.visible_fraction(),
            l.visible_px,
            l.silhouette_px,
            l.uv_px.x,
            l.uv_px.y
        );
    }
    io::write_yolo_labels(&truth_dir.join("labels.txt"), &yolo)?;
    io::write_fruit_csv(&truth_dir.join("fruit.csv"), &fruit)?;
    io::write_atomic(&truth_dir.join("objects.csv"), objects.as_bytes())?;
    Ok(())
}
