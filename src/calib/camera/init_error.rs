//! Errors of the closed-form calibration start (homographies, Zhang's method).

/// The closed-form start failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibInitError {
    /// Not enough correspondences or views.
    #[error("{found} given, at least {needed} needed")]
    TooFewPoints {
        /// How many were given.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// The data do not determine the unknowns.
    #[error("degenerate input: {reason}")]
    Degenerate {
        /// Why.
        reason: String,
    },
}
