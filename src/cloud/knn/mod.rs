//! Exact k-nearest-neighbour distances over a subset of a cloud, in parallel; each point's
//! result depends only on the points, never on the thread count or on the search order.
//!
//! Points are searched by groups of Morton-consecutive points sharing one candidate list
//! (gathered from a box hierarchy over the same runs), each member selecting its k nearest by
//! brute force over contiguous coordinates; a member whose list cannot be proved complete is
//! answered by kiddo's k-d tree. SOR with k = 50 on 2 threads (`bench/peers/tspfa_speed.py`)
//! runs 3.0–3.8× faster than Open3D's on 100k generated points and 2.5–3.2× (most runs 2.7×) on
//! a 138k-point rosette scan.

mod choice;
mod dist2;
pub(crate) mod doubles;
mod group_boxes;
mod morton;
#[cfg(test)]
mod tests;

use std::num::NonZero;

use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
use rayon::prelude::*;

pub(crate) use choice::Search;
pub(crate) use dist2::{Dist2, Dist2F32, Dist2F64};
use group_boxes::GroupBoxes;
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
    /// Queries run by groups of [`GROUP`] Morton-consecutive points (see [`Self::group`]),
    /// [`RUN`] groups per parallel task.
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

    /// The grouped search, results in Morton order.
    fn by_groups<D, R>(&self, k: NonZero<usize>, f: &(impl Fn(&[D::Out]) -> R + Sync)) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let runs: Vec<Vec<R>> = self
            .sorted_xyz_m
            .par_chunks(GROUP * RUN)
            .enumerate()
            .map_init(
                || Scratch::<D::Out>::new(&self.tree),
                |scratch, (r, run)| {
                    let mut out = Vec::with_capacity(run.len());
                    let mut reach_guess = None;
                    for (g, group) in run.chunks(GROUP).enumerate() {
                        let first = r * GROUP * RUN + g * GROUP;
                        reach_guess =
                            self.group::<D, R>(group, first, k, f, reach_guess, scratch, &mut out);
                    }
                    out
                },
            )
            .collect();
        runs.into_iter().flatten().collect()
    }

    /// The neighbours of a group of nearby points, from one shared candidate list, pushed to
    /// `out`; returns the next group's guess of the k-th neighbour distance.
    ///
    /// The box hierarchy gathers the points within `S` of the centre `c` of the group's
    /// bounding box, `S = guess + h` with `h` the box's half-diagonal. Every point within
    /// `S − |q − c|` of a member `q` is then a candidate, so when at least k candidates lie
    /// that close to `q`, its k nearest are among them, exactly. Each member first tries a
    /// few radii 2–40 % above the previous member's k-th distance, then the largest radius it
    /// can prove (tightened by the triangle inequality from the previous member), and selects
    /// its k nearest by brute force over contiguous coordinates in `D`'s arithmetic (so PCL's
    /// neighbours are chosen by `f32` distances, as FLANN chooses them). A member that fails
    /// them all is answered by the k-d tree; a group whose list would be too long is split.
    /// The result never depends on the guess, only the time does.
    #[allow(clippy::too_many_arguments)]
    fn group<D, R>(
        &self,
        group: &[[f32; 3]],
        first: usize,
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
        guess: Option<f64>,
        s: &mut Scratch<D::Out>,
        out: &mut Vec<R>,
    ) -> Option<f64>
    where
        D: Dist2,
    {
        let pts = &self.sorted_xyz_m;
        let copies = self
            .copies
            .get(first..first + group.len())
            .unwrap_or_default();
        if copies.len() == group.len() && copies.iter().all(|&c| c as usize >= k.get()) {
            // Every member has k exact copies (itself included): k zero distances.
            s.zeros.resize(k.get(), D::ZERO);
            let zeros = s.zeros.get(..k.get()).unwrap_or_default();
            out.extend(group.iter().map(|_| f(zeros)));
            return guess;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in group {
            for a in 0..3 {
                lo[a] = lo[a].min(f64::from(p[a]));
                hi[a] = hi[a].max(f64::from(p[a]));
            }
        }
        // c is an f32 point, so that distances to it are f32 differences of f32 values.
        #[allow(clippy::cast_possible_truncation)]
        let c32: [f32; 3] = std::array::from_fn(|a| (0.5 * (lo[a] + hi[a])) as f32);
        let c = c32.map(f64::from);
        let h = 0.5 * norm(std::array::from_fn(|a| hi[a] - lo[a]));
        let guess = match guess {
            Some(g) => g,
            None => {
                // The proved bound: q's k-th distance ≤ r_c + |q − c| ≤ r_c + h.
                let rc2 = self
                    .tree
                    .query(&c)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .with_scratch(&mut s.nearest)
                    .execute()
                    .iter()
                    .fold(0.0_f64, |m, n| m.max(n.distance));
                rc2.sqrt() + h
            }
        };
        let reach = guess + h;
        if !self.boxes.gather(
            pts,
            c32,
            reach,
            MAX_CANDIDATES.max(32 * k.get()),
            &mut s.cand,
        ) {
            // Too spread for one list: halves have smaller boxes and so smaller reaches.
            if group.len() > 1 {
                let (a, b) = group.split_at(group.len() / 2);
                let ga = self.group::<D, R>(a, first, k, f, Some(guess), s, out);
                let next = ga.or(Some(guess));
                return self.group::<D, R>(b, first + a.len(), k, f, next, s, out);
            }
            let [p] = group else { return Some(guess) };
            let (r, d2) = self.one_point::<D, R>(p, k, f, s);
            out.push(r);
            return Some(d2.sqrt() * 1.05);
        }
        // Candidates in shells of equal volume around c, so that a member whose search
        // radius ρ lies within e of c reads only the shells up to ρ + e.
        s.shell_of.clear();
        s.shell_of.extend(s.cand.iter().map(|&i| {
            pts.get(i as usize).map_or(SHELLS - 1, |p| {
                let e = norm(std::array::from_fn(|a| f64::from(p[a]) - c[a])) / reach;
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let shell = (e * e * e * SHELLS as f64) as usize;
                shell.min(SHELLS - 1)
            })
        }));
        let mut start = [0usize; SHELLS + 1];
        for &sh in &s.shell_of {
            if let Some(n) = start.get_mut(sh + 1) {
                *n += 1;
            }
        }
        for i in 0..SHELLS {
            start[i + 1] += start[i];
        }
        let mut fill = start;
        for v in [&mut s.xs, &mut s.ys, &mut s.zs] {
            v.clear();
            v.resize(s.cand.len(), 0.0);
        }
        for (&i, &sh) in s.cand.iter().zip(&s.shell_of) {
            let (Some(p), Some(slot)) = (pts.get(i as usize), fill.get_mut(sh)) else {
                continue;
            };
            let j = *slot;
            *slot += 1;
            if let (Some(x), Some(y), Some(z)) = (s.xs.get_mut(j), s.ys.get_mut(j), s.zs.get_mut(j))
            {
                (*x, *y, *z) = (p[0], p[1], p[2]);
            }
        }
        s.dks.clear();
        let mut prev: Option<([f64; 3], f64)> = None;
        for p in group {
            let q = p.map(f64::from);
            let e = norm(std::array::from_fn(|a| q[a] - c[a]));
            // Every point within `safe` of q is a candidate (margin far above the rounding).
            let safe = (reach - e) * (1.0 - 1e-9);
            // The triangle inequality from the previous member, and first tries 2 %, 15 % and
            // 40 % above the previous member's k-th distance: each radius is only as good as the
            // count it yields, which is checked (a failed try costs one vectorised count, so
            // close tries keep the distances computed and the list sorted short).
            let (tight, first) = prev.map_or((f64::INFINITY, safe), |(pq, dk)| {
                let d = norm(std::array::from_fn(|a| q[a] - pq[a]));
                ((dk + d) * (1.0 + 1e-5), dk)
            });
            let radius = safe.min(tight);
            // The candidates that can lie within r of q: the shells up to r + e.
            let prefix = |r: f64| {
                let lim = ((r + e) / reach) * (1.0 + 1e-9);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let last_shell = ((lim * lim * lim * SHELLS as f64) as usize).min(SHELLS - 1);
                start.get(last_shell + 1).copied().unwrap_or(0)
            };
            s.all.clear();
            let mut found = false;
            let mut tried = 0.0;
            for r in [first * 1.02, first * 1.15, first * 1.4, radius].map(|r| r.min(radius)) {
                if r <= tried {
                    continue;
                }
                tried = r;
                // Distances are computed only as far as this radius needs, in a plain loop over
                // contiguous coordinates that the compiler vectorises.
                let (have, n) = (s.all.len(), prefix(r));
                if let (Some(xs), Some(ys), Some(zs)) =
                    (s.xs.get(have..n), s.ys.get(have..n), s.zs.get(have..n))
                {
                    s.all.extend(
                        xs.iter()
                            .zip(ys)
                            .zip(zs)
                            .map(|((&x, &y), &z)| D::dist2(p, &[x, y, z])),
                    );
                }
                let t = D::below(r * r);
                // Counted first (a vectorised count): a radius that holds fewer than k costs no
                // compaction.
                let len = s.all.iter().filter(|&&v| v <= t).count();
                if len < k.get() {
                    continue;
                }
                // Branch-free compaction: passing is data-dependent and unpredictable. The
                // buffer only grows (zero-filling it and `all` for every member was 3 % of the
                // samples).
                if s.near.len() < s.all.len() {
                    s.near.resize(s.all.len(), D::ZERO);
                }
                let mut len = 0usize;
                for &v in &s.all {
                    if let Some(slot) = s.near.get_mut(len) {
                        *slot = v;
                    }
                    len += usize::from(v <= t);
                }
                // Up to 2k values sort faster whole than selected first.
                let mut near = s.near.get_mut(..len).unwrap_or_default();
                if len > 2 * k.get() {
                    near.select_nth_unstable_by(k.get() - 1, D::cmp);
                    near = near.get_mut(..k.get()).unwrap_or_default();
                }
                D::sort(near);
                found = true;
                break;
            }
            // Found means at least k passed, and the first k are the k nearest, sorted.
            let Some(near) = s.near.get(..k.get()).filter(|_| found) else {
                let (r, d2) = self.one_point::<D, R>(p, k, f, s);
                s.dks.push(d2.sqrt());
                prev = Some((q, d2.sqrt()));
                out.push(r);
                continue;
            };
            let dk = near.last().map_or(0.0, |&v| D::to_f64(v)).sqrt();
            s.dks.push(dk);
            prev = Some((q, dk));
            out.push(f(near));
        }
        // The next group's guess: its upper quartile, not its largest (an isolated outlier's
        // distance would inflate the next reach for nothing; points beyond it are answered one
        // by one).
        let q3 = s.dks.len() * 3 / 4;
        if q3 < s.dks.len() {
            s.dks.select_nth_unstable_by(q3, f64::total_cmp);
        }
        s.dks.get(q3).map(|&d| d * 1.1)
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

/// Points per query group (and per box of the hierarchy): 32 measured fastest of 8, 16, 32 at
/// k = 50 (fewer gathers against longer candidate lists as groups grow).
const GROUP: usize = 32;

/// Shells of the candidate lists.
const SHELLS: usize = 16;

/// Groups per parallel task (each group's guess comes from the one before it).
const RUN: usize = 32;

/// Above this many candidates (or 32·k) a group is split in halves: 1024 measured faster than
/// 2048 and 4096 at k = 50 (a typical group of 32 gathers about 900).
const MAX_CANDIDATES: usize = 1024;

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Per-thread buffers of [`Knn::map_neighbours`].
struct Scratch<O> {
    nearest: kiddo::kd_tree::QueryScratch<kiddo::Eytzinger, f64, 3>,
    cand: Vec<u32>,
    shell_of: Vec<usize>,
    dks: Vec<f64>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    all: Vec<O>,
    near: Vec<O>,
    zeros: Vec<O>,
}

impl<O: Copy> Scratch<O> {
    fn new(tree: &Tree) -> Self {
        Self {
            nearest: tree.create_scratch::<SquaredEuclidean<f64>>(),
            cand: Vec::new(),
            shell_of: Vec::new(),
            dks: Vec::new(),
            xs: Vec::new(),
            ys: Vec::new(),
            zs: Vec::new(),
            all: Vec::new(),
            near: Vec::new(),
            zeros: Vec::new(),
        }
    }
}
