//! Which search answers a cloud: Morton groups sharing candidate lists, or one k-d tree query
//! per point, chosen from the cloud's measured shape.
//!
//! A group pays when its members' neighbourhoods overlap: a member reads the candidates within
//! about `r_k + e` of the group's centre (`r_k` its k-th neighbour distance, `e ≤ h` its offset
//! from the centre, `h` the group box's half-diagonal), so the work per member grows as
//! `((r_k + h) / r_k)³`. On dense, isotropic clouds `h` is a fraction of `r_k` and the groups
//! win; on a spinning scan 32 Morton-consecutive points run along a ring (rings 0.1–1 m apart
//! at 10–80 m, points a few cm apart along them), `h` is many times `r_k` at small k, and one
//! query per point is faster (at larger k the groups' shared lists still pay on such scans). The ratio is measured on a fixed sample of groups, so the
//! choice, like the results, is the same at any thread count; the results do not depend on
//! the choice at all (both searches are exact).

use std::num::NonZero;

use kiddo::SquaredEuclidean;

use super::{GROUP, Knn};

/// Groups sampled to measure the shape (every n-th group, evenly spread).
const SAMPLED_GROUPS: usize = 64;

/// Above this median `h / r_k`, per-point queries are chosen. Measured on 2 busy cores (SOR,
/// Open3D rules, in-process, `bench/peers/real_speed.py`'s KITTI HDL-64 scans): the spread is
/// 5.6–8.3 at k = 2, where per-point queries took 0.56 s against the groups' 0.81 s on 120k
/// points (0.38 against 0.52 s on 62k); 2.9–3.3 at k = 20, where both took about the same;
/// 2.0–2.4 at k = 50, where the groups were 2–3× faster. Generated volumes and rosette scans
/// measure below 1.5.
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
