//! Numerical tools for the solvers: Levenberg–Marquardt over sparse residual blocks, robust
//! losses, covariances and Jacobian checks.

mod error;
mod jacobian_check;
mod lm;
#[cfg(test)]
mod lm_tests;
mod normal_equations;
mod robust_loss;

pub use error::SolveError;
pub use jacobian_check::{JacobianCheck, check_jacobian, numeric_jacobian};
pub use lm::{
    LeastSquares, LmConfig, LmReport, LmSolution, Termination, covariance, levenberg_marquardt,
};
pub use normal_equations::NormalEquations;
pub use robust_loss::RobustLoss;
