//! PFM (portable float map) files with the Middlebury / SceneFlow semantics.
//!
//! Header: three ASCII lines, `Pf` (1 channel) or `PF` (3 channels), `W H`, and the scale,
//! whose sign gives the byte order (negative: little-endian, positive: big-endian) and whose
//! magnitude is a scale factor (kept, not applied: the stereo readers of PSMNet, GwcNet, IGEV
//! and Middlebury's SDK ignore it too). The float32 raster follows at once, rows stored
//! **bottom-to-top**, pixels left to right, channels interleaved. Unknown disparities are
//! `+inf`. The writer emits exactly what the SceneFlow / IGEV python writers emit:
//! `Pf\n{W} {H}\n-1\n`, then little-endian rows bottom-to-top.

use std::path::Path;

use crate::image::ImageBuf;
use crate::io::image::file::MAX_IMAGE_SIDE_PX;
use crate::io::{IoError, write_atomic};

const FORMAT: &str = "PFM";

/// A decoded PFM file.
#[derive(Clone, Debug, PartialEq)]
pub struct PfmImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 1 (`Pf`) or 3 (`PF`).
    pub channels: u8,
    /// The header's scale magnitude `|scale|` (not applied to the data).
    pub scale: f32,
    /// Whether the file was little-endian (negative scale).
    pub little_endian: bool,
    /// The samples, rows **top-to-bottom** (already flipped), channels interleaved.
    pub data: Vec<f32>,
}

fn bad(path: &Path, at: usize, reason: impl Into<String>) -> IoError {
    IoError::format(FORMAT, path, Some(format!("byte {at}")), reason)
}

/// One header line starting at `start`: its text (without the `\n`) and where the next begins.
fn header_line<'a>(
    bytes: &'a [u8],
    start: usize,
    what: &str,
    path: &Path,
) -> Result<(&'a str, usize), IoError> {
    // Header lines are short; a long run without a newline is not a PFM header.
    const MAX_LINE: usize = 128;
    let rest = bytes.get(start..).unwrap_or_default();
    let window = &rest[..rest.len().min(MAX_LINE)];
    let Some(len) = window.iter().position(|&b| b == b'\n') else {
        return Err(bad(
            path,
            start,
            format!("the {what} line is missing or not ended by a newline"),
        ));
    };
    let text = std::str::from_utf8(&window[..len])
        .map_err(|_| bad(path, start, format!("the {what} line is not ASCII")))?;
    Ok((text, start + len + 1))
}

/// The whitespace-separated tokens of a header line, each with its byte offset in the file.
fn tokens(line: &str, line_start: usize) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut i = 0;
    for part in line.split(|c: char| c.is_ascii_whitespace()) {
        if !part.is_empty() {
            out.push((line_start + i, part));
        }
        i += part.len() + 1;
    }
    out
}

fn parse_side(tok: (usize, &str), what: &str, path: &Path) -> Result<u32, IoError> {
    let (at, text) = tok;
    if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad(
            path,
            at,
            format!("{what} '{text}' is not a whole number"),
        ));
    }
    let v: u64 = text
        .parse()
        .map_err(|_| bad(path, at, format!("{what} '{text}' is too large")))?;
    if v == 0 || v > u64::from(MAX_IMAGE_SIDE_PX) {
        return Err(bad(
            path,
            at,
            format!("{what} {v} is outside 1..={MAX_IMAGE_SIDE_PX}"),
        ));
    }
    // Bounded by MAX_IMAGE_SIDE_PX just above.
    Ok(u32::try_from(v).unwrap_or(MAX_IMAGE_SIDE_PX))
}

