//! The calyx of a fruit: seen from below, the small dark blob inside the fruit's outline, far
//! darker than the skin around it (paper 001's calyx boxes, the point a picker aims for),
//! then its box at the half-contrast edge.

use std::collections::VecDeque;

use crate::image::ImageBuf;

/// A calyx found inside a fruit box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calyx {
    /// Bounding box of its dark pixels: `x0, y0, x1, y1` inclusive.
    pub bounds: [u32; 4],
    /// Its dark pixels.
    pub area_px: u64,
    /// `1 − mean(calyx) / median(skin)`: 0 no darker than the skin, 1 black.
    pub contrast: f64,
}

/// The largest 8-connected blob inside `bounds` whose luminance is below `dark_fraction` of
/// the skin's median (the fruit-mask pixels of the box), of `min_px` pixels at least and at
/// most `max_area_fraction` of the fruit's area; `None` when there is none.
#[must_use]
pub fn find_calyx(
    luma: &ImageBuf<f32>,
    fruit_mask: &ImageBuf<bool>,
    bounds: [u32; 4],
    fruit_area_px: u64,
    dark_fraction: f64,
    min_px: u64,
    max_area_fraction: f64,
) -> Option<Calyx> {
    let [x0, y0, x1, y1] = bounds;
    let (bw, bh) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
    let mut skin: Vec<f32> = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            if fruit_mask.get(x, y) == Some(true) {
                skin.push(luma.get(x, y).unwrap_or(0.0));
            }
        }
    }
    if skin.is_empty() {
        return None;
    }
    skin.sort_by(f32::total_cmp);
    let median = f64::from(skin[skin.len() / 2]);
    if median <= 0.0 {
        return None;
    }
    let limit = (dark_fraction * median) as f32;
    let dark: Vec<bool> = (0..bw * bh)
        .map(|i| {
            let (x, y) = (x0 + (i % bw) as u32, y0 + (i / bw) as u32);
            luma.get(x, y).is_some_and(|v| v < limit)
        })
        .collect();
    let mut seen = vec![false; bw * bh];
    let mut best: Option<Calyx> = None;
    let mut queue = VecDeque::new();
    for start in 0..bw * bh {
        if !dark[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        queue.push_back(start);
        let (mut b, mut n, mut sum) = ([u32::MAX, u32::MAX, 0, 0], 0u64, 0.0f64);
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % bw, i / bw);
            let (gx, gy) = (x0 + x as u32, y0 + y as u32);
            b = [b[0].min(gx), b[1].min(gy), b[2].max(gx), b[3].max(gy)];
            n += 1;
            sum += f64::from(luma.get(gx, gy).unwrap_or(0.0));
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx < 0 || yy < 0 || xx >= bw as i64 || yy >= bh as i64 {
                        continue;
                    }
                    let j = yy as usize * bw + xx as usize;
                    if dark[j] && !seen[j] {
                        seen[j] = true;
                        queue.push_back(j);
                    }
                }
            }
        }
        let fits = n >= min_px && (n as f64) <= max_area_fraction * fruit_area_px as f64;
        if fits && best.is_none_or(|c| n > c.area_px) {
            best = Some(Calyx {
                bounds: b,
                area_px: n,
                contrast: (1.0 - sum / n as f64 / median).clamp(0.0, 1.0),
            });
        }
    }
    best
}

/// Pixels around the coarse calyx box whose luminance is the surroundings' level.
const RING_PX: u32 = 2;

