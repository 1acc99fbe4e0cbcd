//! Central-difference Jacobians, to check analytic ones against.

use nalgebra::{DMatrix, DVector};

/// How far an analytic Jacobian is from the central-difference one.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianCheck {
    /// Largest `|analytic − numeric|` over all entries.
    pub max_abs_error: f64,
    /// Largest relative error over all entries, each entry's error divided by
    /// `max(|numeric entry|, 1e-3 · largest |numeric| entry of its row)` so that entries that are
    /// zero (or nearly so) next to large ones in the same row are judged on the row's scale.
    pub max_rel_error: f64,
    /// `(row, column)` of the entry with the largest relative error.
    pub worst_entry: (usize, usize),
    /// The central-difference Jacobian.
    pub numeric: DMatrix<f64>,
}

impl JacobianCheck {
    /// Whether the relative error is within `rel_tol`.
    #[must_use]
    pub fn passes(&self, rel_tol: f64) -> bool {
        self.max_rel_error <= rel_tol
    }
}

/// Central-difference Jacobian of `f` at `x`: column `j` is `(f(x + h e_j) − f(x − h e_j)) / 2h`
/// with `h = step · max(|x_j|, 1)`.
///
/// The error of a central difference is `O(h²)` from the third derivative plus `O(ε/h)` from
/// rounding; `step = 1e-6` balances them for well-scaled functions (about 1e-10 relative).
pub fn numeric_jacobian<F>(f: F, x: &DVector<f64>, step: f64) -> DMatrix<f64>
where
    F: Fn(&DVector<f64>) -> DVector<f64>,
{
    let f0 = f(x);
    let mut jac = DMatrix::zeros(f0.len(), x.len());
    for j in 0..x.len() {
        let h = step * x[j].abs().max(1.0);
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += h;
        xm[j] -= h;
        // The actual step taken (x ± h is rounded).
        let span = xp[j] - xm[j];
        let df = (f(&xp) - f(&xm)) / span;
        jac.set_column(j, &df);
    }
    jac
}

/// Compares an analytic Jacobian with the central-difference Jacobian of `f` at `x`.
///
/// Shapes that disagree count as an infinite error.
pub fn check_jacobian<F>(
    f: F,
    x: &DVector<f64>,
    analytic: &DMatrix<f64>,
    step: f64,
) -> JacobianCheck
where
    F: Fn(&DVector<f64>) -> DVector<f64>,
{
    let numeric = numeric_jacobian(f, x, step);
    if numeric.shape() != analytic.shape() {
        return JacobianCheck {
            max_abs_error: f64::INFINITY,
            max_rel_error: f64::INFINITY,
            worst_entry: (0, 0),
            numeric,
        };
    }
    let mut max_abs: f64 = 0.0;
    let mut max_rel: f64 = 0.0;
    let mut worst = (0, 0);
    for i in 0..numeric.nrows() {
        let row_scale = numeric.row(i).amax();
        for j in 0..numeric.ncols() {
            let err = (analytic[(i, j)] - numeric[(i, j)]).abs();
            let denom = numeric[(i, j)]
                .abs()
                .max(1e-3 * row_scale)
                .max(f64::MIN_POSITIVE);
            // NaN errors must fail, not vanish in max().
            let rel = if err.is_nan() {
                f64::INFINITY
            } else {
                err / denom
            };
            max_abs = max_abs.max(if err.is_nan() { f64::INFINITY } else { err });
            if rel > max_rel {
                max_rel = rel;
                worst = (i, j);
            }
        }
    }
    JacobianCheck {
        max_abs_error: max_abs,
        max_rel_error: max_rel,
        worst_entry: worst,
        numeric,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(x: &DVector<f64>) -> DVector<f64> {
        DVector::from_vec(vec![x[0].sin() * x[1], x[0] * x[0] + x[1].exp()])
    }

    fn jac(x: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::from_row_slice(
            2,
            2,
            &[x[0].cos() * x[1], x[0].sin(), 2.0 * x[0], x[1].exp()],
        )
    }

    #[test]
    fn accepts_the_right_jacobian() {
        let x = DVector::from_vec(vec![0.7, -1.3]);
        let c = check_jacobian(f, &x, &jac(&x), 1e-6);
        assert!(c.max_rel_error < 1e-8, "{c:?}");
    }

    #[test]
    fn rejects_a_wrong_jacobian() {
        let x = DVector::from_vec(vec![0.7, -1.3]);
        let mut j = jac(&x);
        j[(1, 0)] *= 1.0 + 1e-4;
        let c = check_jacobian(f, &x, &j, 1e-6);
        assert!(!c.passes(1e-6));
        assert_eq!(c.worst_entry, (1, 0));
        let wrong_shape = DMatrix::zeros(2, 3);
        assert!(!check_jacobian(f, &x, &wrong_shape, 1e-6).passes(1.0));
    }
}
