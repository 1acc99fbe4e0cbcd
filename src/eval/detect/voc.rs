//! Box AP as py-faster-rcnn `voc_eval.py` (the Pascal VOC devkit's Python port).
//!
//! Per class, all detections sorted by confidence; each is compared with every GT of its image
//! (`+1` pixel convention, [`iou_voc`]) and looks only at the GT of highest overlap (the first
//! on ties): a hit if the overlap is `> 0.5` (strict) and that GT is neither difficult nor taken,
//! nothing if it is difficult, a false positive otherwise. `npos` counts non-difficult GT.
//! AP is the VOC2007 11-point mean (`t ∈ np.arange(0, 1.1, 0.1)`, so `t = 0.30000000000000004`
//! as numpy makes it) or the VOC2010+ area under the envelope.
//!
//! Not reproduced: `voc_eval` sorts with numpy's unstable quicksort; here equal confidences keep
//! the input order (image order, then input order). A class without non-difficult GT has no AP
//! (`voc_eval` divides by zero there) and is left out of the mean. `iscrowd` GT counts as
//! difficult.

use super::boxes::{DetectionSet, iou_voc};
use crate::eval::{EvalError, mean_present};

/// Which VOC AP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VocMetric {
    /// VOC2007 11-point interpolated AP (`use_07_metric=True`).
    Voc07,
    /// VOC2010+ all-point AP (area under the precision envelope).
    AllPoint,
}

/// The result of [`evaluate_voc`].
#[derive(Clone, Debug, PartialEq)]
pub struct VocResult {
    /// Mean AP over classes that have non-difficult GT.
    pub map: Option<f64>,
    /// AP per class; `None` without non-difficult GT.
    pub per_class: Vec<Option<f64>>,
}

/// AP at overlap `> ovthresh` (VOC uses 0.5) for every class, as `voc_eval`.
///
/// # Errors
/// The set fails [`DetectionSet::validate`], or `ovthresh` is not finite.
pub fn evaluate_voc(
    set: &DetectionSet,
    metric: VocMetric,
    ovthresh: f64,
) -> Result<VocResult, EvalError> {
    set.validate()?;
    if !ovthresh.is_finite() {
        return Err(EvalError::BadValue {
            what: "config",
            index: 0,
            reason: format!("overlap threshold {ovthresh}"),
        });
    }
    let grouped = set.group();
    let mut per_class = Vec::with_capacity(set.num_classes);
    for k in 0..set.num_classes {
        let npos = set
            .gt
            .iter()
            .filter(|g| g.class == k && !(g.difficult || g.iscrowd))
            .count();
        let mut det_taken: Vec<Vec<bool>> = (0..set.num_images)
            .map(|i| vec![false; grouped.gt(i, k).len()])
            .collect();
        let mut dets: Vec<usize> = (0..set.num_images)
            .flat_map(|i| grouped.dets(i, k).iter().copied())
            .collect();
        dets.sort_by(|&a, &b| {
            let (sa, sb) = (score(set, a), score(set, b));
            sb.partial_cmp(&sa).unwrap_or(std::cmp::Ordering::Equal)
        });
        let mut tp = Vec::with_capacity(dets.len());
        let mut fp = Vec::with_capacity(dets.len());
        for &di in &dets {
            let Some(d) = set.dets.get(di) else { continue };
            let gts = grouped.gt(d.image, k);
            // ovmax = max(overlaps), jmax = argmax (first maximum).
            let mut ovmax = f64::NEG_INFINITY;
            let mut jmax = 0;
            for (j, &gi) in gts.iter().enumerate() {
                if let Some(g) = set.gt.get(gi) {
                    let ov = iou_voc(&d.bbox, &g.bbox);
                    if ov > ovmax {
                        ovmax = ov;
                        jmax = j;
                    }
                }
            }
            let (mut t, mut f) = (0.0, 0.0);
            if ovmax > ovthresh {
                let difficult = gts
                    .get(jmax)
                    .and_then(|&gi| set.gt.get(gi))
                    .is_some_and(|g| g.difficult || g.iscrowd);
                if !difficult {
                    match det_taken.get_mut(d.image).and_then(|v| v.get_mut(jmax)) {
                        Some(taken) if !*taken => {
                            t = 1.0;
                            *taken = true;
                        }
                        _ => f = 1.0,
                    }
                }
            } else {
                f = 1.0;
            }
            tp.push(t);
            fp.push(f);
        }
        if npos == 0 {
            per_class.push(None);
            continue;
        }
        let (mut ctp, mut cfp) = (0.0_f64, 0.0_f64);
        let mut rec = Vec::with_capacity(tp.len());
        let mut prec = Vec::with_capacity(tp.len());
        for (t, f) in tp.iter().zip(&fp) {
            ctp += t;
            cfp += f;
            rec.push(ctp / npos as f64);
            prec.push(ctp / (ctp + cfp).max(f64::EPSILON));
        }
        per_class.push(Some(voc_ap(&rec, &prec, metric)));
    }
    Ok(VocResult {
        map: mean_present(per_class.iter().flatten().copied()),
        per_class,
    })
}

