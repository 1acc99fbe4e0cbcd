//! `sensor_msgs/CameraInfo` → the camera_info record the YAML reader gives ([`RosCameraInfo`]:
//! K, D, R, P) and the [`CameraModel`] it describes, so that `rig_from_ros_pair` turns a left and
//! right message into a stereo rig exactly as it does two YAML files.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};

use super::MsgError;
use super::value::{MsgHeader, Value};
use crate::camera::CameraModel;
use crate::io::{RosCameraInfo, rig_from_ros_single};

/// A decoded CameraInfo message.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfoMsg {
    /// The message header.
    pub header: MsgHeader,
    /// K, D, R, P as the message holds them (`source` = the recording, `camera_name` = the
    /// topic).
    pub info: RosCameraInfo,
    /// The camera K and D describe; `None` when the camera is uncalibrated (`K[0] = 0`).
    pub camera: Option<CameraModel>,
}

fn fixed<const N: usize>(msg: &Value, names: [&str; 2]) -> Result<[f64; N], MsgError> {
    let name = if msg.field(names[0]).is_ok() {
        names[0]
    } else {
        names[1]
    };
    let v = msg.f64s_of(name)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| MsgError::Invalid(format!("`{name}` has {} values, expected {N}", v.len())))
}

/// Decodes a CameraInfo message value (ROS 2 `k d r p` or ROS 1 `K D R P`); `source` and
/// `topic` are recorded in the result for later error messages.
///
/// # Errors
/// [`MsgError::Invalid`] when a matrix has the wrong size or K and D do not make a camera.
pub fn camera_info_from_msg(
    msg: &Value,
    source: &Path,
    topic: &str,
) -> Result<CameraInfoMsg, MsgError> {
    let header = msg.header()?;
    let k: [f64; 9] = fixed(msg, ["k", "K"])?;
    let r: [f64; 9] = fixed(msg, ["r", "R"])?;
    let p: [f64; 12] = fixed(msg, ["p", "P"])?;
    let d = msg.f64s_of(if msg.field("d").is_ok() { "d" } else { "D" })?;
    let model = msg.str_of("distortion_model")?;
    let info = RosCameraInfo {
        source: source.to_path_buf(),
        camera_name: topic.to_string(),
        width: msg.u32_of("width")?,
        height: msg.u32_of("height")?,
        k: Matrix3::from_row_slice(&k),
        distortion_model: if model.is_empty() {
            "plumb_bob".to_string()
        } else {
            model.to_string()
        },
        d,
        r: Matrix3::from_row_slice(&r),
        p: Matrix3x4::from_row_slice(&p),
    };
    let camera = if k[0] == 0.0 {
        None
    } else {
        Some(
            rig_from_ros_single(&info)
                .map_err(|e| MsgError::Invalid(e.to_string()))?
                .left,
        )
    };
    Ok(CameraInfoMsg {
        header,
        info,
        camera,
    })
}
