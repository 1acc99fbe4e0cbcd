//! The whole LiDAR–camera calibration from per-pose inputs (image corners, LiDAR cloud): the
//! camera's board pose, the cloud's rings (from its `ring` field or recovered from elevations),
//! the board found in the cloud (metres, or millimetres recognised from the board's size), its
//! edges and rectangle, then the estimate. Without a prior the boards are first searched for
//! blind and the poses' candidates voted on ([`pose_consensus`]): the start is the extrinsic
//! most poses agree with. Then twice: every pose's board is searched for where the current
//! extrinsic predicts it from the camera's view (boards missed blind are found there), and the
//! extrinsic re-estimated. Poses are prepared in parallel; results do not depend on the
//! thread count.

use nalgebra::{Point2, Point3, Vector3};
use rayon::prelude::*;

use super::board_edges::{ScanOrder, board_edge_points};
use super::board_plane::Plane;
use super::board_rect::{Rect2, fit_rect};
use super::board_search::{
    BoardPrior, BoardSearch, BoardSearchConfig, LidarBoard, RingScan, find_board, to_2d, to_3d,
};
use super::error::LidarCalibError;
use super::extrinsic::{
    DroppedPose, ExtrinsicOptions, ExtrinsicPose, ExtrinsicSolution, estimate_left_from_lidar,
};
use super::extrinsic_init::check_normal_spread;
use super::extrinsic_problem::PoseObservation;
use super::pose_consensus::{ConsensusConfig, ConsensusPose, pose_consensus};
use super::report_codes::DropReason;
use super::ring_sampling::{RingSampling, recover_rings, rings_from_field};
use super::view_pose::{BoardViewPose, board_pose_from_corners};
use crate::calib::board::BoardSpec;
use crate::camera::CameraModel;
use crate::cloud::PointCloud;
use crate::geom::{Left, Lidar, Transform};

/// Most LiDAR board points per pose given to the solver (a deterministic stride keeps them
/// spread over the board).
pub const MAX_PLANE_POINTS: usize = 4000;

/// Fewest board points away from the board's border for a pose to count (a plane from fewer
/// is noise).
const MIN_INTERIOR_POINTS: usize = 10;

/// One pose's input.
#[derive(Clone, Debug)]
pub struct LidarCalibInput {
    /// Name (the capture folder).
    pub name: String,
    /// The detected corners, or why there are none.
    pub corners_px: Result<Vec<Point2<f64>>, String>,
    /// The cloud.
    pub cloud: PointCloud,
}

/// What the preparation of one pose found.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedPose {
    /// The pose for the estimation.
    pub pose: ExtrinsicPose,
    /// Cloud scale applied: 1 (metres) or 0.001 (millimetres).
    pub scale: f64,
    /// How the edge points were found.
    pub edge_order: ScanOrder,
    /// Indices of the board points in the cloud.
    pub board_indices: Vec<usize>,
}

/// The outcome: the estimate, the prepared poses (for reports), notes.
#[derive(Clone, Debug)]
pub struct LidarCalibration {
    /// The estimate (its quality lists every dropped pose, not found ones included).
    pub solution: ExtrinsicSolution,
    /// The poses used or dropped for disagreeing, prepared.
    pub prepared: Vec<PreparedPose>,
}

fn valid_median_range(cloud: &PointCloud) -> f64 {
    let r: Vec<f64> = cloud
        .xyz_m()
        .iter()
        .map(|p| {
            f64::from(p[0])
                .hypot(f64::from(p[1]))
                .hypot(f64::from(p[2]))
        })
        .filter(|r| r.is_finite() && *r > 0.0)
        .collect();
    crate::stats::median(&r).unwrap_or(0.0)
}

/// An extrinsic guiding the board search, and how far it may be trusted.
#[derive(Clone, Copy)]
struct Guide<'a> {
    left_from_lidar: &'a Transform<Left, Lidar>,
    /// A coarse start (a given `--initial` or the consensus), not an estimate.
    coarse: bool,
}

fn prior_for(
    board: &BoardSpec,
    left_from_board: &Transform<Left, crate::geom::Board>,
    guide: Guide<'_>,
) -> BoardPrior {
    let left_from_lidar = guide.left_from_lidar;
    let o = board.outline_board_m();
    let centre_board = Point3::from((o[0].coords + o[2].coords) / 2.0);
    let lidar_from_board = left_from_lidar.inverse() * *left_from_board;
    BoardPrior {
        centre_m: lidar_from_board.transform_point(&centre_board),
        normal: lidar_from_board.transform_vector(&Vector3::z()),
        radius_m: {
            let [w, h] = board.backing_or_pattern_m();
            w.hypot(h) / 2.0 + 0.4
        },
        // The camera's view predicts the whole outline; the margin covers the prediction's
        // error (centimetres and a degree from a coarse start, millimetres from an estimate)
        // and the mixed returns at the board's border. Arms, hands and stands beyond it are cut
        // off; within it they would make the board look too large.
        outline_m: Some(o.map(|c| lidar_from_board.transform_point(&c))),
        outline_margin_m: {
            let range = lidar_from_board.translation_m().norm();
            if guide.coarse {
                0.08 + 0.02 * range
            } else {
                0.03 + 0.005 * range
            }
        },
    }
}

