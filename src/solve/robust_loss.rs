//! Robust losses ρ(s) of a residual block's squared norm s = ‖r‖².

/// A robust loss applied to a residual block's squared norm `s = ‖r‖²`.
///
/// The solver minimises `½ Σ ρ(sᵢ)` and weights each block's normal-equation terms by `ρ'(sᵢ)`
/// (iteratively reweighted least squares; the second-order term of ρ is left out, as Ceres does
/// for its "simple" correction, which keeps the normal matrix positive semi-definite).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RobustLoss {
    /// Plain least squares: ρ(s) = s.
    #[default]
    None,
    /// Huber: quadratic up to `delta`, linear beyond (ρ(s) = 2δ√s − δ² for s > δ²).
    Huber {
        /// Residual norm where the loss turns linear, in the residual's unit.
        delta: f64,
    },
    /// Cauchy: ρ(s) = δ² ln(1 + s/δ²); outliers far beyond `delta` barely count.
    Cauchy {
        /// Scale of the residual norm, in the residual's unit.
        delta: f64,
    },
}

impl RobustLoss {
    /// `(ρ(s), ρ'(s))` for a squared norm `s ≥ 0`.
    #[must_use]
    pub fn rho(&self, s: f64) -> (f64, f64) {
        match *self {
            Self::None => (s, 1.0),
            Self::Huber { delta } => {
                let d2 = delta * delta;
                if s <= d2 {
                    (s, 1.0)
                } else {
                    let r = s.sqrt();
                    (2.0 * delta * r - d2, delta / r)
                }
            }
            Self::Cauchy { delta } => {
                let d2 = delta * delta;
                let q = 1.0 + s / d2;
                (d2 * q.ln(), 1.0 / q)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RobustLoss;

    #[test]
    fn derivative_matches_finite_difference() {
        for loss in [
            RobustLoss::None,
            RobustLoss::Huber { delta: 0.7 },
            RobustLoss::Cauchy { delta: 0.7 },
        ] {
            for s in [0.01, 0.3, 0.49, 0.6, 2.0, 50.0] {
                let h = 1e-6 * s;
                let numeric = (loss.rho(s + h).0 - loss.rho(s - h).0) / (2.0 * h);
                let (_, d) = loss.rho(s);
                assert!(
                    (numeric - d).abs() < 1e-6,
                    "{loss:?} s={s}: {numeric} vs {d}"
                );
            }
        }
        // Huber is continuous at the knee.
        let huber = RobustLoss::Huber { delta: 2.0 };
        assert!((huber.rho(4.0 - 1e-12).0 - huber.rho(4.0 + 1e-12).0).abs() < 1e-9);
    }
}
