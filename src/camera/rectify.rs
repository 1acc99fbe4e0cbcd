//! Stereo rectification exactly as OpenCV's `stereoRectify` (Bouguet's method) computes it.
//!
//! The steps, as in OpenCV's `cvStereoRectify` (calib3d/src/calibration.cpp):
//! 1. Split the rotation between the cameras in half: `r_r = Rodrigues(−½ · rodrigues(R))`,
//!    so that both cameras turn by the same amount.
//! 2. Rotate the half-turned baseline `t = r_r · T` onto the x axis (or the y axis for a
//!    vertical rig, `|t_y| ≥ |t_x|`): `w = Rodrigues(t × u · acos(|t_i|/|t|)/|t × u|)`,
//!    `R1 = w · r_rᵀ`, `R2 = w · r_r`.
//! 3. Common focal length: the mean of the two cameras' `fy` (`fx` for vertical rigs), scaled
//!    by the new image size.
//! 4. Principal points: each camera's undistorted image corners are rotated into the rectified
//!    frame, and the principal point centres their mean; with `CALIB_ZERO_DISPARITY` (always
//!    used here, as the rig file's rectification assumes it) both cameras get the average.
//! 5. `alpha`: a 9 × 9 grid of border points of each image is undistorted into the rectified
//!    image, giving the inscribed (all pixels valid) and circumscribed (no pixel lost)
//!    rectangles; alpha = 0 scales the focal length so that the inscribed rectangle fills the
//!    image, alpha = 1 so that the circumscribed one fits, alpha < 0 (OpenCV's default −1)
//!    keeps the unscaled focal length.
//!
//! OpenCV undistorts those points with its default 5 fixed-point iterations and rounds the
//! corner points to `f32`; both are reproduced so that the results agree to ~1e-12, not just
//! to the millipixels those shortcuts cost.

use nalgebra::{Matrix3, Matrix3x4, Point2, Vector3};

use super::error::CameraError;
use super::model::{CameraModel, ModelKind};
use super::rig::{Rectification, q_from_projections};
use crate::geom::{Left, Right, Transform};

/// An integer pixel rectangle (OpenCV's `cv::Rect`): columns `x .. x + width`, rows
/// `y .. y + height`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelRect {
    /// Left column.
    pub x: i32,
    /// Top row.
    pub y: i32,
    /// Width in pixels.
    pub width: i32,
    /// Height in pixels.
    pub height: i32,
}

impl PixelRect {
    /// Whether the rectangle has no pixels.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.width <= 0 || self.height <= 0
    }

    /// The intersection, as `cv::Rect`'s `&` operator (an empty rectangle is all zeros).
    #[must_use]
    pub fn intersect(&self, other: &Self) -> Self {
        if self.is_empty() || other.is_empty() {
            return Self::default();
        }
        let x0 = i64::from(self.x).max(i64::from(other.x));
        let y0 = i64::from(self.y).max(i64::from(other.y));
        let x1 = (i64::from(self.x) + i64::from(self.width))
            .min(i64::from(other.x) + i64::from(other.width));
        let y1 = (i64::from(self.y) + i64::from(self.height))
            .min(i64::from(other.y) + i64::from(other.height));
        if x1 <= x0 || y1 <= y0 {
            return Self::default();
        }
        // Every value lies between the inputs' coordinates, so it fits an i32.
        let c = |v: i64| i32::try_from(v).unwrap_or(if v < 0 { i32::MIN } else { i32::MAX });
        Self {
            x: c(x0),
            y: c(y0),
            width: c(x1 - x0),
            height: c(y1 - y0),
        }
    }
}

/// The output of [`stereo_rectify`]: the rectification and OpenCV's valid-pixel rectangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StereoRectification {
    /// `R1 R2 P1 P2 Q`, alpha and the rectified image size.
    pub rectification: Rectification,
    /// OpenCV's `validPixROI1`: where every rectified left pixel has a source pixel.
    pub roi_left: PixelRect,
    /// OpenCV's `validPixROI2`, for the right image.
    pub roi_right: PixelRect,
}