/// What is computed once per pose: the camera's board pose and the cloud's rings.
struct PoseSetup {
    view: Result<BoardViewPose, DroppedPose>,
    /// The cloud with recovered rings, when it had none.
    with_rings: Option<PointCloud>,
    sampling: Option<RingSampling>,
}

impl PoseSetup {
    fn cloud<'a>(&'a self, input: &'a LidarCalibInput) -> &'a PointCloud {
        self.with_rings.as_ref().unwrap_or(&input.cloud)
    }
}

fn setup(camera: &CameraModel, board: &BoardSpec, input: &LidarCalibInput) -> PoseSetup {
    let drop = |message: String| DroppedPose {
        name: input.name.clone(),
        reason: DropReason::NoCorners,
        message,
    };
    let view = input
        .corners_px
        .as_ref()
        .map_err(|m| drop(m.clone()))
        .and_then(|c| board_pose_from_corners(camera, board, c).map_err(|e| drop(e.to_string())));
    let xyz = input.cloud.xyz_m();
    let (with_rings, sampling) = match input.cloud.ring() {
        Some(ring) => (None, rings_from_field(xyz, ring, 1.0)),
        None => match recover_rings(xyz, 1.0) {
            Some((ring, s)) => (input.cloud.clone().with_ring(ring).ok(), Some(s)),
            None => (None, None),
        },
    };
    PoseSetup {
        view,
        with_rings,
        sampling,
    }
}

/// Searches one pose's cloud for the board (near where `prior` predicts it); the search and
/// the scale (1, or 0.001 for a cloud in millimetres).
fn search(
    board: &BoardSpec,
    input: &LidarCalibInput,
    setup: &PoseSetup,
    view: &BoardViewPose,
    prior: Option<Guide<'_>>,
) -> (BoardSearch, f64) {
    let cloud = setup.cloud(input);
    let scan = setup
        .sampling
        .as_ref()
        .and_then(|s| cloud.ring().map(|ring| RingScan { ring, sampling: s }));
    let cfg = BoardSearchConfig {
        // Dense (rosette) clouds need no bridging across empty cells.
        bridge_cells: if scan.is_some() { 3 } else { 1 },
        ..BoardSearchConfig::default()
    };
    let bp = prior.map(|p| prior_for(board, &view.left_from_board, p));
    let found = find_board(cloud.xyz_m(), 1.0, board, bp.as_ref(), scan.as_ref(), &cfg);
    if found.board.is_none() && valid_median_range(cloud) > 30.0 {
        let mm = find_board(cloud.xyz_m(), 1e-3, board, bp.as_ref(), scan.as_ref(), &cfg);
        if mm.board.is_some() {
            return (mm, 1e-3);
        }
    }
    (found, 1.0)
}

fn not_found(
    board: &BoardSpec,
    input: &LidarCalibInput,
    s: &BoardSearch,
    near: bool,
) -> DroppedPose {
    let [w, h] = board.backing_or_pattern_m();
    DroppedPose {
        name: input.name.clone(),
        reason: DropReason::BoardNotFound,
        message: format!(
            "no planar patch of the board's size ({w:.2} x {h:.2} m) in {} points{}; patches refused: {}",
            input.cloud.len(),
            if near { " near the expected place" } else { "" },
            if s.refused.is_empty() {
                "none".into()
            } else {
                s.refused.join("; ")
            }
        ),
    }
}

