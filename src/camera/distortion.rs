//! The lens models on the normalised image plane, exactly OpenCV's formulas, with their
//! analytic Jacobians.
//!
//! Every model maps an ideal pinhole point `(x, y) = (X/Z, Y/Z)` to a distorted normalised
//! point `(x_d, y_d)`; the camera matrix then gives pixels `u = fx·x_d + cx`, `v = fy·y_d + cy`.
//!
//! * Brown–Conrady / rational (`cv::projectPoints`):
//!   `r² = x² + y²`, `f = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)`,
//!   `x_d = x f + 2 p1 x y + p2 (r² + 2x²)`, `y_d = y f + p1 (r² + 2y²) + 2 p2 x y`.
//! * Fisheye (`cv::fisheye::projectPoints`): `r = √(x² + y²)`, `θ = atan r`,
//!   `θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)`, `(x_d, y_d) = (θ_d / r)·(x, y)`, and the
//!   identity for `r ≤ 1e-8` (OpenCV's cut-off, kept so results agree bit for bit).

use nalgebra::{Dyn, Matrix2, OMatrix, Point2, U2};

use super::model::Distortion;

/// OpenCV's fisheye cut-off below which the distortion is taken as the identity.
const FISHEYE_MIN_R: f64 = 1e-8;

/// Coefficients of the pinhole models in OpenCV's 8-entry order `k1 k2 p1 p2 k3 k4 k5 k6`.
fn pinhole_coefficients(d: &Distortion) -> Option<[f64; 8]> {
    match *d {
        Distortion::BrownConrady { k, p } => Some([k[0], k[1], p[0], p[1], k[2], 0.0, 0.0, 0.0]),
        Distortion::Rational { k_num, k_den, p } => Some([
            k_num[0], k_num[1], p[0], p[1], k_num[2], k_den[0], k_den[1], k_den[2],
        ]),
        Distortion::Fisheye { .. } => None,
    }
}

/// Distortion of a point with the Jacobians with respect to the point and to the coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct DistortionJacobians {
    /// The distorted normalised point.
    pub xy_d: Point2<f64>,
    /// `∂(x_d, y_d) / ∂(x, y)`.
    pub d_xy_d_d_xy: Matrix2<f64>,
    /// `∂(x_d, y_d) / ∂(coefficients)`, columns in the order of [`Distortion::coefficients`].
    pub d_xy_d_d_coefficients: OMatrix<f64, U2, Dyn>,
}

impl Distortion {
    /// Applies the lens model to an ideal normalised point `(X/Z, Y/Z)`; see the module docs
    /// for the formulas (OpenCV's, operation for operation).
    #[must_use]
    pub fn distort(&self, xy: &Point2<f64>) -> Point2<f64> {
        let (x, y) = (xy.x, xy.y);
        match *self {
            Distortion::Fisheye { k } => {
                let r = (x * x + y * y).sqrt();
                let theta = r.atan();
                let (t2, t3) = (theta * theta, theta * theta * theta);
                let (t5, t7, t9) = (t3 * t2, t3 * t2 * t2, t3 * t3 * t3);
                let theta_d = theta + k[0] * t3 + k[1] * t5 + k[2] * t7 + k[3] * t9;
                let cdist = if r > FISHEYE_MIN_R { theta_d / r } else { 1.0 };
                Point2::new(x * cdist, y * cdist)
            }
            _ => {
                let Some(c) = pinhole_coefficients(self) else {
                    return *xy;
                };
                let r2 = x * x + y * y;
                let r4 = r2 * r2;
                let r6 = r4 * r2;
                let a1 = 2.0 * x * y;
                let a2 = r2 + 2.0 * x * x;
                let a3 = r2 + 2.0 * y * y;
                let cdist = 1.0 + c[0] * r2 + c[1] * r4 + c[4] * r6;
                let icdist2 = 1.0 / (1.0 + c[5] * r2 + c[6] * r4 + c[7] * r6);
                Point2::new(
                    x * cdist * icdist2 + c[2] * a1 + c[3] * a2,
                    y * cdist * icdist2 + c[2] * a3 + c[3] * a1,
                )
            }
        }
    }

