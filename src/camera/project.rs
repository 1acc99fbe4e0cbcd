//! Projection of camera-frame points to pixels, with analytic Jacobians.

use nalgebra::{Dyn, Matrix2, Matrix2x3, Matrix2x4, OMatrix, Point2, Point3, U2};

use super::model::{CameraModel, Distortion};

/// A projected pixel with its Jacobians.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionJacobians {
    /// The pixel `(u, v)`.
    pub uv: Point2<f64>,
    /// `∂(u, v) / ∂(X, Y, Z)` of the camera-frame point.
    pub d_uv_d_point: Matrix2x3<f64>,
    /// `∂(u, v) / ∂(fx, fy, cx, cy)`.
    pub d_uv_d_intrinsics: Matrix2x4<f64>,
    /// `∂(u, v) / ∂(distortion coefficients)`, columns in the order of
    /// [`Distortion::coefficients`] (`k1 k2 p1 p2 k3 [k4 k5 k6]`, or fisheye `k1..k4`).
    pub d_uv_d_distortion: OMatrix<f64, U2, Dyn>,
}

impl CameraModel {
    /// Projects a point in this camera's frame to pixels, with OpenCV's formulas
    /// (`cv::projectPoints` for Brown–Conrady and rational, `cv::fisheye::projectPoints` for
    /// fisheye; see [`Distortion::distort`]).
    ///
    /// Returns `None` for points with `Z ≤ 0` (behind the camera or in its plane) and for
    /// non-finite input. OpenCV projects those anyway (a point behind a pinhole camera lands
    /// mirrored in the image, the fisheye `atan(r)` folds `θ > 90°` back below 90°); here they
    /// are refused because they are not seen. For the fisheye model a point approaching 90°
    /// (`Z → 0⁺`) has `θ → 90°` and a finite pixel at `θ_d(90°)`: the result stays finite and
    /// smooth up to the edge, and points at exactly 90° or beyond are `None`. Distortion
    /// polynomials are used as given: beyond the region where the calibration holds (where
    /// the radial map stops increasing) they fold back, as OpenCV's do.
    #[must_use]
    pub fn project(&self, p_cam: &Point3<f64>) -> Option<Point2<f64>> {
        let xy = self.normalized(p_cam)?;
        let d = self.distortion.distort(&xy);
        Some(Point2::new(
            self.fx_px * d.x + self.cx_px,
            self.fy_px * d.y + self.cy_px,
        ))
    }

    /// [`Self::project`] with the Jacobians of the pixel with respect to the point, the
    /// intrinsics and the distortion coefficients. `None` where `project` is `None`.
    ///
    /// The pose Jacobian `∂p_cam / ∂(rvec, t)` to chain with [`ProjectionJacobians::d_uv_d_point`]
    /// is [`super::d_point_d_pose`].
    #[must_use]
    pub fn project_with_jacobians(&self, p_cam: &Point3<f64>) -> Option<ProjectionJacobians> {
        let xy = self.normalized(p_cam)?;
        let dj = self.distortion.distort_with_jacobians(&xy);
        let f = Matrix2::new(self.fx_px, 0.0, 0.0, self.fy_px);
        // ∂(x, y)/∂(X, Y, Z) of x = X/Z, y = Y/Z.
        let iz = 1.0 / p_cam.z;
        let d_xy_d_p = Matrix2x3::new(iz, 0.0, -xy.x * iz, 0.0, iz, -xy.y * iz);
        let d = dj.xy_d;
        Some(ProjectionJacobians {
            uv: Point2::new(self.fx_px * d.x + self.cx_px, self.fy_px * d.y + self.cy_px),
            d_uv_d_point: f * dj.d_xy_d_d_xy * d_xy_d_p,
            d_uv_d_intrinsics: Matrix2x4::new(d.x, 0.0, 1.0, 0.0, 0.0, d.y, 0.0, 1.0),
            d_uv_d_distortion: f * dj.d_xy_d_d_coefficients,
        })
    }

