//! Middlebury SDK `evaldisp` (MiddEval3 `evaluate/evaldisp.cpp`): bad%, invalid%, avgErr.
//!
//! GT pixels at +∞ (NaN here too) are skipped. A prediction of NaN or +∞ is "invalid" (a hole);
//! a valid one is scaled by the GT/prediction size ratio (1, 2 or 4; the prediction is sampled
//! at `(x / s, y / s)`), clipped to `[0, s · maxdisp]` and optionally rounded. With a mask, only
//! pixels where it is true (255 in `mask0nocc.png`) are counted. A pixel is bad if its error is
//! `> badthresh` (strict). Arithmetic is `f32` as in the C++ (the error sum too, in row-major
//! order), so the figures equal the tool's to the last bit.

use crate::eval::EvalError;
use crate::image::ImageBuf;

/// `evaldisp`'s arguments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MiddleburyConfig {
    /// Error above which a pixel is bad, px (the table's default is 2.0).
    pub bad_thresh_px: f32,
    /// Disparity range at the prediction's resolution (`evaldisp` default 99999).
    pub max_disp_px: i32,
    /// Round predictions to integers first.
    pub round_disp: bool,
}

impl Default for MiddleburyConfig {
    fn default() -> Self {
        Self {
            bad_thresh_px: 2.0,
            max_disp_px: 99999,
            round_disp: false,
        }
    }
}

/// `evaldisp`'s counters; the methods give the printed figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MiddleburyCounts {
    /// GT pixels evaluated (`n`).
    pub n: u64,
    /// Bad pixels among valid predictions.
    pub bad: u64,
    /// Evaluated pixels with no prediction.
    pub invalid: u64,
    /// Σ error over valid predictions, accumulated in `f32` (`serr`).
    pub err_sum_px: f32,
    /// Pixels in the GT image.
    pub image_px: u64,
}

impl MiddleburyCounts {
    fn pct(&self, count: u64) -> Option<f32> {
        (self.n > 0).then(|| (100.0 * count as f64 / self.n as f64) as f32)
    }
    /// `mask` column: evaluated pixels, % of the image.
    #[must_use]
    pub fn mask_pct(&self) -> Option<f64> {
        (self.image_px > 0).then(|| 100.0 * self.n as f64 / self.image_px as f64)
    }
    /// `bad` column, %.
    #[must_use]
    pub fn bad_pct(&self) -> Option<f32> {
        self.pct(self.bad)
    }
    /// `invalid` column, %.
    #[must_use]
    pub fn invalid_pct(&self) -> Option<f32> {
        self.pct(self.invalid)
    }
    /// `totbad` column (bad + invalid), %.
    #[must_use]
    pub fn total_bad_pct(&self) -> Option<f32> {
        self.pct(self.bad + self.invalid)
    }
    /// `avgErr`: `serr / (n − invalid)`, px, in `f32`.
    #[must_use]
    pub fn avg_err_px(&self) -> Option<f32> {
        let valid = self.n - self.invalid;
        (valid > 0).then(|| self.err_sum_px / valid as f32)
    }
}

