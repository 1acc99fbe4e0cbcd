//! The occlusion test: a sparse foreground does not hide what lies behind its gaps, so the
//! z-buffer alone keeps background points seen between foreground points. A pixel is dropped
//! when a pixel within its window holds a point nearer by more than the relative margin.
//!
//! The window's half-size is a number of local point spacings. A LiDAR samples angles, so the
//! expected spacing of its points at depth z is `z·Δθ` metres, which is `fx·Δθ` pixels whatever
//! z is; what varies is `Δθ` (a rosette is densest at its centre). So the spacing is measured
//! where the pixel is: `sqrt(box area / occupied pixels)` in a box around it (an integral image
//! of the occupancy). A Delaunay triangulation (spade) would give each point its neighbours
//! too, but the triangles of a foreground edge span the background behind it, so it needs the
//! same depth-margin rule and costs O(n log n) against this test's O(pixels · window).

use rayon::prelude::*;

use super::ProjectionConfig;
use super::zbuffer::PixelPoints;

/// Per pixel: kept or not, and the window half-size used (0 for empty pixels).
pub(crate) struct OcclusionResult {
    /// Hit and not occluded.
    pub keep: Vec<bool>,
    /// Kept, but hidden by a return a cloud filter dropped (empty when none were given).
    pub hidden_by_dropped: Vec<bool>,
    /// Window half-size of each pixel, pixels.
    pub radius_px: Vec<u8>,
    /// Local point spacing at each hit pixel, pixels (0 for empty pixels).
    pub spacing_px: Vec<f32>,
    /// Hit pixels dropped as occluded.
    pub occluded_px: usize,
}

/// One row's keep, hidden-by-dropped, radius and spacing.
type RowResult = (Vec<bool>, Vec<bool>, Vec<u8>, Vec<f32>);

/// Integral image of occupied pixels: `(w + 1) × (h + 1)` sums.
fn occupancy_integral(pp: &PixelPoints) -> Vec<u32> {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let mut s = vec![0u32; (w + 1) * (h + 1)];
    for y in 0..h {
        let mut row = 0u32;
        for x in 0..w {
            row += u32::from(pp.z_min_m.get(y * w + x).is_some_and(|z| z.is_finite()));
            let above = s.get(y * (w + 1) + x + 1).copied().unwrap_or(0);
            if let Some(c) = s.get_mut((y + 1) * (w + 1) + x + 1) {
                *c = above + row;
            }
        }
    }
    s
}

/// A box clipped to the image: `[x0, x1) × [y0, y1)`.
pub(crate) fn clip_box(
    x: usize,
    y: usize,
    r: usize,
    w: usize,
    h: usize,
) -> (usize, usize, usize, usize) {
    (
        x.saturating_sub(r),
        (x + r + 1).min(w),
        y.saturating_sub(r),
        (y + r + 1).min(h),
    )
}

/// The local point spacing at pixel `(x, y)` and the occlusion window half-size from it.
fn window_radius(
    integral: &[u32],
    pp: &PixelPoints,
    x: usize,
    y: usize,
    cfg: &ProjectionConfig,
) -> (f32, u8) {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let (x0, x1, y0, y1) = clip_box(x, y, cfg.spacing_radius_px as usize, w, h);
    let at = |xx: usize, yy: usize| integral.get(yy * (w + 1) + xx).copied().unwrap_or(0);
    let count = (at(x1, y1) + at(x0, y0))
        .saturating_sub(at(x0, y1) + at(x1, y0))
        .max(1);
    #[allow(clippy::cast_precision_loss)]
    let spacing_px = (((x1 - x0) * (y1 - y0)) as f64 / f64::from(count)).sqrt();
    let r = (cfg.occlusion_window_spacings * spacing_px).ceil();
    let r = r.clamp(
        f64::from(cfg.occlusion_min_radius_px),
        f64::from(cfg.occlusion_max_radius_px),
    );
    // Clamped to ≤ 64 by the config's validation.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let r = r as u8;
    #[allow(clippy::cast_possible_truncation)]
    let spacing = spacing_px as f32;
    (spacing, r)
}

/// True when `z_near` is nearer than `z` by more than the margin.
pub(crate) fn nearer(z_near: f32, z: f32, margin: f64) -> bool {
    f64::from(z_near) * (1.0 + margin) < f64::from(z)
}

/// The depths of `z_m` (row-major `w × h`, +∞: no hit) that another hit within `r` pixels
/// corroborates (depth within the relative `margin`); the others become +∞. A lone return is
/// a range spike or a tail point as likely as a surface, and the projection does not trust one
/// (`min_support_points`); a wire's or a branch's returns lie along it, a few pixels apart.
pub(crate) fn corroborated(z_m: &[f32], w: usize, h: usize, r: usize, margin: f64) -> Vec<f32> {
    (0..w * h)
        .into_par_iter()
        .with_min_len(1024)
        .map(|p| {
            let z = z_m.get(p).copied().unwrap_or(f32::INFINITY);
            if !z.is_finite() {
                return f32::INFINITY;
            }
            let (x, y) = (p % w, p / w);
            let (x0, x1, y0, y1) = clip_box(x, y, r, w, h);
            let band = margin * f64::from(z);
            let seen = (y0..y1).any(|yy| {
                (x0..x1).any(|xx| {
                    let q = yy * w + xx;
                    q != p
                        && z_m
                            .get(q)
                            .is_some_and(|&zq| (f64::from(zq) - f64::from(z)).abs() <= band)
                })
            });
            if seen { z } else { f32::INFINITY }
        })
        .collect()
}

