//! 3D localisation error: predicted points matched to true points per frame (and class) by
//! minimum total distance, with a gate; errors per axis in millimetres.
//!
//! Matching maximises the number of pairs within the gate first and minimises their summed 3D
//! distance second (gated pairs cost more than any set of in-gate pairs, as py-motmetrics does
//! with its distance threshold). A pair farther than `max_match_m` is never matched: its
//! prediction is a false positive and its truth a miss. Points are ordered by id inside each
//! frame first, so the result does not depend on input order.

use std::collections::BTreeMap;

use super::{EvalError, hungarian};

/// A 3D point with its identity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocPoint {
    /// Id within its file (fruit id, detection id).
    pub id: u64,
    /// Frame it belongs to.
    pub frame: u64,
    /// Class index; used only with [`LocateConfig::by_class`].
    pub class: u32,
    /// Position, m, in the camera frame (x right, y down, z forward).
    pub xyz_m: [f64; 3],
}

/// Matching settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocateConfig {
    /// Gate: pairs farther apart than this are not matched, m (default 0.030).
    pub max_match_m: f64,
    /// Match only points of the same class.
    pub by_class: bool,
}

impl Default for LocateConfig {
    fn default() -> Self {
        Self {
            max_match_m: 0.030,
            by_class: false,
        }
    }
}

/// One matched pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocMatch {
    /// Frame.
    pub frame: u64,
    /// Predicted point's id.
    pub pred_id: u64,
    /// True point's id.
    pub gt_id: u64,
    /// `pred − truth` per axis, m.
    pub err_m: [f64; 3],
    /// Euclidean distance, m.
    pub dist_m: f64,
}

/// The result of [`evaluate_locate`]. Per-axis figures are `[x, y, z]`, mm; `None` when
/// nothing matched.
#[derive(Clone, Debug, PartialEq)]
pub struct LocateResult {
    /// Matched pairs.
    pub matched: usize,
    /// True points left unmatched.
    pub misses: usize,
    /// Predicted points left unmatched.
    pub false_positives: usize,
    /// Mean absolute error per axis, mm.
    pub mae_mm: Option<[f64; 3]>,
    /// Root mean square error per axis, mm.
    pub rmse_mm: Option<[f64; 3]>,
    /// Median absolute error per axis (mean of the middle two for an even count), mm.
    pub median_abs_mm: Option<[f64; 3]>,
    /// Mean signed error (bias) per axis, mm.
    pub mean_err_mm: Option<[f64; 3]>,
    /// Mean 3D distance, mm.
    pub mean_3d_mm: Option<f64>,
    /// The pairs, by frame, class and true id.
    pub matches: Vec<LocMatch>,
    /// `(frame, id)` of the missed true points.
    pub missed_gt: Vec<(u64, u64)>,
    /// `(frame, id)` of the unmatched predictions.
    pub unmatched_pred: Vec<(u64, u64)>,
}

