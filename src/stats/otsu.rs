//! Otsu's threshold of a histogram, with scikit-image's exact rules
//! (`skimage/filters/rank/generic_cy.pyx::_kernel_otsu`, v0.26).

/// The Otsu threshold bin of a histogram: the `i` maximising the between-class variance of
/// the classes `[0, i]` and `(i, n)`, computed as scikit-image computes it:
///
/// - integer class counts and sums, with `t = (pop − q1)·mu1 − mu2·q1` and
///   `σ_b = t² / (q1·(pop − q1))` in `f64`;
/// - empty bins are skipped, and the loop stops when the lower class holds every pixel, so a
///   histogram with a single occupied bin (a uniform window) gives 0;
/// - ties take the first maximum (`σ_b > max` strictly).
///
/// An empty histogram gives 0.
#[must_use]
pub fn otsu_bin(hist: &[u64]) -> usize {
    otsu_scan(hist).max_i
}

/// [`otsu_bin`]'s finished scan (the bin is its `max_i`; it also gives the class gap).
#[must_use]
pub fn otsu_scan(hist: &[u64]) -> OtsuScan {
    let pop: u64 = hist.iter().sum();
    let mu: u64 = hist.iter().enumerate().map(|(i, &h)| i as u64 * h).sum();
    let Some((&h0, rest)) = hist.split_first() else {
        return OtsuScan::new(0, 0, 0);
    };
    let mut state = OtsuScan::new(pop, mu, h0);
    for (i, &p) in rest.iter().enumerate() {
        if p > 0 && !state.add(i + 1, p) {
            break;
        }
    }
    state
}

/// `v as f64` through `i64`: one instruction on x86-64, where `u64 → f64` takes several (the
/// scans convert counts at every bin). Equal to `v as f64` for every count below 2^63.
#[inline]
#[must_use]
pub fn count_f64(v: u64) -> f64 {
    #[allow(clippy::cast_possible_wrap, clippy::cast_precision_loss)]
    let f = v as i64 as f64;
    f
}

/// The running state of the Otsu scan over bins in increasing order (shared with the sliding
/// local Otsu, which visits only the occupied bins).
#[derive(Clone, Copy, Debug)]
pub struct OtsuScan {
    pop: u64,
    pop_f: f64,
    mu: i64,
    q1: u64,
    mu1: i64,
    max_sigma: f64,
    best_q1: u64,
    best_mu1: i64,
    /// The best bin so far.
    pub max_i: usize,
}

