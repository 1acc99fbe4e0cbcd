//! A query's squared distances to the points of some leaves, compiled for the instruction set
//! found: the same IEEE operations in every lane (no fused multiply-add), so the same values
//! as the scalar loop on any CPU.

use super::{Dist2, LEAF_POINTS};

/// One query's distances as a unit of work for [`pulp::Arch::dispatch`].
pub(super) struct RowDists<'a, D: Dist2> {
    pub(super) p: &'a [f32; 3],
    /// Leaves, as point ranges (tree positions). A leaf of at most [`LEAF_POINTS`] is read
    /// as that many points from its first (the tree's coordinates end in as many
    /// infinities), so every leaf costs the same straight-line code, without a loop whose
    /// trip count varies.
    pub(super) leaves: &'a [(u32, u32)],
    pub(super) xs: &'a [f32],
    pub(super) ys: &'a [f32],
    pub(super) zs: &'a [f32],
    /// Cleared, then the distances, leaf after leaf (infinite for the points read past a
    /// short leaf).
    pub(super) out: &'a mut Vec<D::Out>,
}

impl<D: Dist2> pulp::WithSimd for RowDists<'_, D> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.out.clear();
        let coords =
            |a: usize, b: usize| Some((self.xs.get(a..b)?, self.ys.get(a..b)?, self.zs.get(a..b)?));
        for &(a, b) in self.leaves {
            let (a, b) = (a as usize, b as usize);
            let whole = b - a <= LEAF_POINTS;
            let Some((xs, ys, zs)) = coords(a, if whole { a + LEAF_POINTS } else { b }) else {
                continue;
            };
            let dist = |((&x, &y), &z)| D::dist2(self.p, &[x, y, z]);
            if let (Ok(xs), Ok(ys), Ok(zs)) = (
                <&[f32; LEAF_POINTS]>::try_from(xs),
                <&[f32; LEAF_POINTS]>::try_from(ys),
                <&[f32; LEAF_POINTS]>::try_from(zs),
            ) {
                self.out.extend(xs.iter().zip(ys).zip(zs).map(dist));
            } else {
                self.out.extend(xs.iter().zip(ys).zip(zs).map(dist));
            }
        }
    }
}