/// Parses a PFM file's bytes; `path` is only used in error messages.
///
/// # Errors
/// [`IoError::Format`] with the byte offset for a malformed header (wrong magic, missing or
/// extra fields, zero or absurd sizes, a zero or non-finite scale) or data after the raster;
/// [`IoError::TooLarge`] when the header claims more samples than the file holds (checked
/// before anything is allocated).
pub fn parse_pfm(bytes: &[u8], path: &Path) -> Result<PfmImage, IoError> {
    let (magic, next) = header_line(bytes, 0, "magic (Pf or PF)", path)?;
    let channels = match magic.trim_end_matches(|c: char| c.is_ascii_whitespace()) {
        "Pf" => 1u8,
        "PF" => 3u8,
        other => {
            return Err(bad(
                path,
                0,
                format!("magic '{}' is neither 'Pf' nor 'PF'", other.escape_debug()),
            ));
        }
    };
    let size_at = next;
    let (size_line, next) = header_line(bytes, size_at, "size (W H)", path)?;
    let size = tokens(size_line, size_at);
    let [w_tok, h_tok] = size[..] else {
        let at = size.get(2).map_or(size_at, |t| t.0);
        return Err(bad(
            path,
            at,
            format!(
                "the size line must hold exactly 'W H', found {} fields",
                size.len()
            ),
        ));
    };
    let width = parse_side(w_tok, "width", path)?;
    let height = parse_side(h_tok, "height", path)?;
    let scale_at = next;
    let (scale_line, data_at) = header_line(bytes, scale_at, "scale", path)?;
    let scale_tok = tokens(scale_line, scale_at);
    let [(at, text)] = scale_tok[..] else {
        let at = scale_tok.get(1).map_or(scale_at, |t| t.0);
        return Err(bad(
            path,
            at,
            format!(
                "the scale line must hold one number, found {} fields",
                scale_tok.len()
            ),
        ));
    };
    let scale: f32 = text
        .parse()
        .map_err(|_| bad(path, at, format!("scale '{text}' is not a number")))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(bad(
            path,
            at,
            format!("scale {scale} must be finite and non-zero"),
        ));
    }
    let little_endian = scale < 0.0;

    let samples = u64::from(width) * u64::from(height) * u64::from(channels);
    let expected = samples * 4;
    let present = (bytes.len() - data_at) as u64;
    if expected > present {
        return Err(IoError::TooLarge {
            format: FORMAT,
            what: "bytes of float data",
            claimed: expected,
            limit: format!(
                "the file holds only {present} bytes after the header (which ends at byte {data_at})"
            ),
            path: path.into(),
        });
    }
    if present > expected {
        return Err(bad(
            path,
            data_at + expected as usize,
            format!(
                "{} bytes follow the {width} × {height} × {channels} raster",
                present - expected
            ),
        ));
    }
    let raster = &bytes[data_at..];
    let row_len = width as usize * usize::from(channels);
    let mut data = Vec::with_capacity(samples as usize);
    // File rows are bottom-to-top: walk them from the last to get top-to-bottom.
    for row in raster.chunks_exact(row_len * 4).rev() {
        data.extend(row.chunks_exact(4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if little_endian {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            }
        }));
    }
    Ok(PfmImage {
        width,
        height,
        channels,
        scale: scale.abs(),
        little_endian,
        data,
    })
}

/// Reads a PFM file (`Pf` or `PF`, either byte order).
///
/// # Errors
/// [`IoError::Os`] when the file cannot be read, and the errors of [`parse_pfm`].
pub fn read_pfm(path: &Path) -> Result<PfmImage, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    parse_pfm(&bytes, path)
}

/// A disparity map (pixels, NaN = invalid) from a decoded PFM: every non-finite sample
/// (`+inf`, the Middlebury / SceneFlow "unknown", and NaN or `-inf`) becomes NaN; the scale
/// is ignored, as the stereo readers ignore it.
///
/// # Errors
/// [`IoError::Format`] for a 3-channel `PF` file: a disparity map is one channel, and taking
/// one channel of a colour image would silently accept a wrong file.
pub fn disparity_from_pfm(pfm: PfmImage, path: &Path) -> Result<ImageBuf<f32>, IoError> {
    if pfm.channels != 1 {
        return Err(bad(
            path,
            0,
            "a 3-channel 'PF' file is not a disparity map (disparity is 1-channel 'Pf')",
        ));
    }
    let data = pfm
        .data
        .into_iter()
        .map(|v| if v.is_finite() { v } else { f32::NAN })
        .collect();
    ImageBuf::from_vec(pfm.width, pfm.height, data)
        .ok_or_else(|| bad(path, 0, "sample count disagrees with the size"))
}

