//! The points every filter may use: LiDAR no-returns at exactly (0, 0, 0) and points with a NaN
//! or infinite coordinate are dropped first and counted. SOR alone may keep the no-returns as
//! ordinary points ([`NoReturns::Keep`]): Open3D and PCL do, and on a raw scan with many of
//! them (Livox writes one per missed return) their statistics, and so the kept set, change.

use serde::{Deserialize, Serialize};

/// What happens to points at exactly (0, 0, 0).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum NoReturns {
    /// Dropped and counted before anything else: they are no geometry.
    #[default]
    Drop,
    /// Ordinary points, as Open3D and PCL treat them (to reproduce a peer on a raw scan).
    Keep,
}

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
    valid_points_with(xyz_m, NoReturns::Drop)
}

/// [`valid_points`], with the no-returns kept as usable points (and not counted) when
/// `no_returns` is [`NoReturns::Keep`].
#[must_use]
pub fn valid_points_with(xyz_m: &[[f32; 3]], no_returns: NoReturns) -> ValidPoints {
    let keep_zero = no_returns == NoReturns::Keep;
    let mut indices = Vec::with_capacity(xyz_m.len());
    let (mut no_return, mut non_finite) = (0, 0);
    for (i, p) in xyz_m.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            non_finite += 1;
        } else if !keep_zero && p.iter().all(|&c| c == 0.0) {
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
        let kept = valid_points_with(
            &[[0.0; 3], [f32::NAN, 0.0, 0.0], [-0.0; 3]],
            NoReturns::Keep,
        );
        assert_eq!(kept.indices, vec![0, 2]);
        assert_eq!((kept.no_return, kept.non_finite), (0, 1));
    }
}
