//! Box mAP exactly as pycocotools `COCOeval` (`iouType='bbox'`, default `Params`).
//!
//! Per image and class: detections sorted by score (stable, as numpy's mergesort) and capped
//! at 100; each, in turn, takes the unmatched GT of highest IoU ≥ t (ties go to the later GT,
//! `iou = min(t, 1 − 1e-10)` to start), crowd GTs may be matched many times, a match to an
//! ignored GT (crowd or outside the area range) only when no regular GT matched. Accumulation
//! concatenates images in order, sorts again (stable), takes the precision envelope and reads it
//! at the 101 recall points with `searchsorted(…, 'left')`; recall points beyond the last
//! reached recall stay 0. Figures are means over the entries that are not −1.

use super::boxes::{DetectionSet, iou_coco};
use crate::eval::{EvalError, mean_present};

/// Number of IoU thresholds (0.50:0.05:0.95).
pub const COCO_IOU_THRESHOLDS: usize = 10;
/// Number of recall points (0:0.01:1).
pub const COCO_RECALL_POINTS: usize = 101;
/// `maxDets`.
pub const COCO_MAX_DETS: [usize; 3] = [1, 10, 100];
/// Area ranges `all, small, medium, large`, px² (inclusive at both ends, as pycocotools).
pub const COCO_AREA_RANGES: [[f64; 2]; 4] = [
    [0.0, 1e10],
    [0.0, 32.0 * 32.0],
    [32.0 * 32.0, 96.0 * 96.0],
    [96.0 * 96.0, 1e10],
];

const T: usize = COCO_IOU_THRESHOLDS;
const R: usize = COCO_RECALL_POINTS;
const A: usize = 4;
const M: usize = 3;

/// The IoU thresholds, bit-identical to `np.linspace(.5, 0.95, 10)`.
#[must_use]
pub fn coco_iou_thresholds() -> [f64; T] {
    numpy_linspace::<T>(0.5, 0.95)
}

/// The recall points, bit-identical to `np.linspace(.0, 1.00, 101)`.
#[must_use]
pub fn coco_recall_points() -> [f64; R] {
    numpy_linspace::<R>(0.0, 1.0)
}

/// `np.linspace(start, stop, N)`: `i · step + start`, the last set to `stop`.
fn numpy_linspace<const N: usize>(start: f64, stop: f64) -> [f64; N] {
    let step = (stop - start) / (N - 1) as f64;
    let mut out = [0.0; N];
    for (i, v) in out.iter_mut().enumerate() {
        *v = i as f64 * step + start;
    }
    if let Some(last) = out.last_mut() {
        *last = stop;
    }
    out
}

/// Per-class figures, from `precision[:, :, k, area=all, maxDets=100]` (as detectron2 reports).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CocoClassAp {
    /// AP@[.50:.95]; `None` where the class has no non-crowd GT (pycocotools' −1).
    pub ap50_95: Option<f64>,
    /// AP@.50.
    pub ap50: Option<f64>,
    /// AP@.75.
    pub ap75: Option<f64>,
    /// AR@100 over the 10 IoU thresholds.
    pub ar100: Option<f64>,
}

/// The result of [`evaluate_coco`].
#[derive(Clone, Debug, PartialEq)]
pub struct CocoResult {
    /// pycocotools' `stats[0..12]`: AP@[.5:.95], AP50, AP75, AP small/medium/large, AR@1/10/100,
    /// AR small/medium/large; `None` where pycocotools prints −1.
    pub stats: [Option<f64>; 12],
    /// Per class, indexed by class.
    pub per_class: Vec<CocoClassAp>,
    /// `eval['precision']`, shape `[T=10][R=101][K][A=4][M=3]` row-major, −1 where absent.
    pub precision: Vec<f64>,
    /// `eval['recall']`, shape `[T][K][A][M]`, −1 where absent.
    pub recall: Vec<f64>,
}

