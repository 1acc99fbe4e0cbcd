//! PNG and JPEG image files (8- and 16-bit, gray and RGB) through the `image` crate.
//!
//! Reading checks the size the header claims before anything is decoded: at most
//! [`MAX_IMAGE_SIDE_PX`] per side and [`MAX_DECODED_BYTES`] of decoded pixels, so a 17-byte
//! header claiming 10⁶ × 10⁶ pixels ends with [`IoError::TooLarge`], not an allocation.

use std::io::Cursor;
use std::path::Path;

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{FilterType, PngEncoder};
use image::{ColorType, DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader, Limits};

use crate::image::{AnyImage, ImageBuf};
use crate::io::{IoError, png_compression, write_atomic};

/// The largest width or height accepted when reading an image, pixels.
pub const MAX_IMAGE_SIDE_PX: u32 = 1 << 16;

/// The largest decoded pixel buffer accepted when reading an image, bytes (2 GiB).
pub const MAX_DECODED_BYTES: u64 = 1 << 31;

/// The quality `write_image` gives JPEG files (fixed, so outputs are deterministic).
pub const JPEG_QUALITY: u8 = 95;

/// What [`decode_image`] found: the pixels and the file's own pixel layout.
pub(crate) struct Decoded {
    /// The pixels (alpha dropped).
    pub image: AnyImage,
    /// The colour type stored in the file, before alpha was dropped.
    pub file_color: ColorType,
    /// `PNG` or `JPEG`.
    pub format: &'static str,
}

/// Reads a PNG or JPEG image; the format is recognised from the file's content.
///
/// PNG: 8- and 16-bit gray, gray + alpha, RGB and RGBA; palette and 1/2/4-bit images are
/// expanded to 8 bits. **Alpha is dropped** (not composited): gray + alpha becomes gray,
/// RGBA becomes RGB, since nothing in the toolkit uses transparency. JPEG: 8-bit gray or RGB.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be read, [`IoError::UnknownFormat`] when it is neither
/// PNG nor JPEG, [`IoError::TooLarge`] when the header claims more than [`MAX_IMAGE_SIDE_PX`]
/// per side or [`MAX_DECODED_BYTES`], [`IoError::Format`] when decoding fails (truncated or
/// corrupt file).
pub fn read_image(path: &Path) -> Result<AnyImage, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    Ok(decode_image(&bytes, path)?.image)
}

/// `PNG` or `JPEG` for a guessed format; anything else is [`IoError::UnknownFormat`].
fn png_or_jpeg(format: Option<ImageFormat>, path: &Path) -> Result<&'static str, IoError> {
    match format {
        Some(ImageFormat::Png) => Ok("PNG"),
        Some(ImageFormat::Jpeg) => Ok("JPEG"),
        other => Err(IoError::UnknownFormat {
            reason: format!("content is neither PNG nor JPEG (looks like {other:?})"),
            path: path.into(),
        }),
    }
}

/// An image file's `(width, height)` in pixels from its header alone (PNG, JPEG): nothing is
/// decoded, so sizing a folder of images costs a few kB of reading per file.
///
/// # Errors
/// [`IoError::Os`] when the file cannot be opened, [`IoError::UnknownFormat`] when it is neither
/// PNG nor JPEG, [`IoError::Format`] when the header is bad.
pub fn read_image_size(path: &Path) -> Result<(u32, u32), IoError> {
    let reader = ImageReader::open(path)
        .map_err(|e| IoError::os("open", path, e))?
        .with_guessed_format()
        .map_err(|e| IoError::os("read", path, e))?;
    let format = png_or_jpeg(reader.format(), path)?;
    reader
        .into_dimensions()
        .map_err(|e| image_error(format, path, e))
}

