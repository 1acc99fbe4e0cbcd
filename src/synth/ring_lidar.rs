//! A spinning multi-ring LiDAR (Velodyne VLP-16, Ouster OS1-64; presets in [`ring_presets`]):
//! `rings` lasers at evenly spaced elevations fire at every azimuth step; several sweeps are
//! accumulated, each at its own azimuth phase (a real sensor's firing azimuths drift from sweep
//! to sweep). No-returns are not recorded, as Velodyne and Ouster drivers drop them. Points carry
//! their ring (0 = lowest, as the drivers' `ring` field) and time.
//!
//! Mixed pixels: a beam's footprint is an ellipse `divergence_mrad` wide (horizontal ×
//! vertical). Its centre and its four ends are cast; when they hit surfaces more than
//! `mixed_min_jump_m` apart (the footprint straddles a depth edge, e.g. a board's border against
//! the wall behind it), the return's range is uniform between the nearest and the farthest, as
//! for the rosette ([`super::lidar_effects`]): real sensors report such edge returns between the
//! two surfaces.
//!
//! [`ring_presets`]: super::ring_presets

use nalgebra::{IsometryMatrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::hash::{hash_keys, normal_f64, stream, unit_f64};
use super::scene::Scene;
use super::scene_config::Effects;
use crate::cloud::PointCloud;

/// Stream tag of the mixed-pixel draws ("RMIX").
const RING_MIX: u64 = 0x524d_4958;
/// Diffuse reflectivity 1 seen head-on reads 100, as Velodyne's calibrated reflectivity
/// (0–100 diffuse, 101–255 retro-reflective).
const INTENSITY_SCALE: f64 = 100.0;

/// The ring LiDAR.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RingLidarConfig {
    /// Number of rings (16).
    pub rings: u16,
    /// Elevation of the lowest and highest ring, degrees ([−15, 15]).
    pub elevation_deg: [f64; 2],
    /// Azimuth step between firings, degrees (0.2: 10 Hz).
    pub azimuth_step_deg: f64,
    /// Azimuths scanned, degrees from the x axis (forward), counter-clockwise ([−70, 70]; the
    /// rest of the turn sees nothing the tests use; the presets scan the full turn).
    pub azimuth_range_deg: [f64; 2],
    /// Sweeps accumulated (10: one second at 10 Hz).
    pub sweeps: u32,
    /// Range noise standard deviation, metres (0.02).
    pub range_sigma_m: f64,
    /// Nearest and farthest returns, metres ([0.5, 100]).
    pub range_m: [f64; 2],
    /// Beam divergence (full angle), horizontal and vertical, milliradians ([0, 0]: a thin
    /// beam, no mixed pixels; the presets give their datasheet's).
    pub divergence_mrad: [f64; 2],
    /// Range jump between the footprint's rays that makes a mixed return, metres (0.05).
    pub mixed_min_jump_m: f64,
    /// Whether points carry an intensity (false; the presets: true).
    pub intensity: bool,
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
            divergence_mrad: [0.0, 0.0],
            mixed_min_jump_m: 0.05,
            intensity: false,
        }
    }
}

impl RingLidarConfig {
    /// The elevation of ring `ring` (0 = lowest), degrees.
    #[must_use]
    pub fn ring_elevation_deg(&self, ring: u16) -> f64 {
        let span = self.elevation_deg[1] - self.elevation_deg[0];
        let n = f64::from(self.rings.max(2) - 1);
        self.elevation_deg[0] + span * f64::from(ring) / n
    }

    /// The spacing of neighbouring rings, degrees.
    #[must_use]
    pub fn ring_spacing_deg(&self) -> f64 {
        (self.elevation_deg[1] - self.elevation_deg[0]) / f64::from(self.rings.max(2) - 1)
    }

    /// Seconds of data: `sweeps` turns at 10 Hz.
    #[must_use]
    pub fn window_s(&self) -> f64 {
        f64::from(self.sweeps) * 0.1
    }
}

/// Scans `scene` from a ring LiDAR at `scene_from_lidar`; points in the LiDAR frame (x forward,
/// y left, z up), in firing order (sweep, azimuth, ring). `noise` switches the range noise;
/// mixed pixels are on (they need a non-zero divergence).
///
/// # Errors
/// As [`scan_ring_lidar`].
pub fn scan_rings(
    scene: &Scene,
    scene_from_lidar: &IsometryMatrix3<f64>,
    cfg: &RingLidarConfig,
    noise: bool,
    seed: u64,
) -> Result<PointCloud, SynthError> {
    let effects = Effects {
        noise,
        tailing: true,
        wind: false,
    };
    scan_ring_lidar(scene, scene_from_lidar, cfg, &effects, seed)
}

/// A beam direction in the LiDAR frame.
fn beam(az: f64, el: f64) -> Vector3<f64> {
    Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
}

