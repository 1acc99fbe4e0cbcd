//! The Livox ROS drivers' `CustomMsg` (`livox_ros_driver/CustomMsg`,
//! `livox_interfaces/msg/CustomMsg`, `livox_ros_driver2/msg/CustomMsg`) → [`PointCloud`] with
//! per-point time (`offset_time`, ns after `timebase`) and ring (= `line`).

use super::MsgError;
use super::value::{MsgHeader, Value};
use crate::cloud::PointCloud;

/// A decoded CustomMsg.
#[derive(Debug, Clone, PartialEq)]
pub struct LivoxScan {
    /// The message header.
    pub header: MsgHeader,
    /// Time of the first point, ns (the driver's clock).
    pub timebase_ns: u64,
    /// The LiDAR's index on the driver.
    pub lidar_id: u8,
    /// Positions (m), intensity = reflectivity, `time_s` = offset_time · 1e-9 (seconds after
    /// `timebase_ns`), ring = line.
    pub cloud: PointCloud,
    /// Each point's `tag` (return and noise flags).
    pub tag: Vec<u8>,
}

/// Decodes a CustomMsg value.
///
/// # Errors
/// [`MsgError::Invalid`] when a field is missing or `point_num` differs from the points present.
pub fn livox_custom_from_msg(msg: &Value) -> Result<LivoxScan, MsgError> {
    let header = msg.header()?;
    let timebase_ns = msg.u64_of("timebase")?;
    let point_num = msg.u64_of("point_num")?;
    let lidar_id = u8::try_from(msg.u64_of("lidar_id")?)
        .map_err(|_| MsgError::Invalid("lidar_id exceeds u8".into()))?;
    let points = msg.array_of("points")?;
    if point_num != points.len() as u64 {
        return Err(MsgError::Invalid(format!(
            "point_num is {point_num} but the message holds {} points",
            points.len()
        )));
    }
    let n = points.len();
    let (mut xyz, mut refl, mut time, mut ring, mut tag) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let f32_of = |p: &Value, name: &str| -> Result<f32, String> {
        match p.field(name)? {
            Value::F32(v) => Ok(*v),
            other => other.as_f64().map(|v| v as f32),
        }
    };
    for (i, p) in points.iter().enumerate() {
        let one = || -> Result<_, String> {
            Ok((
                [f32_of(p, "x")?, f32_of(p, "y")?, f32_of(p, "z")?],
                p.u64_of("reflectivity")? as f32,
                p.u64_of("offset_time")? as f64 * 1e-9,
                u16::try_from(p.u64_of("line")?).map_err(|_| "line exceeds u16".to_string())?,
                u8::try_from(p.u64_of("tag")?).map_err(|_| "tag exceeds u8".to_string())?,
            ))
        };
        let (x, r, t, l, g) = one().map_err(|e| MsgError::Invalid(format!("point {i}: {e}")))?;
        xyz.push(x);
        refl.push(r);
        time.push(t);
        ring.push(l);
        tag.push(g);
    }
    let w = u32::try_from(n).map_err(|_| MsgError::Invalid("too many points".into()))?;
    let cloud = PointCloud::try_new(xyz, Some(refl), Some(time), Some(ring), w, 1)
        .map_err(|e| MsgError::Invalid(e.to_string()))?;
    Ok(LivoxScan {
        header,
        timebase_ns,
        lidar_id,
        cloud,
        tag,
    })
}
