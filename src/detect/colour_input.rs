//! The detector's input: an 8-bit RGB image, whatever the file held.

use super::DetectError;
use crate::image::{AnyImage, ImageBuf, U16_PER_U8_LEVEL};

/// `image` as 8-bit RGB (16-bit RGB rounded to 8 bits); a gray image is refused because every
/// colour feature the detector can use needs red and green.
///
/// # Errors
/// [`DetectError::Gray`] for a gray image.
pub fn colour_input(image: AnyImage) -> Result<ImageBuf<[u8; 3]>, DetectError> {
    match image {
        AnyImage::Rgb8(i) => Ok(i),
        AnyImage::Rgb16(i) => Ok(i.map(|p| {
            p.map(|v| {
                u8::try_from((u32::from(v) + 128) / u32::from(U16_PER_U8_LEVEL)).unwrap_or(255)
            })
        })),
        AnyImage::Gray8(i) => Err(DetectError::Gray {
            width: i.width(),
            height: i.height(),
        }),
        AnyImage::Gray16(i) => Err(DetectError::Gray {
            width: i.width(),
            height: i.height(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_colour_is_rounded_and_gray_is_refused() {
        let rgb16 = AnyImage::Rgb16(ImageBuf::filled(2, 1, [65535, 257, 128]));
        let rgb = colour_input(rgb16).ok().and_then(|i| i.get(1, 0));
        assert_eq!(rgb, Some([255, 1, 0]));
        let gray = colour_input(AnyImage::Gray8(ImageBuf::filled(3, 2, 7)));
        assert!(matches!(
            gray,
            Err(DetectError::Gray {
                width: 3,
                height: 2
            })
        ));
    }
}
