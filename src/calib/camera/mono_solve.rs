//! Fitting the board problem: Levenberg–Marquardt, then k·σ outlier rounds (drop, refit), then
//! the covariance of the parameters scaled by the residual variance `σ² = Σr² / (N − P)`.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::mono_error::CalibError;
use super::mono_problem::{BoardProblem, Observation};
use crate::solve::{
    LeastSquares, LmConfig, NormalEquations, RobustLoss, SolveError, covariance,
    levenberg_marquardt,
};
use crate::stats;

/// Median of a Rayleigh distribution over its σ: √(2 ln 2).
const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_6;
/// The noise estimate never goes below this, px, so that exact data flag no outliers.
const MIN_SIGMA_PX: f64 = 1e-3;
/// A view (per camera) keeps at least this many corners; below it the view's corners in that
/// camera are all dropped.
const MIN_VIEW_CORNERS: usize = 4;

/// Observations per parallel chunk: a function of the problem size only, so the sums (done in
/// chunk order) are the same at any thread count.
const CHUNK: usize = 1024;

impl BoardProblem<'_> {
    /// The chunks of (observation, active) pairs.
    fn chunks(&self) -> Vec<(&[Observation], &[bool])> {
        self.obs
            .chunks(CHUNK)
            .zip(self.active.chunks(CHUNK))
            .collect()
    }
}

impl LeastSquares for BoardProblem<'_> {
    fn param_count(&self) -> usize {
        self.layout.param_count()
    }

    fn normal_equations(&self, params: &DVector<f64>) -> Result<NormalEquations, SolveError> {
        let cams = self.cameras(params).ok_or_else(non_finite)?;
        let n = self.layout.param_count();
        let parts = self
            .chunks()
            .par_iter()
            .map(|(obs, active)| {
                let mut ne = NormalEquations::new(n);
                for (o, _) in obs.iter().zip(*active).filter(|(_, a)| **a) {
                    let rj = self.residual_jac(params, &cams, o).ok_or_else(non_finite)?;
                    let (cols, jac) = self.block(o, &rj);
                    ne.add_block(&rj.r, &cols, &jac, RobustLoss::None)?;
                }
                Ok(ne)
            })
            .collect::<Result<Vec<_>, SolveError>>()?;
        let mut total = NormalEquations::new(n);
        for part in &parts {
            total.add_assign(part)?;
        }
        Ok(total)
    }

    fn cost(&self, params: &DVector<f64>) -> Result<f64, SolveError> {
        // A step that puts a corner behind its camera is simply a bad step.
        let Some(cams) = self.cameras(params) else {
            return Ok(f64::INFINITY);
        };
        let parts: Vec<f64> = self
            .chunks()
            .par_iter()
            .map(|(obs, active)| {
                let mut cost = 0.0;
                for (o, _) in obs.iter().zip(*active).filter(|(_, a)| **a) {
                    match self.residual(params, &cams, o) {
                        Some(r) => cost += 0.5 * (r[0] * r[0] + r[1] * r[1]),
                        None => return f64::INFINITY,
                    }
                }
                cost
            })
            .collect();
        Ok(parts.iter().sum())
    }
}

fn non_finite() -> SolveError {
    SolveError::Evaluation("a corner is behind its camera or a parameter is not finite".into())
}

/// What a fit produced.
#[derive(Clone, Debug)]
pub(crate) struct BoardFit {
    /// Parameters at the solution.
    pub params: DVector<f64>,
    /// Which observations were used in the final fit.
    pub active: Vec<bool>,
    /// Residual of every observation at the solution (`None`: not projectable).
    pub residuals: Vec<Option<[f64; 2]>>,
    /// Observations dropped as outliers (active at the start, not at the end), by index.
    pub outliers: Vec<usize>,
    /// Covariance of the parameters (fixed ones zero).
    pub covariance: DMatrix<f64>,
    /// Per-coordinate residual σ, px: `√(Σr² / (N − P))`.
    pub sigma_px: f64,
    /// LM iterations over all rounds.
    pub iterations: usize,
}

