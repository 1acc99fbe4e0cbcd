//! Image crops for reports: a square around a pixel of the raw left image, as PNG bytes.

use std::path::Path;

use super::RunError;
use crate::image::{AnyImage, ImageBuf};

/// A `2·half_px + 1` square crop of `image` centred on `uv` (pixel-centre convention), padded
/// with black outside the image, as 8-bit RGB PNG bytes.
///
/// # Errors
/// [`RunError::Step`] when the crop cannot be encoded.
pub fn crop_png(image: &AnyImage, uv: [f64; 2], half_px: u32) -> Result<Vec<u8>, RunError> {
    let side = 2 * half_px + 1;
    let (cx, cy) = (uv[0].round() as i64, uv[1].round() as i64);
    let mut data = Vec::with_capacity((side * side) as usize);
    for j in 0..i64::from(side) {
        for i in 0..i64::from(side) {
            let (x, y) = (cx + i - i64::from(half_px), cy + j - i64::from(half_px));
            let px = if x < 0 || y < 0 {
                None
            } else {
                rgb_at(image, x as u32, y as u32)
            };
            data.push(px.unwrap_or([0, 0, 0]));
        }
    }
    let buf = ImageBuf::from_vec(side, side, data).ok_or_else(|| RunError::Step {
        capture: String::new(),
        step: "cropping",
        reason: format!("a {side}x{side} crop"),
    })?;
    crate::io::encode_image(Path::new("crop.png"), &AnyImage::Rgb8(buf)).map_err(|e| {
        RunError::Step {
            capture: String::new(),
            step: "encoding a crop",
            reason: e.to_string(),
        }
    })
}

fn rgb_at(image: &AnyImage, x: u32, y: u32) -> Option<[u8; 3]> {
    match image {
        AnyImage::Gray8(i) => i.get(x, y).map(|g| [g; 3]),
        AnyImage::Gray16(i) => i.get(x, y).map(|g| [(g >> 8) as u8; 3]),
        AnyImage::Rgb8(i) => i.get(x, y),
        AnyImage::Rgb16(i) => i.get(x, y).map(|p| p.map(|c| (c >> 8) as u8)),
    }
}
