//! Mean, standard deviation, RMS and a summary of residuals for solver reports.

use serde::Serialize;

use super::percentile::percentile;

/// Mean of the values (`None` when empty). Summed in order, so results are reproducible.
#[must_use]
pub fn mean(values: &[f64]) -> Option<f64> {
    #[allow(clippy::cast_precision_loss)]
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Sample standard deviation (divisor `n − 1`, as PCL's outlier removal uses); `None` for
/// fewer than two values.
#[must_use]
pub fn sample_std(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|x| (x - m) * (x - m)).sum();
    #[allow(clippy::cast_precision_loss)]
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// Root mean square (`None` when empty).
#[must_use]
pub fn rms(values: &[f64]) -> Option<f64> {
    #[allow(clippy::cast_precision_loss)]
    (!values.is_empty())
        .then(|| (values.iter().map(|x| x * x).sum::<f64>() / values.len() as f64).sqrt())
}

/// Summary of a set of residuals or errors, as every solver and evaluator reports it. Units are
/// the caller's; field names in reports add them (`rms_px`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Summary {
    /// Number of finite values.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile (numpy's linear interpolation).
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl Summary {
    /// Summary of the finite values; `None` when there are none.
    #[must_use]
    pub fn of(values: &[f64]) -> Option<Self> {
        let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        Some(Self {
            count: v.len(),
            mean: mean(&v)?,
            rms: rms(&v)?,
            median: percentile(&v, 50.0)?,
            p95: percentile(&v, 95.0)?,
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&v), Some(2.5));
        assert!((sample_std(&v).unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((rms(&v).unwrap() - 7.5f64.sqrt()).abs() < 1e-15);
        let s = Summary::of(&[3.0, f64::NAN, 4.0]).unwrap();
        assert_eq!((s.count, s.mean, s.max), (2, 3.5, 4.0));
        assert!((s.rms - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(Summary::of(&[]), None);
        assert_eq!(sample_std(&[1.0]), None);
    }
}
