//! Bilinear remapping, bit-exact with OpenCV's `cv2.remap(src, map_x, map_y, INTER_LINEAR,
//! borderMode=BORDER_CONSTANT, borderValue=0)` for `CV_32FC1` maps.
//!
//! OpenCV does not interpolate at the map's full precision: it rounds each map coordinate to
//! 1/32 pixel (`INTER_BITS = 5`, round half to even), and takes the four weights from a table
//! of products of `(1 − f, f)` for `f` in multiples of 1/32. For 8-bit images the weights are
//! integers scaled by 2^15 and the sum is rounded `(Σ + 2^14) >> 15`; for `f32` images the
//! same weights are floats. Both are reproduced here, so u8 results are identical to OpenCV's
//! and f32 results agree to the last bit. Neighbours outside the source image count as 0
//! (`BORDER_CONSTANT`); a NaN or infinite map coordinate gives 0.

use super::buffer::ImageBuf;

/// Fractional bits of a map coordinate (OpenCV's `INTER_BITS`).
const INTER_BITS: i32 = 5;
const INTER_TAB_SIZE: i32 = 1 << INTER_BITS;
/// Fixed-point bits of the 8-bit weights (OpenCV's `INTER_REMAP_COEF_BITS`).
const COEF_BITS: i32 = 15;

/// A pixel type [`remap_bilinear`] can interpolate.
pub trait RemapPixel: Copy {
    /// The border value (zero).
    const ZERO: Self;
    /// Blends four neighbours (top-left, top-right, bottom-left, bottom-right) with OpenCV's
    /// weights for the 1/32-pixel offsets `fx`, `fy` in `0..32`.
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self;
}

/// Integer weights scaled by 2^15, OpenCV's `BilinearTab_i` (exact: they sum to 2^15).
fn int_weights(fx: i32, fy: i32) -> [i32; 4] {
    let scale = (1 << COEF_BITS) / (INTER_TAB_SIZE * INTER_TAB_SIZE);
    [
        (INTER_TAB_SIZE - fy) * (INTER_TAB_SIZE - fx) * scale,
        (INTER_TAB_SIZE - fy) * fx * scale,
        fy * (INTER_TAB_SIZE - fx) * scale,
        fy * fx * scale,
    ]
}

fn blend_u8(p: [u8; 4], fx: i32, fy: i32) -> u8 {
    let w = int_weights(fx, fy);
    let sum = i32::from(p[0]) * w[0]
        + i32::from(p[1]) * w[1]
        + i32::from(p[2]) * w[2]
        + i32::from(p[3]) * w[3];
    let v = (sum + (1 << (COEF_BITS - 1))) >> COEF_BITS;
    u8::try_from(v.clamp(0, 255)).unwrap_or(u8::MAX)
}

impl RemapPixel for u8 {
    const ZERO: Self = 0;
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self {
        blend_u8(p, fx, fy)
    }
}

impl RemapPixel for [u8; 3] {
    const ZERO: Self = [0; 3];
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self {
        std::array::from_fn(|c| blend_u8([p[0][c], p[1][c], p[2][c], p[3][c]], fx, fy))
    }
}

impl RemapPixel for f32 {
    const ZERO: Self = 0.0;
    #[allow(clippy::cast_precision_loss)]
    fn blend(p: [Self; 4], fx: i32, fy: i32) -> Self {
        // OpenCV's BilinearTab_f: float products of the 1-D weights (exact multiples of 2^-10),
        // summed left to right in f32.
        let scale = 1.0f32 / INTER_TAB_SIZE as f32;
        let (ax, ay) = (fx as f32 * scale, fy as f32 * scale);
        let w = [
            (1.0 - ay) * (1.0 - ax),
            (1.0 - ay) * ax,
            ay * (1.0 - ax),
            ay * ax,
        ];
        p[0] * w[0] + p[1] * w[1] + p[2] * w[2] + p[3] * w[3]
    }
}

/// The maps disagree in size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("map_x is {x_width}x{x_height} but map_y is {y_width}x{y_height}")]
pub struct MapSizeMismatch {
    /// `map_x` width.
    pub x_width: u32,
    /// `map_x` height.
    pub x_height: u32,
    /// `map_y` width.
    pub y_width: u32,
    /// `map_y` height.
    pub y_height: u32,
}

/// A map coordinate in OpenCV's fixed point: `round_half_even(v · 32)`, saturated to `i32`,
/// then split into the integer pixel (saturated to `i16`, as OpenCV stores it) and the 1/32
/// fraction. `None` for NaN (OpenCV's `cvRound(NaN)` is `INT_MIN`, far outside).
#[allow(clippy::cast_possible_truncation)]
fn fixed_point(v: f32) -> Option<(i32, i32)> {
    if v.is_nan() {
        return None;
    }
    // f32 · 32 is exact; `as` saturates ±inf to i32's range as OpenCV's saturate_cast does.
    let fixed = (v * INTER_TAB_SIZE as f32).round_ties_even() as i32;
    let int = (fixed >> INTER_BITS).clamp(i32::from(i16::MIN), i32::from(i16::MAX));
    Some((int, fixed & (INTER_TAB_SIZE - 1)))
}

