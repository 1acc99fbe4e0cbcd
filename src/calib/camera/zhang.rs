//! Zhang's closed-form camera start (Zhang 2000, "A flexible new technique for camera
//! calibration", §3.1): intrinsics from the homographies of three or more board views, then each
//! view's pose. It is the starting point that Levenberg–Marquardt refines; no distortion.

use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};

use super::homography::{accumulate_outer, null_vector};
use super::init_error::CalibInitError;
use crate::geom::{Board, Left, Transform};

/// Pinhole intrinsics from the closed form (zero skew is imposed, as OpenCV and mrcal assume).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZhangIntrinsics {
    /// Focal length x, pixels.
    pub fx_px: f64,
    /// Focal length y, pixels.
    pub fy_px: f64,
    /// Principal point x, pixels.
    pub cx_px: f64,
    /// Principal point y, pixels.
    pub cy_px: f64,
}

impl ZhangIntrinsics {
    /// The camera matrix.
    #[must_use]
    pub fn k_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0,
        )
    }
}

/// Zhang's `v_ij` row for columns `i`, `j` of `h`.
fn v_row(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (a, b) = (h.column(i), h.column(j));
    [
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ]
}

/// Intrinsics from board homographies (plane metres → pixels) of an image `width × height`.
///
/// The pixels are first mapped to `[-1, 1]`-sized coordinates about the image centre, which keeps
/// the 6×6 system well conditioned; zero skew is added as a constraint, so two views suffice in
/// principle, three or more in general position are asked for.
///
/// # Errors
/// [`CalibInitError::TooFewPoints`] for fewer than 3 views; [`CalibInitError::Degenerate`] when
/// the views do not determine the intrinsics (all boards parallel, or pure translations) or the
/// solution is not a real camera.
pub fn zhang_intrinsics(
    homographies: &[Matrix3<f64>],
    width: u32,
    height: u32,
) -> Result<ZhangIntrinsics, CalibInitError> {
    if homographies.len() < 3 {
        return Err(CalibInitError::TooFewPoints {
            found: homographies.len(),
            needed: 3,
        });
    }
    let s = f64::from(width.max(height)) / 2.0;
    let (c0x, c0y) = (f64::from(width) / 2.0, f64::from(height) / 2.0);
    let n = Matrix3::new(
        1.0 / s,
        0.0,
        -c0x / s,
        0.0,
        1.0 / s,
        -c0y / s,
        0.0,
        0.0,
        1.0,
    );
    let mut vtv = DMatrix::<f64>::zeros(6, 6);
    for h in homographies {
        let hn = n * h;
        let hn = hn / hn.norm();
        let v12 = v_row(&hn, 0, 1);
        let (v11, v22) = (v_row(&hn, 0, 0), v_row(&hn, 1, 1));
        accumulate_outer(&mut vtv, &v12);
        let d: [f64; 6] = std::array::from_fn(|k| v11[k] - v22[k]);
        accumulate_outer(&mut vtv, &d);
    }
    // Zero skew: B12 = 0, weighted like one view's constraints.
    #[allow(clippy::cast_precision_loss)]
    let w = (vtv.trace() / (2.0 * homographies.len() as f64)).sqrt();
    accumulate_outer(&mut vtv, &[0.0, w, 0.0, 0.0, 0.0, 0.0]);
    let (b, _, second) = null_vector(vtv);
    if second < 1e-12 {
        return Err(CalibInitError::Degenerate {
            reason: "the views do not determine the intrinsics (boards parallel to each other?)"
                .into(),
        });
    }
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let cy = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + cy * (b12 * b13 - b11 * b23)) / b11;
    let fx = (lambda / b11).sqrt();
    let fy = (lambda * b11 / den).sqrt();
    let cx = -b13 * fx * fx / lambda;
    if ![fx, fy, cx, cy].iter().all(|v| v.is_finite()) || fx <= 0.0 || fy <= 0.0 {
        return Err(CalibInitError::Degenerate {
            reason: format!("no real camera fits the views (fx {fx}, fy {fy})"),
        });
    }
    // Back from normalised to pixel coordinates: K = N⁻¹ K_n.
    Ok(ZhangIntrinsics {
        fx_px: fx * s,
        fy_px: fy * s,
        cx_px: cx * s + c0x,
        cy_px: cy * s + c0y,
    })
}

