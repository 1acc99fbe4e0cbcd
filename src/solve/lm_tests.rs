//! Levenberg–Marquardt against closed-form answers.

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use super::*;

/// Deterministic noise in [-0.5, 0.5) (a 64-bit LCG), enough for these tests.
fn noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

/// y = a·exp(b·x): residual a·exp(b·x) − y per sample.
struct ExpFit {
    x: Vec<f64>,
    y: Vec<f64>,
    loss: RobustLoss,
}

impl ExpFit {
    fn residuals(&self, p: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(
            self.x.len(),
            self.x
                .iter()
                .zip(&self.y)
                .map(|(x, y)| p[0] * (p[1] * x).exp() - y),
        )
    }
    fn jacobian(&self, p: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(self.x.len(), 2, |i, j| {
            let e = (p[1] * self.x[i]).exp();
            if j == 0 { e } else { p[0] * self.x[i] * e }
        })
    }
}

impl LeastSquares for ExpFit {
    fn param_count(&self) -> usize {
        2
    }
    fn normal_equations(&self, p: &DVector<f64>) -> Result<NormalEquations, SolveError> {
        let r = self.residuals(p);
        let j = self.jacobian(p);
        let mut ne = NormalEquations::new(2);
        for i in 0..r.len() {
            ne.add_block(&[r[i]], &[0, 1], &[j[(i, 0)], j[(i, 1)]], self.loss)?;
        }
        Ok(ne)
    }
}

fn exp_fit(noise_amp: f64, loss: RobustLoss) -> ExpFit {
    let x: Vec<f64> = (0..40).map(|i| f64::from(i) * 0.05).collect();
    let e = noise(7, x.len());
    let y = x
        .iter()
        .zip(&e)
        .map(|(x, e)| 2.5 * (-1.3 * x).exp() + noise_amp * e)
        .collect();
    ExpFit { x, y, loss }
}

#[test]
fn exponential_fit_recovers_exact_parameters() {
    let problem = exp_fit(0.0, RobustLoss::None);
    let start = DVector::from_vec(vec![1.0, 0.5]);
    let check = check_jacobian(
        |p| problem.residuals(p),
        &start,
        &problem.jacobian(&start),
        1e-6,
    );
    assert!(check.passes(1e-7), "{check:?}");
    let sol = levenberg_marquardt(&problem, start, &LmConfig::default()).unwrap();
    assert!(sol.report.converged, "{:?}", sol.report);
    assert!((sol.params[0] - 2.5).abs() < 1e-9, "{}", sol.params);
    assert!((sol.params[1] + 1.3).abs() < 1e-9, "{}", sol.params);
    assert!(sol.report.final_cost < 1e-20);
    assert!(sol.report.initial_cost > 1.0);
}

#[test]
fn rosenbrock_valley() {
    struct Rosenbrock;
    impl LeastSquares for Rosenbrock {
        fn param_count(&self) -> usize {
            2
        }
        fn normal_equations(&self, p: &DVector<f64>) -> Result<NormalEquations, SolveError> {
            let mut ne = NormalEquations::new(2);
            let r = [10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]];
            ne.add_block(
                &r,
                &[0, 1],
                &[-20.0 * p[0], 10.0, -1.0, 0.0],
                RobustLoss::None,
            )?;
            Ok(ne)
        }
    }
    let sol = levenberg_marquardt(
        &Rosenbrock,
        DVector::from_vec(vec![-1.2, 1.0]),
        &LmConfig::default(),
    )
    .unwrap();
    assert!((sol.params[0] - 1.0).abs() < 1e-8 && (sol.params[1] - 1.0).abs() < 1e-8);
}

/// y = a + b·x, linear: LM must land on the ordinary least-squares answer, and the covariance
/// must equal σ²(XᵀX)⁻¹.
struct Line {
    x: Vec<f64>,
    y: Vec<f64>,
    loss: RobustLoss,
}

impl LeastSquares for Line {
    fn param_count(&self) -> usize {
        2
    }
    fn normal_equations(&self, p: &DVector<f64>) -> Result<NormalEquations, SolveError> {
        let mut ne = NormalEquations::new(2);
        for (x, y) in self.x.iter().zip(&self.y) {
            ne.add_block(&[p[0] + p[1] * x - y], &[0, 1], &[1.0, *x], self.loss)?;
        }
        Ok(ne)
    }
}

fn line(outliers: bool, loss: RobustLoss) -> Line {
    let x: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.2 - 3.0).collect();
    let e = noise(11, x.len());
    let y = x
        .iter()
        .zip(&e)
        .enumerate()
        .map(|(i, (x, e))| {
            let gross = if outliers && i % 5 == 0 { 8.0 } else { 0.0 };
            0.7 - 0.4 * x + 0.2 * e + gross
        })
        .collect();
    Line { x, y, loss }
}