/// Decodes PNG or JPEG bytes; `path` is only used in error messages.
pub(crate) fn decode_image(bytes: &[u8], path: &Path) -> Result<Decoded, IoError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| IoError::os("read", path, e))?;
    let format = png_or_jpeg(reader.format(), path)?;
    if format == "JPEG" && !jpeg_is_complete(bytes) {
        // zune-jpeg fills a cut-off scan with made-up pixels instead of failing.
        return Err(IoError::format(
            format,
            path,
            Some(format!("byte {}", bytes.len())),
            "truncated: no end-of-image marker after the last scan",
        ));
    }
    let mut reader = reader;
    // Width/height are checked by hand below so that the error carries the claimed size; the
    // allocation limit also bounds what the decoders allocate for ancillary chunks.
    let mut limits = Limits::default();
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    reader.limits(limits);
    let decoder = reader
        .into_decoder()
        .map_err(|e| image_error(format, path, e))?;
    let (width, height) = decoder.dimensions();
    let total = decoder.total_bytes();
    if width > MAX_IMAGE_SIDE_PX || height > MAX_IMAGE_SIDE_PX || total > MAX_DECODED_BYTES {
        return Err(IoError::TooLarge {
            format,
            what: "pixels",
            claimed: u64::from(width) * u64::from(height),
            limit: format!(
                "{width} × {height} exceeds the limit of {MAX_IMAGE_SIDE_PX} pixels per side \
                 and {MAX_DECODED_BYTES} decoded bytes"
            ),
            path: path.into(),
        });
    }
    if width == 0 || height == 0 {
        return Err(IoError::format(
            format,
            path,
            None,
            format!("empty image: {width} × {height}"),
        ));
    }
    let file_color = decoder.color_type();
    let dynamic = DynamicImage::from_decoder(decoder).map_err(|e| image_error(format, path, e))?;
    let image = any_from_dynamic(dynamic).ok_or_else(|| {
        IoError::format(
            format,
            path,
            None,
            format!("unsupported pixel type {file_color:?}"),
        )
    })?;
    Ok(Decoded {
        image,
        file_color,
        format,
    })
}

/// Whether an end-of-image marker (`FF D9`) follows the last start-of-scan (`FF DA`).
/// Entropy-coded data never holds `FF D9` (an `FF` there is stuffed as `FF 00`), and markers
/// of embedded thumbnails come before the main image's scans.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let last_sos = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    let last_eoi = bytes.windows(2).rposition(|w| w == [0xFF, 0xD9]);
    matches!((last_sos, last_eoi), (Some(s), Some(e)) if e > s)
}

/// Maps a decoder error to ours: limits become `TooLarge`, everything else a format error.
fn image_error(format: &'static str, path: &Path, e: ImageError) -> IoError {
    match e {
        // The decoder stops before it reports the size it read: say what the limit is.
        ImageError::Limits(l) => IoError::format(
            format,
            path,
            Some("header".into()),
            format!(
                "the image needs more than the limit of {MAX_DECODED_BYTES} decoded bytes ({l})"
            ),
        ),
        ImageError::IoError(io) => IoError::format(format, path, None, io.to_string()),
        other => IoError::format(format, path, None, other.to_string()),
    }
}

/// Converts a decoded image, dropping alpha; `None` for float pixel types.
fn any_from_dynamic(d: DynamicImage) -> Option<AnyImage> {
    let (w, h) = (d.width(), d.height());
    let img = match d {
        DynamicImage::ImageLuma8(b) => AnyImage::Gray8(ImageBuf::from_vec(w, h, b.into_raw())?),
        DynamicImage::ImageLumaA8(b) => {
            AnyImage::Gray8(ImageBuf::from_vec(w, h, every_nth(b.as_raw(), 2))?)
        }
        DynamicImage::ImageLuma16(b) => AnyImage::Gray16(ImageBuf::from_vec(w, h, b.into_raw())?),
        DynamicImage::ImageLumaA16(b) => {
            AnyImage::Gray16(ImageBuf::from_vec(w, h, every_nth(b.as_raw(), 2))?)
        }
        DynamicImage::ImageRgb8(b) => AnyImage::Rgb8(ImageBuf::from_vec(w, h, rgb(b.as_raw(), 3))?),
        DynamicImage::ImageRgba8(b) => {
            AnyImage::Rgb8(ImageBuf::from_vec(w, h, rgb(b.as_raw(), 4))?)
        }
        DynamicImage::ImageRgb16(b) => {
            AnyImage::Rgb16(ImageBuf::from_vec(w, h, rgb(b.as_raw(), 3))?)
        }
        DynamicImage::ImageRgba16(b) => {
            AnyImage::Rgb16(ImageBuf::from_vec(w, h, rgb(b.as_raw(), 4))?)
        }
        _ => return None,
    };
    Some(img)
}

/// The first sample of every `n`-sample pixel.
fn every_nth<T: Copy>(raw: &[T], n: usize) -> Vec<T> {
    raw.chunks_exact(n).map(|c| c[0]).collect()
}

/// The first three samples of every `n`-sample pixel.
fn rgb<T: Copy>(raw: &[T], n: usize) -> Vec<[T; 3]> {
    raw.chunks_exact(n).map(|c| [c[0], c[1], c[2]]).collect()
}

