//! Levenberg–Marquardt over normal equations, with fixed parameters and robust losses.

use nalgebra::{DMatrix, DVector};

use super::{NormalEquations, SolveError};

/// A nonlinear least-squares problem: minimise `½ Σ ρ(‖rᵢ(x)‖²)`.
pub trait LeastSquares {
    /// Number of parameters.
    fn param_count(&self) -> usize;

    /// The normal equations (and cost) at `params`.
    fn normal_equations(&self, params: &DVector<f64>) -> Result<NormalEquations, SolveError>;

    /// The cost `½ Σ ρ(‖rᵢ‖²)` at `params`; override when it is much cheaper than
    /// [`LeastSquares::normal_equations`].
    fn cost(&self, params: &DVector<f64>) -> Result<f64, SolveError> {
        Ok(self.normal_equations(params)?.cost)
    }

    /// `params ⊕ delta`: plain addition by default; override to update rotations on their
    /// manifold.
    fn apply_step(&self, params: &DVector<f64>, delta: &DVector<f64>) -> DVector<f64> {
        params + delta
    }
}

/// Settings of [`levenberg_marquardt`].
#[derive(Clone, Debug, PartialEq)]
pub struct LmConfig {
    /// Most accepted-or-rejected iterations (100: calibration problems converge in 5–20).
    pub max_iterations: usize,
    /// Start damping λ, relative to the normal matrix's diagonal (1e-3, Marquardt's usual value:
    /// close to Gauss–Newton from a good start).
    pub initial_lambda: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction (1e-12).
    pub cost_tol: f64,
    /// Stop when the step is shorter than `step_tol · (‖x‖ + step_tol)` (1e-12).
    pub step_tol: f64,
    /// Stop when the largest gradient component is below this (1e-12, in cost units per
    /// parameter unit).
    pub gradient_tol: f64,
    /// Indices of parameters held at their start values.
    pub fixed: Vec<usize>,
}

impl Default for LmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            initial_lambda: 1e-3,
            cost_tol: 1e-12,
            step_tol: 1e-12,
            gradient_tol: 1e-12,
            fixed: Vec::new(),
        }
    }
}

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The relative cost decrease fell below `cost_tol`.
    CostConverged,
    /// The step fell below `step_tol`.
    StepConverged,
    /// The gradient fell below `gradient_tol`.
    GradientConverged,
    /// No step lowered the cost even with very strong damping: the start is a (numerical)
    /// minimum.
    NoImprovement,
    /// `max_iterations` ran out.
    MaxIterations,
}

/// What the solver did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LmReport {
    /// Iterations run (accepted and rejected steps).
    pub iterations: usize,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Cost at the start.
    pub initial_cost: f64,
    /// Cost at the solution.
    pub final_cost: f64,
    /// False only when the iterations ran out.
    pub converged: bool,
    /// Why it stopped.
    pub termination: Termination,
}

/// The solution and the normal equations there (for covariances).
#[derive(Clone, Debug)]
pub struct LmSolution {
    /// Parameters at the solution.
    pub params: DVector<f64>,
    /// What the solver did.
    pub report: LmReport,
    /// `JᵀWJ` at the solution, fixed parameters' rows and columns zeroed with a unit diagonal.
    pub jtj: DMatrix<f64>,
    /// Number of scalar residuals at the solution.
    pub residual_count: usize,
}

/// Damping beyond which no step is worth trying: the start is a numerical minimum.
const LAMBDA_MAX: f64 = 1e16;

