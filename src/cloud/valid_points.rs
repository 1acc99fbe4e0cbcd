//! The points every filter may use: LiDAR no-returns at exactly (0, 0, 0) and points with a NaN
//! or infinite coordinate are dropped first and counted.

/// The usable points of a cloud and what was dropped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ValidPoints {
    /// Indices (into the input) of the points with three finite coordinates, not all zero,
    /// ascending.
    pub indices: Vec<usize>,
    /// Points at exactly (0, 0, 0) (Livox no-return), `-0.0` included.
    pub no_return: usize,
    /// Points with a NaN or infinite coordinate.
    pub non_finite: usize,
}

/// Splits the points into usable ones and the two kinds that are dropped. A point that is both
/// non-finite and partly zero counts as non-finite.
#[must_use]
pub fn valid_points(xyz_m: &[[f32; 3]]) -> ValidPoints {
    let mut indices = Vec::with_capacity(xyz_m.len());
    let (mut no_return, mut non_finite) = (0, 0);
    for (i, p) in xyz_m.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            non_finite += 1;
        } else if p.iter().all(|&c| c == 0.0) {
            no_return += 1;
        } else {
            indices.push(i);
        }
    }
    ValidPoints {
        indices,
        no_return,
        non_finite,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_and_counts_no_returns_and_non_finite_points() {
        let v = valid_points(&[
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [-0.0, 0.0, -0.0],
            [f32::NAN, 0.0, 0.0],
            [0.0, f32::INFINITY, 1.0],
            [0.0, 0.0, 1e-30],
        ]);
        assert_eq!(v.indices, vec![0, 5]);
        assert_eq!((v.no_return, v.non_finite), (2, 2));
    }
}