impl BoardFit {
    /// Standard deviation of parameter `i`.
    pub fn std(&self, i: usize) -> f64 {
        self.covariance
            .get((i, i))
            .map_or(f64::NAN, |v| v.max(0.0).sqrt())
    }
}

/// Active corners per (view, camera).
fn view_counts(problem: &BoardProblem<'_>) -> Vec<[usize; 2]> {
    let mut counts = vec![[0usize; 2]; problem.layout.n_views];
    for (o, _) in problem.obs.iter().zip(&problem.active).filter(|(_, a)| **a) {
        if let Some(c) = counts.get_mut(o.view).and_then(|c| c.get_mut(o.camera)) {
            *c += 1;
        }
    }
    counts
}

fn residual_norm(r: Option<[f64; 2]>) -> f64 {
    r.map_or(f64::INFINITY, |r| r[0].hypot(r[1]))
}

/// Fits `problem` from `start` holding `fixed`; runs the outlier rounds; computes the
/// covariance.
///
/// # Errors
/// [`CalibError::NotConverged`], [`CalibError::Solve`], [`CalibError::TooFewViews`] when too
/// few residuals remain for the parameters.
pub(crate) fn fit_board(
    mut problem: BoardProblem<'_>,
    start: DVector<f64>,
    fixed: &[usize],
    outlier_k_sigma: Option<f64>,
    max_rounds: usize,
    max_iterations: usize,
) -> Result<BoardFit, CalibError> {
    let mut params = start;
    let initially_active = problem.active.clone();
    let mut iterations = 0;
    let mut round = 0;
    let (solution, fixed_all) = loop {
        let mut fixed_all = fixed.to_vec();
        // A view left without corners has an unconstrained pose: hold it.
        for (v, c) in view_counts(&problem).iter().enumerate() {
            if c[0] + c[1] == 0 {
                let at = problem.layout.view_offset(v);
                fixed_all.extend(at..at + 6);
            }
        }
        fixed_all.sort_unstable();
        fixed_all.dedup();
        let config = LmConfig {
            max_iterations,
            fixed: fixed_all.clone(),
            ..LmConfig::default()
        };
        let sol =
            levenberg_marquardt(&problem, params.clone(), &config).map_err(CalibError::Solve)?;
        iterations += sol.report.iterations;
        if !sol.report.converged {
            return Err(CalibError::NotConverged {
                iterations: sol.report.iterations,
                final_cost: sol.report.final_cost,
            });
        }
        params = sol.params.clone();
        let Some(k) = outlier_k_sigma.filter(|_| round < max_rounds) else {
            break (sol, fixed_all);
        };
        round += 1;
        let cams = problem
            .cameras(&params)
            .ok_or(CalibError::NonFiniteCamera)?;
        let norms: Vec<f64> = problem
            .obs
            .iter()
            .map(|o| residual_norm(problem.residual(&params, &cams, o)))
            .collect();
        let active_norms: Vec<f64> = norms
            .iter()
            .zip(&problem.active)
            .filter(|(_, a)| **a)
            .map(|(n, _)| *n)
            .collect();
        let sigma =
            (stats::median(&active_norms).unwrap_or(0.0) / RAYLEIGH_MEDIAN).max(MIN_SIGMA_PX);
        // Every corner is judged afresh each round, so a corner dropped while a neighbouring
        // outlier still pulled the fit comes back.
        let before = problem.active.clone();
        for (a, n) in problem.active.iter_mut().zip(&norms) {
            *a = *n <= k * sigma;
        }
        // Views with too few corners left in a camera lose that camera's corners.
        let counts = view_counts(&problem);
        for (a, o) in problem.active.iter_mut().zip(problem.obs) {
            // `view_counts` has an entry per view of the layout, each observation's among them.
            let kept = counts[o.view][o.camera];
            if kept < MIN_VIEW_CORNERS {
                *a = false;
            }
        }
        let dropped = problem.active != before;
        if !dropped {
            break (sol, fixed_all);
        }
    };
    let cams = problem
        .cameras(&params)
        .ok_or(CalibError::NonFiniteCamera)?;
    let residuals: Vec<Option<[f64; 2]>> = problem
        .obs
        .iter()
        .map(|o| problem.residual(&params, &cams, o))
        .collect();
    let active_count = problem.active.iter().filter(|a| **a).count();
    let sum_sq: f64 = residuals
        .iter()
        .zip(&problem.active)
        .filter(|(_, a)| **a)
        .map(|(r, _)| r.map_or(0.0, |r| r[0] * r[0] + r[1] * r[1]))
        .sum();
    let free = problem.layout.param_count() - fixed_all.len();
    let n = 2 * active_count;
    if n <= free {
        return Err(CalibError::TooFewViews {
            found: problem.layout.n_views,
            needed: problem.layout.n_views + (free - n) / 12 + 1,
        });
    }
    #[allow(clippy::cast_precision_loss)]
    let sigma2 = sum_sq / (n - free) as f64;
    let cov = scaled_covariance(&solution.jtj, sigma2, &fixed_all).map_err(|e| CalibError::Degenerate {
        reason: format!("the normal equations are singular at the solution ({e}): the views do not determine every parameter"),
    })?;
    let outliers = problem
        .active
        .iter()
        .enumerate()
        .filter(|(i, a)| !**a && initially_active.get(*i) == Some(&true))
        .map(|(i, _)| i)
        .collect();
    Ok(BoardFit {
        params,
        active: problem.active,
        residuals,
        outliers,
        covariance: cov,
        sigma_px: sigma2.sqrt(),
        iterations,
    })
}

