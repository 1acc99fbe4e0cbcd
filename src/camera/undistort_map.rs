//! Undistort-rectify maps, as OpenCV's `initUndistortRectifyMap` (`m1type = CV_32FC1`).

use nalgebra::{Matrix3, Vector3};

use super::error::CameraError;
use super::model::{CameraModel, Distortion};
use super::rig::Rectification;
use crate::image::ImageBuf;

/// A map pair `(map_x, map_y)`: source pixel coordinates per output pixel.
pub type MapPair = (ImageBuf<f32>, ImageBuf<f32>);

/// The largest map this module allocates, in pixels (2^28: 1 GiB per f32 map).
pub const MAX_MAP_PIXELS: u64 = 1 << 28;

/// Whether a `width × height` image or map is non-empty and within [`MAX_MAP_PIXELS`]: the one
/// bound every reader of an image size (rig, rectification, `--image-size`) applies before
/// anything of that size is allocated.
#[must_use]
pub fn map_size_fits(width: u32, height: u32) -> bool {
    let pixels = u64::from(width) * u64::from(height);
    pixels > 0 && pixels <= MAX_MAP_PIXELS
}

/// `cv2.initUndistortRectifyMap(K, D, R, newK, (width, height), cv2.CV_32FC1)` for
/// Brown–Conrady and rational cameras, `cv2.fisheye.initUndistortRectifyMap(...)` for fisheye.
///
/// Pixel `(x, y)` of the output image looks up source pixel `(map_x(x, y), map_y(x, y))`: the
/// ray `(new_camera · r)⁻¹ · (x, y, 1)` projected with the camera's lens model. `new_camera` is
/// the left 3×3 block of the rectified projection matrix (`P1`, `P2`) or any new camera
/// matrix. As in OpenCV, the pinhole path projects every ray (a ray with `w ≤ 0` lands
/// mirrored, far outside the image); the fisheye path writes `±∞` for `w ≤ 0` (signs as
/// OpenCV's: `−∞` where the ray's x is positive). Values are rounded to `f32` at the end.
///
/// # Errors
/// [`CameraError::BadImageSize`] for an empty map or one over [`MAX_MAP_PIXELS`];
/// [`CameraError::Singular`] when `new_camera · r` cannot be inverted.
pub fn undistort_rectify_map(
    camera: &CameraModel,
    r: &Matrix3<f64>,
    new_camera: &Matrix3<f64>,
    width: u32,
    height: u32,
) -> Result<MapPair, CameraError> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels == 0 || pixels > MAX_MAP_PIXELS {
        return Err(CameraError::BadImageSize {
            width,
            height,
            reason: if pixels == 0 {
                "empty"
            } else {
                "larger than MAX_MAP_PIXELS"
            },
        });
    }
    let ir = (new_camera * r)
        .try_inverse()
        .ok_or(CameraError::Singular {
            what: "new_camera * R",
        })?;
    let (fx, fy, cx, cy) = (camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
    let map = |x: u32, y: u32| -> (f32, f32) {
        let h = ir * Vector3::new(f64::from(x), f64::from(y), 1.0);
        let (u, v) = match camera.distortion {
            Distortion::Fisheye { k } => fisheye_source(&k, &h, fx, fy, cx, cy),
            _ => pinhole_source(&camera.distortion, &h, fx, fy, cx, cy),
        };
        #[allow(clippy::cast_possible_truncation)]
        (u as f32, v as f32)
    };
    let mut mx = Vec::with_capacity(usize::try_from(pixels).unwrap_or(0));
    let mut my = Vec::with_capacity(mx.capacity());
    for y in 0..height {
        for x in 0..width {
            let (u, v) = map(x, y);
            mx.push(u);
            my.push(v);
        }
    }
    match (
        ImageBuf::from_vec(width, height, mx),
        ImageBuf::from_vec(width, height, my),
    ) {
        (Some(a), Some(b)) => Ok((a, b)),
        _ => Err(CameraError::BadImageSize {
            width,
            height,
            reason: "not addressable",
        }),
    }
}

/// The maps of both cameras of a rig for its rectification (`R1`/`P1` for the left, `R2`/`P2`
/// for the right), at the rectified size.
///
/// # Errors
/// As [`undistort_rectify_map`].
pub fn rectification_maps(
    left: &CameraModel,
    right: &CameraModel,
    rect: &Rectification,
) -> Result<[MapPair; 2], CameraError> {
    let p1: Matrix3<f64> = rect.p1.fixed_view::<3, 3>(0, 0).into_owned();
    let p2: Matrix3<f64> = rect.p2.fixed_view::<3, 3>(0, 0).into_owned();
    Ok([
        undistort_rectify_map(left, &rect.r1, &p1, rect.width, rect.height)?,
        undistort_rectify_map(right, &rect.r2, &p2, rect.width, rect.height)?,
    ])
}

