//! Calibration captures: a checkerboard on its backing board at random poses in view of both
//! cameras and the LiDAR, in a room (floor and wall) lit unevenly by a lamp; exact corner pixels
//! from the rig's camera models and exact board poses.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, Vector3};
use parry3d::shape::Cuboid;
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::board_holder::{Holder, add_holder};
use super::calib_room::{Room, add_furnished_room, iso_f32, matte};
use super::field::{render_pair, rig_poses};
use super::hash::{hash_keys, stream, unit_f64};
use super::lidar_effects::scan;
use super::ring_lidar::{RingLidarConfig, scan_ring_lidar};
use super::scene::{CheckerPattern, Lighting, Material, ObjectClass, Scene, SceneBuilder, Sway};
use super::scene_config::{Effects, LidarConfig, RenderConfig, Supersample};
use super::shape::Shape;
use super::truth::{render_disparity, render_left_truth};
use super::writer::{
    SynthCaptureInfo, WriteOptions, capture_dirs, run_write_jobs, sensor_write_jobs,
    synth_capture_meta, transform_file, truth_image_jobs, write_json, write_meta,
};
use crate::calib::BoardSpec;
use crate::camera::{CameraModel, Rig};
use crate::cloud::PointCloud;
use crate::io::TransformFile;
use crate::io::{self, Provenance};

/// Board thickness, metres.
const BOARD_THICKNESS_M: f64 = 0.005;
/// Corners must project this far inside both images when a pose is drawn, pixels.
const CORNER_MARGIN_PX: f64 = 8.0;

/// What decides a calibration run besides the rig and board.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CalibOptions {
    /// The seed.
    pub seed: u64,
    /// Board distance range from the left camera, metres ([1.5, 3.5]); its far end is pulled in
    /// so that a square spans at least `min_square_px` (see [`board_distance_range_m`]).
    pub distance_m: [f64; 2],
    /// The smallest square side a view may show, pixels, at the image centre's focal length
    /// (12: the corner detector misses squares of about 5 px).
    pub min_square_px: f64,
    /// Largest board tilt about its x and y axes, degrees (35).
    pub max_tilt_deg: f64,
    /// Rendering (default: 3×3 supersampling, 0.6 px blur, noise σ 2).
    pub render: RenderConfig,
    /// The LiDAR (default as in the field).
    pub lidar: LidarConfig,
    /// Effects switched on (wind has no effect: nothing sways indoors).
    pub effects: Effects,
    /// A ring LiDAR scanning instead of the rosette `lidar` (none: the rosette). A board pose
    /// then keeps the whole backing within the rings' elevations, half a ring spacing inside.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rings: Option<RingLidarConfig>,
    /// What holds the board (nothing). A holder also keeps the board's centre at the height it
    /// holds it ([`Holder::centre_height_m`]).
    #[serde(skip_serializing_if = "is_default")]
    pub holder: Holder,
    /// The room (plain: a floor and one wall).
    #[serde(skip_serializing_if = "is_default")]
    pub room: Room,
    /// In-plane rotation of the board about its normal, degrees, drawn uniformly from this
    /// range; every fourth view (k = 1, 5, 9, …) is snapped to the multiple of 90° in the range
    /// nearest its draw, so that quarter and half turns are among the views (none: ±0.3 rad,
    /// about ±17°, as the plain scenes draw).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_deg: Option<[f64; 2]>,
}

/// For `skip_serializing_if`: the options' files stay as they were when a field is at its
/// default.
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl Default for CalibOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            distance_m: [1.5, 3.5],
            min_square_px: 12.0,
            max_tilt_deg: 35.0,
            render: RenderConfig {
                supersample: Supersample::Grid(3),
                blur_px: 0.6,
                ..RenderConfig::default()
            },
            lidar: LidarConfig::default(),
            effects: Effects::default(),
            rings: None,
            holder: Holder::None,
            room: Room::Plain,
            roll_deg: None,
        }
    }
}

/// `truth/NNNNNN/board_pose.json`.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct BoardPoseFile {
    /// Always `lidarstereo/board-pose/v1`.
    pub schema: String,
    /// Where it came from.
    pub provenance: Provenance,
    /// Pose of the board (frame: origin at the first inner corner, x along a row, z into the
    /// board) in the left camera frame.
    pub left_from_board: TransformFile,
    /// Pose of the board in the LiDAR frame.
    pub lidar_from_board: TransformFile,
}

