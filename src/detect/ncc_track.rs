//! Tracking fruits over a frame sequence by normalised cross-correlation (paper 000 steps 6–8):
//! each fruit's patch (its inscribed circle's square) in one frame is compared with the patches
//! of the next frame's fruits near where it is predicted to be (its last position plus its last
//! motion, the linear case of the paper's fitted path), a few pixels around each; the best
//! pairs above `min_ncc`, one to one, continue a track, the others start new ones.

use crate::image::ImageBuf;

/// Settings of the NCC tracker.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct TrackConfig {
    /// Smallest NCC that continues a track (0.6: the same textured fruit under a small view
    /// change scores above 0.8, two different fruits rarely above 0.5).
    pub min_ncc: f64,
    /// Largest distance between the predicted and the detected centre, px (a quarter of a
    /// 1280-px frame: sequences are taken while the platform moves slowly).
    pub max_shift_px: f64,
    /// Search half-width around each candidate centre, px (centres move by a pixel or two
    /// between the detections of one fruit in two frames).
    pub search_px: u32,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            min_ncc: 0.6,
            max_shift_px: 320.0,
            search_px: 2,
        }
    }
}

/// One fruit of one frame, as the tracker needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackInput {
    /// Centre, px.
    pub centre: [f64; 2],
    /// Inscribed radius, px (the patch half-size).
    pub radius_px: f64,
}

/// NCC of the square patch of half-size `r` at `a` in `ia` with the one at `b` in `ib`, over
/// the pixels inside both images; `None` when fewer than 9 overlap or either patch is flat.
#[must_use]
pub fn patch_ncc(
    ia: &ImageBuf<f32>,
    a: [i64; 2],
    ib: &ImageBuf<f32>,
    b: [i64; 2],
    r: i64,
) -> Option<f64> {
    let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
    for dy in -r..=r {
        for dx in -r..=r {
            let pa = px(ia, a[0] + dx, a[1] + dy);
            let pb = px(ib, b[0] + dx, b[1] + dy);
            if let (Some(va), Some(vb)) = (pa, pb) {
                n += 1.0;
                sa += va;
                sb += vb;
                saa += va * va;
                sbb += vb * vb;
                sab += va * vb;
            }
        }
    }
    if n < 9.0 {
        return None;
    }
    let va = saa - sa * sa / n;
    let vb = sbb - sb * sb / n;
    (va > 1e-9 && vb > 1e-9).then(|| (sab - sa * sb / n) / (va * vb).sqrt())
}

fn px(img: &ImageBuf<f32>, x: i64, y: i64) -> Option<f64> {
    let (x, y) = (u32::try_from(x).ok()?, u32::try_from(y).ok()?);
    img.get(x, y).map(f64::from)
}

/// Track ids for every fruit of every frame (`frames[t]` = the frame's gray image and its
/// fruits); ids count from 0 in order of first appearance.
#[must_use]
pub fn track_fruits(
    frames: &[(&ImageBuf<f32>, &[TrackInput])],
    cfg: &TrackConfig,
) -> Vec<Vec<usize>> {
    let mut ids: Vec<Vec<usize>> = Vec::with_capacity(frames.len());
    let mut next_id = 0usize;
    // Per fruit of the previous frame: its last motion.
    let mut motion: Vec<[f64; 2]> = Vec::new();
    for (t, (img, fruits)) in frames.iter().enumerate() {
        let mut frame_ids = vec![usize::MAX; fruits.len()];
        let mut frame_motion = vec![[0.0, 0.0]; fruits.len()];
        if t > 0
            && let (Some((prev_img, prev)), Some(prev_ids)) = (frames.get(t - 1), ids.get(t - 1))
        {
            let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
            for (i, p) in prev.iter().enumerate() {
                let m = motion.get(i).copied().unwrap_or([0.0, 0.0]);
                let pred = [p.centre[0] + m[0], p.centre[1] + m[1]];
                let r = p.radius_px.round().max(2.0) as i64;
                let a = [p.centre[0].round() as i64, p.centre[1].round() as i64];
                for (j, q) in fruits.iter().enumerate() {
                    if (q.centre[0] - pred[0]).hypot(q.centre[1] - pred[1]) > cfg.max_shift_px {
                        continue;
                    }
                    let s = i64::from(cfg.search_px);
                    let mut best = f64::NEG_INFINITY;
                    for dy in -s..=s {
                        for dx in -s..=s {
                            let b = [
                                q.centre[0].round() as i64 + dx,
                                q.centre[1].round() as i64 + dy,
                            ];
                            if let Some(v) = patch_ncc(prev_img, a, img, b, r) {
                                best = best.max(v);
                            }
                        }
                    }
                    if best >= cfg.min_ncc {
                        pairs.push((best, i, j));
                    }
                }
            }
            pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
            let mut used_prev = vec![false; prev.len()];
            for (_, i, j) in pairs {
                if used_prev[i] || frame_ids[j] != usize::MAX {
                    continue;
                }
                used_prev[i] = true;
                frame_ids[j] = prev_ids.get(i).copied().unwrap_or(usize::MAX);
                let (p, q) = (prev[i].centre, fruits[j].centre);
                frame_motion[j] = [q[0] - p[0], q[1] - p[1]];
            }
        }
        for id in &mut frame_ids {
            if *id == usize::MAX {
                *id = next_id;
                next_id += 1;
            }
        }
        ids.push(frame_ids);
        motion = frame_motion;
    }
    ids
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured frame with blobs at `centres`, shifted by `shift`.
    fn frame(centres: &[[f64; 2]], shift: f64) -> ImageBuf<f32> {
        ImageBuf::from_fn(200, 100, |x, y| {
            let mut v = 10.0;
            for (k, c) in centres.iter().enumerate() {
                let (dx, dy) = (f64::from(x) - c[0] - shift, f64::from(y) - c[1]);
                if dx.hypot(dy) < 10.0 {
                    // Each blob has its own stripes (vertical, horizontal), so NCC tells them
                    // apart.
                    let t = if k == 0 { dx } else { dy };
                    v = 100.0 + 50.0 * (0.6 * t).sin();
                }
            }
            v as f32
        })
    }

    #[test]
    fn ids_follow_the_fruits_and_new_ones_get_new_ids() {
        let centres = [[40.0, 50.0], [90.0, 40.0]];
        let f0 = frame(&centres, 0.0);
        let f1 = frame(&centres, 15.0);
        let in0 = [
            TrackInput {
                centre: [40.0, 50.0],
                radius_px: 8.0,
            },
            TrackInput {
                centre: [90.0, 40.0],
                radius_px: 8.0,
            },
        ];
        // Frame 1 lists them in the other order, plus a fruit seen for the first time.
        let in1 = [
            TrackInput {
                centre: [105.0, 40.0],
                radius_px: 8.0,
            },
            TrackInput {
                centre: [170.0, 60.0],
                radius_px: 8.0,
            },
            TrackInput {
                centre: [55.0, 50.0],
                radius_px: 8.0,
            },
        ];
        let ids = track_fruits(&[(&f0, &in0[..]), (&f1, &in1[..])], &TrackConfig::default());
        assert_eq!(ids, vec![vec![0, 1], vec![1, 2, 0]]);
        let same = patch_ncc(&f0, [40, 50], &f1, [55, 50], 8).unwrap();
        let other = patch_ncc(&f0, [40, 50], &f1, [105, 40], 8).unwrap();
        assert!(same > 0.99 && other.abs() < 0.5, "{same} {other}");
    }
}
