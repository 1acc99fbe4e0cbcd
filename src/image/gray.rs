//! Colour to gray: 8-bit gray as scikit-image's `img_as_ubyte(rgb2gray(image))` computes it
//! (the sky mask's reference), float gray on the 8-bit scale for the board detector, and the
//! one rule by which both put 16-bit values onto the 8-bit scale.

use super::{AnyImage, ImageBuf};

/// 16-bit levels per 8-bit level: a 16-bit value `v` is `v / 257` on the 8-bit scale, for every
/// conversion in the crate (8-bit gray rounds it to the nearest level, float gray keeps it).
///
/// Why 257 and not 256 (`v >> 8`): 257 = 65535 / 255 maps full scale onto full scale, the
/// rescaling that the PNG specification and libpng's accurate `png_set_scale_16` use, and the
/// exact inverse of the usual 8 → 16-bit expansion `v · 257`. The board detector's thresholds
/// (`DetectConfig::min_contrast`, in 8-bit gray levels) therefore mean the same contrast on a
/// 16-bit image: an 8-bit image and its 16-bit expansion give identical gray values and
/// identical corners. OpenCV defines no rule to follow here: `findChessboardCorners` accepts
/// only 8-bit images and leaves the conversion to the caller; its `imread` drops the low byte
/// (`png_set_strip_16`, i.e. `v >> 8`) and `imshow` divides by 256, which read a 16-bit white
/// (65535) as 255.996 and shrink every contrast by 0.4 %. scikit-image agrees with 257 for
/// colour (`rgb2gray` scales by 1/65535, `img_as_ubyte` then rounds `255·Y`) and truncates with
/// `>> 8` only for 16-bit gray; this crate uses the colour rule for gray too.
pub const U16_PER_U8_LEVEL: u16 = 257;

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

impl LumaWeights {
    /// ITU-R BT.601: 0.299, 0.587, 0.114, OpenCV's `COLOR_RGB2GRAY` (the board detector's).
    pub const BT601: Self = Self {
        r: 0.299,
        g: 0.587,
        b: 0.114,
    };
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

/// `v / 257` rounded to the nearest integer: `(v + 128) / 257` in integers (257 is odd, so
/// there are no ties).
fn u16_to_u8(v: u16) -> u8 {
    let level = (u32::from(v) + 128) / u32::from(U16_PER_U8_LEVEL);
    // At most (65535 + 128) / 257 = 255.
    #[allow(clippy::cast_possible_truncation)]
    let level = level as u8;
    level
}

/// Gray levels on the 8-bit scale (0–255) as `f32`, from any image: RGB weighted by
/// `weights` (in `f32`), 16-bit values divided by [`U16_PER_U8_LEVEL`].
#[must_use]
pub fn gray_f32(image: &AnyImage, weights: &LumaWeights) -> ImageBuf<f32> {
    let (wr, wg, wb) = (weights.r as f32, weights.g as f32, weights.b as f32);
    let luma = |r: f32, g: f32, b: f32| wr * r + wg * g + wb * b;
    let u16_scale = f32::from(U16_PER_U8_LEVEL);
    match image {
        AnyImage::Gray8(i) => i.map(f32::from),
        AnyImage::Gray16(i) => i.map(|v| f32::from(v) / u16_scale),
        AnyImage::Rgb8(i) => i.map(|[r, g, b]| luma(f32::from(r), f32::from(g), f32::from(b))),
        AnyImage::Rgb16(i) => {
            i.map(|[r, g, b]| luma(f32::from(r), f32::from(g), f32::from(b)) / u16_scale)
        }
    }
}

/// An 8-bit gray image from any image.
///
/// - 8-bit gray: unchanged.
/// - 16-bit gray: `v / 257` rounded to the nearest level ([`U16_PER_U8_LEVEL`]; skimage's
///   `img_as_ubyte` truncates `v >> 8` instead, one level lower for 16256 of the 65536
///   values).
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
        AnyImage::Gray16(g) => g.map(u16_to_u8),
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
        assert_eq!(gray8(&g16, &w).as_slice(), &[255, 2]);
        assert_eq!(u16_to_u8(128), 0);
        assert_eq!(u16_to_u8(129), 1);
        assert_eq!(u16_to_u8(200 * 257), 200);
        assert_eq!(to_u8(2.5 / 255.0 + 1e-12), 3);
        assert_eq!(to_u8(-1.0), 0);
        assert_eq!(to_u8(2.0), 255);
    }

    #[test]
    fn float_gray_is_the_detectors_rule() {
        // The BT.601 weights reach f32 unchanged by the detour through f64: 8-bit RGB gives
        // the same floats as the detector's former f32 literals.
        let w = LumaWeights::BT601;
        assert_eq!(
            (w.r as f32, w.g as f32, w.b as f32),
            (0.299f32, 0.587f32, 0.114f32)
        );
        let rgb = AnyImage::Rgb8(ImageBuf::from_vec(1, 1, vec![[10, 200, 33]]).unwrap());
        let expect = 0.299f32 * 10.0 + 0.587f32 * 200.0 + 0.114f32 * 33.0;
        assert_eq!(gray_f32(&rgb, &w).as_slice(), &[expect]);
        // An 8-bit image and its 16-bit expansion give the same gray values.
        let g8 = ImageBuf::from_vec(4, 1, vec![0u8, 1, 128, 255]).unwrap();
        let g16 = g8.map(|v| u16::from(v) * U16_PER_U8_LEVEL);
        assert_eq!(
            gray_f32(&AnyImage::Gray8(g8.clone()), &w),
            gray_f32(&AnyImage::Gray16(g16.clone()), &w)
        );
        assert_eq!(gray8(&AnyImage::Gray16(g16), &w), g8);
    }
}
