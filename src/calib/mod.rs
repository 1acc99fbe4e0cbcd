//! Calibration: boards, and (in later work) board detection, mono/stereo calibration and
//! LiDAR–camera extrinsics.

mod board;

pub use board::{BOARD_SCHEMA, BoardError, BoardKind, BoardSpec};
