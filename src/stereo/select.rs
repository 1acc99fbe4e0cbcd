//! Winner-take-all on the aggregated costs: the left disparity with its sub-pixel refinement,
//! uniqueness and confidence, the right disparity read from the same volume (the right pixel
//! `xr` at disparity `d` is the left pixel `xr + d`), and the left–right check.

use super::{SgmConfig, Subpixel};

/// Why a pixel was left without a disparity by the selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Reject {
    /// Kept.
    None,
    /// Its best match lies outside the right image.
    Border,
    /// Another disparity more than 1 px away was nearly as good.
    Ambiguous,
    /// The right image's disparity at its match disagrees.
    LeftRight,
}

/// The selected disparities of both views (NaN: none) and the left view's confidence.
pub(super) struct Selection {
    pub left_px: Vec<f32>,
    pub right_px: Vec<f32>,
    pub confidence: Vec<u8>,
    pub reject: Vec<Reject>,
}

/// The refined offset of the minimum at `c0` between neighbours `cm` (d − 1) and `cp` (d + 1).
#[inline(always)]
fn subpixel_offset(kind: Subpixel, cm: u16, c0: u16, cp: u16) -> f32 {
    let (cm, c0, cp) = (f32::from(cm), f32::from(c0), f32::from(cp));
    match kind {
        Subpixel::None => 0.0,
        Subpixel::Parabola => {
            let den = cm - 2.0 * c0 + cp;
            if den > 0.0 {
                (cm - cp) / (2.0 * den)
            } else {
                0.0
            }
        }
        Subpixel::Equiangular => {
            let den = cm.max(cp) - c0;
            if den > 0.0 {
                (cm - cp) / (2.0 * den)
            } else {
                0.0
            }
        }
    }
}

/// Index of the first smallest value (a vectorised minimum, then its first position).
#[inline(always)]
fn argmin(s: &[u16]) -> (usize, u16) {
    const LANES: usize = 16;
    let m = s.iter().copied().min().unwrap_or(u16::MAX);
    for (i, chunk) in s.chunks(LANES).enumerate() {
        if chunk.iter().fold(false, |any, &v| any | (v == m)) {
            return (
                i * LANES + chunk.iter().position(|&v| v == m).unwrap_or(0),
                m,
            );
        }
    }
    (0, m)
}

/// The matching costs at disparities `b − 1`, `b`, `b + 1` summed over the window rows
/// (`window`, already clipped to the image) and the columns within `r` of `x` (clipped to the
/// `w` columns).
#[inline(always)]
fn window_costs(
    window: &[&[u8]],
    w: usize,
    nd: usize,
    x: usize,
    b: usize,
    r: usize,
) -> (u16, u16, u16) {
    let (mut cm, mut c0, mut cp) = (0u32, 0u32, 0u32);
    let (lo, hi) = (x.saturating_sub(r), (x + r + 1).min(w));
    for row in window {
        for xx in lo..hi {
            let at = xx * nd + b;
            cm += u32::from(row[at - 1]);
            c0 += u32::from(row[at]);
            cp += u32::from(row[at + 1]);
        }
    }
    let c = |v: u32| u16::try_from(v).unwrap_or(u16::MAX);
    (c(cm), c(c0), c(cp))
}

/// One row's share of the outputs.
pub(super) struct RowOut<'a> {
    pub left: &'a mut [f32],
    pub right: &'a mut [f32],
    pub confidence: &'a mut [u8],
    pub reject: &'a mut [Reject],
}

impl Selection {
    /// Outputs for `n` pixels, none selected yet.
    pub(super) fn new(n: usize) -> Self {
        Self {
            left_px: vec![f32::NAN; n],
            right_px: vec![f32::NAN; n],
            confidence: vec![0; n],
            reject: vec![Reject::None; n],
        }
    }

    /// The outputs as rows of `w` pixels, split before row `mid`.
    pub(super) fn split_rows(
        &mut self,
        w: usize,
        mid: usize,
    ) -> (Vec<RowOut<'_>>, Vec<RowOut<'_>>) {
        let at = (mid * w).min(self.left_px.len());
        let (l0, l1) = self.left_px.split_at_mut(at);
        let (r0, r1) = self.right_px.split_at_mut(at);
        let (c0, c1) = self.confidence.split_at_mut(at);
        let (j0, j1) = self.reject.split_at_mut(at);
        (row_outs(w, l0, r0, c0, j0), row_outs(w, l1, r1, c1, j1))
    }
}

/// Output slices cut into rows of `w` pixels.
fn row_outs<'a>(
    w: usize,
    left: &'a mut [f32],
    right: &'a mut [f32],
    confidence: &'a mut [u8],
    reject: &'a mut [Reject],
) -> Vec<RowOut<'a>> {
    left.chunks_mut(w)
        .zip(right.chunks_mut(w))
        .zip(confidence.chunks_mut(w))
        .zip(reject.chunks_mut(w))
        .map(|(((left, right), confidence), reject)| RowOut {
            left,
            right,
            confidence,
            reject,
        })
        .collect()
}

