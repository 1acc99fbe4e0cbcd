//! A colour picture of a disparity error map on the KITTI devkit's log colour scale
//! (`io_disp.h` `errorImage` with `log_colors`): each pixel's error is normalised as
//! `min(e / 3, 20 · e / |gt|)` — 1 is exactly the D1 threshold (3 px and 5 %) — and coloured
//! from deep blue (< 1/16) to dark red (≥ 16), doubling per band. Pixels without valid GT are
//! black; pixels with GT but no prediction are mid-grey. Unlike the devkit the pixels are not
//! dilated, so the picture has the maps' own size and sparsity.

use crate::image::ImageBuf;

/// The devkit's bands: `[low, high)` of the normalised error and the RGB colour.
const BANDS: [(f64, f64, [u8; 3]); 10] = [
    (0.0, 0.0625, [49, 54, 149]),
    (0.0625, 0.125, [69, 117, 180]),
    (0.125, 0.25, [116, 173, 209]),
    (0.25, 0.5, [171, 217, 233]),
    (0.5, 1.0, [224, 243, 248]),
    (1.0, 2.0, [254, 224, 144]),
    (2.0, 4.0, [253, 174, 97]),
    (4.0, 8.0, [244, 109, 67]),
    (8.0, 16.0, [215, 48, 39]),
    (16.0, f64::INFINITY, [165, 0, 38]),
];

/// Colour of GT pixels that have no prediction.
pub const NO_PREDICTION_RGB: [u8; 3] = [128, 128, 128];

/// The colour of one normalised error (the devkit's `n_err`).
#[must_use]
pub fn error_band_rgb(n_err: f64) -> [u8; 3] {
    BANDS
        .iter()
        .find(|(lo, hi, _)| n_err >= *lo && n_err < *hi)
        .map_or([165, 0, 38], |b| b.2)
}

/// The error picture of `pred` against `gt` (same size; NaN = invalid / missing). `valid`
/// says which GT pixels count (the evaluator's mask and cap); `None`: every finite GT pixel.
/// Sizes are not checked here: pixels beyond the shorter buffer are black.
#[must_use]
pub fn stereo_error_map(
    pred: &ImageBuf<f32>,
    gt: &ImageBuf<f32>,
    valid: Option<&dyn Fn(usize) -> bool>,
) -> ImageBuf<[u8; 3]> {
    let (p, g) = (pred.as_slice(), gt.as_slice());
    let w = gt.width() as usize;
    ImageBuf::from_fn(gt.width(), gt.height(), |x, y| {
        let i = y as usize * w + x as usize;
        let (Some(&d_gt), Some(&d)) = (g.get(i), p.get(i)) else {
            return [0, 0, 0];
        };
        if !d_gt.is_finite() || !valid.is_none_or(|v| v(i)) {
            return [0, 0, 0];
        }
        if !d.is_finite() {
            return NO_PREDICTION_RGB;
        }
        let e = f64::from((d - d_gt).abs());
        let n_err = (e / 3.0).min(20.0 * e / f64::from(d_gt.abs()));
        error_band_rgb(n_err)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_by_hand() {
        // gt 100: e = 1 → min(1/3, 0.2) = 0.2 → band [0.125, 0.25); e = 6 → min(2, 1.2) = 1.2.
        let gt = ImageBuf::from_vec(4, 1, vec![100.0, 100.0, f32::NAN, 100.0]).unwrap();
        let pred = ImageBuf::from_vec(4, 1, vec![101.0, 106.0, 5.0, f32::NAN]).unwrap();
        let m = stereo_error_map(&pred, &gt, None);
        assert_eq!(
            m.as_slice(),
            &[
                [116, 173, 209],
                [254, 224, 144],
                [0, 0, 0],
                NO_PREDICTION_RGB
            ]
        );
        assert_eq!(error_band_rgb(0.0), [49, 54, 149]);
        assert_eq!(error_band_rgb(1e9), [165, 0, 38]);
        let only_first = |i: usize| i == 0;
        let m = stereo_error_map(&pred, &gt, Some(&only_first));
        assert_eq!(m.as_slice()[1], [0, 0, 0]);
    }
}
