//! Box mAP as Ultralytics' detection validator computes it (`engine/validator.py`
//! `match_predictions`, `utils/metrics.py` `box_iou`, `ap_per_class`, `compute_ap`).
//!
//! - IoU in `f32` on `xyxy` boxes with `+1e-7` in the union; thresholds are the `f32` values of
//!   `0.50:0.05:0.95` (`torch.linspace`).
//! - Per image and threshold: pairs of the same class with IoU ≥ t, sorted by IoU (highest
//!   first), one pair kept per detection (its best), then one per GT — the pair with the lowest
//!   detection index, i.e. the most confident, because the survivors are in detection order.
//!   Detections of an image are ordered by confidence first, as NMS returns them.
//! - `ap_per_class`: all detections sorted by confidence; classes are those with GT (a class
//!   with GT and no detection scores 0 and counts in the mean; detections of a class without GT
//!   are left out); recall `tp / n_gt`, precision `tp / (tp + fp)`; `compute_ap` pads with
//!   `(0, 1)` and `(1, 0)`, takes the envelope, and integrates `np.interp` at 101 points with the
//!   trapezoid rule.
//!
//! Not reproduced: Ultralytics sorts with numpy's unstable quicksort, so its order among equal
//! confidences or equal IoUs depends on the numpy build; here ties keep the input order
//! (IoU ties: the later pair in row-major (GT, detection) order first, as a stable ascending
//! sort reversed). GT marked `iscrowd` or `difficult` is dropped, as Ultralytics' COCO and VOC
//! converters drop it. No confidence threshold, NMS or `max_det` is applied: detections are
//! scored as given.

use super::boxes::{DetectionSet, iou_ultralytics};
use crate::eval::EvalError;

const T: usize = 10;

/// The result of [`evaluate_ultralytics`].
#[derive(Clone, Debug, PartialEq)]
pub struct UltralyticsResult {
    /// `metrics/mAP50-95(B)`: mean of AP over classes with GT and the 10 thresholds; 0 with no GT.
    pub map50_95: f64,
    /// `metrics/mAP50(B)`.
    pub map50: f64,
    /// `map75`.
    pub map75: f64,
    /// Per class: AP at each of the 10 thresholds; `None` for classes without GT.
    pub per_class: Vec<Option<[f64; T]>>,
}

impl UltralyticsResult {
    /// AP50 of class `k` (`None` without GT).
    #[must_use]
    pub fn ap50(&self, k: usize) -> Option<f64> {
        self.per_class.get(k).copied().flatten().map(|a| a[0])
    }

    /// AP50-95 of class `k` (`None` without GT).
    #[must_use]
    pub fn ap50_95(&self, k: usize) -> Option<f64> {
        self.per_class
            .get(k)
            .copied()
            .flatten()
            .map(|a| a.iter().sum::<f64>() / T as f64)
    }
}

/// `torch.linspace(0.5, 0.95, 10)` in `f32`, each the nearest `f32` to `0.5 + 0.05 i`.
fn thresholds() -> [f32; T] {
    let mut t = [0.0_f32; T];
    for (i, v) in t.iter_mut().enumerate() {
        *v = (0.5 + 0.05 * i as f64) as f32;
    }
    t
}

