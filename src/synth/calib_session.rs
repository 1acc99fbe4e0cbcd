//! A whole calibration session in memory, for tests and tools that need many poses quickly
//! without writing files: per pose the LiDAR cloud, the exact corner pixels and the board's
//! true pose, and the left image only when asked (a 1920 × 1208 render costs seconds).
//!
//! The poses, scenes and clouds are those `synth calib` writes for the same options
//! ([`SessionSpec::calib_options`]): the same seed gives the same cloud bytes either way.

use nalgebra::{Point2, Point3};
use rayon::prelude::*;

use super::SynthError;
use super::board_holder::Holder;
use super::calib_room::Room;
use super::calib_scene::{CalibOptions, board_pose, calib_scene_for, room_from_left, scan_view};
use super::field::rig_poses;
use super::hash::{hash_keys, stream};
use super::render_camera::{Exposure, render_image};
use super::ring_presets::LidarModel;
use super::scene_config::{Effects, RenderConfig, Supersample};
use crate::calib::BoardSpec;
use crate::camera::{CameraModel, Rig};
use crate::cloud::PointCloud;
use crate::geom::{Board, Left, Lidar, Transform};
use crate::image::ImageBuf;

/// What a session is made of.
#[derive(Clone, Debug)]
pub struct SessionSpec {
    /// The true rig (both cameras, `right_from_left`, `left_from_lidar`), at the size the
    /// images would be rendered.
    pub rig: Rig,
    /// The board (pattern and backing).
    pub board: BoardSpec,
    /// The LiDAR (VLP-16 in [`SessionSpec::new`]).
    pub lidar: LidarModel,
    /// What holds the board (a person).
    pub holder: Holder,
    /// The room (furnished: closed, with furniture).
    pub room: Room,
    /// In-plane rotation range of the board, degrees ([−180, 180]: quarter and half turns among
    /// the views, so that a 7 × 5 board is also seen as 5 × 7).
    pub roll_deg: [f64; 2],
    /// Largest tilt of the board about its in-plane axes, degrees (35).
    pub max_tilt_deg: f64,
    /// Board distances from the left camera, metres ([2, 6]).
    pub distance_m: [f64; 2],
    /// The smallest square a view may show, pixels (8: a 0.1 m square at 6 m with fx ≥ 480 px,
    /// still well above the detector's ~5 px limit).
    pub min_square_px: f64,
    /// Number of poses (40: a real session).
    pub views: u32,
    /// The seed.
    pub seed: u64,
    /// Range noise and mixed pixels (both on; wind has no effect indoors).
    pub effects: Effects,
    /// Whether to render each pose's left image (false: rendering is the slow part).
    pub render_left: bool,
    /// How the left image is rendered when asked (2 × 2 supersampling, 0.6 px blur, noise σ 2).
    pub render: RenderConfig,
}

impl SessionSpec {
    /// A real session's setup with `rig` and `board`: a VLP-16, a person holding the board in a
    /// furnished room, rolls over ±180°, boards 2–6 m away, 40 poses, seed 0, no images.
    #[must_use]
    pub fn new(rig: Rig, board: BoardSpec) -> Self {
        Self {
            rig,
            board,
            lidar: LidarModel::Vlp16,
            holder: Holder::Person,
            room: Room::Furnished,
            roll_deg: [-180.0, 180.0],
            max_tilt_deg: 35.0,
            distance_m: [2.0, 6.0],
            min_square_px: 8.0,
            views: 40,
            seed: 0,
            effects: Effects {
                noise: true,
                tailing: true,
                wind: false,
            },
            render_left: false,
            render: RenderConfig {
                supersample: Supersample::Grid(2),
                blur_px: 0.6,
                ..RenderConfig::default()
            },
        }
    }

    /// The options `synth calib` would use for this session.
    #[must_use]
    pub fn calib_options(&self) -> CalibOptions {
        CalibOptions {
            seed: self.seed,
            distance_m: self.distance_m,
            min_square_px: self.min_square_px,
            max_tilt_deg: self.max_tilt_deg,
            render: self.render.clone(),
            effects: self.effects,
            rings: self.lidar.ring_config(),
            holder: self.holder,
            room: self.room,
            roll_deg: Some(self.roll_deg),
            ..CalibOptions::default()
        }
    }
}