fn check(points: &[LocPoint], what: &'static str) -> Result<(), EvalError> {
    for (i, p) in points.iter().enumerate() {
        if p.xyz_m.iter().any(|c| !c.is_finite()) {
            return Err(EvalError::BadValue {
                what,
                index: i,
                reason: format!("position {:?} m", p.xyz_m),
            });
        }
    }
    Ok(())
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Matches `pred` to `truth` per frame and scores the matched pairs.
///
/// # Errors
/// [`EvalError::BadValue`] for a non-finite coordinate or a gate that is not finite and ≥ 0.
pub fn evaluate_locate(
    pred: &[LocPoint],
    truth: &[LocPoint],
    cfg: &LocateConfig,
) -> Result<LocateResult, EvalError> {
    check(pred, "predicted point")?;
    check(truth, "true point")?;
    if !(cfg.max_match_m.is_finite() && cfg.max_match_m >= 0.0) {
        return Err(EvalError::BadValue {
            what: "config",
            index: 0,
            reason: format!("max_match_m {}", cfg.max_match_m),
        });
    }
    type Key = (u64, u32);
    let key = |p: &LocPoint| (p.frame, if cfg.by_class { p.class } else { 0 });
    let mut groups: BTreeMap<Key, (Vec<LocPoint>, Vec<LocPoint>)> = BTreeMap::new();
    for p in pred {
        groups.entry(key(p)).or_default().0.push(*p);
    }
    for t in truth {
        groups.entry(key(t)).or_default().1.push(*t);
    }
    let mut matches = Vec::new();
    let mut missed_gt = Vec::new();
    let mut unmatched_pred = Vec::new();
    for (preds, gts) in groups.values_mut() {
        preds.sort_by_key(|p| p.id);
        gts.sort_by_key(|p| p.id);
        let pairs = match_group(preds, gts, cfg.max_match_m);
        let mut pred_used = vec![false; preds.len()];
        let mut gt_used = vec![false; gts.len()];
        for (pi, gi) in pairs {
            let (Some(p), Some(g)) = (preds.get(pi), gts.get(gi)) else {
                continue;
            };
            if let Some(u) = pred_used.get_mut(pi) {
                *u = true;
            }
            if let Some(u) = gt_used.get_mut(gi) {
                *u = true;
            }
            matches.push(LocMatch {
                frame: g.frame,
                pred_id: p.id,
                gt_id: g.id,
                err_m: [
                    p.xyz_m[0] - g.xyz_m[0],
                    p.xyz_m[1] - g.xyz_m[1],
                    p.xyz_m[2] - g.xyz_m[2],
                ],
                dist_m: dist(&p.xyz_m, &g.xyz_m),
            });
        }
        for (g, used) in gts.iter().zip(&gt_used) {
            if !used {
                missed_gt.push((g.frame, g.id));
            }
        }
        for (p, used) in preds.iter().zip(&pred_used) {
            if !used {
                unmatched_pred.push((p.frame, p.id));
            }
        }
    }
    Ok(summarize(matches, missed_gt, unmatched_pred))
}

/// Gated minimum-distance matching of one group; returns `(pred index, gt index)` pairs sorted
/// by gt index.
fn match_group(preds: &[LocPoint], gts: &[LocPoint], gate_m: f64) -> Vec<(usize, usize)> {
    if preds.is_empty() || gts.is_empty() {
        return Vec::new();
    }
    // Rows are the smaller side.
    let pred_rows = preds.len() <= gts.len();
    let (rows, cols) = if pred_rows {
        (preds, gts)
    } else {
        (gts, preds)
    };
    // Any in-gate pair costs ≤ gate; a gated pair costs more than all rows' in-gate pairs
    // together, so one more in-gate match always wins.
    let big = (rows.len() as f64 + 1.0) * (gate_m + 1.0);
    let cost: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            cols.iter()
                .map(|c| {
                    let d = dist(&r.xyz_m, &c.xyz_m);
                    if d <= gate_m { d } else { big }
                })
                .collect()
        })
        .collect();
    let assignment = hungarian::assign(&cost, cols.len());
    let mut pairs: Vec<(usize, usize)> = assignment
        .iter()
        .enumerate()
        .filter(|&(r, &c)| {
            cost.get(r)
                .and_then(|row| row.get(c))
                .is_some_and(|&v| v < big)
        })
        .map(|(r, &c)| if pred_rows { (r, c) } else { (c, r) })
        .collect();
    pairs.sort_by_key(|&(_, g)| g);
    pairs
}

fn summarize(
    matches: Vec<LocMatch>,
    missed_gt: Vec<(u64, u64)>,
    unmatched_pred: Vec<(u64, u64)>,
) -> LocateResult {
    let n = matches.len();
    let per_axis = |f: &dyn Fn(f64) -> f64| -> Option<[f64; 3]> {
        (n > 0).then(|| {
            let mut out = [0.0; 3];
            for (a, o) in out.iter_mut().enumerate() {
                *o = matches.iter().map(|m| f(m.err_m[a] * 1000.0)).sum::<f64>() / n as f64;
            }
            out
        })
    };
    let mae_mm = per_axis(&f64::abs);
    let rmse_mm = per_axis(&|e| e * e).map(|a| a.map(f64::sqrt));
    let mean_err_mm = per_axis(&|e| e);
    let median_abs_mm = (n > 0).then(|| {
        let mut out = [0.0; 3];
        for (a, o) in out.iter_mut().enumerate() {
            let mut v: Vec<f64> = matches
                .iter()
                .map(|m| (m.err_m[a] * 1000.0).abs())
                .collect();
            v.sort_by(f64::total_cmp);
            *o = median_sorted(&v);
        }
        out
    });
    let mean_3d_mm =
        (n > 0).then(|| matches.iter().map(|m| m.dist_m * 1000.0).sum::<f64>() / n as f64);
    LocateResult {
        matched: n,
        misses: missed_gt.len(),
        false_positives: unmatched_pred.len(),
        mae_mm,
        rmse_mm,
        median_abs_mm,
        mean_err_mm,
        mean_3d_mm,
        matches,
        missed_gt,
        unmatched_pred,
    }
}

