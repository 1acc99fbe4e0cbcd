//! Errors of the least-squares solver.

/// What went wrong in a least-squares solve.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SolveError {
    /// The start vector does not have the problem's parameter count.
    #[error("start vector has {got} parameters, the problem has {expected}")]
    ParamCount {
        /// The problem's parameter count.
        expected: usize,
        /// The start vector's length.
        got: usize,
    },
    /// A fixed-parameter index is out of range.
    #[error("fixed parameter index {index} is out of range (the problem has {count} parameters)")]
    FixedIndex {
        /// The offending index.
        index: usize,
        /// The problem's parameter count.
        count: usize,
    },
    /// A residual block's Jacobian does not have `residuals × columns` entries, or a column is
    /// out of range.
    #[error(
        "residual block of {residuals} values and {columns} columns has {entries} Jacobian entries (expected {residuals}×{columns}) or a column ≥ {param_count}"
    )]
    BlockShape {
        /// Residual count of the block.
        residuals: usize,
        /// Column count of the block.
        columns: usize,
        /// Jacobian entries given.
        entries: usize,
        /// The parameter count of the normal equations.
        param_count: usize,
    },
    /// The cost at the start is not finite.
    #[error("the cost at the start is {cost} (not finite)")]
    NonFiniteCost {
        /// The cost.
        cost: f64,
    },
    /// The normal matrix of the free parameters is not positive definite: some parameters are
    /// not determined by the data.
    #[error(
        "the normal matrix of the {free} free parameters is singular: some parameters are not determined by the data"
    )]
    Singular {
        /// Number of free parameters.
        free: usize,
    },
    /// The problem could not evaluate its residuals (for example a point behind the camera).
    #[error("residuals could not be evaluated: {0}")]
    Evaluation(String),
}
