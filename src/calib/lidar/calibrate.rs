//! The whole LiDAR–camera calibration from per-pose inputs (image corners, LiDAR cloud): the
//! camera's board pose, the board found in the cloud (metres, or millimetres recognised from
//! the board's size), its edges and rectangle, then the estimate. Without a prior the search
//! runs twice: blind, then with the first estimate's prediction of each board (cross-pose
//! consistency: the candidate each pose's camera view predicts is taken, and boards missed
//! blind are searched for where they must be).

use nalgebra::{Point2, Point3, Vector3};

use super::board_edges::{ScanOrder, board_edge_points};
use super::board_rect::{Rect2, fit_rect};
use super::board_search::{BoardPrior, BoardSearchConfig, find_board, to_2d, to_3d};
use super::error::LidarCalibError;
use super::extrinsic::{
    DroppedPose, ExtrinsicOptions, ExtrinsicPose, ExtrinsicSolution, estimate_left_from_lidar,
};
use super::extrinsic_problem::PoseObservation;
use super::report_codes::DropReason;
use super::view_pose::board_pose_from_corners;
use crate::calib::board::BoardSpec;
use crate::camera::CameraModel;
use crate::cloud::PointCloud;
use crate::geom::{Left, Lidar, Transform};

/// Most LiDAR board points per pose given to the solver (a deterministic stride keeps them
/// spread over the board).
pub const MAX_PLANE_POINTS: usize = 4000;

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

fn prior_for(
    board: &BoardSpec,
    left_from_board: &Transform<Left, crate::geom::Board>,
    left_from_lidar: &Transform<Left, Lidar>,
) -> BoardPrior {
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
    }
}

/// Prepares one pose; `Err` is the pose dropped and why.
fn prepare(
    camera: &CameraModel,
    board: &BoardSpec,
    input: &LidarCalibInput,
    prior: Option<&Transform<Left, Lidar>>,
) -> Result<PreparedPose, DroppedPose> {
    let drop = |reason: DropReason, message: String| DroppedPose {
        name: input.name.clone(),
        reason,
        message,
    };
    let corners = input
        .corners_px
        .as_ref()
        .map_err(|m| drop(DropReason::NoCorners, m.clone()))?;
    let view = board_pose_from_corners(camera, board, corners)
        .map_err(|e| drop(DropReason::NoCorners, e.to_string()))?;
    let rings = cloud_has_rings(&input.cloud);
    let cfg = BoardSearchConfig {
        ring_gap_rad: rings.then_some(0.045),
        // Dense (rosette) clouds need no bridging across empty cells; rings are a few cells
        // apart.
        bridge_cells: if rings { 3 } else { 1 },
        ..BoardSearchConfig::default()
    };
    let bp = prior.map(|p| prior_for(board, &view.left_from_board, p));
    let mut scale = 1.0;
    let mut search = find_board(input.cloud.xyz_m(), scale, board, bp.as_ref(), &cfg);
    if search.board.is_none() && valid_median_range(&input.cloud) > 30.0 {
        let mm = find_board(input.cloud.xyz_m(), 1e-3, board, bp.as_ref(), &cfg);
        if mm.board.is_some() {
            scale = 1e-3;
            search = mm;
        }
    }
    let backing = board.backing_or_pattern_m();
    let Some(found) = search.board else {
        return Err(drop(
            DropReason::BoardNotFound,
            format!(
                "no planar patch of the board's size ({:.2} x {:.2} m) in {} points{}; patches refused: {}",
                backing[0],
                backing[1],
                input.cloud.len(),
                if prior.is_some() {
                    " near the expected place"
                } else {
                    ""
                },
                if search.refused.is_empty() {
                    "none".into()
                } else {
                    search.refused.join("; ")
                }
            ),
        ));
    };
    let off_plane = (5.0 * found.plane_rms_m).max(0.1);
    let edges = board_edge_points(&input.cloud, &found, scale, off_plane);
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
        .filter_map(|&i| input.cloud.xyz_m().get(i))
        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale)
        .filter(|p| {
            found.plane.ray_intersection(&p.coords).is_some_and(|q| {
                found.rect.side_distance(&to_2d(&found.plane, &q.coords)).0 < -margin
            })
        })
        .collect();
    let stride = pts.len().div_ceil(MAX_PLANE_POINTS).max(1);
    let plane_points_m = pts.into_iter().step_by(stride).collect();
    Ok(PreparedPose {
        pose: ExtrinsicPose {
            name: input.name.clone(),
            view,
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

/// True when the cloud has at least 4 distinct rings.
fn cloud_has_rings(cloud: &PointCloud) -> bool {
    cloud.ring().is_some_and(|r| {
        let set: std::collections::BTreeSet<u16> = r.iter().copied().collect();
        set.len() >= 4
    })
}

fn prepare_all(
    camera: &CameraModel,
    board: &BoardSpec,
    inputs: &[LidarCalibInput],
    prior: Option<&Transform<Left, Lidar>>,
) -> (Vec<PreparedPose>, Vec<DroppedPose>) {
    let mut ok = Vec::new();
    let mut dropped = Vec::new();
    for input in inputs {
        match prepare(camera, board, input, prior) {
            Ok(p) => ok.push(p),
            Err(d) => dropped.push(d),
        }
    }
    (ok, dropped)
}

/// Calibrates `left_from_lidar`. `initial`: a coarse prior (the board is searched for within
/// about half a metre of where it predicts).
///
/// # Errors
/// As [`estimate_left_from_lidar`]; [`LidarCalibError::TooFewPoses`] when fewer than 3 poses
/// have both the corners and the LiDAR board.
pub fn calibrate_lidar(
    camera: &CameraModel,
    board: &BoardSpec,
    inputs: &[LidarCalibInput],
    initial: Option<&Transform<Left, Lidar>>,
    opts: &ExtrinsicOptions,
) -> Result<LidarCalibration, LidarCalibError> {
    let (mut prepared, mut dropped) = prepare_all(camera, board, inputs, initial);
    let too_few = |n: usize| LidarCalibError::TooFewPoses {
        found: n,
        needed: 3,
    };
    if prepared.len() < 3 {
        return Err(too_few(prepared.len()));
    }
    let poses: Vec<ExtrinsicPose> = prepared.iter().map(|p| p.pose.clone()).collect();
    // Without a prior, the first estimate only serves the second search: no uncertainty yet.
    let first_opts = if initial.is_none() {
        ExtrinsicOptions {
            folds: 0,
            jackknife: false,
            ..opts.clone()
        }
    } else {
        opts.clone()
    };
    let mut solution = estimate_left_from_lidar(camera, board, &poses, &first_opts)?;
    if initial.is_none() {
        let first = solution.left_from_lidar;
        let (again, dropped2) = prepare_all(camera, board, inputs, Some(&first));
        if again.len() >= 3 {
            let poses: Vec<ExtrinsicPose> = again.iter().map(|p| p.pose.clone()).collect();
            solution = estimate_left_from_lidar(camera, board, &poses, opts)?;
            prepared = again;
            dropped = dropped2;
        }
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