/// Box mAP as Ultralytics computes it; see the module documentation for what is exact.
///
/// # Errors
/// The set fails [`DetectionSet::validate`].
pub fn evaluate_ultralytics(set: &DetectionSet) -> Result<UltralyticsResult, EvalError> {
    set.validate()?;
    let thr = thresholds();
    let kept_gt: Vec<&crate::eval::GtBox> = set
        .gt
        .iter()
        .filter(|g| !g.iscrowd && !g.difficult)
        .collect();

    // (conf as f32, class, correct[10]) in image order, NMS order within an image.
    let mut stats: Vec<(f32, usize, [bool; T])> = Vec::with_capacity(set.dets.len());
    let mut gt_per_image: Vec<Vec<&crate::eval::GtBox>> = vec![Vec::new(); set.num_images];
    for g in &kept_gt {
        if let Some(v) = gt_per_image.get_mut(g.image) {
            v.push(g);
        }
    }
    let mut det_per_image: Vec<Vec<&crate::eval::DetBox>> = vec![Vec::new(); set.num_images];
    for d in &set.dets {
        if let Some(v) = det_per_image.get_mut(d.image) {
            v.push(d);
        }
    }
    for (gts, dets) in gt_per_image.iter().zip(det_per_image.iter_mut()) {
        dets.sort_by(|a, b| {
            (b.score as f32)
                .partial_cmp(&(a.score as f32))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let correct = match_predictions(gts, dets, &thr);
        for (d, c) in dets.iter().zip(correct) {
            stats.push((d.score as f32, d.class, c));
        }
    }
    // ap_per_class: i = argsort(-conf) (stable here).
    stats.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap_or(std::cmp::Ordering::Equal));

    let mut n_gt = vec![0_usize; set.num_classes];
    for g in &kept_gt {
        if let Some(n) = n_gt.get_mut(g.class) {
            *n += 1;
        }
    }
    let mut per_class: Vec<Option<[f64; T]>> = vec![None; set.num_classes];
    for (k, slot) in per_class.iter_mut().enumerate() {
        let n_l = n_gt.get(k).copied().unwrap_or(0);
        if n_l == 0 {
            continue;
        }
        let rows: Vec<&[bool; T]> = stats.iter().filter(|s| s.1 == k).map(|s| &s.2).collect();
        let mut ap = [0.0; T];
        if !rows.is_empty() {
            for (j, apj) in ap.iter_mut().enumerate() {
                let mut tpc = 0_u64;
                let mut fpc = 0_u64;
                let mut recall = Vec::with_capacity(rows.len());
                let mut precision = Vec::with_capacity(rows.len());
                for r in &rows {
                    if r[j] {
                        tpc += 1;
                    } else {
                        fpc += 1;
                    }
                    recall.push(tpc as f64 / (n_l as f64 + 1e-16));
                    precision.push(tpc as f64 / (tpc + fpc) as f64);
                }
                *apj = compute_ap(&recall, &precision);
            }
        }
        *slot = Some(ap);
    }

    let present: Vec<[f64; T]> = per_class.iter().flatten().copied().collect();
    let mean_col = |col: Option<usize>| {
        if present.is_empty() {
            return 0.0;
        }
        let (s, n) = present.iter().fold((0.0, 0_usize), |(s, n), a| match col {
            Some(c) => (s + a.get(c).copied().unwrap_or(0.0), n + 1),
            None => (s + a.iter().sum::<f64>(), n + T),
        });
        s / n as f64
    };
    Ok(UltralyticsResult {
        map50_95: mean_col(None),
        map50: mean_col(Some(0)),
        map75: mean_col(Some(5)),
        per_class,
    })
}

/// `BaseValidator.match_predictions` for one image: `correct[d][t]`.
fn match_predictions(
    gts: &[&crate::eval::GtBox],
    dets: &[&crate::eval::DetBox],
    thr: &[f32; T],
) -> Vec<[bool; T]> {
    let mut correct = vec![[false; T]; dets.len()];
    // iou[l][d], zeroed for wrong classes.
    let iou: Vec<Vec<f32>> = gts
        .iter()
        .map(|g| {
            dets.iter()
                .map(|d| {
                    if d.class == g.class {
                        iou_ultralytics(&g.bbox, &d.bbox)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    for (t, &th) in thr.iter().enumerate() {
        // np.nonzero(iou >= t): row-major (label, detection) pairs.
        let mut pairs: Vec<(usize, usize, f32)> = Vec::new();
        for (l, row) in iou.iter().enumerate() {
            for (d, &v) in row.iter().enumerate() {
                if v >= th {
                    pairs.push((l, d, v));
                }
            }
        }
        if pairs.len() > 1 {
            // argsort()[::-1]: stable ascending, reversed → IoU descending, ties reversed.
            pairs.sort_by(|a, b| a.2.partial_cmp(&b.2).unwrap_or(std::cmp::Ordering::Equal));
            pairs.reverse();
            // np.unique(det, return_index) keeps each detection's first pair, sorted by det.
            let mut by_det: Vec<Option<(usize, usize)>> = vec![None; dets.len()];
            for &(l, d, _) in &pairs {
                if let Some(slot) = by_det.get_mut(d)
                    && slot.is_none()
                {
                    *slot = Some((l, d));
                }
            }
            // then np.unique(label, return_index): each label's first pair in det order.
            let mut label_taken = vec![false; gts.len()];
            pairs.clear();
            for (l, d) in by_det.into_iter().flatten() {
                if let Some(taken) = label_taken.get_mut(l)
                    && !*taken
                {
                    *taken = true;
                    pairs.push((l, d, 0.0));
                }
            }
        }
        for &(_, d, _) in &pairs {
            if let Some(c) = correct.get_mut(d) {
                c[t] = true;
            }
        }
    }
    correct
}

/// `compute_ap`: 101-point interpolated AP with the trapezoid rule.
fn compute_ap(recall: &[f64], precision: &[f64]) -> f64 {
    let mut mrec = Vec::with_capacity(recall.len() + 2);
    mrec.push(0.0);
    mrec.extend_from_slice(recall);
    mrec.push(1.0);
    let mut mpre = Vec::with_capacity(precision.len() + 2);
    mpre.push(1.0);
    mpre.extend_from_slice(precision);
    mpre.push(0.0);
    // np.flip(np.maximum.accumulate(np.flip(mpre)))
    for i in (0..mpre.len().saturating_sub(1)).rev() {
        if let (Some(&next), Some(cur)) = (mpre.get(i + 1), mpre.get(i))
            && next > *cur
            && let Some(c) = mpre.get_mut(i)
        {
            *c = next;
        }
    }
    let n = 101;
    let x: Vec<f64> = (0..n)
        .map(|i| if i == n - 1 { 1.0 } else { i as f64 * 0.01 })
        .collect();
    let y: Vec<f64> = x.iter().map(|&xi| numpy_interp(xi, &mrec, &mpre)).collect();
    // np.trapezoid(y, x) = sum(diff(x) * (y[1:] + y[:-1]) / 2)
    x.windows(2)
        .zip(y.windows(2))
        .map(|(xw, yw)| (xw[1] - xw[0]) * (yw[1] + yw[0]) / 2.0)
        .sum()
}

/// `np.interp(x, xp, fp)` for non-decreasing `xp` (duplicates allowed, as numpy's C code
/// handles them: the last sample `≤ x` is the left end of the interval).
fn numpy_interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    let len = xp.len();
    let (Some(&first), Some(&last)) = (xp.first(), xp.last()) else {
        return f64::NAN;
    };
    if x > last {
        return fp.last().copied().unwrap_or(f64::NAN);
    }
    if x < first {
        return fp.first().copied().unwrap_or(f64::NAN);
    }
    let j = xp.partition_point(|&v| v <= x).saturating_sub(1);
    let (Some(&xj), Some(&yj)) = (xp.get(j), fp.get(j)) else {
        return f64::NAN;
    };
    if j == len - 1 || xj == x {
        return yj;
    }
    let (Some(&xj1), Some(&yj1)) = (xp.get(j + 1), fp.get(j + 1)) else {
        return yj;
    };
    let slope = (yj1 - yj) / (xj1 - xj);
    let r = slope * (x - xj) + yj;
    if r.is_nan() {
        let r2 = slope * (x - xj1) + yj1;
        if r2.is_nan() && yj == yj1 {
            return yj;
        }
        return r2;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interp_matches_numpy_on_duplicates() {
        // np.interp(0.5, [0, 0.5, 0.5, 1], [1, 0.8, 0.6, 0]) = 0.6 (the last duplicate).
        let xp = [0.0, 0.5, 0.5, 1.0];
        let fp = [1.0, 0.8, 0.6, 0.0];
        assert_eq!(numpy_interp(0.5, &xp, &fp), 0.6);
        assert!((numpy_interp(0.25, &xp, &fp) - 0.9).abs() < 1e-15);
        assert!((numpy_interp(0.75, &xp, &fp) - 0.3).abs() < 1e-15);
        assert_eq!(numpy_interp(1.0, &xp, &fp), 0.0);
    }

    #[test]
    fn compute_ap_by_hand() {
        // One GT, one TP: recall [1], precision [1] → mrec [0,1,1], mpre [1,1,0].
        // interp: 1 at x < 1, 0 at x = 1 → trapezoid = 0.99 + 0.01·(1+0)/2 = 0.995.
        assert!((compute_ap(&[1.0], &[1.0]) - 0.995).abs() < 1e-12);
    }
}