impl CocoResult {
    /// The precision-recall curve `precision[t, :, k, area = all, maxDets = 100]` as
    /// `(recall, precision)` points at the 101 recall points; `None` where the class has no
    /// ground truth (pycocotools' −1).
    #[must_use]
    pub fn pr_curve(&self, t: usize, k: usize) -> Option<Vec<(f64, f64)>> {
        let kk = self.per_class.len();
        let recall = coco_recall_points();
        let pts: Vec<(f64, f64)> = recall
            .iter()
            .enumerate()
            .filter_map(|(q, &rc)| {
                let i = (((t * recall.len() + q) * kk + k) * 4) * 3 + 2;
                self.precision.get(i).map(|&p| (rc, p))
            })
            .collect();
        (pts.iter().all(|&(_, p)| p >= 0.0) && !pts.is_empty()).then_some(pts)
    }

    /// mAP@[.50:.95] (`stats[0]`).
    #[must_use]
    pub fn map50_95(&self) -> Option<f64> {
        self.stats[0]
    }
    /// mAP@.50 (`stats[1]`).
    #[must_use]
    pub fn map50(&self) -> Option<f64> {
        self.stats[1]
    }
    /// mAP@.75 (`stats[2]`).
    #[must_use]
    pub fn map75(&self) -> Option<f64> {
        self.stats[2]
    }

    /// Number of classes.
    fn k(&self) -> usize {
        self.per_class.len()
    }

    fn prec(&self, t: usize, r: usize, k: usize, a: usize, m: usize) -> f64 {
        let kk = self.k();
        self.precision
            .get((((t * R + r) * kk + k) * A + a) * M + m)
            .copied()
            .unwrap_or(-1.0)
    }

    fn rec(&self, t: usize, k: usize, a: usize, m: usize) -> f64 {
        let kk = self.k();
        self.recall
            .get(((t * kk + k) * A + a) * M + m)
            .copied()
            .unwrap_or(-1.0)
    }
}

/// One image and class: kept detections (sorted), GT (input order), IoU `[det][gt]`.
type ImageCell<'a> = (Vec<usize>, &'a [usize], Vec<Vec<f64>>);

/// What `evaluateImg` returns for one image, class and area range.
struct ImgEval {
    /// Scores of the kept detections, best first.
    scores: Vec<f64>,
    /// `dtm != 0`, `[t][d]`.
    matched: Vec<[bool; T]>,
    /// `dtIgnore`, `[d][t]`.
    ignored: Vec<[bool; T]>,
    /// Number of GT with `_ignore == 0`.
    n_regular_gt: usize,
}

