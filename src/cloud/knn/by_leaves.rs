//! The grouped search: the points of one small subtree (a group) share one list of the
//! leaves near it.
//!
//! The list holds every leaf whose box lies within `reach` of the group's box, so every point
//! within `reach` of a member is in it. A member searching radius r ≤ reach reads only the
//! listed leaves whose box is within r of it (each as one block of 16 points), and when at
//! least k of them lie within r its k nearest are among them, exactly. Each member tries
//! radii 5 % and 30 % above the k-th distance of the nearest of the 4 members answered just
//! before it, then the largest it can prove (the reach, tightened by the triangle inequality
//! from that member); one that fails them all (an isolated return) is answered by its own
//! tree query. The reach is the previous group's upper-quartile k-th distance times a margin
//! (groups in tree order are neighbours), or for a task's first group a proved bound. The
//! result never depends on the reach.

use std::num::NonZero;

use rayon::prelude::*;

use super::box_dists::BoxDists;
use super::keep_below::keep_where;
use super::row_dists::RowDists;
use super::{Dist2, Knn, Scratch};

/// Points per group sharing one list: 32 and 64 measured alike at k = 20, 32 about 10 %
/// faster at k = 2 and 50 (KITTI HDL-64 scan of 120k points, one thread).
const GROUP: usize = 32;

/// Groups per parallel task (each group's reach comes from the one before it).
const RUN: usize = 16;

/// The next group's reach over this group's upper-quartile k-th distance.
const GUESS_MARGIN: f64 = 1.6;

/// A list holding more points than this many times (group + k) is not used: its members
/// are answered by their own tree queries (a group of scattered outliers spans metres).
const LIST_OVER_NEED: usize = 200;

/// A member's in-radius distances, from `PAD_FROM` up to `PAD_TO`, are padded with infinities
/// to `PAD_TO` before sorting. Rust's sort takes 21 to 32 values in two halves, each by a
/// sorting network plus insertions, none at 26 (two halves of 13), and fewer than 21 by
/// insertions alone, whose branches the values decide: 3 % sooner at k = 20 (KITTI scan).
const PAD_FROM: usize = 13;
const PAD_TO: usize = 26;

/// A member's radius starts from the nearest of this many members answered just before it.
const NEAREST_OF: usize = 4;

