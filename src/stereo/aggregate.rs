//! Semi-global aggregation, one image row at a time: the two horizontal paths of a row, and the
//! vertical and diagonal paths that reach a row from the one before it (above in the downward
//! sweep, below in the upward one), keeping only that previous row of path costs.

use super::path_step::{PAD, adapted_p2, start, step, step3};
use super::{PathCount, SgmConfig};

/// Left-to-right and right-to-left paths of one row (`cost`: the row's matching costs, `gray`
/// its pixels); writes `sum` (the row's first contribution).
pub(super) fn horizontal_row(
    cost: &[u8],
    gray: &[u8],
    nd: usize,
    config: &SgmConfig,
    scratch: &mut [Vec<u16>; 2],
    sum: &mut [u16],
) {
    let w = gray.len();
    if w == 0 {
        return;
    }
    let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
    let [prev, cur] = scratch;
    let px = |x: usize| x * nd..(x + 1) * nd;
    let mut min = start::<false>(&cost[px(0)], prev, &mut sum[px(0)]);
    for x in 1..w {
        let p2x = adapted_p2(p1, p2, s, gray[x], gray[x - 1]);
        min = step::<false>(prev, min, &cost[px(x)], p1, p2x, cur, &mut sum[px(x)]);
        std::mem::swap(prev, cur);
    }
    let mut min = start::<true>(&cost[px(w - 1)], prev, &mut sum[px(w - 1)]);
    for x in (0..w - 1).rev() {
        let p2x = adapted_p2(p1, p2, s, gray[x], gray[x + 1]);
        min = step::<true>(prev, min, &cost[px(x)], p1, p2x, cur, &mut sum[px(x)]);
        std::mem::swap(prev, cur);
    }
}

/// Two rows of scratch path costs for [`horizontal_row`].
pub(super) fn horizontal_scratch(nd: usize) -> [Vec<u16>; 2] {
    [vec![PAD; nd + 2], vec![PAD; nd + 2]]
}

/// The paths that reach a row from the previous row of a sweep: straight on and, with eight
/// paths, from the pixel one column to either side.
pub(super) struct VerticalPaths {
    nd: usize,
    /// Column offsets of the predecessor: the path comes from `x − dx` in the previous row.
    dxs: &'static [isize],
    /// Path costs of the previous and the current row: `[x][direction][1 + d + 1]`.
    prev: Vec<u16>,
    cur: Vec<u16>,
    prev_min: Vec<u16>,
    cur_min: Vec<u16>,
    /// No row seen yet: the next row starts the paths.
    first: bool,
}

impl VerticalPaths {
    /// Paths over rows of `width` pixels and `nd` disparities.
    pub(super) fn new(width: usize, nd: usize, paths: PathCount) -> Self {
        let dxs: &'static [isize] = match paths {
            PathCount::Four => &[0],
            PathCount::Eight => &[-1, 0, 1],
        };
        let k = dxs.len();
        Self {
            nd,
            dxs,
            prev: vec![PAD; width * k * (nd + 2)],
            cur: vec![PAD; width * k * (nd + 2)],
            prev_min: vec![0; width * k],
            cur_min: vec![0; width * k],
            first: true,
        }
    }

    /// [`Self::advance`] for the three paths of eight-path matching, fused per pixel.
    fn advance3(
        &mut self,
        cost: &[u8],
        gray: &[u8],
        gray_prev: &[u8],
        config: &SgmConfig,
        sum: &mut [u16],
    ) {
        let (nd, stride) = (self.nd, self.nd + 2);
        let w = gray.len();
        let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
        let zero = vec![0u16; stride];
        let (prev, prev_min) = (&self.prev, &self.prev_min);
        for (x, ((srow_px, c), (out, out_min))) in sum
            .chunks_exact_mut(nd)
            .zip(cost.chunks_exact(nd))
            .zip(
                self.cur
                    .chunks_exact_mut(3 * stride)
                    .zip(self.cur_min.chunks_exact_mut(3)),
            )
            .enumerate()
        {
            // Direction j comes from column x − dx_j, dx = (−1, 0, 1).
            let from = |j: usize, xp: usize| -> (&[u16], u16, u16) {
                if self.first || xp >= w {
                    (&zero, 0, p2)
                } else {
                    let at = xp * 3 + j;
                    (
                        &prev[at * stride..(at + 1) * stride],
                        prev_min[at],
                        adapted_p2(p1, p2, s, gray[x], gray_prev[xp]),
                    )
                }
            };
            let (pa, ma, p2a) = from(0, x + 1);
            let (pb, mb, p2b) = from(1, x);
            let (pc, mc, p2c) = from(2, x.wrapping_sub(1));
            let (oa, rest) = out.split_at_mut(stride);
            let (ob, oc) = rest.split_at_mut(stride);
            let m = step3(
                [pa, pb, pc],
                [ma, mb, mc],
                c,
                p1,
                [p2a, p2b, p2c],
                [oa, ob, oc],
                srow_px,
            );
            out_min.copy_from_slice(&m);
        }
    }

    /// Advances the paths into a row (`cost` its matching costs, `gray` its pixels, `gray_prev`
    /// the previous row's) and adds their costs to `sum`.
    pub(super) fn advance(
        &mut self,
        cost: &[u8],
        gray: &[u8],
        gray_prev: &[u8],
        config: &SgmConfig,
        sum: &mut [u16],
    ) {
        let (nd, k, stride) = (self.nd, self.dxs.len(), self.nd + 2);
        let w = gray.len();
        let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
        if k == 3 {
            self.advance3(cost, gray, gray_prev, config, sum);
        } else {
            for (x, (srow_px, c)) in sum
                .chunks_exact_mut(nd)
                .zip(cost.chunks_exact(nd))
                .enumerate()
            {
                for (j, &dx) in self.dxs.iter().enumerate() {
                    let at_cur = x * k + j;
                    let out = &mut self.cur[at_cur * stride..(at_cur + 1) * stride];
                    let xp = x.wrapping_add_signed(-dx);
                    self.cur_min[at_cur] = if self.first || xp >= w {
                        start::<true>(c, out, srow_px)
                    } else {
                        let at = xp * k + j;
                        let p2x = adapted_p2(p1, p2, s, gray[x], gray_prev[xp]);
                        step::<true>(
                            &self.prev[at * stride..(at + 1) * stride],
                            self.prev_min[at],
                            c,
                            p1,
                            p2x,
                            out,
                            srow_px,
                        )
                    };
                }
            }
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
        std::mem::swap(&mut self.prev_min, &mut self.cur_min);
        self.first = false;
    }
}
