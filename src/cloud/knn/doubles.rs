//! Exact k-nearest-neighbour mean distances over double-precision positions, for Open3D-rule
//! SOR on clouds whose file stores doubles that `f32` cannot hold (Open3D computes on doubles,
//! so rounding them first could move a point across the threshold).
//!
//! One query per point on kiddo's tree over the `f64` positions, in parallel, results by index:
//! simpler and slower than [`super::knn`]'s grouped search over `f32` positions, and only used
//! for such files.

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use rayon::prelude::*;

use super::{KnnError, Tree, copy_runs, morton_order};

/// Open3D's `d` for every point of `subset` (indices into `xyz`, in range): the mean distance
/// to its `k` nearest points of the subset, the point itself included, `k` clipped to the
/// subset's size. Squared distances are `((dx² + dy²) + dz²)` in `f64`, as nanoflann's, and
/// summed as square roots in ascending order, as Open3D sums them.
///
/// # Errors
/// [`KnnError`] when the tree cannot be built.
pub(crate) fn open3d_mean_distances(
    xyz: &[[f64; 3]],
    subset: &[usize],
    k: usize,
) -> Result<Vec<f64>, KnnError> {
    let given: Vec<[f64; 3]> = subset.iter().filter_map(|&i| xyz.get(i).copied()).collect();
    let Some(k) = NonZero::new(k.min(given.len())) else {
        return Ok(Vec::new());
    };
    // Stored and queried in Morton order (of the f32 rounding: only locality depends on it),
    // as in `knn`: consecutive queries then walk the same nodes.
    #[allow(clippy::cast_possible_truncation)]
    let order = morton_order(
        &given
            .iter()
            .map(|p| p.map(|v| v as f32))
            .collect::<Vec<_>>(),
    );
    let points: Vec<[f64; 3]> = order
        .iter()
        .filter_map(|&i| given.get(i).copied())
        .collect();
    let tree = Tree::new_from_slice_parallel(&points).map_err(|e| KnnError {
        points: points.len(),
        reason: e.to_string(),
    })?;
    let dist2 = |a: &[f64; 3], b: &[f64; 3]| {
        let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        (dx * dx + dy * dy) + dz * dz
    };
    // A point with k exact copies (itself included) has k zero distances: no search (a leaf
    // of identical points cannot split, and kiddo would scan it whole for each of them).
    let copies = copy_runs(&points);
    let sorted: Vec<f64> = points
        .par_iter()
        .zip(&copies)
        .map_init(
            || (tree.create_scratch::<SquaredEuclidean<f64>>(), Vec::new()),
            |(scratch, s), (q, &c)| {
                if c as usize >= k.get() {
                    return 0.0;
                }
                let found = tree
                    .query(q)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .with_scratch(scratch)
                    .execute();
                s.clear();
                s.extend(
                    found
                        .iter()
                        .filter_map(|n| Some(dist2(q, points.get(n.item as usize)?))),
                );
                s.sort_by(f64::total_cmp);
                #[allow(clippy::cast_precision_loss)]
                let found = s.len() as f64;
                s.iter().fold(0.0_f64, |acc, &v| acc + v.sqrt()) / found
            },
        )
        .collect();
    let mut out = vec![0.0; sorted.len()];
    for (&pos, &d) in order.iter().zip(&sorted) {
        if let Some(o) = out.get_mut(pos) {
            *o = d;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_brute_force_on_doubles_f32_cannot_hold() {
        // Far from the origin, where f32 rounding (about 1e-4 m) would reorder neighbours.
        let mut state = 7_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            #[allow(clippy::cast_precision_loss)]
            let v = (state >> 11) as f64 / (1u64 << 53) as f64;
            v
        };
        let xyz: Vec<[f64; 3]> = (0..400)
            .map(|_| {
                [
                    1234.5 + next(),
                    -987.6 + next() * 0.01,
                    12.3 + next() * 0.001,
                ]
            })
            .collect();
        // Runs of exact copies around the k tested.
        let mut xyz = xyz;
        for (n, size) in [5usize, 6, 7, 49, 50, 51].into_iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let at = [1234.5 + n as f64 * 0.01, -987.6, 12.3];
            xyz.extend(std::iter::repeat_n(at, size));
        }
        let subset: Vec<usize> = (0..xyz.len()).filter(|i| i % 7 != 3).collect();
        for k in [1, 6, 50, 1000] {
            let got = open3d_mean_distances(&xyz, &subset, k).unwrap();
            let kk = k.min(subset.len());
            let want: Vec<f64> = subset
                .iter()
                .map(|&i| {
                    let mut s: Vec<f64> = subset
                        .iter()
                        .map(|&j| {
                            let (a, b) = (xyz[i], xyz[j]);
                            let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
                            (dx * dx + dy * dy) + dz * dz
                        })
                        .collect();
                    s.sort_by(f64::total_cmp);
                    #[allow(clippy::cast_precision_loss)]
                    let n = kk as f64;
                    s[..kk].iter().fold(0.0, |acc, &v| acc + v.sqrt()) / n
                })
                .collect();
            assert_eq!(got, want, "k {k}");
        }
        assert!(open3d_mean_distances(&xyz, &[], 5).unwrap().is_empty());
    }
}