    /// `(X/Z, Y/Z)`, computed as OpenCV does for the model (the pinhole path multiplies by
    /// `1/Z`, the fisheye path divides), or `None` for `Z ≤ 0` or non-finite input.
    fn normalized(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if !p.x.is_finite() || !p.y.is_finite() || !p.z.is_finite() || p.z <= 0.0 {
            return None;
        }
        Some(match self.distortion {
            Distortion::Fisheye { .. } => Point2::new(p.x / p.z, p.y / p.z),
            _ => {
                let iz = 1.0 / p.z;
                Point2::new(p.x * iz, p.y * iz)
            }
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::solve::check_jacobian;
    use nalgebra::{DMatrix, DVector};

    pub(crate) fn test_cameras() -> Vec<CameraModel> {
        let base = CameraModel::pinhole(1280, 720, 905.0, 903.5, 641.2, 362.7);
        vec![
            base,
            CameraModel {
                distortion: Distortion::BrownConrady {
                    k: [-0.35, 0.15, -0.03],
                    p: [1e-3, -5e-4],
                },
                ..base
            },
            CameraModel {
                distortion: Distortion::Rational {
                    k_num: [-0.35, 0.15, -0.03],
                    k_den: [0.04, -0.02, 0.006],
                    p: [1e-3, -5e-4],
                },
                ..base
            },
            CameraModel {
                fx_px: 420.5,
                fy_px: 419.8,
                distortion: Distortion::Fisheye {
                    k: [0.045, -0.012, 0.0031, -0.0006],
                },
                ..base
            },
        ]
    }

    /// Points spread over the field of view (up to 70° for fisheye, ±0.6 × ±0.4 normalised for
    /// pinhole), at several depths, deterministic.
    fn test_points(fisheye: bool) -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        for i in 0..9 {
            for j in 0..7 {
                for &z in &[0.4, 2.5, 17.0] {
                    let (x, y) = if fisheye {
                        let theta = 1.22 * (f64::from(i) + 0.3) / 9.0;
                        let phi = 0.9 * f64::from(j) + 0.1;
                        (theta.tan() * phi.cos(), theta.tan() * phi.sin())
                    } else {
                        (
                            -0.6 + 1.2 * f64::from(i) / 8.0 + 0.01,
                            -0.4 + 0.8 * f64::from(j) / 6.0 - 0.007,
                        )
                    };
                    pts.push(Point3::new(x * z, y * z, z));
                }
            }
        }
        pts
    }

    fn with_params(cam: &CameraModel, v: &DVector<f64>) -> CameraModel {
        let mut c = *cam;
        c.fx_px = v[0];
        c.fy_px = v[1];
        c.cx_px = v[2];
        c.cy_px = v[3];
        let coeffs: Vec<f64> = v.iter().skip(4).copied().collect();
        c.distortion = Distortion::from_coefficients(cam.kind(), &coeffs).unwrap_or(cam.distortion);
        c
    }

    #[test]
    fn jacobians_match_central_differences() {
        for cam in test_cameras() {
            let fisheye = matches!(cam.distortion, Distortion::Fisheye { .. });
            let mut worst: f64 = 0.0;
            for p in test_points(fisheye) {
                let j = cam.project_with_jacobians(&p).unwrap();
                assert_eq!(j.uv, cam.project(&p).unwrap());
                // Point.
                let x = DVector::from_vec(vec![p.x, p.y, p.z]);
                let proj = |v: &DVector<f64>| {
                    let uv = cam.project(&Point3::new(v[0], v[1], v[2])).unwrap();
                    DVector::from_vec(vec![uv.x, uv.y])
                };
                let analytic = DMatrix::from_iterator(2, 3, j.d_uv_d_point.iter().copied());
                // Step 1e-5 (of max(|coordinate|, 1)): at 17 m a 1e-6 step moves the pixel by only
                // ~1e-5 px and u's rounding would show at the 1e-6 level.
                let c = check_jacobian(proj, &x, &analytic, 1e-5);
                assert!(c.passes(1e-6), "{cam:?} {p:?} point {c:?}");
                worst = worst.max(c.max_rel_error);
                // Intrinsics and distortion together.
                let mut params = vec![cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px];
                params.extend(cam.distortion.coefficients());
                let x = DVector::from_vec(params);
                let n = x.len();
                let proj = |v: &DVector<f64>| {
                    let uv = with_params(&cam, v).project(&p).unwrap();
                    DVector::from_vec(vec![uv.x, uv.y])
                };
                let mut analytic = DMatrix::zeros(2, n);
                analytic
                    .view_mut((0, 0), (2, 4))
                    .copy_from(&j.d_uv_d_intrinsics);
                analytic
                    .view_mut((0, 4), (2, n - 4))
                    .copy_from(&j.d_uv_d_distortion);
                // A larger step for the parameters: some move the pixel by only ~1e-4 px per
                // unit, and with 1e-6 the rounding of u (~1e-13 px) would dominate the quotient.
                // Pixels are linear or nearly so in them, so the truncation error stays tiny.
                let c = check_jacobian(proj, &x, &analytic, 1e-4);
                assert!(c.passes(1e-6), "{cam:?} {p:?} params {c:?}");
                worst = worst.max(c.max_rel_error);
            }
            println!(
                "{:?}: worst relative Jacobian error {worst:.2e}",
                cam.kind()
            );
            assert!(worst < 1e-6, "{worst}");
        }
    }

    #[test]
    fn a_wrong_jacobian_is_caught() {
        // The check must be able to fail: perturb one analytic entry by 1e-4 relative.
        let cam = test_cameras()[1];
        let p = Point3::new(0.3, -0.2, 1.5);
        let j = cam.project_with_jacobians(&p).unwrap();
        let mut analytic = DMatrix::from_iterator(2, 3, j.d_uv_d_point.iter().copied());
        analytic[(0, 2)] *= 1.0 + 1e-4;
        let x = DVector::from_vec(vec![p.x, p.y, p.z]);
        let proj = |v: &DVector<f64>| {
            let uv = cam.project(&Point3::new(v[0], v[1], v[2])).unwrap();
            DVector::from_vec(vec![uv.x, uv.y])
        };
        assert!(!check_jacobian(proj, &x, &analytic, 1e-6).passes(1e-6));
    }

    #[test]
    fn behind_the_camera_is_none() {
        for cam in test_cameras() {
            assert!(cam.project(&Point3::new(0.1, 0.1, 0.0)).is_none());
            assert!(cam.project(&Point3::new(0.1, 0.1, -1.0)).is_none());
            assert!(cam.project(&Point3::new(f64::NAN, 0.1, 1.0)).is_none());
            assert!(
                cam.project_with_jacobians(&Point3::new(0.0, 0.0, -2.0))
                    .is_none()
            );
        }
    }

    #[test]
    fn pinhole_projection_is_k_times_point() {
        let cam = test_cameras()[0];
        let uv = cam.project(&Point3::new(0.5, -0.25, 2.0)).unwrap();
        assert!((uv.x - (905.0 * 0.25 + 641.2)).abs() < 1e-12);
        assert!((uv.y - (903.5 * -0.125 + 362.7)).abs() < 1e-12);
    }

    #[test]
    fn fisheye_near_ninety_degrees_stays_finite() {
        let cam = test_cameras()[3];
        let Distortion::Fisheye { k } = cam.distortion else {
            unreachable!()
        };
        let t = std::f64::consts::FRAC_PI_2;
        let theta_d =
            t * (1.0 + k[0] * t * t + k[1] * t.powi(4) + k[2] * t.powi(6) + k[3] * t.powi(8));
        let uv = cam.project(&Point3::new(1.0, 0.0, 1e-12)).unwrap();
        assert!((uv.x - (cam.cx_px + cam.fx_px * theta_d)).abs() < 1e-6);
    }
}