impl OtsuScan {
    /// A scan over a histogram of `pop` values summing to `mu`, whose bin 0 holds `h0`.
    #[must_use]
    pub fn new(pop: u64, mu: u64, h0: u64) -> Self {
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_wrap)]
        Self {
            pop,
            pop_f: pop as f64,
            mu: mu as i64,
            q1: h0,
            mu1: 0,
            max_sigma: 0.0,
            best_q1: 0,
            best_mu1: 0,
            max_i: 0,
        }
    }

    /// Adds the occupied bin `i` (> 0, increasing) holding `p > 0` values; `false` when the
    /// scan is over (the lower class holds everything).
    #[inline]
    pub fn add(&mut self, i: usize, p: u64) -> bool {
        self.q1 += p;
        if self.q1 == self.pop {
            return false;
        }
        #[allow(clippy::cast_possible_wrap)]
        {
            self.mu1 += i as i64 * p as i64;
        }
        let mu2 = self.mu - self.mu1;
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_wrap)]
        let (q1_f, mu1_f, mu2q1) = (
            count_f64(self.q1),
            self.mu1 as f64,
            (mu2 * self.q1 as i64) as f64,
        );
        let t = (self.pop_f - q1_f) * mu1_f - mu2q1;
        let sigma = (t * t) / (q1_f * (self.pop_f - q1_f));
        // `i < max_i` only matters when bins are visited out of order (pruned local Otsu):
        // the smallest index among equal maxima is skimage's first maximum.
        if sigma > self.max_sigma || (sigma == self.max_sigma && i < self.max_i && sigma > 0.0) {
            self.max_sigma = sigma;
            self.max_i = i;
            self.best_q1 = self.q1;
            self.best_mu1 = self.mu1;
        }
        true
    }

    /// Moves the scan to the state after all bins below some bin: `q1` values summing to
    /// `mu1` (to visit a later run of bins out of order).
    pub fn resume(&mut self, q1: u64, mu1: u64) {
        self.q1 = q1;
        #[allow(clippy::cast_possible_wrap)]
        {
            self.mu1 = mu1 as i64;
        }
    }

    /// Starts the running maximum at `sigma`, the exact `σ` of some scored bin not yet added
    /// (so bins below it are not taken; the bin itself still is, when added).
    pub fn seed_max(&mut self, sigma: f64) {
        self.max_sigma = sigma;
        self.max_i = usize::MAX;
    }

    /// The best between-class variance so far (skimage's `max_sigma_b`).
    #[must_use]
    pub fn max_sigma(&self) -> f64 {
        self.max_sigma
    }

    /// Whether the two classes' means at the best split differ by at least `gap` bins,
    /// exactly: `mu2/q2 − mu1/q1 ≥ gap` multiplied through by `q1·q2 > 0`, in integers, so no
    /// division and no rounding. No split scored (a uniform histogram) counts as a gap of 0.
    #[must_use]
    pub fn gap_at_least(&self, gap: u8) -> bool {
        // Every value of the upper class is above every value of the lower one.
        if gap == 0 {
            return true;
        }
        let q1 = i128::from(self.best_q1);
        let q2 = i128::from(self.pop) - q1;
        if q1 == 0 || q2 <= 0 {
            return false;
        }
        let mu1 = i128::from(self.best_mu1);
        let mu2 = i128::from(self.mu) - mu1;
        mu2 * q1 - mu1 * q2 >= i128::from(gap) * q1 * q2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_levels_split_between_them_and_uniform_gives_zero() {
        let mut h = vec![0u64; 256];
        h[40] = 10;
        h[200] = 30;
        assert_eq!(otsu_bin(&h), 40);
        let mut scan = OtsuScan::new(40, 10 * 40 + 30 * 200, 0);
        scan.add(40, 10);
        scan.add(200, 30);
        // Class means 40 and 200: a gap of exactly 160.
        assert!(scan.gap_at_least(160) && !scan.gap_at_least(161));
        // Class means 5/3 and 101/3: a gap of exactly 32, which the two `f64` means put at
        // 31.999999999999996.
        let mut e = vec![0u64; 256];
        (e[1], e[2], e[33], e[34]) = (1, 2, 1, 2);
        let exact = otsu_scan(&e);
        assert_eq!(exact.max_i, 2);
        assert!(exact.gap_at_least(32) && !exact.gap_at_least(33));
        let mut u = vec![0u64; 256];
        u[77] = 5;
        assert_eq!(otsu_bin(&u), 0);
        assert_eq!(otsu_bin(&[]), 0);
        assert_eq!(otsu_bin(&[0; 4]), 0);
        // Values {0, 9}: the loop stops at 9 (q1 == pop) before scoring, so 0.
        let mut z = vec![0u64; 16];
        z[0] = 3;
        z[9] = 3;
        assert_eq!(otsu_bin(&z), 0);
    }

    #[test]
    fn ties_take_the_first_maximum() {
        // Symmetric histogram 1,0,0,1,1,0,0,1 over bins 0..8: thresholds 0 and 4 score alike?
        // Here: bins 2 and 5 with equal counts, and 8: split after 2 or after 5.
        let mut h = vec![0u64; 10];
        h[1] = 2;
        h[5] = 2;
        h[9] = 2;
        // σ_b(1) = σ_b(5) by symmetry; the first (1) wins.
        assert_eq!(otsu_bin(&h), 1);
    }
}
