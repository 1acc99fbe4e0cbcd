//! A balanced k-d tree whose leaves are runs of consecutive points, stored coordinate by
//! coordinate, and its exact one-point k-nearest query.
//!
//! Each node splits its points at a multiple of the leaf size along the widest axis of its
//! box, so every leaf but the last is full and a leaf's points are one contiguous range of
//! the `xs`, `ys`, `zs` arrays: a search reads a leaf with one vector loop and no gather.
//! Splitting on the widest axis keeps the leaves compact on any shape (a spinning scan's
//! rings, a volume, a plane), unlike runs of a space-filling curve, which stretch along rings.

use rayon::prelude::*;

use super::Dist2;

/// Points a leaf is read by at once: the search's leaf size.
pub(super) const BLOCK: usize = super::LEAF_POINTS;

/// Subtrees of more points than this are built in parallel.
const PAR_POINTS: usize = 8192;

/// One node, in pre-order: its left child follows it, its right child is at `right`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Node {
    /// The tight bounding box of the node's points.
    pub(super) lo: [f32; 3],
    pub(super) hi: [f32; 3],
    /// The node's points, `first..end` in tree order.
    pub(super) first: u32,
    pub(super) end: u32,
    /// Index of the right child; 0 for a leaf.
    pub(super) right: u32,
}

impl Node {
    pub(super) fn is_leaf(&self) -> bool {
        self.right == 0
    }
    pub(super) fn len(&self) -> usize {
        (self.end - self.first) as usize
    }
    /// Squared distance from `q` to the box, in `f64` (0 inside). The differences of `f32`
    /// values are exact in `f64`, so it errs only by the rounding of the squares and sums.
    pub(super) fn dist2_to(&self, q: &[f32; 3]) -> f64 {
        (0..3).fold(0.0, |acc, a| {
            let (v, lo, hi) = (
                f64::from(q[a]),
                f64::from(self.lo[a]),
                f64::from(self.hi[a]),
            );
            let d = (lo - v).max(v - hi).max(0.0);
            acc + d * d
        })
    }
    /// Squared distance between two boxes (0 where they overlap), in `f32`: within a few
    /// 1e-7 relative of the exact value.
    pub(super) fn gap2_f32(&self, lo: &[f32; 3], hi: &[f32; 3]) -> f32 {
        let gap = |a: usize| super::box_dists::gap_f32(self.lo[a] - hi[a], lo[a] - self.hi[a]);
        let (x, y, z) = (gap(0), gap(1), gap(2));
        (x * x + y * y) + z * z
    }
    /// The box's diagonal, rounded up.
    pub(super) fn diagonal(&self) -> f64 {
        let d2 = (0..3).fold(0.0, |acc, a| {
            let d = f64::from(self.hi[a]) - f64::from(self.lo[a]);
            acc + d * d
        });
        d2.sqrt() * (1.0 + 1e-12)
    }
}

/// The tree over a subset's points.
pub(super) struct LeafTree {
    /// The points' coordinates in tree order, then a leaf's worth of infinities.
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// `order[i]`: the subset position of the `i`-th point in tree order.
    pub(super) order: Vec<u32>,
    /// Pre-order nodes; empty for no points.
    pub(super) nodes: Vec<Node>,
}

#[derive(Clone, Copy)]
struct Keyed {
    p: [f32; 3],
    i: u32,
}

/// An axis-aligned box, `(lo, hi)`.
type Aabb = ([f32; 3], [f32; 3]);

/// The box holding no point.
const EMPTY: Aabb = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);

fn union((alo, ahi): Aabb, (blo, bhi): Aabb) -> Aabb {
    (
        std::array::from_fn(|a| alo[a].min(blo[a])),
        std::array::from_fn(|a| ahi[a].max(bhi[a])),
    )
}

fn bounds(pts: &[Keyed]) -> Aabb {
    pts.iter().fold(EMPTY, |b, k| union(b, (k.p, k.p)))
}

