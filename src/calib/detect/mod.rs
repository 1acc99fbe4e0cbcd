//! Checkerboard corner detection: a saddle response at two scales, a ring test, sub-pixel
//! refinement, grid growth from seeds, whole-board checks and the canonical corner order.

mod checkerboard;
mod corner_refine;
mod corner_response;
mod corner_ring;
mod detect_config;
mod detect_error;
mod grid_check;
mod grid_grow;
mod grid_order;
mod symmetry;

pub use checkerboard::{
    BoardDetection, CornerQuality, detect_checkerboard, detect_checkerboard_f32,
};
pub use detect_config::DetectConfig;
pub use detect_error::DetectError;
