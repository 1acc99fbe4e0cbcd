//! Exact k-nearest-neighbour distances over a subset of a cloud, in parallel; each point's
//! result depends only on the points, never on the thread count or on the search order.
//!
//! Points are searched by groups of Morton-consecutive points sharing one candidate list
//! (gathered from a box hierarchy over the same runs), each member selecting its k nearest by
//! brute force over contiguous coordinates; a member whose list cannot be proved complete is
//! answered by kiddo's k-d tree. SOR with k = 50 on 2 threads (`bench/peers/tspfa_speed.py`)
//! runs 3.0–3.8× faster than Open3D's on 100k generated points and 2.5–3.2× (most runs 2.7×) on
//! a 138k-point rosette scan.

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
    /// Boxes over runs of [`GROUP`] points, for gathering candidates.
    boxes: GroupBoxes,
    /// For each sorted point, how many consecutive sorted points (it included) are exact
    /// copies of it: a point with k copies has k zero distances, found without a search (a
    /// Livox scan's thousands of (0, 0, 0) no-returns, kept as points, would otherwise be
    /// searched one by one through a leaf that cannot split).
    copies: Vec<u32>,
}

/// For each point, the length of the run of consecutive exact copies it belongs to.
pub(crate) fn copy_runs<T: PartialEq>(points: &[[T; 3]]) -> Vec<u32> {
    let mut out = Vec::with_capacity(points.len());
    for run in points.chunk_by(|a, b| a == b) {
        let len = u32::try_from(run.len()).unwrap_or(u32::MAX);
        out.extend(std::iter::repeat_n(len, run.len()));
    }
    out
}

/// kiddo's tree with flat (contiguous) leaves of `LEAF` points: for k ≈ 50 this measured
/// about 1.5× faster than `ImmutableKdTree` (32-point arena leaves); 128-point leaves were slower.
pub(crate) type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, LEAF>, 3, LEAF>;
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
pub(crate) fn morton_order(points: &[[f32; 3]]) -> Vec<usize> {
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
        let Some(k) = NonZero::new(k.min(self.len())) else {
            return Vec::new();
        };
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
                            self.group::<D, R>(group, first, k, &f, reach_guess, scratch, &mut out);
                    }
                    out
                },
            )
            .collect();
        let sorted: Vec<R> = runs.into_iter().flatten().collect();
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
        let mut out: Vec<D::Out> = found
            .iter()
            .filter_map(|n| Some(D::dist2(p, pts.get(n.item as usize)?)))
            .collect();
        D::sort(&mut out);
        (f(&out), dk2)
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

/// How squared distances are computed: in `f64` (Open3D's doubles) or `f32` (PCL's floats),
/// always as `((dx² + dy²) + dz²)`, the order of nanoflann's and FLANN's loops.
pub(crate) trait Dist2: Sync {
    /// The distance type.
    type Out: Copy + Send + PartialOrd;
    /// Zero, to fill buffers.
    const ZERO: Self::Out;
    /// The squared distance between two points.
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> Self::Out;
    /// A threshold at or below the squared distance `v` (f64) whatever this type's rounding:
    /// a point it passes lies within √v.
    fn below(v: f64) -> Self::Out;
    /// The value as `f64`.
    fn to_f64(v: Self::Out) -> f64;
    /// Total order for sorting.
    fn cmp(a: &Self::Out, b: &Self::Out) -> std::cmp::Ordering;
    /// Sorts squared distances (non-negative, not NaN) ascending: by their bits, whose
    /// integer order is the values' order there and sorts faster than a float comparison.
    fn sort(v: &mut [Self::Out]);
}

/// Squared distances in `f64` (Open3D converts points to doubles).
pub(crate) struct Dist2F64;

impl Dist2 for Dist2F64 {
    type Out = f64;
    const ZERO: f64 = 0.0;
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
        let d = |k: usize| f64::from(a[k]) - f64::from(b[k]);
        let (x, y, z) = (d(0), d(1), d(2));
        (x * x + y * y) + z * z
    }
    fn below(v: f64) -> f64 {
        v * (1.0 - 1e-9)
    }
    fn to_f64(v: f64) -> f64 {
        v
    }
    fn sort(v: &mut [f64]) {
        v.sort_unstable_by_key(|d| d.to_bits());
    }
    fn cmp(a: &f64, b: &f64) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}

/// Squared distances in `f32` (PCL's FLANN k-d tree on float points).
pub(crate) struct Dist2F32;

