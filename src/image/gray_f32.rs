//! The board detector's gray image: `f32` gray levels on the 8-bit scale.

use super::{AnyImage, ImageBuf, LumaWeights, gray_f32};

/// A gray image in `f32` gray levels (0–255, whatever the input's depth). Sub-pixel corner
/// refinement needs the values between 8-bit levels that 16-bit input and blurring give.
pub type GrayF32 = ImageBuf<f32>;

impl ImageBuf<f32> {
    /// From an 8-bit gray image.
    #[must_use]
    pub fn from_gray8(img: &ImageBuf<u8>) -> Self {
        img.map(f32::from)
    }

    /// From any image, as the board detector reads it: RGB turned to gray with ITU-R BT.601
    /// weights (OpenCV's `COLOR_RGB2GRAY`), 16-bit values put onto the 8-bit scale by the
    /// crate's one rule ([`gray_f32`]).
    #[must_use]
    pub fn from_any(img: &AnyImage) -> Self {
        gray_f32(img, &LumaWeights::BT601)
    }
}