/// A rectangle with real coordinates (OpenCV's `cv::Rect_<double>`).
#[derive(Clone, Copy, Debug)]
struct RealRect {
    x: f64,
    y: f64,
    width: f64,
    height: f64,
}

/// `cv2.stereoRectify(M1, D1, M2, D2, (w, h), R, T, flags=cv2.CALIB_ZERO_DISPARITY,
/// alpha=alpha, newImageSize=new_size)` for Brown–Conrady and rational cameras (see the module
/// docs for the algorithm).
///
/// `alpha` ≥ 0 scales between only valid pixels (0) and all source pixels (1; larger values
/// act as 1, as in OpenCV); a negative alpha (OpenCV's default −1) keeps the mean focal length.
/// `new_size` is the rectified image size `(width, height)`; `None`, or a size with a zero
/// side (OpenCV's `(0, 0)`), keeps the input size.
///
/// # Errors
/// [`CameraError::WrongModel`] for fisheye cameras (use [`super::fisheye_stereo_rectify`]),
/// [`CameraError::SizeMismatch`] when the cameras' image sizes differ,
/// [`CameraError::ZeroBaseline`], and [`CameraError::NonFinite`] for a NaN alpha or a result
/// that is not finite.
pub fn stereo_rectify(
    left: &CameraModel,
    right: &CameraModel,
    right_from_left: &Transform<Right, Left>,
    alpha: f64,
    new_size: Option<(u32, u32)>,
) -> Result<StereoRectification, CameraError> {
    for cam in [left, right] {
        if cam.kind() == ModelKind::Fisheye {
            return Err(CameraError::wrong_model(
                "stereo_rectify",
                cam.kind(),
                "Brown-Conrady or rational; use fisheye_stereo_rectify",
            ));
        }
    }
    check_sizes(left, right)?;
    if alpha.is_nan() {
        return Err(CameraError::NonFinite { what: "alpha" });
    }
    let (nx, ny) = (f64::from(left.width), f64::from(left.height));
    let t_lr = right_from_left.translation_m();
    let halves = split_rotation(right_from_left, false)?;
    let (r1, r2, idx) = (halves.r1, halves.r2, halves.idx);
    let t = r2 * t_lr;

    let (new_w, new_h) = effective_size(new_size, left);
    let ratio_x = f64::from(new_w) / nx / 2.0;
    let ratio_y = f64::from(new_h) / ny / 2.0;
    let ratio = if idx == 1 { ratio_x } else { ratio_y };
    // Horizontal rigs share fy, vertical ones fx.
    let other = idx ^ 1;
    let f_left = [left.fx_px, left.fy_px][other];
    let f_right = [right.fx_px, right.fy_px][other];
    let mut fc_new = (f_left + f_right) * ratio;

    let mut cc = [Point2::origin(); 2];
    for (k, (cam, rk)) in [(left, &r1), (right, &r2)].into_iter().enumerate() {
        cc[k] = corner_centre(cam, rk, fc_new, nx, ny);
    }
    // CALIB_ZERO_DISPARITY: one principal point for both.
    let mid = Point2::from((cc[0].coords + cc[1].coords) * 0.5);
    cc = [mid, mid];

    let mut p1 = Matrix3x4::zeros();
    p1[(0, 0)] = fc_new;
    p1[(1, 1)] = fc_new;
    p1[(0, 2)] = cc[0].x;
    p1[(1, 2)] = cc[0].y;
    p1[(2, 2)] = 1.0;
    let mut p2 = p1;
    p2[(0, 2)] = cc[1].x;
    p2[(1, 2)] = cc[1].y;
    p2[(idx, 3)] = t[idx] * fc_new;

    let alpha_eff = alpha.min(1.0);
    let (inner1, outer1) = rectangles(left, &r1, &p1);
    let (inner2, outer2) = rectangles(right, &r2, &p2);

    let (cx1_0, cy1_0, cx2_0, cy2_0) = (cc[0].x, cc[0].y, cc[1].x, cc[1].y);
    let (nw, nh) = (f64::from(new_w), f64::from(new_h));
    let cx1 = nw * cx1_0 / nx;
    let cy1 = nh * cy1_0 / ny;
    let cx2 = nw * cx2_0 / nx;
    let cy2 = nh * cy2_0 / ny;
    let mut s = 1.0;
    if alpha_eff >= 0.0 {
        let fit =
            |inner: &RealRect, cx: f64, cy: f64, cx0: f64, cy0: f64, pick: fn(f64, f64) -> f64| {
                pick(
                    pick(
                        pick(cx / (cx0 - inner.x), cy / (cy0 - inner.y)),
                        (nw - 1.0 - cx) / (inner.x + inner.width - cx0),
                    ),
                    (nh - 1.0 - cy) / (inner.y + inner.height - cy0),
                )
            };
        let s0 = fit(&inner2, cx2, cy2, cx2_0, cy2_0, f64::max).max(fit(
            &inner1,
            cx1,
            cy1,
            cx1_0,
            cy1_0,
            f64::max,
        ));
        let s1 = fit(&outer2, cx2, cy2, cx2_0, cy2_0, f64::min).min(fit(
            &outer1,
            cx1,
            cy1,
            cx1_0,
            cy1_0,
            f64::min,
        ));
        s = s0 * (1.0 - alpha_eff) + s1 * alpha_eff;
    }
    fc_new *= s;
    for (p, cx, cy) in [(&mut p1, cx1, cy1), (&mut p2, cx2, cy2)] {
        p[(0, 0)] = fc_new;
        p[(1, 1)] = fc_new;
        p[(0, 2)] = cx;
        p[(1, 2)] = cy;
    }
    p2[(idx, 3)] *= s;

    let image = PixelRect {
        x: 0,
        y: 0,
        width: to_i32(nw),
        height: to_i32(nh),
    };
    let roi = |inner: &RealRect, cx: f64, cy: f64, cx0: f64, cy0: f64| {
        PixelRect {
            x: to_i32(snap((inner.x - cx0) * s + cx).ceil()),
            y: to_i32(snap((inner.y - cy0) * s + cy).ceil()),
            width: to_i32(snap(inner.width * s).floor()),
            height: to_i32(snap(inner.height * s).floor()),
        }
        .intersect(&image)
    };
    let roi_left = roi(&inner1, cx1, cy1, cx1_0, cy1_0);
    let roi_right = roi(&inner2, cx2, cy2, cx2_0, cy2_0);

    let q = q_from_projections(&p1, &p2).ok_or(CameraError::NonFinite { what: "Q" })?;
    let rectification = Rectification {
        alpha,
        width: new_w,
        height: new_h,
        r1,
        r2,
        p1,
        p2,
        q,
    };
    check_finite(&rectification)?;
    Ok(StereoRectification {
        rectification,
        roi_left,
        roi_right,
    })
}

