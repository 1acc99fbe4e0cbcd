//! Frames, rigid transforms between them and rotation representations.
//!
//! A [`Transform<To, From>`] maps points expressed in frame `From` into frame `To`; its variable
//! is named `to_from_from` (`left_from_lidar`). Composition checks the frames at compile time.

mod frames;
pub mod rotation;
mod transform;

pub use frames::{Board, Frame, Left, LeftRect, Lidar, Right, RightRect, World};
pub use rotation::RotationError;
pub use transform::Transform;