    /// [`Self::distort`] and `∂(x_d, y_d) / ∂(x, y)` only (no allocation; for iterations).
    #[must_use]
    pub fn distort_with_point_jacobian(&self, xy: &Point2<f64>) -> (Point2<f64>, Matrix2<f64>) {
        let j = match *self {
            Distortion::Fisheye { k } => fisheye_jacobians(&k, xy.x, xy.y, false),
            _ => {
                let c = pinhole_coefficients(self).unwrap_or([0.0; 8]);
                pinhole_jacobians(&c, 0, xy.x, xy.y)
            }
        };
        (j.xy_d, j.d_xy_d_d_xy)
    }

    /// [`Self::distort`] with its analytic Jacobians.
    #[must_use]
    pub fn distort_with_jacobians(&self, xy: &Point2<f64>) -> DistortionJacobians {
        let (x, y) = (xy.x, xy.y);
        match *self {
            Distortion::Fisheye { k } => fisheye_jacobians(&k, x, y, true),
            _ => {
                let c = pinhole_coefficients(self).unwrap_or([0.0; 8]);
                let n = self.kind().coefficient_count();
                pinhole_jacobians(&c, n, x, y)
            }
        }
    }
}

/// `n` is the number of coefficient columns wanted (0 for none).
fn pinhole_jacobians(c: &[f64; 8], n: usize, x: f64, y: f64) -> DistortionJacobians {
    let r2 = x * x + y * y;
    let r4 = r2 * r2;
    let r6 = r4 * r2;
    let a1 = 2.0 * x * y;
    let a2 = r2 + 2.0 * x * x;
    let a3 = r2 + 2.0 * y * y;
    let cdist = 1.0 + c[0] * r2 + c[1] * r4 + c[4] * r6;
    let icdist2 = 1.0 / (1.0 + c[5] * r2 + c[6] * r4 + c[7] * r6);
    let f = cdist * icdist2;
    // d f / d r²
    let d_num = c[0] + 2.0 * c[1] * r2 + 3.0 * c[4] * r4;
    let d_den = c[5] + 2.0 * c[6] * r2 + 3.0 * c[7] * r4;
    let df = d_num * icdist2 - cdist * d_den * icdist2 * icdist2;
    let xy_d = Point2::new(
        x * cdist * icdist2 + c[2] * a1 + c[3] * a2,
        y * cdist * icdist2 + c[2] * a3 + c[3] * a1,
    );
    let d_xy = Matrix2::new(
        f + 2.0 * x * x * df + 2.0 * c[2] * y + 6.0 * c[3] * x,
        2.0 * x * y * df + 2.0 * c[2] * x + 2.0 * c[3] * y,
        2.0 * x * y * df + 2.0 * c[2] * x + 2.0 * c[3] * y,
        f + 2.0 * y * y * df + 6.0 * c[2] * y + 2.0 * c[3] * x,
    );
    let mut d_k = OMatrix::<f64, U2, Dyn>::zeros(n);
    if n == 0 {
        return DistortionJacobians {
            xy_d,
            d_xy_d_d_xy: d_xy,
            d_xy_d_d_coefficients: d_k,
        };
    }
    // Columns k1 k2 p1 p2 k3 [k4 k5 k6].
    let radial = [r2, r4, r6];
    for (&idx, &rp) in [0usize, 1, 4].iter().zip(radial.iter()) {
        d_k[(0, idx)] = x * rp * icdist2;
        d_k[(1, idx)] = y * rp * icdist2;
    }
    d_k[(0, 2)] = a1;
    d_k[(1, 2)] = a3;
    d_k[(0, 3)] = a2;
    d_k[(1, 3)] = a1;
    if n == 8 {
        let g = -cdist * icdist2 * icdist2;
        for (i, &rp) in radial.iter().enumerate() {
            d_k[(0, 5 + i)] = x * g * rp;
            d_k[(1, 5 + i)] = y * g * rp;
        }
    }
    DistortionJacobians {
        xy_d,
        d_xy_d_d_xy: d_xy,
        d_xy_d_d_coefficients: d_k,
    }
}

