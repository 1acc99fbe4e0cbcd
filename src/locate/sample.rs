//! A robust disparity for a box: the median of the valid disparities whose pixel centres lie in
//! a region of the disparity map, with their spread.

use super::PixelBox;
use crate::image::ImageBuf;
use crate::stats::{mad, median};

/// The disparity a box is located with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisparitySample {
    /// Median of the valid disparities, px.
    pub disparity_px: f64,
    /// Their median absolute deviation from the median (unscaled), px.
    pub mad_px: f64,
    /// How many valid disparities were used.
    pub valid_px: usize,
    /// How many pixel centres the region held.
    pub region_px: usize,
}

/// Samples `disparity` over the pixels whose centres lie inside `region` (pixel-edge
/// coordinates; at least the pixel under the region's centre). Invalid pixels (NaN, ±inf,
/// ≤ 0) are skipped. `None` when fewer than `min_valid` are valid.
#[must_use]
pub fn sample_disparity(
    disparity: &ImageBuf<f32>,
    region: &PixelBox,
    min_valid: usize,
) -> Option<DisparitySample> {
    let (w, h) = (f64::from(disparity.width()), f64::from(disparity.height()));
    // Pixel x's centre is at edge coordinate x + 0.5: inside when x_min ≤ x + 0.5 ≤ x_max.
    let range = |lo: f64, hi: f64, n: f64| -> Option<(u32, u32)> {
        let mut a = (lo - 0.5).ceil().max(0.0);
        let mut b = (hi - 0.5).floor().min(n - 1.0);
        if a > b {
            // A region narrower than a pixel: the pixel under its centre.
            let c = ((lo + hi) / 2.0).floor();
            a = c;
            b = c;
        }
        (a >= 0.0 && b <= n - 1.0 && a <= b).then_some((a as u32, b as u32))
    };
    let (x0, x1) = range(region.x_min, region.x_max, w)?;
    let (y0, y1) = range(region.y_min, region.y_max, h)?;
    let mut values = Vec::new();
    let mut region_px = 0usize;
    for y in y0..=y1 {
        for x in x0..=x1 {
            region_px += 1;
            if let Some(d) = disparity.get(x, y)
                && d.is_finite()
                && d > 0.0
            {
                values.push(f64::from(d));
            }
        }
    }
    if values.len() < min_valid.max(1) {
        return None;
    }
    Some(DisparitySample {
        disparity_px: median(&values)?,
        mad_px: mad(&values)?,
        valid_px: values.len(),
        region_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_the_region_skips_invalid_and_outliers() {
        // A ramp d = 10 + 0.1·x with a hole and a far outlier inside the region.
        let mut img = ImageBuf::filled(20, 10, f32::NAN);
        for y in 0..10 {
            for x in 0..20 {
                *img.get_mut(x, y).unwrap() = 10.0 + 0.1 * x as f32;
            }
        }
        *img.get_mut(5, 5).unwrap() = f32::NAN;
        *img.get_mut(6, 5).unwrap() = 90.0;
        // Pixel centres 4..=8 by 3..=7 (edges 4.0..9.0 hold centres 4.5..8.5).
        let r = PixelBox {
            x_min: 4.0,
            y_min: 3.0,
            x_max: 9.0,
            y_max: 8.0,
        };
        let s = sample_disparity(&img, &r, 3).unwrap();
        assert_eq!(s.region_px, 25);
        assert_eq!(s.valid_px, 24);
        assert!((s.disparity_px - 10.6).abs() < 1e-5, "{s:?}");
        assert!(s.mad_px < 0.21, "{s:?}");
        assert!(sample_disparity(&ImageBuf::filled(20, 10, f32::NAN), &r, 3).is_none());
    }
}
