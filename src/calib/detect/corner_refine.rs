//! Sub-pixel corner refinement by gradient orthogonality, as OpenCV's `cornerSubPix`: at the
//! true corner `q` every image gradient `g_i` at a nearby pixel `p_i` is orthogonal to
//! `q − p_i` (the pixel lies on an edge through `q`, or in a flat area where `g = 0`), so `q`
//! minimises `Σ w_i (g_iᵀ (q − p_i))²`, a 2×2 linear system. The window weights `w_i` are
//! centred on the current estimate, and the solve repeats until a step is below epsilon.
//!
//! An X-junction is point-symmetric about its centre under any projective view and any
//! symmetric blur, so the estimate is unbiased there up to sampling (a sharp edge sampled on
//! the pixel grid aliases, ~0.02 px); lens distortion (curved edges) and light gradients leave
//! second-order biases.

use nalgebra::{Matrix2, Point2, Vector2};

use crate::image::GrayF32;

/// The outcome of refining one corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refined {
    /// The refined position, px.
    pub position: Point2<f64>,
    /// Gradient-weighted RMS distance of the window's edge lines from the corner, px. An ideal
    /// corner gives about the edge width (≈ 1 px for a sharp edge after the detector's σ = 1 px
    /// smoothing, more with blur); clutter or a second edge in the window raises it.
    pub residual_px: f64,
    /// Distance moved from the start, px.
    pub shift_px: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Whether the last step was below epsilon.
    pub converged: bool,
    /// Smaller eigenvalue of the gradient structure tensor over the sum of squared gradient
    /// magnitudes (0.5 for two perpendicular edges of equal strength, 0 for a single edge).
    pub isotropy: f64,
}

/// The final refinement's window half-size for corners `spacing_px` apart: well inside the
/// squares around the corner (0.4 of a square, so the window never reaches the next corner's
/// edges), at least 2 px, at most `max_radius_px`.
#[must_use]
pub fn window_radius_px(spacing_px: f64, max_radius_px: f64) -> f64 {
    (0.4 * spacing_px).clamp(2.0, max_radius_px)
}

/// Whether a refinement window of half-size `radius_px` around `p` lies inside the image, with
/// the one-pixel rim the gradients need (the test [`refine_corner`] applies at every step).
#[must_use]
pub fn window_inside(img: &GrayF32, p: Point2<f64>, radius_px: f64) -> bool {
    let reach = radius_px.ceil() as isize;
    let (cx, cy) = (p.x.round() as isize, p.y.round() as isize);
    cx - reach >= 1
        && cy - reach >= 1
        && cx + reach + 1 < img.width() as isize
        && cy + reach + 1 < img.height() as isize
}

/// Refines a corner from `start` with a window of half-size `radius_px` on the smoothed image.
/// `None` when the window leaves the image, the system is singular (an edge, not a corner) or
/// the estimate runs away from the start by more than the radius.
#[must_use]
pub fn refine_corner(
    img: &GrayF32,
    start: Point2<f64>,
    radius_px: f64,
    epsilon_px: f64,
    max_iterations: usize,
) -> Option<Refined> {
    if !(radius_px.is_finite() && radius_px >= 1.0) {
        return None;
    }
    let inv_r2 = 1.0 / (radius_px * radius_px);
    let reach = radius_px.ceil() as isize;
    let mut q = start;
    let mut iterations = 0;
    let mut converged = false;
    let mut last: Option<(Matrix2<f64>, f64)> = None;
    while iterations < max_iterations.max(1) {
        iterations += 1;
        let (cx, cy) = (q.x.round() as isize, q.y.round() as isize);
        if !window_inside(img, q, radius_px) {
            return None;
        }
        let mut a = Matrix2::zeros();
        let mut b = Vector2::zeros();
        let mut g2 = 0.0;
        for yy in cy - reach..=cy + reach {
            for xx in cx - reach..=cx + reach {
                let p = Vector2::new(xx as f64, yy as f64);
                let d2 = (p - q.coords).norm_squared();
                if d2 > radius_px * radius_px {
                    continue;
                }
                let w = window_weight(d2 * inv_r2);
                let g = gradient(img, xx, yy);
                let ggt = w * g * g.transpose();
                a += ggt;
                b += ggt * p;
                g2 += w * g.norm_squared();
            }
        }
        let inv = a.try_inverse()?;
        let next = Point2::from(inv * b);
        if !(next.x.is_finite() && next.y.is_finite()) {
            return None;
        }
        let step = (next - q).norm();
        q = next;
        last = Some((a, g2));
        if (q - start).norm() > radius_px {
            return None;
        }
        if step < epsilon_px {
            converged = true;
            break;
        }
    }
    let (a, g2) = last?;
    if g2 <= 0.0 {
        return None;
    }
    let residual_px = residual(img, q, radius_px);
    let eig = a.symmetric_eigenvalues();
    let isotropy = eig.x.min(eig.y) / g2;
    Some(Refined {
        position: q,
        residual_px,
        shift_px: (q - start).norm(),
        iterations,
        converged,
        isotropy,
    })
}

