//! One field capture: the camera pose along the row, the stereo pair, the truth and the scan.

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::hash::{hash_keys, stream, unit_f64};
use super::labels::{ObjectLabel, label_objects};
use super::lidar_effects::scan;
use super::orchard::Orchard;
use super::render_camera::{Exposure, render_image, render_image_and_truth};
use super::scene::Scene;
use super::scene_config::{Effects, LidarConfig, RenderConfig, SceneConfig, Supersample};
use super::truth::{DisparityTruth, LeftTruth, render_disparity, render_left_truth};
use crate::camera::Rig;
use crate::cloud::PointCloud;
use crate::image::ImageBuf;

/// Everything that decides a field run besides the rig.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FieldOptions {
    /// The seed.
    pub seed: u64,
    /// The orchard.
    pub scene: SceneConfig,
    /// The cameras.
    pub render: RenderConfig,
    /// The LiDAR.
    pub lidar: LidarConfig,
    /// Effects switched on.
    pub effects: Effects,
}

/// One rendered capture with its truth.
#[derive(Clone, Debug)]
pub struct FieldCapture {
    /// Capture number.
    pub index: u32,
    /// Pose of the left camera in the scene.
    pub scene_from_left: IsometryMatrix3<f64>,
    /// Left image (raw).
    pub left: ImageBuf<[u8; 3]>,
    /// Right image (raw).
    pub right: ImageBuf<[u8; 3]>,
    /// Per-pixel truth of the left image.
    pub left_truth: LeftTruth,
    /// Disparity truth in the rectified left frame.
    pub disparity: DisparityTruth,
    /// Fruit and calyx labels.
    pub labels: Vec<ObjectLabel>,
    /// The LiDAR scan, LiDAR frame.
    pub cloud: PointCloud,
}

/// The left camera's pose for capture `k`: along +x every `capture_spacing_m`, at
/// `camera_height_m`, the optical axis tilted from vertical by up to `camera_max_tilt_deg`
/// (uniform), towards a random azimuth, with a random roll.
#[must_use]
pub fn capture_pose(cfg: &SceneConfig, seed: u64, k: u32) -> IsometryMatrix3<f64> {
    let u = |i: u64| unit_f64(hash_keys(seed, &[stream::POSE, u64::from(k), i]));
    let tilt = cfg.camera_max_tilt_deg.to_radians() * u(0);
    let az = std::f64::consts::TAU * u(1);
    let roll = std::f64::consts::TAU * u(2);
    let z = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
    let x_ref = Vector3::new(roll.cos(), roll.sin(), 0.0);
    let x = (x_ref - z * x_ref.dot(&z))
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let pos = Vector3::new(
        cfg.capture_spacing_m * f64::from(k),
        0.2 * (u(3) - 0.5),
        cfg.camera_height_m,
    );
    IsometryMatrix3::from_parts(Translation3::from(pos), rot)
}

/// The scene-frame poses of the right camera and the LiDAR, and the right camera's centre in
/// the left frame.
pub(super) struct RigPoses {
    /// `scene_from_right`.
    pub scene_from_right: IsometryMatrix3<f64>,
    /// `scene_from_lidar`.
    pub scene_from_lidar: IsometryMatrix3<f64>,
    /// The right camera's centre in the left frame.
    pub right_centre_left: Point3<f64>,
}

/// A stereo pair.
pub(super) type Pair = (ImageBuf<[u8; 3]>, ImageBuf<[u8; 3]>);

/// The poses of the rig's sensors for a left camera pose.
pub(super) fn rig_poses(
    rig: &Rig,
    scene_from_left: &IsometryMatrix3<f64>,
) -> Result<RigPoses, SynthError> {
    let (Some(right_from_left), Some(left_from_lidar)) = (rig.right_from_left, rig.left_from_lidar)
    else {
        return Err(SynthError::Rig {
            reason: "right_from_left and left_from_lidar are needed".into(),
        });
    };
    let left_from_right = right_from_left.inverse();
    let scene_from_right = scene_from_left * left_from_right.isometry();
    let scene_from_lidar = scene_from_left * left_from_lidar.isometry();
    let right_centre_left = left_from_right.transform_point(&Point3::origin());
    Ok(RigPoses {
        scene_from_right,
        scene_from_lidar,
        right_centre_left,
    })
}