fn fisheye_jacobians(k: &[f64; 4], x: f64, y: f64, with_coefficients: bool) -> DistortionJacobians {
    let r2 = x * x + y * y;
    let r = r2.sqrt();
    let theta = r.atan();
    let t2 = theta * theta;
    let t3 = t2 * theta;
    let t5 = t3 * t2;
    let t7 = t5 * t2;
    let t9 = t7 * t2;
    let theta_d = theta + k[0] * t3 + k[1] * t5 + k[2] * t7 + k[3] * t9;
    let mut d_k = OMatrix::<f64, U2, Dyn>::zeros(if with_coefficients { 4 } else { 0 });
    if r <= FISHEYE_MIN_R {
        // OpenCV's identity branch: constant in the coefficients, unit Jacobian in the point.
        return DistortionJacobians {
            xy_d: Point2::new(x, y),
            d_xy_d_d_xy: Matrix2::identity(),
            d_xy_d_d_coefficients: d_k,
        };
    }
    let cdist = theta_d / r;
    // d θ_d / d r = θ_d'(θ) · dθ/dr; d cdist / d r = (dθ_d/dr − cdist) / r.
    let d_theta_d = (1.0
        + 3.0 * k[0] * t2
        + 5.0 * k[1] * t2 * t2
        + 7.0 * k[2] * t3 * t3
        + 9.0 * k[3] * t2 * t2 * t2 * t2)
        / (1.0 + r2);
    // (x_i x_j / r) · dcdist/dr = (x_i x_j / r²) · (dθ_d/dr − cdist), free of a 1/r blow-up.
    let g = (d_theta_d - cdist) / r2;
    let d_xy = Matrix2::new(cdist + x * x * g, x * y * g, x * y * g, cdist + y * y * g);
    if with_coefficients {
        for (i, tp) in [t3, t5, t7, t9].into_iter().enumerate() {
            d_k[(0, i)] = x * tp / r;
            d_k[(1, i)] = y * tp / r;
        }
    }
    DistortionJacobians {
        xy_d: Point2::new(x * cdist, y * cdist),
        d_xy_d_d_xy: d_xy,
        d_xy_d_d_coefficients: d_k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn models() -> Vec<Distortion> {
        vec![
            Distortion::BrownConrady {
                k: [-0.35, 0.15, -0.03],
                p: [1e-3, -5e-4],
            },
            Distortion::Rational {
                k_num: [-0.35, 0.15, -0.03],
                k_den: [0.04, -0.02, 0.006],
                p: [1e-3, -5e-4],
            },
            Distortion::Fisheye {
                k: [0.045, -0.012, 0.0031, -0.0006],
            },
        ]
    }

    #[test]
    fn zero_distortion_is_identity() {
        let p = Point2::new(0.3, -0.2);
        assert_eq!(Distortion::NONE.distort(&p), p);
        let j = Distortion::NONE.distort_with_jacobians(&p);
        assert_relative_eq!(j.d_xy_d_d_xy, Matrix2::identity(), epsilon = 1e-15);
    }

    #[test]
    fn jacobian_value_equals_distort() {
        for d in models() {
            for &(x, y) in &[(0.0, 0.0), (1e-9, 0.0), (0.4, -0.3), (-0.7, 0.5)] {
                let p = Point2::new(x, y);
                let j = d.distort_with_jacobians(&p);
                assert_relative_eq!(j.xy_d, d.distort(&p), epsilon = 1e-15);
                assert_eq!(j.d_xy_d_d_coefficients.ncols(), d.coefficients().len());
            }
        }
    }

    #[test]
    fn brown_conrady_matches_hand_computation() {
        // x = 0.5, y = 0.25: r² = 0.3125.
        let d = Distortion::BrownConrady {
            k: [0.1, 0.01, 0.001],
            p: [0.002, 0.003],
        };
        let r2: f64 = 0.3125;
        let f = 1.0 + 0.1 * r2 + 0.01 * r2 * r2 + 0.001 * r2.powi(3);
        let xd = 0.5 * f + 2.0 * 0.002 * 0.5 * 0.25 + 0.003 * (r2 + 0.5);
        let yd = 0.25 * f + 0.002 * (r2 + 0.125) + 2.0 * 0.003 * 0.5 * 0.25;
        let got = d.distort(&Point2::new(0.5, 0.25));
        assert_relative_eq!(got, Point2::new(xd, yd), epsilon = 1e-15);
    }
}
