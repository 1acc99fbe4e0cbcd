//! The grouped search: Morton groups whose candidates are every point within a reach of the
//! group's bounding box, binned in a grid of cells over the box's two longest axes.
//!
//! A member inside the box finds every point within the reach of itself among the
//! candidates, wherever it sits in the box, so no member's proof shrinks by its offset from
//! the box's centre (as it would with a ball around the centre); and a member searching
//! radius r reads only the cells within r of it on both axes, so long lists shared by large
//! groups stay cheap per member. On a spinning scan's rings (points a few cm apart along
//! them, tens of cm across) a member reads about 2k candidates for its k nearest; candidates
//! within a ball of radius r + offset around the centre (the earlier design) were 4–5 k.

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use rayon::prelude::*;

use super::row_dists::RowDists;
use super::{Dist2, Knn, RUN, Scratch, norm};

/// Points per query group. Measured (CPU time of `cloud filter`, Open3D rules, KITTI HDL-64
/// scan of 120k points): 64 took 200 ms at k = 20 and 285 ms at k = 50, 32 took 220 and 315 ms,
/// 128 about the same as 64 (fewer gathers against longer lists, which the cells keep cheap).
const QUERY_GROUP: usize = 64;

/// The next group's reach over this group's upper-quartile k-th distance: 1.6 measured 10–25 %
/// faster than 1.1 or 1.3 (fewer members answered again, against a longer list for all).
const GUESS_MARGIN: f64 = 1.6;

/// Cell width over the reach: 0.35–0.5 measured alike, 1.0 5–8 % slower (more read per member).
const CELL_OF_REACH: f64 = 0.5;

/// Cells per axis of a candidate grid, at most.
const MAX_CELLS: usize = 32;

impl Knn {
    /// The slab search, results in Morton order.
    pub(super) fn by_groups<D, R>(
        &self,
        k: NonZero<usize>,
        f: &(impl Fn(&[D::Out]) -> R + Sync),
    ) -> Vec<R>
    where
        D: Dist2,
        R: Send + Sync + Copy,
    {
        let sg = QUERY_GROUP;
        let runs: Vec<Vec<R>> = self
            .sorted_xyz_m
            .par_chunks(sg * RUN)
            .enumerate()
            .map_init(
                || Scratch::<D::Out>::new(&self.tree),
                |scratch, (r, run)| {
                    let mut out = Vec::with_capacity(run.len());
                    let mut guess = None;
                    for (g, group) in run.chunks(sg).enumerate() {
                        let first = r * sg * RUN + g * sg;
                        let copies = self
                            .copies
                            .get(first..first + group.len())
                            .unwrap_or_default();
                        guess = self
                            .group::<D, R>(group, copies, k, f, guess, scratch, &mut out)
                            .map(|g| g * GUESS_MARGIN);
                    }
                    out
                },
            )
            .collect();
        runs.into_iter().flatten().collect()
    }

