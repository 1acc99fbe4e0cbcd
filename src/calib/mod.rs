//! Calibration: boards; `detect/`, the checkerboard corner detector; `camera/`, the closed-form
//! start (homographies, Zhang) and the mono and stereo Levenberg–Marquardt refinement;
//! `lidar/`, the board found in LiDAR clouds and the LiDAR–camera extrinsic
//! `left_from_lidar`; and the projection difference of two camera models. The submodules are
//! private: the public paths are the ones re-exported here.

mod board;
mod camera;
mod compare;
mod detect;
mod lidar;

pub use crate::image::GrayF32;
pub use board::{BOARD_SCHEMA, BoardError, BoardKind, BoardSpec};
pub use camera::{
    CalibConfig, CalibError, CalibFixes, CalibInitError, CornerOutlier, IntrinsicsStd, MIN_VIEWS,
    MonoCalibration, StereoCalibError, StereoCalibration, StereoViewQuality, ViewPose,
    ZhangIntrinsics, calibrate_mono, calibrate_stereo, homography_from_plane, projection_std_px,
    refine_view_pose, zhang_intrinsics, zhang_pose,
};
pub use compare::{CompareOptions, ProjectionDiff, projection_diff};
pub use detect::{
    BoardDetection, CornerQuality, DetectConfig, DetectError, detect_checkerboard,
    detect_checkerboard_f32,
};
pub use lidar::{
    BoardEdges, BoardPrior, BoardSearch, BoardSearchConfig, BoardViewPose, Consensus,
    ConsensusConfig, ConsensusPose, CornerPair, CrossValidation, DropReason, DroppedPose,
    ExtrinsicOptions, ExtrinsicPose, ExtrinsicQuality, ExtrinsicSolution, FoldResult, GateFailure,
    LidarBoard, LidarCalibError, LidarCalibInput, LidarCalibration, LidarGate, MAX_PLANE_POINTS,
    MIN_NORMAL_SPREAD_EIGENVALUE, NoiseLevels, NoiseReport, Plane, PoseObservation, PoseResidual,
    PreparedPose, Rect2, RingSampling, RingScan, ScanOrder, StdSource, StereoCheck,
    board_edge_points, board_pose_from_corners, calibrate_lidar, check_gates, check_normal_spread,
    closed_form_left_from_lidar, estimate_left_from_lidar, find_board, fit_plane, fit_rect,
    min_area_rect, pose_consensus, ransac_plane, recover_rings, rings_from_field, stereo_check,
    to_2d, to_3d,
};
