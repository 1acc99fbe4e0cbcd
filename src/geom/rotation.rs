//! Conversions between rotation representations: matrix, Rodrigues vector, quaternion,
//! roll-pitch-yaw. See the crate's `# Conventions` for the definitions.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// A matrix that was expected to be a rotation is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RotationError {
    /// `RᵀR` differs from the identity by more than the tolerance.
    #[error(
        "matrix is not orthonormal: largest |RᵀR − I| entry is {deviation:.3e} (tolerance {tol:.1e})"
    )]
    NotOrthonormal {
        /// Largest absolute entry of `RᵀR − I`.
        deviation: f64,
        /// The tolerance that was exceeded.
        tol: f64,
    },
    /// The determinant is negative: a reflection, not a rotation.
    #[error("matrix is a reflection, not a rotation: determinant {det:.6}")]
    Reflection {
        /// The determinant.
        det: f64,
    },
    /// A value is NaN or infinite.
    #[error("rotation has a non-finite entry")]
    NonFinite,
    /// A quaternion of (near) zero norm.
    #[error("quaternion has norm {norm:.3e}; cannot normalise")]
    ZeroQuaternion {
        /// Its norm.
        norm: f64,
    },
}

/// Default orthonormality tolerance for rotations read from files: published calibrations print
/// 4–6 digits, so `RᵀR` is off by ~1e-5; 1e-3 still rejects anything that is not a rotation.
pub const FILE_ROTATION_TOL: f64 = 1e-3;

/// The nearest rotation to `m` (SVD projection), after checking that `m` is one within `tol`.
///
/// # Errors
/// [`RotationError`] when `m` has non-finite entries, is not orthonormal within `tol`, or is a
/// reflection.
pub fn rotation_from_matrix_checked(
    m: &Matrix3<f64>,
    tol: f64,
) -> Result<Rotation3<f64>, RotationError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(RotationError::NonFinite);
    }
    let deviation = (m.transpose() * m - Matrix3::identity()).abs().max();
    if deviation > tol {
        return Err(RotationError::NotOrthonormal { deviation, tol });
    }
    let det = m.determinant();
    if det <= 0.0 {
        return Err(RotationError::Reflection { det });
    }
    if deviation < 1e-12 {
        // Already a rotation to rounding: keep the values exactly as given.
        return Ok(Rotation3::from_matrix_unchecked(*m));
    }
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(RotationError::NonFinite);
    };
    Ok(Rotation3::from_matrix_unchecked(u * v_t))
}

/// Rotation from a Rodrigues vector (axis × angle, radians), as OpenCV's `Rodrigues(rvec)`.
#[must_use]
pub fn rotation_from_rodrigues(rvec: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::new(*rvec)
}

/// Rodrigues vector of a rotation; the angle is in `[0, π]`.
#[must_use]
pub fn rodrigues_from_rotation(r: &Rotation3<f64>) -> Vector3<f64> {
    r.scaled_axis()
}

