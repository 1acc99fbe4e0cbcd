//! LiDAR–camera calibration: the board found in each cloud (plane, edges, rectangle), the
//! camera's pose of the same board, and the extrinsic `left_from_lidar` from both, with
//! dropped poses, cross-validation and noise levels reported.

mod board_edges;
mod board_plane;
mod board_rect;
mod board_search;
mod calibrate;
mod error;
mod extrinsic;
mod extrinsic_init;
mod extrinsic_problem;
mod pose_consensus;
mod quality_gate;
mod report_codes;
mod ring_sampling;
mod stereo_check;
mod view_pose;

pub use board_edges::{BoardEdges, ScanOrder, board_edge_points};
pub use board_plane::{Plane, fit_plane, ransac_plane};
pub use board_rect::{Rect2, fit_rect, min_area_rect};
pub use board_search::{
    BoardPrior, BoardSearch, BoardSearchConfig, LidarBoard, RingScan, find_board, to_2d, to_3d,
};
pub use calibrate::{
    LidarCalibInput, LidarCalibration, MAX_PLANE_POINTS, PreparedPose, calibrate_lidar,
};
pub use error::LidarCalibError;
pub use extrinsic::{
    CrossValidation, DroppedPose, ExtrinsicOptions, ExtrinsicPose, ExtrinsicQuality,
    ExtrinsicSolution, FoldResult, NoiseReport, PoseResidual, estimate_left_from_lidar,
};
pub use extrinsic_init::{
    MIN_NORMAL_SPREAD_EIGENVALUE, check_normal_spread, closed_form_left_from_lidar,
};
pub use extrinsic_problem::{NoiseLevels, PoseObservation};
pub use pose_consensus::{Consensus, ConsensusConfig, ConsensusPose, pose_consensus};
pub use quality_gate::{GateFailure, LidarGate, check_gates};
pub use report_codes::{DropReason, StdSource};
pub use ring_sampling::{RingSampling, recover_rings, rings_from_field};
pub use stereo_check::{CornerPair, StereoCheck, stereo_check};
pub use view_pose::{BoardViewPose, board_pose_from_corners};
