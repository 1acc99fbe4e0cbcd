//! Exact k-nearest-neighbour distances over a subset of a cloud, in parallel; each point's
//! result depends only on the points, never on the thread count or on the search order.
//!
//! The points go into a balanced k-d tree of 16-point leaves stored coordinate by coordinate
//! ([`leaf_tree`]). The points of each small subtree share one list of the leaves near it, and
//! each selects its k nearest by brute force over the listed leaves within its search radius
//! ([`by_leaves`]); one whose radius cannot be proved is answered by its own tree query.
//! Splitting on the widest axis keeps leaves compact on a spinning scan's rings, where the
//! earlier Morton-run groups stretched along the rings: SOR (Open3D rules, KITTI HDL-64 scan
//! of 120k points, one thread) took 0.61× the earlier design's time at k = 2, 0.70× at
//! k = 20 and 0.78× at k = 50.

mod box_dists;
mod by_leaves;
mod dist2;
pub(crate) mod doubles;
mod keep_below;
mod leaf_tree;
mod morton;
mod row_dists;
#[cfg(test)]
mod tests;

use std::num::NonZero;

use kiddo::{Eytzinger, FlatVec, KdTree};
use rayon::prelude::*;

pub(crate) use dist2::{Dist2, Dist2F32, Dist2F64};
use leaf_tree::LeafTree;
pub(crate) use morton::{copy_runs, morton_order};

/// The k-d tree could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("k-d tree over {points} points: {reason}")]
pub struct KnnError {
    /// Points in the tree.
    pub points: usize,
    /// Why: too many points for the tree's indices, or kiddo's message (the `f64` path).
    pub reason: String,
}

/// The neighbour search over `xyz_m[subset[..]]`; neighbours are reported as positions in
/// `subset`. Results are written back by index, so nothing observable depends on the tree's
/// order.
pub(crate) struct Knn {
    tree: LeafTree,
}

/// kiddo's tree with flat (contiguous) leaves, for the `f64` positions of [`doubles`].
pub(crate) type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, LEAF>, 3, LEAF>;
const LEAF: usize = 64;

/// Points per leaf of the search tree: against 32, 16 measured alike at k = 20, 10–20 %
/// faster at k = 2 and 50; 8 was slower (more boxes to test per query). KITTI HDL-64 scan of
/// 120k points, one thread.
pub(super) const LEAF_POINTS: usize = 16;

/// Which search [`Knn::map_neighbours_with`] runs (both are exact: the results are the same).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Search {
    /// The points of each small subtree share one list of the leaves near it.
    Leaves,
    /// One tree query per point (the tests' second opinion).
    #[cfg(test)]
    PerPoint,
}

impl Knn {
    /// Builds the tree. Every index in `subset` must be in range (the callers pass indices
    /// produced from `xyz_m` itself); an index out of range is left out of the tree.
    pub(crate) fn new(xyz_m: &[[f32; 3]], subset: &[usize]) -> Result<Self, KnnError> {
        let in_range: Vec<usize>;
        let subset = if subset.par_iter().all(|&i| i < xyz_m.len()) {
            subset
        } else {
            in_range = subset
                .iter()
                .copied()
                .filter(|&i| i < xyz_m.len())
                .collect();
            &in_range
        };
        if u32::try_from(subset.len()).is_err() {
            return Err(KnnError {
                points: subset.len(),
                reason: "more than 2^32 − 1 points".to_owned(),
            });
        }
        Ok(Self {
            tree: LeafTree::new(xyz_m, subset, LEAF_POINTS),
        })
    }

    /// The number of points in the tree.
    pub(crate) fn len(&self) -> usize {
        self.tree.len()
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
        self.map_neighbours_with::<D, R>(Search::Leaves, k, f)
    }

    /// [`Self::map_neighbours`] by a given search.
    pub(crate) fn map_neighbours_with<D, R>(
        &self,
        search: Search,
        k: usize,
        f: impl Fn(&[D::Out]) -> R + Sync,
    ) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let Some(k) = NonZero::new(k.min(self.len())) else {
            return Vec::new();
        };
        let runs = match search {
            Search::Leaves => self.by_leaves::<D, R>(k, &f),
            #[cfg(test)]
            Search::PerPoint => vec![self.per_point::<D, R>(k, &f)],
        };
        // Back to subset order: one pass of scattered writes (every slot is written; the
        // first result only fills the buffer).
        let Some(&first) = runs.iter().flatten().next() else {
            return Vec::new();
        };
        let mut out = vec![first; self.len()];
        for (&pos, &r) in self.tree.order.iter().zip(runs.iter().flatten()) {
            if let Some(slot) = out.get_mut(pos as usize) {
                *slot = r;
            }
        }
        out
    }

    /// One tree query per point, in tree order.
    #[cfg(test)]
    fn per_point<D, R>(&self, k: NonZero<usize>, f: &(impl Fn(&[D::Out]) -> R + Sync)) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        (0..self.len())
            .into_par_iter()
            .map_init(Scratch::<D::Out>::default, |s, i| {
                let p = self.tree.point(i).unwrap_or_default();
                self.one_point::<D, R>(&p, f64::INFINITY, k, f, s).0
            })
            .collect()
    }
}

/// Per-thread buffers of the searches.
struct Scratch<O> {
    /// Tree nodes to visit, with their squared distance.
    stack: Vec<(u32, f64)>,
    /// Tree nodes to visit.
    ids: Vec<u32>,
    /// The leaves near the current group: their boxes and point ranges.
    boxes: box_dists::Boxes,
    spans: Vec<(u32, u32)>,
    /// Squared distances from a member to the listed boxes.
    box_d2: Vec<f32>,
    /// The listed leaves within a member's radius.
    hits: Vec<(u32, u32)>,
    /// The k-th distances of a group's members, for its upper quartile.
    dks: Vec<f64>,
    /// The members answered so far: position and k-th distance.
    done: Vec<([f64; 3], f64)>,
    all: Vec<O>,
    near: Vec<O>,
    zeros: Vec<O>,
    arch: pulp::Arch,
}

impl<O> Default for Scratch<O> {
    fn default() -> Self {
        Self {
            stack: Vec::new(),
            ids: Vec::new(),
            boxes: box_dists::Boxes::default(),
            spans: Vec::new(),
            box_d2: Vec::new(),
            hits: Vec::new(),
            dks: Vec::new(),
            done: Vec::new(),
            all: Vec::new(),
            near: Vec::new(),
            zeros: Vec::new(),
            arch: pulp::Arch::new(),
        }
    }
}