fn score(set: &DetectionSet, i: usize) -> f64 {
    set.dets.get(i).map_or(0.0, |d| d.score)
}

/// `voc_ap(rec, prec, use_07_metric)`.
fn voc_ap(rec: &[f64], prec: &[f64], metric: VocMetric) -> f64 {
    match metric {
        VocMetric::Voc07 => {
            let mut ap = 0.0;
            for i in 0..11 {
                let t = i as f64 * 0.1; // np.arange(0., 1.1, 0.1)
                let p = rec
                    .iter()
                    .zip(prec)
                    .filter(|(r, _)| **r >= t)
                    .map(|(_, p)| *p)
                    .fold(None, |m: Option<f64>, p| Some(m.map_or(p, |m| m.max(p))))
                    .unwrap_or(0.0);
                ap += p / 11.0;
            }
            ap
        }
        VocMetric::AllPoint => {
            let mut mrec = Vec::with_capacity(rec.len() + 2);
            mrec.push(0.0);
            mrec.extend_from_slice(rec);
            mrec.push(1.0);
            let mut mpre = Vec::with_capacity(prec.len() + 2);
            mpre.push(0.0);
            mpre.extend_from_slice(prec);
            mpre.push(0.0);
            for i in (1..mpre.len()).rev() {
                if let (Some(&hi), Some(&lo)) = (mpre.get(i), mpre.get(i - 1))
                    && let Some(slot) = mpre.get_mut(i - 1)
                {
                    *slot = lo.max(hi);
                }
            }
            mrec.windows(2)
                .zip(mpre.iter().skip(1))
                .filter(|(w, _)| w[1] != w[0])
                .map(|(w, p)| (w[1] - w[0]) * p)
                .sum()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::{BoxXywh, DetBox, GtBox};

    #[test]
    fn voc07_by_hand() {
        // Two GT; ranked TP, FP, TP → rec [.5,.5,1], prec [1,.5,2/3].
        // 11-point: t ≤ .5 (6 points) → 1; t > .5 (5 points) → 2/3 → (6 + 10/3)/11.
        let ap = voc_ap(&[0.5, 0.5, 1.0], &[1.0, 0.5, 2.0 / 3.0], VocMetric::Voc07);
        assert!((ap - (6.0 + 10.0 / 3.0) / 11.0).abs() < 1e-12);
        // All-point: 0.5·1 + 0.5·2/3.
        let ap = voc_ap(
            &[0.5, 0.5, 1.0],
            &[1.0, 0.5, 2.0 / 3.0],
            VocMetric::AllPoint,
        );
        assert!((ap - (0.5 + 1.0 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn difficult_and_duplicates() {
        let g = |x: f64, difficult| GtBox {
            image: 0,
            class: 0,
            bbox: BoxXywh::new(x, 0.0, 9.0, 9.0),
            area: None,
            iscrowd: false,
            difficult,
        };
        let d = |x: f64, score| DetBox {
            image: 0,
            class: 0,
            bbox: BoxXywh::new(x, 0.0, 9.0, 9.0),
            score,
        };
        let set = DetectionSet {
            num_images: 1,
            num_classes: 1,
            gt: vec![g(0.0, false), g(100.0, true)],
            // hit, duplicate (FP), on the difficult GT (ignored)
            dets: vec![d(0.0, 0.9), d(0.0, 0.8), d(100.0, 0.7)],
        };
        let r = evaluate_voc(&set, VocMetric::AllPoint, 0.5).unwrap();
        // rec [1,1,1], prec [1, .5, .5] → AP 1.
        assert_eq!(r.per_class[0], Some(1.0));
    }
}