/// Runs the test on every hit pixel. `dropped`: the nearest depth per pixel of returns a
/// cloud filter removed before the projection (row-major, as `pp.z_min_m`): a pixel they hide
/// but the projected points do not is marked in `hidden_by_dropped`, not dropped, because its
/// points still measure their surface for the averaging of the pixels around it.
pub(crate) fn occlusion_test(
    pp: &PixelPoints,
    dropped: Option<&[f32]>,
    cfg: &ProjectionConfig,
) -> OcclusionResult {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let integral = occupancy_integral(pp);
    let hides = |map: &[f32], z: f32, (x0, x1, y0, y1): (usize, usize, usize, usize)| {
        (y0..y1).any(|yy| {
            map.get(yy * w + x0..yy * w + x1)
                .is_some_and(|row| row.iter().any(|&zq| nearer(zq, z, cfg.occlusion_margin)))
        })
    };
    let rows: Vec<RowResult> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut keep = vec![false; w];
            let mut hidden = vec![false; if dropped.is_some() { w } else { 0 }];
            let mut radius = vec![0u8; w];
            let mut spacing = vec![0.0f32; w];
            for x in 0..w {
                let z = pp.z_min_m.get(y * w + x).copied().unwrap_or(f32::INFINITY);
                if !z.is_finite() {
                    continue;
                }
                let (sp, r) = window_radius(&integral, pp, x, y, cfg);
                let b = clip_box(x, y, usize::from(r), w, h);
                let occluded = hides(&pp.z_min_m, z, b);
                if !occluded && let (Some(map), Some(hd)) = (dropped, hidden.get_mut(x)) {
                    *hd = hides(map, z, b);
                }
                if let (Some(k), Some(rr), Some(ss)) =
                    (keep.get_mut(x), radius.get_mut(x), spacing.get_mut(x))
                {
                    *k = !occluded;
                    *rr = r;
                    *ss = sp;
                }
            }
            (keep, hidden, radius, spacing)
        })
        .collect();
    let mut keep = Vec::with_capacity(w * h);
    let mut hidden_by_dropped = Vec::new();
    let mut radius_px = Vec::with_capacity(w * h);
    let mut spacing_px = Vec::with_capacity(w * h);
    for (k, hd, r, s) in rows {
        keep.extend(k);
        hidden_by_dropped.extend(hd);
        radius_px.extend(r);
        spacing_px.extend(s);
    }
    let hit = pp.z_min_m.iter().filter(|z| z.is_finite()).count();
    let kept = keep.iter().filter(|&&k| k).count();
    OcclusionResult {
        keep,
        hidden_by_dropped,
        radius_px,
        spacing_px,
        occluded_px: hit - kept,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn background_between_sparse_foreground_points_is_dropped() {
        // Foreground at 1 m every 3 px; background at 2 m in the gaps.
        let mut pts = Vec::new();
        for y in 0..12 {
            for x in 0..12 {
                let fg = x % 3 == 0 && y % 3 == 0;
                pts.push((x, y, if fg { 1.0 } else { 2.0 }));
            }
        }
        // Make the background sparse too: keep only a few of its pixels.
        pts.retain(|&(x, y, z)| z < 1.5 || (x % 3 == 1 && y % 3 == 1));
        let pp = PixelPoints::with_depths(12, 12, &pts);
        let cfg = ProjectionConfig::default();
        let r = occlusion_test(&pp, None, &cfg);
        for &(x, y, z) in &pts {
            let k = r.keep[(y * 12 + x) as usize];
            assert_eq!(k, z < 1.5, "pixel ({x}, {y}) at {z} m");
        }
        assert_eq!(r.occluded_px, 16);
    }

    #[test]
    fn a_slanted_surface_is_not_occluded_by_itself() {
        // A plane receding 1 %/px: neighbours differ by less than the 5 % margin.
        let pts: Vec<_> = (0..20)
            .flat_map(|y| (0..20).map(move |x| (x, y, 1.0 + 0.01 * x as f32)))
            .collect();
        let pp = PixelPoints::with_depths(20, 20, &pts);
        let r = occlusion_test(&pp, None, &ProjectionConfig::default());
        assert_eq!(r.occluded_px, 0);
        assert!(
            r.radius_px.iter().all(|&q| q == 2),
            "dense: 1.5 spacings of 1 px → 2"
        );
    }
}
