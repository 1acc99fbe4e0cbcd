//! OpenCV's `undistortPoints`, reproduced step for step: the rectification functions use it
//! internally, so matching OpenCV's rectification means matching its (unconverged) iteration.

use nalgebra::{Matrix3, Point2, Vector3};

use super::model::{CameraModel, Distortion};

/// Iterations of `cv::undistortPoints` with its default criteria
/// (`TermCriteria(MAX_ITER, 5, 0.01)`).
const OPENCV_PINHOLE_ITERATIONS: usize = 5;
/// `cv::fisheye::undistortPoints`'s default criteria: `(MAX_ITER + EPS, 10, 1e-8)`.
const OPENCV_FISHEYE_ITERATIONS: usize = 10;
const OPENCV_FISHEYE_EPS: f64 = 1e-8;
/// What `cv::fisheye::undistortPoints` writes for a point it cannot undistort.
pub(crate) const OPENCV_FISHEYE_INVALID: f64 = -1_000_000.0;

impl CameraModel {
    /// `cv2.undistortPoints(uv, K, D, R, P)` with OpenCV's default criteria, or
    /// `cv2.fisheye.undistortPoints(uv, K, D, R, P)` for fisheye cameras.
    ///
    /// Without `r` and `p` the result is the ideal normalised point; with them it is
    /// `P · R · (x, y, 1)` dehomogenised (`p` is the left 3×3 block of a projection matrix).
    ///
    /// This is **not** a converged inverse: for Brown–Conrady and rational cameras OpenCV runs
    /// exactly 5 fixed-point iterations `x ← (x_d − Δ_tangential(x)) / f_radial(x)` (and falls
    /// back to the distorted point when the radial factor turns negative); for fisheye it runs
    /// at most 10 Newton steps on θ and stops when a step is below 1e-8. Use
    /// [`Self::undistort_normalized`] for the converged inverse. Returns `None` where OpenCV's
    /// fisheye function writes its invalid marker (−1e6, −1e6): no convergence, or a sign flip
    /// of θ. As OpenCV 4.10 does, a fisheye pixel beyond θ_d = 90° is clipped to θ_d = 90°
    /// (so its result is not a true inverse).
    #[must_use]
    pub fn undistort_point_opencv(
        &self,
        uv: &Point2<f64>,
        r: Option<&Matrix3<f64>>,
        p: Option<&Matrix3<f64>>,
    ) -> Option<Point2<f64>> {
        let q = self.undistort_point_opencv_raw(uv, r, p);
        (q.x != OPENCV_FISHEYE_INVALID || q.y != OPENCV_FISHEYE_INVALID).then_some(q)
    }

    /// As [`Self::undistort_point_opencv`], with OpenCV's invalid marker kept as a value
    /// (OpenCV's own callers go on computing with it).
    pub(crate) fn undistort_point_opencv_raw(
        &self,
        uv: &Point2<f64>,
        r: Option<&Matrix3<f64>>,
        p: Option<&Matrix3<f64>>,
    ) -> Point2<f64> {
        let mut rr = r.copied().unwrap_or_else(Matrix3::identity);
        if let Some(p) = p {
            rr = p * rr;
        }
        let reproject = r.is_some() || p.is_some();
        let xy = match self.distortion {
            Distortion::Fisheye { k } => {
                let pw = Point2::new(
                    (uv.x - self.cx_px) / self.fx_px,
                    (uv.y - self.cy_px) / self.fy_px,
                );
                let Some(pu) = fisheye_undistort(&pw, &k) else {
                    return Point2::new(OPENCV_FISHEYE_INVALID, OPENCV_FISHEYE_INVALID);
                };
                pu
            }
            _ => self.pinhole_undistort(uv),
        };
        if reproject {
            let v = rr * Vector3::new(xy.x, xy.y, 1.0);
            if matches!(self.distortion, Distortion::Fisheye { .. }) {
                Point2::new(v.x / v.z, v.y / v.z)
            } else {
                let ww = 1.0 / v.z;
                Point2::new(v.x * ww, v.y * ww)
            }
        } else {
            xy
        }
    }

