//! The order of work: two sweeps over the rows, one downward and one upward, each carrying the
//! paths that reach a row from the previous one. In the first half of its rows a sweep also runs
//! the two horizontal paths and stores the partial sums; in the second half it meets rows the
//! other sweep has already summed, adds its own paths and selects the disparities at once, while
//! the row is in cache. The two sweeps touch disjoint rows at every moment, so they run on two
//! threads with no locking, and the arithmetic (u16 sums of the same terms) is the same at any
//! thread count. Matching costs are made row by row from the census images; only the partial sums
//! (2 bytes per pixel and disparity) are held for the whole image.

use super::SgmConfig;
use super::aggregate::{HorizontalScratch, VerticalPaths, horizontal_row};
use super::cost::CostRows;
use super::path_step::PathCost;
use super::select::{RowOut, Selection, select_row};
use super::sum_volume::SumVolume;
use crate::image::ImageBuf;

/// One sweep's state.
struct Sweep<'a, T> {
    downward: bool,
    costs: CostRows<'a>,
    vertical: VerticalPaths<T>,
    horizontal: HorizontalScratch<T>,
    gray: &'a ImageBuf<u8>,
    config: &'a SgmConfig,
    /// The widest instruction set this CPU has (AVX2 where present): each row's work is
    /// compiled for it, and the integer arithmetic gives the same result on every set.
    arch: pulp::Arch,
}

impl<'a, T: PathCost> Sweep<'a, T> {
    fn new(
        downward: bool,
        census: (&'a ImageBuf<u64>, &'a ImageBuf<u64>),
        gray: &'a ImageBuf<u8>,
        config: &'a SgmConfig,
    ) -> Self {
        let w = gray.width() as usize;
        let nd = config.disparities();
        let r = config.subpixel_window_px as usize;
        Self {
            downward,
            costs: CostRows::new(
                census.0.as_slice(),
                census.1.as_slice(),
                w,
                config.min_disp_px as usize,
                nd,
                2 * r + 1,
            ),
            vertical: VerticalPaths::new(w, nd, config.paths),
            horizontal: HorizontalScratch::new(nd),
            gray,
            config,
            arch: pulp::Arch::new(),
        }
    }

    /// Gray pixels of row `y` and of the row the sweep came from.
    #[allow(clippy::cast_possible_truncation)] // rows of an ImageBuf fit u32
    fn gray_rows(&self, y: usize) -> (&'a [u8], &'a [u8]) {
        let h = self.gray.height() as usize;
        let prev = if self.downward {
            y.checked_sub(1)
        } else {
            Some(y + 1).filter(|&p| p < h)
        };
        let g = self.gray.row(y as u32);
        (g, prev.map_or(g, |p| self.gray.row(p as u32)))
    }

    /// First visit of row `y`: both horizontal paths and this sweep's, written to `sum`.
    fn first_visit(&mut self, y: usize, sum: &mut [u16]) {
        let arch = self.arch;
        arch.dispatch(Visit {
            sweep: self,
            y,
            sum,
            out: None,
        });
    }

    /// [`Self::first_visit`], inlined into each instruction set's version.
    #[inline(always)]
    fn first_visit_in(&mut self, y: usize, sum: &mut [u16]) {
        let (g, gp) = self.gray_rows(y);
        self.costs.ensure(y);
        let cost = self.costs.row(y);
        let nd = self.config.disparities();
        horizontal_row(cost, g, nd, self.config, &mut self.horizontal, sum);
        self.vertical.advance(cost, g, gp, self.config, sum);
    }

    /// Last visit of row `y`: this sweep's paths complete `sum`, then the row is selected.
    fn last_visit(&mut self, y: usize, sum: &mut [u16], out: RowOut<'_>) {
        let arch = self.arch;
        arch.dispatch(Visit {
            sweep: self,
            y,
            sum,
            out: Some(out),
        });
    }

    /// [`Self::last_visit`], inlined into each instruction set's version.
    #[inline(always)]
    fn last_visit_in(&mut self, y: usize, sum: &mut [u16], out: RowOut<'_>) {
        let (g, gp) = self.gray_rows(y);
        let h = self.gray.height() as usize;
        let r = self.config.subpixel_window_px as usize;
        let rows = y.saturating_sub(r)..(y + r + 1).min(h);
        for yy in rows.clone() {
            self.costs.ensure(yy);
        }
        self.vertical
            .advance(self.costs.row(y), g, gp, self.config, sum);
        let window: Vec<&[u8]> = rows.map(|yy| self.costs.row(yy)).collect();
        select_row(sum, &window, self.config, out);
    }
}