/// [`covariance`] of the Jacobi-scaled normal matrix `D JᵀJ D` (`D = diag(1/√JᵀJᵢᵢ)`), scaled
/// back: the same matrix in exact arithmetic, but focal lengths (~1e3 px) and high-order
/// distortion terms (~1e-3) no longer put 1e12 between diagonal entries, which made Cholesky
/// fail on the rational model.
fn scaled_covariance(
    jtj: &DMatrix<f64>,
    sigma2: f64,
    fixed: &[usize],
) -> Result<DMatrix<f64>, SolveError> {
    let d: Vec<f64> = (0..jtj.nrows())
        .map(|i| {
            let v = jtj[(i, i)];
            if v > 0.0 { 1.0 / v.sqrt() } else { 1.0 }
        })
        .collect();
    let scaled = DMatrix::from_fn(jtj.nrows(), jtj.ncols(), |i, j| jtj[(i, j)] * d[i] * d[j]);
    let cov = covariance(&scaled, sigma2, fixed)?;
    Ok(DMatrix::from_fn(cov.nrows(), cov.ncols(), |i, j| {
        cov[(i, j)] * d[i] * d[j]
    }))
}

/// Observation indices of each view (for per-view figures).
pub(crate) fn per_view_rms(
    obs: &[Observation],
    fit: &BoardFit,
    n_views: usize,
    camera: Option<usize>,
) -> Vec<f64> {
    let mut sums = vec![(0.0, 0usize); n_views];
    for ((o, r), a) in obs.iter().zip(&fit.residuals).zip(&fit.active) {
        if !*a || camera.is_some_and(|c| c != o.camera) {
            continue;
        }
        if let (Some(s), Some(r)) = (sums.get_mut(o.view), r) {
            s.0 += r[0] * r[0] + r[1] * r[1];
            s.1 += 1;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    sums.iter()
        .map(|(s, n)| {
            if *n == 0 {
                f64::NAN
            } else {
                (s / *n as f64).sqrt()
            }
        })
        .collect()
}

/// RMS and mean of the residual norms of the active observations (of one camera, or all).
pub(crate) fn rms_and_mean(
    obs: &[Observation],
    fit: &BoardFit,
    camera: Option<usize>,
) -> (f64, f64) {
    let norms: Vec<f64> = obs
        .iter()
        .zip(&fit.residuals)
        .zip(&fit.active)
        .filter(|((o, _), a)| **a && camera.is_none_or(|c| c == o.camera))
        .filter_map(|((_, r), _)| r.map(|r| r[0].hypot(r[1])))
        .collect();
    (
        stats::rms(&norms).unwrap_or(f64::NAN),
        stats::mean(&norms).unwrap_or(f64::NAN),
    )
}