    /// `undistortPointsInternal`'s fixed-point loop (no tilt, no thin prism).
    fn pinhole_undistort(&self, uv: &Point2<f64>) -> Point2<f64> {
        let k: [f64; 8] = match self.distortion {
            Distortion::BrownConrady { k, p } => [k[0], k[1], p[0], p[1], k[2], 0.0, 0.0, 0.0],
            Distortion::Rational { k_num, k_den, p } => [
                k_num[0], k_num[1], p[0], p[1], k_num[2], k_den[0], k_den[1], k_den[2],
            ],
            Distortion::Fisheye { .. } => [0.0; 8],
        };
        let (ifx, ify) = (1.0 / self.fx_px, 1.0 / self.fy_px);
        let x0 = (uv.x - self.cx_px) * ifx;
        let y0 = (uv.y - self.cy_px) * ify;
        let (mut x, mut y) = (x0, y0);
        for _ in 0..OPENCV_PINHOLE_ITERATIONS {
            let r2 = x * x + y * y;
            let icdist = (1.0 + ((k[7] * r2 + k[6]) * r2 + k[5]) * r2)
                / (1.0 + ((k[4] * r2 + k[1]) * r2 + k[0]) * r2);
            if icdist < 0.0 {
                // OpenCV's regression_14583 guard: give the distorted point back.
                return Point2::new(x0, y0);
            }
            let delta_x = 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
            let delta_y = k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
            x = (x0 - delta_x) * icdist;
            y = (y0 - delta_y) * icdist;
        }
        Point2::new(x, y)
    }
}

/// `cv::fisheye::undistortPoints`'s Newton loop on θ (OpenCV 4.10): `θ_d` is clipped to
/// ±90° first (OpenCV's "plausible results for > 180° lenses"), the point is scaled by
/// `tan θ / θ_d_clipped`, and `None` stands for OpenCV's invalid marker: no convergence within
/// 10 steps, or θ of the opposite sign.
fn fisheye_undistort(pw: &Point2<f64>, k: &[f64; 4]) -> Option<Point2<f64>> {
    let theta_d = (pw.x * pw.x + pw.y * pw.y)
        .sqrt()
        .clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
    let mut theta = theta_d;
    let mut scale = 0.0;
    let mut converged = false;
    if theta_d.abs() > OPENCV_FISHEYE_EPS {
        for _ in 0..OPENCV_FISHEYE_ITERATIONS {
            let t2 = theta * theta;
            let t4 = t2 * t2;
            let t6 = t4 * t2;
            let t8 = t6 * t2;
            let (k0t2, k1t4, k2t6, k3t8) = (k[0] * t2, k[1] * t4, k[2] * t6, k[3] * t8);
            let fix = (theta * (1.0 + k0t2 + k1t4 + k2t6 + k3t8) - theta_d)
                / (1.0 + 3.0 * k0t2 + 5.0 * k1t4 + 7.0 * k2t6 + 9.0 * k3t8);
            theta -= fix;
            if fix.abs() < OPENCV_FISHEYE_EPS {
                converged = true;
                break;
            }
        }
        scale = theta.tan() / theta_d;
    } else {
        converged = true;
    }
    let flipped = (theta_d < 0.0 && theta > 0.0) || (theta_d > 0.0 && theta < 0.0);
    (converged && !flipped).then(|| Point2::new(pw.x * scale, pw.y * scale))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_distortion_is_exact() {
        let cam = CameraModel::pinhole(640, 480, 500.0, 510.0, 320.0, 240.0);
        let q = cam
            .undistort_point_opencv(&Point2::new(420.0, 140.0), None, None)
            .unwrap();
        assert!((q - Point2::new(0.2, -100.0 / 510.0)).norm() < 1e-15);
        // With P = K and R = I the pixel comes back.
        let k = cam.k_matrix();
        let q = cam
            .undistort_point_opencv(
                &Point2::new(420.0, 140.0),
                Some(&Matrix3::identity()),
                Some(&k),
            )
            .unwrap();
        assert!((q - Point2::new(420.0, 140.0)).norm() < 1e-12);
    }

    #[test]
    fn five_iterations_are_not_converged_for_strong_distortion() {
        let cam = CameraModel {
            distortion: Distortion::BrownConrady {
                k: [-0.35, 0.15, -0.03],
                p: [1e-3, -5e-4],
            },
            ..CameraModel::pinhole(1280, 720, 905.0, 903.5, 641.2, 362.7)
        };
        let uv = Point2::new(0.0, 0.0);
        let opencv = cam.undistort_point_opencv(&uv, None, None).unwrap();
        let exact = cam.undistort_normalized(&uv).unwrap();
        let gap_px = (opencv - exact).norm() * 905.0;
        assert!(gap_px > 1e-4 && gap_px < 10.0, "{gap_px}");
    }

    #[test]
    fn fisheye_center_maps_to_zero() {
        let cam = CameraModel {
            distortion: Distortion::Fisheye {
                k: [0.05, 0.0, 0.0, 0.0],
            },
            ..CameraModel::pinhole(640, 480, 300.0, 300.0, 320.0, 240.0)
        };
        let q = cam
            .undistort_point_opencv(&Point2::new(320.0, 240.0), None, None)
            .unwrap();
        assert_eq!(q, Point2::origin());
    }
}