/// The calyx's pixels at its half-contrast edge: within `bounds` (the coarse blob's box,
/// `x0, y0, x1, y1` inclusive), the 8-connected pixels around the darkest one that are darker
/// than half-way between it and the surroundings, the lower quartile of a ring
/// [`RING_PX`] wide around `bounds`. Returns their box (inclusive); `None` for an empty box.
///
/// A pixel the calyx covers by more than half is nearer the calyx's level than the skin's, so
/// the half-way level separates the pixels a label counts from the mixed ones at its rim. The
/// ring's lower quartile is the skin next to the calyx: the ring also crosses bright sky or
/// leaves where the calyx sits at the fruit's outline. `gray` is the plain luminance (mixed
/// pixels are linear mixtures there, not in a contrast-stretched image).
#[must_use]
pub fn refine_calyx(gray: &ImageBuf<f32>, bounds: [u32; 4]) -> Option<[u32; 4]> {
    let [x0, y0, x1, y1] = bounds;
    let (w, h) = (gray.width(), gray.height());
    if x0 > x1 || y0 > y1 || x1 >= w || y1 >= h {
        return None;
    }
    let (rx0, ry0) = (x0.saturating_sub(RING_PX), y0.saturating_sub(RING_PX));
    let (rx1, ry1) = ((x1 + RING_PX).min(w - 1), (y1 + RING_PX).min(h - 1));
    let mut ring = Vec::new();
    let mut core: Option<(f32, u32, u32)> = None;
    for y in ry0..=ry1 {
        for x in rx0..=rx1 {
            let v = gray.get(x, y).unwrap_or(0.0);
            if (x0..=x1).contains(&x) && (y0..=y1).contains(&y) {
                if core.is_none_or(|(c, _, _)| v < c) {
                    core = Some((v, x, y));
                }
            } else {
                ring.push(v);
            }
        }
    }
    let (cv, cx, cy) = core?;
    if ring.is_empty() {
        return Some(bounds);
    }
    ring.sort_by(f32::total_cmp);
    let limit = 0.5 * (cv + ring[ring.len() / 4]);
    let bw = (x1 - x0 + 1) as usize;
    let idx = |x: u32, y: u32| (y - y0) as usize * bw + (x - x0) as usize;
    let mut seen = vec![false; bw * (y1 - y0 + 1) as usize];
    seen[idx(cx, cy)] = true;
    let mut queue = VecDeque::from([(cx, cy)]);
    let mut b = [cx, cy, cx, cy];
    while let Some((x, y)) = queue.pop_front() {
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        for yy in y.saturating_sub(1).max(y0)..=(y + 1).min(y1) {
            for xx in x.saturating_sub(1).max(x0)..=(x + 1).min(x1) {
                if !seen[idx(xx, yy)] && gray.get(xx, yy).is_some_and(|v| v < limit) {
                    seen[idx(xx, yy)] = true;
                    queue.push_back((xx, yy));
                }
            }
        }
    }
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_half_contrast_edge_drops_mixed_pixels_and_the_dark_limb() {
        // Skin of 40 with a calyx of 4 at x 10..=12, y 10..=13; a column of 25 (a third
        // covered) on its right, and a limb of 15 below that the coarse blob took in.
        let gray = ImageBuf::from_fn(30, 30, |x, y| {
            if (10..=12).contains(&x) && (10..=13).contains(&y) {
                4.0
            } else if x == 13 && (10..=13).contains(&y) {
                25.0
            } else if y >= 14 {
                15.0
            } else {
                40.0
            }
        });
        assert_eq!(refine_calyx(&gray, [9, 9, 14, 15]), Some([10, 10, 12, 13]));
        assert_eq!(refine_calyx(&gray, [9, 9, 40, 15]), None);
    }

    #[test]
    fn finds_the_dark_spot_and_not_noise() {
        // A fruit disk of luminance 40 with a 5 × 4 calyx of 5 at (23, 26), a single dark pixel
        // elsewhere.
        let luma = ImageBuf::from_fn(40, 40, |x, y| {
            if (21..26).contains(&x) && (24..28).contains(&y) {
                5.0
            } else if x == 12 && y == 14 {
                2.0
            } else {
                40.0
            }
        });
        let mask = ImageBuf::from_fn(40, 40, |x, y| {
            (f64::from(x) - 20.0).hypot(f64::from(y) - 20.0) <= 12.0
        });
        let c = find_calyx(&luma, &mask, [8, 8, 32, 32], 450, 0.4, 3, 0.2).unwrap();
        assert_eq!(c.bounds, [21, 24, 25, 27]);
        assert_eq!(c.area_px, 20);
        assert!((c.contrast - 0.875).abs() < 1e-6);
        let plain = ImageBuf::filled(40, 40, 40.0f32);
        assert!(find_calyx(&plain, &mask, [8, 8, 32, 32], 450, 0.4, 3, 0.2).is_none());
    }
}
