//! How coloured a fruit candidate is: the mean HSV saturation over the central disc of its
//! inscribed circle.
//!
//! Kiwifruit skin is brown — red above green above a much lower blue — so its saturation is
//! about 0.4–0.6 in sunlight and in shade alike (saturation is a ratio, indifferent to the
//! light's level). Overexposed sky, clouds and grey wire are nearly colourless: a red–green
//! ratio of a few levels of noise can pass the colour threshold there, but their saturation
//! stays under 0.1. The central disc keeps the outline's mixed pixels out of the mean.

use crate::image::ImageBuf;

/// HSV saturation of one pixel, `(max − min) / max` (0 for black).
#[must_use]
pub fn saturation(p: [u8; 3]) -> f64 {
    let max = p.iter().copied().max().unwrap_or(0);
    let min = p.iter().copied().min().unwrap_or(0);
    if max == 0 {
        0.0
    } else {
        f64::from(max - min) / f64::from(max)
    }
}

/// Mean [`saturation`] of the pixels whose centres lie within `radius_px` of `centre` (pixel
/// indices); 0 where no pixel does.
#[must_use]
pub fn disc_saturation(image: &ImageBuf<[u8; 3]>, centre: [f64; 2], radius_px: f64) -> f64 {
    let r = radius_px.max(0.5);
    let (w, h) = (f64::from(image.width()), f64::from(image.height()));
    let x0 = (centre[0] - r).ceil().max(0.0) as u32;
    let y0 = (centre[1] - r).ceil().max(0.0) as u32;
    let x1 = (centre[0] + r).floor().min(w - 1.0);
    let y1 = (centre[1] + r).floor().min(h - 1.0);
    if x1 < 0.0 || y1 < 0.0 {
        return 0.0;
    }
    let (mut sum, mut n) = (0.0, 0u32);
    for y in y0..=y1 as u32 {
        for x in x0..=x1 as u32 {
            let d = (f64::from(x) - centre[0]).hypot(f64::from(y) - centre[1]);
            if let (true, Some(p)) = (d <= r, image.get(x, y)) {
                sum += saturation(p);
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { sum / f64::from(n) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brown_is_saturated_white_and_grey_are_not() {
        assert!((saturation([130, 95, 55]) - 75.0 / 130.0).abs() < 1e-12);
        assert!(
            saturation([40, 29, 17]) > 0.5,
            "brown in shade stays saturated"
        );
        assert!(saturation([252, 250, 247]) < 0.03);
        assert!(saturation([90, 90, 90]) == 0.0 && saturation([0, 0, 0]) == 0.0);
    }

    #[test]
    fn the_disc_mean_ignores_what_lies_outside_it() {
        // A brown disc of radius 6 at (20, 20) on white.
        let img = ImageBuf::from_fn(40, 40, |x, y| {
            if (f64::from(x) - 20.0).hypot(f64::from(y) - 20.0) <= 6.0 {
                [130, 95, 55]
            } else {
                [250, 250, 250]
            }
        });
        let s = disc_saturation(&img, [20.0, 20.0], 3.0);
        assert!((s - 75.0 / 130.0).abs() < 1e-9, "{s}");
        assert!(disc_saturation(&img, [5.0, 5.0], 3.0) < 0.01);
        assert!(disc_saturation(&img, [-10.0, -10.0], 3.0) == 0.0);
    }
}
