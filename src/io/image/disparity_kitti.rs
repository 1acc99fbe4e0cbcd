//! KITTI 16-bit PNG disparity maps, bit for bit as the KITTI devkit's `io_disp.h` reads and
//! writes them.
//!
//! The devkit writes a valid pixel (`d ≥ 0`) as `(uint16_t) max(d · 256.0, 1.0)`, i.e. the
//! value is **truncated**, not rounded (stored disparities are up to 1/256 px low, 1/512 px
//! on average), and a valid disparity below 1/256 px is stored as 1; an invalid pixel is 0.
//! It reads `v = 0` as invalid and `v / 256` otherwise. The devkit does not clamp, so a
//! disparity ≥ 256 px wraps in its writer; here those pixels are refused or dropped
//! ([`KittiOverflow`]), never wrapped.

use std::path::Path;

use image::ColorType;

use crate::image::{AnyImage, ImageBuf};
use crate::io::image::file::{decode_image, encode_image};
use crate::io::{IoError, write_atomic};

/// What the KITTI writer does with disparities of 256 px or more, which 16 bits at 1/256 px
/// cannot hold (the largest storable value is 65535/256 ≈ 255.996 px).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KittiOverflow {
    /// Write nothing and return [`IoError::Unrepresentable`] with the count and largest value.
    Refuse,
    /// Store those pixels as invalid (0) and report how many were dropped.
    Drop,
}

/// Some disparities are too large for a KITTI PNG (returned under [`KittiOverflow::Refuse`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "{count} pixels have disparity ≥ 256 px (largest {max_px} px); a KITTI 16-bit PNG holds at \
     most 255.996 px: drop them or write PFM"
)]
pub struct KittiOverflowError {
    /// How many pixels are ≥ 256 px.
    pub count: usize,
    /// The largest of them, pixels (may be `inf`).
    pub max_px: f32,
}

/// The devkit's encoding of one disparity: `None` when it is ≥ 256 px (cannot be stored).
fn encode_px(d: f32) -> Option<u16> {
    // `d >= 0` is the devkit's `isValid`; NaN and negatives fail it and are stored as 0.
    if d.is_nan() || d < 0.0 {
        return Some(0);
    }
    let scaled = (f64::from(d) * 256.0).max(1.0);
    if scaled >= 65536.0 {
        return None;
    }
    // In range [1, 65536): the cast truncates like the devkit's `(uint16_t)` cast.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    Some(scaled as u16)
}

/// The 16-bit values a KITTI PNG stores for `disparity_px` (NaN = invalid), and how many pixels
/// were dropped under [`KittiOverflow::Drop`].
///
/// # Errors
/// [`KittiOverflowError`] under [`KittiOverflow::Refuse`] when any pixel is ≥ 256 px.
pub fn kitti_values_from_disparity(
    disparity_px: &ImageBuf<f32>,
    policy: KittiOverflow,
) -> Result<(ImageBuf<u16>, usize), KittiOverflowError> {
    let mut count = 0usize;
    let mut max_px = f32::NEG_INFINITY;
    let values = disparity_px.map(|d| {
        encode_px(d).unwrap_or_else(|| {
            count += 1;
            max_px = max_px.max(d);
            0
        })
    });
    if count > 0 && policy == KittiOverflow::Refuse {
        return Err(KittiOverflowError { count, max_px });
    }
    Ok((values, count))
}

/// Disparity in pixels from a KITTI PNG's values: `0` → NaN (invalid), else `v / 256`.
#[must_use]
pub fn disparity_from_kitti_values(values: &ImageBuf<u16>) -> ImageBuf<f32> {
    values.map(|v| {
        if v == 0 {
            f32::NAN
        } else {
            f32::from(v) / 256.0
        }
    })
}

/// Reads a KITTI disparity PNG (1-channel, 16-bit, as the KITTI evaluator requires) into
/// pixels, NaN = invalid.
///
/// # Errors
/// Any error of [`crate::io::read_image`], and [`IoError::Format`] when the PNG is not 16-bit gray
/// (an 8-bit PNG is not a KITTI disparity map).
pub fn read_kitti_disparity(path: &Path) -> Result<ImageBuf<f32>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os("read", path, e))?;
    let decoded = decode_image(&bytes, path)?;
    match (decoded.format, decoded.file_color, decoded.image) {
        ("PNG", ColorType::L16, AnyImage::Gray16(values)) => {
            Ok(disparity_from_kitti_values(&values))
        }
        (format, color, _) => Err(IoError::format(
            "KITTI disparity PNG",
            path,
            None,
            format!("expected a 16-bit gray PNG, found {format} with pixel type {color:?}"),
        )),
    }
}

