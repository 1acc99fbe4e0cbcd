//! lidarstereo: LiDAR + stereo-camera field captures turned into ground truth people can trust.
//!
//! It calibrates the rig, builds stereo training sets from LiDAR, and scores stereo models,
//! fruit detectors and 3D fruit localisation. The command-line tool is a thin shell over this
//! library; every algorithm takes values and returns values, and only [`io`] touches bytes.
//!
//! # Conventions
//!
//! **Frames.** A transform is named `dst_from_src`: `left_from_lidar` maps a point expressed in
//! the LiDAR frame into the left camera frame, `right_from_left` maps left-camera points into the
//! right camera. In code the frames are types ([`geom::Transform<To, From>`]), so
//! `left_from_lidar * lidar_from_board` compiles and `lidar_from_board * left_from_lidar` does
//! not. The same names are used in JSON files and docs.
//!
//! **Camera frame.** x right, y down, z forward (optical axis). The LiDAR frame is the sensor's
//! own (Livox: x forward, y left, z up).
//!
//! **Pixels.** Pixel coordinates are `(u, v) = (x, y)`: u grows to the right, v downwards.
//! Pixel `(0, 0)` is the *centre* of the top-left pixel, as in OpenCV and mrcal, so an image of
//! `width × height` pixels covers `u ∈ [-0.5, width - 0.5]`. Image sizes are written
//! `width × height`; buffers are stored row-major and indexed `(x, y)` in the API.
//!
//! **Units.** SI everywhere in files and APIs: metres, radians, seconds. Identifiers carry the
//! unit where it is not obvious: `_m`, `_mm`, `_px`, `_deg`, `_rad`, `_s`, `_ns`. Reports show
//! millimetres and pixels where people think in them, and say so in the field name.
//!
//! **Rotations.** Stored as 3×3 matrices written as rows (`rotation: [[r00, r01, r02], …]`).
//! Conversions ([`geom::rotation`]): Rodrigues vector (axis × angle in radians, OpenCV's `rvec`),
//! unit quaternion (`w, x, y, z` in the API; ROS files use `x, y, z, w` and say so), and
//! roll-pitch-yaw in radians with `R = Rz(yaw) · Ry(pitch) · Rx(roll)` (ROS/URDF, fixed axes
//! x-y-z). Matrices read from files are checked for orthonormality and projected onto the
//! nearest rotation (SVD), as OpenCV does when it converts them to a Rodrigues vector.
//!
//! **Disparity.** In pixels, positive, `d = fx · B / z` in the rectified left frame; an invalid
//! pixel is `NaN` in memory, `0` in a KITTI 16-bit PNG and `+inf` in a PFM.
//!
//! **Boards.** `cols × rows` count inner corners, as OpenCV does (`9x6` for OpenCV's sample).
//!
//! **Files.** Every file written carries `"schema": "lidarstereo/<kind>/v1"` and provenance
//! (tool version, command line, input hashes); outputs are deterministic.

pub mod calib;
pub mod camera;
pub mod capture;
pub mod cloud;
pub mod dataset;
pub mod detect;
pub mod eval;
pub mod geom;
pub mod image;
pub mod io;
pub mod locate;
pub mod project;
pub mod runner;
pub mod solve;
pub mod stats;
pub mod stereo;
pub mod synth;
