//! Numerical tools for the solvers: Jacobian checks (Levenberg–Marquardt and robust losses
//! follow with the calibration work).

mod jacobian_check;

pub use jacobian_check::{JacobianCheck, check_jacobian, numeric_jacobian};