/// The left camera in the room: 1.2 m above the floor, looking horizontally along +y.
#[must_use]
pub fn room_from_left() -> IsometryMatrix3<f64> {
    let rot = Matrix3::from_columns(&[Vector3::x(), -Vector3::z(), Vector3::y()]);
    IsometryMatrix3::from_parts(
        Translation3::new(0.0, 0.0, 1.2),
        Rotation3::from_matrix_unchecked(rot),
    )
}

fn corners_visible(cam: &CameraModel, pts: &[Point3<f64>]) -> bool {
    pts.iter().all(|p| {
        cam.project(p).is_some_and(|uv| {
            uv.x >= CORNER_MARGIN_PX
                && uv.y >= CORNER_MARGIN_PX
                && uv.x <= f64::from(cam.width) - 1.0 - CORNER_MARGIN_PX
                && uv.y <= f64::from(cam.height) - 1.0 - CORNER_MARGIN_PX
        })
    })
}

/// The board distances drawn from: `distance_m`, its far end at most
/// `fx · square / min_square_px` (the left camera's `fx`), its near end at most the far one.
#[must_use]
pub fn board_distance_range_m(rig: &Rig, board: &BoardSpec, opts: &CalibOptions) -> [f64; 2] {
    let far_px = if opts.min_square_px > 0.0 {
        rig.left.fx_px * board.square_m / opts.min_square_px
    } else {
        f64::INFINITY
    };
    let far = opts.distance_m[1].min(far_px);
    [opts.distance_m[0].min(far), far]
}

/// The roll of view `k` from the uniform draw `u`: `range[0] + u · (range[1] − range[0])`,
/// except for `k % 4 == 1`: those views take the whole quarter turns in the range in turn
/// (90°, 180°, −90°, 0°; −180° when 180° is outside), so that every session of 6 or more
/// views shows the board turned by 90° and by 180° when the range allows.
fn roll_draw_deg(range: [f64; 2], k: u32, u: f64) -> f64 {
    let (lo, hi) = (range[0].min(range[1]), range[0].max(range[1]));
    let r = lo + (hi - lo) * u;
    if k % 4 != 1 {
        return r;
    }
    let inside = |c: &f64| (lo..=hi).contains(c);
    let mut quarters: Vec<f64> = [90.0, 180.0, -90.0, 0.0]
        .into_iter()
        .filter(inside)
        .collect();
    if !inside(&180.0) && inside(&-180.0) {
        quarters.push(-180.0);
    }
    quarters
        .get((k / 4) as usize % quarters.len().max(1))
        .copied()
        .unwrap_or(r)
}

/// True when every outline point (left frame) lies within the rings' elevations, half a ring
/// spacing inside the outermost rings (always true for the rosette).
fn within_rings(
    rings: Option<&RingLidarConfig>,
    lidar_from_left: &crate::geom::Transform<crate::geom::Lidar, crate::geom::Left>,
    outline_left: &[Point3<f64>],
) -> bool {
    let Some(cfg) = rings else {
        return true;
    };
    let margin = cfg.ring_spacing_deg() / 2.0;
    outline_left.iter().all(|p| {
        let q = lidar_from_left.transform_point(p);
        let el = q.z.atan2(q.x.hypot(q.y)).to_degrees();
        el > cfg.elevation_deg[0] + margin && el < cfg.elevation_deg[1] - margin
    })
}