impl Knn {
    /// The grouped search, results in tree order (run after run).
    pub(super) fn by_leaves<D, R>(
        &self,
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
    ) -> Vec<Vec<R>>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let groups = self.tree.groups(GROUP);
        groups
            .par_chunks(RUN)
            .map_init(Scratch::<D::Out>::default, |s, run| {
                let mut out = Vec::new();
                let mut guess = None;
                for &group in run {
                    guess = self
                        .group::<D, R>(group, k, f, guess, s, &mut out)
                        .map(|g| g * GUESS_MARGIN);
                }
                out
            })
            .collect()
    }

    /// One point's neighbours by its own tree query, and its k-th squared distance; `bound`
    /// is at or above its k-th distance (infinite when unknown).
    pub(super) fn one_point<D, R>(
        &self,
        p: &[f32; 3],
        bound: f64,
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
        s: &mut Scratch<D::Out>,
    ) -> (R, f64)
    where
        D: Dist2,
    {
        self.tree
            .nearest::<D>(p, bound, k.get(), &mut s.near, &mut s.stack);
        let dk2 = s.near.last().map_or(0.0, |&v| D::to_f64(v));
        (f(&s.near), dk2)
    }

    /// The neighbours of one group's points (node `group`), pushed to `out`; returns the next
    /// group's guess of the k-th neighbour distance.
    #[allow(clippy::too_many_lines)]
    fn group<D, R>(
        &self,
        group: u32,
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
        guess: Option<f64>,
        s: &mut Scratch<D::Out>,
        out: &mut Vec<R>,
    ) -> Option<f64>
    where
        D: Dist2,
    {
        let tree = &self.tree;
        let Some(&node) = tree.nodes.get(group as usize) else {
            return guess;
        };
        let members = node.first as usize..node.end as usize;
        let copies = node.lo == node.hi
            && tree
                .ancestor_with(group, k.get())
                .is_some_and(|a| a.len() >= k.get() && a.lo == a.hi);
        if copies {
            // Exact copies, at least k of them: k zero distances each.
            s.zeros.resize(k.get(), D::ZERO);
            let zeros = s.zeros.get(..k.get()).unwrap_or_default();
            out.extend(members.map(|_| f(zeros)));
            return guess;
        }
        let reach = match guess {
            Some(g) => g,
            None => {
                // Proved for every member: its k-th distance ≤ the first member's + the
                // distance between them ≤ the first member's + the box diagonal.
                let p = tree.point(node.first as usize).unwrap_or_default();
                let (_, d2) = self.one_point::<D, R>(&p, f64::INFINITY, k, f, s);
                (d2.sqrt() * (1.0 + 1e-5) + node.diagonal()) * (1.0 + 1e-9)
            }
        };
        let cap = LIST_OVER_NEED * (node.len() + k.get());
        if !self.list_leaves(&node, reach, cap, s) {
            // Too many candidates to share: one tree query per member.
            s.dks.clear();
            for i in members {
                let p = tree.point(i).unwrap_or_default();
                let (r, d2) = self.one_point::<D, R>(&p, f64::INFINITY, k, f, s);
                s.dks.push(d2.sqrt());
                out.push(r);
            }
            return upper_quartile(&mut s.dks);
        }
        let safe = reach * (1.0 - 1e-9);
        s.done.clear();
        for i in members {
            let p = tree.point(i).unwrap_or_default();
            let q = p.map(f64::from);
            // The nearest of the last members answered bounds this one's k-th distance.
            let recent = s.done.len().saturating_sub(NEAREST_OF);
            let (tight, first_r) = nearest_done(s.done.get(recent..).unwrap_or_default(), &q)
                .map_or((f64::INFINITY, reach / GUESS_MARGIN), |(d2, dk)| {
                    ((dk + d2.sqrt()) * (1.0 + 1e-5), dk)
                });
            let radius = safe.min(tight);
            let radii = [first_r * 1.05, first_r * 1.3, radius].map(|r| r.min(radius));
            let dk = if let Some((r, dk)) = self.member::<D, R>(&p, radii, k, f, s) {
                out.push(r);
                dk
            } else {
                // Far from the others (an isolated return): its own tree query, pruned from
                // the start by its proved bound, or by the k-th nearest of the points its last
                // try read when they were at least k.
                let read = (s.all.len() >= k.get()).then(|| {
                    let (_, kth, _) = s.all.select_nth_unstable_by(k.get() - 1, D::cmp);
                    D::to_f64(*kth).sqrt() * (1.0 + 1e-9)
                });
                let bound = read.map_or(tight, |b| b.min(tight));
                let (r, d2) = self.one_point::<D, R>(&p, bound, k, f, s);
                out.push(r);
                d2.sqrt()
            };
            s.done.push((q, dk));
        }
        s.dks.clear();
        s.dks.extend(s.done.iter().map(|&(_, dk)| dk));
        upper_quartile(&mut s.dks)
    }

    /// One member's neighbours among the listed leaves, trying each radius in turn (each at
    /// most the list's reach); `None` when fewer than k lie within the last.
    fn member<D, R>(
        &self,
        p: &[f32; 3],
        radii: [f64; 3],
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
        s: &mut Scratch<D::Out>,
    ) -> Option<(R, f64)>
    where
        D: Dist2,
    {
        let tree = &self.tree;
        s.arch.dispatch(BoxDists {
            p,
            boxes: &s.boxes,
            out: &mut s.box_d2,
        });
        let mut tried = -1.0;
        for r in radii {
            if r <= tried {
                continue;
            }
            tried = r;
            // A box within r of p passes whatever the f32 rounding (a few 1e-7 relative).
            #[allow(clippy::cast_possible_truncation)]
            let r2 = (r * r * (1.0 + 2e-5)) as f32;
            // The leaves hit, gathered without a branch per listed leaf (which of them a
            // member's radius reaches is not predictable), into room for every listed leaf.
            if s.hits.len() < s.spans.len() + 4 {
                s.hits.resize(s.spans.len() + 4, (0, 0));
            }
            let hit = keep_where(s.arch, &s.box_d2, r2, &s.spans, &mut s.hits);
            let t = D::below(r * r);
            s.arch.dispatch(RowDists::<D> {
                p,
                leaves: s.hits.get(..hit).unwrap_or_default(),
                tree,
                out: &mut s.all,
            });
            if s.all.len() < k.get() {
                continue;
            }
            // Room for the packed groups of four and for the padding.
            let room = (s.all.len() + 4).max(PAD_TO);
            if s.near.len() < room {
                s.near.resize(room, D::ZERO);
            }
            let len = keep_where(s.arch, &s.all, t, &s.all, &mut s.near);
            if len < k.get() {
                continue;
            }
            // Padded: the same values come first, sorted without data-dependent branches.
            let len = if (PAD_FROM..PAD_TO).contains(&len) {
                for v in s.near.get_mut(len..PAD_TO).unwrap_or_default() {
                    *v = D::INFINITY;
                }
                PAD_TO
            } else {
                len
            };
            let mut near = s.near.get_mut(..len).unwrap_or_default();
            if len > 2 * k.get() {
                near.select_nth_unstable_by(k.get() - 1, D::cmp);
                near = near.get_mut(..k.get()).unwrap_or_default();
            }
            D::sort(near);
            let near = s.near.get(..k.get()).unwrap_or_default();
            let dk = near.last().map_or(0.0, |&v| D::to_f64(v)).sqrt();
            return Some((f(near), dk));
        }
        None
    }

    /// Fills `s.boxes` and `s.spans` with the leaves whose box lies within `reach` of `node`'s
    /// box (and perhaps a few just beyond it), in tree order; false (list unusable) as soon as
    /// they hold more than `cap` points.
    fn list_leaves(
        &self,
        node: &super::leaf_tree::Node,
        reach: f64,
        cap: usize,
        s: &mut Scratch<impl Copy>,
    ) -> bool {
        let nodes = &self.tree.nodes;
        s.boxes.clear();
        s.spans.clear();
        s.ids.clear();
        // Box gaps in `f32` err by a few 1e-7 relative: the margin keeps every leaf within
        // `reach`, whatever the rounding.
        #[allow(clippy::cast_possible_truncation)]
        let r2 = (reach * reach * (1.0 + 1e-5)) as f32;
        let near = |id: u32| {
            nodes
                .get(id as usize)
                .is_some_and(|n| n.gap2_f32(&node.lo, &node.hi) <= r2)
        };
        if near(0) {
            s.ids.push(0);
        }
        let mut total = 0usize;
        while let Some(id) = s.ids.pop() {
            let Some(n) = nodes.get(id as usize) else {
                continue;
            };
            if n.is_leaf() {
                total += n.len();
                if total > cap {
                    return false;
                }
                s.boxes.push(n.lo, n.hi);
                s.spans.push((n.first, n.end));
            } else {
                // Left popped first: the list comes out in tree order.
                if near(n.right) {
                    s.ids.push(n.right);
                }
                if near(id + 1) {
                    s.ids.push(id + 1);
                }
            }
        }
        true
    }
}

/// The squared distance to the answered member nearest `q`, and that member's k-th distance.
fn nearest_done(done: &[([f64; 3], f64)], q: &[f64; 3]) -> Option<(f64, f64)> {
    done.iter()
        .map(|(p, dk)| {
            let (x, y, z) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            ((x * x + y * y) + z * z, *dk)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The upper quartile of `dks` (reordered), `None` when empty.
fn upper_quartile(dks: &mut [f64]) -> Option<f64> {
    let q3 = dks.len() * 3 / 4;
    if q3 >= dks.len() {
        return None;
    }
    dks.select_nth_unstable_by(q3, f64::total_cmp);
    dks.get(q3).copied()
}