/// Rotation from a quaternion given as `w, x, y, z` (normalised here).
///
/// # Errors
/// [`RotationError::ZeroQuaternion`] for a (near) zero quaternion, `NonFinite` for NaN/inf.
pub fn rotation_from_quaternion_wxyz(q: [f64; 4]) -> Result<Rotation3<f64>, RotationError> {
    if q.iter().any(|x| !x.is_finite()) {
        return Err(RotationError::NonFinite);
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = quat.norm();
    if norm < 1e-12 {
        return Err(RotationError::ZeroQuaternion { norm });
    }
    Ok(UnitQuaternion::from_quaternion(quat).to_rotation_matrix())
}

/// Unit quaternion `w, x, y, z` of a rotation, with `w ≥ 0`.
#[must_use]
pub fn quaternion_wxyz_from_rotation(r: &Rotation3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(r);
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

/// Rotation from roll, pitch, yaw (radians): `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
#[must_use]
pub fn rotation_from_rpy(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(roll_rad, pitch_rad, yaw_rad)
}

/// Roll, pitch, yaw (radians) of a rotation, pitch in `[-π/2, π/2]`; the inverse of
/// [`rotation_from_rpy`] away from gimbal lock.
#[must_use]
pub fn rpy_from_rotation(r: &Rotation3<f64>) -> (f64, f64, f64) {
    r.euler_angles()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn rodrigues_matches_opencv_example() {
        // cv2.Rodrigues(np.array([0.1, -0.2, 0.3])) printed with 12 digits.
        let r = rotation_from_rodrigues(&Vector3::new(0.1, -0.2, 0.3));
        let expected = Matrix3::new(
            0.935_754_803_278,
            -0.302_932_713_403,
            -0.180_540_076_694,
            0.283_164_960_565,
            0.950_580_617_906,
            -0.127_334_574_918,
            0.210_191_705_951,
            0.068_031_316_405,
            0.975_290_308_953,
        );
        assert_relative_eq!(*r.matrix(), expected, epsilon = 1e-9);
    }

    #[test]
    fn rpy_axes_follow_ros() {
        // Yaw of 90°: x axis goes to y.
        let r = rotation_from_rpy(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert_relative_eq!(r * Vector3::x(), Vector3::y(), epsilon = 1e-12);
        // Pitch of 90°: x axis goes to -z.
        let r = rotation_from_rpy(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        assert_relative_eq!(r * Vector3::x(), -Vector3::z(), epsilon = 1e-12);
    }

    #[test]
    fn checked_matrix_rejects_non_rotations() {
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(matches!(
            rotation_from_matrix_checked(&reflection, 1e-3),
            Err(RotationError::Reflection { .. })
        ));
        let scaled = Matrix3::identity() * 1.1;
        assert!(matches!(
            rotation_from_matrix_checked(&scaled, 1e-3),
            Err(RotationError::NotOrthonormal { .. })
        ));
        let mut nan = Matrix3::identity();
        nan[(0, 1)] = f64::NAN;
        assert_eq!(
            rotation_from_matrix_checked(&nan, 1e-3),
            Err(RotationError::NonFinite)
        );
    }

    #[test]
    fn checked_matrix_projects_printed_rotation() {
        // Paper 001's R_L2C, printed with 6 digits.
        let m = Matrix3::new(
            0.006440, -0.999978, -0.001625, -0.002682, 0.001607, -0.999995, 0.999976, 0.006444,
            -0.002671,
        );
        let r = rotation_from_matrix_checked(&m, FILE_ROTATION_TOL).unwrap();
        assert_relative_eq!(*r.matrix(), m, epsilon = 1e-5);
        assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-12);
    }

    proptest! {
        #[test]
        fn rodrigues_round_trip(r in prop::array::uniform3(-1.8..1.8f64)) {
            let v = Vector3::from(r);
            prop_assume!(v.norm() < std::f64::consts::PI - 1e-3);
            assert_relative_eq!(rodrigues_from_rotation(&rotation_from_rodrigues(&v)), v, epsilon = 1e-9);
        }

        #[test]
        fn quaternion_round_trip(r in prop::array::uniform3(-3.0..3.0f64)) {
            let rot = rotation_from_rodrigues(&Vector3::from(r));
            let back = rotation_from_quaternion_wxyz(quaternion_wxyz_from_rotation(&rot)).unwrap();
            assert_relative_eq!(*back.matrix(), *rot.matrix(), epsilon = 1e-9);
        }

        #[test]
        fn rpy_round_trip(roll in -3.0..3.0f64, pitch in -1.5..1.5f64, yaw in -3.0..3.0f64) {
            let (r2, p2, y2) = rpy_from_rotation(&rotation_from_rpy(roll, pitch, yaw));
            assert_relative_eq!(r2, roll, epsilon = 1e-9);
            assert_relative_eq!(p2, pitch, epsilon = 1e-9);
            assert_relative_eq!(y2, yaw, epsilon = 1e-9);
        }
    }
}
