//! Ring LiDARs as their datasheets describe them, and the LiDAR a calibration session uses.
//!
//! Figures, as quoted from the makers' documents:
//! - Velodyne VLP-16 (Puck) datasheet and user manual: 16 channels, vertical field +15° to −15°
//!   (2° apart), horizontal resolution 0.1–0.4° (0.2° at 10 Hz), range accuracy ±3 cm typical,
//!   range up to 100 m, beam divergence 3.0 mrad horizontal × 1.5 mrad vertical.
//! - Ouster OS1-64 datasheet: 64 channels over a 45° vertical field (+22.5° to −22.5°, uniform
//!   spacing), 512, 1024 or 2048 columns per turn at 10 or 20 Hz (1024 × 10 Hz here), range
//!   precision ±1.5–5 cm (by range and reflectivity), beam divergence 0.13° (2.3 mrad) FWHM.

use serde::{Deserialize, Serialize};

use super::ring_lidar::RingLidarConfig;

/// Which LiDAR a calibration session scans with.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum LidarModel {
    /// Livox Mid-70: the non-repetitive rosette ([`super::LidarConfig`]).
    #[default]
    Mid70,
    /// Velodyne VLP-16 ([`RingLidarConfig::vlp16`]).
    Vlp16,
    /// Ouster OS1-64 ([`RingLidarConfig::ouster_os1_64`]).
    Ouster64,
}

impl LidarModel {
    /// The ring LiDAR's configuration; `None` for the rosette.
    #[must_use]
    pub fn ring_config(self) -> Option<RingLidarConfig> {
        match self {
            Self::Mid70 => None,
            Self::Vlp16 => Some(RingLidarConfig::vlp16()),
            Self::Ouster64 => Some(RingLidarConfig::ouster_os1_64()),
        }
    }

    /// The name on the command line (`mid70`, `vlp16`, `ouster64`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Mid70 => "mid70",
            Self::Vlp16 => "vlp16",
            Self::Ouster64 => "ouster64",
        }
    }

    /// The model named `s` (as [`Self::name`] writes it).
    #[must_use]
    pub fn from_name(s: &str) -> Option<Self> {
        [Self::Mid70, Self::Vlp16, Self::Ouster64]
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
    }
}

impl RingLidarConfig {
    /// Velodyne VLP-16: one full turn at 10 Hz (1800 azimuths × 16 rings: about 24–29 k
    /// returns in a room, as a driver's one-sweep cloud). Range σ 0.015 m: the datasheet's
    /// ±3 cm typical accuracy read as 2σ. Nearest return 0.5 m (the manual warns that returns
    /// closer than about 1 m are unreliable; nothing in a session is that close).
    #[must_use]
    pub fn vlp16() -> Self {
        Self {
            rings: 16,
            elevation_deg: [-15.0, 15.0],
            azimuth_step_deg: 0.2,
            azimuth_range_deg: [-180.0, 180.0],
            sweeps: 1,
            range_sigma_m: 0.015,
            range_m: [0.5, 100.0],
            divergence_mrad: [3.0, 1.5],
            mixed_min_jump_m: 0.05,
            intensity: true,
        }
    }

    /// Ouster OS1-64 in 1024 × 10 Hz mode: one full turn (1024 columns × 64 rings, about 65 k
    /// returns in a closed room). Range σ 0.02 m: within the datasheet's ±1.5–5 cm, towards its
    /// short-range end as a room is. Divergence 2.3 mrad (0.13°) both ways.
    #[must_use]
    pub fn ouster_os1_64() -> Self {
        Self {
            rings: 64,
            elevation_deg: [-22.5, 22.5],
            azimuth_step_deg: 360.0 / 1024.0,
            azimuth_range_deg: [-180.0, 180.0],
            sweeps: 1,
            range_sigma_m: 0.02,
            range_m: [0.5, 120.0],
            divergence_mrad: [2.3, 2.3],
            mixed_min_jump_m: 0.05,
            intensity: true,
        }
    }
}