/// `dst(x, y) = src(map_x(x, y), map_y(x, y))` with OpenCV's bilinear interpolation and a zero
/// border (see the module docs for the exact arithmetic). The output has the maps' size.
///
/// # Errors
/// [`MapSizeMismatch`] when the two maps differ in size.
pub fn remap_bilinear<P: RemapPixel>(
    src: &ImageBuf<P>,
    map_x: &ImageBuf<f32>,
    map_y: &ImageBuf<f32>,
) -> Result<ImageBuf<P>, MapSizeMismatch> {
    if map_x.width() != map_y.width() || map_x.height() != map_y.height() {
        return Err(MapSizeMismatch {
            x_width: map_x.width(),
            x_height: map_x.height(),
            y_width: map_y.width(),
            y_height: map_y.height(),
        });
    }
    let (sw, sh) = (i64::from(src.width()), i64::from(src.height()));
    let pixel = |x: i32, y: i32| -> P {
        let (x, y) = (i64::from(x), i64::from(y));
        if x < 0 || y < 0 || x >= sw || y >= sh {
            return P::ZERO;
        }
        // In range: both fit u32.
        src.get(
            u32::try_from(x).unwrap_or(u32::MAX),
            u32::try_from(y).unwrap_or(u32::MAX),
        )
        .unwrap_or(P::ZERO)
    };
    let out = map_x
        .as_slice()
        .iter()
        .zip(map_y.as_slice())
        .map(|(&mx, &my)| {
            let (Some((ix, fx)), Some((iy, fy))) = (fixed_point(mx), fixed_point(my)) else {
                return P::ZERO;
            };
            let (ix1, iy1) = (ix.saturating_add(1), iy.saturating_add(1));
            if i64::from(ix) >= sw
                || i64::from(ix1) < 0
                || i64::from(iy) >= sh
                || i64::from(iy1) < 0
            {
                return P::ZERO;
            }
            P::blend(
                [
                    pixel(ix, iy),
                    pixel(ix1, iy),
                    pixel(ix, iy1),
                    pixel(ix1, iy1),
                ],
                fx,
                fy,
            )
        })
        .collect();
    ImageBuf::from_vec(map_x.width(), map_x.height(), out).ok_or(MapSizeMismatch {
        x_width: map_x.width(),
        x_height: map_x.height(),
        y_width: map_y.width(),
        y_height: map_y.height(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> ImageBuf<u8> {
        ImageBuf::from_fn(8, 6, |x, y| u8::try_from(x * 20 + y * 7).unwrap())
    }

    #[test]
    fn integer_maps_copy_pixels() {
        let src = gradient();
        let mx = ImageBuf::from_fn(8, 6, |x, _| x as f32);
        let my = ImageBuf::from_fn(8, 6, |_, y| y as f32);
        assert_eq!(remap_bilinear(&src, &mx, &my).unwrap(), src);
    }

    #[test]
    fn half_pixel_is_the_rounded_mean_and_outside_is_zero() {
        let src = gradient();
        let mx = ImageBuf::from_vec(3, 1, vec![0.5f32, -1.0, 7.5]).unwrap();
        let my = ImageBuf::from_vec(3, 1, vec![0.0f32, 0.0, 0.0]).unwrap();
        let out = remap_bilinear(&src, &mx, &my).unwrap();
        // (0 + 20) / 2 = 10; the left neighbour of x = −1 is outside: 0; at x = 7.5 the right
        // neighbour is outside, so half of 140 = 70.
        assert_eq!(out.as_slice(), &[10, 0, 70]);
        let f = src.map(f32::from);
        let out = remap_bilinear(&f, &mx, &my).unwrap();
        assert_eq!(out.as_slice(), &[10.0, 0.0, 70.0]);
        let nan = ImageBuf::from_vec(1, 1, vec![f32::NAN]).unwrap();
        let zero = ImageBuf::from_vec(1, 1, vec![0.0f32]).unwrap();
        assert_eq!(remap_bilinear(&src, &nan, &zero).unwrap().as_slice(), &[0]);
    }

    #[test]
    fn coordinates_round_to_a_32nd_half_to_even() {
        assert_eq!(fixed_point(1.0 / 64.0), Some((0, 0)));
        assert_eq!(fixed_point(3.0 / 64.0), Some((0, 2)));
        assert_eq!(fixed_point(-0.25), Some((-1, 24)));
        assert_eq!(
            fixed_point(f32::INFINITY).map(|p| p.0),
            Some(i32::from(i16::MAX))
        );
    }

    proptest::proptest! {
        #[test]
        fn any_map_values_give_an_image(
            xs in proptest::collection::vec(proptest::prelude::any::<f32>(), 12),
            ys in proptest::collection::vec(proptest::prelude::any::<f32>(), 12),
        ) {
            let src = gradient();
            let mx = ImageBuf::from_vec(4, 3, xs).unwrap();
            let my = ImageBuf::from_vec(4, 3, ys).unwrap();
            let out = remap_bilinear(&src, &mx, &my).unwrap();
            proptest::prop_assert_eq!((out.width(), out.height()), (4, 3));
            let empty = ImageBuf::<u8>::from_vec(0, 0, vec![]).unwrap();
            let out = remap_bilinear(&empty, &mx, &my).unwrap();
            proptest::prop_assert!(out.as_slice().iter().all(|&v| v == 0));
        }
    }

    #[test]
    fn mismatched_maps_are_refused() {
        let src = gradient();
        let mx = ImageBuf::filled(3, 2, 0.0f32);
        let my = ImageBuf::filled(2, 3, 0.0f32);
        assert!(remap_bilinear(&src, &mx, &my).is_err());
    }
}
