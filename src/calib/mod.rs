//! Calibration: boards, checkerboard detection, the closed-form camera start (homographies,
//! Zhang), and (in later work) mono/stereo refinement and LiDAR–camera extrinsics.

mod board;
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
mod zhang;

pub use board::{BOARD_SCHEMA, BoardError, BoardKind, BoardSpec};
pub use detect::{BoardDetection, CornerQuality, detect_checkerboard, detect_checkerboard_f32};
pub use detect_config::DetectConfig;
pub use detect_error::DetectError;
pub use gray_image::GrayF32;
pub use homography::homography_from_plane;
pub use init_error::CalibInitError;
pub use zhang::{ZhangIntrinsics, zhang_intrinsics, zhang_pose};