/// Box AP/AR exactly as pycocotools `COCOeval.evaluate(); accumulate(); summarize()`.
///
/// # Errors
/// The set fails [`DetectionSet::validate`].
pub fn evaluate_coco(set: &DetectionSet) -> Result<CocoResult, EvalError> {
    set.validate()?;
    let ious_thr = coco_iou_thresholds();
    let rec_thr = coco_recall_points();
    let grouped = set.group();
    let max_det = COCO_MAX_DETS[M - 1];
    let k_n = set.num_classes;

    let mut precision = vec![-1.0; T * R * k_n * A * M];
    let mut recall = vec![-1.0; T * k_n * A * M];

    for k in 0..k_n {
        // evaluate(): per image, detections sorted by score (stable) and capped; IoU once.
        let per_image: Vec<Option<ImageCell<'_>>> = (0..set.num_images)
            .map(|i| {
                let gts = grouped.gt(i, k);
                let mut dts = grouped.dets(i, k).to_vec();
                if gts.is_empty() && dts.is_empty() {
                    return None;
                }
                sort_by_score_desc(&mut dts, |d| set.dets.get(d).map_or(0.0, |b| b.score));
                dts.truncate(max_det);
                let ious = dts
                    .iter()
                    .map(|&d| {
                        gts.iter()
                            .map(|&g| match (set.dets.get(d), set.gt.get(g)) {
                                (Some(db), Some(gb)) => iou_coco(&db.bbox, &gb.bbox, gb.iscrowd),
                                _ => 0.0,
                            })
                            .collect()
                    })
                    .collect();
                Some((dts, gts, ious))
            })
            .collect();

        for (a, range) in COCO_AREA_RANGES.iter().enumerate() {
            let evals: Vec<ImgEval> = per_image
                .iter()
                .flatten()
                .map(|(dts, gts, ious)| evaluate_img(set, dts, gts, ious, *range, &ious_thr))
                .collect();
            for (m, &cap) in COCO_MAX_DETS.iter().enumerate() {
                accumulate_cell(&evals, cap, &rec_thr, |t, q, rc| {
                    let kk = k_n;
                    for (r, &v) in q.iter().enumerate() {
                        if let Some(p) = precision.get_mut((((t * R + r) * kk + k) * A + a) * M + m)
                        {
                            *p = v;
                        }
                    }
                    if let Some(slot) = recall.get_mut(((t * kk + k) * A + a) * M + m) {
                        *slot = rc;
                    }
                });
            }
        }
    }

    let mut result = CocoResult {
        stats: [None; 12],
        per_class: vec![
            CocoClassAp {
                ap50_95: None,
                ap50: None,
                ap75: None,
                ar100: None,
            };
            k_n
        ],
        precision,
        recall,
    };
    result.stats = summarize(&result);
    for k in 0..k_n {
        let ap = |ts: &[usize]| {
            mean_present(
                ts.iter()
                    .flat_map(|&t| (0..R).map(move |r| (t, r)))
                    .map(|(t, r)| result.prec(t, r, k, 0, M - 1))
                    .filter(|&v| v > -1.0),
            )
        };
        let all: Vec<usize> = (0..T).collect();
        let ar = mean_present(
            (0..T)
                .map(|t| result.rec(t, k, 0, M - 1))
                .filter(|&v| v > -1.0),
        );
        let row = CocoClassAp {
            ap50_95: ap(&all),
            ap50: ap(&[0]),
            ap75: ap(&[5]),
            ar100: ar,
        };
        if let Some(slot) = result.per_class.get_mut(k) {
            *slot = row;
        }
    }
    Ok(result)
}

