//! The closed-form start of the LiDAR–camera extrinsic (Unnikrishnan & Hebert 2005, CMU-RI-TR-
//! 05-09): the rotation aligns the LiDAR board normals with the camera's (Kabsch, by SVD), the
//! translation solves the plane offsets `n_cᵀ t = d_c − d_l` in least squares. Three or more
//! board normals spanning three directions are needed; near-parallel normals are refused.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::board_plane::Plane;
use super::error::LidarCalibError;
use crate::geom::{Left, Lidar, Transform};

/// Smallest eigenvalue of the normals' scatter `Σ n nᵀ / N` below which the poses are
/// degenerate: about normals all within 5° of one direction.
pub const MIN_NORMAL_SPREAD_EIGENVALUE: f64 = 2e-3;

/// Checks that the camera-side normals span three directions.
///
/// # Errors
/// [`LidarCalibError::TooFewPoses`] below 3 planes; [`LidarCalibError::Degenerate`] when the
/// smallest eigenvalue of their scatter is below [`MIN_NORMAL_SPREAD_EIGENVALUE`].
pub fn check_normal_spread(normals: &[Vector3<f64>]) -> Result<(), LidarCalibError> {
    if normals.len() < 3 {
        return Err(LidarCalibError::TooFewPoses {
            found: normals.len(),
            needed: 3,
        });
    }
    #[allow(clippy::cast_precision_loss)]
    let n = normals.len() as f64;
    let scatter = normals
        .iter()
        .map(|v| v * v.transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let min_eigenvalue = scatter.symmetric_eigenvalues().min();
    if min_eigenvalue < MIN_NORMAL_SPREAD_EIGENVALUE {
        let mean = normals.iter().sum::<Vector3<f64>>().normalize();
        let ms = normals.iter().map(|v| v.angle(&mean).powi(2)).sum::<f64>() / n;
        return Err(LidarCalibError::Degenerate {
            poses: normals.len(),
            spread_deg: ms.sqrt().to_degrees(),
            min_eigenvalue,
            threshold: MIN_NORMAL_SPREAD_EIGENVALUE,
        });
    }
    Ok(())
}

/// `left_from_lidar` from pairs of board planes (camera frame, LiDAR frame), both oriented away
/// from their sensor.
///
/// # Errors
/// As [`check_normal_spread`].
pub fn closed_form_left_from_lidar(
    planes: &[(Plane, Plane)],
) -> Result<Transform<Left, Lidar>, LidarCalibError> {
    let normals: Vec<Vector3<f64>> = planes.iter().map(|(c, _)| c.normal).collect();
    check_normal_spread(&normals)?;
    // Kabsch: R maximises Σ n_cᵀ R n_l.
    let h: Matrix3<f64> = planes
        .iter()
        .map(|(c, l)| l.normal * c.normal.transpose())
        .sum();
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(LidarCalibError::ClosedFormFailed);
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let a: Matrix3<f64> = planes
        .iter()
        .map(|(c, _)| c.normal * c.normal.transpose())
        .sum();
    let b: Vector3<f64> = planes
        .iter()
        .map(|(c, l)| c.normal * (c.offset_m - l.offset_m))
        .sum();
    // The spread check above bounds the scatter's smallest eigenvalue away from zero, so the
    // solve succeeds; were it to fail, a zero translation would be a silent wrong start.
    let t = a.lu().solve(&b).ok_or(LidarCalibError::ClosedFormFailed)?;
    Ok(Transform::new(Rotation3::from_matrix_unchecked(r), t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_extrinsic_and_refuses_parallel_boards() {
        let truth: Transform<Left, Lidar> = Transform::from_rodrigues(
            Vector3::new(1.2, -1.2, 1.2),
            Vector3::new(0.05, -0.08, 0.12),
        );
        let lidar_from_left = truth.inverse();
        let mk = |n: Vector3<f64>, d: f64| {
            let c = Plane::through(&(n.normalize() * d), &n).unwrap();
            let p = lidar_from_left.transform_point(&nalgebra::Point3::from(c.normal * c.offset_m));
            let l =
                Plane::through(&p.coords, &lidar_from_left.transform_vector(&c.normal)).unwrap();
            (c, l)
        };
        let planes = vec![
            mk(Vector3::new(0.3, 0.1, 1.0), 2.0),
            mk(Vector3::new(-0.4, 0.2, 1.0), 2.5),
            mk(Vector3::new(0.1, -0.5, 1.0), 1.8),
            mk(Vector3::new(0.2, 0.4, 1.0), 3.0),
        ];
        let est = closed_form_left_from_lidar(&planes).unwrap();
        let d = est.inverse() * truth;
        assert!(d.rotation().angle() < 1e-9 && d.translation_m().norm() < 1e-9);
        let parallel: Vec<_> = (0..5)
            .map(|i| {
                mk(
                    Vector3::new(0.01 * f64::from(i), 0.0, 1.0),
                    2.0 + f64::from(i) * 0.1,
                )
            })
            .collect();
        assert!(matches!(
            closed_form_left_from_lidar(&parallel),
            Err(LidarCalibError::Degenerate { .. })
        ));
    }
}