/// Bouguet's rotation split: `R1`, `R2`, and the baseline axis (0 = x, 1 = y).
pub(crate) struct Halves {
    pub(crate) r1: Matrix3<f64>,
    pub(crate) r2: Matrix3<f64>,
    pub(crate) idx: usize,
}

/// Steps 1–2 of the module docs. `x_only` forces the x axis (OpenCV's fisheye variant).
pub(crate) fn split_rotation(
    right_from_left: &Transform<Right, Left>,
    x_only: bool,
) -> Result<Halves, CameraError> {
    let t_lr = right_from_left.translation_m();
    let baseline_m = t_lr.norm();
    if baseline_m.is_nan() || baseline_m <= 0.0 {
        return Err(CameraError::ZeroBaseline { baseline_m });
    }
    let om = rodrigues_from_matrix(right_from_left.rotation().matrix()) * -0.5;
    let r_r = matrix_from_rodrigues(&om);
    let t = r_r * t_lr;
    let idx = if x_only || t.x.abs() > t.y.abs() {
        0
    } else {
        1
    };
    let c = t[idx];
    let nt = t.norm();
    let mut uu = Vector3::zeros();
    uu[idx] = if c > 0.0 { 1.0 } else { -1.0 };
    let mut ww = t.cross(&uu);
    let nw = ww.norm();
    if nw > 0.0 {
        ww *= (c.abs() / nt).acos() / nw;
    }
    let w_r = matrix_from_rodrigues(&ww);
    Ok(Halves {
        r1: w_r * r_r.transpose(),
        r2: w_r * r_r,
        idx,
    })
}

