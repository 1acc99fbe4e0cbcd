//! Stereo rectification of fisheye rigs as `cv::fisheye::stereoRectify` computes it.

use nalgebra::{Matrix3, Matrix3x4, Point2};

use super::error::CameraError;
use super::model::{CameraModel, ModelKind};
use super::rectify::{check_finite, check_sizes, effective_size, split_rotation};
use super::rig::{Rectification, q_from_projections};
use crate::geom::{Left, Right, Transform};

/// `cv2.fisheye.stereoRectify(K1, D1, K2, D2, (w, h), R, T, flags=cv2.CALIB_ZERO_DISPARITY,
/// newImageSize=new_size, balance=balance, fov_scale=fov_scale)`.
///
/// The rotations are Bouguet's split as in [`super::stereo_rectify`] (always onto the x axis:
/// OpenCV's fisheye variant handles horizontal rigs only, so a vertical rig is refused here).
/// Each camera's new matrix comes from
/// [`estimate_new_camera_matrix_for_undistort_rectify`]; the common focal length is the smaller
/// of the two `fy`, the principal point their average. `balance` (clamped to [0, 1]) trades the
/// focal length between the narrowest (0) and widest (1) fit of the undistorted image edges;
/// `fov_scale` divides it. The returned [`Rectification::alpha`] holds `balance`.
///
/// # Errors
/// [`CameraError::WrongModel`] unless both cameras are fisheye; [`CameraError::SizeMismatch`];
/// [`CameraError::ZeroBaseline`]; [`CameraError::WrongModel`] for a vertical rig
/// (`|t_y| ≥ |t_x|` after the half rotation); [`CameraError::NonFinite`] for a NaN parameter or
/// result.
pub fn fisheye_stereo_rectify(
    left: &CameraModel,
    right: &CameraModel,
    right_from_left: &Transform<Right, Left>,
    balance: f64,
    fov_scale: f64,
    new_size: Option<(u32, u32)>,
) -> Result<Rectification, CameraError> {
    for cam in [left, right] {
        if cam.kind() != ModelKind::Fisheye {
            return Err(CameraError::wrong_model(
                "fisheye_stereo_rectify",
                cam.kind(),
                "fisheye; use stereo_rectify",
            ));
        }
    }
    check_sizes(left, right)?;
    if balance.is_nan() || fov_scale.is_nan() {
        return Err(CameraError::NonFinite {
            what: "balance or fov_scale",
        });
    }
    let vertical = split_rotation(right_from_left, false)?;
    if vertical.idx == 1 {
        return Err(CameraError::WrongModel {
            function: "fisheye_stereo_rectify",
            found: "vertical-rig",
            expected: "a horizontal rig, as OpenCV's fisheye::stereoRectify",
        });
    }
    let halves = split_rotation(right_from_left, true)?;
    let t_new = halves.r2 * right_from_left.translation_m();
    let k1 = estimate_new_camera_matrix_for_undistort_rectify(
        left, &halves.r1, balance, new_size, fov_scale,
    );
    let k2 = estimate_new_camera_matrix_for_undistort_rectify(
        right, &halves.r2, balance, new_size, fov_scale,
    );
    let fc_new = k1[(1, 1)].min(k2[(1, 1)]);
    let cc = Point2::new(
        (k1[(0, 2)] + k2[(0, 2)]) * 0.5,
        (k1[(1, 2)] + k2[(1, 2)]) * 0.5,
    );
    let p1 = Matrix3x4::new(
        fc_new, 0.0, cc.x, 0.0, 0.0, fc_new, cc.y, 0.0, 0.0, 0.0, 1.0, 0.0,
    );
    let mut p2 = p1;
    p2[(0, 3)] = t_new.x * fc_new;
    let q = q_from_projections(&p1, &p2).ok_or(CameraError::NonFinite { what: "Q" })?;
    let (width, height) = effective_size(new_size, left);
    let r = Rectification {
        alpha: balance,
        width,
        height,
        r1: halves.r1,
        r2: halves.r2,
        p1,
        p2,
        q,
    };
    check_finite(&r)?;
    Ok(r)
}