/// OpenCV's per-pixel formula (`initUndistortRectifyMapComputer`, no tilt or thin prism).
fn pinhole_source(
    d: &Distortion,
    h: &Vector3<f64>,
    fx: f64,
    fy: f64,
    u0: f64,
    v0: f64,
) -> (f64, f64) {
    let (k1, k2, p1, p2, k3, k4, k5, k6) = match *d {
        Distortion::BrownConrady { k, p } => (k[0], k[1], p[0], p[1], k[2], 0.0, 0.0, 0.0),
        Distortion::Rational { k_num, k_den, p } => (
            k_num[0], k_num[1], p[0], p[1], k_num[2], k_den[0], k_den[1], k_den[2],
        ),
        Distortion::Fisheye { .. } => (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };
    let w = 1.0 / h.z;
    let (x, y) = (h.x * w, h.y * w);
    let (x2, y2) = (x * x, y * y);
    let r2 = x2 + y2;
    let xy2 = 2.0 * x * y;
    let kr = (1.0 + ((k3 * r2 + k2) * r2 + k1) * r2) / (1.0 + ((k6 * r2 + k5) * r2 + k4) * r2);
    let xd = x * kr + p1 * xy2 + p2 * (r2 + 2.0 * x2);
    let yd = y * kr + p1 * (r2 + 2.0 * y2) + p2 * xy2;
    (fx * xd + u0, fy * yd + v0)
}

/// `cv::fisheye::initUndistortRectifyMap`'s per-pixel formula.
fn fisheye_source(
    k: &[f64; 4],
    h: &Vector3<f64>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
) -> (f64, f64) {
    if h.z <= 0.0 {
        let u = if h.x > 0.0 {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
        let v = if h.y > 0.0 {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
        return (u, v);
    }
    let (x, y) = (h.x / h.z, h.y / h.z);
    let r = (x * x + y * y).sqrt();
    let theta = r.atan();
    let t2 = theta * theta;
    let t4 = t2 * t2;
    let t6 = t4 * t2;
    let t8 = t4 * t4;
    let theta_d = theta * (1.0 + k[0] * t2 + k[1] * t4 + k[2] * t6 + k[3] * t8);
    let scale = if r == 0.0 { 1.0 } else { theta_d / r };
    (fx * x * scale + cx, fy * y * scale + cy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point2, Point3};

    #[test]
    fn map_points_to_the_projection_of_the_rectified_ray() {
        let cam = CameraModel {
            distortion: Distortion::Rational {
                k_num: [-0.35, 0.15, -0.03],
                k_den: [0.04, -0.02, 0.006],
                p: [1e-3, -5e-4],
            },
            ..CameraModel::pinhole(64, 48, 60.0, 59.0, 31.7, 24.2)
        };
        let r = *crate::geom::rotation::rotation_from_rodrigues(&nalgebra::Vector3::new(
            0.01, -0.02, 0.03,
        ))
        .matrix();
        let newk = Matrix3::new(50.0, 0.0, 30.0, 0.0, 50.0, 22.0, 0.0, 0.0, 1.0);
        let (mx, my) = undistort_rectify_map(&cam, &r, &newk, 64, 48).unwrap();
        for &(x, y) in &[(0u32, 0u32), (10, 40), (63, 47), (32, 24)] {
            let ray = r.transpose()
                * newk.try_inverse().unwrap()
                * nalgebra::Vector3::new(f64::from(x), f64::from(y), 1.0);
            let uv = cam.project(&Point3::from(ray)).unwrap();
            let got = Point2::new(
                f64::from(mx.get(x, y).unwrap()),
                f64::from(my.get(x, y).unwrap()),
            );
            assert!((got - uv).norm() < 1e-4, "{got} {uv}");
        }
    }

    #[test]
    fn refuses_empty_and_huge_maps() {
        let cam = CameraModel::pinhole(64, 48, 60.0, 59.0, 31.7, 24.2);
        let i = Matrix3::identity();
        assert!(undistort_rectify_map(&cam, &i, &cam.k_matrix(), 0, 10).is_err());
        assert!(undistort_rectify_map(&cam, &i, &cam.k_matrix(), 1 << 20, 1 << 20).is_err());
        assert!(undistort_rectify_map(&cam, &i, &Matrix3::zeros(), 4, 4).is_err());
    }
}
