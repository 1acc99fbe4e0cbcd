//! Fruit regions from the clean mask: the maximum inscribed circles (maxima of the distance
//! transform) are the fruit centres, touching fruits give one maximum each, and each mask
//! pixel goes to the circle it lies relatively closest to (`|p − c| / r`, a weighted Voronoi
//! split that a large fruit does not lose to a small neighbour), up to `extent · r`.
//!
//! A branch is as brown as a fruit but long: its distance ridge stays high along it. A fruit's
//! distance at `1.5 r` from its centre is 0 (a disk ends at `r`, a 1.5 : 1 ellipse at `1.5 r`);
//! a branch's is about its half width, `r`. That ratio (`ridge`) rejects branches.

use std::collections::VecDeque;

use crate::image::ImageBuf;

/// Directions sampled for the ridge test.
const RIDGE_DIRECTIONS: usize = 16;

/// One fruit region.
#[derive(Clone, Debug, PartialEq)]
pub struct FruitRegion {
    /// Centre of the maximum inscribed circle, px.
    pub centre: [u32; 2],
    /// Its radius, px.
    pub radius_px: f64,
    /// Largest distance-transform value at `1.5 r` from the centre, over `r` (0: round, 1: a
    /// band as wide as the circle).
    pub ridge: f64,
    /// Bounding box of the pixels assigned to it: `x0, y0, x1, y1` inclusive.
    pub bounds: [u32; 4],
    /// Pixels assigned to it.
    pub area_px: u64,
}

/// Connected components (8-connected) of the `true` pixels: a label per pixel (`u32::MAX` on
/// `false`) and the number of components, labelled in raster order of their first pixel.
#[must_use]
pub fn label_components(mask: &ImageBuf<bool>) -> (Vec<u32>, u32) {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let m = mask.as_slice();
    let mut label = vec![u32::MAX; w * h];
    let mut n = 0u32;
    let mut queue = VecDeque::new();
    for start in 0..w * h {
        if !m.get(start).copied().unwrap_or(false) || label[start] != u32::MAX {
            continue;
        }
        label[start] = n;
        queue.push_back(start);
        while let Some(i) = queue.pop_front() {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for (dx, dy) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (xx, yy) = (x + dx, y + dy);
                if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 {
                    continue;
                }
                let j = yy as usize * w + xx as usize;
                if m.get(j).copied().unwrap_or(false) && label[j] == u32::MAX {
                    label[j] = n;
                    queue.push_back(j);
                }
            }
        }
        n += 1;
    }
    (label, n)
}

/// Local maxima of `dt` (3 × 3, ties broken in raster order so a plateau gives one) of at
/// least `min_radius_px`, strongest first, each kept only outside the circles of those kept
/// before it.
#[must_use]
pub fn inscribed_circle_peaks(dt: &ImageBuf<f32>, min_radius_px: f64) -> Vec<([u32; 2], f64)> {
    let (w, h) = (dt.width(), dt.height());
    let mut peaks = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let v = dt.get(x, y).unwrap_or(0.0);
            if f64::from(v) < min_radius_px {
                continue;
            }
            let mut is_max = true;
            for (k, (dx, dy)) in [
                (-1i64, -1i64),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ]
            .into_iter()
            .enumerate()
            {
                let (xx, yy) = (i64::from(x) + dx, i64::from(y) + dy);
                let Some(n) = u32::try_from(xx)
                    .ok()
                    .zip(u32::try_from(yy).ok())
                    .and_then(|(a, b)| dt.get(a, b))
                else {
                    continue;
                };
                // Earlier neighbours (k < 4) must be strictly lower, later ones not higher.
                if n > v || (k < 4 && n == v) {
                    is_max = false;
                    break;
                }
            }
            if is_max {
                peaks.push(([x, y], f64::from(v)));
            }
        }
    }
    peaks.sort_by(|a, b| {
        b.1.total_cmp(&a.1)
            .then(a.0[1].cmp(&b.0[1]))
            .then(a.0[0].cmp(&b.0[0]))
    });
    let mut kept: Vec<([u32; 2], f64)> = Vec::new();
    for (c, r) in peaks {
        let inside = kept.iter().any(|(k, kr)| {
            let d = (f64::from(c[0]) - f64::from(k[0])).hypot(f64::from(c[1]) - f64::from(k[1]));
            d < *kr
        });
        if !inside {
            kept.push((c, r));
        }
    }
    kept
}