/// One pose of a session.
#[derive(Clone, Debug)]
pub struct SessionPose {
    /// The view's index (`synth calib` writes it as `NNNNNN`).
    pub index: u32,
    /// The LiDAR's points in the LiDAR frame, with `ring` and `time` for ring LiDARs (and
    /// intensity for the presets), `time` and intensity for the rosette (whose no-returns sit
    /// at the origin, as Livox drivers write them).
    pub cloud: PointCloud,
    /// The exact left-image pixels of the inner corners, row by row (index `r · cols + c`),
    /// all inside the image by construction.
    pub corners_left_px: Vec<Point2<f64>>,
    /// The same for the right camera.
    pub corners_right_px: Vec<Point2<f64>>,
    /// The board's true pose in the left camera (board frame: origin at the first inner
    /// corner, x along a row, z into the board).
    pub left_from_board: Transform<Left, Board>,
    /// The board's true pose in the LiDAR frame.
    pub lidar_from_board: Transform<Lidar, Board>,
    /// The left image, when [`SessionSpec::render_left`] asked for it.
    pub left_image: Option<ImageBuf<[u8; 3]>>,
}

/// The exact pixels of `points` (camera frame).
fn project_all(cam: &CameraModel, points: &[Point3<f64>]) -> Result<Vec<Point2<f64>>, SynthError> {
    points
        .iter()
        .map(|p| {
            cam.project(p).ok_or_else(|| SynthError::BadConfig {
                reason: format!("a board corner at {p:?} m does not project into the camera"),
            })
        })
        .collect()
}

/// Renders pose `k` of `spec` (`opts` is [`SessionSpec::calib_options`]).
///
/// # Errors
/// As [`render_session`].
pub fn render_session_pose(
    spec: &SessionSpec,
    opts: &CalibOptions,
    k: u32,
) -> Result<SessionPose, SynthError> {
    let rig = &spec.rig;
    let (Some(right), Some(right_from_left), Some(left_from_lidar)) =
        (&rig.right, rig.right_from_left, rig.left_from_lidar)
    else {
        return Err(SynthError::Rig {
            reason: "a stereo rig with left_from_lidar is needed".into(),
        });
    };
    let left_from_board = board_pose(rig, &spec.board, opts, k)?;
    let room_from_left = room_from_left();
    let scene = calib_scene_for(&spec.board, &(room_from_left * left_from_board), opts, k)?;
    let poses = rig_poses(rig, &room_from_left)?;
    let cloud = scan_view(&scene, &poses.scene_from_lidar, opts, k)?;
    let corners = spec.board.corners_board_m();
    let in_left: Vec<_> = corners.iter().map(|p| left_from_board * p).collect();
    let in_right: Vec<_> = in_left
        .iter()
        .map(|p| right_from_left.transform_point(p))
        .collect();
    let left_image = spec.render_left.then(|| {
        let sigma = if opts.effects.noise {
            opts.render.noise_sigma_dn as f32
        } else {
            0.0
        };
        let exposure = Exposure {
            gain: 1.0,
            noise_sigma_dn: sigma,
            noise_seed: hash_keys(opts.seed, &[stream::NOISE_LEFT, u64::from(k)]),
            supersample: opts.render.supersample,
            blur_px: opts.render.blur_px as f32,
        };
        render_image(&scene, &rig.left, &room_from_left, &exposure)
    });
    let left_from_board = Transform::<Left, Board>::from_isometry(left_from_board);
    Ok(SessionPose {
        index: k,
        cloud,
        corners_left_px: project_all(&rig.left, &in_left)?,
        corners_right_px: project_all(right, &in_right)?,
        lidar_from_board: left_from_lidar.inverse() * left_from_board,
        left_from_board,
        left_image,
    })
}

/// Renders every pose of `spec`, in parallel over the poses (the bytes do not depend on the
/// thread count: every random value is a hash of the seed and the pose).
///
/// # Errors
/// [`SynthError::Rig`] for a rig without right camera or LiDAR pose; [`SynthError::BadConfig`]
/// when no board pose fits a view (board too large for the distances, or the rings' field) or
/// a LiDAR setting is out of range.
pub fn render_session(spec: &SessionSpec) -> Result<Vec<SessionPose>, SynthError> {
    let opts = spec.calib_options();
    (0..spec.views)
        .into_par_iter()
        .map(|k| render_session_pose(spec, &opts, k))
        .collect()
}
