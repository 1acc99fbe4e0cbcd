//! Statistical Outlier Removal (SOR) with the exact rules of PCL or of Open3D.
//!
//! Each point's mean distance `d` to its k nearest neighbours is compared with a threshold
//! `μ + α·σ` computed from all the `d` of the points being filtered:
//!
//! | | PCL `StatisticalOutlierRemoval` | Open3D `remove_statistical_outlier` (0.20) |
//! |---|---|---|
//! | neighbours | k, the point itself excluded (`setMeanK(k)`) | k, the point itself included (`nb_neighbors`) |
//! | `d` | Σ √s / (found − 1), stored as `f32`; `s` in `f32` | Σ √s / found, `f64` |
//! | `μ` | Σ d / n | Σ_{d>0} d / n |
//! | `σ` | √((Σ d² − (Σ d)²/n) / (n − 1)), `d²` in `f32` | √(Σ_{d>0} (d − μ)² / (n − 1)) |
//! | kept | d ≤ μ + α·σ | 0 < d < μ + α·σ (exact duplicates removed) |
//!
//! Both use the sample standard deviation (Bessel). The sums run in index order, as the
//! libraries' sequential loops do, so the threshold is bit-identical at any thread count; the
//! per-point distances are independent of each other and computed in parallel. "found" is
//! `min(k (+1 for PCL), n)`. Squared distances are recomputed from the coordinates as
//! `(dx² + dy²) + dz²`, in `f64` for Open3D (nanoflann on doubles) and in `f32` for PCL (FLANN on
//! floats; √ then taken in `f64`). The neighbour sets are exact (`cloud::knn`); they can
//! differ from the libraries' only between candidates at equal distance, which leaves `d`
//! unchanged.
//!
//! Departures from the libraries, on purpose: no-return points at exactly (0, 0, 0) and
//! non-finite points are dropped and counted before anything else (PCL would keep non-finite
//! points, Open3D would filter on them; both treat no-returns as points, which
//! [`NoReturns::Keep`] reproduces: Open3D then removes them, `d = 0`, but counts them in `n`),
//! and `passes > 1` repeats the filter on the survivors,
//! recomputing neighbours and statistics each time, exactly as calling the library again would.

use serde::{Deserialize, Serialize};

use super::PointCloud;
use super::knn::doubles::open3d_mean_distances;
use super::knn::{Dist2F32, Dist2F64, Knn, KnnError};
use super::valid_points::{NoReturns, valid_points_with};

/// Whose definition of SOR to follow (see the module docs for the exact rules).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum SorSemantics {
    /// PCL's `StatisticalOutlierRemoval` (k neighbours besides the point, keep d ≤ threshold).
    #[default]
    Pcl,
    /// Open3D's legacy `PointCloud::remove_statistical_outlier` (k includes the point, keep
    /// 0 < d < threshold).
    Open3d,
}

/// SOR settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SorParams {
    /// Neighbours per point (PCL `setMeanK`, Open3D `nb_neighbors`).
    pub k: usize,
    /// The standard deviation multiplier α (PCL `setStddevMulThresh`, Open3D `std_ratio`).
    pub std_mul: f64,
    /// How many times the filter runs, each time on the points the previous run kept.
    pub passes: u32,
    /// Whose rules.
    pub semantics: SorSemantics,
}

/// Bad SOR settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SorError {
    /// `k` is zero.
    #[error("the number of neighbours k must be at least 1, got {k}")]
    ZeroNeighbours {
        /// The k given.
        k: usize,
    },
    /// The multiplier is not finite, or not positive for Open3D (which refuses it too).
    #[error("the standard deviation multiplier must be finite (and > 0 for open3d), got {std_mul}")]
    BadStdMul {
        /// The multiplier given.
        std_mul: f64,
    },
    /// The k-d tree failed.
    #[error(transparent)]
    Tree(#[from] KnnError),
}

/// One pass of the filter.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SorPass {
    /// Points the pass started with.
    pub points_in: usize,
    /// Points it removed.
    pub removed: usize,
    /// μ, the mean of the per-point mean neighbour distances, metres (absent when undefined).
    pub mean_distance_m: Option<f64>,
    /// σ, their sample standard deviation, metres (absent when undefined, e.g. one point).
    pub std_distance_m: Option<f64>,
    /// μ + α·σ, metres (absent when undefined).
    pub threshold_m: Option<f64>,
}

