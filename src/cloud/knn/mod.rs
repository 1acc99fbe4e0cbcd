//! Exact k-nearest-neighbour distances over a subset of a cloud, in parallel; each point's
//! result depends only on the points, never on the thread count or on the search order.
//!
//! Points are searched by groups of Morton-consecutive points sharing one candidate list
//! (the points near the group's box, gathered from a box hierarchy over the same runs and
//! binned in cells), each member selecting its k nearest by brute force over the contiguous
//! coordinates of the cells near it; a member whose list cannot be proved complete is
//! answered again from a list within its proved bound, or by kiddo's k-d tree. Where groups
//! do not pay (a spinning scan at small k), one tree query per point ([`choice`]). SOR with
//! k = 20 and 50 (Open3D rules) on KITTI HDL-64 scans of 62k–120k points costs 0.70–0.86× the
//! CPU time of the earlier design's ball-around-the-centre lists, and 0.89–0.97× on generated
//! and rosette clouds.

mod choice;
mod dist2;
pub(crate) mod doubles;
mod group_boxes;
mod groups;
mod morton;
mod row_dists;
#[cfg(test)]
mod tests;

use std::num::NonZero;

use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
use rayon::prelude::*;

pub(crate) use choice::Search;
pub(crate) use dist2::{Dist2, Dist2F32, Dist2F64};
use group_boxes::{GatherScratch, GroupBoxes};
pub(crate) use morton::{copy_runs, morton_order};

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
    /// Boxes over runs of [`GROUP`] points, for gathering candidates.
    boxes: GroupBoxes,
    /// For each sorted point, how many consecutive sorted points (it included) are exact
    /// copies of it: a point with k copies has k zero distances, found without a search (a
    /// Livox scan's thousands of (0, 0, 0) no-returns, kept as points, would otherwise be
    /// searched one by one through a leaf that cannot split).
    copies: Vec<u32>,
}

/// kiddo's tree with flat (contiguous) leaves of `LEAF` points: for k ≈ 50 this measured
/// about 1.5× faster than `ImmutableKdTree` (32-point arena leaves); 128-point leaves were slower.
pub(crate) type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, LEAF>, 3, LEAF>;
const LEAF: usize = 64;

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
        let boxes = GroupBoxes::new(&sorted_xyz_m);
        Ok(Self {
            copies: copy_runs(&sorted_xyz_m),
            boxes,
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
    ///
    /// Queries run by groups of Morton-consecutive points (see `groups`), [`RUN`] groups per
    /// parallel task, or one tree query per point ([`Self::search_for`]).
    pub(crate) fn map_neighbours<D, R>(&self, k: usize, f: impl Fn(&[D::Out]) -> R + Sync) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let Some(kk) = NonZero::new(k.min(self.len())) else {
            return Vec::new();
        };
        self.map_neighbours_with::<D, R>(self.search_for(kk), k, f)
    }

    /// [`Self::map_neighbours`] by a given search (both are exact: the results are the same).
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
        let sorted = match search {
            Search::Groups => self.by_groups::<D, R>(k, &f),
            Search::PerPoint => self.per_point::<D, R>(k, &f),
        };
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

    /// One tree query per point, in Morton order (consecutive queries walk the same nodes);
    /// a point with k exact copies gets k zeros without a search.
    fn per_point<D, R>(&self, k: NonZero<usize>, f: &(impl Fn(&[D::Out]) -> R + Sync)) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        self.sorted_xyz_m
            .par_iter()
            .zip(&self.copies)
            .map_init(
                || Scratch::<D::Out>::new(&self.tree),
                |s, (p, &c)| {
                    if c as usize >= k.get() {
                        s.zeros.resize(k.get(), D::ZERO);
                        return f(s.zeros.get(..k.get()).unwrap_or_default());
                    }
                    self.one_point::<D, R>(p, k, f, s).0
                },
            )
            .collect()
    }

    /// One point's neighbours by its own tree query, and its k-th squared distance.
    fn one_point<D, R>(
        &self,
        p: &[f32; 3],
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
        s: &mut Scratch<D::Out>,
    ) -> (R, f64)
    where
        D: Dist2,
    {
        let pts = &self.sorted_xyz_m;
        let q = p.map(f64::from);
        let found = self
            .tree
            .query(&q)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .with_scratch(&mut s.nearest)
            .execute();
        let dk2 = found.iter().fold(0.0_f64, |m, n| m.max(n.distance));
        // Into a reused buffer: a fresh vector per query cost an allocation per point.
        s.all.clear();
        s.all.extend(
            found
                .iter()
                .filter_map(|n| Some(D::dist2(p, pts.get(n.item as usize)?))),
        );
        D::sort(&mut s.all);
        (f(&s.all), dk2)
    }
}

/// Points per box of the candidate hierarchy (its leaves), and per group of the shape measure.
const GROUP: usize = 32;

/// Groups per parallel task (each group's guess comes from the one before it).
const RUN: usize = 32;

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Per-thread buffers of [`Knn::map_neighbours`].
struct Scratch<O> {
    nearest: kiddo::kd_tree::QueryScratch<kiddo::Eytzinger, f64, 3>,
    cand: Vec<u32>,
    gather: GatherScratch,
    cell_of: Vec<usize>,
    dks: Vec<f64>,
    /// Group members to answer again: position in the group, proved k-th distance bound.
    retry: Vec<(usize, f64)>,
    /// Where each cell of a group's candidate grid starts, and where it is being filled.
    start: Vec<usize>,
    fill: Vec<usize>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    all: Vec<O>,
    near: Vec<O>,
    zeros: Vec<O>,
    /// A member's candidate ranges, one per grid row it reads.
    rows: Vec<(usize, usize)>,
    arch: pulp::Arch,
}

impl<O: Copy> Scratch<O> {
    fn new(tree: &Tree) -> Self {
        Self {
            nearest: tree.create_scratch::<SquaredEuclidean<f64>>(),
            cand: Vec::new(),
            gather: GatherScratch::default(),
            cell_of: Vec::new(),
            dks: Vec::new(),
            retry: Vec::new(),
            start: Vec::new(),
            fill: Vec::new(),
            xs: Vec::new(),
            ys: Vec::new(),
            zs: Vec::new(),
            all: Vec::new(),
            near: Vec::new(),
            zeros: Vec::new(),
            rows: Vec::new(),
            arch: pulp::Arch::new(),
        }
    }
}