/// How a file name's extension asks to be written.
#[derive(Clone, Copy, PartialEq, Eq)]
enum WriteFormat {
    Png,
    Jpeg,
}

fn write_format(path: &Path) -> Result<WriteFormat, IoError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => Ok(WriteFormat::Png),
        "jpg" | "jpeg" => Ok(WriteFormat::Jpeg),
        _ => Err(IoError::UnknownFormat {
            reason: format!("extension '{ext}': images are written as .png, .jpg or .jpeg"),
            path: path.into(),
        }),
    }
}

/// Writes an image, atomically; the format follows the extension.
///
/// `.png`: any [`AnyImage`] (16-bit kept). `.jpg`/`.jpeg`: 8-bit gray or RGB, baseline JPEG at
/// quality [`JPEG_QUALITY`]. Output is deterministic (fixed compression settings; PNG's deflate
/// effort is the process-wide [`crate::io::png_compression`], which never changes the pixels).
///
/// # Errors
/// [`IoError::UnknownFormat`] for another extension, [`IoError::Unrepresentable`] for a 16-bit
/// image written as JPEG, [`IoError::Os`] when writing fails.
pub fn write_image(path: &Path, image: &AnyImage) -> Result<(), IoError> {
    let bytes = encode_image(path, image)?;
    write_atomic(path, &bytes)
}

/// Encodes an image the way [`write_image`] writes it; `path` picks the format, and PNG's
/// deflate effort is the process-wide [`png_compression`].
pub(crate) fn encode_image(path: &Path, image: &AnyImage) -> Result<Vec<u8>, IoError> {
    encode_image_with(path, image, png_compression())
}

/// [`encode_image`] at a given PNG compression.
pub(crate) fn encode_image_with(
    path: &Path,
    image: &AnyImage,
    compression: crate::io::PngCompression,
) -> Result<Vec<u8>, IoError> {
    let format = write_format(path)?;
    let dynamic = dynamic_from_any(image).ok_or_else(|| IoError::Unrepresentable {
        format: "PNG",
        reason: "pixel buffer length disagrees with the image size".into(),
        path: path.into(),
    })?;
    let mut out = Vec::new();
    let result = match format {
        WriteFormat::Png => dynamic.write_with_encoder(PngEncoder::new_with_quality(
            &mut out,
            compression.compression_type(),
            FilterType::Adaptive,
        )),
        WriteFormat::Jpeg => {
            if matches!(image, AnyImage::Gray16(_) | AnyImage::Rgb16(_)) {
                return Err(IoError::Unrepresentable {
                    format: "JPEG",
                    reason: "a 16-bit image cannot be stored in an 8-bit JPEG; write it as .png"
                        .into(),
                    path: path.into(),
                });
            }
            dynamic.write_with_encoder(JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY))
        }
    };
    let name = if format == WriteFormat::Png {
        "PNG"
    } else {
        "JPEG"
    };
    result.map_err(|e| IoError::Unrepresentable {
        format: name,
        reason: e.to_string(),
        path: path.into(),
    })?;
    Ok(out)
}