impl Dist2 for Dist2F32 {
    type Out = f32;
    const ZERO: f32 = 0.0;
    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
        let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        (x * x + y * y) + z * z
    }
    fn below(v: f64) -> f32 {
        // f32 differences, squares and sums are within a few 1e-7 of the exact value.
        #[allow(clippy::cast_possible_truncation)]
        let t = (v * (1.0 - 1e-5)) as f32;
        t
    }
    fn to_f64(v: f32) -> f64 {
        f64::from(v)
    }
    fn sort(v: &mut [f32]) {
        v.sort_unstable_by_key(|d| d.to_bits());
    }
    fn cmp(a: &f32, b: &f32) -> std::cmp::Ordering {
        a.total_cmp(b)
    }
}

/// A bounding-volume hierarchy over runs of [`GROUP`] Morton-consecutive points: level 0 holds
/// each run's box, each level above the union of pairs below.
struct GroupBoxes {
    levels: Vec<Vec<([f32; 3], [f32; 3])>>,
}

/// Squared distance from `c` to a box (0 inside).
fn box_dist2(c: [f32; 3], b: &([f32; 3], [f32; 3])) -> f32 {
    (0..3).fold(0.0, |acc, a| {
        let d = (b.0[a] - c[a]).max(c[a] - b.1[a]).max(0.0);
        acc + d * d
    })
}

impl GroupBoxes {
    fn new(pts: &[[f32; 3]]) -> Self {
        let leaves: Vec<([f32; 3], [f32; 3])> = pts
            .chunks(GROUP)
            .map(|run| {
                run.iter().fold(
                    ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
                    |(lo, hi), p| {
                        (
                            std::array::from_fn(|a| lo[a].min(p[a])),
                            std::array::from_fn(|a| hi[a].max(p[a])),
                        )
                    },
                )
            })
            .collect();
        let mut levels = vec![leaves];
        while levels.last().is_some_and(|l| l.len() > 1) {
            let below = levels.last().map(Vec::as_slice).unwrap_or(&[]);
            let up = below
                .chunks(2)
                .map(|pair| {
                    pair.iter().fold(
                        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
                        |(lo, hi), b| {
                            (
                                std::array::from_fn(|a| lo[a].min(b.0[a])),
                                std::array::from_fn(|a| hi[a].max(b.1[a])),
                            )
                        },
                    )
                })
                .collect();
            levels.push(up);
        }
        Self { levels }
    }

