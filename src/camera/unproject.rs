//! Unprojection: pixels back to rays, by Newton iteration on the lens model with a pixel-space
//! convergence check.

use nalgebra::{Point2, Vector3};

use super::error::CameraError;
use super::model::{CameraModel, Distortion};

/// The reprojection residual, in pixels, below which unprojection has converged.
pub const UNPROJECT_TOL_PX: f64 = 1e-9;

/// Newton iterations allowed before [`CameraError::NotConverged`].
const MAX_ITERATIONS: usize = 50;

impl CameraModel {
    /// The ideal (undistorted) normalised point `(X/Z, Y/Z)` whose projection is the pixel
    /// `uv`, solved by Newton's method on the lens model until the reprojection residual is
    /// below [`UNPROJECT_TOL_PX`] (OpenCV's `undistortPoints` instead stops after 5 fixed-point
    /// iterations, which leaves millipixel errors at the corners of strongly distorted lenses;
    /// [`Self::undistort_point_opencv`] reproduces that).
    ///
    /// Newton starts at the distorted point and follows the branch of the lens model that
    /// contains the image centre; a pixel outside the region where the model is invertible
    /// (beyond the fold of a strong radial polynomial) does not converge.
    ///
    /// # Errors
    /// [`CameraError::NotConverged`] when the residual stays above the tolerance;
    /// [`CameraError::BeyondFieldOfView`] for a fisheye pixel whose ray is at 90° or more;
    /// [`CameraError::NonFinite`] for a non-finite pixel.
    pub fn undistort_normalized(&self, uv: &Point2<f64>) -> Result<Point2<f64>, CameraError> {
        match self.distortion {
            Distortion::Fisheye { k } => {
                let (theta, dir) = self.fisheye_theta(uv, &k)?;
                if theta == 0.0 {
                    return Ok(Point2::origin());
                }
                let s = theta.tan();
                Ok(Point2::new(dir.x * s, dir.y * s))
            }
            _ => self.undistort_pinhole(uv),
        }
    }

    /// The ray through the pixel `uv`, in this camera's frame.
    ///
    /// Brown–Conrady and rational cameras give the ray normalised to `z = 1`
    /// (`(x, y, 1)` with `(x, y)` from [`Self::undistort_normalized`]); fisheye cameras give a
    /// **unit** vector `(sin θ cos φ, sin θ sin φ, cos θ)`, which stays finite as θ approaches
    /// 90°. Either way `project(unproject(uv)) = uv` within [`UNPROJECT_TOL_PX`].
    ///
    /// # Errors
    /// As [`Self::undistort_normalized`].
    pub fn unproject(&self, uv: &Point2<f64>) -> Result<Vector3<f64>, CameraError> {
        match self.distortion {
            Distortion::Fisheye { k } => {
                let (theta, dir) = self.fisheye_theta(uv, &k)?;
                let (s, c) = theta.sin_cos();
                Ok(Vector3::new(dir.x * s, dir.y * s, c))
            }
            _ => {
                let xy = self.undistort_pinhole(uv)?;
                Ok(Vector3::new(xy.x, xy.y, 1.0))
            }
        }
    }

    /// The distorted normalised point of a pixel, checked finite.
    fn distorted_normalized(&self, uv: &Point2<f64>) -> Result<Point2<f64>, CameraError> {
        if !uv.x.is_finite() || !uv.y.is_finite() {
            return Err(CameraError::NonFinite { what: "pixel" });
        }
        let d = Point2::new(
            (uv.x - self.cx_px) / self.fx_px,
            (uv.y - self.cy_px) / self.fy_px,
        );
        if !d.x.is_finite() || !d.y.is_finite() {
            return Err(CameraError::NonFinite {
                what: "camera intrinsics",
            });
        }
        Ok(d)
    }

    fn residual_px(&self, e: &nalgebra::Vector2<f64>) -> f64 {
        (self.fx_px * e.x).hypot(self.fy_px * e.y)
    }

    /// Damped Newton on `distort(x) = x_d` in two dimensions.
    fn undistort_pinhole(&self, uv: &Point2<f64>) -> Result<Point2<f64>, CameraError> {
        let target = self.distorted_normalized(uv)?;
        let mut x = target;
        let (d, mut jac) = self.distortion.distort_with_point_jacobian(&x);
        let mut err = d - target;
        let mut res = self.residual_px(&err);
        for it in 0..MAX_ITERATIONS {
            if res < UNPROJECT_TOL_PX {
                return Ok(x);
            }
            let Some(step) = jac.lu().solve(&err) else {
                return Err(self.not_converged(it, res, uv));
            };
            // Backtrack when a full step increases the residual (far from the solution the
            // polynomial's curvature can overshoot).
            let mut scale = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let cand = x - step * scale;
                let (dc, jc) = self.distortion.distort_with_point_jacobian(&cand);
                let ec = dc - target;
                let rc = self.residual_px(&ec);
                if rc < res || rc < UNPROJECT_TOL_PX {
                    x = cand;
                    jac = jc;
                    err = ec;
                    res = rc;
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                return Err(self.not_converged(it + 1, res, uv));
            }
        }
        if res < UNPROJECT_TOL_PX {
            Ok(x)
        } else {
            Err(self.not_converged(MAX_ITERATIONS, res, uv))
        }
    }