/// The board's pose in the camera frame from its homography and the intrinsics: `r1, r2, t`
/// from `K⁻¹ H`, `r3 = r1 × r2`, snapped to the nearest rotation; the board in front (`t.z > 0`).
///
/// # Errors
/// [`CalibInitError::Degenerate`] when `K` is singular or `K⁻¹ H` has a zero first column.
pub fn zhang_pose(
    h: &Matrix3<f64>,
    k: &ZhangIntrinsics,
) -> Result<Transform<Left, Board>, CalibInitError> {
    let k_inv = k
        .k_matrix()
        .try_inverse()
        .ok_or_else(|| CalibInitError::Degenerate {
            reason: "singular camera matrix".into(),
        })?;
    let m = k_inv * h;
    let norm = m.column(0).norm();
    if norm < 1e-15 {
        return Err(CalibInitError::Degenerate {
            reason: "homography has a zero column".into(),
        });
    }
    let mut lambda = 1.0 / norm;
    if (m.column(2) * lambda).z < 0.0 {
        lambda = -lambda;
    }
    let r1: Vector3<f64> = m.column(0) * lambda;
    let r2: Vector3<f64> = m.column(1) * lambda;
    let t: Vector3<f64> = m.column(2) * lambda;
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(CalibInitError::Degenerate {
            reason: "rotation estimate failed".into(),
        });
    };
    let mut rot = u * v_t;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Ok(Transform::new(Rotation3::from_matrix_unchecked(rot), t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::camera::homography::homography_from_plane;
    use crate::camera::CameraModel;
    use nalgebra::{Point2, Point3};

    fn views() -> Vec<Transform<Left, Board>> {
        [
            (0.3, -0.2, 0.1, 0.6),
            (-0.25, 0.3, -0.2, 0.8),
            (0.1, 0.35, 0.4, 0.7),
            (-0.3, -0.25, -0.1, 0.9),
            (0.2, 0.1, 1.2, 0.65),
        ]
        .iter()
        .map(|&(rx, ry, rz, z)| {
            Transform::new(
                Rotation3::from_euler_angles(rx, ry, rz),
                Vector3::new(-0.1, -0.06, z),
            )
        })
        .collect()
    }

    fn project_views(
        cam: &CameraModel,
        noise_px: f64,
    ) -> (Vec<Point2<f64>>, Vec<Vec<Point2<f64>>>) {
        let plane: Vec<Point2<f64>> = (0..6)
            .flat_map(|r| {
                (0..9).map(move |c| Point2::new(f64::from(c) * 0.025, f64::from(r) * 0.025))
            })
            .collect();
        let mut k = 0u32;
        let images = views()
            .iter()
            .map(|pose| {
                plane
                    .iter()
                    .map(|p| {
                        let uv = cam.project(&(*pose * Point3::new(p.x, p.y, 0.0))).unwrap();
                        // Deterministic pseudo-noise in [-noise, noise].
                        k += 1;
                        let a = (f64::from(k) * 12.9898).sin() * 43_758.545_3;
                        let b = (f64::from(k) * 78.233).sin() * 12_345.678_9;
                        Point2::new(
                            uv.x + noise_px * (2.0 * a.fract().abs() - 1.0),
                            uv.y + noise_px * (2.0 * b.fract().abs() - 1.0),
                        )
                    })
                    .collect()
            })
            .collect();
        (plane, images)
    }

    #[test]
    fn recovers_intrinsics_and_poses_exactly_without_noise() {
        let cam = CameraModel::pinhole(1280, 720, 905.0, 880.0, 650.0, 355.0);
        let (plane, images) = project_views(&cam, 0.0);
        let hs: Vec<_> = images
            .iter()
            .map(|img| homography_from_plane(&plane, img).unwrap())
            .collect();
        let k = zhang_intrinsics(&hs, 1280, 720).unwrap();
        for (got, want) in [
            (k.fx_px, 905.0),
            (k.fy_px, 880.0),
            (k.cx_px, 650.0),
            (k.cy_px, 355.0),
        ] {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        for (h, truth) in hs.iter().zip(views()) {
            let pose = zhang_pose(h, &k).unwrap();
            assert!((pose.to_homogeneous() - truth.to_homogeneous()).abs().max() < 1e-8);
        }
    }

    #[test]
    fn noisy_corners_give_a_close_start() {
        let cam = CameraModel::pinhole(1280, 720, 905.0, 880.0, 650.0, 355.0);
        let (plane, images) = project_views(&cam, 0.3);
        let hs: Vec<_> = images
            .iter()
            .map(|img| homography_from_plane(&plane, img).unwrap())
            .collect();
        let k = zhang_intrinsics(&hs, 1280, 720).unwrap();
        // A start for LM: within 2 % of focal length and 20 px of the principal point.
        assert!(
            (k.fx_px / 905.0 - 1.0).abs() < 0.02 && (k.fy_px / 880.0 - 1.0).abs() < 0.02,
            "{k:?}"
        );
        assert!(
            (k.cx_px - 650.0).abs() < 20.0 && (k.cy_px - 355.0).abs() < 20.0,
            "{k:?}"
        );
    }

    #[test]
    fn parallel_boards_and_too_few_views_are_refused() {
        let cam = CameraModel::pinhole(1280, 720, 905.0, 880.0, 650.0, 355.0);
        let plane: Vec<Point2<f64>> = (0..6)
            .flat_map(|r| {
                (0..9).map(move |c| Point2::new(f64::from(c) * 0.025, f64::from(r) * 0.025))
            })
            .collect();
        let rot = Rotation3::from_euler_angles(0.2, -0.1, 0.3);
        let hs: Vec<_> = [0.5, 0.7, 0.9]
            .iter()
            .map(|&z| {
                let pose = Transform::<Left, Board>::new(rot, Vector3::new(-0.1, -0.05, z));
                let img: Vec<_> = plane
                    .iter()
                    .map(|p| cam.project(&(pose * Point3::new(p.x, p.y, 0.0))).unwrap())
                    .collect();
                homography_from_plane(&plane, &img).unwrap()
            })
            .collect();
        assert!(matches!(
            zhang_intrinsics(&hs, 1280, 720),
            Err(CalibInitError::Degenerate { .. })
        ));
        assert!(matches!(
            zhang_intrinsics(&hs[..2], 1280, 720),
            Err(CalibInitError::TooFewPoints { .. })
        ));
    }
}
