//! Which search answers a cloud: Morton groups sharing candidate lists, or one k-d tree query
//! per point, chosen from the cloud's measured shape.
//!
//! A group pays when its members' neighbourhoods overlap: every member reads the candidates
//! near the group's box, and the box's size `h` (half-diagonal) against `r_k` (the k-th
//! neighbour distance) says how much of the list a member shares. On a spinning scan 32
//! Morton-consecutive points run along a ring (rings 0.1–1 m apart at 10–80 m, points a few
//! cm apart along them): at k = 2, `h` is many times `r_k` and one query per point is faster;
//! at k ≥ 20 the groups' shared lists pay on every cloud measured. The ratio is measured on a
//! fixed sample of groups, so the
//! choice, like the results, is the same at any thread count; the results do not depend on
//! the choice at all (both searches are exact).

use std::num::NonZero;

use kiddo::SquaredEuclidean;

use super::{GROUP, Knn};

/// Groups sampled to measure the shape (every n-th group, evenly spread).
const SAMPLED_GROUPS: usize = 64;

/// Above this median `h / r_k`, per-point queries are chosen. The spread is 5.6–8.3 at k = 2
/// on `bench/peers/real_speed.py`'s KITTI HDL-64 scans, 2.9–3.3 at k = 20 and 2.0–2.4 at k = 50;
/// generated volumes measure below 1.5. CPU time of `cloud filter` (Open3D rules, 2 busy
/// cores), per-point against groups: at k = 2 116 against 125 ms on a 120k-point scan, 55–59
/// against 74–79 ms on 62k–65k, 132 against 168 ms on a `synth field` rosette; at k = 20 the
/// groups took 0.53–0.85× the per-point time on the same clouds, at k = 50 0.36–0.57×.
const MAX_GROUP_SPREAD: f64 = 4.0;

/// The search [`Knn::map_neighbours`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Search {
    /// Morton groups sharing one candidate list.
    Groups,
    /// One k-d tree query per point.
    PerPoint,
}

impl Knn {
    /// The median, over sampled groups, of the group box's half-diagonal over the k-th
    /// neighbour distance at its centre (`None` for fewer than two groups or zero distances).
    pub(crate) fn group_spread(&self, k: NonZero<usize>) -> Option<f64> {
        let groups = self.sorted_xyz_m.len() / GROUP;
        if groups < 2 {
            return None;
        }
        let step = (groups / SAMPLED_GROUPS).max(1);
        let mut scratch = self.tree.create_scratch::<SquaredEuclidean<f64>>();
        let mut ratios: Vec<f64> = (0..groups)
            .step_by(step)
            .filter_map(|g| {
                let group = self.sorted_xyz_m.get(g * GROUP..(g + 1) * GROUP)?;
                let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for p in group {
                    for a in 0..3 {
                        lo[a] = lo[a].min(f64::from(p[a]));
                        hi[a] = hi[a].max(f64::from(p[a]));
                    }
                }
                let c: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
                let h = 0.5 * super::norm(std::array::from_fn(|a| hi[a] - lo[a]));
                let rk2 = self
                    .tree
                    .query(&c)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .with_scratch(&mut scratch)
                    .execute()
                    .iter()
                    .fold(0.0_f64, |m, n| m.max(n.distance));
                (rk2 > 0.0).then(|| h / rk2.sqrt())
            })
            .collect();
        let mid = ratios.len() / 2;
        if mid >= ratios.len() {
            return None;
        }
        ratios.select_nth_unstable_by(mid, f64::total_cmp);
        ratios.get(mid).copied()
    }

    /// The search for `k` neighbours on this cloud.
    pub(crate) fn search_for(&self, k: NonZero<usize>) -> Search {
        match self.group_spread(k) {
            Some(s) if s > MAX_GROUP_SPREAD => Search::PerPoint,
            _ => Search::Groups,
        }
    }
}