/// Draws view `k`'s board pose (`left_from_board`): the whole backing board in front of both
/// cameras with every corner inside both images, and its centre within 30° of the LiDAR's axis.
///
/// # Errors
/// [`SynthError::BadConfig`] when 500 draws find no such pose (board too large for the range).
pub fn board_pose(
    rig: &Rig,
    board: &BoardSpec,
    opts: &CalibOptions,
    k: u32,
) -> Result<IsometryMatrix3<f64>, SynthError> {
    let (Some(right), Some(right_from_left), Some(left_from_lidar)) =
        (&rig.right, rig.right_from_left, rig.left_from_lidar)
    else {
        return Err(SynthError::Rig {
            reason: "a stereo rig with left_from_lidar is needed".into(),
        });
    };
    let lidar_from_left = left_from_lidar.inverse();
    let corners = board.corners_board_m();
    let outline = board.outline_board_m();
    let centre_board = Point3::new(
        f64::from(board.cols - 1) * board.square_m / 2.0,
        f64::from(board.rows - 1) * board.square_m / 2.0,
        0.0,
    );
    let tilt = opts.max_tilt_deg.to_radians();
    let range = board_distance_range_m(rig, board, opts);
    for attempt in 0..500u64 {
        let u = |i: u64| {
            unit_f64(hash_keys(
                opts.seed,
                &[stream::POSE, u64::from(k), attempt, i],
            ))
        };
        let d = range[0] + (range[1] - range[0]) * u(0);
        // A ring LiDAR sees only its elevation band: the board's height is drawn within half
        // of it (a quarter of the span above or below the horizon), else 500 draws may miss.
        let vertical = opts.rings.as_ref().map_or(0.5, |r| {
            (2.0 * ((r.elevation_deg[1] - r.elevation_deg[0]) / 4.0)
                .to_radians()
                .tan())
            .min(0.5)
        });
        let mut lateral = Vector3::new((u(1) - 0.5) * d * 0.8, (u(2) - 0.5) * d * vertical, d);
        if let Some([h0, h1]) = opts.holder.centre_height_m() {
            // The camera's y axis points down the room's z.
            lateral.y = room_from_left().translation.vector.z - (h0 + (h1 - h0) * u(2));
        }
        let rot = match opts.roll_deg {
            None => Rotation3::new(Vector3::new(
                tilt * (2.0 * u(3) - 1.0),
                tilt * (2.0 * u(4) - 1.0),
                0.3 * (2.0 * u(5) - 1.0),
            )),
            Some(roll) => {
                let tilt_rot = Rotation3::new(Vector3::new(
                    tilt * (2.0 * u(3) - 1.0),
                    tilt * (2.0 * u(4) - 1.0),
                    0.0,
                ));
                let r = roll_draw_deg(roll, k, u(5));
                tilt_rot * Rotation3::from_axis_angle(&Vector3::z_axis(), r.to_radians())
            }
        };
        let t = lateral - rot * centre_board.coords;
        let left_from_board = IsometryMatrix3::from_parts(Translation3::from(t), rot);
        let in_left: Vec<_> = corners
            .iter()
            .chain(outline.iter())
            .map(|p| left_from_board * p)
            .collect();
        let in_right: Vec<_> = in_left
            .iter()
            .map(|p| right_from_left.transform_point(p))
            .collect();
        let c_lidar = lidar_from_left.transform_point(&(left_from_board * centre_board));
        let lidar_angle = (c_lidar.x / c_lidar.coords.norm()).acos();
        if corners_visible(&rig.left, &in_left)
            && corners_visible(right, &in_right)
            && lidar_angle < 30f64.to_radians()
            && within_rings(
                opts.rings.as_ref(),
                &lidar_from_left,
                &in_left[corners.len()..],
            )
        {
            return Ok(left_from_board);
        }
    }
    Err(SynthError::BadConfig {
        reason: format!(
            "no board pose with every corner in both images in 500 draws (distance {range:?} m)"
        ),
    })
}

/// The room with the board at `room_from_board`.
///
/// # Errors
/// [`SynthError::TooManyObjects`] never in practice (three objects).
pub fn calib_scene(
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    seed: u64,
) -> Result<Scene, SynthError> {
    let b = board_floor_wall(board, room_from_board, Room::Plain)?;
    Ok(b.build(calib_lighting(), hash_keys(seed, &[stream::TEXTURE])))
}

/// The scene of view `k` with the board at `room_from_board`: the room and holder of `opts`
/// ([`calib_scene`] for the plain room without a holder).
///
/// # Errors
/// [`SynthError::BadConfig`] for a held board facing straight up or down;
/// [`SynthError::TooManyObjects`] never in practice.
pub fn calib_scene_for(
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    opts: &CalibOptions,
    k: u32,
) -> Result<Scene, SynthError> {
    let mut b = board_floor_wall(board, room_from_board, opts.room)?;
    if opts.room == Room::Furnished {
        add_furnished_room(&mut b)?;
    }
    let key = hash_keys(opts.seed, &[stream::SCENE, u64::from(k)]);
    add_holder(&mut b, opts.holder, board, room_from_board, key)?;
    Ok(b.build(calib_lighting(), hash_keys(opts.seed, &[stream::TEXTURE])))
}