    /// Appends to `out` (cleared first) every point within `reach` of `c`, and possibly a few
    /// just beyond it (the f32 test carries a margin above its rounding), in Morton order.
    /// Stops and returns false as soon as more than `cap` are found (a group too spread for
    /// one list is split; gathering its whole list first cost most of the time on clouds with
    /// scattered outliers, whose Morton runs span metres).
    fn gather(
        &self,
        pts: &[[f32; 3]],
        c: [f32; 3],
        reach: f64,
        cap: usize,
        out: &mut Vec<u32>,
    ) -> bool {
        out.clear();
        #[allow(clippy::cast_possible_truncation)]
        let r2 = (reach * reach * (1.0 + 1e-5)) as f32;
        let top = self.levels.len().saturating_sub(1);
        let mut stack = vec![(top, 0usize)];
        while let Some((level, i)) = stack.pop() {
            let Some(b) = self.levels.get(level).and_then(|l| l.get(i)) else {
                continue;
            };
            if box_dist2(c, b) > r2 {
                continue;
            }
            if level > 0 {
                stack.push((level - 1, 2 * i + 1));
                stack.push((level - 1, 2 * i));
                continue;
            }
            let first = i * GROUP;
            let run = pts
                .get(first..(first + GROUP).min(pts.len()))
                .unwrap_or(&[]);
            // Branch-free compaction, as in Knn::group.
            let mut len = out.len();
            out.resize(len + run.len(), 0);
            for (j, p) in run.iter().enumerate() {
                let (dx, dy, dz) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
                if let Some(slot) = out.get_mut(len) {
                    #[allow(clippy::cast_possible_truncation)]
                    let id = (first + j) as u32;
                    *slot = id;
                }
                len += usize::from((dx * dx + dy * dy) + dz * dz <= r2);
            }
            out.truncate(len);
            if len > cap {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift in [0, 1).
    fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            #[allow(clippy::cast_precision_loss)]
            let v = (s >> 40) as f32 / (1u64 << 24) as f32;
            v
        }
    }

    /// Clouds that stress the grouped search: a volume, a noisy plane seen by a scanner (density
    /// falling with range), dense clusters among sparse outliers (Morton jumps, huge boxes),
    /// exact duplicates, and coordinates 1 km from the origin (f32 rounding).
    fn clouds() -> Vec<(&'static str, Vec<[f32; 3]>)> {
        let mut r = rng(7);
        let volume: Vec<[f32; 3]> = (0..2500).map(|_| [r(), r(), r()]).collect();
        let plane: Vec<[f32; 3]> = (0..2500)
            .map(|_| {
                let (a, b) = (r() - 0.5, r() - 0.5);
                let range = 1.0 + 20.0 * r() * r();
                [range, a * range, b * range * 0.3 + 0.002 * r()]
            })
            .collect();
        let clusters: Vec<[f32; 3]> = (0..2500)
            .map(|i| {
                if i % 20 == 0 {
                    [r() * 50.0 - 25.0, r() * 50.0 - 25.0, r() * 50.0]
                } else {
                    let c = (i % 7) as f32 * 3.0;
                    [c + 0.05 * r(), 0.05 * r(), c + 0.05 * r()]
                }
            })
            .collect();
        let duplicates: Vec<[f32; 3]> = (0..2000)
            .map(|i| {
                let j = (i / 4) as f32;
                [j * 0.01, (j * 0.37).sin(), 0.0]
            })
            .collect();
        let far: Vec<[f32; 3]> = (0..2500)
            .map(|_| [1000.0 + r(), -800.0 + r(), 3.0 * r()])
            .collect();
        // Runs of exact copies on either side of every k tested (1, 2, 7, 51), 600 no-returns at
        // the origin, all interleaved with scattered points in input order.
        let mut copies: Vec<[f32; 3]> = Vec::new();
        for (n, size) in [1usize, 2, 3, 6, 7, 8, 50, 51, 52, 300, 600]
            .into_iter()
            .enumerate()
        {
            let at = if size == 600 {
                [0.0; 3]
            } else {
                [n as f32 * 0.3, 0.1, 0.2]
            };
            copies.extend(std::iter::repeat_n(at, size));
        }
        let spread = copies.len() * 2;
        for i in 0..spread {
            let at = (i * 7919) % (copies.len() + 1);
            copies.insert(at, [r() * 4.0, r() - 0.5, r()]);
        }
        vec![
            ("copies", copies),
            ("volume", volume),
            ("plane", plane),
            ("clusters", clusters),
            ("duplicates", duplicates),
            ("far", far),
        ]
    }

    /// The sum (in ascending order), the largest and the count of the k smallest distances,
    /// by sorting all of them.
    fn brute<D: Dist2>(pts: &[[f32; 3]], k: usize) -> Vec<(f64, f64, usize)>
    where
        D::Out: Into<f64>,
    {
        pts.iter()
            .map(|p| {
                let mut d: Vec<D::Out> = pts.iter().map(|q| D::dist2(p, q)).collect();
                d.sort_unstable_by(D::cmp);
                d.truncate(k);
                summary::<D>(&d)
            })
            .collect()
    }

    fn summary<D: Dist2>(d: &[D::Out]) -> (f64, f64, usize)
    where
        D::Out: Into<f64>,
    {
        let sum = d.iter().fold(0.0, |acc, &v| acc + v.into().sqrt());
        (sum, d.last().map_or(0.0, |&v| v.into()), d.len())
    }

    #[test]
    fn grouped_search_equals_brute_force_bit_for_bit() {
        for (name, pts) in clouds() {
            let subset: Vec<usize> = (0..pts.len()).collect();
            let knn = Knn::new(&pts, &subset).unwrap();
            for k in [1, 2, 7, 51] {
                let got = knn.map_neighbours::<Dist2F64, _>(k, summary::<Dist2F64>);
                assert_eq!(got, brute::<Dist2F64>(&pts, k), "{name} k={k} f64");
                let got = knn.map_neighbours::<Dist2F32, _>(k, summary::<Dist2F32>);
                assert_eq!(got, brute::<Dist2F32>(&pts, k), "{name} k={k} f32");
            }
        }
    }

    #[test]
    fn subsets_and_tiny_clouds() {
        let pts: Vec<[f32; 3]> = (0..40).map(|i| [i as f32, 0.0, 0.0]).collect();
        // Every other point: the neighbours come from the subset only, in subset order.
        let subset: Vec<usize> = (0..40).step_by(2).collect();
        let knn = Knn::new(&pts, &subset).unwrap();
        let got = knn.map_neighbours::<Dist2F64, _>(2, |d| d.get(1).copied().unwrap_or(-1.0));
        assert_eq!(got, vec![4.0; 20]);
        // k above the subset's size is clipped to it.
        let got = knn.map_neighbours::<Dist2F64, _>(100, <[f64]>::len);
        assert_eq!(got, vec![20; 20]);
        let one = Knn::new(&pts, &[3]).unwrap();
        assert_eq!(one.map_neighbours::<Dist2F64, _>(5, <[f64]>::len), vec![1]);
        let none = Knn::new(&pts, &[]).unwrap();
        assert!(
            none.map_neighbours::<Dist2F64, _>(5, <[f64]>::len)
                .is_empty()
        );
    }
}
