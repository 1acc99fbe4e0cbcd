//! A query's squared distances to runs of consecutive tree points, compiled for the
//! instruction set found: the same IEEE operations in every lane (no fused multiply-add), so
//! the same values as the scalar loop on any CPU.

use super::Dist2;

/// One query's distances as a unit of work for [`pulp::Arch::dispatch`].
pub(super) struct RowDists<'a, D: Dist2> {
    pub(super) p: &'a [f32; 3],
    /// Point ranges (tree positions) to read.
    pub(super) rows: &'a [(usize, usize)],
    pub(super) xs: &'a [f32],
    pub(super) ys: &'a [f32],
    pub(super) zs: &'a [f32],
    /// Cleared, then the distances, range after range.
    pub(super) out: &'a mut Vec<D::Out>,
}

impl<D: Dist2> pulp::WithSimd for RowDists<'_, D> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.out.clear();
        for &(a, b) in self.rows {
            let (Some(xs), Some(ys), Some(zs)) =
                (self.xs.get(a..b), self.ys.get(a..b), self.zs.get(a..b))
            else {
                continue;
            };
            // Extended from a zip of slices: written in place, no zero fill first.
            self.out.extend(
                xs.iter()
                    .zip(ys)
                    .zip(zs)
                    .map(|((&x, &y), &z)| D::dist2(self.p, &[x, y, z])),
            );
        }
    }
}