/// What a SOR run did.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SorReport {
    /// Points in the input.
    pub points_in: usize,
    /// What was done with the points at exactly (0, 0, 0).
    pub no_returns: NoReturns,
    /// Dropped first: no-return points at exactly (0, 0, 0) (0 when they are kept).
    pub dropped_no_return: usize,
    /// Dropped first: points with a NaN or infinite coordinate.
    pub dropped_non_finite: usize,
    /// Every pass in order.
    pub passes: Vec<SorPass>,
    /// Points kept.
    pub kept: usize,
}

/// The kept points and the report.
#[derive(Clone, Debug, PartialEq)]
pub struct SorOutcome {
    /// One flag per input point: kept or not.
    pub keep: Vec<bool>,
    /// What happened.
    pub report: SorReport,
}

impl SorParams {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`SorError::ZeroNeighbours`] or [`SorError::BadStdMul`].
    pub fn validate(&self) -> Result<(), SorError> {
        if self.k == 0 {
            return Err(SorError::ZeroNeighbours { k: self.k });
        }
        let open3d_bad = self.semantics == SorSemantics::Open3d && self.std_mul <= 0.0;
        if !self.std_mul.is_finite() || open3d_bad {
            return Err(SorError::BadStdMul {
                std_mul: self.std_mul,
            });
        }
        Ok(())
    }
}

/// Runs SOR on a whole cloud: drops no-returns and non-finite points, then `passes` passes.
///
/// # Errors
/// Bad settings ([`SorParams::validate`]) or a k-d tree failure.
pub fn statistical_outlier_removal(
    xyz_m: &[[f32; 3]],
    params: &SorParams,
) -> Result<SorOutcome, SorError> {
    let points = Points {
        xyz_m,
        xyz_f64: None,
    };
    sor_points(points, params, NoReturns::Drop)
}

/// [`statistical_outlier_removal`] on a cloud, with the no-returns kept as ordinary points when
/// `no_returns` is [`NoReturns::Keep`] (as Open3D and PCL treat them). Open3D's rules run on
/// the file's double-precision positions when the cloud keeps them ([`PointCloud::xyz_f64`]),
/// as Open3D computes on doubles; PCL's rules on the `f32` positions.
///
/// # Errors
/// Bad settings ([`SorParams::validate`]) or a k-d tree failure.
pub fn statistical_outlier_removal_cloud(
    cloud: &PointCloud,
    params: &SorParams,
    no_returns: NoReturns,
) -> Result<SorOutcome, SorError> {
    let points = Points {
        xyz_m: cloud.xyz_m(),
        xyz_f64: cloud.xyz_f64(),
    };
    sor_points(points, params, no_returns)
}

/// The positions SOR runs on: `f32`, and the file's doubles if any, which only Open3D's rules
/// use (validity is judged on the `f32` positions).
#[derive(Clone, Copy)]
struct Points<'a> {
    xyz_m: &'a [[f32; 3]],
    xyz_f64: Option<&'a [[f64; 3]]>,
}

fn sor_points(
    points: Points,
    params: &SorParams,
    no_returns: NoReturns,
) -> Result<SorOutcome, SorError> {
    params.validate()?;
    let xyz_m = points.xyz_m;
    let valid = valid_points_with(xyz_m, no_returns);
    let (kept_idx, passes) = passes_on(points, valid.indices, params)?;
    let mut keep = vec![false; xyz_m.len()];
    for &i in &kept_idx {
        if let Some(k) = keep.get_mut(i) {
            *k = true;
        }
    }
    Ok(SorOutcome {
        keep,
        report: SorReport {
            points_in: xyz_m.len(),
            no_returns,
            dropped_no_return: valid.no_return,
            dropped_non_finite: valid.non_finite,
            passes,
            kept: kept_idx.len(),
        },
    })
}

/// Runs the passes on the points `subset` (indices into `xyz_m`, all valid); neighbours are
/// searched within the subset only. Returns the kept indices, in subset order.
pub(crate) fn sor_subset(
    xyz_m: &[[f32; 3]],
    subset: Vec<usize>,
    params: &SorParams,
) -> Result<(Vec<usize>, Vec<SorPass>), SorError> {
    params.validate()?;
    passes_on(
        Points {
            xyz_m,
            xyz_f64: None,
        },
        subset,
        params,
    )
}

