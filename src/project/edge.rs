//! The foreground-edge test: a LiDAR paints its foreground edges wider than the camera sees
//! them (the beam footprint straddles the edge, and a leaf that sways during the scan leaves
//! returns where the camera saw what lies behind it), and the z-buffer keeps those near
//! returns over the background. A kept pixel is dropped when a hit pixel within the edge
//! radius (`edge_radius_px`, or `edge_radius_mrad` scaled by the focal length) holds a point
//! farther than it by more than `edge_margin`: it lies on a foreground edge, where the LiDAR's
//! and the camera's silhouettes disagree.

use rayon::prelude::*;

use super::ProjectionConfig;
use super::occlusion::{clip_box, nearer};
use super::zbuffer::PixelPoints;

/// Clears `keep` on foreground-edge pixels; returns how many it cleared. `dropped`: the
/// nearest depth per pixel of returns a cloud filter removed (row-major), tested instead of
/// the projected points: a statistical filter drops the sparse returns of a far background,
/// and a foreground edge before it is an edge all the same.
pub(crate) fn drop_foreground_edges(
    pp: &PixelPoints,
    keep: &mut [bool],
    cfg: &ProjectionConfig,
    radius_px: u32,
    dropped: Option<&[f32]>,
) -> usize {
    if radius_px == 0 {
        return 0;
    }
    let (w, h) = (pp.width as usize, pp.height as usize);
    let r = radius_px as usize;
    let edge: Vec<bool> = (0..w * h)
        .into_par_iter()
        .with_min_len(1024)
        .map(|p| {
            if !keep.get(p).copied().unwrap_or(false) {
                return false;
            }
            let z = pp.z_min_m.get(p).copied().unwrap_or(f32::INFINITY);
            let (x0, x1, y0, y1) = clip_box(p % w, p / w, r, w, h);
            let farther = |map: &[f32]| {
                (y0..y1).any(|yy| {
                    map.get(yy * w + x0..yy * w + x1).is_some_and(|row| {
                        row.iter()
                            .any(|&zq| zq.is_finite() && nearer(z, zq, cfg.edge_margin))
                    })
                })
            };
            farther(dropped.unwrap_or(&pp.z_min_m))
        })
        .collect();
    let mut dropped = 0;
    for (k, e) in keep.iter_mut().zip(edge) {
        if e {
            *k = false;
            dropped += 1;
        }
    }
    dropped
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_rim_of_a_near_patch_is_dropped() {
        // A 10 × 10 patch at 1 m on a wall at 2 m, every pixel hit.
        let (w, h) = (20u32, 20u32);
        let n = (w * h) as usize;
        let depths: Vec<(u32, u32, f32)> = (0..w)
            .flat_map(|x| (0..h).map(move |y| (x, y)))
            .map(|(x, y)| {
                let patch = (5..15).contains(&x) && (5..15).contains(&y);
                (x, y, if patch { 1.0 } else { 2.0 })
            })
            .collect();
        let pp = PixelPoints::with_depths(w, h, &depths);
        let cfg = ProjectionConfig {
            edge_radius_px: 2,
            ..ProjectionConfig::default()
        };
        let mut keep = vec![true; n];
        let dropped = drop_foreground_edges(&pp, &mut keep, &cfg, cfg.edge_radius_px, None);
        // The patch's 2-px rim: 100 − 6 × 6 pixels; the wall is never dropped.
        assert_eq!(dropped, 100 - 36);
        assert!(keep[10 * 20 + 10] && keep[0] && keep[5 * 20 + 3]);
        assert!(!keep[5 * 20 + 5] && !keep[6 * 20 + 10]);
    }
}