/// Renders both cameras of a capture, and the left truth when the sampling gives it for free
/// (quincunx: the centre rays).
pub(super) fn render_pair(
    scene: &Scene,
    rig: &Rig,
    scene_from_left: &IsometryMatrix3<f64>,
    render: &RenderConfig,
    effects: &Effects,
    seed: u64,
    k: u32,
) -> Result<(Pair, Option<LeftTruth>), SynthError> {
    let scene_from_right = rig_poses(rig, scene_from_left)?.scene_from_right;
    let Some(right_cam) = &rig.right else {
        return Err(SynthError::Rig {
            reason: "no right camera".into(),
        });
    };
    match render.supersample {
        Supersample::Grid(n) if !(1..=8).contains(&n) => {
            return Err(SynthError::BadConfig {
                reason: format!("supersample {n} is not in 1..=8"),
            });
        }
        Supersample::Quincunx if render.blur_px != 0.0 => {
            return Err(SynthError::BadConfig {
                reason: format!(
                    "blur {} px needs a grid supersample (quincunx shares pixel corners)",
                    render.blur_px
                ),
            });
        }
        _ => {}
    }
    let sigma = if effects.noise {
        render.noise_sigma_dn as f32
    } else {
        0.0
    };
    let exposure = |gain: f64, tag: u64| Exposure {
        gain: gain as f32,
        noise_sigma_dn: sigma,
        noise_seed: hash_keys(seed, &[tag, u64::from(k)]),
        supersample: render.supersample,
        blur_px: render.blur_px as f32,
    };
    let (left, truth) = render_image_and_truth(
        scene,
        &rig.left,
        scene_from_left,
        &exposure(1.0, stream::NOISE_LEFT),
    );
    let right = render_image(
        scene,
        right_cam,
        &scene_from_right,
        &exposure(render.right_exposure_gain, stream::NOISE_RIGHT),
    );
    Ok(((left, right), truth))
}

/// Renders capture `k` of `orchard` with `rig` (from [`super::rig_size::rig_for_render`]: it
/// must carry its rectification).
///
/// # Errors
/// [`SynthError::Rig`] for a rig without right camera, LiDAR pose or rectification;
/// [`SynthError::BadConfig`] for out-of-range settings.
pub fn render_field_capture(
    orchard: &Orchard,
    rig: &Rig,
    opts: &FieldOptions,
    k: u32,
) -> Result<FieldCapture, SynthError> {
    let Some(rect) = &rig.rectification else {
        return Err(SynthError::Rig {
            reason: "the rig has no rectification block".into(),
        });
    };
    let scene = &orchard.scene;
    let scene_from_left = capture_pose(&opts.scene, opts.seed, k);
    let poses = rig_poses(rig, &scene_from_left)?;
    let ((left, right), truth) = render_pair(
        scene,
        rig,
        &scene_from_left,
        &opts.render,
        &opts.effects,
        opts.seed,
        k,
    )?;
    let left_truth = truth.unwrap_or_else(|| render_left_truth(scene, &rig.left, &scene_from_left));
    let disparity = render_disparity(scene, rect, &scene_from_left, &poses.right_centre_left);
    let labels = label_objects(
        scene,
        &orchard.fruits,
        &rig.left,
        &scene_from_left,
        &left_truth,
    );
    let cloud = scan(
        scene,
        &poses.scene_from_lidar,
        &opts.lidar,
        &opts.effects,
        hash_keys(opts.seed, &[u64::from(k)]),
    )?;
    Ok(FieldCapture {
        index: k,
        scene_from_left,
        left,
        right,
        left_truth,
        disparity,
        labels,
        cloud,
    })
}
