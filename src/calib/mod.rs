//! Calibration: boards, checkerboard detection, the closed-form camera start (homographies,
//! Zhang), and (in later work) mono/stereo refinement and LiDAR–camera extrinsics.

mod board;
mod compare;
mod corner_refine;
mod corner_response;
mod corner_ring;
mod detect;
mod detect_config;
mod detect_error;
mod gray_image;
mod grid_check;
mod grid_grow;
mod grid_order;
mod homography;
mod init_error;
mod lidar_board_edges;
mod lidar_board_plane;
mod lidar_board_rect;
mod lidar_board_search;
mod lidar_calibrate;
mod lidar_error;
mod lidar_extrinsic;
mod lidar_extrinsic_init;
mod lidar_extrinsic_problem;
mod lidar_view_pose;
mod mono_calibrate;
mod mono_config;
mod mono_error;
mod mono_problem;
mod mono_result;
mod mono_solve;
mod stereo_calibrate;
mod stereo_epipolar;
mod stereo_result;
mod view_pose;
mod zhang;

pub use board::{BOARD_SCHEMA, BoardError, BoardKind, BoardSpec};
pub use compare::{CompareOptions, ProjectionDiff, projection_diff};
pub use detect::{BoardDetection, CornerQuality, detect_checkerboard, detect_checkerboard_f32};
pub use detect_config::DetectConfig;
pub use detect_error::DetectError;
pub use gray_image::GrayF32;
pub use homography::homography_from_plane;
pub use init_error::CalibInitError;
pub use lidar_board_edges::{BoardEdges, ScanOrder, board_edge_points};
pub use lidar_board_plane::{Plane, fit_plane, ransac_plane};
pub use lidar_board_rect::{Rect2, fit_rect, min_area_rect};
pub use lidar_board_search::{
    BoardPrior, BoardSearch, BoardSearchConfig, LidarBoard, find_board, to_2d, to_3d,
};
pub use lidar_calibrate::{
    LidarCalibInput, LidarCalibration, MAX_PLANE_POINTS, PreparedPose, calibrate_lidar,
};
pub use lidar_error::LidarCalibError;
pub use lidar_extrinsic::{
    CrossValidation, DroppedPose, ExtrinsicOptions, ExtrinsicPose, ExtrinsicQuality,
    ExtrinsicSolution, FoldResult, NoiseReport, PoseResidual, estimate_left_from_lidar,
};
pub use lidar_extrinsic_init::{
    MIN_NORMAL_SPREAD_EIGENVALUE, check_normal_spread, closed_form_left_from_lidar,
};
pub use lidar_extrinsic_problem::{NoiseLevels, PoseObservation};
pub use lidar_view_pose::{BoardViewPose, board_pose_from_corners};
pub use mono_calibrate::{MIN_VIEWS, calibrate_mono};
pub use mono_config::{CalibConfig, CalibFixes};
pub use mono_error::CalibError;
pub use mono_result::{CornerOutlier, IntrinsicsStd, MonoCalibration, projection_std_px};
pub use stereo_calibrate::{StereoCalibError, calibrate_stereo};
pub use stereo_result::{StereoCalibration, StereoViewQuality};
pub use view_pose::{ViewPose, refine_view_pose};
pub use zhang::{ZhangIntrinsics, zhang_intrinsics, zhang_pose};