/// Scores a prediction as `evaldisp disp.pfm gtdisp.pfm badthresh maxdisp rounddisp [mask]`.
///
/// # Errors
/// [`EvalError::BadScale`] when the GT is not 1, 2 or 4 times the prediction's size;
/// [`EvalError::SizeMismatch`] when the mask differs from the GT.
pub fn middlebury_evaldisp(
    pred: &ImageBuf<f32>,
    gt: &ImageBuf<f32>,
    mask: Option<&ImageBuf<bool>>,
    cfg: &MiddleburyConfig,
) -> Result<MiddleburyCounts, EvalError> {
    let (w, h) = (gt.width(), gt.height());
    let (w2, h2) = (pred.width(), pred.height());
    let scale = w.checked_div(w2).unwrap_or(0);
    if !matches!(scale, 1 | 2 | 4) || scale * w2 != w || scale * h2 != h {
        return Err(EvalError::BadScale {
            gt_w: w,
            gt_h: h,
            pred_w: w2,
            pred_h: h2,
        });
    }
    if let Some(m) = mask
        && (m.width(), m.height()) != (w, h)
    {
        return Err(EvalError::SizeMismatch {
            what: "mask",
            expected_w: w,
            expected_h: h,
            got_w: m.width(),
            got_h: m.height(),
        });
    }
    let s = scale as f32;
    let maxd = (i64::from(scale) * i64::from(cfg.max_disp_px)) as f32;
    let mut c = MiddleburyCounts {
        n: 0,
        bad: 0,
        invalid: 0,
        err_sum_px: 0.0,
        image_px: u64::from(w) * u64::from(h),
    };
    for y in 0..h {
        let gt_row = gt.row(y);
        let pred_row = pred.row(y / scale);
        for (x, &g) in gt_row.iter().enumerate() {
            if g.is_nan() || g == f32::INFINITY {
                continue;
            }
            if let Some(m) = mask
                && !m.get(x as u32, y).unwrap_or(false)
            {
                continue;
            }
            let raw = pred_row
                .get(x / scale as usize)
                .copied()
                .unwrap_or(f32::NAN);
            let mut d = s * raw;
            let valid = !(d.is_nan() || d == f32::INFINITY);
            c.n += 1;
            if !valid {
                c.invalid += 1;
                continue;
            }
            // __max(0, __min(maxd, d))
            d = if maxd < d { maxd } else { d };
            d = if 0.0 > d { 0.0 } else { d };
            if cfg.round_disp {
                d = d.round();
            }
            let err = (d - g).abs();
            c.err_sum_px += err;
            if err > cfg.bad_thresh_px {
                c.bad += 1;
            }
        }
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_built() {
        let inf = f32::INFINITY;
        // 3 × 2 GT, one unknown; prediction with a hole, a negative (clipped to 0) and a value
        // beyond maxdisp 50 (clipped to 50).
        let gt = ImageBuf::from_vec(3, 2, vec![10.0, 20.0, inf, 30.0, 5.0, 40.0]).unwrap();
        let pred = ImageBuf::from_vec(3, 2, vec![11.0, inf, 1.0, 33.5, -2.0, 60.0]).unwrap();
        let cfg = MiddleburyConfig {
            bad_thresh_px: 2.0,
            max_disp_px: 50,
            round_disp: false,
        };
        let c = middlebury_evaldisp(&pred, &gt, None, &cfg).unwrap();
        // n = 5; invalid = 1; errors 1, 3.5, 5, 10 → bad = 3; avg = 19.5 / 4.
        assert_eq!((c.n, c.invalid, c.bad), (5, 1, 3));
        assert_eq!(c.avg_err_px(), Some(19.5 / 4.0));
        assert_eq!(c.bad_pct(), Some(60.0));
        assert_eq!(c.total_bad_pct(), Some(80.0));
        let rounded = MiddleburyConfig {
            round_disp: true,
            ..cfg
        };
        // 33.5 rounds away from zero to 34: error 4.
        let c = middlebury_evaldisp(&pred, &gt, None, &rounded).unwrap();
        assert_eq!(c.err_sum_px, 1.0 + 4.0 + 5.0 + 10.0);
    }

    #[test]
    fn upsampled_prediction_and_bad_scale() {
        let gt = ImageBuf::filled(4, 2, 8.0_f32);
        let pred = ImageBuf::filled(2, 1, 4.0_f32); // ×2 → 8
        let c = middlebury_evaldisp(&pred, &gt, None, &MiddleburyConfig::default()).unwrap();
        assert_eq!((c.n, c.bad, c.err_sum_px), (8, 0, 0.0));
        let odd = ImageBuf::filled(3, 2, 1.0_f32);
        assert!(matches!(
            middlebury_evaldisp(&odd, &gt, None, &MiddleburyConfig::default()),
            Err(EvalError::BadScale { .. })
        ));
    }
}
