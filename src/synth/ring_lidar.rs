//! A spinning multi-ring LiDAR (Velodyne VLP-16-like): `rings` lasers at evenly spaced
//! elevations fire at every azimuth step; several sweeps are accumulated, each at its own
//! azimuth phase (a real sensor's firing azimuths drift from sweep to sweep). No-returns are
//! not recorded, as Velodyne drivers drop them. Points carry their ring and time.

use nalgebra::IsometryMatrix3;
use rayon::prelude::*;

use super::SynthError;
use super::hash::{hash_keys, normal_f64, stream, unit_f64};
use super::scene::Scene;
use crate::cloud::PointCloud;

/// The ring LiDAR.
#[derive(Clone, Debug, PartialEq)]
pub struct RingLidarConfig {
    /// Number of rings (16).
    pub rings: u16,
    /// Elevation of the lowest and highest ring, degrees ([−15, 15]).
    pub elevation_deg: [f64; 2],
    /// Azimuth step between firings, degrees (0.2: 10 Hz).
    pub azimuth_step_deg: f64,
    /// Azimuths scanned, degrees from the x axis (forward), counter-clockwise ([−70, 70]; the
    /// rest of the turn sees nothing the tests use).
    pub azimuth_range_deg: [f64; 2],
    /// Sweeps accumulated (10: one second at 10 Hz).
    pub sweeps: u32,
    /// Range noise standard deviation, metres (0.02).
    pub range_sigma_m: f64,
    /// Nearest and farthest returns, metres ([0.5, 100]).
    pub range_m: [f64; 2],
}

impl Default for RingLidarConfig {
    fn default() -> Self {
        Self {
            rings: 16,
            elevation_deg: [-15.0, 15.0],
            azimuth_step_deg: 0.2,
            azimuth_range_deg: [-70.0, 70.0],
            sweeps: 10,
            range_sigma_m: 0.02,
            range_m: [0.5, 100.0],
        }
    }
}

/// Scans `scene` from a ring LiDAR at `scene_from_lidar`; points in the LiDAR frame (x forward,
/// y left, z up), in firing order (sweep, azimuth, ring). `noise` switches the range noise.
///
/// # Errors
/// [`SynthError::BadConfig`] for fewer than 2 rings, a non-positive step, or more than 50
/// million firings.
pub fn scan_rings(
    scene: &Scene,
    scene_from_lidar: &IsometryMatrix3<f64>,
    cfg: &RingLidarConfig,
    noise: bool,
    seed: u64,
) -> Result<PointCloud, SynthError> {
    let span = cfg.azimuth_range_deg[1] - cfg.azimuth_range_deg[0];
    let steps = span / cfg.azimuth_step_deg;
    let firings = steps * f64::from(cfg.rings) * f64::from(cfg.sweeps);
    if cfg.rings < 2 || !(cfg.azimuth_step_deg > 0.0 && steps > 0.0 && firings <= 5e7) {
        return Err(SynthError::BadConfig {
            reason: format!(
                "ring LiDAR: {} rings, step {} deg over {span} deg, {} sweeps",
                cfg.rings, cfg.azimuth_step_deg, cfg.sweeps
            ),
        });
    }
    let steps = steps.floor() as usize;
    let rings = usize::from(cfg.rings);
    let origin = scene_from_lidar.translation.vector.into();
    let rot = scene_from_lidar.rotation;
    let total = steps * rings * cfg.sweeps as usize;
    let points: Vec<Option<([f32; 3], u16, f64)>> = (0..total)
        .into_par_iter()
        .map(|i| {
            let ring = i % rings;
            let step = (i / rings) % steps;
            let sweep = i / (rings * steps);
            let phase = unit_f64(hash_keys(seed, &[stream::POSE, 0x5249_4e47, sweep as u64]));
            let az = (cfg.azimuth_range_deg[0] + (step as f64 + phase) * cfg.azimuth_step_deg)
                .to_radians();
            let el = (cfg.elevation_deg[0]
                + (cfg.elevation_deg[1] - cfg.elevation_deg[0]) * ring as f64 / (rings - 1) as f64)
                .to_radians();
            let dir = nalgebra::Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let hit = scene.cast(&origin, &(rot * dir), 0.0, cfg.range_m[1]);
            if hit.is_sky() || hit.toi < cfg.range_m[0] {
                return None;
            }
            let mut range = hit.toi;
            if noise {
                range += cfg.range_sigma_m
                    * normal_f64(hash_keys(seed, &[stream::LIDAR_RANGE, i as u64]));
            }
            let p = dir * range;
            let t = sweep as f64 * 0.1 + step as f64 / steps as f64 * 0.1 * span / 360.0;
            Some(([p.x as f32, p.y as f32, p.z as f32], ring as u16, t))
        })
        .collect();
    let (mut xyz, mut ring, mut time) = (Vec::new(), Vec::new(), Vec::new());
    for (p, r, t) in points.into_iter().flatten() {
        xyz.push(p);
        ring.push(r);
        time.push(t);
    }
    Ok(PointCloud::from_xyz(xyz)?
        .with_ring(ring)?
        .with_time_s(time)?)
}
