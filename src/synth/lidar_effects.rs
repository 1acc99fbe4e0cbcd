//! The LiDAR scan: rosette beams cast into the scene over the integration window, with range
//! noise, mixed-pixel tailing at depth edges, wind sway, reflectivity, and no-return points at
//! `(0, 0, 0)` as Livox drivers write them.

use nalgebra::IsometryMatrix3;
use rayon::prelude::*;

use super::SynthError;
use super::hash::{hash_keys, normal_f64, stream, unit_f64};
use super::lidar_rosette::Rosette;
use super::scene::Scene;
use super::scene_config::{Effects, LidarConfig};
use crate::cloud::PointCloud;

/// Livox reports diffuse reflectivity on 0–150; a surface of reflectivity 1 seen head-on gives 100.
const INTENSITY_SCALE: f64 = 100.0;

/// Scans `scene` from a LiDAR posed at `scene_from_lidar`; points in the LiDAR frame, time in
/// seconds from the window's start. `seed` keys the noise.
///
/// Tailing: the beam's footprint is sampled at its centre and at its two ends along its long
/// axis (`footprint_deg` apart, along the sensor's z). When two of those rays hit surfaces more
/// than `tail_min_jump_m` apart, the return is a mix: its range is uniform between the nearest
/// and farthest of them (a sky end gives no second surface).
///
/// # Errors
/// [`SynthError::BadConfig`] for a non-positive window or rate, or more than 50 million points.
pub fn scan(
    scene: &Scene,
    scene_from_lidar: &IsometryMatrix3<f64>,
    cfg: &LidarConfig,
    effects: &Effects,
    seed: u64,
) -> Result<PointCloud, SynthError> {
    let count = cfg.window_s * cfg.points_per_s;
    if !((0.0..=5e7).contains(&count) && cfg.points_per_s > 0.0) {
        return Err(SynthError::BadConfig {
            reason: format!(
                "a LiDAR window of {} s at {} points/s gives {count} points (0 to 50 million)",
                cfg.window_s, cfg.points_per_s
            ),
        });
    }
    let n = count.round() as usize;
    let rosette = Rosette::new(cfg.fov_deg, cfg.prism_rev_per_s);
    let origin = scene_from_lidar.translation.vector.into();
    let rot = scene_from_lidar.rotation;
    let half_fp = cfg.footprint_deg.to_radians() / 2.0;
    let points: Vec<([f32; 3], f32, f64)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let t = i as f64 / cfg.points_per_s;
            let wind_t = if effects.wind { t } else { 0.0 };
            let defl = rosette.deflection(t);
            let dir_l = Rosette::direction(defl);
            let hit = scene.cast(&origin, &(rot * dir_l), wind_t, cfg.max_range_m);
            if hit.is_sky() || hit.toi < cfg.min_range_m {
                return ([0.0; 3], 0.0, t);
            }
            let mut range = hit.toi;
            if effects.tailing {
                let mut near = range;
                let mut far = range;
                for s in [-1.0, 1.0] {
                    let d = Rosette::direction([defl[0], defl[1] + s * half_fp]);
                    let h = scene.cast(&origin, &(rot * d), wind_t, cfg.max_range_m);
                    if !h.is_sky() {
                        near = near.min(h.toi);
                        far = far.max(h.toi);
                    }
                }
                if far - near > cfg.tail_min_jump_m {
                    let u = unit_f64(hash_keys(seed, &[stream::LIDAR_TAIL, i as u64]));
                    range = near + u * (far - near);
                }
            }
            if effects.noise {
                range += cfg.range_sigma_m
                    * normal_f64(hash_keys(seed, &[stream::LIDAR_RANGE, i as u64]));
            }
            let cos_inc = hit.normal.dot(&(rot * dir_l)).abs();
            let reflect = scene
                .objects
                .get(usize::from(hit.instance_id).wrapping_sub(1))
                .map_or(0.0, |o| f64::from(o.reflectivity));
            let intensity = (INTENSITY_SCALE * reflect * cos_inc).round() as f32;
            let p = dir_l * range;
            ([p.x as f32, p.y as f32, p.z as f32], intensity, t)
        })
        .collect();
    let mut xyz = Vec::with_capacity(n);
    let mut inten = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    for (p, i, t) in points {
        xyz.push(p);
        inten.push(i);
        time.push(t);
    }
    Ok(PointCloud::from_xyz(xyz)?
        .with_intensity(inten)?
        .with_time_s(time)?)
}