/// [`scan_rings`] with the effects spelled out: `noise` (range noise) and `tailing` (mixed
/// pixels); nothing sways indoors, so wind is not used.
///
/// # Errors
/// [`SynthError::BadConfig`] for fewer than 2 rings, a non-positive step, a negative
/// divergence, or more than 50 million firings.
pub fn scan_ring_lidar(
    scene: &Scene,
    scene_from_lidar: &IsometryMatrix3<f64>,
    cfg: &RingLidarConfig,
    effects: &Effects,
    seed: u64,
) -> Result<PointCloud, SynthError> {
    let span = cfg.azimuth_range_deg[1] - cfg.azimuth_range_deg[0];
    let steps = span / cfg.azimuth_step_deg;
    let firings = steps * f64::from(cfg.rings) * f64::from(cfg.sweeps);
    let divergence_ok = cfg.divergence_mrad.iter().all(|d| *d >= 0.0);
    if cfg.rings < 2
        || !(cfg.azimuth_step_deg > 0.0 && steps > 0.0 && firings <= 5e7 && divergence_ok)
    {
        return Err(SynthError::BadConfig {
            reason: format!(
                "ring LiDAR: {} rings, step {} deg over {span} deg, {} sweeps, divergence {:?} mrad",
                cfg.rings, cfg.azimuth_step_deg, cfg.sweeps, cfg.divergence_mrad
            ),
        });
    }
    let steps = steps.floor() as usize;
    let rings = usize::from(cfg.rings);
    let origin = scene_from_lidar.translation.vector.into();
    let rot = scene_from_lidar.rotation;
    let total = steps * rings * cfg.sweeps as usize;
    let half_h = cfg.divergence_mrad[0] * 1e-3 / 2.0;
    let half_v = cfg.divergence_mrad[1] * 1e-3 / 2.0;
    let mixing = effects.tailing && (half_h > 0.0 || half_v > 0.0);
    type Return = ([f32; 3], u16, f64, f32);
    let points: Vec<Option<Return>> = (0..total)
        .into_par_iter()
        .map(|i| {
            let ring = i % rings;
            let step = (i / rings) % steps;
            let sweep = i / (rings * steps);
            let phase = unit_f64(hash_keys(seed, &[stream::POSE, 0x5249_4e47, sweep as u64]));
            let az = (cfg.azimuth_range_deg[0] + (step as f64 + phase) * cfg.azimuth_step_deg)
                .to_radians();
            let el = cfg.ring_elevation_deg(ring as u16).to_radians();
            let dir = beam(az, el);
            let hit = scene.cast(&origin, &(rot * dir), 0.0, cfg.range_m[1]);
            if hit.is_sky() || hit.toi < cfg.range_m[0] {
                return None;
            }
            let mut range = hit.toi;
            if mixing {
                let (mut near, mut far) = (range, range);
                for (da, de) in [(-half_h, 0.0), (half_h, 0.0), (0.0, -half_v), (0.0, half_v)] {
                    let h = scene.cast(
                        &origin,
                        &(rot * beam(az + da, el + de)),
                        0.0,
                        cfg.range_m[1],
                    );
                    if !h.is_sky() {
                        near = near.min(h.toi);
                        far = far.max(h.toi);
                    }
                }
                if far - near > cfg.mixed_min_jump_m {
                    let u = unit_f64(hash_keys(seed, &[RING_MIX, i as u64]));
                    range = near + u * (far - near);
                }
            }
            if effects.noise {
                range += cfg.range_sigma_m
                    * normal_f64(hash_keys(seed, &[stream::LIDAR_RANGE, i as u64]));
            }
            let reflect = scene
                .objects
                .get(usize::from(hit.instance_id).wrapping_sub(1))
                .map_or(0.0, |o| f64::from(o.reflectivity));
            let cos_inc = hit.normal.dot(&(rot * dir)).abs();
            let intensity = (INTENSITY_SCALE * reflect * cos_inc).round() as f32;
            let p = dir * range;
            let t = sweep as f64 * 0.1 + step as f64 / steps as f64 * 0.1 * span / 360.0;
            Some((
                [p.x as f32, p.y as f32, p.z as f32],
                ring as u16,
                t,
                intensity,
            ))
        })
        .collect();
    let n = points.iter().flatten().count();
    let (mut xyz, mut ring, mut time, mut inten) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (p, r, t, i) in points.into_iter().flatten() {
        xyz.push(p);
        ring.push(r);
        time.push(t);
        inten.push(i);
    }
    let cloud = PointCloud::from_xyz(xyz)?
        .with_ring(ring)?
        .with_time_s(time)?;
    Ok(if cfg.intensity {
        cloud.with_intensity(inten)?
    } else {
        cloud
    })
}
