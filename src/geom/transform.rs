//! Rigid transforms typed by the frames they connect.

use std::fmt;
use std::marker::PhantomData;
use std::ops::Mul;

use nalgebra::{IsometryMatrix3, Matrix3, Matrix4, Point3, Rotation3, Translation3, Vector3};

use super::frames::Frame;
use super::rotation::{self, RotationError};

/// A rigid transform `to_from_from`: `p_to = R · p_from + t`.
///
/// The frames are type parameters, so composing transforms whose frames do not chain is a
/// compile error:
///
/// ```
/// use lidarstereo::geom::{Left, Lidar, Right, Transform};
/// let left_from_lidar = Transform::<Left, Lidar>::identity();
/// let right_from_left = Transform::<Right, Left>::identity();
/// let right_from_lidar: Transform<Right, Lidar> = right_from_left * left_from_lidar;
/// # let _ = right_from_lidar;
/// ```
///
/// ```compile_fail
/// use lidarstereo::geom::{Left, Lidar, Right, Transform};
/// let left_from_lidar = Transform::<Left, Lidar>::identity();
/// let right_from_left = Transform::<Right, Left>::identity();
/// let wrong = left_from_lidar * right_from_left; // Lidar != Right: does not compile
/// ```
pub struct Transform<To: Frame, From: Frame> {
    // Rotation kept as a matrix (not a quaternion) so that values read from files survive a
    // round trip bit for bit.
    iso: IsometryMatrix3<f64>,
    frames: PhantomData<fn(From) -> To>,
}

impl<To: Frame, From: Frame> Clone for Transform<To, From> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<To: Frame, From: Frame> Copy for Transform<To, From> {}

impl<To: Frame, From: Frame> PartialEq for Transform<To, From> {
    fn eq(&self, other: &Self) -> bool {
        self.iso == other.iso
    }
}

impl<To: Frame, From: Frame> fmt::Debug for Transform<To, From> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct(&format!("Transform<{}_from_{}>", To::NAME, From::NAME))
            .field("rotation", &self.rotation().matrix())
            .field("translation_m", &self.translation_m())
            .finish()
    }
}

impl<To: Frame, From: Frame> Default for Transform<To, From> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<To: Frame, From: Frame> Transform<To, From> {
    /// The identity transform.
    #[must_use]
    pub fn identity() -> Self {
        Self::from_isometry(IsometryMatrix3::identity())
    }

    /// From a rotation and a translation in metres.
    #[must_use]
    pub fn new(rotation: Rotation3<f64>, translation_m: Vector3<f64>) -> Self {
        Self::from_isometry(IsometryMatrix3::from_parts(
            Translation3::from(translation_m),
            rotation,
        ))
    }

    /// From a 3×3 matrix that should be a rotation (as read from a file) and a translation.
    ///
    /// # Errors
    /// [`RotationError`] when the matrix is not orthonormal with determinant +1 within `tol`
    /// (largest entry of `RᵀR − I`); otherwise the nearest rotation is used.
    pub fn from_matrix_checked(
        rotation: &Matrix3<f64>,
        translation_m: Vector3<f64>,
        tol: f64,
    ) -> Result<Self, RotationError> {
        Ok(Self::new(
            rotation::rotation_from_matrix_checked(rotation, tol)?,
            translation_m,
        ))
    }

    /// From a Rodrigues vector (radians) and a translation in metres, as OpenCV's `rvec, tvec`.
    #[must_use]
    pub fn from_rodrigues(rvec: Vector3<f64>, translation_m: Vector3<f64>) -> Self {
        Self::new(rotation::rotation_from_rodrigues(&rvec), translation_m)
    }

    /// Wraps an isometry that maps `From` points into `To`.
    #[must_use]
    pub fn from_isometry(iso: IsometryMatrix3<f64>) -> Self {
        Self {
            iso,
            frames: PhantomData,
        }
    }