/// Prepares one pose with the board found: its edges, rectangle and plane points.
fn finish(
    board: &BoardSpec,
    input: &LidarCalibInput,
    cloud: &PointCloud,
    view: &BoardViewPose,
    found: LidarBoard,
    scale: f64,
) -> Result<PreparedPose, DroppedPose> {
    let corners = input.corners_px.as_ref().map_err(|m| DroppedPose {
        name: input.name.clone(),
        reason: DropReason::NoCorners,
        message: m.clone(),
    })?;
    let off_plane = (5.0 * found.plane_rms_m).max(0.1);
    let edges = board_edge_points(cloud, &found, scale, off_plane);
    let flat: Vec<Point2<f64>> = edges
        .points_m
        .iter()
        .map(|q| to_2d(&found.plane, &q.coords))
        .collect();
    let size = {
        let [w, h] = board.backing_or_pattern_m();
        [w.max(h), w.min(h)]
    };
    let start = Rect2 { size, ..found.rect };
    let lidar_corners_m = (flat.len() >= 8)
        .then(|| fit_rect(&flat, size, &start, 0.005).ok())
        .flatten()
        .map(|(r, _)| r.corners().map(|c| to_3d(&found.plane, &c)));
    // Points near the outline are left out of the plane: mixed returns (the beam's footprint
    // half on the board, half on what is behind) sit there, biased behind the board.
    let margin = 0.03 + 0.003 * found.centre_m().coords.norm();
    let pts: Vec<Point3<f64>> = found
        .indices
        .iter()
        .filter_map(|&i| cloud.xyz_m().get(i))
        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale)
        .filter(|p| {
            found.plane.ray_intersection(&p.coords).is_some_and(|q| {
                found.rect.side_distance(&to_2d(&found.plane, &q.coords)).0 < -margin
            })
        })
        .collect();
    if pts.len() < MIN_INTERIOR_POINTS {
        return Err(DroppedPose {
            name: input.name.clone(),
            reason: DropReason::BoardNotFound,
            message: format!(
                "the board patch has {} points, {} of them away from its border ({MIN_INTERIOR_POINTS} needed for its plane)",
                found.indices.len(),
                pts.len()
            ),
        });
    }
    let stride = pts.len().div_ceil(MAX_PLANE_POINTS).max(1);
    let plane_points_m = pts.into_iter().step_by(stride).collect();
    Ok(PreparedPose {
        pose: ExtrinsicPose {
            name: input.name.clone(),
            view: view.clone(),
            observation: PoseObservation {
                corners_px: corners.clone(),
                plane_points_m,
                edge_points_m: edges.points_m,
            },
            lidar_corners_m,
        },
        scale,
        edge_order: edges.order,
        board_indices: found.indices,
    })
}

/// Prepares one pose with its board searched for near where `prior` predicts it (anywhere
/// without one); `Err` is the pose dropped and why.
fn prepare(
    board: &BoardSpec,
    input: &LidarCalibInput,
    setup: &PoseSetup,
    prior: Option<Guide<'_>>,
) -> Result<PreparedPose, DroppedPose> {
    let view = setup.view.as_ref().map_err(Clone::clone)?;
    let (s, scale) = search(board, input, setup, view, prior);
    let Some(found) = s.board.clone() else {
        return Err(not_found(board, input, &s, prior.is_some()));
    };
    finish(board, input, setup.cloud(input), view, found, scale)
}

fn prepare_all(
    board: &BoardSpec,
    inputs: &[LidarCalibInput],
    setups: &[PoseSetup],
    prior: Option<Guide<'_>>,
) -> (Vec<PreparedPose>, Vec<DroppedPose>) {
    let results: Vec<Result<PreparedPose, DroppedPose>> = inputs
        .par_iter()
        .zip(setups)
        .map(|(input, s)| prepare(board, input, s, prior))
        .collect();
    let mut ok = Vec::new();
    let mut dropped = Vec::new();
    for r in results {
        match r {
            Ok(p) => ok.push(p),
            Err(d) => dropped.push(d),
        }
    }
    (ok, dropped)
}

/// The start without a prior: blind searches in every pose, then the consensus of their
/// candidates with the camera's board poses.
fn blind_start(
    board: &BoardSpec,
    inputs: &[LidarCalibInput],
    setups: &[PoseSetup],
) -> Result<Transform<Left, Lidar>, LidarCalibError> {
    let searched: Vec<Option<(BoardSearch, f64)>> = inputs
        .par_iter()
        .zip(setups)
        .map(|(input, s)| {
            let view = s.view.as_ref().ok()?;
            Some(search(board, input, s, view, None))
        })
        .collect();
    let o = board.outline_board_m();
    let centre_board = Point3::from((o[0].coords + o[2].coords) / 2.0);
    let mut poses = Vec::new();
    let mut refused = Vec::new();
    for ((found, s), input) in searched.iter().zip(setups).zip(inputs) {
        let (Some((search, _)), Ok(view)) = (found, &s.view) else {
            continue;
        };
        let t = view.left_from_board;
        let Some(camera_plane) =
            Plane::through(&t.translation_m(), &t.transform_vector(&Vector3::z()))
        else {
            continue;
        };
        let candidates: Vec<(Plane, Point3<f64>)> = search
            .board
            .iter()
            .chain(&search.other_candidates)
            .map(|b| (b.plane, b.centre_m()))
            .collect();
        if candidates.is_empty() && refused.len() < 3 {
            refused.push(not_found(board, input, search, false).message);
        }
        poses.push(ConsensusPose {
            camera_plane,
            camera_centre_m: t.transform_point(&centre_board),
            candidates,
        });
    }
    let with = poses.iter().filter(|p| !p.candidates.is_empty()).count();
    if with < 3 {
        let [w, h] = board.backing_or_pattern_m();
        return Err(LidarCalibError::BoardNotFound {
            found: with,
            poses: poses.len(),
            width_m: w,
            height_m: h,
            examples: refused.join(" | "),
        });
    }
    // Near-parallel boards determine no extrinsic, whichever candidates are right.
    let normals: Vec<Vector3<f64>> = poses
        .iter()
        .filter(|p| !p.candidates.is_empty())
        .map(|p| p.camera_plane.normal)
        .collect();
    check_normal_spread(&normals)?;
    let c = pose_consensus(&poses, &ConsensusConfig::default());
    match c {
        Some(c) if c.agreeing() >= 3 => Ok(c.left_from_lidar),
        c => Err(LidarCalibError::NoConsensus {
            agreeing: c.map_or(0, |c| c.agreeing()),
            with_board: with,
        }),
    }
}