/// Central-difference gradient at pixel `(x, y)`.
fn gradient(img: &GrayF32, x: isize, y: isize) -> Vector2<f64> {
    Vector2::new(
        0.5 * f64::from(img.at_clamped(x + 1, y) - img.at_clamped(x - 1, y)),
        0.5 * f64::from(img.at_clamped(x, y + 1) - img.at_clamped(x, y - 1)),
    )
}

/// Biweight window `(1 − d²/R²)²`: it falls smoothly to zero at the window's edge, so the set
/// of pixels inside the window, which is not symmetric about a sub-pixel centre, does not bias
/// the estimate (a truncated Gaussian does, by a few hundredths of a pixel).
fn window_weight(d2_over_r2: f64) -> f64 {
    let t = 1.0 - d2_over_r2;
    if t > 0.0 { t * t } else { 0.0 }
}

fn residual(img: &GrayF32, q: Point2<f64>, radius_px: f64) -> f64 {
    let inv_r2 = 1.0 / (radius_px * radius_px);
    let reach = radius_px.ceil() as isize;
    let (cx, cy) = (q.x.round() as isize, q.y.round() as isize);
    let (mut num, mut den) = (0.0, 0.0);
    for yy in cy - reach..=cy + reach {
        for xx in cx - reach..=cx + reach {
            let p = Vector2::new(xx as f64, yy as f64);
            let d = q.coords - p;
            let d2 = d.norm_squared();
            if d2 > radius_px * radius_px {
                continue;
            }
            let w = window_weight(d2 * inv_r2);
            let g = gradient(img, xx, yy);
            let r = g.dot(&d);
            num += w * r * r;
            den += w * g.norm_squared();
        }
    }
    if den > 0.0 { (num / den).sqrt() } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An area-sampled X-junction (two lines through `c` at angles `ta`, `tb`), 8×8 samples.
    fn junction(c: Vector2<f64>, ta: f64, tb: f64) -> GrayF32 {
        let (w, h) = (41usize, 41usize);
        let (na, nb) = (
            Vector2::new(-ta.sin(), ta.cos()),
            Vector2::new(-tb.sin(), tb.cos()),
        );
        let data = (0..w * h)
            .map(|i| {
                let (px, py) = ((i % w) as f64, (i / w) as f64);
                let mut acc = 0.0;
                for sy in 0..8 {
                    for sx in 0..8 {
                        let p = Vector2::new(
                            px - 0.5 + (f64::from(sx) + 0.5) / 8.0,
                            py - 0.5 + (f64::from(sy) + 0.5) / 8.0,
                        ) - c;
                        acc += if (p.dot(&na) > 0.0) == (p.dot(&nb) > 0.0) {
                            30.0
                        } else {
                            220.0
                        };
                    }
                }
                (acc / 64.0) as f32
            })
            .collect();
        GrayF32::from_vec(w as u32, h as u32, data).unwrap()
    }

    #[test]
    fn converges_to_a_skewed_corner() {
        let c = Vector2::new(20.37, 19.71);
        let img = junction(c, 0.4, 1.4).gaussian_blur(1.0);
        let r = refine_corner(&img, Point2::new(21.0, 19.0), 6.0, 0.001, 50).unwrap();
        assert!(r.converged);
        // Sampling a sharp edge aliases: the sampled image is not exactly point-symmetric about
        // a sub-pixel centre, which leaves ~0.02 px (OpenCV's cornerSubPix shares this).
        assert!((r.position.coords - c).norm() < 0.035, "{:?}", r.position);
        // About the edge width: ~1 px after the σ = 1 px smoothing.
        assert!(
            r.residual_px > 0.5 && r.residual_px < 1.3,
            "{}",
            r.residual_px
        );
        assert!(r.isotropy > 0.1);
    }

    #[test]
    fn refuses_a_straight_edge() {
        let img = GrayF32::from_vec(
            30,
            30,
            (0..900)
                .map(|i| if i % 30 < 15 { 20.0 } else { 200.0 })
                .collect(),
        )
        .unwrap();
        assert!(refine_corner(&img, Point2::new(15.0, 15.0), 5.0, 0.001, 50).is_none());
    }
}
