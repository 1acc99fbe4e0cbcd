//! The Jacobian of a rigid transform applied to a point with respect to its pose parameters,
//! for chaining with the projection Jacobian (`∂uv/∂pose = ∂uv/∂p · ∂p/∂pose`).

use nalgebra::{Matrix3, Matrix3x6, Point3, Vector3};

use crate::geom::rotation::rotation_from_rodrigues;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `p' = R(rvec) · p + t` and `∂p' / ∂(rvec, t)` (3×6: three Rodrigues columns, then three
/// translation columns), where `R(rvec)` is OpenCV's Rodrigues rotation (axis × angle).
///
/// Uses `∂(R p)/∂rvec = −R [p]ₓ J_r(rvec)` with the right Jacobian of SO(3)
/// `J_r = I − (1 − cos θ)/θ² [r]ₓ + (θ − sin θ)/θ³ [r]ₓ²`, and its Taylor series below
/// θ = 1e-4 where the closed form loses digits.
#[must_use]
pub fn d_point_d_pose(
    rvec: &Vector3<f64>,
    t: &Vector3<f64>,
    p: &Point3<f64>,
) -> (Point3<f64>, Matrix3x6<f64>) {
    let rot = rotation_from_rodrigues(rvec);
    let r = *rot.matrix();
    let theta2 = rvec.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(rvec);
    let (a, b) = if theta < 1e-4 {
        // (1 − cos θ)/θ² = 1/2 − θ²/24 + …, (θ − sin θ)/θ³ = 1/6 − θ²/120 + …
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    let jr = Matrix3::identity() - k * a + k * k * b;
    let d_rot = -r * skew(&p.coords) * jr;
    let mut jac = Matrix3x6::zeros();
    jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&d_rot);
    jac.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&Matrix3::identity());
    (Point3::from(r * p.coords + t), jac)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::check_jacobian;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn pose_jacobian_matches_central_differences() {
        let p = Point3::new(0.4, -1.2, 3.3);
        for rv in [
            [0.0, 0.0, 0.0],
            [1e-6, -2e-6, 5e-7],
            [0.02, -0.035, 0.015],
            [0.9, -1.7, 0.4],
            [2.5, 0.3, -1.0],
        ] {
            let rvec = Vector3::from(rv);
            let t = Vector3::new(0.1, -0.2, 0.3);
            let (q, jac) = d_point_d_pose(&rvec, &t, &p);
            let f = |v: &DVector<f64>| {
                let r = rotation_from_rodrigues(&Vector3::new(v[0], v[1], v[2]));
                let q = r * p + Vector3::new(v[3], v[4], v[5]);
                DVector::from_vec(vec![q.x, q.y, q.z])
            };
            let x = DVector::from_vec(vec![rv[0], rv[1], rv[2], 0.1, -0.2, 0.3]);
            assert!((f(&x) - DVector::from_vec(vec![q.x, q.y, q.z])).norm() < 1e-14);
            let analytic = DMatrix::from_iterator(3, 6, jac.iter().copied());
            let c = check_jacobian(f, &x, &analytic, 1e-6);
            assert!(c.passes(1e-6), "{rv:?} {c:?}");
        }
    }
}
