//! Camera models (pinhole + Brown–Conrady / rational, fisheye Kannala–Brandt), the stereo rig
//! and its rectification.

mod model;
mod rig;

pub use model::{CameraModel, Distortion, ModelKind};
pub use rig::{Rectification, Rig, RigQuality};
