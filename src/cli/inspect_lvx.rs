//! `lidarstereo inspect FILE.lvx`: the devices, frames, points and time span of a Livox
//! recording.

use std::path::Path;

use serde::Serialize;

use super::output;
use lidarstereo::io::IoError;
use lidarstereo::io::{LvxCounts, LvxDevice, lvx_summary};

/// `inspect` output for an LVX file (schema `lidarstereo/inspect-lvx/v1`).
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectLvx {
    /// Always `lvx`.
    pub kind: &'static str,
    /// `lvx` (v1.1) or `lvx2`.
    pub format: &'static str,
    /// The version bytes, dotted.
    pub version: String,
    /// Frame duration, ms.
    pub frame_duration_ms: u32,
    /// The devices.
    pub devices: Vec<InspectLvxDevice>,
    /// Frames, packages, points and their time span.
    #[serde(flatten)]
    pub counts: LvxCounts,
    /// `end − start`, seconds.
    pub duration_s: Option<f64>,
}

/// One device of an LVX file.
#[derive(Debug, Serialize, schemars::JsonSchema)]
pub struct InspectLvxDevice {
    /// Device index (v1.1) or lidar id (LVX2).
    pub id: u32,
    /// Broadcast code or serial number.
    pub lidar_code: String,
    /// Hub code.
    pub hub_code: String,
    /// Livox device type (Mid-70 = 6).
    pub device_type: u8,
    /// Whether extrinsics were enabled in the viewer (not applied to the points).
    pub extrinsic_enabled: bool,
    /// Extrinsic roll, pitch, yaw, degrees.
    pub rpy_deg: [f32; 3],
    /// Extrinsic translation, metres.
    pub xyz_m: [f32; 3],
}

impl From<&LvxDevice> for InspectLvxDevice {
    fn from(d: &LvxDevice) -> Self {
        Self {
            id: d.id,
            lidar_code: d.lidar_code.clone(),
            hub_code: d.hub_code.clone(),
            device_type: d.device_type,
            extrinsic_enabled: d.extrinsic_enabled,
            rpy_deg: d.rpy_deg,
            xyz_m: d.xyz_m,
        }
    }
}

/// The report for an `.lvx` / `.lvx2` file.
///
/// # Errors
/// As the reader reports: the file and the byte offset where it is bad.
pub fn inspect_lvx(path: &Path) -> Result<InspectLvx, IoError> {
    let s = lvx_summary(path)?;
    let v = s.header.version_bytes;
    Ok(InspectLvx {
        kind: "lvx",
        format: s.header.version.name(),
        version: format!("{}.{}.{}.{}", v[0], v[1], v[2], v[3]),
        frame_duration_ms: s.header.frame_duration_ms,
        devices: s
            .header
            .devices
            .iter()
            .map(InspectLvxDevice::from)
            .collect(),
        counts: s.counts.clone(),
        duration_s: s
            .counts
            .start_ns
            .zip(s.counts.end_ns)
            .map(|(a, b)| b.saturating_sub(a) as f64 * 1e-9),
    })
}

/// Prints the report as a table.
pub fn print_lvx(r: &InspectLvx, path: &Path) {
    output::line(&format!(
        "{}: Livox {} (version {}), {} devices, {} frames of {} ms",
        path.display(),
        r.format,
        r.version,
        r.devices.len(),
        r.counts.frames,
        r.frame_duration_ms
    ));
    for d in &r.devices {
        output::line(&format!(
            "  device {:<3} type {:<3} {:<18} extrinsic {}",
            d.id,
            d.device_type,
            d.lidar_code,
            if d.extrinsic_enabled { "on" } else { "off" }
        ));
    }
    output::line(&format!(
        "  {} points ({} no-returns) in {} packages, {} IMU packages",
        r.counts.points, r.counts.no_return_points, r.counts.packages, r.counts.imu_packages
    ));
    if let Some(d) = r.duration_s {
        output::line(&format!("  duration {d:.3} s"));
    }
}

/// `inspect` for `.lvx` / `.lvx2`: the table, or JSON.
///
/// # Errors
/// As [`inspect_lvx`].
pub fn run_lvx(path: &Path, json: bool) -> anyhow::Result<()> {
    use anyhow::Context;
    let report = inspect_lvx(path).context("inspect")?;
    if json {
        output::json(&report)?;
    } else {
        print_lvx(&report, path);
    }
    Ok(())
}