fn passes_on(
    points: Points,
    mut subset: Vec<usize>,
    params: &SorParams,
) -> Result<(Vec<usize>, Vec<SorPass>), SorError> {
    let mut passes = Vec::new();
    for _ in 0..params.passes {
        let (keep, pass) = one_pass(points, &subset, params)?;
        passes.push(pass);
        subset = subset
            .iter()
            .zip(&keep)
            .filter_map(|(&i, &k)| k.then_some(i))
            .collect();
    }
    Ok((subset, passes))
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// One pass: a flag per subset point and the statistics.
fn one_pass(
    points: Points,
    subset: &[usize],
    params: &SorParams,
) -> Result<(Vec<bool>, SorPass), SorError> {
    if subset.is_empty() {
        let pass = SorPass {
            points_in: 0,
            removed: 0,
            mean_distance_m: None,
            std_distance_m: None,
            threshold_m: None,
        };
        return Ok((Vec::new(), pass));
    }
    let (keep, mean, std) = match (params.semantics, points.xyz_f64) {
        (SorSemantics::Open3d, Some(xyz)) => {
            open3d_threshold(&open3d_mean_distances(xyz, subset, params.k)?, params)
        }
        (SorSemantics::Pcl, _) => pcl_pass(&Knn::new(points.xyz_m, subset)?, params),
        (SorSemantics::Open3d, None) => open3d_pass(&Knn::new(points.xyz_m, subset)?, params),
    };
    let removed = keep.iter().filter(|&&k| !k).count();
    let pass = SorPass {
        points_in: subset.len(),
        removed,
        mean_distance_m: finite(mean),
        std_distance_m: finite(std),
        threshold_m: finite(mean + params.std_mul * std),
    };
    Ok((keep, pass))
}

/// PCL: `d` over the k neighbours after the point itself, as `f32`; `d ≤ μ + α·σ` kept.
fn pcl_pass(knn: &Knn, params: &SorParams) -> (Vec<bool>, f64, f64) {
    let k_search = params.k.saturating_add(1);
    let d: Vec<f32> = knn.map_neighbours::<Dist2F32, f32>(k_search, |s| {
        // s[0] is the query itself (or an exact duplicate of it: the same 0).
        let sum = s
            .iter()
            .skip(1)
            .fold(0.0_f64, |acc, &v| acc + f64::from(v).sqrt());
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation)]
        let mean = (sum / (s.len().saturating_sub(1)) as f64) as f32;
        mean
    });
    let (mut sum, mut sq_sum) = (0.0_f64, 0.0_f64);
    for &v in &d {
        sum += f64::from(v);
        sq_sum += f64::from(v * v);
    }
    #[allow(clippy::cast_precision_loss)]
    let n = d.len() as f64;
    let mean = sum / n;
    let std = ((sq_sum - sum * sum / n) / (n - 1.0)).sqrt();
    let threshold = mean + params.std_mul * std;
    // PCL removes only when d > t, so a NaN threshold (one point) keeps all.
    let keep = d
        .iter()
        .map(|&v| f64::from(v).partial_cmp(&threshold) != Some(std::cmp::Ordering::Greater))
        .collect();
    (keep, mean, std)
}

/// Open3D: `d` over the k nearest including the point; `0 < d < μ + α·σ` kept.
fn open3d_pass(knn: &Knn, params: &SorParams) -> (Vec<bool>, f64, f64) {
    let d: Vec<f64> = knn.map_neighbours::<Dist2F64, f64>(params.k, |s| {
        // The roots four at a time (vector square roots; a scalar one per neighbour bounded
        // the search), then summed in Open3D's order.
        let mut sum = 0.0_f64;
        for four in s.chunks(4) {
            let mut roots = [0.0_f64; 4];
            for (r, &v) in roots.iter_mut().zip(four) {
                *r = v.sqrt();
            }
            for &r in roots.iter().take(four.len()) {
                sum += r;
            }
        }
        #[allow(clippy::cast_precision_loss)]
        let found = s.len() as f64;
        sum / found
    });
    open3d_threshold(&d, params)
}

/// Open3D's statistics and kept flags from the per-point `d`.
fn open3d_threshold(d: &[f64], params: &SorParams) -> (Vec<bool>, f64, f64) {
    #[allow(clippy::cast_precision_loss)]
    let n = d.len() as f64;
    let mean = d
        .iter()
        .fold(0.0_f64, |acc, &v| if v > 0.0 { acc + v } else { acc })
        / n;
    let sq = d.iter().fold(0.0_f64, |acc, &v| {
        acc + if v > 0.0 {
            (v - mean) * (v - mean)
        } else {
            0.0
        }
    });
    let std = (sq / (n - 1.0)).sqrt();
    let threshold = mean + params.std_mul * std;
    let keep = d.iter().map(|&v| v > 0.0 && v < threshold).collect();
    (keep, mean, std)
}

#[cfg(test)]
#[path = "filter_statistical_tests.rs"]
mod tests;
