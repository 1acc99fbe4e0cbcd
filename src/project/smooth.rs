//! Surface averaging: a kept pixel's disparity is estimated from the points around it on the
//! same surface (depth within a relative band of the pixel's nearest point). Range noise is
//! independent from point to point, so an average cuts it by √n.
//!
//! Two estimators: the mean (unbiased on a plane when the points are spread evenly around the
//! pixel) and a robust plane fit `d = a + b·du + c·dv` evaluated at the pixel centre (unbiased
//! on a plane however the points are spread, as at a leaf's edge; disparity is affine in
//! (u, v) on a plane). The plane fit is refit once without the points beyond `robust_sigmas`
//! robust standard deviations (tail points and wind-moved returns that fell inside the band).
//! The consistency check then drops the pixel when its own nearest point disagrees with the
//! fit: a lone range spike or tail point is the nearest point of its pixel, but not on the
//! surface its neighbours describe.

use nalgebra::{Matrix3, Vector3};

use super::ProjectionConfig;
use super::config::SurfaceFit;
use super::occlusion::clip_box;
use super::zbuffer::PixelPoints;
use crate::image::ImageBuf;

/// Why a kept pixel got no disparity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// It has one.
    Kept,
    /// Not kept before, or no points.
    Empty,
    /// Fewer supporting points than `min_support_points`.
    Unsupported,
    /// Its own nearest point disagrees with the surface fit.
    Inconsistent,
}

/// Floor of the robust scale, pixels: below this the points agree to the PNG's 1/256 px
/// quantisation and trimming would only throw away noise-free points.
const MIN_SCALE_PX: f64 = 0.02;

/// A support point: offset from the pixel centre and disparity.
#[derive(Clone, Copy)]
struct Sample {
    du: f64,
    dv: f64,
    d: f64,
}

fn mean(s: &[Sample]) -> f64 {
    #[allow(clippy::cast_precision_loss)]
    let n = s.len().max(1) as f64;
    s.iter().map(|p| p.d).sum::<f64>() / n
}

/// Least-squares plane `[a, b, c]`, or `None` when the points do not span a plane.
fn plane(s: &[Sample]) -> Option<[f64; 3]> {
    let mut m = Matrix3::<f64>::zeros();
    let mut r = Vector3::<f64>::zeros();
    for p in s {
        let x = Vector3::new(1.0, p.du, p.dv);
        m += x * x.transpose();
        r += x * p.d;
    }
    // A cluster of points in one row or column (det near 0) cannot fix the slope across it.
    let sol = m.cholesky()?.solve(&r);
    let ok = sol.iter().all(|v| v.is_finite()) && m.determinant() > 1e-6 * m.trace().powi(3);
    ok.then(|| [sol.x, sol.y, sol.z])
}

/// Fit: `(value at the pixel centre, model at each sample)`.
fn fit(s: &[Sample], kind: SurfaceFit) -> [f64; 3] {
    match kind {
        SurfaceFit::Plane if s.len() >= 6 => plane(s).unwrap_or([mean(s), 0.0, 0.0]),
        _ => [mean(s), 0.0, 0.0],
    }
}

fn residual(p: &Sample, m: &[f64; 3]) -> f64 {
    p.d - (m[0] + m[1] * p.du + m[2] * p.dv)
}

/// 1.4826 · median |r|: the standard deviation of Gaussian residuals, robust to outliers.
fn robust_scale(s: &[Sample], m: &[f64; 3]) -> f64 {
    let mut r: Vec<f64> = s.iter().map(|p| residual(p, m).abs()).collect();
    r.sort_by(f64::total_cmp);
    let med = r.get(r.len() / 2).copied().unwrap_or(0.0);
    (1.4826 * med).max(MIN_SCALE_PX)
}

/// One pixel's estimate.
fn estimate(samples: &mut Vec<Sample>, own: Sample, cfg: &ProjectionConfig) -> (f32, Verdict) {
    if samples.len() < cfg.min_support_points.max(1) as usize {
        return (f32::NAN, Verdict::Unsupported);
    }
    let mut m = fit(samples, cfg.surface_fit);
    if cfg.robust_sigmas > 0.0 && samples.len() >= 3 {
        let t = cfg.robust_sigmas * robust_scale(samples, &m);
        samples.retain(|p| residual(p, &m).abs() <= t);
        if samples.len() < cfg.min_support_points.max(1) as usize {
            return (f32::NAN, Verdict::Unsupported);
        }
        m = fit(samples, cfg.surface_fit);
    }
    if cfg.consistency_sigmas > 0.0 && samples.len() >= 3 {
        let t = (cfg.consistency_sigmas * robust_scale(samples, &m)).max(cfg.consistency_min_px);
        if residual(&own, &m).abs() > t {
            return (f32::NAN, Verdict::Inconsistent);
        }
    }
    #[allow(clippy::cast_possible_truncation)]
    let d = m[0] as f32;
    (d, Verdict::Kept)
}

/// The averaging half-size at a pixel of local point spacing `spacing_px`.
fn radius(spacing_px: f32, cfg: &ProjectionConfig) -> usize {
    let scaled = (cfg.smooth_radius_spacings * f64::from(spacing_px)).ceil();
    // Bounded by the config's validation (≤ 16).
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let scaled = scaled.clamp(0.0, f64::from(cfg.smooth_max_radius_px)) as usize;
    scaled.max(cfg.smooth_radius_px as usize)
}

/// Disparity and verdict per pixel of the grid (NaN where not kept).
pub(crate) fn averaged_disparity(
    pp: &PixelPoints,
    keep: &[bool],
    spacing_px: &[f32],
    fx_b_px_m: f64,
    cfg: &ProjectionConfig,
) -> ImageBuf<(f32, Verdict)> {
    let (w, h) = (pp.width as usize, pp.height as usize);
    ImageBuf::from_rows_par(pp.width, pp.height, (f32::NAN, Verdict::Empty), |y, row| {
        let mut samples = Vec::new();
        let mut pixel = |x: usize| -> (f32, Verdict) {
            let p = y * w + x;
            if !keep.get(p).copied().unwrap_or(false) {
                return (f32::NAN, Verdict::Empty);
            }
            let z0 = pp.z_min_m.get(p).copied().unwrap_or(f32::INFINITY);
            let band = cfg.smooth_margin * f64::from(z0);
            let r = radius(spacing_px.get(p).copied().unwrap_or(1.0), cfg);
            let (x0, x1, y0, y1) = clip_box(x, y, r, w, h);
            #[allow(clippy::cast_precision_loss)]
            let (xc, yc) = (x as f64, y as f64);
            let mut own = None;
            samples.clear();
            for yy in y0..y1 {
                for xx in x0..x1 {
                    let q = yy * w + xx;
                    if !keep.get(q).copied().unwrap_or(false) {
                        continue;
                    }
                    for (z, u, v) in pp.points_uv(q) {
                        let zf = f64::from(z);
                        if (zf - f64::from(z0)).abs() <= band {
                            let s = Sample {
                                du: f64::from(u) - xc,
                                dv: f64::from(v) - yc,
                                d: fx_b_px_m / zf,
                            };
                            if q == p && z == z0 && own.is_none() {
                                own = Some(s);
                            }
                            samples.push(s);
                        }
                    }
                }
            }
            let Some(own) = own else {
                return (f32::NAN, Verdict::Empty);
            };
            estimate(&mut samples, own, cfg)
        };
        for (x, out) in row.iter_mut().enumerate() {
            *out = pixel(x);
        }
    })
}
