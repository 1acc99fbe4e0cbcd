//! Exact truth of a capture: left depth, instance ids and sky mask per raw left pixel (one ray
//! through each pixel centre), and disparity in the rig's rectified left frame (rays through the
//! rectified left camera) with its non-occluded version.

use nalgebra::{IsometryMatrix3, Point2, Point3, Vector3};

use super::raycast::RayHit;
use super::scene::{ObjectClass, Scene};
use crate::camera::{CameraModel, Rectification};
use crate::image::ImageBuf;

/// A surface is occluded in the right view when something lies more than this before it on the
/// line of sight from the right camera, metres.
pub const OCCLUSION_MARGIN_M: f64 = 1e-3;

/// Truth per raw left pixel.
#[derive(Clone, Debug)]
pub struct LeftTruth {
    /// z in the left camera frame, metres; NaN where there is no surface (sky).
    pub depth_m: ImageBuf<f32>,
    /// Instance id of the surface (0: sky).
    pub instance: ImageBuf<u16>,
    /// 255 where the pixel sees the sky, else 0.
    pub sky_mask: ImageBuf<u8>,
    /// Unit ray of each pixel centre in the left camera frame (zero where unprojection failed),
    /// row-major.
    pub rays_cam: Vec<Vector3<f64>>,
}

/// The truth of one raw pixel centre: `z` (NaN for sky), instance id and the unit camera ray
/// (zero where unprojection failed), with the hit and the scene-frame ray direction.
pub(super) struct CentreSample {
    /// z in the camera frame, metres (NaN: sky or no ray).
    pub z_m: f32,
    /// Instance id (0: sky or no ray).
    pub instance: u16,
    /// Unit ray, camera frame.
    pub ray_cam: Vector3<f64>,
    /// The hit and the scene-frame direction, when the pixel unprojects.
    pub hit: Option<(RayHit, Vector3<f64>)>,
}

/// Casts the ray through pixel centre `(x, y)` of `camera` (wind time 0).
pub(super) fn centre_sample(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    x: usize,
    y: usize,
) -> CentreSample {
    let Ok(r) = camera.unproject(&Point2::new(x as f64, y as f64)) else {
        return CentreSample {
            z_m: f32::NAN,
            instance: 0,
            ray_cam: Vector3::zeros(),
            hit: None,
        };
    };
    let r = r.normalize();
    let origin: Point3<f64> = scene_from_cam.translation.vector.into();
    let dir = scene_from_cam.rotation * r;
    let hit = scene.cast(&origin, &dir, 0.0, f64::INFINITY);
    let z_m = if hit.is_sky() {
        f32::NAN
    } else {
        (hit.toi * r.z) as f32
    };
    CentreSample {
        z_m,
        instance: hit.instance_id,
        ray_cam: r,
        hit: Some((hit, dir)),
    }
}

/// A pixel centre's truth: `(z, instance, ray)`.
pub(super) type CentreTruth = (f32, u16, Vector3<f64>);

/// No truth yet (the value a pixel starts from before its ray is cast).
pub(super) const NO_CENTRE_TRUTH: CentreTruth = (f32::NAN, 0, Vector3::new(0.0, 0.0, 0.0));

/// Assembles the truth from the pixel centres' `(z, instance, ray)`.
pub(super) fn left_truth_from_pixels(scene: &Scene, pixels: &ImageBuf<CentreTruth>) -> LeftTruth {
    LeftTruth {
        depth_m: pixels.map(|p| p.0),
        instance: pixels.map(|p| p.1),
        sky_mask: pixels.map(|p| {
            let is_sky = scene
                .objects
                .get(usize::from(p.1).wrapping_sub(1))
                .is_none_or(|o| o.class == ObjectClass::Sky);
            if is_sky { 255 } else { 0 }
        }),
        rays_cam: pixels.as_slice().iter().map(|p| p.2).collect(),
    }
}

/// Casts one ray through each raw left pixel centre (wind time 0).
#[must_use]
pub fn render_left_truth(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_left: &IsometryMatrix3<f64>,
) -> LeftTruth {
    let pixels = ImageBuf::from_rows_par(camera.width, camera.height, NO_CENTRE_TRUTH, |y, row| {
        for (x, px) in row.iter_mut().enumerate() {
            let c = centre_sample(scene, camera, scene_from_left, x, y);
            *px = (c.z_m, c.instance, c.ray_cam);
        }
    });
    left_truth_from_pixels(scene, &pixels)
}

/// Disparity truth in the rectified left frame.
#[derive(Clone, Debug)]
pub struct DisparityTruth {
    /// `fx·B/z` (px) of the first surface along each rectified left pixel's ray; NaN for sky.
    pub disparity_px: ImageBuf<f32>,
    /// The same where the surface is also visible from the right camera and lands inside the
    /// rectified right image; NaN elsewhere.
    pub disparity_noc_px: ImageBuf<f32>,
}

/// Casts the rectified left camera's rays: pixel `(u, v)` → `R1ᵀ·((u − cx)/fx, (v − cy)/fy, 1)`
/// in the left frame, so the ray parameter of the hit is `z` in the rectified left frame and
/// `d = fx·B/z` with `fx`, `B` of the rectification. `left_from_right_origin` is the right
/// camera's centre in the left frame.
#[must_use]
pub fn render_disparity(
    scene: &Scene,
    rect: &Rectification,
    scene_from_left: &IsometryMatrix3<f64>,
    right_centre_left: &Point3<f64>,
) -> DisparityTruth {
    let (w, h) = (rect.width as usize, rect.height as usize);
    let (fx, fy) = (rect.p1[(0, 0)], rect.p1[(1, 1)]);
    let (cx, cy) = (rect.p1[(0, 2)], rect.p1[(1, 2)]);
    let fb = fx * rect.baseline_m();
    let r1t = rect.r1.transpose();
    let origin: Point3<f64> = scene_from_left.translation.vector.into();
    let right_centre = scene_from_left * right_centre_left;
    let both = ImageBuf::from_rows_par(w as u32, h as u32, (f32::NAN, f32::NAN), |y, row| {
        for (x, px) in row.iter_mut().enumerate() {
            *px = {
                let ray_rect = Vector3::new((x as f64 - cx) / fx, (y as f64 - cy) / fy, 1.0);
                let dir = scene_from_left.rotation * (r1t * ray_rect);
                let hit = scene.cast(&origin, &dir, 0.0, f64::INFINITY);
                if hit.is_sky() || hit.toi <= 0.0 {
                    continue;
                }
                let d = fb / hit.toi;
                let p = origin + dir * hit.toi;
                let in_right = x as f64 - d >= -0.5;
                let visible = in_right && !scene.occluded(&right_centre, &p, OCCLUSION_MARGIN_M);
                (d as f32, if visible { d as f32 } else { f32::NAN })
            };
        }
    });
    DisparityTruth {
        disparity_px: both.map(|p| p.0),
        disparity_noc_px: both.map(|p| p.1),
    }
}