/// The ridge ratio of a circle: the largest `dt` at `1.5 r` from `c`, over `r`.
#[must_use]
pub fn ridge_ratio(dt: &ImageBuf<f32>, c: [u32; 2], r: f64) -> f64 {
    let mut worst = 0.0f64;
    for k in 0..RIDGE_DIRECTIONS {
        let a = std::f64::consts::TAU * k as f64 / RIDGE_DIRECTIONS as f64;
        let x = (f64::from(c[0]) + 1.5 * r * a.cos()).round();
        let y = (f64::from(c[1]) + 1.5 * r * a.sin()).round();
        if x < 0.0 || y < 0.0 {
            continue;
        }
        let v = dt.get(x as u32, y as u32).map_or(0.0, f64::from);
        worst = worst.max(v / r.max(1e-9));
    }
    worst
}

/// Splits the mask into fruit regions around `circles` (centre, radius): each pixel of a
/// component goes to the circle of that component with the smallest `|p − c| / r`, if that is
/// at most `extent`. Regions come in the order of `circles`; a circle that gets no pixel is
/// dropped.
#[must_use]
pub fn split_regions(
    mask: &ImageBuf<bool>,
    circles: &[([u32; 2], f64, f64)],
    extent: f64,
) -> Vec<FruitRegion> {
    let w = mask.width() as usize;
    let (label, n) = label_components(mask);
    let mut by_comp: Vec<Vec<usize>> = vec![Vec::new(); n as usize];
    for (i, (c, _, _)) in circles.iter().enumerate() {
        let l = label
            .get(c[1] as usize * w + c[0] as usize)
            .copied()
            .unwrap_or(u32::MAX);
        if let Some(list) = by_comp.get_mut(l as usize) {
            list.push(i);
        }
    }
    let mut bounds = vec![[u32::MAX, u32::MAX, 0u32, 0u32]; circles.len()];
    let mut area = vec![0u64; circles.len()];
    for (i, &l) in label.iter().enumerate() {
        let Some(cands) = by_comp.get(l as usize) else {
            continue;
        };
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        let mut best: Option<(f64, usize)> = None;
        for &k in cands {
            let (c, r, _) = circles[k];
            let d = (f64::from(x) - f64::from(c[0])).hypot(f64::from(y) - f64::from(c[1])) / r;
            if d <= extent && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, k));
            }
        }
        if let Some((_, k)) = best {
            let b = &mut bounds[k];
            *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            area[k] += 1;
        }
    }
    circles
        .iter()
        .zip(bounds.iter().zip(&area))
        .filter(|(_, (_, a))| **a > 0)
        .map(|(&(c, r, ridge), (&b, &a))| FruitRegion {
            centre: c,
            radius_px: r,
            ridge,
            bounds: b,
            area_px: a,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::distance_transform::distance_transform;
    use super::*;

    #[test]
    fn touching_pair_gives_two_fruits_and_a_branch_none() {
        // Two disks of radius 12 whose centres are 22 px apart (they overlap a little), and a
        // bar 10 px thick.
        let mask = ImageBuf::from_fn(120, 60, |x, y| {
            let (x, y) = (f64::from(x), f64::from(y));
            (x - 20.0).hypot(y - 25.0) <= 12.0
                || (x - 42.0).hypot(y - 25.0) <= 12.0
                || (x >= 60.0 && (y - 30.0).abs() <= 5.0)
        });
        let dt = distance_transform(&mask);
        let peaks = inscribed_circle_peaks(&dt, 4.0);
        let circles: Vec<_> = peaks
            .iter()
            .map(|&(c, r)| (c, r, ridge_ratio(&dt, c, r)))
            .filter(|c| c.2 < 0.8)
            .collect();
        assert_eq!(circles.len(), 2, "{peaks:?}");
        let regions = split_regions(&mask, &circles, 1.7);
        let mut xs: Vec<u32> = regions.iter().map(|r| r.centre[0]).collect();
        xs.sort_unstable();
        assert!(xs[0].abs_diff(20) <= 1 && xs[1].abs_diff(42) <= 1, "{xs:?}");
        for r in &regions {
            assert!((r.radius_px - 12.5).abs() < 1.5, "{r:?}");
            let (bw, bh) = (r.bounds[2] - r.bounds[0] + 1, r.bounds[3] - r.bounds[1] + 1);
            assert!((20..=26).contains(&bw) && (23..=26).contains(&bh), "{r:?}");
        }
    }
}
