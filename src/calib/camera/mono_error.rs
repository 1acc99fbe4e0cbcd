//! Errors of mono and stereo calibration.

use crate::solve::SolveError;

/// A calibration that could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// Fewer usable views than the solve needs.
    #[error("{found} usable views, at least {needed} needed")]
    TooFewViews {
        /// Usable views.
        found: usize,
        /// Needed.
        needed: usize,
    },
    /// One view cannot be used (its corners do not give a homography or a pose).
    #[error("view {view}: {reason}")]
    BadView {
        /// View index.
        view: usize,
        /// Why.
        reason: String,
    },
    /// The views together do not determine the camera (all boards parallel, …).
    #[error("degenerate view set: {reason}")]
    Degenerate {
        /// Why.
        reason: String,
    },
    /// Levenberg–Marquardt stopped at its iteration limit without meeting a tolerance.
    #[error("no convergence after {iterations} iterations (cost {final_cost:.4e})")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Cost at the end, ½ Σ r² (px²).
        final_cost: f64,
    },
    /// The solver failed (singular normal equations, non-finite values).
    #[error("solver failed: {0}")]
    Solve(#[source] SolveError),
    /// The solved parameters give no valid camera (non-finite values).
    #[error("solver failed: non-finite camera parameters")]
    NonFiniteCamera,
    /// The inputs disagree with each other.
    #[error("bad input: {reason}")]
    BadInput {
        /// Why.
        reason: String,
    },
}
