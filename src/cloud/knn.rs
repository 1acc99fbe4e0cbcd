//! k-nearest-neighbour distances over a subset of a cloud (kiddo's immutable k-d tree), computed
//! point by point in parallel; each point's result depends only on the points, never on the
//! thread count.

use std::num::NonZero;

use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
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
///
/// The points are stored and queried in Morton (Z-curve) order: consecutive queries then walk
/// the same tree nodes and the neighbours' coordinates lie close in memory, which is most of
/// the query time on clouds of 10⁵–10⁶ points. Results are written back by index, so nothing
/// observable depends on that order.
pub(crate) struct Knn {
    /// The subset's points, in Morton order.
    sorted_xyz_m: Vec<[f32; 3]>,
    /// `order[i]`: the subset position of `sorted_xyz_m[i]`.
    order: Vec<usize>,
    tree: Tree,
}

/// kiddo's tree with flat (contiguous) leaves of `LEAF` points: for k ≈ 50 this measured
/// about 1.5× faster than `ImmutableKdTree` (32-point arena leaves); 128-point leaves were slower.
type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, LEAF>, 3, LEAF>;
const LEAF: usize = 64;

/// Spreads the low 21 bits of `v` to every third bit (bit `i` → bit `3i`).
fn spread_bits_3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    (x | (x << 2)) & 0x1249_2492_4924_9249
}

/// Subset positions sorted by the Morton code of their points over the points' bounding box.
fn morton_order(points: &[[f32; 3]]) -> Vec<usize> {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let scale: [f64; 3] = std::array::from_fn(|a| {
        let span = f64::from(hi[a]) - f64::from(lo[a]);
        if span > 0.0 { 2_097_151.0 / span } else { 0.0 }
    });
    let code = |p: &[f32; 3]| {
        (0..3).fold(0u64, |acc, a| {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let q = ((f64::from(p[a]) - f64::from(lo[a])) * scale[a]) as u64;
            acc | (spread_bits_3(q) << a)
        })
    };
    let mut keyed: Vec<(u64, usize)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| (code(p), i))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

impl Knn {
    /// Builds the tree. Every index in `subset` must be in range (the callers pass indices
    /// produced from `xyz_m` itself); an index out of range is left out of the tree.
    pub(crate) fn new(xyz_m: &[[f32; 3]], subset: &[usize]) -> Result<Self, KnnError> {
        let points: Vec<[f32; 3]> = subset
            .iter()
            .filter_map(|&i| xyz_m.get(i).copied())
            .collect();
        let order = morton_order(&points);
        let sorted_xyz_m: Vec<[f32; 3]> = order
            .iter()
            .filter_map(|&i| points.get(i).copied())
            .collect();
        let sorted_f64: Vec<[f64; 3]> = sorted_xyz_m.iter().map(|p| p.map(f64::from)).collect();
        let tree = Tree::new_from_slice_parallel(&sorted_f64).map_err(|e| KnnError {
            points: sorted_f64.len(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            sorted_xyz_m,
            order,
            tree,
        })
    }

    /// The number of points in the tree.
    pub(crate) fn len(&self) -> usize {
        self.sorted_xyz_m.len()
    }

    /// For every point of the subset (in subset order), `f` of the squared distances to its
    /// `k` nearest points of the subset (the point itself included, so the first is 0), sorted
    /// ascending; `k` is clipped to the subset's size. The squared distances are recomputed
    /// from the coordinates by `D` so that their rounding is the caller's choice.
    pub(crate) fn map_neighbours<D, R>(&self, k: usize, f: impl Fn(&[D::Out]) -> R + Sync) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let Some(k) = NonZero::new(k.min(self.len())) else {
            return Vec::new();
        };
        let pts = &self.sorted_xyz_m;
        let sorted: Vec<R> = pts
            .par_iter()
            .map_init(
                || {
                    (
                        Vec::new(),
                        self.tree.create_scratch::<SquaredEuclidean<f64>>(),
                    )
                },
                |(buf, scratch), p| {
                    let q = p.map(f64::from);
                    let found = self
                        .tree
                        .query(&q)
                        .nearest_n::<SquaredEuclidean<f64>>(k)
                        .with_scratch(scratch)
                        .execute();
                    buf.clear();
                    buf.extend(
                        found
                            .iter()
                            .filter_map(|n| Some(D::dist2(p, pts.get(n.item as usize)?))),
                    );
                    buf.sort_unstable_by(D::cmp);
                    f(buf)
                },
            )
            .collect();
        // Back to subset order.
        let mut rank = vec![0usize; sorted.len()];
        for (i, &pos) in self.order.iter().enumerate() {
            if let Some(r) = rank.get_mut(pos) {
                *r = i;
            }
        }
        rank.iter()
            .filter_map(|&i| sorted.get(i).copied())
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
