//! The right-view visibility check behind `disp_noc`: the kept points are z-buffered again in
//! the rectified right image (a point at `u` with disparity `d` lands at `u − d`, same row), and
//! a left pixel is non-occluded when no point within its window there is nearer by more than
//! the margin, and its match `x − d` lies inside the right image.

use rayon::prelude::*;

use super::ProjectionConfig;
use super::occlusion::{clip_box, nearer};
use super::zbuffer::PixelPoints;

fn right_column(u_right: f64, width: u32) -> Option<usize> {
    let x = (u_right + 0.5).floor();
    // In range, so the cast is exact.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    (x >= 0.0 && x < f64::from(width)).then_some(x as usize)
}

/// The nearest z per pixel of the rectified right image.
fn right_zbuffer(pp: &PixelPoints, keep: &[bool], fx_b_px_m: f64) -> Vec<f32> {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let mut z_min = vec![f32::INFINITY; w * h];
    let mut put = |y: usize, z: f32, u: f32| {
        let ur = f64::from(u) - fx_b_px_m / f64::from(z);
        if let Some(x) = right_column(ur, pp.width)
            && let Some(m) = z_min.get_mut(y * w + x)
        {
            *m = m.min(z);
        }
    };
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            if keep.get(p).copied().unwrap_or(false) {
                for (z, u) in pp.points(p) {
                    put(y, z, u);
                }
            }
        }
    }
    for &(y, z, u) in &pp.right_only {
        put(y as usize, z, u);
    }
    z_min
}

/// Per pixel: visible in the right image (false where not kept).
pub(crate) fn right_visible(
    pp: &PixelPoints,
    keep: &[bool],
    radius_px: &[u8],
    disparity_px: &[f32],
    fx_b_px_m: f64,
    cfg: &ProjectionConfig,
) -> Vec<bool> {
    let (w, h) = (pp.width as usize, pp.height as usize);
    let zr = right_zbuffer(pp, keep, fx_b_px_m);
    let rows: Vec<Vec<bool>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let p = y * w + x;
                    let d = disparity_px.get(p).copied().unwrap_or(f32::NAN);
                    if !(keep.get(p).copied().unwrap_or(false) && d.is_finite()) {
                        return false;
                    }
                    #[allow(clippy::cast_precision_loss)]
                    let Some(xr) = right_column(x as f64 - f64::from(d), pp.width) else {
                        return false;
                    };
                    let z = pp.z_min_m.get(p).copied().unwrap_or(f32::INFINITY);
                    let r = usize::from(radius_px.get(p).copied().unwrap_or(1));
                    let (x0, x1, y0, y1) = clip_box(xr, y, r, w, h);
                    !(y0..y1).any(|yy| {
                        zr.get(yy * w + x0..yy * w + x1).is_some_and(|row| {
                            row.iter().any(|&q| nearer(q, z, cfg.occlusion_margin))
                        })
                    })
                })
                .collect()
        })
        .collect();
    rows.into_iter().flatten().collect()
}
