//! A query's squared distances to the points of some leaves, compiled for the instruction set
//! found: the same IEEE operations in every lane (no fused multiply-add), so the same values
//! as the scalar loop on any CPU.

use super::Dist2;
use super::leaf_tree::{BLOCK, LeafTree};

/// One query's distances as a unit of work for [`pulp::Arch::dispatch`].
pub(super) struct RowDists<'a, D: Dist2> {
    pub(super) p: &'a [f32; 3],
    /// Leaves, as point ranges (tree positions). A leaf of at most [`BLOCK`] points is read
    /// as one whole block ([`LeafTree::block`]), so every leaf costs the same straight-line
    /// code, without a loop whose trip count varies.
    pub(super) leaves: &'a [(u32, u32)],
    pub(super) tree: &'a LeafTree,
    /// Cleared, then the distances, leaf after leaf (infinite for the points read past the
    /// tree's last).
    pub(super) out: &'a mut Vec<D::Out>,
}

impl<D: Dist2> pulp::WithSimd for RowDists<'_, D> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.out.clear();
        for &(a, b) in self.leaves {
            let (a, b) = (a as usize, b as usize);
            if b - a <= BLOCK {
                self.out.extend(self.tree.block::<D>(self.p, a));
            } else {
                self.out
                    .extend((a..b).filter_map(|i| Some(D::dist2(self.p, &self.tree.point(i)?))));
            }
        }
    }
}
