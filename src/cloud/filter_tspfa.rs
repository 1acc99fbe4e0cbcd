//! TSPFA stage 1 (paper 001, §2.2.2): split the cloud into a dense centre and a sparse edge and
//! run Statistical Outlier Removal on each part with its own settings.
//!
//! Each part is filtered as a cloud of its own: neighbours are searched **within the part**,
//! as 001's "SOR filter was applied [to the edge region] … In the central area, SOR filter was
//! applied" implies (two separate filter runs on two clouds). An edge point near the split
//! therefore does not see the dense centre's points, which would otherwise make its
//! neighbourhood look denser than the edge statistics assume.

use serde::{Deserialize, Serialize};

use super::filter_statistical::{SorError, SorParams, SorPass, SorSemantics, sor_subset};
use super::partition::{Axis, PartitionMode, PartitionParams, partition};
use super::valid_points::valid_points;

/// TSPFA stage 1 settings. The defaults are paper 001's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TspfaConfig {
    /// How the centre is chosen (default boresight: a rosette scan is densest around its
    /// boresight at every range; 001's "within 0.3 m of the LiDAR" cannot mean range for a
    /// sensor whose minimum range is larger).
    pub partition: PartitionMode,
    /// Split distance, metres (001: 0.3 m).
    pub split_m: f64,
    /// The LiDAR's boresight axis (Livox: x forward).
    pub boresight_axis: Axis,
    /// Neighbours for the density mode's spacing (6, the edge's k: the smallest neighbourhood
    /// 001 trusts).
    pub density_k: usize,
    /// SOR of the dense centre (001: k = 50, α = 0.5, three passes).
    pub centre: SorParams,
    /// SOR of the sparse edge (001: k = 6, α = 0.5, two passes).
    pub edge: SorParams,
}

impl Default for TspfaConfig {
    fn default() -> Self {
        // 001 names SOR without a library; PCL's definition is the common one in the LiDAR
        // literature it cites (Yun et al., 2021) and is our default.
        let sor = |k, passes| SorParams {
            k,
            std_mul: 0.5,
            passes,
            semantics: SorSemantics::Pcl,
        };
        Self {
            partition: PartitionMode::Boresight,
            split_m: 0.3,
            boresight_axis: Axis::X,
            density_k: 6,
            centre: sor(50, 3),
            edge: sor(6, 2),
        }
    }
}

/// What happened to one part.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PartReport {
    /// Valid points assigned to the part.
    pub points: usize,
    /// The SOR passes.
    pub passes: Vec<SorPass>,
    /// Points kept.
    pub kept: usize,
}

/// What TSPFA stage 1 did.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TspfaReport {
    /// Points in the input.
    pub points_in: usize,
    /// Dropped first: no-return points at exactly (0, 0, 0).
    pub dropped_no_return: usize,
    /// Dropped first: points with a NaN or infinite coordinate.
    pub dropped_non_finite: usize,
    /// The dense centre.
    pub centre: PartReport,
    /// The sparse edge.
    pub edge: PartReport,
    /// Density mode: the spacing threshold chosen, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_threshold_m: Option<f64>,
    /// Points kept in all.
    pub kept: usize,
}

/// The kept points and the report.
#[derive(Clone, Debug, PartialEq)]
pub struct TspfaOutcome {
    /// One flag per input point: kept or not.
    pub keep: Vec<bool>,
    /// What happened.
    pub report: TspfaReport,
}

/// Bad TSPFA settings or a failure inside.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TspfaError {
    /// The split distance is not a positive finite number.
    #[error("the split distance must be positive and finite, got {split_m} m")]
    BadSplit {
        /// The distance given.
        split_m: f64,
    },
    /// The centre's SOR failed.
    #[error("centre: {0}")]
    Centre(SorError),
    /// The edge's SOR failed.
    #[error("edge: {0}")]
    Edge(SorError),
    /// The density measurement failed.
    #[error("density partition: {0}")]
    Density(#[from] super::knn::KnnError),
}

