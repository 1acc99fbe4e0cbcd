//! Stereo disparity errors: EPE, bad-t, D1 and density, per frame and summarised.
//!
//! Rules, and where they come from:
//! - **Valid GT**: finite, `> 0` and, with `max_disp_px`, `< max_disp_px` — the trainers' masks
//!   (GwcNet `(gt < maxdisp) & (gt > 0)`, PSMNet `gt < maxdisp`: strict `<`, so GT at the
//!   cap is excluded), restricted to the optional mask.
//! - **Prediction present**: finite. With `kitti_fill`, also the devkit's test `d >= 0`, and
//!   missing pixels are filled by [`kitti_interpolate_background`]'s rule; pixels it
//!   cannot fill are scored with the devkit's invalid value (−1 for a missing pixel, the value
//!   itself for a negative one), exactly as the devkit scores them.
//! - **Error** `e = |pred − gt|` in `f32`, as the devkit (`fabs` of floats); bad-t is `e > t`;
//!   D1 is `e > 3 && e / |gt| > 0.05` with both comparisons made in `f64`, as C promotes the
//!   float to the double constants `ABS_THRESH`, `REL_THRESH`.
//! - Without `kitti_fill`, pixels with no prediction are left out of the error figures and
//!   counted in `density`; with it, every valid-GT pixel is scored.
//! - **Pooled** (KITTI devkit): `Σ errors / Σ pixels` over all frames. **Per image** (GwcNet):
//!   the mean of the per-frame figures, over frames that have pixels to score.
//!
//! Sums are `f64` per frame in a fixed order (8 interleaved lanes, see the kernel), then summed
//! in frame order, so results do not depend on the thread count.

mod error_map;
mod kernel;
mod kitti_fill;
mod middlebury;
mod region_mask;

pub use error_map::stereo_error_map;
pub use kitti_fill::kitti_interpolate_background;
pub use middlebury::{MiddleburyConfig, MiddleburyCounts, middlebury_evaldisp};
pub use region_mask::box_region_mask;

use rayon::prelude::*;

use crate::eval::EvalError;
use crate::image::ImageBuf;
use kernel::{Kernel, MAX_THRESHOLDS, f32_above, f32_below};
use kitti_fill::fill_devkit;

/// What to score and how.
#[derive(Clone, Debug, PartialEq)]
pub struct StereoEvalConfig {
    /// GT at or above this is excluded (the trainers' `maxdisp`, default 192); `None`: no cap.
    pub max_disp_px: Option<f64>,
    /// bad-t thresholds, px (default 0.5, 1, 2, 3, 4; at most 8); a pixel is bad if its error
    /// is `> t`.
    pub thresholds_px: Vec<f64>,
    /// Fill missing predictions as the KITTI devkit does and score every valid-GT pixel.
    pub kitti_fill: bool,
    /// D1 absolute term, px (KITTI: 3).
    pub d1_abs_px: f64,
    /// D1 relative term, fraction of |gt| (KITTI: 0.05; 0 gives RAFT/IGEV's "error > 3" rule).
    pub d1_rel: f64,
}

impl Default for StereoEvalConfig {
    fn default() -> Self {
        Self {
            max_disp_px: Some(192.0),
            thresholds_px: vec![0.5, 1.0, 2.0, 3.0, 4.0],
            kitti_fill: false,
            d1_abs_px: 3.0,
            d1_rel: 0.05,
        }
    }
}

/// One frame to score: prediction, GT and an optional mask (true = score this pixel).
#[derive(Clone, Copy, Debug)]
pub struct StereoFrame<'a> {
    /// Predicted disparity, px; NaN where there is no prediction.
    pub pred: &'a ImageBuf<f32>,
    /// GT disparity, px; NaN where invalid.
    pub gt: &'a ImageBuf<f32>,
    /// Pixels to score (occluded / non-occluded / a region); `None`: all.
    pub mask: Option<&'a ImageBuf<bool>>,
}