/// `cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(K, D, (w, h), R, balance=balance,
/// new_size=new_size, fov_scale=fov_scale)`: a pinhole camera matrix for the undistorted,
/// rotated fisheye image.
///
/// The midpoints of the four image edges (`(w/2, 0)`, `(w, h/2)`, `(w/2, h)`, `(0, h/2)`, with
/// OpenCV's integer halving) are undistorted and rotated by `R`; the focal length is
/// `balance · f_min + (1 − balance) · f_max` over the four fits of the edges to the image, divided
/// by `fov_scale` when positive, and the principal point centres the points' mean. For a new size
/// the matrix is scaled by `new/old` per axis. The camera should be fisheye; other models are
/// undistorted with their own OpenCV iteration.
#[must_use]
pub fn estimate_new_camera_matrix_for_undistort_rectify(
    cam: &CameraModel,
    r: &Matrix3<f64>,
    balance: f64,
    new_size: Option<(u32, u32)>,
    fov_scale: f64,
) -> Matrix3<f64> {
    let (w, h) = (cam.width, cam.height);
    let balance = balance.clamp(0.0, 1.0);
    let (wf, hf) = (f64::from(w), f64::from(h));
    let (w2, h2) = (f64::from(w / 2), f64::from(h / 2));
    let mut pts = [
        Point2::new(w2, 0.0),
        Point2::new(wf, h2),
        Point2::new(w2, hf),
        Point2::new(0.0, h2),
    ]
    .map(|p| cam.undistort_point_opencv_raw(&p, Some(r), None));
    let mut cn = Point2::from(pts.iter().map(|p| p.coords).sum::<nalgebra::Vector2<f64>>() / 4.0);
    let aspect = cam.fx_px / cam.fy_px;
    cn.y *= aspect;
    for p in &mut pts {
        p.y *= aspect;
    }
    let (mut minx, mut miny, mut maxx, mut maxy) = (f64::MAX, f64::MAX, -f64::MAX, -f64::MAX);
    for p in &pts {
        miny = miny.min(p.y);
        maxy = maxy.max(p.y);
        minx = minx.min(p.x);
        maxx = maxx.max(p.x);
    }
    let f1 = wf * 0.5 / (cn.x - minx);
    let f2 = wf * 0.5 / (maxx - cn.x);
    let f3 = hf * 0.5 * aspect / (cn.y - miny);
    let f4 = hf * 0.5 * aspect / (maxy - cn.y);
    let fmin = f1.min(f2.min(f3.min(f4)));
    let fmax = f1.max(f2.max(f3.max(f4)));
    let mut f = balance * fmin + (1.0 - balance) * fmax;
    f *= if fov_scale > 0.0 {
        1.0 / fov_scale
    } else {
        1.0
    };
    let mut new_f = [f, f];
    let mut new_c = [-cn.x * f + wf * 0.5, -cn.y * f + hf * aspect * 0.5];
    new_f[1] /= aspect;
    new_c[1] /= aspect;
    if let Some((nw, nh)) = new_size.filter(|&(a, b)| a > 0 && b > 0) {
        let rx = f64::from(nw) / wf;
        let ry = f64::from(nh) / hf;
        new_f[0] *= rx;
        new_f[1] *= ry;
        new_c[0] *= rx;
        new_c[1] *= ry;
    }
    Matrix3::new(
        new_f[0], 0.0, new_c[0], 0.0, new_f[1], new_c[1], 0.0, 0.0, 1.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;
    use approx::assert_relative_eq;
    use nalgebra::{Point3, Vector3};

    fn fisheye(fx: f64, cx: f64) -> CameraModel {
        CameraModel {
            distortion: Distortion::Fisheye {
                k: [0.045, -0.012, 0.0031, -0.0006],
            },
            ..CameraModel::pinhole(1280, 720, fx, fx - 0.7, cx, 358.9)
        }
    }

    #[test]
    fn fisheye_rectification_is_row_aligned() {
        let (left, right) = (fisheye(420.5, 642.3), fisheye(418.1, 636.7));
        let rfl = Transform::<Right, Left>::from_rodrigues(
            Vector3::new(0.015, -0.03, 0.01),
            Vector3::new(-0.12, 0.0015, 0.0008),
        );
        let r = fisheye_stereo_rectify(&left, &right, &rfl, 0.0, 1.0, None).unwrap();
        let p_left = Point3::new(-0.8, 0.3, 2.0);
        let p_right = rfl.transform_point(&p_left);
        let t = r.r2 * rfl.translation_m();
        assert_relative_eq!(
            r.r2 * p_right.coords,
            r.r1 * p_left.coords + t,
            epsilon = 1e-12
        );
        assert!(t.y.abs() < 1e-15 && t.z.abs() < 1e-15);
        let a = r.p1 * (r.r1 * p_left.coords).push(1.0);
        let b = r.p2 * (r.r1 * p_left.coords).push(1.0);
        assert!((a.y / a.z - b.y / b.z).abs() < 1e-9);
        // The disparity gives the depth back: d = fx·B / z.
        let d = a.x / a.z - b.x / b.z;
        let z = (r.r1 * p_left.coords).z;
        assert_relative_eq!(d, r.fx_px() * r.baseline_m() / z, epsilon = 1e-9);
        assert_relative_eq!(r.baseline_m(), rfl.translation_m().norm(), epsilon = 1e-12);
    }

    #[test]
    fn refuses_pinhole_and_vertical_rigs() {
        let left = fisheye(420.5, 642.3);
        let rfl = Transform::<Right, Left>::from_rodrigues(Vector3::zeros(), Vector3::y() * 0.12);
        assert!(matches!(
            fisheye_stereo_rectify(&left, &left, &rfl, 0.0, 1.0, None),
            Err(CameraError::WrongModel { .. })
        ));
        let pin = CameraModel::pinhole(1280, 720, 400.0, 400.0, 640.0, 360.0);
        let rfl = Transform::<Right, Left>::from_rodrigues(Vector3::zeros(), Vector3::x() * -0.12);
        assert!(matches!(
            fisheye_stereo_rectify(&pin, &pin, &rfl, 0.0, 1.0, None),
            Err(CameraError::WrongModel { .. })
        ));
    }
}
