//! Synthetic captures with exact truth: a pergola kiwifruit orchard seen from below (paper 001)
//! and calibration boards, rendered through a rig's real lens models, with a Livox-style rosette
//! LiDAR (noise, tailing, wind smear) — so every later stage can be measured against truth.
//!
//! Everything is a pure function of the seed: random values come from a hash of (seed, what,
//! where) ([`hash`]) or from a ChaCha8 stream used sequentially (scene layout), never from an RNG
//! shared by threads, so the bytes are the same at any thread count.
//!
//! Scene frame: z up, ground at z = 0 ([`crate::geom::World`]). Camera images and their truth
//! are at wind time 0 (the camera's exposure); the LiDAR integrates over `[0, window_s]` while
//! leaves and fruit sway.

pub mod board_holder;
pub mod calib_room;
pub mod calib_scene;
pub mod calib_session;
mod error;
pub mod field;
pub mod hash;
pub mod labels;
pub mod lidar_effects;
pub mod lidar_rosette;
pub mod orchard;
pub mod raycast;
pub mod render_camera;
pub mod rig_size;
pub mod ring_lidar;
pub mod ring_presets;
pub mod scene;
pub mod scene_config;
pub mod shading;
pub mod shape;
pub mod texture;
pub mod truth;
pub mod writer;

pub use error::SynthError;
pub use field::{FieldCapture, FieldOptions, render_field_capture};
pub use orchard::{Orchard, build_orchard};
pub use raycast::RayHit;
pub use scene::{ObjectClass, Scene};
pub use scene_config::{Effects, LidarConfig, RenderConfig, SceneConfig, Supersample};
#[cfg(test)]
mod tests;
