//! The calyx of a fruit: seen from below, the small dark blob inside the fruit's outline, far
//! darker than the skin around it (paper 001's calyx boxes, the point a picker aims for).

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

#[cfg(test)]
mod tests {
    use super::*;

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
