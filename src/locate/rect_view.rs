//! The raw left image seen through the rig's rectification: raw pixels to rectified pixels,
//! and a rectified pixel with its disparity to a point in the left camera frame.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Point2, Vector3, Vector4};

use super::{LocateError, PixelBox};
use crate::camera::{CameraModel, Rectification, Rig};

/// The left camera and its rectification, ready to map boxes and disparities.
#[derive(Clone, Debug)]
pub struct RectView {
    left: CameraModel,
    /// True when the images are already rectified: raw pixels are rectified pixels.
    identity: bool,
    r1: Matrix3<f64>,
    p1: Matrix3x4<f64>,
    q: Matrix4<f64>,
    width: u32,
    height: u32,
}

impl RectView {
    /// The view of `rig`'s left camera through `rect`.
    ///
    /// # Errors
    /// [`LocateError::BadRig`] for a rectification with a non-positive focal length or a
    /// singular `Q` (no baseline).
    pub fn new(rig: &Rig, rect: &Rectification) -> Result<Self, LocateError> {
        if !(rect.p1[(0, 0)] > 0.0 && rect.p1[(1, 1)] > 0.0) {
            return Err(LocateError::BadRig {
                reason: format!(
                    "the rectified focal length is {} x {} px",
                    rect.p1[(0, 0)],
                    rect.p1[(1, 1)]
                ),
            });
        }
        if !(rect.q[(3, 2)].is_finite() && rect.q[(3, 2)] != 0.0) {
            return Err(LocateError::BadRig {
                reason: format!("Q[3][2] = {} (no baseline)", rect.q[(3, 2)]),
            });
        }
        Ok(Self {
            left: rig.left,
            identity: rig.images_rectified,
            r1: rect.r1,
            p1: rect.p1,
            q: rect.q,
            width: rect.width,
            height: rect.height,
        })
    }

    /// The rectified size, pixels.
    #[must_use]
    pub fn rectified_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The rectified focal length `fx`, pixels.
    #[must_use]
    pub fn fx_px(&self) -> f64 {
        self.p1[(0, 0)]
    }

    /// The rectified pixel (pixel-centre convention) that raw left pixel `uv` maps to, or
    /// `None` when its ray does not reach the rectified image plane.
    #[must_use]
    pub fn raw_to_rect(&self, uv: [f64; 2]) -> Option<[f64; 2]> {
        if self.identity {
            return Some(uv);
        }
        let ray = self.left.unproject(&Point2::new(uv[0], uv[1])).ok()?;
        let p = self.r1 * ray;
        if p.z.is_nan() || p.z <= 0.0 {
            return None;
        }
        Some([
            self.p1[(0, 0)] * p.x / p.z + self.p1[(0, 1)] * p.y / p.z + self.p1[(0, 2)],
            self.p1[(1, 1)] * p.y / p.z + self.p1[(1, 2)],
        ])
    }

    /// The angle between the rays of raw left pixels `a` and `b`, radians (`None` where a pixel
    /// does not unproject).
    #[must_use]
    pub fn ray_angle_rad(&self, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
        let ra = self.left.unproject(&Point2::new(a[0], a[1])).ok()?;
        let rb = self.left.unproject(&Point2::new(b[0], b[1])).ok()?;
        Some(ra.angle(&rb))
    }

    /// The rectified box (pixel-edge coordinates) that holds raw box `b`: the hull of its
    /// corners and edge midpoints mapped across (rectification bends straight edges little at
    /// box scale). `None` when a point does not map.
    #[must_use]
    pub fn raw_box_to_rect(&self, b: &PixelBox) -> Option<PixelBox> {
        // Edge coordinates to pixel-centre ones and back: −0.5 / +0.5.
        let xs = [b.x_min, (b.x_min + b.x_max) / 2.0, b.x_max].map(|x| x - 0.5);
        let ys = [b.y_min, (b.y_min + b.y_max) / 2.0, b.y_max].map(|y| y - 0.5);
        let mut out = PixelBox {
            x_min: f64::INFINITY,
            y_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            y_max: f64::NEG_INFINITY,
        };
        for (i, &x) in xs.iter().enumerate() {
            for (j, &y) in ys.iter().enumerate() {
                if i == 1 && j == 1 {
                    continue;
                }
                let [u, v] = self.raw_to_rect([x, y])?;
                out.x_min = out.x_min.min(u + 0.5);
                out.y_min = out.y_min.min(v + 0.5);
                out.x_max = out.x_max.max(u + 0.5);
                out.y_max = out.y_max.max(v + 0.5);
            }
        }
        Some(out)
    }

    /// The point in the rectified left frame of rectified pixel `uv` at disparity `d_px`
    /// (OpenCV's `reprojectImageTo3D`: `Q · (u, v, d, 1)`), or `None` for a disparity that puts
    /// it at or behind the camera.
    #[must_use]
    pub fn rect_point(&self, uv: [f64; 2], d_px: f64) -> Option<Vector3<f64>> {
        let h = self.q * Vector4::new(uv[0], uv[1], d_px, 1.0);
        if !(h.w.is_finite() && h.w != 0.0) {
            return None;
        }
        let p = Vector3::new(h.x / h.w, h.y / h.w, h.z / h.w);
        (p.z > 0.0 && p.iter().all(|c| c.is_finite())).then_some(p)
    }

    /// A point of the rectified left frame in the left camera frame (`R1ᵀ · p`).
    #[must_use]
    pub fn left_from_rect(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r1.transpose() * p
    }
}