/// Minimises the problem's cost from `start` by Levenberg–Marquardt with Marquardt's diagonal
/// scaling and Nielsen's damping update.
pub fn levenberg_marquardt<P: LeastSquares>(
    problem: &P,
    start: DVector<f64>,
    config: &LmConfig,
) -> Result<LmSolution, SolveError> {
    let n = problem.param_count();
    if start.len() != n {
        return Err(SolveError::ParamCount {
            expected: n,
            got: start.len(),
        });
    }
    let mut fixed = vec![false; n];
    for &i in &config.fixed {
        *fixed
            .get_mut(i)
            .ok_or(SolveError::FixedIndex { index: i, count: n })? = true;
    }
    let mut x = start;
    let mut ne = problem.normal_equations(&x)?;
    ne.fix(&fixed);
    if !ne.cost.is_finite() {
        return Err(SolveError::NonFiniteCost { cost: ne.cost });
    }
    let initial_cost = ne.cost;
    let mut lambda = config.initial_lambda;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut accepted_steps = 0;
    let mut termination = Termination::MaxIterations;

    while iterations < config.max_iterations {
        if ne.jtr.amax() <= config.gradient_tol {
            termination = Termination::GradientConverged;
            break;
        }
        iterations += 1;
        let max_diag = ne.jtj.diagonal().amax().max(f64::MIN_POSITIVE);
        let mut a = ne.jtj.clone();
        for i in 0..n {
            a[(i, i)] += lambda * ne.jtj[(i, i)].max(1e-12 * max_diag);
        }
        let step = a.cholesky().map(|c| c.solve(&(-&ne.jtr)));
        let Some(delta) = step else {
            lambda *= nu;
            nu *= 2.0;
            if lambda > LAMBDA_MAX {
                termination = Termination::NoImprovement;
                break;
            }
            continue;
        };
        let x_new = problem.apply_step(&x, &delta);
        let cost_new = problem.cost(&x_new).unwrap_or(f64::INFINITY);
        let predicted = -ne.jtr.dot(&delta) - 0.5 * delta.dot(&(&ne.jtj * &delta));
        let actual = ne.cost - cost_new;
        if cost_new.is_finite() && actual > 0.0 && predicted > 0.0 {
            accepted_steps += 1;
            let rho = actual / predicted;
            lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            nu = 2.0;
            let small_step = delta.norm() <= config.step_tol * (x.norm() + config.step_tol);
            let small_decrease = actual <= config.cost_tol * ne.cost;
            x = x_new;
            ne = problem.normal_equations(&x)?;
            ne.fix(&fixed);
            if small_step {
                termination = Termination::StepConverged;
                break;
            }
            if small_decrease {
                termination = Termination::CostConverged;
                break;
            }
        } else {
            lambda *= nu;
            nu *= 2.0;
            if lambda > LAMBDA_MAX {
                termination = Termination::NoImprovement;
                break;
            }
        }
    }
    Ok(LmSolution {
        params: x,
        report: LmReport {
            iterations,
            accepted_steps,
            initial_cost,
            final_cost: ne.cost,
            converged: termination != Termination::MaxIterations,
            termination,
        },
        jtj: ne.jtj,
        residual_count: ne.residual_count,
    })
}

/// Covariance of the parameters, `σ² (JᵀJ)⁻¹` over the free ones; fixed parameters get zero rows
/// and columns.
///
/// `sigma2` is the residual variance, usually `Σ r² / (residuals − free parameters)`.
pub fn covariance(
    jtj: &DMatrix<f64>,
    sigma2: f64,
    fixed: &[usize],
) -> Result<DMatrix<f64>, SolveError> {
    let n = jtj.nrows();
    let mut is_fixed = vec![false; n];
    for &i in fixed {
        *is_fixed
            .get_mut(i)
            .ok_or(SolveError::FixedIndex { index: i, count: n })? = true;
    }
    let free: Vec<usize> = (0..n).filter(|&i| !is_fixed[i]).collect();
    let m = free.len();
    let reduced = DMatrix::from_fn(m, m, |i, j| jtj[(free[i], free[j])]);
    let inverse = reduced
        .cholesky()
        .ok_or(SolveError::Singular { free: m })?
        .inverse();
    let mut out = DMatrix::zeros(n, n);
    for (i, &fi) in free.iter().enumerate() {
        for (j, &fj) in free.iter().enumerate() {
            out[(fi, fj)] = sigma2 * inverse[(i, j)];
        }
    }
    Ok(out)
}
