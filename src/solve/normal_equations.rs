//! Gauss–Newton normal equations `JᵀWJ`, `JᵀWr` accumulated from sparse residual blocks.

use nalgebra::{DMatrix, DVector};

use super::{RobustLoss, SolveError};

/// The normal equations of a least-squares problem at one parameter vector.
///
/// Calibration problems have hundreds of parameters but each residual block touches only a few
/// (a corner: the intrinsics, the distortion and one view's pose), so the blocks are added one at
/// a time into the dense `n × n` matrix instead of forming the dense Jacobian.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalEquations {
    /// `Σ ρ'ᵢ JᵢᵀJᵢ` (symmetric, `n × n`).
    pub jtj: DMatrix<f64>,
    /// `Σ ρ'ᵢ Jᵢᵀrᵢ`: the gradient of the cost.
    pub jtr: DVector<f64>,
    /// `½ Σ ρ(‖rᵢ‖²)`.
    pub cost: f64,
    /// Number of scalar residuals added.
    pub residual_count: usize,
}

impl NormalEquations {
    /// Empty normal equations for `param_count` parameters.
    #[must_use]
    pub fn new(param_count: usize) -> Self {
        Self {
            jtj: DMatrix::zeros(param_count, param_count),
            jtr: DVector::zeros(param_count),
            cost: 0.0,
            residual_count: 0,
        }
    }

    /// Number of parameters.
    #[must_use]
    pub fn param_count(&self) -> usize {
        self.jtr.len()
    }

    /// Adds one residual block: `r` has `m` values; `jac_row_major` is its `m × cols.len()`
    /// Jacobian with respect to the parameters `cols` (row-major). A column may appear twice; its
    /// contributions add up.
    pub fn add_block(
        &mut self,
        r: &[f64],
        cols: &[usize],
        jac_row_major: &[f64],
        loss: RobustLoss,
    ) -> Result<(), SolveError> {
        let m = r.len();
        let c = cols.len();
        let n = self.param_count();
        if jac_row_major.len() != m * c || cols.iter().any(|&col| col >= n) {
            return Err(SolveError::BlockShape {
                residuals: m,
                columns: c,
                entries: jac_row_major.len(),
                param_count: n,
            });
        }
        let s: f64 = r.iter().map(|v| v * v).sum();
        let (rho, w) = loss.rho(s);
        self.cost += 0.5 * rho;
        self.residual_count += m;
        for a in 0..c {
            let ca = cols[a];
            let mut g = 0.0;
            for i in 0..m {
                g += jac_row_major[i * c + a] * r[i];
            }
            self.jtr[ca] += w * g;
            for b in a..c {
                let cb = cols[b];
                let mut h = 0.0;
                for i in 0..m {
                    h += jac_row_major[i * c + a] * jac_row_major[i * c + b];
                }
                self.jtj[(ca, cb)] += w * h;
                if a != b {
                    self.jtj[(cb, ca)] += w * h;
                }
            }
        }
        Ok(())
    }

    /// Adds another accumulation of the same problem (for example one view's blocks computed on
    /// another thread). Sum partial results in a fixed order to keep results identical at any
    /// thread count.
    pub fn add_assign(&mut self, other: &Self) -> Result<(), SolveError> {
        if other.param_count() != self.param_count() {
            return Err(SolveError::ParamCount {
                expected: self.param_count(),
                got: other.param_count(),
            });
        }
        self.jtj += &other.jtj;
        self.jtr += &other.jtr;
        self.cost += other.cost;
        self.residual_count += other.residual_count;
        Ok(())
    }

    /// Removes the fixed parameters from the system: their rows and columns become zero with a
    /// unit diagonal and a zero gradient, so the solver's step leaves them unchanged.
    pub(crate) fn fix(&mut self, fixed: &[bool]) {
        let n = self.param_count();
        for (i, _) in fixed.iter().enumerate().filter(|(_, f)| **f) {
            for j in 0..n {
                self.jtj[(i, j)] = 0.0;
                self.jtj[(j, i)] = 0.0;
            }
            self.jtj[(i, i)] = 1.0;
            self.jtr[i] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_blocks_equal_dense_products() {
        // Two blocks over 4 parameters, one with a repeated column.
        let mut ne = NormalEquations::new(4);
        let r1 = [0.5, -1.0];
        let cols1 = [3, 0, 1];
        let j1 = [1.0, 2.0, -1.0, 0.5, 0.0, 3.0];
        ne.add_block(&r1, &cols1, &j1, RobustLoss::None).unwrap();
        let r2 = [2.0];
        let cols2 = [2, 2];
        let j2 = [1.5, 0.5];
        ne.add_block(&r2, &cols2, &j2, RobustLoss::None).unwrap();

        let mut dense = DMatrix::zeros(3, 4);
        for i in 0..2 {
            for (a, &col) in cols1.iter().enumerate() {
                dense[(i, col)] += j1[i * 3 + a];
            }
        }
        dense[(2, 2)] = 2.0;
        let r = DVector::from_vec(vec![0.5, -1.0, 2.0]);
        let jtj = dense.transpose() * &dense;
        let jtr = dense.transpose() * &r;
        assert!((ne.jtj - jtj).amax() < 1e-15);
        assert!((ne.jtr - jtr).amax() < 1e-15);
        assert!((ne.cost - 0.5 * r.norm_squared()).abs() < 1e-15);
        assert_eq!(ne.residual_count, 3);
    }

    #[test]
    fn bad_shapes_are_errors() {
        let mut ne = NormalEquations::new(2);
        assert!(
            ne.add_block(&[1.0], &[0, 1], &[1.0], RobustLoss::None)
                .is_err()
        );
        assert!(
            ne.add_block(&[1.0], &[2], &[1.0], RobustLoss::None)
                .is_err()
        );
    }
}