/// Selects both views' disparities of one row from its aggregated costs `sum`
/// (`[x · D + d]`); `window` holds the matching-cost rows around it for the sub-pixel fit.
#[inline(always)]
pub(super) fn select_row(sum: &[u16], window: &[&[u8]], config: &SgmConfig, out: RowOut<'_>) {
    let RowOut {
        left,
        right,
        confidence: conf,
        reject,
    } = out;
    let w = left.len();
    let r = config.subpixel_window_px as usize;
    let nd = config.disparities();
    let min_d = config.min_disp_px as usize;
    let u = u32::from(config.uniqueness_pct);
    let srow = sum;
    let at = |x: usize, d: usize| srow[x * nd + d];
    // Right view: right pixel xr matches left pixel xr + min_d + d. Each left pixel offers its
    // costs to the right pixels x − min_d − d; indexed from the right end (j = w − 1 − xr) that
    // run is ascending in d, so the loop vectorises. Keys `cost << 16 | d`: their minimum is the
    // smallest cost at the smallest d.
    let mut right_key = vec![u32::MAX; w];
    for x in min_d..w {
        let s = &srow[x * nd..(x + 1) * nd];
        let inside = (x - min_d + 1).min(nd);
        let j0 = w - 1 - (x - min_d);
        for (d, (k, &v)) in right_key[j0..j0 + inside]
            .iter_mut()
            .zip(&s[..inside])
            .enumerate()
        {
            #[allow(clippy::cast_possible_truncation)] // d < nd ≤ u16::MAX
            let key = (u32::from(v) << 16) | d as u32;
            *k = (*k).min(key);
        }
    }
    let right_int: Vec<usize> = (0..w)
        .map(|xr| match right_key[w - 1 - xr] {
            u32::MAX => usize::MAX,
            k => (k & 0xFFFF) as usize,
        })
        .collect();
    let mut left_int = vec![usize::MAX; w];
    for x in 0..w {
        let s = &srow[x * nd..(x + 1) * nd];
        let (b, m) = argmin(s);
        left_int[x] = b;
        let d_int = min_d + b;
        if d_int > x {
            reject[x] = Reject::Border;
            continue;
        }
        let below = s[..b.saturating_sub(1)].iter().copied().min();
        let above = s.get(b + 2..).and_then(|t| t.iter().copied().min());
        let second = match (below, above) {
            (Some(a), Some(c)) => Some(a.min(c)),
            (a, c) => a.or(c),
        };
        if let Some(second) = second {
            let (s2, m) = (u32::from(second), u32::from(m));
            if s2 * (100 - u) < m * 100 {
                reject[x] = Reject::Ambiguous;
                continue;
            }
            #[allow(clippy::cast_possible_truncation)] // ≤ 255
            let c = (255 * (s2 - m)).checked_div(s2).unwrap_or(0) as u8;
            conf[x] = c;
        } else {
            conf[x] = 255;
        }
        if config.lr_max_diff_px >= 0 {
            let rb = right_int[x - d_int];
            #[allow(clippy::cast_possible_wrap)]
            let diff = (rb as isize - b as isize).unsigned_abs();
            #[allow(clippy::cast_sign_loss)]
            if rb == usize::MAX || diff > config.lr_max_diff_px as usize {
                reject[x] = Reject::LeftRight;
                conf[x] = 0;
                continue;
            }
        }
        let off = if b > 0 && b + 1 < nd {
            if r > 0 {
                let (cm, c0, cp) = window_costs(window, w, nd, x, b, r);
                subpixel_offset(config.subpixel, cm, c0, cp)
            } else {
                subpixel_offset(config.subpixel, s[b - 1], m, s[b + 1])
            }
        } else {
            0.0
        };
        #[allow(clippy::cast_precision_loss)]
        let d = d_int as f32 + off;
        left[x] = d;
    }
    for xr in 0..w {
        let b = right_int[xr];
        if b == usize::MAX {
            continue;
        }
        let x = xr + min_d + b;
        if config.lr_max_diff_px >= 0 {
            #[allow(clippy::cast_possible_wrap)]
            let diff = (left_int[x] as isize - b as isize).unsigned_abs();
            #[allow(clippy::cast_sign_loss)]
            if diff > config.lr_max_diff_px as usize {
                continue;
            }
        }
        let off = if b > 0 && b + 1 < nd && x + 1 < w {
            subpixel_offset(
                config.subpixel,
                at(x - 1, b - 1),
                at(x, b),
                at(x + 1, b + 1),
            )
        } else {
            0.0
        };
        #[allow(clippy::cast_precision_loss)]
        let d = (min_d + b) as f32 + off;
        right[xr] = d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_fits_find_the_minimum_of_their_model() {
        // Costs of |d − 0.25| sampled at −1, 0, 1 (a V): equiangular recovers 0.25 exactly.
        let v = |d: f32| ((d - 0.25).abs() * 100.0) as u16;
        let off = subpixel_offset(Subpixel::Equiangular, v(-1.0), v(0.0), v(1.0));
        assert!((off - 0.25).abs() < 1e-6, "{off}");
        // (d − 0.25)² sampled the same way: the parabola recovers it.
        let q = |d: f32| ((d - 0.25) * (d - 0.25) * 160.0) as u16;
        let off = subpixel_offset(Subpixel::Parabola, q(-1.0), q(0.0), q(1.0));
        assert!((off - 0.25).abs() < 1e-2, "{off}");
    }
}
