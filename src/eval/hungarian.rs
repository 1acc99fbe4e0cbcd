//! Minimum-cost assignment of a rectangular `f64` cost matrix (rows ≤ columns), by shortest
//! augmenting paths with potentials (the O(n²m) Hungarian / Jonker–Volgenant scheme).
//!
//! Written here rather than taken from `pathfinding` (its `kuhn_munkres` needs integer-like
//! `Ord` weights, so metres would have to be quantised, which changes ties and optima) — the
//! algorithm is ~50 lines. Deterministic: ties are resolved by the lowest column index.

/// For each row, the column assigned to it. `cost[r][c]` must be finite; `rows ≤ cols`.
pub(crate) fn assign(cost: &[Vec<f64>], cols: usize) -> Vec<usize> {
    let n = cost.len();
    let m = cols;
    if n == 0 || m < n {
        return Vec::new();
    }
    let c = |i: usize, j: usize| -> f64 {
        cost.get(i)
            .and_then(|r| r.get(j))
            .copied()
            .unwrap_or(f64::INFINITY)
    };
    // 1-based arrays as in the classic formulation; column 0 is the virtual start.
    let mut u = vec![0.0_f64; n + 1];
    let mut v = vec![0.0_f64; m + 1];
    let mut p = vec![0_usize; m + 1]; // p[j]: row (1-based) matched to column j
    let mut way = vec![0_usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0_usize;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0_usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = c(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            if j1 == 0 {
                // Only possible with non-finite costs; callers pass finite ones.
                return Vec::new();
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut row_to_col = vec![0_usize; n];
    for (j, &row) in p.iter().enumerate().skip(1) {
        if row > 0
            && let Some(slot) = row_to_col.get_mut(row - 1)
        {
            *slot = j - 1;
        }
    }
    row_to_col
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total(cost: &[Vec<f64>], a: &[usize]) -> f64 {
        a.iter().enumerate().map(|(r, &c)| cost[r][c]).sum()
    }

    /// Brute force over all injections rows → columns.
    fn brute(cost: &[Vec<f64>], cols: usize) -> f64 {
        fn rec(cost: &[Vec<f64>], r: usize, used: &mut Vec<bool>, best: &mut f64, acc: f64) {
            if r == cost.len() {
                *best = best.min(acc);
                return;
            }
            for c in 0..used.len() {
                if !used[c] {
                    used[c] = true;
                    rec(cost, r + 1, used, best, acc + cost[r][c]);
                    used[c] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        rec(cost, 0, &mut vec![false; cols], &mut best, 0.0);
        best
    }

    #[test]
    fn optimal_on_random_matrices() {
        // A small LCG keeps the test free of a rand dependency.
        let mut s = 12345_u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in 1..=5 {
            for m in n..=6 {
                for _ in 0..20 {
                    let cost: Vec<Vec<f64>> =
                        (0..n).map(|_| (0..m).map(|_| next()).collect()).collect();
                    let a = assign(&cost, m);
                    assert_eq!(a.len(), n);
                    let mut seen = a.clone();
                    seen.sort_unstable();
                    seen.dedup();
                    assert_eq!(seen.len(), n, "columns used once");
                    assert!((total(&cost, &a) - brute(&cost, m)).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn greedy_is_not_optimal_here() {
        // Greedy takes (0,0)=1 then (1,1)=10 → 11; optimal (0,1)+(1,0) = 2+2 = 4.
        let cost = vec![vec![1.0, 2.0], vec![2.0, 10.0]];
        assert_eq!(assign(&cost, 2), vec![1, 0]);
    }
}