/// The axis along which `b` is widest.
fn widest_axis((lo, hi): Aabb) -> usize {
    (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0)
}

/// `v`'s position in `f32::total_cmp`'s order, as an integer.
fn total_key(v: f32) -> i32 {
    #[allow(clippy::cast_possible_wrap)]
    let b = v.to_bits() as i32;
    #[allow(clippy::cast_sign_loss, clippy::cast_possible_wrap)]
    let flip = (((b >> 31) as u32) >> 1) as i32;
    b ^ flip
}

/// Sorts `pts` along `axis` (ties in their given order). A leaf's few points are ranked by
/// counting, free of the branches an insertion sort mispredicts: the insertion sort took
/// 3.5 ms of the build's 8.2 ms (KITTI scan of 120k points, one thread).
fn sort_along(pts: &mut [Keyed], axis: usize) {
    const SMALL: usize = 16;
    if pts.len() > SMALL {
        pts.sort_by(|a, b| a.p[axis].total_cmp(&b.p[axis]));
        return;
    }
    let mut keys = [i32::MAX; SMALL];
    for (key, k) in keys.iter_mut().zip(pts.iter()) {
        *key = total_key(k.p[axis]);
    }
    let mut sorted = [Keyed { p: [0.0; 3], i: 0 }; SMALL];
    for (i, k) in pts.iter().enumerate() {
        let key = keys.get(i).copied().unwrap_or(i32::MAX);
        // Smaller keys, and equal keys given earlier, go first.
        let rank: usize = keys
            .iter()
            .enumerate()
            .map(|(j, &o)| usize::from((o < key) | ((o == key) & (j < i))))
            .sum();
        if let Some(slot) = sorted.get_mut(rank) {
            *slot = *k;
        }
    }
    let n = pts.len();
    pts.copy_from_slice(sorted.get(..n).unwrap_or_default());
}

/// Builds the subtree over `pts` (tree positions from `first`) into `nodes` (exactly
/// `2·leaves − 1` slots, the first of them node `at` of the whole tree), guided by `hint`, a
/// box holding the points (tight or not).
fn build(pts: &mut [Keyed], first: u32, nodes: &mut [Node], at: u32, leaf: usize, hint: Aabb) {
    let n = pts.len();
    let Some((node, below)) = nodes.split_first_mut() else {
        return;
    };
    #[allow(clippy::cast_possible_truncation)]
    let end = first + n as u32;
    if n <= leaf || below.is_empty() {
        let (lo, hi) = bounds(pts);
        // Along the leaf's widest axis: consecutive members of a search lie close, so each
        // one's bound from the one before stays tight.
        let axis = widest_axis((lo, hi));
        sort_along(pts, axis);
        *node = Node {
            lo,
            hi,
            first,
            end,
            right: 0,
        };
        return;
    }
    let left_leaves = n.div_ceil(leaf) / 2;
    let m = left_leaves * leaf;
    let axis = widest_axis(hint);
    pts.select_nth_unstable_by(m, |a, b| a.p[axis].total_cmp(&b.p[axis]));
    let split = pts.get(m).map_or(0.0, |k| k.p[axis]);
    let (lp, rp) = pts.split_at_mut(m);
    let (ln, rn) = below.split_at_mut((2 * left_leaves - 1).min(below.len()));
    let (mut lh, mut rh) = (hint, hint);
    lh.1[axis] = split;
    rh.0[axis] = split;
    #[allow(clippy::cast_possible_truncation)]
    let (mid, right) = (first + m as u32, at + 1 + ln.len() as u32);
    if n > PAR_POINTS {
        rayon::join(
            || build(lp, first, ln, at + 1, leaf, lh),
            || build(rp, mid, rn, right, leaf, rh),
        );
    } else {
        build(lp, first, ln, at + 1, leaf, lh);
        build(rp, mid, rn, right, leaf, rh);
    }
    let (l, r) = (
        ln.first().copied().unwrap_or_default(),
        rn.first().copied().unwrap_or_default(),
    );
    let (lo, hi) = union((l.lo, l.hi), (r.lo, r.hi));
    *node = Node {
        lo,
        hi,
        first,
        end,
        right,
    };
}

