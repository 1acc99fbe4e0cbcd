//! 16-bit pixels for [`super::remap_bilinear`], as OpenCV's `remap` treats `CV_16U`: float
//! bilinear weights (its `BilinearTab_f`), the sum rounded to the nearest integer, ties to
//! even (`saturate_cast<ushort>` of a float uses `cvRound`).

use super::RemapPixel;

fn blend_u16(p: [u16; 4], fx: i32, fy: i32) -> u16 {
    let v = <f32 as RemapPixel>::blend(p.map(f32::from), fx, fy);
    // Weights are non-negative and sum to 1, so v lies within 0..=65535.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let r = v.round_ties_even().clamp(0.0, 65535.0) as u16;
    r
}

impl RemapPixel for u16 {
    const ZERO: Self = 0;
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self {
        blend_u16(p, fx, fy)
    }
}

impl RemapPixel for [u16; 3] {
    const ZERO: Self = [0; 3];
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self {
        std::array::from_fn(|c| blend_u16([p[0][c], p[1][c], p[2][c], p[3][c]], fx, fy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blends_like_the_float_path_and_rounds_ties_to_even() {
        // Offsets 0: the top-left pixel exactly.
        assert_eq!(u16::blend([65535, 0, 0, 0], 0, 0), 65535);
        // Half way in x between 1 and 2: 1.5 → 2; between 2 and 3: 2.5 → 2 (ties to even).
        assert_eq!(u16::blend([1, 2, 1, 2], 16, 0), 2);
        assert_eq!(u16::blend([2, 3, 2, 3], 16, 0), 2);
        // A quarter of the way in both: 1000·(3/4)² + 2000·2·(3/16) + 4000/16 = 1562.5 → 1562.
        assert_eq!(u16::blend([1000, 2000, 2000, 4000], 8, 8), 1562);
        assert_eq!(<[u16; 3]>::blend([[10, 0, 60000]; 4], 5, 7), [10, 0, 60000]);
    }

    #[test]
    fn a_16_bit_image_remaps_as_its_float_copy_rounded() {
        use crate::image::{ImageBuf, remap_bilinear};
        let (w, h) = (9u32, 7u32);
        let src: Vec<u16> = (0..w * h).map(|i| ((i * 7919) % 65536) as u16).collect();
        let src = ImageBuf::from_vec(w, h, src).unwrap();
        let srcf = ImageBuf::from_vec(w, h, src.as_slice().iter().map(|&v| f32::from(v)).collect())
            .unwrap();
        let mx = ImageBuf::from_vec(
            w,
            h,
            (0..w * h).map(|i| (i % w) as f32 * 0.93 + 0.31).collect(),
        )
        .unwrap();
        let my = ImageBuf::from_vec(
            w,
            h,
            (0..w * h).map(|i| (i / w) as f32 * 0.87 + 0.45).collect(),
        )
        .unwrap();
        let a = remap_bilinear(&src, &mx, &my).unwrap();
        let b = remap_bilinear(&srcf, &mx, &my).unwrap();
        for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
            assert_eq!(*x, y.round_ties_even() as u16);
        }
        assert!(
            a.as_slice().iter().any(|&v| v > 256),
            "16-bit values survive"
        );
    }
}