/// Writes a disparity map (pixels, NaN = invalid) as a KITTI 16-bit PNG, atomically; returns
/// the number of pixels dropped (always 0 under [`KittiOverflow::Refuse`]).
///
/// # Errors
/// [`IoError::Unrepresentable`] under [`KittiOverflow::Refuse`] when a pixel is ≥ 256 px
/// (nothing is written), [`IoError::Os`] when writing fails.
pub fn write_kitti_disparity(
    path: &Path,
    disparity_px: &ImageBuf<f32>,
    policy: KittiOverflow,
) -> Result<usize, IoError> {
    let (values, dropped) = kitti_values_from_disparity(disparity_px, policy).map_err(|e| {
        IoError::Unrepresentable {
            format: "KITTI disparity PNG",
            reason: e.to_string(),
            path: path.into(),
        }
    })?;
    let png = encode_image(path, &AnyImage::Gray16(values))?;
    write_atomic(path, &png)?;
    Ok(dropped)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn encoding_matches_the_devkit() {
        // (d, value the devkit writes): truncation, min 1 for valid, 0 for invalid.
        let cases: [(f32, u16); 10] = [
            (f32::NAN, 0),
            (-0.5, 0),
            (0.0, 1),
            (0.001, 1),
            (1.0 / 256.0, 1),
            (1.0, 256),
            (1.0 + 1.0 / 512.0, 256),
            (12.999, 3327),
            (255.996, 65534),
            (65535.0 / 256.0, 65535),
        ];
        for (d, v) in cases {
            assert_eq!(encode_px(d), Some(v), "d = {d}");
        }
        assert_eq!(encode_px(256.0), None);
        assert_eq!(encode_px(1000.0), None);
        assert_eq!(encode_px(f32::INFINITY), None);
    }

    #[test]
    fn overflow_is_refused_or_dropped_never_wrapped() {
        let d = ImageBuf::from_vec(4, 1, vec![10.0, 256.0, 300.5, f32::NAN]).unwrap();
        let err = kitti_values_from_disparity(&d, KittiOverflow::Refuse).unwrap_err();
        assert_eq!(
            err,
            KittiOverflowError {
                count: 2,
                max_px: 300.5
            }
        );
        let (v, dropped) = kitti_values_from_disparity(&d, KittiOverflow::Drop).unwrap();
        assert_eq!(dropped, 2);
        assert_eq!(v.as_slice(), &[2560, 0, 0, 0]);

        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.png");
        let err = write_kitti_disparity(&p, &d, KittiOverflow::Refuse).unwrap_err();
        assert!(matches!(err, IoError::Unrepresentable { .. }), "{err}");
        assert!(err.to_string().contains("2 pixels"), "{err}");
        assert!(!p.exists());
        assert_eq!(
            write_kitti_disparity(&p, &d, KittiOverflow::Drop).unwrap(),
            2
        );
        let back = read_kitti_disparity(&p).unwrap();
        assert_eq!(back.get(0, 0), Some(10.0));
        assert!(back.as_slice()[1..].iter().all(|x| x.is_nan()));
    }

    #[test]
    fn eight_bit_png_is_not_a_kitti_disparity() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d8.png");
        crate::io::write_image(&p, &AnyImage::Gray8(ImageBuf::filled(3, 3, 7))).unwrap();
        let err = read_kitti_disparity(&p).unwrap_err();
        assert!(err.to_string().contains("16-bit gray"), "{err}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn file_roundtrip_is_within_one_step_below(
            px in prop::collection::vec(prop_oneof![
                4 => 0.0f32..255.99,
                1 => Just(f32::NAN),
                1 => (0u16..=65535).prop_map(|v| f32::from(v) / 256.0),
            ], 12)
        ) {
            let d = ImageBuf::from_vec(4, 3, px).unwrap();
            let dir = tempfile::tempdir().unwrap();
            let p = dir.path().join("d.png");
            prop_assert_eq!(write_kitti_disparity(&p, &d, KittiOverflow::Refuse).unwrap(), 0);
            let back = read_kitti_disparity(&p).unwrap();
            for (a, b) in d.as_slice().iter().zip(back.as_slice()) {
                if a.is_nan() {
                    prop_assert!(b.is_nan());
                } else if *a < 1.0 / 256.0 {
                    prop_assert_eq!(*b, 1.0 / 256.0);
                } else {
                    // Truncation: stored value in (d − 1/256, d]; exact for multiples of 1/256.
                    let err = f64::from(*a) - f64::from(*b);
                    prop_assert!((0.0..1.0 / 256.0).contains(&err), "{} -> {}", a, b);
                    if (f64::from(*a) * 256.0).fract() == 0.0 {
                        prop_assert_eq!(a, b);
                    }
                }
            }
        }
    }
}