/// Calibrates `left_from_lidar`. `initial`: a coarse prior (the board is searched for within
/// about half a metre of where it predicts); without one the start is the poses' consensus.
///
/// # Errors
/// As [`estimate_left_from_lidar`]; [`LidarCalibError::BoardNotFound`] when fewer than 3 poses'
/// clouds hold a board-sized patch, [`LidarCalibError::NoConsensus`] when fewer than 3 poses
/// agree on an extrinsic, [`LidarCalibError::TooFewPoses`] when fewer than 3 poses have both
/// the corners and the LiDAR board.
pub fn calibrate_lidar(
    camera: &CameraModel,
    board: &BoardSpec,
    inputs: &[LidarCalibInput],
    initial: Option<&Transform<Left, Lidar>>,
    opts: &ExtrinsicOptions,
) -> Result<LidarCalibration, LidarCalibError> {
    // The LiDAR sees the backing board, not the pattern: its size must be given.
    board.backing_m("calib lidar")?;
    let setups: Vec<PoseSetup> = inputs
        .par_iter()
        .map(|input| setup(camera, board, input))
        .collect();
    let start = match initial {
        Some(t) => *t,
        None => blind_start(board, inputs, &setups)?,
    };
    let too_few = |n: usize| LidarCalibError::TooFewPoses {
        found: n,
        needed: 3,
    };
    // The first estimate only serves the second search: no uncertainty yet.
    let first_opts = ExtrinsicOptions {
        folds: 0,
        jackknife: false,
        ..opts.clone()
    };
    let coarse = Guide {
        left_from_lidar: &start,
        coarse: true,
    };
    let (prepared, _) = prepare_all(board, inputs, &setups, Some(coarse));
    if prepared.len() < 3 {
        return Err(too_few(prepared.len()));
    }
    let poses: Vec<ExtrinsicPose> = prepared.iter().map(|p| p.pose.clone()).collect();
    let first = estimate_left_from_lidar(camera, board, &poses, &first_opts)?;
    let fine = Guide {
        left_from_lidar: &first.left_from_lidar,
        coarse: false,
    };
    let (prepared, dropped) = prepare_all(board, inputs, &setups, Some(fine));
    if prepared.len() < 3 {
        return Err(too_few(prepared.len()));
    }
    let poses: Vec<ExtrinsicPose> = prepared.iter().map(|p| p.pose.clone()).collect();
    let mut solution = estimate_left_from_lidar(camera, board, &poses, opts)?;
    let recovered: Vec<&str> = inputs
        .iter()
        .zip(&setups)
        .filter(|(_, s)| s.sampling.as_ref().is_some_and(|r| r.recovered))
        .map(|(i, _)| i.name.as_str())
        .collect();
    if !recovered.is_empty() {
        solution.quality.notes.push(format!(
            "rings recovered from elevation angles (the cloud has no ring field) in {} of {} poses",
            recovered.len(),
            inputs.len()
        ));
    }
    let scaled: Vec<&str> = prepared
        .iter()
        .filter(|p| p.scale != 1.0)
        .map(|p| p.pose.name.as_str())
        .collect();
    if !scaled.is_empty() {
        solution.quality.notes.push(format!(
            "cloud in millimetres (recognised from the board's size), scaled by 0.001: {}",
            scaled.join(", ")
        ));
    }
    let mut all = dropped;
    all.append(&mut solution.quality.dropped);
    solution.quality.dropped = all;
    Ok(LidarCalibration { solution, prepared })
}