/// Stable sort of indices by score, highest first (`np.argsort(-s, kind='mergesort')`).
fn sort_by_score_desc(idx: &mut [usize], score: impl Fn(usize) -> f64) {
    // partial_cmp, not total_cmp: numpy treats −0.0 and 0.0 as equal (scores are finite).
    idx.sort_by(|&p, &q| {
        score(q)
            .partial_cmp(&score(p))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
}

/// `COCOeval.evaluateImg` for one image, class and area range (maxDet = 100 already applied).
fn evaluate_img(
    set: &DetectionSet,
    dts: &[usize],
    gts: &[usize],
    ious: &[Vec<f64>],
    range: [f64; 2],
    thresholds: &[f64; T],
) -> ImgEval {
    let outside = |area: f64| area < range[0] || area > range[1];
    let gt_boxes: Vec<_> = gts.iter().filter_map(|&g| set.gt.get(g)).collect();
    let gt_ignore_orig: Vec<bool> = gt_boxes
        .iter()
        .map(|g| g.iscrowd || outside(g.area.unwrap_or_else(|| g.bbox.area())))
        .collect();
    // gtind = argsort(_ignore, mergesort): regular GT first, input order kept.
    let mut order: Vec<usize> = (0..gt_boxes.len()).collect();
    order.sort_by_key(|&j| gt_ignore_orig.get(j).copied().unwrap_or(true));
    let gt_ignore: Vec<bool> = order
        .iter()
        .map(|&j| gt_ignore_orig.get(j).copied().unwrap_or(true))
        .collect();
    let crowd: Vec<bool> = order
        .iter()
        .map(|&j| gt_boxes.get(j).is_some_and(|g| g.iscrowd))
        .collect();

    let d_n = dts.len();
    let g_n = order.len();
    let mut matched = vec![[false; T]; d_n];
    let mut ignored = vec![[false; T]; d_n];
    let mut gt_taken = vec![[false; T]; g_n];
    if g_n > 0 {
        for (t, &thr) in thresholds.iter().enumerate() {
            for d in 0..d_n {
                let mut best = thr.min(1.0 - 1e-10);
                let mut m: Option<usize> = None;
                for (gi, &g) in order.iter().enumerate() {
                    let taken = gt_taken.get(gi).is_some_and(|row| row[t]);
                    let is_crowd = crowd.get(gi).copied().unwrap_or(false);
                    if taken && !is_crowd {
                        continue;
                    }
                    let ig = gt_ignore.get(gi).copied().unwrap_or(true);
                    if let Some(mi) = m
                        && !gt_ignore.get(mi).copied().unwrap_or(true)
                        && ig
                    {
                        break;
                    }
                    let iou = ious
                        .get(d)
                        .and_then(|row| row.get(g))
                        .copied()
                        .unwrap_or(0.0);
                    if iou < best {
                        continue;
                    }
                    best = iou;
                    m = Some(gi);
                }
                if let Some(mi) = m {
                    if let Some(row) = ignored.get_mut(d) {
                        row[t] = gt_ignore.get(mi).copied().unwrap_or(true);
                    }
                    if let Some(row) = matched.get_mut(d) {
                        row[t] = true;
                    }
                    if let Some(row) = gt_taken.get_mut(mi) {
                        row[t] = true;
                    }
                }
            }
        }
    }
    // Unmatched detections outside the area range are ignored.
    let scores: Vec<f64> = dts
        .iter()
        .map(|&d| set.dets.get(d).map_or(0.0, |b| b.score))
        .collect();
    for (d, &di) in dts.iter().enumerate() {
        let out = set.dets.get(di).is_some_and(|b| outside(b.bbox.area()));
        if let (Some(ig), Some(mt)) = (ignored.get_mut(d), matched.get(d)) {
            for t in 0..T {
                ig[t] = ig[t] || (!mt[t] && out);
            }
        }
    }
    ImgEval {
        scores,
        matched,
        ignored,
        n_regular_gt: gt_ignore.iter().filter(|&&i| !i).count(),
    }
}

/// `COCOeval.accumulate` for one class, area range and maxDet; `store(t, q, recall)` receives
/// the 101 precisions and the final recall for each threshold. Does nothing when there is no
/// regular GT (the entries stay −1).
fn accumulate_cell(
    evals: &[ImgEval],
    cap: usize,
    rec_thr: &[f64; R],
    mut store: impl FnMut(usize, &[f64; R], f64),
) {
    if evals.is_empty() {
        return;
    }
    let npig: usize = evals.iter().map(|e| e.n_regular_gt).sum();
    if npig == 0 {
        return;
    }
    // Concatenate (image order), then stable sort by score.
    let mut rows: Vec<(f64, &[bool; T], &[bool; T])> = Vec::new();
    for e in evals {
        for ((s, m), ig) in e.scores.iter().zip(&e.matched).zip(&e.ignored).take(cap) {
            rows.push((*s, m, ig));
        }
    }
    rows.sort_by(|p, q| q.0.partial_cmp(&p.0).unwrap_or(std::cmp::Ordering::Equal));
    let nd = rows.len();
    for t in 0..T {
        let mut tp = 0.0_f64;
        let mut fp = 0.0_f64;
        let mut rc = Vec::with_capacity(nd);
        let mut pr = Vec::with_capacity(nd);
        for (_, m, ig) in &rows {
            if !ig[t] {
                if m[t] {
                    tp += 1.0;
                } else {
                    fp += 1.0;
                }
            }
            rc.push(tp / npig as f64);
            pr.push(tp / (fp + tp + f64::EPSILON));
        }
        let final_recall = rc.last().copied().unwrap_or(0.0);
        for i in (1..nd).rev() {
            if let (Some(&hi), Some(lo)) = (pr.get(i), pr.get(i - 1))
                && hi > *lo
                && let Some(lo) = pr.get_mut(i - 1)
            {
                *lo = hi;
            }
        }
        let mut q = [0.0; R];
        for (qr, &thr) in q.iter_mut().zip(rec_thr) {
            // searchsorted(rc, thr, 'left'): first index with rc[i] >= thr.
            let pi = rc.partition_point(|&v| v < thr);
            match pr.get(pi) {
                Some(&p) => *qr = p,
                None => break,
            }
        }
        store(t, &q, final_recall);
    }
}

/// `COCOeval.summarize` for boxes.
fn summarize(r: &CocoResult) -> [Option<f64>; 12] {
    let k_n = r.k();
    let ap = |ts: &[usize], a: usize| {
        mean_present(
            ts.iter()
                .flat_map(|&t| (0..R).flat_map(move |rr| (0..k_n).map(move |k| (t, rr, k))))
                .map(|(t, rr, k)| r.prec(t, rr, k, a, M - 1))
                .filter(|&v| v > -1.0),
        )
    };
    let ar = |a: usize, m: usize| {
        mean_present(
            (0..T)
                .flat_map(|t| (0..k_n).map(move |k| (t, k)))
                .map(|(t, k)| r.rec(t, k, a, m))
                .filter(|&v| v > -1.0),
        )
    };
    let all: Vec<usize> = (0..T).collect();
    [
        ap(&all, 0),
        ap(&[0], 0),
        ap(&[5], 0),
        ap(&all, 1),
        ap(&all, 2),
        ap(&all, 3),
        ar(0, 0),
        ar(0, 1),
        ar(0, 2),
        ar(1, 2),
        ar(2, 2),
        ar(3, 2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{BoxXywh, DetBox, GtBox};

    fn gt(image: usize, class: usize, b: [f64; 4]) -> GtBox {
        GtBox {
            image,
            class,
            bbox: BoxXywh::new(b[0], b[1], b[2], b[3]),
            area: None,
            iscrowd: false,
            difficult: false,
        }
    }

    fn det(image: usize, class: usize, b: [f64; 4], score: f64) -> DetBox {
        DetBox {
            image,
            class,
            bbox: BoxXywh::new(b[0], b[1], b[2], b[3]),
            score,
        }
    }

    #[test]
    fn thresholds_are_numpy_linspace() {
        let t = coco_iou_thresholds();
        assert_eq!(t[0], 0.5);
        assert_eq!(t[8], 0.8999999999999999);
        assert_eq!(t[9], 0.95);
        assert_eq!(coco_recall_points()[100], 1.0);
    }

    #[test]
    fn perfect_detections_score_one() {
        let set = DetectionSet {
            num_images: 2,
            num_classes: 1,
            gt: vec![
                gt(0, 0, [0.0, 0.0, 50.0, 50.0]),
                gt(1, 0, [10.0, 10.0, 20.0, 20.0]),
            ],
            dets: vec![
                det(0, 0, [0.0, 0.0, 50.0, 50.0], 0.9),
                det(1, 0, [10.0, 10.0, 20.0, 20.0], 0.8),
            ],
        };
        let r = evaluate_coco(&set).unwrap();
        // pr = tp / (tp + fp + eps) stays a hair under 1, as in pycocotools.
        assert!((r.map50_95().unwrap() - 1.0).abs() < 1e-12);
        assert!((r.map50().unwrap() - 1.0).abs() < 1e-12);
        // No large GT: AP_l is −1 in pycocotools.
        assert_eq!(r.stats[5], None);
        assert!((r.stats[3].unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn one_hit_one_false_positive_first() {
        // Ranked: FP (0.9), TP (0.8); one GT. rc = [0, 1], pr = [0, 0.5] → envelope [0.5, 0.5];
        // every recall point maps to 0.5 → AP50 = 0.5.
        let set = DetectionSet {
            num_images: 1,
            num_classes: 1,
            gt: vec![gt(0, 0, [0.0, 0.0, 40.0, 40.0])],
            dets: vec![
                det(0, 0, [100.0, 100.0, 40.0, 40.0], 0.9),
                det(0, 0, [0.0, 0.0, 40.0, 40.0], 0.8),
            ],
        };
        let r = evaluate_coco(&set).unwrap();
        assert!((r.map50().unwrap() - 0.5).abs() < 1e-12);
        // AR@1: only the FP is kept → recall 0.
        assert_eq!(r.stats[6], Some(0.0));
        assert_eq!(r.stats[8], Some(1.0));
    }
}