/// The board, the floor and (in the plain room) the wall 6 m ahead.
fn board_floor_wall(
    board: &BoardSpec,
    room_from_board: &IsometryMatrix3<f64>,
    room: Room,
) -> Result<SceneBuilder, SynthError> {
    let mut b = SceneBuilder::default();
    let [o0, _, o2, _] = board.outline_board_m();
    let half = Vector3::new(
        (o2.x - o0.x) / 2.0,
        (o2.y - o0.y) / 2.0,
        BOARD_THICKNESS_M / 2.0,
    );
    let centre = Translation3::new(
        (o0.x + o2.x) / 2.0,
        (o0.y + o2.y) / 2.0,
        BOARD_THICKNESS_M / 2.0,
    );
    let room_from_box =
        room_from_board * IsometryMatrix3::from_parts(centre, Rotation3::identity());
    let to_f32 = iso_f32;
    let pattern = CheckerPattern {
        board_from_scene: to_f32(&room_from_board.inverse()),
        cols: board.cols,
        rows: board.rows,
        square_m: board.square_m as f32,
    };
    let o = b.add_object(
        ObjectClass::Board,
        Material::Checker(pattern),
        Sway::default(),
        0.6,
    )?;
    b.add_shape(
        o,
        Shape::Cuboid {
            pose: to_f32(&room_from_box),
            cuboid: Cuboid::new(half.cast::<f32>()),
        },
    );
    let floor = b.add_object(
        ObjectClass::Floor,
        matte([0.45, 0.42, 0.38], 8.0),
        Sway::default(),
        0.3,
    )?;
    b.add_shape(
        floor,
        Shape::Cuboid {
            pose: nalgebra::Isometry3::translation(0.0, 4.0, -0.05),
            cuboid: Cuboid::new(Vector3::new(8.0, 8.0, 0.05)),
        },
    );
    if room == Room::Plain {
        let wall = b.add_object(
            ObjectClass::Wall,
            matte([0.70, 0.69, 0.66], 5.0),
            Sway::default(),
            0.5,
        )?;
        b.add_shape(
            wall,
            Shape::Cuboid {
                pose: nalgebra::Isometry3::translation(0.0, 6.05, 2.0),
                cuboid: Cuboid::new(Vector3::new(8.0, 0.05, 3.0)),
            },
        );
    }
    Ok(b)
}

/// The lamp-lit indoor lighting of calibration rooms.
fn calib_lighting() -> Lighting {
    Lighting {
        sun_dir: Vector3::new(0.3, -0.5, 0.8).normalize(),
        ambient: 0.45,
        direct: 0.25,
        outdoor: false,
        lamp: Some((Point3::new(1.8, 0.5, 2.4), 2.5)),
    }
}

/// Corner pixels as CSV `index,row,col,u_px,v_px`: `NaN` for a corner behind the camera or
/// outside the image (`u, v` outside `[-0.5, W - 0.5] × [-0.5, H - 0.5]`).
#[must_use]
pub fn corners_csv(
    cam: &CameraModel,
    board: &BoardSpec,
    cam_from_board: &IsometryMatrix3<f64>,
) -> String {
    let mut s = String::from("index,row,col,u_px,v_px\n");
    for (i, p) in board.corners_board_m().iter().enumerate() {
        let (r, c) = (i as u32 / board.cols.max(1), i as u32 % board.cols.max(1));
        let uv = cam.project(&(cam_from_board * p)).filter(|uv| {
            uv.x >= -0.5
                && uv.y >= -0.5
                && uv.x <= f64::from(cam.width) - 0.5
                && uv.y <= f64::from(cam.height) - 0.5
        });
        match uv {
            Some(uv) => {
                let _ = writeln!(s, "{i},{r},{c},{:.6},{:.6}", uv.x, uv.y);
            }
            None => {
                let _ = writeln!(s, "{i},{r},{c},NaN,NaN");
            }
        }
    }
    s
}

