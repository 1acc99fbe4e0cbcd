//! TSPFA stage 1's split of a cloud into a dense centre and a sparse edge.
//!
//! Paper 001 splits at "within 0.3 m of the LiDAR". A Livox rosette scanner is densest around
//! its boresight (the x axis, forward), at every range, so by default the split is the distance
//! from that axis, `√(y² + z²) < split_m`; [`PartitionMode::Range`] takes the distance from the
//! origin instead. [`PartitionMode::Density`] (beyond the paper) measures the local spacing and
//! lets the data choose: see [`partition`].

use serde::{Deserialize, Serialize};

use super::knn::{Dist2F64, Knn, KnnError};

/// How the centre is chosen.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PartitionMode {
    /// Distance from the LiDAR's boresight axis below `split_m` (default: 001's dense centre of
    /// a rosette scan).
    #[default]
    Boresight,
    /// Distance from the LiDAR's origin below `split_m` (001 read literally).
    Range,
    /// Mean distance to the `density_k` nearest neighbours at or below a threshold that Otsu's
    /// method picks from the histogram of the log spacings.
    Density,
}

/// A LiDAR axis.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x (Livox's forward axis).
    #[default]
    X,
    /// y.
    Y,
    /// z.
    Z,
}

/// Partition settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PartitionParams {
    /// How the centre is chosen.
    pub mode: PartitionMode,
    /// The split distance, metres (boresight and range modes).
    pub split_m: f64,
    /// The boresight axis (boresight mode).
    pub boresight_axis: Axis,
    /// Neighbours used to measure the spacing (density mode).
    pub density_k: usize,
}

/// Which points are in the centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Partition {
    /// One flag per point of the subset: in the centre or not.
    pub is_centre: Vec<bool>,
    /// Density mode: the spacing threshold chosen, metres.
    pub density_threshold_m: Option<f64>,
}

/// Bins of the log-spacing histogram of the density mode.
const DENSITY_BINS: usize = 256;

/// Splits the points `xyz_m[subset]` into centre and edge.
///
/// Density mode: each point's spacing is its mean distance to its `density_k` nearest
/// neighbours (itself excluded) among the subset; the threshold is Otsu's split of the
/// histogram of `ln(spacing)` in 256 equal bins between the smallest and the largest positive
/// spacing (log, because spacing grows geometrically from a rosette's centre to its edge, and
/// Otsu, because it needs no tuning: it separates the two populations 001 describes, dense and
/// sparse). Points at or below the threshold's bin are the centre; zero spacings (duplicates)
/// count as centre. All spacings equal: everything is centre.
///
/// # Errors
/// A k-d tree failure (density mode).
pub fn partition(
    xyz_m: &[[f32; 3]],
    subset: &[usize],
    params: &PartitionParams,
) -> Result<Partition, KnnError> {
    let at = |i: usize| xyz_m.get(i).copied().unwrap_or_default().map(f64::from);
    let geometric = |f: &dyn Fn([f64; 3]) -> f64| Partition {
        is_centre: subset.iter().map(|&i| f(at(i)) < params.split_m).collect(),
        density_threshold_m: None,
    };
    match params.mode {
        PartitionMode::Boresight => {
            let (a, b) = match params.boresight_axis {
                Axis::X => (1, 2),
                Axis::Y => (0, 2),
                Axis::Z => (0, 1),
            };
            Ok(geometric(&|p| p[a].hypot(p[b])))
        }
        PartitionMode::Range => Ok(geometric(&|p| {
            (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
        })),
        PartitionMode::Density => density_partition(xyz_m, subset, params.density_k.max(1)),
    }
}

fn density_partition(
    xyz_m: &[[f32; 3]],
    subset: &[usize],
    k: usize,
) -> Result<Partition, KnnError> {
    let knn = Knn::new(xyz_m, subset)?;
    let spacing: Vec<f64> = knn.map_neighbours::<Dist2F64, f64>(k.saturating_add(1), |s| {
        let n = s.len().saturating_sub(1).max(1);
        #[allow(clippy::cast_precision_loss)]
        let mean = s.iter().skip(1).fold(0.0, |a, &v| a + v.sqrt()) / n as f64;
        mean
    });
    let logs: Vec<f64> = spacing
        .iter()
        .filter(|&&s| s > 0.0)
        .map(|s| s.ln())
        .collect();
    let (lo, hi) = logs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Ok(Partition {
            is_centre: vec![true; subset.len()],
            density_threshold_m: None,
        });
    }
    #[allow(clippy::cast_precision_loss)]
    let width = (hi - lo) / DENSITY_BINS as f64;
    let bin = |v: f64| {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let b = ((v - lo) / width) as usize;
        b.min(DENSITY_BINS - 1)
    };
    let mut hist = vec![0u64; DENSITY_BINS];
    for &v in &logs {
        if let Some(h) = hist.get_mut(bin(v)) {
            *h += 1;
        }
    }
    let t = crate::stats::otsu_bin(&hist);
    let is_centre = spacing
        .iter()
        .map(|&s| s <= 0.0 || bin(s.ln()) <= t)
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let threshold = (lo + (t + 1) as f64 * width).exp();
    Ok(Partition {
        is_centre,
        density_threshold_m: Some(threshold),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(mode: PartitionMode) -> PartitionParams {
        PartitionParams {
            mode,
            split_m: 0.3,
            boresight_axis: Axis::X,
            density_k: 6,
        }
    }

    #[test]
    fn boresight_and_range_split_at_the_given_distance() {
        let xyz = [
            [5.0, 0.1, 0.2],
            [5.0, 0.3, 0.0],
            [0.1, 0.1, 0.1],
            [0.0, 0.29, 0.0],
        ];
        let all = [0, 1, 2, 3];
        let b = partition(&xyz, &all, &p(PartitionMode::Boresight)).unwrap();
        assert_eq!(b.is_centre, vec![true, false, true, true]);
        let r = partition(&xyz, &all, &p(PartitionMode::Range)).unwrap();
        assert_eq!(r.is_centre, vec![false, false, true, true]);
        let mut z = p(PartitionMode::Boresight);
        z.boresight_axis = Axis::Z;
        let bz = partition(&xyz, &all, &z).unwrap();
        assert_eq!(bz.is_centre, vec![false, false, true, true]);
        // Subsets are honoured.
        assert_eq!(
            partition(&xyz, &[1, 3], &p(PartitionMode::Range))
                .unwrap()
                .is_centre,
            vec![false, true]
        );
    }

    #[test]
    fn density_separates_a_dense_core_from_a_sparse_ring() {
        // A 20×20×5 grid at 1 cm beside a 10×10×2 grid at 20 cm.
        let mut xyz = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                for k in 0..5 {
                    xyz.push([i as f32 * 0.01, j as f32 * 0.01, k as f32 * 0.01]);
                }
            }
        }
        let dense = xyz.len();
        for i in 0..10 {
            for j in 0..10 {
                for k in 0..2 {
                    xyz.push([3.0 + i as f32 * 0.2, j as f32 * 0.2, k as f32 * 0.2]);
                }
            }
        }
        let all: Vec<usize> = (0..xyz.len()).collect();
        let d = partition(&xyz, &all, &p(PartitionMode::Density)).unwrap();
        assert!(d.is_centre[..dense].iter().all(|&c| c));
        assert!(d.is_centre[dense..].iter().all(|&c| !c));
        let t = d.density_threshold_m.unwrap();
        assert!(t > 0.01 && t < 0.2, "{t}");
    }
}