/// A row's visit as a unit of work for [`pulp::Arch::dispatch`]: `with_simd` is inlined into the
/// version compiled for the instruction set found, and everything it calls is too.
struct Visit<'v, 'a, 'o, T> {
    sweep: &'v mut Sweep<'a, T>,
    y: usize,
    sum: &'v mut [u16],
    /// `None`: the first visit; else the last, with the row's outputs.
    out: Option<RowOut<'o>>,
}

impl<T: PathCost> pulp::WithSimd for Visit<'_, '_, '_, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        match self.out {
            None => self.sweep.first_visit_in(self.y, self.sum),
            Some(out) => self.sweep.last_visit_in(self.y, self.sum, out),
        }
    }
}

/// Aggregates and selects both views' disparities of a rectified pair from its census images.
/// Path costs are held as u8 when the census bits plus P2 fit (the defaults: 62 + 160), else u16.
pub(super) fn sweep(
    census_left: &ImageBuf<u64>,
    census_right: &ImageBuf<u64>,
    gray: &ImageBuf<u8>,
    config: &SgmConfig,
) -> Selection {
    let bits = config.census_width_px * config.census_height_px - 1;
    if u32::from(config.p2) + bits <= u32::from(<u8 as PathCost>::MAX_COST) {
        sweep_in::<u8>(census_left, census_right, gray, config)
    } else {
        sweep_in::<u16>(census_left, census_right, gray, config)
    }
}

/// [`sweep`] with path costs stored as `T`.
pub(super) fn sweep_in<T: PathCost>(
    census_left: &ImageBuf<u64>,
    census_right: &ImageBuf<u64>,
    gray: &ImageBuf<u8>,
    config: &SgmConfig,
) -> Selection {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let nd = config.disparities();
    let mut sel = Selection::new(w * h);
    if w == 0 || h == 0 || nd == 0 {
        return sel;
    }
    let census = (census_left, census_right);
    let mut down = Sweep::<T>::new(true, census, gray, config);
    let mut up = Sweep::<T>::new(false, census, gray, config);
    let mut volume = SumVolume::zeroed(w * h * nd);
    let sum = volume.as_mut_slice();
    let mid = h / 2;
    let (top, bottom) = sum.split_at_mut(mid * w * nd);
    let mut top: Vec<&mut [u16]> = top.chunks_exact_mut(w * nd).collect();
    let mut bottom: Vec<&mut [u16]> = bottom.chunks_exact_mut(w * nd).collect();
    rayon::join(
        || {
            for (y, s) in top.iter_mut().enumerate() {
                down.first_visit(y, s);
            }
        },
        || {
            for (i, s) in bottom.iter_mut().enumerate().rev() {
                up.first_visit(mid + i, s);
            }
        },
    );
    let (out_top, out_bottom) = sel.split_rows(w, mid);
    rayon::join(
        || {
            for (i, (s, out)) in bottom.iter_mut().zip(out_bottom).enumerate() {
                down.last_visit(mid + i, s, out);
            }
        },
        || {
            for (y, (s, out)) in top.iter_mut().zip(out_top).enumerate().rev() {
                up.last_visit(y, s, out);
            }
        },
    );
    sel
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stereo::census;

    /// A textured pair with a step in disparity, 96×40.
    fn pair() -> (ImageBuf<u8>, ImageBuf<u8>) {
        let tex = |x: i64, y: i64| {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let v = ((x * 37 + y * 101) ^ (x * y * 7)).rem_euclid(251) as u8;
            v
        };
        let left = ImageBuf::from_fn(96, 40, |x, y| tex(i64::from(x), i64::from(y)));
        let right = ImageBuf::from_fn(96, 40, |x, y| {
            let d = if x > 50 { 9 } else { 4 };
            tex(i64::from(x) + d, i64::from(y))
        });
        (left, right)
    }

    #[test]
    fn u8_and_u16_path_costs_select_the_same() {
        let (left, right) = pair();
        let config = SgmConfig {
            max_disp_px: 24,
            ..SgmConfig::default()
        };
        let (cl, cr) = (census(&left, 9, 7), census(&right, 9, 7));
        let a = sweep_in::<u8>(&cl, &cr, &left, &config);
        let b = sweep_in::<u16>(&cl, &cr, &left, &config);
        let bits = |v: &[f32]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.left_px), bits(&b.left_px));
        assert_eq!(bits(&a.right_px), bits(&b.right_px));
        assert_eq!(a.confidence, b.confidence);
        assert!(a.left_px.iter().filter(|d| d.is_finite()).count() > 96 * 40 / 2);
    }
}
