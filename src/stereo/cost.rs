//! Matching costs: the Hamming distance between a left pixel's census bits and those of the
//! right pixel `d` columns to its left, one byte per pixel and disparity, made one row at a time
//! (the matcher never holds the whole cost volume).

/// One row of the cost volume, laid out `[x · disparities + d]`, `d` counted from the smallest
/// disparity searched. Where `x − d` leaves the image the right image's first column stands in;
/// such disparities cannot win the left–right check anyway.
#[inline(always)]
pub(super) fn cost_row(left: &[u64], right: &[u64], min_disp: usize, nd: usize, out: &mut [u8]) {
    for (x, (out, &l)) in out.chunks_exact_mut(nd).zip(left).enumerate() {
        // Disparities whose right pixel is inside: d ≤ x − min_disp.
        let inside = (x + 1).saturating_sub(min_disp).min(nd);
        if inside > 0 {
            let hi = x - min_disp; // right column of d = 0
            let right_cols = &right[hi + 1 - inside..=hi];
            for (o, &r) in out[..inside].iter_mut().zip(right_cols.iter().rev()) {
                #[allow(clippy::cast_possible_truncation)]
                let bits = (l ^ r).count_ones() as u8;
                *o = bits;
            }
        }
        #[allow(clippy::cast_possible_truncation)]
        let edge = (l ^ right[0]).count_ones() as u8;
        out[inside..].fill(edge);
    }
}

/// The cost rows a sweep needs, kept in a ring of `capacity` rows: a row is made when first asked
/// for and dropped when a row `capacity` further on takes its slot.
pub(super) struct CostRows<'a> {
    left: &'a [u64],
    right: &'a [u64],
    width: usize,
    min_disp: usize,
    nd: usize,
    rows: Vec<Vec<u8>>,
    held: Vec<usize>,
}

impl<'a> CostRows<'a> {
    /// A ring over census images laid out row-major, `width` pixels per row.
    pub(super) fn new(
        left: &'a [u64],
        right: &'a [u64],
        width: usize,
        min_disp: usize,
        nd: usize,
        capacity: usize,
    ) -> Self {
        Self {
            left,
            right,
            width,
            min_disp,
            nd,
            rows: vec![vec![0; width * nd]; capacity.max(1)],
            held: vec![usize::MAX; capacity.max(1)],
        }
    }

    /// Makes row `y` present (rows asked for together must be fewer than the capacity).
    #[inline(always)]
    pub(super) fn ensure(&mut self, y: usize) {
        let slot = y % self.rows.len();
        if self.held[slot] != y {
            let at = y * self.width..(y + 1) * self.width;
            cost_row(
                &self.left[at.clone()],
                &self.right[at],
                self.min_disp,
                self.nd,
                &mut self.rows[slot],
            );
            self.held[slot] = y;
        }
    }

    /// Row `y`, made earlier by [`Self::ensure`] (an empty slice where it was not).
    pub(super) fn row(&self, y: usize) -> &[u8] {
        let slot = y % self.rows.len();
        if self.held[slot] == y {
            &self.rows[slot]
        } else {
            &[]
        }
    }
}
