//! The ring test: around a checkerboard corner a circle crosses four sectors, dark and bright
//! in turn, and the two dark ones face each other (an X-junction is point-symmetric under any
//! projective view: the ring reads the same at θ and θ + π). The four crossings give the directions of the corner's two edges.

use nalgebra::Vector2;

use crate::image::GrayF32;

/// Samples around the ring.
const RING_SAMPLES: usize = 48;

/// Largest mean |I(θ) − I(θ + π)| around the ring, as a fraction of the contrast.
const MAX_ASYMMETRY: f32 = 0.2;

/// What the ring test measured around a corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingResult {
    /// Unit direction of the first edge line (sign arbitrary).
    pub edge_a: Vector2<f64>,
    /// Unit direction of the second edge line (sign arbitrary).
    pub edge_b: Vector2<f64>,
    /// Max − min gray level around the ring.
    pub contrast: f32,
}

/// Runs the ring test at `(x, y)` with radius `radius_px` on the smoothed image. `None` when
/// the ring leaves the image, the contrast is below `min_contrast`, the ring does not cross
/// exactly four sectors, or the dark sectors do not face each other.
#[must_use]
pub fn ring_test(
    img: &GrayF32,
    x: f64,
    y: f64,
    radius_px: f64,
    min_contrast: f32,
) -> Option<RingResult> {
    ring_test_with(img, x, y, radius_px, min_contrast, MAX_ASYMMETRY)
}

/// [`ring_test`] without the point-symmetry check (for unrefined, integer positions, about
/// which the ring is not symmetric).
#[must_use]
pub fn ring_test_loose(
    img: &GrayF32,
    x: f64,
    y: f64,
    radius_px: f64,
    min_contrast: f32,
) -> Option<RingResult> {
    ring_test_with(img, x, y, radius_px, min_contrast, f32::INFINITY)
}

fn ring_test_with(
    img: &GrayF32,
    x: f64,
    y: f64,
    radius_px: f64,
    min_contrast: f32,
    max_asymmetry: f32,
) -> Option<RingResult> {
    let step = std::f64::consts::TAU / RING_SAMPLES as f64;
    let mut v = [0.0f32; RING_SAMPLES];
    for (k, s) in v.iter_mut().enumerate() {
        let t = k as f64 * step;
        *s = img.bilinear(x + radius_px * t.cos(), y + radius_px * t.sin())?;
    }
    let (lo, hi) = v
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), &s| {
            (l.min(s), h.max(s))
        });
    let contrast = hi - lo;
    if contrast.is_nan() || contrast < min_contrast {
        return None;
    }
    // Point symmetry: the ring at θ and θ + π sees the same square colour. This rejects
    // T-junctions at the pattern's outer edge (squares on one side, margin and frame on the
    // other), which can also show four sectors.
    let half = RING_SAMPLES / 2;
    let asym: f32 = (0..half).map(|k| (v[k] - v[k + half]).abs()).sum::<f32>() / half as f32;
    if asym > max_asymmetry * contrast {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    let bright = |k: usize| v[k % RING_SAMPLES] > mid;
    // Crossings: the angle where the ring passes `mid`, interpolated between samples.
    let mut crossings: Vec<(f64, bool)> = Vec::with_capacity(4);
    for k in 0..RING_SAMPLES {
        if bright(k) != bright(k + 1) {
            let (a, b) = (v[k], v[(k + 1) % RING_SAMPLES]);
            let f = if (b - a).abs() > f32::EPSILON {
                f64::from((mid - a) / (b - a))
            } else {
                0.5
            };
            // `true`: entering a bright sector.
            crossings.push(((k as f64 + f) * step, bright(k + 1)));
            if crossings.len() > 4 {
                return None;
            }
        }
    }
    if crossings.len() != 4 {
        return None;
    }
    // Each sector at least two samples wide.
    for i in 0..4 {
        let (t0, t1) = (crossings[i].0, crossings[(i + 1) % 4].0);
        let span = (t1 - t0).rem_euclid(std::f64::consts::TAU);
        if span < 1.5 * step {
            return None;
        }
    }
    // Dark sectors face each other: their middles differ by about π.
    let dark_mid = |i: usize| {
        let (t0, t1) = (crossings[i].0, crossings[(i + 1) % 4].0);
        t0 + 0.5 * (t1 - t0).rem_euclid(std::f64::consts::TAU)
    };
    let darks: Vec<f64> = (0..4).filter(|&i| !crossings[i].1).map(dark_mid).collect();
    let [d0, d1] = darks[..] else {
        return None;
    };
    let gap = (d1 - d0).rem_euclid(std::f64::consts::TAU);
    if (gap - std::f64::consts::PI).abs() > 0.6 {
        return None;
    }
    // Crossings 0 and 2 lie on one edge line, 1 and 3 on the other.
    let line = |t0: f64, t2: f64| {
        // Average the two directions as axial data (doubling the angles).
        let (c, s) = (
            (2.0 * t0).cos() + (2.0 * t2).cos(),
            (2.0 * t0).sin() + (2.0 * t2).sin(),
        );
        let t = 0.5 * s.atan2(c);
        Vector2::new(t.cos(), t.sin())
    };
    Some(RingResult {
        edge_a: line(crossings[0].0, crossings[2].0),
        edge_b: line(crossings[1].0, crossings[3].0),
        contrast,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn junction(angle_a: f64, angle_b: f64) -> GrayF32 {
        let (w, h) = (31usize, 31usize);
        let (na, nb) = (
            Vector2::new(-angle_a.sin(), angle_a.cos()),
            Vector2::new(-angle_b.sin(), angle_b.cos()),
        );
        let data = (0..w * h)
            .map(|i| {
                let p = Vector2::new((i % w) as f64 - 15.2, (i / w) as f64 - 14.9);
                if (p.dot(&na) > 0.0) == (p.dot(&nb) > 0.0) {
                    40.0
                } else {
                    200.0
                }
            })
            .collect();
        GrayF32::from_vec(w as u32, h as u32, data)
            .unwrap()
            .gaussian_blur(1.0)
    }

    #[test]
    fn recovers_edge_directions_of_a_skewed_corner() {
        let (a, b) = (0.3f64, 1.2f64);
        let img = junction(a, b);
        let r = ring_test(&img, 15.2, 14.9, 5.0, 12.0).unwrap();
        let axial = |v: Vector2<f64>, t: f64| (v.x * t.sin() - v.y * t.cos()).abs();
        let ok = |v: Vector2<f64>| axial(v, a) < 0.05 || axial(v, b) < 0.05;
        assert!(ok(r.edge_a) && ok(r.edge_b), "{r:?}");
        assert!((r.edge_a.dot(&r.edge_b)).abs() < 0.7);
    }

    #[test]
    fn rejects_an_l_corner_and_low_contrast() {
        let (w, h) = (31usize, 31usize);
        let l = GrayF32::from_vec(
            w as u32,
            h as u32,
            (0..w * h)
                .map(|i| {
                    if i % w > 15 && i / w > 15 {
                        200.0
                    } else {
                        40.0
                    }
                })
                .collect(),
        )
        .unwrap();
        assert!(ring_test(&l, 15.5, 15.5, 5.0, 12.0).is_none());
        let img = junction(0.0, 1.5);
        assert!(ring_test(&img, 15.2, 14.9, 5.0, 500.0).is_none());
        assert!(ring_test(&img, 1.0, 1.0, 5.0, 12.0).is_none());
    }
}
