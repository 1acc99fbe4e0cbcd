//! Camera models (pinhole + Brown–Conrady / rational, fisheye Kannala–Brandt), the stereo rig
//! and its rectification.

mod distortion;
mod error;
mod fisheye_rectify;
mod model;
mod pose_jacobian;
mod project;
mod rectify;
mod rig;
mod rig_rectify;
mod side;
mod undistort_map;
mod undistort_points;
mod unproject;

pub use distortion::DistortionJacobians;
pub use error::CameraError;
pub use fisheye_rectify::{
    estimate_new_camera_matrix_for_undistort_rectify, fisheye_stereo_rectify,
};
pub use model::{CameraModel, Distortion, ModelKind};
pub use pose_jacobian::d_point_d_pose;
pub use project::ProjectionJacobians;
pub use rectify::{PixelRect, StereoRectification, stereo_rectify};
pub use rig::{Rectification, Rig, RigQuality, q_from_projections};
pub use side::Side;
pub use undistort_map::{
    MAX_MAP_PIXELS, MapPair, map_size_fits, rectification_maps, undistort_rectify_map,
};
pub use unproject::UNPROJECT_TOL_PX;
