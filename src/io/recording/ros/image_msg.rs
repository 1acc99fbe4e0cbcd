//! `sensor_msgs/Image` (mono8, mono16, rgb8, bgr8, rgba8, bgra8, rgb16, bgr16; rows padded to
//! `step`) and `sensor_msgs/CompressedImage` (JPEG, PNG) → [`AnyImage`]. Alpha is dropped and
//! BGR reordered to RGB, as the image-file reader does.

use std::path::Path;

use super::MsgError;
use super::value::{MsgHeader, Value};
use crate::image::{AnyImage, ImageBuf};
use crate::io::image::file::decode_image;

/// Pixel layout of a raw image encoding: bytes per sample, samples per pixel, BGR order.
fn layout(encoding: &str) -> Option<(usize, usize, bool)> {
    Some(match encoding {
        "mono8" | "8UC1" => (1, 1, false),
        "mono16" | "16UC1" => (2, 1, false),
        "rgb8" => (1, 3, false),
        "bgr8" | "8UC3" => (1, 3, true),
        "rgba8" => (1, 4, false),
        "bgra8" | "8UC4" => (1, 4, true),
        "rgb16" => (2, 3, false),
        "bgr16" | "16UC3" => (2, 3, true),
        "rgba16" => (2, 4, false),
        "bgra16" => (2, 4, true),
        _ => return None,
    })
}

/// Decodes an Image message value: its header and pixels.
///
/// # Errors
/// [`MsgError::Invalid`] for an unsupported encoding, a `step` shorter than a row, or `data`
/// shorter than `height` rows.
pub fn image_from_msg(msg: &Value) -> Result<(MsgHeader, AnyImage), MsgError> {
    let header = msg.header()?;
    let height = msg.u32_of("height")?;
    let width = msg.u32_of("width")?;
    let encoding = msg.str_of("encoding")?;
    let big_endian = msg.bool_of("is_bigendian")?;
    let step = msg.u32_of("step")? as usize;
    let data = msg.bytes_of("data")?;
    let (bytes, samples, bgr) = layout(encoding).ok_or_else(|| {
        MsgError::Invalid(format!(
            "image encoding `{encoding}` is not supported (mono8, mono16, rgb8, bgr8, rgba8, \
             bgra8, rgb16, bgr16)"
        ))
    })?;
    let row = width as usize * bytes * samples;
    if step < row {
        return Err(MsgError::Invalid(format!(
            "step {step} is shorter than a row of {width} {encoding} pixels ({row} bytes)"
        )));
    }
    let need = if height == 0 {
        0
    } else {
        (height as usize - 1) * step + row
    };
    if data.len() < need {
        return Err(MsgError::Invalid(format!(
            "data holds {} bytes, {height} rows of step {step} need {need}",
            data.len()
        )));
    }
    let rows = (0..height as usize).map(|y| data.get(y * step..y * step + row).unwrap_or_default());
    let sample16 = |b: &[u8]| -> u16 {
        let a = [
            b.first().copied().unwrap_or(0),
            b.get(1).copied().unwrap_or(0),
        ];
        if big_endian {
            u16::from_be_bytes(a)
        } else {
            u16::from_le_bytes(a)
        }
    };
    let order = |p: [u16; 3]| if bgr { [p[2], p[1], p[0]] } else { p };
    let image = match (bytes, samples) {
        (1, 1) => ImageBuf::from_vec(width, height, rows.flatten().copied().collect())
            .map(AnyImage::Gray8),
        (2, 1) => ImageBuf::from_vec(
            width,
            height,
            rows.flat_map(|r| r.chunks_exact(2).map(sample16)).collect(),
        )
        .map(AnyImage::Gray16),
        (1, n) => ImageBuf::from_vec(
            width,
            height,
            rows.flat_map(|r| {
                r.chunks_exact(n).map(|p| {
                    let q = order([p[0], p[1], p[2]].map(u16::from));
                    q.map(|v| v as u8)
                })
            })
            .collect(),
        )
        .map(AnyImage::Rgb8),
        (_, n) => ImageBuf::from_vec(
            width,
            height,
            rows.flat_map(|r| {
                r.chunks_exact(2 * n)
                    .map(|p| order([sample16(&p[0..2]), sample16(&p[2..4]), sample16(&p[4..6])]))
            })
            .collect(),
        )
        .map(AnyImage::Rgb16),
    };
    let image = image.ok_or_else(|| MsgError::Invalid("pixel count mismatch".into()))?;
    Ok((header, image))
}

/// Decodes a CompressedImage message value (JPEG or PNG, recognised from the bytes).
///
/// # Errors
/// [`MsgError::Invalid`] for `compressedDepth` images and when the bytes do not decode.
pub fn compressed_image_from_msg(msg: &Value) -> Result<(MsgHeader, AnyImage), MsgError> {
    let header = msg.header()?;
    let format = msg.str_of("format")?;
    if format.contains("compressedDepth") {
        return Err(MsgError::Invalid(format!(
            "compressedDepth images (`{format}`) are not supported"
        )));
    }
    let data = msg.bytes_of("data")?;
    let decoded = decode_image(data, Path::new("(message data)"))
        .map_err(|e| MsgError::Invalid(format!("format `{format}`: {e}")))?;
    Ok((header, decoded.image))
}
