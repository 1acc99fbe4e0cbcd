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
pub use mono_calibrate::{MIN_VIEWS, calibrate_mono};
pub use mono_config::{CalibConfig, CalibFixes};
pub use mono_error::CalibError;
pub use mono_result::{CornerOutlier, IntrinsicsStd, MonoCalibration, projection_std_px};
pub use stereo_calibrate::{StereoCalibError, calibrate_stereo};
pub use stereo_result::{StereoCalibration, StereoViewQuality};
pub use view_pose::{ViewPose, refine_view_pose};
pub use zhang::{ZhangIntrinsics, zhang_intrinsics, zhang_pose};