fn median_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    match (v.get(n / 2), n % 2) {
        (Some(&hi), 1) => hi,
        (Some(&hi), _) => v.get(n / 2 - 1).map_or(hi, |&lo| (lo + hi) / 2.0),
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(id: u64, frame: u64, x: f64, y: f64, z: f64) -> LocPoint {
        LocPoint {
            id,
            frame,
            class: 0,
            xyz_m: [x, y, z],
        }
    }

    #[test]
    fn hand_built() {
        // Frame 0: two truths 20 mm apart on x; predictions placed so greedy nearest-first
        // would pair wrongly. Frame 1: one far-off prediction (miss + FP).
        let truth = vec![
            p(1, 0, 0.000, 0.0, 1.0),
            p(2, 0, 0.020, 0.0, 1.0),
            p(3, 1, 0.0, 0.0, 2.0),
        ];
        let pred = vec![
            p(10, 0, 0.011, 0.0, 1.0),   // 11 mm from #1, 9 mm from #2
            p(11, 0, 0.031, 0.002, 1.0), // 31.06 mm from #1 (gated), 11.2 mm from #2
            p(12, 1, 0.0, 0.0, 2.1),     // 100 mm: beyond the gate
        ];
        let r = evaluate_locate(&pred, &truth, &LocateConfig::default()).unwrap();
        assert_eq!((r.matched, r.misses, r.false_positives), (2, 1, 1));
        // Optimal: 10↔1 (+11 mm x), 11↔2 (+11 mm x, +2 mm y).
        assert_eq!(r.matches[0].pred_id, 10);
        assert_eq!(r.matches[0].gt_id, 1);
        let mae = r.mae_mm.unwrap();
        assert!((mae[0] - 11.0).abs() < 1e-9);
        assert!((mae[1] - 1.0).abs() < 1e-9);
        assert!(mae[2].abs() < 1e-9);
        let rmse = r.rmse_mm.unwrap();
        assert!((rmse[1] - 2.0_f64.sqrt()).abs() < 1e-9);
        assert!((r.median_abs_mm.unwrap()[1] - 1.0).abs() < 1e-9);
        let d3 = (11.0 + (11.0_f64 * 11.0 + 4.0).sqrt()) / 2.0;
        assert!((r.mean_3d_mm.unwrap() - d3).abs() < 1e-9);
        assert_eq!(r.missed_gt, vec![(1, 3)]);
        assert_eq!(r.unmatched_pred, vec![(1, 12)]);
    }

    #[test]
    fn more_matches_beat_lower_cost() {
        // One prediction between two truths; a second prediction only reaches truth A.
        // Max-cardinality: P2↔A, P1↔B even though P1↔A is the single cheapest pair.
        let truth = vec![p(1, 0, 0.0, 0.0, 1.0), p(2, 0, 0.025, 0.0, 1.0)];
        let pred = vec![p(1, 0, 0.005, 0.0, 1.0), p(2, 0, -0.020, 0.0, 1.0)];
        let r = evaluate_locate(&pred, &truth, &LocateConfig::default()).unwrap();
        assert_eq!(r.matched, 2);
        let pairs: Vec<_> = r.matches.iter().map(|m| (m.pred_id, m.gt_id)).collect();
        assert_eq!(pairs, vec![(2, 1), (1, 2)]);
    }

    #[test]
    fn classes_and_bad_values() {
        let mut a = p(1, 0, 0.0, 0.0, 1.0);
        let mut b = p(1, 0, 0.001, 0.0, 1.0);
        a.class = 0;
        b.class = 1;
        let by_class = LocateConfig {
            by_class: true,
            ..LocateConfig::default()
        };
        assert_eq!(evaluate_locate(&[b], &[a], &by_class).unwrap().matched, 0);
        assert_eq!(
            evaluate_locate(&[b], &[a], &LocateConfig::default())
                .unwrap()
                .matched,
            1
        );
        b.xyz_m[2] = f64::NAN;
        assert!(evaluate_locate(&[b], &[a], &by_class).is_err());
        assert_eq!(median_sorted(&[1.0, 2.0, 4.0, 10.0]), 3.0);
    }
}