pub(crate) fn check_sizes(left: &CameraModel, right: &CameraModel) -> Result<(), CameraError> {
    if left.width != right.width || left.height != right.height {
        return Err(CameraError::SizeMismatch {
            left_width: left.width,
            left_height: left.height,
            right_width: right.width,
            right_height: right.height,
        });
    }
    if left.width == 0 || left.height == 0 {
        return Err(CameraError::BadImageSize {
            width: left.width,
            height: left.height,
            reason: "empty",
        });
    }
    Ok(())
}

/// OpenCV's rule: a new size with a zero area means the input size.
pub(crate) fn effective_size(new_size: Option<(u32, u32)>, cam: &CameraModel) -> (u32, u32) {
    match new_size {
        Some((w, h)) if w > 0 && h > 0 => (w, h),
        _ => (cam.width, cam.height),
    }
}

pub(crate) fn check_finite(r: &Rectification) -> Result<(), CameraError> {
    let all =
        r.r1.iter()
            .chain(r.r2.iter())
            .chain(r.p1.iter())
            .chain(r.p2.iter())
            .chain(r.q.iter());
    for v in all {
        if !v.is_finite() {
            return Err(CameraError::NonFinite {
                what: "rectification",
            });
        }
    }
    Ok(())
}

/// A value within 1e-9 (relative, at least 1e-9 absolute) of an integer, as that integer.
///
/// With alpha = 0 the ROI's edges land exactly on the image border in exact arithmetic, and
/// OpenCV's `cvCeil`/`cvFloor` then round a last-bit error up or down; snapping first gives
/// the exact answer instead of a coin flip (OpenCV gets the same on the reference rigs).
fn snap(v: f64) -> f64 {
    let r = v.round();
    if (v - r).abs() <= 1e-9 * v.abs().max(1.0) {
        r
    } else {
        v
    }
}

/// `cvCeil` / `cvFloor` results as `int` (saturating, NaN → 0).
#[allow(clippy::cast_possible_truncation)]
fn to_i32(v: f64) -> i32 {
    v as i32
}

#[allow(clippy::cast_possible_truncation)]
fn f32_round(v: f64) -> f64 {
    f64::from(v as f32)
}

/// Step 4 for one camera: the principal point that centres the rectified image corners, with
/// OpenCV's `f32` intermediate points.
fn corner_centre(
    cam: &CameraModel,
    r: &Matrix3<f64>,
    fc_new: f64,
    nx: f64,
    ny: f64,
) -> Point2<f64> {
    let mut sum = Vector3::zeros();
    for i in 0..4 {
        let corner = Point2::new(
            f64::from(i % 2) * (nx - 1.0),
            if i < 2 { 0.0 } else { ny - 1.0 },
        );
        let corner = Point2::new(f32_round(corner.x), f32_round(corner.y));
        let und = cam.undistort_point_opencv_raw(&corner, None, None);
        let x = Vector3::new(f32_round(und.x), f32_round(und.y), 1.0);
        // cvProjectPoints2 with rvec = R, t = 0, fx = fy = fc_new, c = 0, no distortion.
        let y = r * x;
        let iz = if y.z != 0.0 { 1.0 / y.z } else { 1.0 };
        sum += Vector3::new(
            f32_round(y.x * iz * fc_new),
            f32_round(y.y * iz * fc_new),
            0.0,
        );
    }
    let avg = sum / 4.0;
    Point2::new((nx - 1.0) / 2.0 - avg.x, (ny - 1.0) / 2.0 - avg.y)
}

