//! Saddle-point response: the negative Hessian determinant of the Gaussian-smoothed image,
//! scale-normalised (σ⁴), and its local maxima as corner candidates.
//!
//! At a checkerboard X-junction the Hessian has eigenvalues of opposite sign (a saddle), so
//! `Ixy² − Ixx·Iyy` is large and positive; along a straight edge it is near zero and at blobs
//! negative. For an ideal corner of contrast `C` the normalised response at the centre is
//! `C² σ⁴ / (π² (σ² + σ_blur²)²)`.

use rayon::prelude::*;

use crate::image::GrayF32;

/// A local maximum of the saddle response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Pixel x of the maximum.
    pub x: usize,
    /// Pixel y of the maximum.
    pub y: usize,
    /// Scale-normalised response, gray levels².
    pub response: f32,
    /// The scale (σ, px) it was found at.
    pub sigma_px: f64,
}

/// Scale-normalised saddle response `σ⁴ (Ixy² − Ixx Iyy)` of `img` at scale `sigma_px`
/// (zero on the one-pixel border).
#[must_use]
pub fn saddle_response(img: &GrayF32, sigma_px: f64) -> GrayF32 {
    let s = img.gaussian_blur(sigma_px);
    let (w, h) = (s.width() as usize, s.height() as usize);
    let norm = (sigma_px * sigma_px * sigma_px * sigma_px) as f32;
    let mut resp = GrayF32::filled(s.width(), s.height(), 0.0);
    if w >= 3 && h >= 3 {
        resp.as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .skip(1)
            .take(h - 2)
            .for_each(|(y, out)| {
                let row = |yy: usize| s.row(yy as u32);
                let (up, mid, down) = (row(y - 1), row(y), row(y + 1));
                for x in 1..w - 1 {
                    let ixx = mid[x + 1] - 2.0 * mid[x] + mid[x - 1];
                    let iyy = down[x] - 2.0 * mid[x] + up[x];
                    let ixy = 0.25 * (down[x + 1] - down[x - 1] - up[x + 1] + up[x - 1]);
                    out[x] = norm * (ixy * ixy - ixx * iyy);
                }
            });
    }
    resp
}

/// Local maxima of `resp` over a `(2r+1)²` window above `threshold`, `r = ⌈σ⌉ + 1`, away from
/// the image border by the window. Ties go to the first pixel in row-major order, so the
/// result does not depend on the thread count.
#[must_use]
pub fn local_maxima(resp: &GrayF32, sigma_px: f64, threshold: f32) -> Vec<Candidate> {
    let (w, h) = (resp.width() as usize, resp.height() as usize);
    let r = (sigma_px.ceil() as usize).max(1) + 1;
    if w <= 2 * r + 2 || h <= 2 * r + 2 {
        return Vec::new();
    }
    // Callers index only inside the image.
    let at = |x: usize, y: usize| resp.as_slice()[y * w + x];
    (r + 1..h - r - 1)
        .into_par_iter()
        .flat_map_iter(|y| {
            let mut found = Vec::new();
            for x in r + 1..w - r - 1 {
                let v = at(x, y);
                if v <= threshold {
                    continue;
                }
                let mut is_max = true;
                'win: for yy in y - r..=y + r {
                    for xx in x - r..=x + r {
                        let u = at(xx, yy);
                        let before = (yy, xx) < (y, x);
                        if u > v || (before && u == v) {
                            is_max = false;
                            break 'win;
                        }
                    }
                }
                if is_max {
                    found.push(Candidate {
                        x,
                        y,
                        response: v,
                        sigma_px,
                    });
                }
            }
            found
        })
        .collect()
}

/// Candidates of every scale, strongest first (ties by position), at most `max_count`.
#[must_use]
pub fn candidates(
    img: &GrayF32,
    sigmas_px: &[f64],
    min_contrast: f32,
    max_count: usize,
) -> Vec<Candidate> {
    // A tenth of the response of an ideal corner of the least contrast, blurred to twice its
    // scale: the ring test does the real filtering.
    let threshold = 0.1 * (min_contrast / std::f32::consts::PI).powi(2) / 4.0;
    // Coarse scales (σ ≥ 2.5 px) run on the image halved, at σ/2: a quarter of the work; the
    // normalised response is scale-free, and refinement happens at full resolution anyway.
    let half = std::sync::OnceLock::new();
    let mut all: Vec<Candidate> = Vec::new();
    for &s in sigmas_px.iter().filter(|s| s.is_finite() && **s > 0.0) {
        if s >= 2.5 {
            let h = half.get_or_init(|| halve(img));
            all.extend(
                local_maxima(&saddle_response(h, s / 2.0), s / 2.0, threshold)
                    .into_iter()
                    .map(|c| Candidate {
                        x: (2 * c.x + 1).min((img.width() as usize).saturating_sub(1)),
                        y: (2 * c.y + 1).min((img.height() as usize).saturating_sub(1)),
                        sigma_px: s,
                        ..c
                    }),
            );
        } else {
            all.extend(local_maxima(&saddle_response(img, s), s, threshold));
        }
    }
    all.sort_by(|a, b| {
        b.response
            .total_cmp(&a.response)
            .then((a.y, a.x).cmp(&(b.y, b.x)))
            .then(a.sigma_px.total_cmp(&b.sigma_px))
    });
    all.truncate(max_count);
    all
}

/// The image at half resolution (2×2 box means; an odd last row or column is dropped).
fn halve(img: &GrayF32) -> GrayF32 {
    let at = |x: u32, y: u32| img.as_slice()[y as usize * img.width() as usize + x as usize];
    GrayF32::from_fn(img.width() / 2, img.height() / 2, |hx, hy| {
        let (x, y) = (2 * hx, 2 * hy);
        0.25 * (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ideal X-junction of contrast 100 at (20.3, 19.6).
    fn x_junction() -> GrayF32 {
        let (w, h) = (41, 41);
        let data = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64 - 20.3, (i / w) as f64 - 19.6);
                if (x > 0.0) == (y > 0.0) { 50.0 } else { 150.0 }
            })
            .collect();
        GrayF32::from_vec(w as u32, h as u32, data).unwrap()
    }

    #[test]
    fn finds_the_saddle_with_the_predicted_strength() {
        let img = x_junction();
        let c = candidates(&img, &[2.0], 12.0, 10);
        assert!(!c.is_empty());
        assert_eq!((c[0].x, c[0].y), (20, 20));
        // C²/π² = 1013 for a sharp corner (pixel sampling lowers it a little).
        let expect = 100.0f32 * 100.0 / (std::f32::consts::PI.powi(2));
        assert!(
            (c[0].response / expect - 1.0).abs() < 0.25,
            "{}",
            c[0].response
        );
    }

    #[test]
    fn flat_and_edge_images_have_no_candidates() {
        let flat = GrayF32::from_vec(30, 30, vec![80.0; 900]).unwrap();
        assert!(candidates(&flat, &[1.5, 3.0], 12.0, 10).is_empty());
        let edge = GrayF32::from_vec(
            30,
            30,
            (0..900)
                .map(|i| if i % 30 < 15 { 20.0 } else { 200.0 })
                .collect(),
        )
        .unwrap();
        assert!(candidates(&edge, &[1.5], 12.0, 10).is_empty());
    }
}
