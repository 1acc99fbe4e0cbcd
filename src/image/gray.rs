//! Colour to 8-bit gray, as scikit-image's `img_as_ubyte(rgb2gray(image))` computes it.

use super::{AnyImage, ImageBuf};

/// Luma weights of R, G and B.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct LumaWeights {
    /// Weight of red.
    pub r: f64,
    /// Weight of green.
    pub g: f64,
    /// Weight of blue.
    pub b: f64,
}

impl Default for LumaWeights {
    /// scikit-image's `rgb2gray`: 0.2125, 0.7154, 0.0721 (Rec. 709 / sRGB primaries).
    fn default() -> Self {
        Self {
            r: 0.2125,
            g: 0.7154,
            b: 0.0721,
        }
    }
}

/// Rounds `y·255` half to even, as `np.rint`, and clips to 0..=255.
fn to_u8(y: f64) -> u8 {
    let v = (y * 255.0).round_ties_even().clamp(0.0, 255.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let v = v as u8;
    v
}

/// An 8-bit gray image from any image.
///
/// - 8-bit gray: unchanged.
/// - 16-bit gray: `v >> 8`, skimage's `img_as_ubyte` for `uint16`.
/// - RGB: each channel scaled to [0, 1] by multiplying with `1/255` (or `1/65535`), as
///   `img_as_float` does, then `Y = (w_r·R + w_g·G) + w_b·B` in `f64` and `rint(255·Y)`.
///
/// skimage computes `Y` with a NumPy matrix product whose rounding of the last bit depends on
/// the array's layout (BLAS kernels): the same pixel can differ by one ulp between a 1×1 and a
/// large image. After rounding to 8 bits that matters only where `255·Y` lies within an ulp of
/// a half: over all 2²⁴ colours laid out as one image, 146 (9 per million) get the other
/// neighbouring gray level; everything else is identical.
#[must_use]
pub fn gray8(image: &AnyImage, weights: &LumaWeights) -> ImageBuf<u8> {
    let luma = |r: f64, g: f64, b: f64| to_u8((r * weights.r + g * weights.g) + b * weights.b);
    match image {
        AnyImage::Gray8(g) => g.clone(),
        AnyImage::Gray16(g) => g.map(|v| u8::try_from(v >> 8).unwrap_or(u8::MAX)),
        AnyImage::Rgb8(c) => {
            let s = 1.0 / 255.0;
            c.map(|[r, g, b]| luma(f64::from(r) * s, f64::from(g) * s, f64::from(b) * s))
        }
        AnyImage::Rgb16(c) => {
            let s = 1.0 / 65535.0;
            c.map(|[r, g, b]| luma(f64::from(r) * s, f64::from(g) * s, f64::from(b) * s))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let w = LumaWeights::default();
        let img = AnyImage::Rgb8(
            ImageBuf::from_vec(
                4,
                1,
                vec![[255, 255, 255], [0, 0, 0], [255, 0, 0], [0, 0, 255]],
            )
            .unwrap(),
        );
        // 255·0.2125 = 54.19 → 54; 255·0.0721 = 18.39 → 18.
        assert_eq!(gray8(&img, &w).as_slice(), &[255, 0, 54, 18]);
        let g16 = AnyImage::Gray16(ImageBuf::from_vec(2, 1, vec![65535, 511]).unwrap());
        assert_eq!(gray8(&g16, &w).as_slice(), &[255, 1]);
        assert_eq!(to_u8(2.5 / 255.0 + 1e-12), 3);
        assert_eq!(to_u8(-1.0), 0);
        assert_eq!(to_u8(2.0), 255);
    }
}
