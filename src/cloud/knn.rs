//! k-nearest-neighbour distances over a subset of a cloud (kiddo's immutable k-d tree), computed
//! point by point in parallel; each point's result depends only on the points, never on the
//! thread count.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// The k-d tree could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("k-d tree over {points} points: {reason}")]
pub struct KnnError {
    /// Points in the tree.
    pub points: usize,
    /// kiddo's message.
    pub reason: String,
}

/// A k-d tree over `xyz_m[subset[..]]`; neighbours are reported as positions in `subset`.
pub(crate) struct Knn<'a> {
    xyz_m: &'a [[f32; 3]],
    subset: &'a [usize],
    tree: ImmutableKdTree<f64, 3>,
}

impl<'a> Knn<'a> {
    /// Builds the tree. Every index in `subset` must be in range (the callers pass indices
    /// produced from `xyz_m` itself); an index out of range yields an empty tree.
    pub(crate) fn new(xyz_m: &'a [[f32; 3]], subset: &'a [usize]) -> Result<Self, KnnError> {
        let points: Vec<[f64; 3]> = subset
            .iter()
            .filter_map(|&i| xyz_m.get(i))
            .map(|p| p.map(f64::from))
            .collect();
        let tree = ImmutableKdTree::new_from_slice(&points).map_err(|e| KnnError {
            points: points.len(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            xyz_m,
            subset,
            tree,
        })
    }

    /// The number of points in the tree.
    pub(crate) fn len(&self) -> usize {
        self.subset.len()
    }

    /// For every point of the subset (in subset order), `f` of the squared distances to its
    /// `k` nearest points of the subset (the point itself included, so the first is 0), sorted
    /// ascending; `k` is clipped to the subset's size. The squared distances are recomputed
    /// from the coordinates by `D` so that their rounding is the caller's choice.
    pub(crate) fn map_neighbours<D, R>(&self, k: usize, f: impl Fn(&[D::Out]) -> R + Sync) -> Vec<R>
    where
        D: Dist2,
        R: Send,
    {
        let Some(k) = NonZero::new(k.min(self.len())) else {
            return Vec::new();
        };
        self.subset
            .par_iter()
            .map_init(Vec::new, |buf, &i| {
                let p = self.xyz_m.get(i).copied().unwrap_or_default();
                let q = p.map(f64::from);
                let found = self
                    .tree
                    .query(&q)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .execute();
                buf.clear();
                buf.extend(found.iter().filter_map(|n| {
                    let j = *self.subset.get(n.item as usize)?;
                    Some(D::dist2(&p, self.xyz_m.get(j)?))
                }));
                buf.sort_unstable_by(D::cmp);
                f(buf)
            })
            .collect()
    }
}

/// How squared distances are computed: in `f64` (Open3D's doubles) or `f32` (PCL's floats),
/// always as `((dx² + dy²) + dz²)`, the order of nanoflann's and FLANN's loops.
pub(crate) trait Dist2: Sync {
    /// The distance type.
    type Out: Copy + Send;
    /// The squared distance between two points.
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> Self::Out;
    /// Total order for sorting.
    fn cmp(a: &Self::Out, b: &Self::Out) -> std::cmp::Ordering;
}

/// Squared distances in `f64` (Open3D converts points to doubles).
pub(crate) struct Dist2F64;

impl Dist2 for Dist2F64 {
    type Out = f64;
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
        let d = |k: usize| f64::from(a[k]) - f64::from(b[k]);
        let (x, y, z) = (d(0), d(1), d(2));
        (x * x + y * y) + z * z
    }
    fn cmp(a: &f64, b: &f64) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}

/// Squared distances in `f32` (PCL's FLANN k-d tree on float points).
pub(crate) struct Dist2F32;

impl Dist2 for Dist2F32 {
    type Out = f32;
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
        let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        (x * x + y * y) + z * z
    }
    fn cmp(a: &f32, b: &f32) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}
