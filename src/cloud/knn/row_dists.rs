//! A query's squared distances to runs of consecutive tree points, compiled for the
//! instruction set found: the same IEEE operations in every lane (no fused multiply-add), so
//! the same values as the scalar loop on any CPU.

use super::Dist2;

/// One member's distances as a unit of work for [`pulp::Arch::dispatch`]; returns how many
/// are at or below `t`.
pub(super) struct RowDists<'a, D: Dist2> {
    pub(super) p: &'a [f32; 3],
    /// Point ranges (tree positions) to read.
    pub(super) rows: &'a [(usize, usize)],
    pub(super) xs: &'a [f32],
    pub(super) ys: &'a [f32],
    pub(super) zs: &'a [f32],
    pub(super) t: D::Out,
    /// Cleared, then the distances, range after range.
    pub(super) out: &'a mut Vec<D::Out>,
}

impl<D: Dist2> pulp::WithSimd for RowDists<'_, D> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
        self.out.clear();
        let mut within = 0usize;
        for &(a, b) in self.rows {
            let (Some(xs), Some(ys), Some(zs)) =
                (self.xs.get(a..b), self.ys.get(a..b), self.zs.get(a..b))
            else {
                continue;
            };
            let at = self.out.len();
            self.out.resize(at + xs.len(), D::ZERO);
            let dst = self.out.get_mut(at..).unwrap_or_default();
            for (((o, &x), &y), &z) in dst.iter_mut().zip(xs).zip(ys).zip(zs) {
                let v = D::dist2(self.p, &[x, y, z]);
                within += usize::from(v <= self.t);
                *o = v;
            }
        }
        within
    }
}