/// Counts and sums of one frame; add them up to pool frames.
#[derive(Clone, Debug, PartialEq)]
pub struct StereoFrameCounts {
    /// Valid-GT pixels (inside the mask, under the cap).
    pub gt_valid_px: u64,
    /// Of those, pixels where the prediction is present (before any fill).
    pub predicted_px: u64,
    /// Pixels that enter the error figures: `predicted_px`, or `gt_valid_px` with `kitti_fill`.
    pub scored_px: u64,
    /// Σ |pred − gt|, px.
    pub abs_err_sum_px: f64,
    /// Σ (pred − gt)², px².
    pub sq_err_sum_px2: f64,
    /// Pixels with error above each of `thresholds_px`, in order.
    pub bad_px: Vec<u64>,
    /// Pixels failing the D1 rule.
    pub d1_px: u64,
    /// Of those, pixels that had a prediction before any fill (KITTI's "D1 (result)" count).
    pub d1_predicted_px: u64,
}

impl StereoFrameCounts {
    fn zero(n_thresholds: usize) -> Self {
        Self {
            gt_valid_px: 0,
            predicted_px: 0,
            scored_px: 0,
            abs_err_sum_px: 0.0,
            sq_err_sum_px2: 0.0,
            bad_px: vec![0; n_thresholds],
            d1_px: 0,
            d1_predicted_px: 0,
        }
    }

    /// This frame's figures on their own.
    #[must_use]
    pub fn summary(&self) -> StereoSummary {
        summarize_stereo(std::slice::from_ref(self), Aggregation::Pooled)
    }
}

/// How frames are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Aggregation {
    /// `Σ errors / Σ pixels` over all frames (KITTI devkit).
    #[default]
    Pooled,
    /// Mean of per-frame figures (GwcNet).
    PerImage,
}

/// Summary figures; fractions in 0–1; `None` where there is nothing to score.
#[derive(Clone, Debug, PartialEq)]
pub struct StereoSummary {
    /// Number of frames.
    pub frames: usize,
    /// Mean |pred − gt|, px.
    pub epe_px: Option<f64>,
    /// Root mean square error, px.
    pub rmse_px: Option<f64>,
    /// Fraction with error above each threshold, in the config's order.
    pub bad: Vec<Option<f64>>,
    /// Fraction failing the D1 rule.
    pub d1: Option<f64>,
    /// D1 over the pixels that had a prediction (KITTI's "D1-all (result)"; equals `d1`
    /// without `kitti_fill`).
    pub d1_predicted: Option<f64>,
    /// Valid-GT pixels over all frames.
    pub valid_px: u64,
    /// Scored pixels over all frames.
    pub scored_px: u64,
    /// Fraction of valid-GT pixels with a prediction.
    pub density: Option<f64>,
}

fn check_size(what: &'static str, gt: (u32, u32), got: (u32, u32)) -> Result<(), EvalError> {
    if gt == got {
        Ok(())
    } else {
        Err(EvalError::SizeMismatch {
            what,
            expected_w: gt.0,
            expected_h: gt.1,
            got_w: got.0,
            got_h: got.1,
        })
    }
}

/// Scores one frame.
///
/// # Errors
/// [`EvalError::SizeMismatch`] when the prediction or mask differs in size from the GT;
/// [`EvalError::BadValue`] for more than 8 thresholds or a NaN one.
pub fn evaluate_stereo_frame(
    frame: StereoFrame<'_>,
    cfg: &StereoEvalConfig,
) -> Result<StereoFrameCounts, EvalError> {
    let gt = frame.gt;
    let size = (gt.width(), gt.height());
    check_size(
        "prediction",
        size,
        (frame.pred.width(), frame.pred.height()),
    )?;
    if let Some(m) = frame.mask {
        check_size("mask", size, (m.width(), m.height()))?;
    }
    if cfg.thresholds_px.len() > MAX_THRESHOLDS || cfg.thresholds_px.iter().any(|t| t.is_nan()) {
        return Err(EvalError::BadValue {
            what: "config",
            index: 0,
            reason: format!(
                "thresholds_px {:?}: at most {MAX_THRESHOLDS}, none NaN",
                cfg.thresholds_px
            ),
        });
    }
    let mut thresholds = [f32::INFINITY; MAX_THRESHOLDS];
    for (t, &c) in thresholds.iter_mut().zip(&cfg.thresholds_px) {
        *t = f32_below(c);
    }
    let k = Kernel {
        cap: cfg.max_disp_px.map_or(f32::INFINITY, f32_above),
        thresholds,
        d1_abs: f32_below(cfg.d1_abs_px),
        d1_rel: f32_below(cfg.d1_rel),
        fill: cfg.kitti_fill,
    };
    let n = gt.as_slice().len();
    let all_true;
    let mask = match frame.mask {
        Some(m) => m.as_slice(),
        None => {
            all_true = vec![true; n];
            &all_true
        }
    };
    let original = frame.pred.as_slice();
    let sums = if cfg.kitti_fill {
        let mut filled = original.to_vec();
        fill_devkit(&mut filled, size.0 as usize, size.1 as usize);
        kernel::run(gt.as_slice(), &filled, original, mask, &k, |d: f32| {
            d.is_finite() && d >= 0.0
        })
    } else {
        kernel::run(gt.as_slice(), original, original, mask, &k, f32::is_finite)
    };
    Ok(StereoFrameCounts {
        gt_valid_px: sums.valid,
        predicted_px: sums.predicted,
        scored_px: sums.scored,
        abs_err_sum_px: sums.abs_sum,
        sq_err_sum_px2: sums.sq_sum,
        bad_px: sums.bad[..cfg.thresholds_px.len()].to_vec(),
        d1_px: sums.d1,
        d1_predicted_px: sums.d1_predicted,
    })
}