/// Runs TSPFA stage 1 on a cloud's positions.
///
/// # Errors
/// [`TspfaError`] for bad settings or a k-d tree failure.
pub fn tspfa_filter(xyz_m: &[[f32; 3]], config: &TspfaConfig) -> Result<TspfaOutcome, TspfaError> {
    if !(config.split_m.is_finite() && config.split_m > 0.0) {
        return Err(TspfaError::BadSplit {
            split_m: config.split_m,
        });
    }
    config.centre.validate().map_err(TspfaError::Centre)?;
    config.edge.validate().map_err(TspfaError::Edge)?;
    let valid = valid_points(xyz_m);
    let params = PartitionParams {
        mode: config.partition,
        split_m: config.split_m,
        boresight_axis: config.boresight_axis,
        density_k: config.density_k,
    };
    let part = partition(xyz_m, &valid.indices, &params)?;
    let (mut centre, mut edge) = (Vec::new(), Vec::new());
    for (&i, &c) in valid.indices.iter().zip(&part.is_centre) {
        if c { centre.push(i) } else { edge.push(i) }
    }
    let (n_centre, n_edge) = (centre.len(), edge.len());
    let (kept_c, passes_c) =
        sor_subset(xyz_m, centre, &config.centre).map_err(TspfaError::Centre)?;
    let (kept_e, passes_e) = sor_subset(xyz_m, edge, &config.edge).map_err(TspfaError::Edge)?;
    let mut keep = vec![false; xyz_m.len()];
    for &i in kept_c.iter().chain(&kept_e) {
        if let Some(k) = keep.get_mut(i) {
            *k = true;
        }
    }
    Ok(TspfaOutcome {
        keep,
        report: TspfaReport {
            points_in: xyz_m.len(),
            dropped_no_return: valid.no_return,
            dropped_non_finite: valid.non_finite,
            centre: PartReport {
                points: n_centre,
                passes: passes_c,
                kept: kept_c.len(),
            },
            edge: PartReport {
                points: n_edge,
                passes: passes_e,
                kept: kept_e.len(),
            },
            density_threshold_m: part.density_threshold_m,
            kept: kept_c.len() + kept_e.len(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::filter_statistical::statistical_outlier_removal;

    #[test]
    fn defaults_are_the_papers() {
        let c = TspfaConfig::default();
        assert_eq!(
            (c.centre.k, c.centre.passes, c.edge.k, c.edge.passes),
            (50, 3, 6, 2)
        );
        assert_eq!(
            (c.centre.std_mul, c.edge.std_mul, c.split_m),
            (0.5, 0.5, 0.3)
        );
        assert_eq!(c.partition, PartitionMode::Boresight);
    }

    #[test]
    fn each_part_is_filtered_on_its_own() {
        // A dense centre blob near the x axis and a sparse edge ring far from it.
        let mut xyz = Vec::new();
        for i in 0..400 {
            let t = i as f32 * 0.157;
            xyz.push([
                5.0,
                0.1 * t.sin() * (i % 7) as f32 / 7.0,
                0.1 * t.cos() * (i % 5) as f32 / 5.0,
            ]);
        }
        for i in 0..200 {
            let t = i as f32 * 0.0314;
            xyz.push([5.0, 2.0 * t.cos(), 2.0 * t.sin()]);
        }
        xyz.push([0.0, 0.0, 0.0]);
        let out = tspfa_filter(&xyz, &TspfaConfig::default()).unwrap();
        let r = &out.report;
        assert_eq!(
            (r.centre.points, r.edge.points, r.dropped_no_return),
            (400, 200, 1)
        );
        assert_eq!((r.centre.passes.len(), r.edge.passes.len()), (3, 2));
        // Same as running SOR separately on the two parts.
        let centre =
            statistical_outlier_removal(&xyz[..400], &TspfaConfig::default().centre).unwrap();
        let edge =
            statistical_outlier_removal(&xyz[400..600], &TspfaConfig::default().edge).unwrap();
        let expect: Vec<bool> = centre
            .keep
            .iter()
            .chain(&edge.keep)
            .copied()
            .chain([false])
            .collect();
        assert_eq!(out.keep, expect);
        assert_eq!(r.kept, centre.report.kept + edge.report.kept);
        assert!(
            tspfa_filter(
                &xyz,
                &TspfaConfig {
                    split_m: 0.0,
                    ..TspfaConfig::default()
                }
            )
            .is_err()
        );
    }
}
