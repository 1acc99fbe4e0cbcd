//! Surface averaging: a kept pixel's disparity is the mean disparity of the points around it
//! on the same surface (depth within a relative band of the pixel's nearest point). Range
//! noise is independent from point to point, so the mean cuts it by √n; disparity is affine in
//! (u, v) on a plane, so a mean over a box centred on the pixel is unbiased there.

use rayon::prelude::*;

use super::ProjectionConfig;
use super::occlusion::clip_box;
use super::zbuffer::PixelPoints;

/// Disparity per pixel (NaN where not kept or not supported by enough points).
pub(crate) fn averaged_disparity(
    pp: &PixelPoints,
    keep: &[bool],
    fx_b_px_m: f64,
    cfg: &ProjectionConfig,
) -> Vec<f32> {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let r = cfg.smooth_radius_px as usize;
    let rows: Vec<Vec<f32>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let p = y * w + x;
                    if !keep.get(p).copied().unwrap_or(false) {
                        return f32::NAN;
                    }
                    let z0 = f64::from(pp.z_min_m.get(p).copied().unwrap_or(f32::INFINITY));
                    let band = cfg.smooth_margin * z0;
                    let (x0, x1, y0, y1) = clip_box(x, y, r, w, h);
                    let (mut sum, mut n) = (0.0f64, 0u32);
                    for yy in y0..y1 {
                        for xx in x0..x1 {
                            let q = yy * w + xx;
                            if !keep.get(q).copied().unwrap_or(false) {
                                continue;
                            }
                            for (z, _) in pp.points(q) {
                                let z = f64::from(z);
                                if (z - z0).abs() <= band {
                                    sum += fx_b_px_m / z;
                                    n += 1;
                                }
                            }
                        }
                    }
                    if n < cfg.min_support_points.max(1) {
                        return f32::NAN;
                    }
                    #[allow(clippy::cast_possible_truncation)]
                    let d = (sum / f64::from(n)) as f32;
                    d
                })
                .collect()
        })
        .collect();
    rows.into_iter().flatten().collect()
}