/// OpenCV's `icvGetRectangles`: a 9 × 9 grid over the image, undistorted and rectified with
/// `R` and `P`; the inscribed rectangle from the border rows/columns and the bounding box.
fn rectangles(cam: &CameraModel, r: &Matrix3<f64>, p: &Matrix3x4<f64>) -> (RealRect, RealRect) {
    const N: u32 = 9;
    let p3: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let (w1, h1) = (f64::from(cam.width) - 1.0, f64::from(cam.height) - 1.0);
    let (mut ix0, mut ix1, mut iy0, mut iy1) = (
        -f64::from(f32::MAX),
        f64::from(f32::MAX),
        -f64::from(f32::MAX),
        f64::from(f32::MAX),
    );
    let (mut ox0, mut ox1, mut oy0, mut oy1) = (
        f64::from(f32::MAX),
        -f64::from(f32::MAX),
        f64::from(f32::MAX),
        -f64::from(f32::MAX),
    );
    let nm1 = f64::from(N - 1);
    for y in 0..N {
        for x in 0..N {
            let src = Point2::new(f64::from(x) * w1 / nm1, f64::from(y) * h1 / nm1);
            let q = cam.undistort_point_opencv_raw(&src, Some(r), Some(&p3));
            ox0 = ox0.min(q.x);
            ox1 = ox1.max(q.x);
            oy0 = oy0.min(q.y);
            oy1 = oy1.max(q.y);
            if x == 0 {
                ix0 = ix0.max(q.x);
            }
            if x == N - 1 {
                ix1 = ix1.min(q.x);
            }
            if y == 0 {
                iy0 = iy0.max(q.y);
            }
            if y == N - 1 {
                iy1 = iy1.min(q.y);
            }
        }
    }
    (
        RealRect {
            x: ix0,
            y: iy0,
            width: ix1 - ix0,
            height: iy1 - iy0,
        },
        RealRect {
            x: ox0,
            y: oy0,
            width: ox1 - ox0,
            height: oy1 - oy0,
        },
    )
}