    /// The neighbours of one group, pushed to `out`; returns the next group's guess of the
    /// k-th neighbour distance.
    ///
    /// The candidates are the points within `reach` (the guess) of the group's box, so every
    /// point within `reach` of a member is one: a member with at least k candidates within
    /// r ≤ reach has its k nearest among them, exactly. Each member tries radii 5 % and 30 %
    /// above the previous member's k-th distance, then the largest it can prove (the reach,
    /// tightened by the triangle inequality from the previous member), reading only the slabs
    /// within r of it; one that fails them all is answered by the k-d tree, and a group whose
    /// list would be too long is split. The result never depends on the guess.
    #[allow(clippy::too_many_arguments, clippy::too_many_lines)]
    fn group<D, R>(
        &self,
        group: &[[f32; 3]],
        copies: &[u32],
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
        if copies.len() == group.len() && copies.iter().all(|&c| c as usize >= k.get()) {
            s.zeros.resize(k.get(), D::ZERO);
            let zeros = s.zeros.get(..k.get()).unwrap_or_default();
            out.extend(group.iter().map(|_| f(zeros)));
            return guess;
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in group {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let extent: [f64; 3] = std::array::from_fn(|a| f64::from(hi[a]) - f64::from(lo[a]));
        let reach = match guess {
            Some(g) => g,
            None => {
                // The proved bound: a member's k-th distance ≤ r_c + |q − c| ≤ r_c + h.
                let c: [f64; 3] =
                    std::array::from_fn(|a| 0.5 * (f64::from(lo[a]) + f64::from(hi[a])));
                let rc2 = self
                    .tree
                    .query(&c)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .with_scratch(&mut s.nearest)
                    .execute()
                    .iter()
                    .fold(0.0_f64, |m, n| m.max(n.distance));
                rc2.sqrt() + 0.5 * norm(extent) * (1.0 + 1e-9)
            }
        };
        if !self.boxes.gather(
            pts,
            &(lo, hi),
            reach,
            40 * (group.len() + k.get()),
            &mut s.gather,
            &mut s.cand,
        ) {
            if group.len() > 1 {
                let half = group.len() / 2;
                let (a, b) = group.split_at(half);
                let (ca, cb) = copies.split_at(half.min(copies.len()));
                let ga = self.group::<D, R>(a, ca, k, f, Some(reach), s, out);
                let next = ga.or(Some(reach));
                return self.group::<D, R>(b, cb, k, f, next, s, out);
            }
            let [p] = group else { return Some(reach) };
            let (r, d2) = self.one_point::<D, R>(p, k, f, s);
            out.push(r);
            return Some(d2.sqrt() * 1.05);
        }
        // Cells over the box's two longest axes, widened by the reach, about half the reach
        // wide: a member searching radius r reads the cells within r of it on both.
        let mut axes = [0usize, 1, 2];
        axes.sort_by(|&i, &j| extent[j].total_cmp(&extent[i]));
        let [a1, a2, _] = axes;
        let cell_m = reach * CELL_OF_REACH;
        let grid = |a: usize| {
            let base = f64::from(lo[a]) - reach;
            let span = extent[a] + 2.0 * reach;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let n = ((span / cell_m).ceil() as usize).clamp(1, MAX_CELLS);
            #[allow(clippy::cast_precision_loss)]
            let inv = if span > 0.0 && span.is_finite() {
                n as f64 / span
            } else {
                0.0
            };
            (base, inv, n)
        };
        let (g1, g2) = (grid(a1), grid(a2));
        // Monotone in x (rounding is), so a point between two bounds lies between their cells.
        let bin = |x: f64, (base, inv, n): (f64, f64, usize)| {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let b = ((x - base) * inv) as usize;
            b.min(n - 1)
        };
        let n1 = g1.2;
        s.cell_of.clear();
        s.cell_of.extend(s.cand.iter().map(|&i| {
            pts.get(i as usize).map_or(0, |p| {
                bin(f64::from(p[a2]), g2) * n1 + bin(f64::from(p[a1]), g1)
            })
        }));
        let cells = n1 * g2.2;
        s.start.clear();
        s.start.resize(cells + 1, 0);
        for &c in &s.cell_of {
            if let Some(n) = s.start.get_mut(c + 1) {
                *n += 1;
            }
        }
        for i in 0..cells {
            let below = s.start.get(i).copied().unwrap_or(0);
            if let Some(n) = s.start.get_mut(i + 1) {
                *n += below;
            }
        }
        s.fill.clear();
        s.fill.extend_from_slice(&s.start);
        for v in [&mut s.xs, &mut s.ys, &mut s.zs] {
            v.clear();
            v.resize(s.cand.len(), 0.0);
        }
        for (&i, &c) in s.cand.iter().zip(&s.cell_of) {
            let (Some(p), Some(slot)) = (pts.get(i as usize), s.fill.get_mut(c)) else {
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
        s.retry.clear();
        let safe = reach * (1.0 - 1e-9);
        let mut prev: Option<([f64; 3], f64)> = None;
        let base_out = out.len();
        for (j, p) in group.iter().enumerate() {
            let q = p.map(f64::from);
            let (tight, first_r) = prev.map_or((f64::INFINITY, safe), |(pq, dk)| {
                let d = norm(std::array::from_fn(|a| q[a] - pq[a]));
                ((dk + d) * (1.0 + 1e-5), dk)
            });
            let radius = safe.min(tight);
            let mut found = false;
            let mut tried = 0.0;
            for r in [first_r * 1.05, first_r * 1.3, radius].map(|r| r.min(radius)) {
                if r <= tried {
                    continue;
                }
                tried = r;
                // The cells that can hold a point within r of q on both axes (the margin far
                // above the rounding of q ± r).
                let span = |a: usize, g| {
                    let m = 1e-12 * (q[a].abs() + r);
                    (bin(q[a] - r - m, g), bin(q[a] + r + m, g))
                };
                let ((from1, to1), (from2, to2)) = (span(a1, g1), span(a2, g2));
                s.rows.clear();
                for row in from2..=to2 {
                    s.rows.push((
                        s.start.get(row * n1 + from1).copied().unwrap_or(0),
                        s.start.get(row * n1 + to1 + 1).copied().unwrap_or(0),
                    ));
                }
                let t = D::below(r * r);
                let len = s.arch.dispatch(RowDists::<D> {
                    p,
                    rows: &s.rows,
                    xs: &s.xs,
                    ys: &s.ys,
                    zs: &s.zs,
                    t,
                    out: &mut s.all,
                });
                if len < k.get() {
                    continue;
                }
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
                let mut near = s.near.get_mut(..len).unwrap_or_default();
                if len > 2 * k.get() {
                    near.select_nth_unstable_by(k.get() - 1, D::cmp);
                    near = near.get_mut(..k.get()).unwrap_or_default();
                }
                D::sort(near);
                found = true;
                break;
            }
            let Some(near) = s.near.get(..k.get()).filter(|_| found) else {
                if tight.is_finite() {
                    // Answered after the group, from a list gathered within its proved
                    // bound (cheaper than a tree query); a placeholder keeps the order.
                    s.retry.push((j, tight));
                    s.zeros.resize(k.get(), D::ZERO);
                    out.push(f(s.zeros.get(..k.get()).unwrap_or_default()));
                    continue;
                }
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
        let q3 = s.dks.len() * 3 / 4;
        if q3 < s.dks.len() {
            s.dks.select_nth_unstable_by(q3, f64::total_cmp);
        }
        let next = s.dks.get(q3).copied();
        if !s.retry.is_empty() {
            let retry = std::mem::take(&mut s.retry);
            let members: Vec<[f32; 3]> = retry
                .iter()
                .filter_map(|&(j, _)| group.get(j).copied())
                .collect();
            let bound = retry.iter().fold(0.0_f64, |m, &(_, b)| m.max(b));
            let mut answers = Vec::with_capacity(members.len());
            // Every member's k-th distance is within the bound: each succeeds.
            self.group::<D, R>(&members, &[], k, f, Some(bound), s, &mut answers);
            for (&(j, _), r) in retry.iter().zip(answers) {
                if let Some(o) = out.get_mut(base_out + j) {
                    *o = r;
                }
            }
            s.retry = retry;
        }
        next
    }
}