impl LeafTree {
    /// Builds the tree over the points `xyz_m[subset[..]]` (every index in range), leaves of
    /// `leaf` points (at least 1); `order` refers to positions in `subset`.
    pub(super) fn new(xyz_m: &[[f32; 3]], subset: &[usize], leaf: usize) -> Self {
        let leaf = leaf.max(1);
        #[allow(clippy::cast_possible_truncation)]
        let mut keyed: Vec<Keyed> = subset
            .par_iter()
            .enumerate()
            .map(|(i, &at)| Keyed {
                p: xyz_m.get(at).copied().unwrap_or_default(),
                i: i as u32,
            })
            .collect();
        let leaves = keyed.len().div_ceil(leaf);
        let mut nodes = vec![Node::default(); (2 * leaves).saturating_sub(1)];
        let hint = keyed.par_chunks(4096).map(bounds).reduce(|| EMPTY, union);
        build(&mut keyed, 0, &mut nodes, 0, leaf, hint);
        // A leaf can be read as a whole block from its first point, even the last one.
        let axis = |a: usize| {
            let mut v: Vec<f32> = keyed.par_iter().map(|k| k.p[a]).collect();
            v.resize(v.len() + leaf.max(BLOCK), f32::INFINITY);
            v
        };
        Self {
            xs: axis(0),
            ys: axis(1),
            zs: axis(2),
            order: keyed.par_iter().map(|k| k.i).collect(),
            nodes,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.order.len()
    }

    /// The smallest node holding `id`'s points and at least `k` points (the root when none
    /// does).
    pub(super) fn ancestor_with(&self, id: u32, k: usize) -> Option<&Node> {
        let target = self.nodes.get(id as usize)?;
        let mut at = 0u32;
        let mut best = self.nodes.first()?;
        loop {
            let n = self.nodes.get(at as usize)?;
            if n.len() < k {
                return Some(best);
            }
            best = n;
            if at == id || n.is_leaf() {
                return Some(best);
            }
            // Children split the points at the right child's first point.
            let right = self.nodes.get(n.right as usize)?;
            at = if target.first < right.first {
                at + 1
            } else {
                n.right
            };
        }
    }

    /// The largest nodes of at most `points` points (or leaves), in tree order.
    pub(super) fn groups(&self, points: usize) -> Vec<u32> {
        let mut out = Vec::new();
        let mut stack = vec![0u32];
        while let Some(id) = stack.pop() {
            let Some(n) = self.nodes.get(id as usize) else {
                continue;
            };
            if n.is_leaf() || n.len() <= points {
                out.push(id);
            } else {
                stack.push(n.right);
                stack.push(id + 1);
            }
        }
        out
    }

    /// The squared distances from `q` to the [`BLOCK`] points from tree position `first`
    /// (infinite past the tree's last), in one fixed-length loop that compiles to vector code
    /// (inlined into the caller's instruction-set dispatch).
    #[inline(always)]
    pub(super) fn block<D: Dist2>(&self, q: &[f32; 3], first: usize) -> [D::Out; BLOCK] {
        let mut out = [D::INFINITY; BLOCK];
        let end = first + BLOCK;
        if let (Some(xs), Some(ys), Some(zs)) = (
            self.xs.get(first..end),
            self.ys.get(first..end),
            self.zs.get(first..end),
        ) && let (Ok(xs), Ok(ys), Ok(zs)) = (
            <&[f32; BLOCK]>::try_from(xs),
            <&[f32; BLOCK]>::try_from(ys),
            <&[f32; BLOCK]>::try_from(zs),
        ) {
            for (o, ((&x, &y), &z)) in out.iter_mut().zip(xs.iter().zip(ys).zip(zs)) {
                *o = D::dist2(q, &[x, y, z]);
            }
        }
        out
    }

    /// The point at tree position `i` (an infinite one past the last).
    pub(super) fn point(&self, i: usize) -> Option<[f32; 3]> {
        Some([*self.xs.get(i)?, *self.ys.get(i)?, *self.zs.get(i)?])
    }

    /// The `k` smallest squared distances (by `D`) from `q` to the tree's points, ascending,
    /// into `best` (cleared first; fewer when the tree holds fewer). Exact: a node is skipped
    /// only when its box lies farther than the current k-th distance by far more than the
    /// rounding of either, so a point it holds could not enter the list (ties at the k-th
    /// distance leave the same values whichever point is taken).
    pub(super) fn nearest<D: Dist2>(
        &self,
        q: &[f32; 3],
        bound: f64,
        k: usize,
        best: &mut Vec<D::Out>,
        stack: &mut Vec<(u32, f64)>,
    ) {
        best.clear();
        stack.clear();
        if self.nodes.is_empty() || k == 0 {
            return;
        }
        // Nodes beyond the bound hold none of the k nearest (margin far above rounding).
        let far = bound * bound * (1.0 + 1e-5);
        stack.push((0, 0.0));
        while let Some((id, d2)) = stack.pop() {
            if d2 > far {
                continue;
            }
            if best.len() == k {
                let w = best.last().map_or(f64::INFINITY, |&w| D::to_f64(w));
                // k zeros (exact copies) cannot be bettered: stop, or a point with thousands
                // of copies (no-returns kept as points) would read them all.
                if w == 0.0 {
                    break;
                }
                if d2 > w * (1.0 + 1e-5) {
                    continue;
                }
            }
            let Some(node) = self.nodes.get(id as usize) else {
                continue;
            };
            if node.is_leaf() {
                let (a, b) = (node.first as usize, node.end as usize);
                let block = self.block::<D>(q, a);
                let n = (b - a).min(BLOCK);
                // A leaf longer than a block (never with the search's leaf size) reads on.
                let rest = (a + n..b).filter_map(|i| Some(D::dist2(q, &self.point(i)?)));
                for v in block.into_iter().take(n).chain(rest) {
                    if best.len() == k {
                        if best.last().is_some_and(|w| D::cmp(&v, w).is_lt()) {
                            best.pop();
                        } else {
                            continue;
                        }
                    }
                    let at = best.partition_point(|w| D::cmp(w, &v).is_le());
                    best.insert(at, v);
                }
                continue;
            }
            let (a, b) = (id + 1, node.right);
            let (da, db) = (
                self.nodes
                    .get(a as usize)
                    .map_or(f64::INFINITY, |n| n.dist2_to(q)),
                self.nodes
                    .get(b as usize)
                    .map_or(f64::INFINITY, |n| n.dist2_to(q)),
            );
            // The nearer child is popped first.
            if da <= db {
                stack.push((b, db));
                stack.push((a, da));
            } else {
                stack.push((a, da));
                stack.push((b, db));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaf_sort_matches_a_stable_comparison_sort() {
        let mut seed = 11u64;
        for n in 0..=20 {
            for axis in 0..3 {
                #[allow(clippy::cast_possible_truncation)]
                let pts: Vec<Keyed> = (0..n)
                    .map(|i| {
                        seed = seed
                            .wrapping_mul(6_364_136_223_846_793_005)
                            .wrapping_add(1_442_695_040_888_963_407);
                        // Few distinct values, signed zeros among them: ties everywhere.
                        let v = [-1.5, -0.0, 0.0, 0.0, 2.25, 1e30][(seed >> 61) as usize % 6];
                        Keyed {
                            p: [v, -v, v * 0.5],
                            i,
                        }
                    })
                    .collect();
                let mut got = pts.clone();
                sort_along(&mut got, axis);
                let mut want = pts;
                want.sort_by(|a, b| a.p[axis].total_cmp(&b.p[axis]));
                let ids = |v: &[Keyed]| v.iter().map(|k| k.i).collect::<Vec<_>>();
                assert_eq!(ids(&got), ids(&want), "n = {n}, axis {axis}");
            }
        }
    }
}