/// The `image` crate's form of an image (`None` only if a buffer's length were inconsistent).
fn dynamic_from_any(image: &AnyImage) -> Option<DynamicImage> {
    let (w, h) = (image.width(), image.height());
    let flat3 = |px: &[[u16; 3]]| px.iter().flatten().copied().collect::<Vec<u16>>();
    match image {
        AnyImage::Gray8(b) => {
            image::GrayImage::from_raw(w, h, b.as_slice().to_vec()).map(DynamicImage::ImageLuma8)
        }
        AnyImage::Gray16(b) => {
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, b.as_slice().to_vec())
                .map(DynamicImage::ImageLuma16)
        }
        AnyImage::Rgb8(b) => {
            let flat: Vec<u8> = b.as_slice().iter().flatten().copied().collect();
            image::RgbImage::from_raw(w, h, flat).map(DynamicImage::ImageRgb8)
        }
        AnyImage::Rgb16(b) => {
            image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, flat3(b.as_slice()))
                .map(DynamicImage::ImageRgb16)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(name: &str, img: &AnyImage) -> AnyImage {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        write_image(&p, img).unwrap();
        read_image(&p).unwrap()
    }

    #[test]
    fn size_from_the_header_only() {
        let dir = tempfile::tempdir().unwrap();
        let noise = ImageBuf::from_fn(300, 200, |x, y| {
            (x.wrapping_mul(2654435761) ^ y.wrapping_mul(40503)) as u8
        });
        for name in ["s.png", "s.jpg"] {
            let p = dir.path().join(name);
            write_image(&p, &AnyImage::Gray8(noise.clone())).unwrap();
            assert_eq!(read_image_size(&p).unwrap(), (300, 200));
            // Cut to half: the header is all there, most pixels are not.
            let bytes = std::fs::read(&p).unwrap();
            let cut = dir.path().join(format!("cut-{name}"));
            std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
            assert_eq!(read_image_size(&cut).unwrap(), (300, 200), "{name}");
            assert!(read_image(&cut).is_err());
        }
        assert!(read_image_size(&dir.path().join("none.png")).is_err());
    }

    fn gray8() -> ImageBuf<u8> {
        ImageBuf::from_fn(7, 5, |x, y| (x * 37 + y * 11) as u8)
    }
    fn gray16() -> ImageBuf<u16> {
        ImageBuf::from_fn(7, 5, |x, y| (x * 9001 + y * 1234 + 1) as u16)
    }

    #[test]
    fn png_roundtrip_every_pixel_type_is_exact() {
        let rgb8 = ImageBuf::from_fn(6, 4, |x, y| [x as u8 * 40, y as u8 * 60, 255 - x as u8]);
        let rgb16 = ImageBuf::from_fn(6, 4, |x, y| {
            [x as u16 * 10_000, y as u16 * 16_000 + 7, 65_535 - x as u16]
        });
        for img in [
            AnyImage::Gray8(gray8()),
            AnyImage::Gray16(gray16()),
            AnyImage::Rgb8(rgb8),
            AnyImage::Rgb16(rgb16),
        ] {
            assert_eq!(roundtrip("a.png", &img), img);
        }
    }

    #[test]
    fn every_png_compression_stores_the_same_pixels() {
        use crate::io::PngCompression;
        // Textured enough that the levels' deflate streams differ.
        let rgb = ImageBuf::from_fn(97, 61, |x, y| {
            let v = (x * 31 + y * 17 + (x * y) % 13) as u8;
            [v, v.wrapping_mul(3), (x ^ y) as u8]
        });
        let deep = ImageBuf::from_fn(97, 61, |x, y| (x * 641 + y * 977) as u16);
        for img in [AnyImage::Rgb8(rgb), AnyImage::Gray16(deep)] {
            let mut sizes = Vec::new();
            for level in [
                PngCompression::Fast,
                PngCompression::Default,
                PngCompression::Best,
            ] {
                let bytes = encode_image_with(Path::new("a.png"), &img, level).unwrap();
                let back = decode_image(&bytes, Path::new("a.png")).unwrap().image;
                assert_eq!(back, img, "{level:?}");
                sizes.push(bytes.len());
            }
            assert!(sizes[2] <= sizes[1], "{sizes:?}");
        }
    }

    #[test]
    fn png_writes_are_deterministic() {
        let img = AnyImage::Gray16(gray16());
        let a = encode_image(Path::new("x.png"), &img).unwrap();
        let b = encode_image(Path::new("x.png"), &img).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn jpeg_roundtrip_is_close_and_refuses_16_bit() {
        // A smooth image: JPEG at quality 95 keeps it within a few grey levels.
        let g = ImageBuf::from_fn(32, 16, |x, y| (60 + 3 * x + 2 * y) as u8);
        let AnyImage::Gray8(back) = roundtrip("a.jpg", &AnyImage::Gray8(g.clone())) else {
            panic!("gray JPEG read back as another type");
        };
        let worst = g
            .as_slice()
            .iter()
            .zip(back.as_slice())
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .max()
            .unwrap();
        assert!(worst <= 3, "max error {worst}");
        let rgb = ImageBuf::from_fn(32, 16, |x, y| [(50 + 4 * x) as u8, (90 + 3 * y) as u8, 128]);
        let AnyImage::Rgb8(back) = roundtrip("b.jpeg", &AnyImage::Rgb8(rgb.clone())) else {
            panic!("RGB JPEG read back as another type");
        };
        let worst = rgb
            .as_slice()
            .iter()
            .zip(back.as_slice())
            .flat_map(|(a, b)| (0..3).map(move |c| (i32::from(a[c]) - i32::from(b[c])).abs()))
            .max()
            .unwrap();
        assert!(worst <= 6, "max error {worst}");
        let err = write_image(Path::new("/tmp/x16.jpg"), &AnyImage::Gray16(gray16())).unwrap_err();
        assert!(matches!(err, IoError::Unrepresentable { .. }), "{err}");
    }

    #[test]
    fn alpha_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rgba.png");
        let rgba = image::RgbaImage::from_fn(3, 2, |x, y| image::Rgba([x as u8, y as u8, 9, 17]));
        rgba.save(&p).unwrap();
        let AnyImage::Rgb8(got) = read_image(&p).unwrap() else {
            panic!("RGBA not read as RGB");
        };
        assert_eq!(got.get(2, 1), Some([2, 1, 9]));
        let la = image::ImageBuffer::<image::LumaA<u16>, _>::from_fn(3, 2, |x, _| {
            image::LumaA([1000 * x as u16 + 5, 3])
        });
        let p = dir.path().join("la16.png");
        DynamicImage::ImageLumaA16(la).save(&p).unwrap();
        let AnyImage::Gray16(got) = read_image(&p).unwrap() else {
            panic!("gray+alpha 16 not read as gray 16");
        };
        assert_eq!(got.row(0), &[5, 1005, 2005]);
    }

    /// PNG's CRC-32 (polynomial 0xEDB88320), bitwise: enough to forge a header in a test.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn huge_header_is_refused_before_decoding() {
        let mut png = encode_image(Path::new("a.png"), &AnyImage::Gray8(gray8())).unwrap();
        // IHDR data starts at byte 16: width, height (big-endian), then its CRC at 29..33.
        png[16..20].copy_from_slice(&1_000_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&1_000_000u32.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("huge.png");
        std::fs::write(&p, &png).unwrap();
        match read_image(&p).unwrap_err() {
            IoError::TooLarge { claimed, .. } => assert_eq!(claimed, 1_000_000_000_000),
            other => panic!("expected TooLarge, got {other}"),
        }
    }

    #[test]
    fn truncated_png_is_an_error_naming_the_file() {
        let png = encode_image(Path::new("a.png"), &AnyImage::Gray16(gray16())).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cut.png");
        for cut in [0, 8, 20, 33, png.len() / 2, png.len() - 13] {
            std::fs::write(&p, &png[..cut]).unwrap();
            let err = read_image(&p).unwrap_err();
            assert!(err.to_string().contains("cut.png"), "{err}");
        }
    }

    #[test]
    fn truncation_at_every_byte_is_an_error_or_the_whole_image() {
        // A PNG cut just before IEND, or a JPEG cut inside its end marker, still holds every
        // pixel, and decoders accept it; any other cut must be an error.
        for name in ["a.png", "a.jpg"] {
            let bytes = encode_image(Path::new(name), &AnyImage::Rgb8(rgb_small())).unwrap();
            let full = decode_image(&bytes, Path::new("t")).unwrap().image;
            let mut accepted = Vec::new();
            for cut in 0..bytes.len() {
                if let Ok(d) = decode_image(&bytes[..cut], Path::new("t")) {
                    assert_eq!(d.image, full, "{name} cut at {cut} of {}", bytes.len());
                    accepted.push(bytes.len() - cut);
                }
            }
            assert!(
                accepted.iter().all(|&missing| missing <= 12),
                "{name}: {accepted:?}"
            );
        }
    }

    fn rgb_small() -> ImageBuf<[u8; 3]> {
        ImageBuf::from_fn(5, 4, |x, y| [x as u8 * 50, y as u8 * 60, 7])
    }

    proptest::proptest! {
        #[test]
        fn corruption_never_panics(
            edits in proptest::collection::vec((0usize..4096, proptest::num::u8::ANY), 1..6),
            jpeg in proptest::bool::ANY,
        ) {
            let name = if jpeg { "a.jpg" } else { "a.png" };
            let mut bytes = encode_image(Path::new(name), &AnyImage::Rgb8(rgb_small())).unwrap();
            for (i, b) in edits {
                let n = bytes.len();
                bytes[i % n] = b;
            }
            let _ = decode_image(&bytes, Path::new("t"));
        }
    }

    #[test]
    fn unknown_extension_and_content_are_refused() {
        let err = write_image(Path::new("/tmp/a.bmp"), &AnyImage::Gray8(gray8())).unwrap_err();
        assert!(matches!(err, IoError::UnknownFormat { .. }), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("text.png");
        std::fs::write(&p, b"hello, not an image").unwrap();
        assert!(matches!(
            read_image(&p).unwrap_err(),
            IoError::UnknownFormat { .. }
        ));
    }
}
