//! Order statistics: percentiles with numpy's default (linear) interpolation, median, MAD.

/// The `q`-th percentile (`q` in 0..=100) of the finite values, interpolated linearly between
/// order statistics exactly as `numpy.percentile(x, q)` (method `linear`) does. `None` when
/// there is no finite value or `q` is outside 0..=100.
#[must_use]
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if !(0.0..=100.0).contains(&q) {
        return None;
    }
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    #[allow(clippy::cast_precision_loss)]
    let pos = q / 100.0 * (v.len() - 1) as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    let frac = pos - pos.floor();
    Some(v[lo] + (v[hi] - v[lo]) * frac)
}

/// The median of the finite values (the mean of the two middle ones for an even count).
#[must_use]
pub fn median(values: &[f64]) -> Option<f64> {
    percentile(values, 50.0)
}

/// Median absolute deviation from the median, unscaled (multiply by 1.4826 for a Gaussian σ).
#[must_use]
pub fn mad(values: &[f64]) -> Option<f64> {
    let m = median(values)?;
    let dev: Vec<f64> = values
        .iter()
        .filter(|x| x.is_finite())
        .map(|x| (x - m).abs())
        .collect();
    median(&dev)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_linear_percentiles() {
        // numpy.percentile([1, 2, 3, 4, 10], [0, 25, 50, 90, 100]) = [1, 2, 3, 7.6, 10]
        let v = [4.0, 1.0, 10.0, 3.0, 2.0];
        let expect = [
            (0.0, 1.0),
            (25.0, 2.0),
            (50.0, 3.0),
            (90.0, 7.6),
            (100.0, 10.0),
        ];
        for (q, e) in expect {
            assert!((percentile(&v, q).unwrap() - e).abs() < 1e-12, "q {q}");
        }
        assert_eq!(median(&[1.0, 2.0, 3.0, 4.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN]), None);
        assert_eq!(percentile(&v, 101.0), None);
        // |x - 3| = [1, 2, 7, 0, 1] → median 1.
        assert_eq!(mad(&v), Some(1.0));
    }
}