    /// The underlying isometry.
    #[must_use]
    pub fn isometry(&self) -> &IsometryMatrix3<f64> {
        &self.iso
    }

    /// The rotation part.
    #[must_use]
    pub fn rotation(&self) -> Rotation3<f64> {
        self.iso.rotation
    }

    /// The translation part in metres (the origin of `From` expressed in `To`).
    #[must_use]
    pub fn translation_m(&self) -> Vector3<f64> {
        self.iso.translation.vector
    }

    /// The 4×4 homogeneous matrix.
    #[must_use]
    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        self.iso.to_homogeneous()
    }

    /// The inverse transform, `from_from_to`.
    #[must_use]
    pub fn inverse(&self) -> Transform<From, To> {
        Transform::from_isometry(self.iso.inverse())
    }

    /// Maps a point from `From` into `To`.
    #[must_use]
    pub fn transform_point(&self, p_from: &Point3<f64>) -> Point3<f64> {
        self.iso.transform_point(p_from)
    }

    /// Rotates a direction from `From` into `To` (no translation).
    #[must_use]
    pub fn transform_vector(&self, v_from: &Vector3<f64>) -> Vector3<f64> {
        self.iso.transform_vector(v_from)
    }

    /// The same transform with its frames renamed, for the rare place where two typed frames
    /// are the same physical frame (for example `Left` and `LeftRect` of an already rectified rig).
    #[must_use]
    pub fn cast_frames<To2: Frame, From2: Frame>(&self) -> Transform<To2, From2> {
        Transform::from_isometry(self.iso)
    }
}

impl<A: Frame, B: Frame, C: Frame> Mul<Transform<B, A>> for Transform<C, B> {
    type Output = Transform<C, A>;
    fn mul(self, rhs: Transform<B, A>) -> Transform<C, A> {
        Transform::from_isometry(self.iso * rhs.iso)
    }
}

impl<To: Frame, From: Frame> Mul<Point3<f64>> for Transform<To, From> {
    type Output = Point3<f64>;
    fn mul(self, p: Point3<f64>) -> Point3<f64> {
        self.transform_point(&p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Board, Left, Lidar, Right};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn arb_transform<To: Frame, From: Frame>() -> impl Strategy<Value = Transform<To, From>> {
        (
            prop::array::uniform3(-3.0..3.0f64),
            prop::array::uniform3(-10.0..10.0f64),
        )
            .prop_map(|(r, t)| Transform::from_rodrigues(Vector3::from(r), Vector3::from(t)))
    }

    proptest! {
        #[test]
        fn inverse_composes_to_identity(a in arb_transform::<Left, Lidar>()) {
            let id = a.inverse() * a;
            assert_relative_eq!(id.to_homogeneous(), Matrix4::identity(), epsilon = 1e-9);
        }

        #[test]
        fn composition_is_associative(
            a in arb_transform::<Lidar, Board>(),
            b in arb_transform::<Left, Lidar>(),
            c in arb_transform::<Right, Left>(),
        ) {
            let left = (c * b) * a;
            let right = c * (b * a);
            assert_relative_eq!(left.to_homogeneous(), right.to_homogeneous(), epsilon = 1e-9);
        }

        #[test]
        fn composition_maps_points_like_sequential_application(
            a in arb_transform::<Left, Lidar>(),
            b in arb_transform::<Right, Left>(),
            p in prop::array::uniform3(-5.0..5.0f64),
        ) {
            let p = Point3::from(p);
            assert_relative_eq!((b * a) * p, b * (a * p), epsilon = 1e-9);
        }
    }

    #[test]
    fn translation_is_origin_of_source() {
        let t = Transform::<Left, Lidar>::new(
            Rotation3::from_euler_angles(0.1, 0.2, 0.3),
            Vector3::new(1.0, 2.0, 3.0),
        );
        assert_relative_eq!(t * Point3::origin(), Point3::new(1.0, 2.0, 3.0));
    }
}
