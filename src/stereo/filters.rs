//! Post-filters on a disparity map (NaN = none): the speckle filter (small connected regions of
//! similar disparity are removed, as OpenCV's `filterSpeckles`), a 3×3 median over valid
//! pixels, and the optional row fill.

use rayon::prelude::*;

/// Removes connected regions (4-neighbours whose disparities differ by at most `range_px`)
/// smaller than `min_region_px`; returns how many pixels it removed. Regions are grown in
/// scan order, so the result does not depend on the thread count.
pub(super) fn remove_speckles(
    disp: &mut [f32],
    w: usize,
    h: usize,
    min_region_px: u32,
    range_px: f32,
) -> usize {
    if min_region_px == 0 || w == 0 {
        return 0;
    }
    let n = w * h;
    // Set at allocation (not calloc's zero pages, which fault twice: on the first read and the
    // first write, the second with a TLB flush on every core).
    let mut unvisited = vec![true; n];
    let mut stack = Vec::new();
    let mut region = Vec::new();
    let mut removed = 0;
    for start in 0..n {
        if !unvisited[start] || disp[start].is_nan() {
            continue;
        }
        region.clear();
        stack.push(start);
        unvisited[start] = false;
        while let Some(p) = stack.pop() {
            region.push(p);
            let (x, y) = (p % w, p / w);
            let d = disp[p];
            let mut visit = |q: usize| {
                if unvisited[q] && !disp[q].is_nan() && (disp[q] - d).abs() <= range_px {
                    unvisited[q] = false;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        if region.len() < min_region_px as usize {
            for &p in &region {
                disp[p] = f32::NAN;
            }
            removed += region.len();
        }
    }
    removed
}

/// The 3×3 median of the valid pixels around each valid pixel (invalid ones stay invalid).
pub(super) fn median3(disp: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = vec![f32::NAN; disp.len()];
    if w == 0 {
        return out;
    }
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let mut vals = [0f32; 9];
        for (x, o) in row.iter_mut().enumerate() {
            if disp[y * w + x].is_nan() {
                continue;
            }
            let mut k = 0;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    let v = disp[yy * w + xx];
                    if !v.is_nan() {
                        vals[k] = v;
                        k += 1;
                    }
                }
            }
            let vals = &mut vals[..k];
            vals.sort_unstable_by(f32::total_cmp);
            *o = if k % 2 == 1 {
                vals[k / 2]
            } else {
                0.5 * (vals[k / 2 - 1] + vals[k / 2])
            };
        }
    });
    out
}

/// Fills each invalid pixel with the smaller (farther) of the nearest valid disparities to its
/// left and right in the row, or the one there is (rows without any stay invalid).
pub(super) fn fill_rows(disp: &mut [f32], w: usize) {
    if w == 0 {
        return;
    }
    disp.par_chunks_mut(w).for_each(|row| {
        let mut from_left = vec![f32::NAN; w];
        let mut last = f32::NAN;
        for (x, &v) in row.iter().enumerate() {
            if !v.is_nan() {
                last = v;
            }
            from_left[x] = last;
        }
        let mut last = f32::NAN;
        for x in (0..w).rev() {
            let v = row[x];
            if v.is_nan() {
                let l = from_left[x];
                row[x] = match (l.is_nan(), last.is_nan()) {
                    (false, false) => l.min(last),
                    (false, true) => l,
                    (true, _) => last,
                };
            } else {
                last = v;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speckles_go_and_large_regions_stay() {
        // 6×3: a 2-pixel island of 40 px inside a plane of 10 px.
        let mut d = vec![10.0f32; 18];
        d[7] = 40.0;
        d[8] = 40.5;
        let removed = remove_speckles(&mut d, 6, 3, 3, 1.0);
        assert_eq!(removed, 2);
        assert!(d[7].is_nan() && d[8].is_nan());
        assert_eq!(d.iter().filter(|v| !v.is_nan()).count(), 16);
    }

    #[test]
    fn fill_takes_the_background_side() {
        let mut d = vec![5.0, f32::NAN, f32::NAN, 9.0, f32::NAN];
        fill_rows(&mut d, 5);
        assert_eq!(d, vec![5.0, 5.0, 5.0, 9.0, 9.0]);
    }
}