/// The LiDAR scan of view `k` from `scene_from_lidar`: the ring LiDAR of `opts.rings`, or the
/// rosette.
///
/// # Errors
/// The scanners' [`SynthError::BadConfig`].
pub fn scan_view(
    scene: &Scene,
    scene_from_lidar: &IsometryMatrix3<f64>,
    opts: &CalibOptions,
    k: u32,
) -> Result<PointCloud, SynthError> {
    let seed = hash_keys(opts.seed, &[u64::from(k)]);
    match &opts.rings {
        Some(rings) => scan_ring_lidar(scene, scene_from_lidar, rings, &opts.effects, seed),
        None => scan(scene, scene_from_lidar, &opts.lidar, &opts.effects, seed),
    }
}

/// Seconds of LiDAR data per view.
#[must_use]
pub fn lidar_window_s(opts: &CalibOptions) -> f64 {
    opts.rings
        .as_ref()
        .map_or(opts.lidar.window_s, RingLidarConfig::window_s)
}

/// Renders and writes calibration view `k` into `out`.
///
/// # Errors
/// As [`board_pose`], and [`SynthError::Io`].
pub fn write_calib_view(
    out: &Path,
    rig: &Rig,
    board: &BoardSpec,
    opts: &CalibOptions,
    provenance: &Provenance,
    k: u32,
    files: &WriteOptions,
) -> Result<(), SynthError> {
    let Some(rect) = &rig.rectification else {
        return Err(SynthError::Rig {
            reason: "the rig has no rectification block".into(),
        });
    };
    let (Some(right), Some(right_from_left), Some(left_from_lidar)) =
        (&rig.right, rig.right_from_left, rig.left_from_lidar)
    else {
        return Err(SynthError::Rig {
            reason: "a stereo rig with left_from_lidar is needed".into(),
        });
    };
    let left_from_board = board_pose(rig, board, opts, k)?;
    let room_from_left = room_from_left();
    let scene = calib_scene_for(board, &(room_from_left * left_from_board), opts, k)?;
    let poses = rig_poses(rig, &room_from_left)?;
    let ((left, right_img), truth) = render_pair(
        &scene,
        rig,
        &room_from_left,
        &opts.render,
        &opts.effects,
        opts.seed,
        k,
    )?;
    let cloud = scan_view(&scene, &poses.scene_from_lidar, opts, k)?;
    let truth = truth.unwrap_or_else(|| render_left_truth(&scene, &rig.left, &room_from_left));
    let disp = render_disparity(&scene, rect, &room_from_left, &poses.right_centre_left);

    let (cap_dir, truth_dir) = capture_dirs(out, k)?;
    let meta = synth_capture_meta(
        provenance,
        k,
        [rig.left.width, rig.left.height],
        &cloud,
        SynthCaptureInfo {
            kind: "calib".into(),
            lidar_window_s: [0.0, lidar_window_s(opts)],
            scene_from_left: transform_file(&room_from_left),
            field: None,
            calib: Some(opts.clone()),
        },
    );
    let mut jobs = sensor_write_jobs(&cap_dir, &left, &right_img, &cloud, files.pcd);
    jobs.extend(truth_image_jobs(
        &truth_dir,
        &truth,
        &disp,
        files.dense_truth,
    ));
    jobs.push(Box::new(|| write_meta(&cap_dir, &meta)));
    run_write_jobs(jobs)?;
    let right_from_board = right_from_left.isometry() * left_from_board;
    io::write_atomic(
        &truth_dir.join("corners_left.csv"),
        corners_csv(&rig.left, board, &left_from_board).as_bytes(),
    )?;
    io::write_atomic(
        &truth_dir.join("corners_right.csv"),
        corners_csv(right, board, &right_from_board).as_bytes(),
    )?;
    let lidar_from_board = left_from_lidar.inverse().isometry() * left_from_board;
    let pose = BoardPoseFile {
        schema: "lidarstereo/board-pose/v1".into(),
        provenance: provenance.clone(),
        left_from_board: transform_file(&left_from_board),
        lidar_from_board: transform_file(&lidar_from_board),
    };
    write_json(&truth_dir.join("board_pose.json"), &pose)?;
    Ok(())
}
