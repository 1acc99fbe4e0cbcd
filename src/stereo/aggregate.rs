//! Semi-global aggregation: the sum over 4 or 8 directions of the path costs, into one u16
//! volume. No per-path volume is kept: the horizontal paths run row by row (rows in parallel),
//! the vertical and diagonal ones in one pass down and one pass up, each keeping only the
//! previous row of path costs (pixels of a row in parallel).

use rayon::prelude::*;

use super::path_step::{PAD, adapted_p2, start, step};
use super::{PathCount, SgmConfig};
use crate::image::ImageBuf;

/// Pixels per parallel task in the row passes: enough work per task (32 × D × 3 cells) to
/// outweigh rayon's scheduling, small enough to balance over cores.
const CHUNK_PX: usize = 32;

/// The aggregated cost volume (`[(y · width + x) · D + d]`, D = `disparities`) of `cost`.
pub(super) fn aggregate(
    cost: &[u8],
    gray: &ImageBuf<u8>,
    disparities: usize,
    config: &SgmConfig,
) -> Vec<u16> {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let mut sum = vec![0u16; cost.len()];
    if w == 0 || h == 0 {
        return sum;
    }
    horizontal(cost, gray, disparities, config, &mut sum);
    let dxs: &[isize] = match config.paths {
        PathCount::Four => &[0],
        PathCount::Eight => &[-1, 0, 1],
    };
    vertical(cost, gray, disparities, config, dxs, false, &mut sum);
    vertical(cost, gray, disparities, config, dxs, true, &mut sum);
    sum
}

/// Left-to-right and right-to-left paths; writes `sum` (the first contribution).
fn horizontal(cost: &[u8], gray: &ImageBuf<u8>, nd: usize, config: &SgmConfig, sum: &mut [u16]) {
    let w = gray.width() as usize;
    let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
    sum.par_chunks_mut(w * nd)
        .zip(cost.par_chunks(w * nd))
        .enumerate()
        .for_each(|(y, (srow, crow))| {
            #[allow(clippy::cast_possible_truncation)]
            let g = gray.row(y as u32);
            let mut prev = vec![PAD; nd + 2];
            let mut cur = vec![PAD; nd + 2];
            let px = |x: usize| x * nd..(x + 1) * nd;
            let mut min = start::<false>(&crow[px(0)], &mut prev, &mut srow[px(0)]);
            for x in 1..w {
                let p2x = adapted_p2(p1, p2, s, g[x], g[x - 1]);
                min = step::<false>(
                    &prev,
                    min,
                    &crow[px(x)],
                    p1,
                    p2x,
                    &mut cur,
                    &mut srow[px(x)],
                );
                std::mem::swap(&mut prev, &mut cur);
            }
            let mut min = start::<true>(&crow[px(w - 1)], &mut prev, &mut srow[px(w - 1)]);
            for x in (0..w - 1).rev() {
                let p2x = adapted_p2(p1, p2, s, g[x], g[x + 1]);
                min = step::<true>(
                    &prev,
                    min,
                    &crow[px(x)],
                    p1,
                    p2x,
                    &mut cur,
                    &mut srow[px(x)],
                );
                std::mem::swap(&mut prev, &mut cur);
            }
        });
}

/// The paths that come from the row above (`upward` false: top to bottom) or below, from the
/// pixel `dx` columns to the left for each `dx` in `dxs`; adds to `sum`.
fn vertical(
    cost: &[u8],
    gray: &ImageBuf<u8>,
    nd: usize,
    config: &SgmConfig,
    dxs: &[isize],
    upward: bool,
    sum: &mut [u16],
) {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
    let k = dxs.len();
    let stride = nd + 2;
    // Path costs of the previous and the current row: [x][direction][1 + d + 1].
    let mut prev = vec![PAD; w * k * stride];
    let mut cur = vec![PAD; w * k * stride];
    let mut prev_min = vec![0u16; w * k];
    let mut cur_min = vec![0u16; w * k];
    let rows: Box<dyn Iterator<Item = usize>> = if upward {
        Box::new((0..h).rev())
    } else {
        Box::new(0..h)
    };
    let mut first = true;
    for y in rows {
        let yp = if upward { y + 1 } else { y.wrapping_sub(1) };
        #[allow(clippy::cast_possible_truncation)]
        let g = gray.row(y as u32);
        #[allow(clippy::cast_possible_truncation)]
        let gp = if first { g } else { gray.row(yp as u32) };
        let crow = &cost[y * w * nd..(y + 1) * w * nd];
        let srow = &mut sum[y * w * nd..(y + 1) * w * nd];
        let (prev_ref, prev_min_ref) = (&prev, &prev_min);
        cur.par_chunks_mut(CHUNK_PX * k * stride)
            .zip(cur_min.par_chunks_mut(CHUNK_PX * k))
            .zip(srow.par_chunks_mut(CHUNK_PX * nd))
            .enumerate()
            .for_each(|(chunk, ((cur, cur_min), srow))| {
                let x0 = chunk * CHUNK_PX;
                for (i, srow_px) in srow.chunks_exact_mut(nd).enumerate() {
                    let x = x0 + i;
                    let c = &crow[x * nd..(x + 1) * nd];
                    for (j, &dx) in dxs.iter().enumerate() {
                        let out = &mut cur[(i * k + j) * stride..(i * k + j + 1) * stride];
                        let xp = x.wrapping_add_signed(-dx);
                        cur_min[i * k + j] = if first || xp >= w {
                            start::<true>(c, out, srow_px)
                        } else {
                            let at = xp * k + j;
                            let p2x = adapted_p2(p1, p2, s, g[x], gp[xp]);
                            step::<true>(
                                &prev_ref[at * stride..(at + 1) * stride],
                                prev_min_ref[at],
                                c,
                                p1,
                                p2x,
                                out,
                                srow_px,
                            )
                        };
                    }
                }
            });
        std::mem::swap(&mut prev, &mut cur);
        std::mem::swap(&mut prev_min, &mut cur_min);
        first = false;
    }
}