/// Scores frames in parallel (rayon); the result is in frame order and independent of the
/// thread count.
///
/// # Errors
/// The first frame (in order) whose sizes do not match.
pub fn evaluate_stereo_frames(
    frames: &[StereoFrame<'_>],
    cfg: &StereoEvalConfig,
) -> Result<Vec<StereoFrameCounts>, EvalError> {
    frames
        .par_iter()
        .map(|f| evaluate_stereo_frame(*f, cfg))
        .collect()
}

fn ratio(num: f64, den: u64) -> Option<f64> {
    (den > 0).then(|| num / den as f64)
}

/// Combines frame counts into summary figures.
#[must_use]
pub fn summarize_stereo(counts: &[StereoFrameCounts], agg: Aggregation) -> StereoSummary {
    let n_thr = counts.first().map_or(0, |c| c.bad_px.len());
    let valid_px = counts.iter().map(|c| c.gt_valid_px).sum();
    let scored_px = counts.iter().map(|c| c.scored_px).sum();
    match agg {
        Aggregation::Pooled => {
            let mut total = StereoFrameCounts::zero(n_thr);
            for c in counts {
                total.gt_valid_px += c.gt_valid_px;
                total.predicted_px += c.predicted_px;
                total.scored_px += c.scored_px;
                total.abs_err_sum_px += c.abs_err_sum_px;
                total.sq_err_sum_px2 += c.sq_err_sum_px2;
                total.d1_px += c.d1_px;
                total.d1_predicted_px += c.d1_predicted_px;
                for (t, b) in total.bad_px.iter_mut().zip(&c.bad_px) {
                    *t += b;
                }
            }
            let n = total.scored_px;
            StereoSummary {
                frames: counts.len(),
                epe_px: ratio(total.abs_err_sum_px, n),
                rmse_px: ratio(total.sq_err_sum_px2, n).map(f64::sqrt),
                bad: total.bad_px.iter().map(|&b| ratio(b as f64, n)).collect(),
                d1: ratio(total.d1_px as f64, n),
                d1_predicted: ratio(total.d1_predicted_px as f64, total.predicted_px),
                valid_px,
                scored_px,
                density: ratio(total.predicted_px as f64, total.gt_valid_px),
            }
        }
        Aggregation::PerImage => {
            let per: Vec<StereoSummary> = counts.iter().map(StereoFrameCounts::summary).collect();
            let mean = |f: &dyn Fn(&StereoSummary) -> Option<f64>| {
                crate::eval::mean_present(per.iter().filter_map(f))
            };
            StereoSummary {
                frames: counts.len(),
                epe_px: mean(&|s| s.epe_px),
                rmse_px: mean(&|s| s.rmse_px),
                bad: (0..n_thr)
                    .map(|i| mean(&|s| s.bad.get(i).copied().flatten()))
                    .collect(),
                d1: mean(&|s| s.d1),
                d1_predicted: mean(&|s| s.d1_predicted),
                valid_px,
                scored_px,
                density: mean(&|s| s.density),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: f32 = f32::NAN;

    fn img(w: u32, h: u32, v: Vec<f32>) -> ImageBuf<f32> {
        ImageBuf::from_vec(w, h, v).unwrap()
    }

    /// A 4 × 3 map whose figures are worked out by hand.
    #[test]
    fn hand_built_4x3() {
        let gt = img(
            4,
            3,
            vec![
                10.0, 20.0, 100.0, N, //
                50.0, 200.0, 60.0, 5.0, //
                80.0, 30.0, 40.0, 1.0,
            ],
        );
        let pred = img(
            4,
            3,
            vec![
                10.5, 24.0, 104.0, 7.0, //
                N, 150.0, 60.0, 9.0, //
                79.0, 30.0, N, 0.0,
            ],
        );
        // Valid GT: all but (3,0) NaN and (1,1) = 200 ≥ 192 → 10 px. Predictions among those:
        // missing at (0,1) and (2,2) → 8 scored. Errors: 0.5, 4, 4, 4, 0, 1, 0, 1 (sum 14.5).
        // bad-0.5: 4,4,4,1,1 → 5 (0.5 is not > 0.5); bad-1: 3; bad-2: 3; bad-3: 3; bad-4: 0.
        // D1 (e > 3 and e/gt > 5%): 24 vs 20 (20%) yes; 104 vs 100 (4%) no; 9 vs 5 (80%) yes → 2.
        let cfg = StereoEvalConfig::default();
        let c = evaluate_stereo_frame(
            StereoFrame {
                pred: &pred,
                gt: &gt,
                mask: None,
            },
            &cfg,
        )
        .unwrap();
        assert_eq!(c.gt_valid_px, 10);
        assert_eq!(c.predicted_px, 8);
        assert_eq!(c.scored_px, 8);
        assert_eq!(c.bad_px, vec![5, 3, 3, 3, 0]);
        assert_eq!(c.d1_px, 2);
        let s = c.summary();
        assert!((s.epe_px.unwrap() - 14.5 / 8.0).abs() < 1e-12);
        assert!((s.density.unwrap() - 0.8).abs() < 1e-12);
        assert!((s.d1.unwrap() - 0.25).abs() < 1e-12);
        let sq = 0.25 + 16.0 * 3.0 + 1.0 + 1.0;
        assert!((s.rmse_px.unwrap() - (sq / 8.0_f64).sqrt()).abs() < 1e-12);

        // With the devkit fill: row 1 (N,150,60,9) → leading copy → 150 at (0,1): e = 100,
        // D1 yes; row 2 (79,30,N,0) → interior min(30, 0) = 0 at (2,2): e = 40, D1 yes.
        let fill = StereoEvalConfig {
            kitti_fill: true,
            ..cfg.clone()
        };
        let c = evaluate_stereo_frame(
            StereoFrame {
                pred: &pred,
                gt: &gt,
                mask: None,
            },
            &fill,
        )
        .unwrap();
        assert_eq!(c.scored_px, 10);
        assert_eq!(c.predicted_px, 8);
        assert_eq!(c.d1_px, 4);
        assert_eq!(c.d1_predicted_px, 2);
        assert!((c.abs_err_sum_px - (14.5 + 100.0 + 40.0)).abs() < 1e-9);

        // A mask keeping only the first row: 3 valid GT, errors 0.5, 4, 4.
        let mask = ImageBuf::from_fn(4, 3, |_, y| y == 0);
        let c = evaluate_stereo_frame(
            StereoFrame {
                pred: &pred,
                gt: &gt,
                mask: Some(&mask),
            },
            &cfg,
        )
        .unwrap();
        assert_eq!(c.gt_valid_px, 3);
        assert!((c.summary().epe_px.unwrap() - 8.5 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn d1_boundaries_follow_the_devkit_promotion() {
        // e = 4, gt = 80: e/gt is the f32 nearest 0.05, which is above 0.05 as a double, so the
        // devkit counts it (C compares the float promoted to double). e = 3 exactly is not > 3.
        // bad-0.5 with e = 0.5 exactly is not bad.
        let gt = img(3, 1, vec![80.0, 10.0, 50.0]);
        let pred = img(3, 1, vec![84.0, 13.0, 50.5]);
        let c = evaluate_stereo_frame(
            StereoFrame {
                pred: &pred,
                gt: &gt,
                mask: None,
            },
            &StereoEvalConfig::default(),
        )
        .unwrap();
        assert_eq!(c.d1_px, 1);
        assert_eq!(c.bad_px, vec![2, 2, 2, 1, 0]);
        // The cap is strict: GT = 192 is out, just below is in.
        let gt = img(2, 1, vec![192.0, 191.99]);
        let c = evaluate_stereo_frame(
            StereoFrame {
                pred: &gt,
                gt: &gt,
                mask: None,
            },
            &StereoEvalConfig::default(),
        )
        .unwrap();
        assert_eq!(c.gt_valid_px, 1);
    }

    #[test]
    fn pooled_differs_from_per_image() {
        // Frame A: 1 px, error 10 (bad); frame B: 3 px, error 0.
        let a = StereoFrameCounts {
            gt_valid_px: 1,
            predicted_px: 1,
            scored_px: 1,
            abs_err_sum_px: 10.0,
            sq_err_sum_px2: 100.0,
            bad_px: vec![1],
            d1_px: 1,
            d1_predicted_px: 1,
        };
        let b = StereoFrameCounts {
            gt_valid_px: 3,
            predicted_px: 3,
            scored_px: 3,
            abs_err_sum_px: 0.0,
            sq_err_sum_px2: 0.0,
            bad_px: vec![0],
            d1_px: 0,
            d1_predicted_px: 0,
        };
        let pooled = summarize_stereo(&[a.clone(), b.clone()], Aggregation::Pooled);
        let per = summarize_stereo(&[a, b], Aggregation::PerImage);
        assert_eq!(pooled.d1, Some(0.25));
        assert_eq!(per.d1, Some(0.5));
        assert_eq!(pooled.epe_px, Some(2.5));
        assert_eq!(per.epe_px, Some(5.0));
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let gt = img(2, 2, vec![1.0; 4]);
        let pred = img(2, 1, vec![1.0; 2]);
        let r = evaluate_stereo_frame(
            StereoFrame {
                pred: &pred,
                gt: &gt,
                mask: None,
            },
            &StereoEvalConfig::default(),
        );
        assert!(matches!(r, Err(EvalError::SizeMismatch { got_h: 1, .. })));
    }

    #[test]
    fn empty_frame_gives_none() {
        let gt = img(2, 1, vec![N, N]);
        let s = evaluate_stereo_frame(
            StereoFrame {
                pred: &gt,
                gt: &gt,
                mask: None,
            },
            &StereoEvalConfig::default(),
        )
        .unwrap()
        .summary();
        assert_eq!(s.epe_px, None);
        assert_eq!(s.density, None);
    }

    /// A reproducible pseudo-random map (LCG), with NaN holes.
    fn noisy(w: u32, h: u32, seed: u64, holes: f32) -> ImageBuf<f32> {
        let mut s = seed;
        ImageBuf::from_fn(w, h, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (s >> 40) as f32 / (1u64 << 24) as f32;
            if r < holes { N } else { 1.0 + 200.0 * r }
        })
    }

    #[test]
    fn same_result_at_any_thread_count() {
        let maps: Vec<(ImageBuf<f32>, ImageBuf<f32>)> = (0..8)
            .map(|i| (noisy(64, 40, i, 0.1), noisy(64, 40, 100 + i, 0.3)))
            .collect();
        let frames: Vec<StereoFrame<'_>> = maps
            .iter()
            .map(|(p, g)| StereoFrame {
                pred: p,
                gt: g,
                mask: None,
            })
            .collect();
        let cfg = StereoEvalConfig {
            kitti_fill: true,
            ..StereoEvalConfig::default()
        };
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| evaluate_stereo_frames(&frames, &cfg).unwrap())
        };
        let one = run(1);
        let four = run(4);
        assert_eq!(one, four);
        let (a, b) = (
            summarize_stereo(&one, Aggregation::Pooled),
            summarize_stereo(&four, Aggregation::Pooled),
        );
        assert_eq!(a.epe_px.map(f64::to_bits), b.epe_px.map(f64::to_bits));
    }
}