/// OpenCV's `Rodrigues(3×3 → vector)`: SVD projection, angle by `acos`, and OpenCV's special
/// cases (angles whose sine is below 1e-5 give zero, or the 180° branch).
pub(crate) fn rodrigues_from_matrix(m: &Matrix3<f64>) -> Vector3<f64> {
    let svd = m.svd(true, true);
    let r = match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => u * v_t,
        _ => *m,
    };
    let mut v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let s = (v.norm_squared() * 0.25).sqrt();
    let c = ((r[(0, 0)] + r[(1, 1)] + r[(2, 2)] - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = c.acos();
    if s < 1e-5 {
        if c > 0.0 {
            return Vector3::zeros();
        }
        let t = (r[(0, 0)] + 1.0) * 0.5;
        v.x = t.max(0.0).sqrt();
        let t = (r[(1, 1)] + 1.0) * 0.5;
        v.y = t.max(0.0).sqrt() * if r[(0, 1)] < 0.0 { -1.0 } else { 1.0 };
        let t = (r[(2, 2)] + 1.0) * 0.5;
        v.z = t.max(0.0).sqrt() * if r[(0, 2)] < 0.0 { -1.0 } else { 1.0 };
        if v.x.abs() < v.y.abs() && v.x.abs() < v.z.abs() && (r[(1, 2)] > 0.0) != (v.y * v.z > 0.0)
        {
            v.z = -v.z;
        }
        let n = v.norm();
        return v * (theta / n);
    }
    v * (theta / (2.0 * s))
}

/// OpenCV's `Rodrigues(vector → 3×3)`: `cos θ I + (1 − cos θ) r rᵀ + sin θ [r]ₓ`.
pub(crate) fn matrix_from_rodrigues(v: &Vector3<f64>) -> Matrix3<f64> {
    let theta = v.norm();
    if theta < f64::EPSILON {
        return Matrix3::identity();
    }
    let (s, c) = theta.sin_cos();
    let r = v / theta;
    let rrt = r * r.transpose();
    let r_x = Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0);
    Matrix3::identity() * c + rrt * (1.0 - c) + r_x * s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::rotation::rotation_from_rodrigues;
    use approx::assert_relative_eq;
    use nalgebra::Point3;

    fn strong(fx: f64, cx: f64) -> CameraModel {
        CameraModel {
            distortion: super::super::model::Distortion::BrownConrady {
                k: [-0.35, 0.15, -0.03],
                p: [1e-3, -5e-4],
            },
            ..CameraModel::pinhole(1280, 720, fx, fx - 1.0, cx, 362.7)
        }
    }

    #[test]
    fn rodrigues_round_trip_matches_nalgebra() {
        for v in [[0.02, -0.035, 0.015], [1.2, 0.4, -2.0], [0.0, 0.0, 0.0]] {
            let v = Vector3::from(v);
            let m = matrix_from_rodrigues(&v);
            assert_relative_eq!(m, *rotation_from_rodrigues(&v).matrix(), epsilon = 1e-14);
            assert_relative_eq!(rodrigues_from_matrix(&m), v, epsilon = 1e-12);
        }
    }

    #[test]
    fn rectified_cameras_share_rows_and_the_baseline_is_kept() {
        let left = strong(905.0, 641.2);
        let right = strong(898.4, 633.8);
        let rfl = Transform::<Right, Left>::from_rodrigues(
            Vector3::new(0.02, -0.035, 0.015),
            Vector3::new(-0.12, 0.0021, -0.0013),
        );
        let out = stereo_rectify(&left, &right, &rfl, 0.0, None).unwrap();
        let r = out.rectification;
        // R1, R2 are rotations, and they make the two optical frames parallel.
        assert_relative_eq!(
            r.r1 * r.r1.transpose(),
            Matrix3::identity(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            r.r2 * r.r2.transpose(),
            Matrix3::identity(),
            epsilon = 1e-12
        );
        let rel = r.r2 * rfl.rotation().matrix() * r.r1.transpose();
        assert_relative_eq!(rel, Matrix3::identity(), epsilon = 1e-12);
        assert_relative_eq!(r.baseline_m(), rfl.translation_m().norm(), epsilon = 1e-12);
        // The baseline lies along x in the rectified frames.
        let t = r.r2 * rfl.translation_m();
        assert!(t.y.abs() < 1e-15 && t.z.abs() < 1e-15);
        // A point projects onto the same row in both rectified images (P2 takes points in the
        // rectified left frame, as OpenCV's does), and R2 maps the right camera's view of it
        // to the same rectified point shifted by the baseline.
        let p_left = Point3::new(0.3, -0.2, 4.0);
        let p_right = rfl.transform_point(&p_left);
        assert_relative_eq!(
            r.r2 * p_right.coords,
            r.r1 * p_left.coords + t,
            epsilon = 1e-12
        );
        let a = r.p1 * (r.r1 * p_left.coords).push(1.0);
        let b = r.p2 * (r.r1 * p_left.coords).push(1.0);
        assert!((a.y / a.z - b.y / b.z).abs() < 1e-9);
        // Q turns (u, v, d) back into the point in the rectified left frame.
        let (u, v, d) = (a.x / a.z, a.y / a.z, a.x / a.z - b.x / b.z);
        let h = r.q * nalgebra::Vector4::new(u, v, d, 1.0);
        let back = h.xyz() / h.w;
        assert_relative_eq!(back, r.r1 * p_left.coords, epsilon = 1e-9);
    }

    #[test]
    fn refuses_bad_rigs() {
        let left = strong(905.0, 641.2);
        let mut right = strong(898.4, 633.8);
        let rfl = Transform::<Right, Left>::identity();
        assert!(matches!(
            stereo_rectify(&left, &right, &rfl, 0.0, None),
            Err(CameraError::ZeroBaseline { .. })
        ));
        right.width = 640;
        let rfl = Transform::<Right, Left>::from_rodrigues(Vector3::zeros(), Vector3::x() * -0.1);
        assert!(matches!(
            stereo_rectify(&left, &right, &rfl, 0.0, None),
            Err(CameraError::SizeMismatch { .. })
        ));
        assert!(matches!(
            stereo_rectify(&left, &left, &rfl, f64::NAN, None),
            Err(CameraError::NonFinite { .. })
        ));
    }

    #[test]
    fn rect_intersection_is_opencvs() {
        let a = PixelRect {
            x: -5,
            y: 3,
            width: 20,
            height: 10,
        };
        let b = PixelRect {
            x: 0,
            y: 0,
            width: 12,
            height: 8,
        };
        assert_eq!(
            a.intersect(&b),
            PixelRect {
                x: 0,
                y: 3,
                width: 12,
                height: 5
            }
        );
        let c = PixelRect {
            x: 50,
            y: 0,
            width: 2,
            height: 2,
        };
        assert_eq!(a.intersect(&c), PixelRect::default());
    }
}
