//! Semi-global aggregation, one image row at a time: the two horizontal paths of a row, and the
//! vertical and diagonal paths that reach a row from the one before it (above in the downward
//! sweep, below in the upward one), keeping only that previous row of path costs.

use super::path_step::{PathCost, adapted_p2, step, step3};
use super::{PathCount, SgmConfig};

/// Scratch path costs for [`horizontal_row`]: the previous and current pixel's, and zeros.
pub(super) struct HorizontalScratch<T> {
    prev: Vec<T>,
    cur: Vec<T>,
    zero: Vec<T>,
}

impl<T: PathCost> HorizontalScratch<T> {
    /// Scratch for `nd` disparities.
    pub(super) fn new(nd: usize) -> Self {
        Self {
            prev: vec![T::PAD; nd + 2],
            cur: vec![T::PAD; nd + 2],
            zero: vec![T::ZERO; nd + 2],
        }
    }
}

/// The penalties of `config` in the path's storage type.
#[inline(always)]
fn penalties<T: PathCost>(config: &SgmConfig) -> (T, impl Fn(u8, u8) -> T) {
    let (p1, p2, s) = (config.p1, config.p2, config.p2_intensity_scale);
    (T::from_u16(p1), move |a, b| {
        T::from_u16(adapted_p2(p1, p2, s, a, b))
    })
}

/// Left-to-right and right-to-left paths of one row (`cost`: the row's matching costs, `gray`
/// its pixels); writes `sum` (the row's first contribution).
#[inline(always)]
pub(super) fn horizontal_row<T: PathCost>(
    cost: &[u8],
    gray: &[u8],
    nd: usize,
    config: &SgmConfig,
    scratch: &mut HorizontalScratch<T>,
    sum: &mut [u16],
) {
    let w = gray.len();
    if w == 0 {
        return;
    }
    let (p1, p2_at) = penalties::<T>(config);
    let HorizontalScratch { prev, cur, zero } = scratch;
    let px = |x: usize| x * nd..(x + 1) * nd;
    let p2 = p2_at(gray[0], gray[0]);
    let mut min = step::<T, false>(zero, T::ZERO, &cost[px(0)], p1, p2, prev, &mut sum[px(0)]);
    for x in 1..w {
        let p2 = p2_at(gray[x], gray[x - 1]);
        min = step::<T, false>(prev, min, &cost[px(x)], p1, p2, cur, &mut sum[px(x)]);
        std::mem::swap(prev, cur);
    }
    let last = px(w - 1);
    let mut min = step::<T, true>(
        zero,
        T::ZERO,
        &cost[last.clone()],
        p1,
        p2,
        prev,
        &mut sum[last],
    );
    for x in (0..w - 1).rev() {
        let p2 = p2_at(gray[x], gray[x + 1]);
        min = step::<T, true>(prev, min, &cost[px(x)], p1, p2, cur, &mut sum[px(x)]);
        std::mem::swap(prev, cur);
    }
}

/// Direction `j`'s predecessor at column `xp`: the previous row's path costs there, with their
/// minimum and the penalty across the step (`p2`), or zeros (with the constant P2, unused) where
/// the path starts (the first row, or a column outside the image).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn predecessor<'p, T: PathCost>(
    prev: &'p [T],
    prev_min: &[T],
    zero: &'p [T],
    first: bool,
    k: usize,
    stride: usize,
    j: usize,
    xp: usize,
    p2: impl FnOnce() -> T,
) -> (&'p [T], T, T) {
    if first || xp >= prev_min.len() / k {
        (zero, T::ZERO, T::ZERO)
    } else {
        let at = xp * k + j;
        (&prev[at * stride..(at + 1) * stride], prev_min[at], p2())
    }
}

/// The paths that reach a row from the previous row of a sweep: straight on and, with eight
/// paths, from the pixel one column to either side.
pub(super) struct VerticalPaths<T> {
    nd: usize,
    /// Directions: 1 (straight on) or 3 (from columns x + 1, x, x − 1 of the previous row).
    k: usize,
    /// Path costs of the previous and the current row: `[x][direction][1 + d + 1]`.
    prev: Vec<T>,
    cur: Vec<T>,
    prev_min: Vec<T>,
    cur_min: Vec<T>,
    /// A predecessor of zeros: a path starts from it.
    zero: Vec<T>,
    /// No row seen yet: the next row starts the paths.
    first: bool,
}

impl<T: PathCost> VerticalPaths<T> {
    /// Paths over rows of `width` pixels and `nd` disparities.
    pub(super) fn new(width: usize, nd: usize, paths: PathCount) -> Self {
        let k = match paths {
            PathCount::Four => 1,
            PathCount::Eight => 3,
        };
        Self {
            nd,
            k,
            prev: vec![T::PAD; width * k * (nd + 2)],
            cur: vec![T::PAD; width * k * (nd + 2)],
            prev_min: vec![T::ZERO; width * k],
            cur_min: vec![T::ZERO; width * k],
            zero: vec![T::ZERO; nd + 2],
            first: true,
        }
    }

    /// Advances the paths into a row (`cost` its matching costs, `gray` its pixels, `gray_prev`
    /// the previous row's) and adds their costs to `sum`.
    #[inline(always)]
    pub(super) fn advance(
        &mut self,
        cost: &[u8],
        gray: &[u8],
        gray_prev: &[u8],
        config: &SgmConfig,
        sum: &mut [u16],
    ) {
        let (nd, k, stride) = (self.nd, self.k, self.nd + 2);
        let (p1, p2_at) = penalties::<T>(config);
        let (prev, prev_min, zero, first) = (&self.prev, &self.prev_min, &self.zero, self.first);
        let from = |j: usize, x: usize, xp: usize| {
            predecessor(prev, prev_min, zero, first, k, stride, j, xp, || {
                p2_at(gray[x], gray_prev[xp])
            })
        };
        for (x, ((srow_px, c), (out, out_min))) in sum
            .chunks_exact_mut(nd)
            .zip(cost.chunks_exact(nd))
            .zip(
                self.cur
                    .chunks_exact_mut(k * stride)
                    .zip(self.cur_min.chunks_exact_mut(k)),
            )
            .enumerate()
        {
            if k == 3 {
                let (pa, ma, p2a) = from(0, x, x + 1);
                let (pb, mb, p2b) = from(1, x, x);
                let (pc, mc, p2c) = from(2, x, x.wrapping_sub(1));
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
            } else {
                let (pb, mb, p2b) = from(0, x, x);
                out_min[0] = step::<T, true>(pb, mb, c, p1, p2b, out, srow_px);
            }
        }
        std::mem::swap(&mut self.prev, &mut self.cur);
        std::mem::swap(&mut self.prev_min, &mut self.cur_min);
        self.first = false;
    }
}