/// Reads a 1-channel PFM disparity map into pixels, NaN = invalid.
///
/// # Errors
/// The errors of [`read_pfm`] and [`disparity_from_pfm`].
pub fn read_pfm_disparity(path: &Path) -> Result<ImageBuf<f32>, IoError> {
    disparity_from_pfm(read_pfm(path)?, path)
}

/// The bytes of a `Pf` file holding `disparity_px`: header `Pf\n{W} {H}\n-1\n`, little-endian
/// float32 rows bottom-to-top, NaN (and any non-finite value) written as `+inf`.
#[must_use]
pub fn encode_pfm_disparity(disparity_px: &ImageBuf<f32>) -> Vec<u8> {
    let (w, h) = (disparity_px.width(), disparity_px.height());
    let mut out = format!("Pf\n{w} {h}\n-1\n").into_bytes();
    out.reserve(w as usize * h as usize * 4);
    for y in (0..h).rev() {
        for &v in disparity_px.row(y) {
            let v = if v.is_finite() { v } else { f32::INFINITY };
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes a disparity map as a `Pf` file, atomically (see [`encode_pfm_disparity`]).
///
/// # Errors
/// [`IoError::Unrepresentable`] for an empty image (PFM readers refuse a zero size),
/// [`IoError::Os`] when writing fails.
pub fn write_pfm_disparity(path: &Path, disparity_px: &ImageBuf<f32>) -> Result<(), IoError> {
    if disparity_px.width() == 0 || disparity_px.height() == 0 {
        return Err(IoError::Unrepresentable {
            format: FORMAT,
            reason: format!(
                "empty image ({} × {})",
                disparity_px.width(),
                disparity_px.height()
            ),
            path: path.into(),
        });
    }
    write_atomic(path, &encode_pfm_disparity(disparity_px))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const P: &str = "t.pfm";

    fn sample() -> ImageBuf<f32> {
        ImageBuf::from_fn(3, 2, |x, y| x as f32 + 10.0 * y as f32 + 0.25)
    }

    #[test]
    fn writes_the_igev_header_and_bottom_to_top_rows() {
        let bytes = encode_pfm_disparity(&sample());
        assert_eq!(&bytes[..10], b"Pf\n3 2\n-1\n");
        assert_eq!(bytes.len(), 10 + 6 * 4);
        // First stored row is the bottom one (y = 1): 10.25, 11.25, 12.25.
        assert_eq!(&bytes[10..14], &10.25f32.to_le_bytes());
        assert_eq!(&bytes[22..26], &0.25f32.to_le_bytes());
    }

    #[test]
    fn reads_big_endian_three_channel_files_and_keeps_the_scale() {
        let mut bytes = b"PF\n2 1\n2.5\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let pfm = parse_pfm(&bytes, Path::new(P)).unwrap();
        assert_eq!((pfm.width, pfm.height, pfm.channels), (2, 1, 3));
        assert!(!pfm.little_endian);
        assert_eq!(pfm.scale, 2.5);
        assert_eq!(pfm.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let err = disparity_from_pfm(pfm, Path::new(P)).unwrap_err();
        assert!(err.to_string().contains("3-channel"), "{err}");
    }

    #[test]
    fn inf_is_invalid_and_nan_is_written_as_inf() {
        let d = ImageBuf::from_vec(2, 1, vec![f32::NAN, 4.0]).unwrap();
        let bytes = encode_pfm_disparity(&d);
        assert_eq!(&bytes[10..14], &f32::INFINITY.to_le_bytes());
        let back =
            disparity_from_pfm(parse_pfm(&bytes, Path::new(P)).unwrap(), Path::new(P)).unwrap();
        assert!(back.as_slice()[0].is_nan());
        assert_eq!(back.as_slice()[1], 4.0);
    }

    #[test]
    fn malformed_headers_name_the_byte() {
        let raster = [0u8; 8];
        let cases: [(&[u8], &str); 9] = [
            (b"P6\n2 1\n-1\n", "byte 0"),
            (b"Pf\n2\n-1\n", "byte 3"),
            (b"Pf\n2 1 7\n-1\n", "byte 7"),
            (b"Pf\n0 1\n-1\n", "byte 3"),
            (b"Pf\n2 99999999\n-1\n", "byte 5"),
            (b"Pf\n2 -1\n-1\n", "byte 5"),
            (b"Pf\n2 1\n0\n", "byte 7"),
            (b"Pf\n2 1\n-1 3\n", "byte 10"),
            (b"Pf\n2 1\nabc\n", "byte 7"),
        ];
        for (header, at) in cases {
            let mut bytes = header.to_vec();
            bytes.extend_from_slice(&raster);
            let err = parse_pfm(&bytes, Path::new(P)).unwrap_err();
            assert!(matches!(err, IoError::Format { .. }), "{err}");
            assert!(err.to_string().contains(at), "{:?}: {err}", header);
        }
        // Data after the raster.
        let mut bytes = b"Pf\n2 1\n-1\n".to_vec();
        bytes.extend_from_slice(&[0u8; 12]);
        let err = parse_pfm(&bytes, Path::new(P)).unwrap_err();
        assert!(err.to_string().contains("byte 18"), "{err}");
    }

    #[test]
    fn absurd_size_claims_are_refused_before_allocation() {
        let err = parse_pfm(b"Pf\n65536 65536\n-1\n\0\0\0\0", Path::new(P)).unwrap_err();
        match err {
            IoError::TooLarge { claimed, .. } => assert_eq!(claimed, 65536 * 65536 * 4),
            other => panic!("expected TooLarge, got {other}"),
        }
    }

    #[test]
    fn file_roundtrip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.pfm");
        write_pfm_disparity(&p, &sample()).unwrap();
        assert_eq!(read_pfm_disparity(&p).unwrap(), sample());
        let empty = ImageBuf::<f32>::filled(0, 3, 0.0);
        assert!(write_pfm_disparity(&p, &empty).is_err());
    }

    fn finite_f32() -> impl Strategy<Value = f32> {
        any::<u32>()
            .prop_map(f32::from_bits)
            .prop_filter("finite", |v| v.is_finite())
    }

    proptest! {
        #[test]
        fn roundtrip_is_bit_exact_for_finite_values(
            w in 1u32..6, h in 1u32..6, seed in prop::collection::vec(finite_f32(), 36)
        ) {
            let d = ImageBuf::from_fn(w, h, |x, y| seed[(y * 6 + x) as usize]);
            let back = disparity_from_pfm(
                parse_pfm(&encode_pfm_disparity(&d), Path::new(P)).unwrap(), Path::new(P)
            ).unwrap();
            let bits = |i: &ImageBuf<f32>| i.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&back), bits(&d));
        }

        #[test]
        fn corruption_never_panics(
            edits in prop::collection::vec((0usize..34, any::<u8>()), 1..6)
        ) {
            let mut bytes = encode_pfm_disparity(&sample());
            for (i, b) in edits {
                bytes[i] = b;
            }
            let _ = parse_pfm(&bytes, Path::new(P)).and_then(|p| disparity_from_pfm(p, Path::new(P)));
        }
    }

    #[test]
    fn truncation_at_every_byte_is_an_error() {
        let bytes = encode_pfm_disparity(&sample());
        for cut in 0..bytes.len() {
            assert!(
                parse_pfm(&bytes[..cut], Path::new(P)).is_err(),
                "cut at {cut}"
            );
        }
    }
}