    /// Newton on `θ_d(θ) = |x_d|` for the fisheye model: the ray's angle from the axis and the
    /// unit direction `(cos φ, sin φ)` in the image plane.
    fn fisheye_theta(
        &self,
        uv: &Point2<f64>,
        k: &[f64; 4],
    ) -> Result<(f64, Point2<f64>), CameraError> {
        let target = self.distorted_normalized(uv)?;
        let theta_d = target.coords.norm();
        if theta_d == 0.0 {
            return Ok((0.0, Point2::new(1.0, 0.0)));
        }
        let dir = Point2::from(target.coords / theta_d);
        // Pixels per unit of θ_d along this direction: the residual in pixels.
        let px_per_unit = (self.fx_px * dir.x).hypot(self.fy_px * dir.y);
        let g = |t: f64| {
            let t2 = t * t;
            let value = t
                * (1.0
                    + k[0] * t2
                    + k[1] * t2 * t2
                    + k[2] * t2 * t2 * t2
                    + k[3] * t2 * t2 * t2 * t2);
            let slope = 1.0
                + 3.0 * k[0] * t2
                + 5.0 * k[1] * t2 * t2
                + 7.0 * k[2] * t2 * t2 * t2
                + 9.0 * k[3] * t2 * t2 * t2 * t2;
            (value - theta_d, slope)
        };
        let mut theta = theta_d;
        let (mut e, mut slope) = g(theta);
        let mut res = e.abs() * px_per_unit;
        let mut iterations = 0;
        while res >= UNPROJECT_TOL_PX {
            if iterations == MAX_ITERATIONS || slope.is_nan() || slope <= 0.0 {
                return Err(self.not_converged(iterations, res, uv));
            }
            iterations += 1;
            let mut scale = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let cand = theta - e / slope * scale;
                let (ec, sc) = g(cand);
                let rc = ec.abs() * px_per_unit;
                if cand > 0.0 && (rc < res || rc < UNPROJECT_TOL_PX) {
                    theta = cand;
                    e = ec;
                    slope = sc;
                    res = rc;
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                return Err(self.not_converged(iterations, res, uv));
            }
        }
        if theta >= std::f64::consts::FRAC_PI_2 {
            return Err(CameraError::BeyondFieldOfView {
                theta_deg: theta.to_degrees(),
                u_px: uv.x,
                v_px: uv.y,
            });
        }
        Ok((theta, dir))
    }

    fn not_converged(&self, iterations: usize, residual_px: f64, uv: &Point2<f64>) -> CameraError {
        CameraError::NotConverged {
            iterations,
            residual_px,
            u_px: uv.x,
            v_px: uv.y,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use proptest::prelude::*;

    fn cameras() -> Vec<CameraModel> {
        crate::camera::project::tests::test_cameras()
    }

    /// The angle between two rays, radians.
    fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.cross(b).norm().atan2(a.dot(b))
    }

    proptest! {
        #[test]
        fn unproject_inverts_project(
            tx in -1.0..1.0f64, ty in -1.0..1.0f64, depth in 0.2..50.0f64, which in 0usize..4,
        ) {
            let cam = cameras()[which];
            // The valid field of view: ±0.65 × ±0.38 normalised for the pinhole cameras (the
            // strong polynomial folds beyond ~1.3), up to 85° for the fisheye.
            let p = if matches!(cam.distortion, Distortion::Fisheye { .. }) {
                let theta = 85f64.to_radians() * tx.abs();
                let phi = std::f64::consts::PI * ty;
                Point3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()) * depth
            } else {
                Point3::new(0.65 * tx * depth, 0.38 * ty * depth, depth)
            };
            let uv = cam.project(&p).unwrap();
            let ray = cam.unproject(&uv).unwrap();
            prop_assert!(angle(&ray, &p.coords) < 1e-9, "angle {}", angle(&ray, &p.coords));
            let back = cam.project(&Point3::from(ray)).unwrap();
            prop_assert!((back - uv).norm() < 1e-8);
        }
    }

    #[test]
    fn fisheye_ray_is_unit_and_pinhole_ray_has_unit_z() {
        let c = cameras();
        let r = c[3].unproject(&Point2::new(100.0, 50.0)).unwrap();
        assert!((r.norm() - 1.0).abs() < 1e-12);
        let r = c[1].unproject(&Point2::new(100.0, 50.0)).unwrap();
        assert_eq!(r.z, 1.0);
        // The principal point is the optical axis.
        let r = c[3]
            .unproject(&Point2::new(c[3].cx_px, c[3].cy_px))
            .unwrap();
        assert_eq!(r, Vector3::z());
    }

    #[test]
    fn beyond_the_fold_does_not_converge() {
        // k1 = −0.5 alone: x(1 − 0.5 r²) peaks at r = √(2/3) with value 0.544; a pixel at
        // normalised radius 0.7 has no preimage.
        let cam = CameraModel {
            distortion: Distortion::BrownConrady {
                k: [-0.5, 0.0, 0.0],
                p: [0.0, 0.0],
            },
            ..cameras()[0]
        };
        let uv = Point2::new(cam.cx_px + 0.7 * cam.fx_px, cam.cy_px);
        assert!(matches!(
            cam.unproject(&uv),
            Err(CameraError::NotConverged { .. })
        ));
        assert!(matches!(
            cam.unproject(&Point2::new(f64::NAN, 0.0)),
            Err(CameraError::NonFinite { .. })
        ));
    }

    #[test]
    fn fisheye_beyond_ninety_degrees_is_refused() {
        // Equidistant fisheye (k = 0): θ_d = θ, so a pixel at normalised radius 1.7 > π/2.
        let cam = CameraModel {
            distortion: Distortion::Fisheye { k: [0.0; 4] },
            ..cameras()[3]
        };
        let uv = Point2::new(cam.cx_px + 1.7 * cam.fx_px, cam.cy_px);
        assert!(matches!(
            cam.unproject(&uv),
            Err(CameraError::BeyondFieldOfView { .. })
        ));
    }
}
