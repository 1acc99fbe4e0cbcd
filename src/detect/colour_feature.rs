//! The colour feature that separates kiwifruit from leaves and sky, as an 8-bit image.
//!
//! Chosen by measurement on `synth field` captures (README, "Fruit detection"): the
//! normalised red–green difference `(R − G)/(R + G)` separates fruit pixels from the rest best
//! (Fisher ratio of kiwi against non-fruit pixels, mean over 12 captures of seeds 1–4: 7.4,
//! against 7.0 for plain R − G, 3.1 for HSV hue distance and 1.4 for Lab a*). It is
//! also a ratio, so a multiplicative illumination `f = i · r` cancels: shade and sun give the
//! same value, which is what the homomorphic filter buys for gray levels.

use crate::image::ImageBuf;

/// Which colour feature is thresholded.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ColourFeature {
    /// `(R − G)/(R + G + eps)`: the normalised red–green difference.
    NormalisedRg,
    /// `R − G`: paper 000's colour difference.
    Rg,
    /// HSV hue (paper 000's H channel), as closeness to orange-brown (hue 30°).
    HsvHue,
}

/// The feature as an 8-bit image, `128 + gain · value` clipped to 0..=255 (for R − G the value
/// is in levels / 255, so `gain` 256 keeps one level per level; for hue it is
/// `0.5 − |hue − 30°| / 360°`, in turns). Higher is more fruit-like.
#[must_use]
pub fn colour_feature(
    image: &ImageBuf<[u8; 3]>,
    feature: ColourFeature,
    gain: f64,
    eps: f64,
) -> ImageBuf<u8> {
    let gain = gain as f32;
    let eps = eps as f32;
    ImageBuf::from_rows_par(image.width(), image.height(), 0u8, |y, row| {
        let src = image.row(y as u32);
        for (o, &[r, g, b]) in row.iter_mut().zip(src) {
            let (r, g, b) = (f32::from(r), f32::from(g), f32::from(b));
            let v = match feature {
                ColourFeature::NormalisedRg => (r - g) / (r + g + eps),
                ColourFeature::Rg => (r - g) / 255.0,
                ColourFeature::HsvHue => 0.5 - hue_distance(r, g, b, 30.0) / 360.0,
            };
            *o = (128.0 + gain * v).round().clamp(0.0, 255.0) as u8;
        }
    })
}

/// The angular distance of the HSV hue of `(r, g, b)` from `target_deg`, degrees (0..=180;
/// 180 for a gray pixel, which has no hue).
fn hue_distance(r: f32, g: f32, b: f32, target_deg: f32) -> f32 {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    if d <= 0.0 {
        return 180.0;
    }
    let h = if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let diff = (h - target_deg).rem_euclid(360.0);
    diff.min(360.0 - diff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fruit_is_above_leaves_and_sky_under_any_light() {
        let px = |c: [u8; 3]| {
            let img = ImageBuf::filled(1, 1, c);
            colour_feature(&img, ColourFeature::NormalisedRg, 256.0, 10.0)
                .get(0, 0)
                .unwrap()
        };
        let (kiwi, kiwi_shade) = (px([120, 90, 50]), px([60, 45, 25]));
        let (leaf, sky) = (px([30, 60, 20]), px([150, 190, 240]));
        assert!(kiwi > 140 && kiwi_shade > 135, "{kiwi} {kiwi_shade}");
        assert!(leaf < 100 && sky < 128, "{leaf} {sky}");
        // Halving the light moves the ratio by under 3 levels.
        assert!(kiwi.abs_diff(kiwi_shade) <= 3);
        let hue = |c: [u8; 3]| {
            colour_feature(
                &ImageBuf::filled(1, 1, c),
                ColourFeature::HsvHue,
                256.0,
                0.0,
            )
            .get(0, 0)
            .unwrap()
        };
        assert!(hue([120, 90, 50]) > hue([30, 60, 20]));
        assert_eq!(hue_distance(10.0, 10.0, 10.0, 30.0), 180.0);
    }
}