#[test]
fn linear_fit_and_covariance_equal_closed_form() {
    let problem = line(false, RobustLoss::None);
    let sol = levenberg_marquardt(&problem, DVector::zeros(2), &LmConfig::default()).unwrap();
    let n = problem.x.len() as f64;
    let sx: f64 = problem.x.iter().sum();
    let sxx: f64 = problem.x.iter().map(|x| x * x).sum();
    let sy: f64 = problem.y.iter().sum();
    let sxy: f64 = problem.x.iter().zip(&problem.y).map(|(x, y)| x * y).sum();
    let xtx = Matrix2::new(n, sx, sx, sxx);
    let ols = xtx.try_inverse().unwrap() * Vector2::new(sy, sxy);
    assert!((sol.params[0] - ols[0]).abs() < 1e-10 && (sol.params[1] - ols[1]).abs() < 1e-10);

    let sigma2 = 2.0 * sol.report.final_cost / (n - 2.0);
    let cov = covariance(&sol.jtj, sigma2, &[]).unwrap();
    let expected = xtx.try_inverse().unwrap() * sigma2;
    for i in 0..2 {
        for j in 0..2 {
            assert!((cov[(i, j)] - expected[(i, j)]).abs() < 1e-12 * expected.amax());
        }
    }
    assert_eq!(sol.residual_count, 50);
}

#[test]
fn fixed_parameter_stays_and_the_rest_is_optimal() {
    let problem = line(false, RobustLoss::None);
    let config = LmConfig {
        fixed: vec![1],
        ..LmConfig::default()
    };
    let sol = levenberg_marquardt(&problem, DVector::from_vec(vec![0.0, -0.5]), &config).unwrap();
    assert_eq!(sol.params[1], -0.5);
    let n = problem.x.len() as f64;
    let a: f64 = problem
        .x
        .iter()
        .zip(&problem.y)
        .map(|(x, y)| y + 0.5 * x)
        .sum::<f64>()
        / n;
    assert!((sol.params[0] - a).abs() < 1e-10);
    let cov = covariance(&sol.jtj, 1.0, &config.fixed).unwrap();
    assert!((cov[(0, 0)] - 1.0 / n).abs() < 1e-12);
    assert_eq!(cov[(1, 1)], 0.0);
    assert_eq!(cov[(0, 1)], 0.0);
}

#[test]
fn robust_losses_resist_gross_outliers() {
    let truth = [0.7, -0.4];
    let error = |loss| {
        let problem = line(true, loss);
        let sol = levenberg_marquardt(&problem, DVector::zeros(2), &LmConfig::default()).unwrap();
        (sol.params[0] - truth[0])
            .abs()
            .max((sol.params[1] - truth[1]).abs())
    };
    let plain = error(RobustLoss::None);
    let cauchy = error(RobustLoss::Cauchy { delta: 0.3 });
    let huber = error(RobustLoss::Huber { delta: 0.3 });
    // Every fifth sample is off by 8: least squares shifts the intercept by about 1.6.
    assert!(plain > 1.0, "{plain}");
    assert!(cauchy < 0.05, "{cauchy}");
    assert!(huber < 0.6 && huber < plain / 3.0, "{huber}");
}

#[test]
fn bad_calls_are_errors() {
    let problem = exp_fit(0.0, RobustLoss::None);
    assert!(matches!(
        levenberg_marquardt(&problem, DVector::zeros(3), &LmConfig::default()),
        Err(SolveError::ParamCount {
            expected: 2,
            got: 3
        })
    ));
    let config = LmConfig {
        fixed: vec![2],
        ..LmConfig::default()
    };
    assert!(matches!(
        levenberg_marquardt(&problem, DVector::zeros(2), &config),
        Err(SolveError::FixedIndex { index: 2, count: 2 })
    ));
    // A parameter no residual touches has no covariance.
    let mut jtj = DMatrix::zeros(2, 2);
    jtj[(0, 0)] = 1.0;
    assert!(matches!(
        covariance(&jtj, 1.0, &[]),
        Err(SolveError::Singular { free: 2 })
    ));
    assert!(covariance(&jtj, 1.0, &[1]).is_ok());
}

#[test]
fn noisy_exponential_fit_stops_converged() {
    let problem = exp_fit(0.05, RobustLoss::None);
    let sol = levenberg_marquardt(
        &problem,
        DVector::from_vec(vec![1.0, 0.0]),
        &LmConfig::default(),
    )
    .unwrap();
    assert!(sol.report.converged, "{:?}", sol.report);
    assert!(sol.report.iterations < 50);
    // Near the truth, and the gradient vanishes at the solution.
    assert!((sol.params[0] - 2.5).abs() < 0.05 && (sol.params[1] + 1.3).abs() < 0.05);
    let ne = problem.normal_equations(&sol.params).unwrap();
    assert!(ne.jtr.amax() < 1e-8, "{}", ne.jtr);
}
