//! Camera images ray-cast through the rig's lens models: each sub-pixel sample is unprojected
//! with [`CameraModel::unproject`] (distortion included), cast into the scene, shaded, averaged
//! (supersampling), then exposed, given sensor noise and quantised to 8 bits.
//!
//! Sampling ([`Supersample`]): an `n × n` grid per pixel, or quincunx — the pixel centre
//! (weight 1/2) and its four corners (1/8 each), each corner shared by the four pixels around
//! it, so about 2 rays per pixel instead of 4; the left camera's centre rays are then also the
//! rays of its truth ([`render_image_and_truth`]).

use nalgebra::{IsometryMatrix3, Point2, Point3};
use rayon::prelude::*;

use super::hash::{hash_keys, normal_f64};
use super::scene::Scene;
use super::scene_config::Supersample;
use super::shading::shade;
use super::truth::{LeftTruth, NO_CENTRE_TRUTH, centre_sample, left_truth_from_pixels};
use crate::camera::CameraModel;
use crate::image::ImageBuf;

/// How one camera image is rendered.
#[derive(Clone, Copy, Debug)]
pub struct Exposure {
    /// Gain applied to the linear colour before quantisation.
    pub gain: f32,
    /// Sensor noise σ in 8-bit levels (0: none).
    pub noise_sigma_dn: f32,
    /// Seed of the noise (differs per camera and capture).
    pub noise_seed: u64,
    /// Where the rays of a pixel go.
    pub supersample: Supersample,
    /// Extra footprint on each side, pixels (blur; grid sampling only).
    pub blur_px: f32,
}

/// Renders the image of `camera` posed at `scene_from_cam` (wind time 0).
#[must_use]
pub fn render_image(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    exposure: &Exposure,
) -> ImageBuf<[u8; 3]> {
    match exposure.supersample {
        Supersample::Quincunx => render_quincunx(scene, camera, scene_from_cam, exposure, false).0,
        Supersample::Grid(n) => render_grid(scene, camera, scene_from_cam, exposure, n),
    }
}

/// [`render_image`], and with quincunx sampling the truth of the pixel centres as well (the
/// same rays); `None` with grid sampling.
#[must_use]
pub fn render_image_and_truth(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    exposure: &Exposure,
) -> (ImageBuf<[u8; 3]>, Option<LeftTruth>) {
    match exposure.supersample {
        Supersample::Quincunx => render_quincunx(scene, camera, scene_from_cam, exposure, true),
        Supersample::Grid(n) => (
            render_grid(scene, camera, scene_from_cam, exposure, n),
            None,
        ),
    }
}

/// The linear colour seen through image point `uv`, or `None` where it does not unproject.
fn sample(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    uv: Point2<f64>,
) -> Option<[f32; 3]> {
    let ray_cam = camera.unproject(&uv).ok()?;
    let origin: Point3<f64> = scene_from_cam.translation.vector.into();
    let dir = scene_from_cam.rotation * ray_cam.normalize();
    let hit = scene.cast(&origin, &dir, 0.0, f64::INFINITY);
    Some(shade(scene, &hit, &dir.cast::<f32>()))
}

/// Exposure, sensor noise and 8-bit quantisation of a pixel's mean linear colour.
fn expose(mean: [f32; 3], exposure: &Exposure, x: usize, y: usize) -> [u8; 3] {
    let mut out = [0u8; 3];
    for k in 0..3 {
        let mut v = 255.0 * mean[k] * exposure.gain;
        if exposure.noise_sigma_dn > 0.0 {
            let hk = hash_keys(exposure.noise_seed, &[x as u64, y as u64, k as u64]);
            v += exposure.noise_sigma_dn * normal_f64(hk) as f32;
        }
        out[k] = v.round().clamp(0.0, 255.0) as u8;
    }
    out
}

/// `n × n` samples per pixel over a footprint widened by the blur.
fn render_grid(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    exposure: &Exposure,
    n: u32,
) -> ImageBuf<[u8; 3]> {
    let n = n.max(1);
    let span = 1.0 + 2.0 * f64::from(exposure.blur_px.max(0.0));
    ImageBuf::from_rows_par(camera.width, camera.height, [0u8; 3], |y, row| {
        for (x, px) in row.iter_mut().enumerate() {
            let mut acc = [0.0f32; 3];
            let mut count = 0u32;
            for j in 0..n {
                for i in 0..n {
                    let du = ((f64::from(i) + 0.5) / f64::from(n) - 0.5) * span;
                    let dv = ((f64::from(j) + 0.5) / f64::from(n) - 0.5) * span;
                    let uv = Point2::new(x as f64 + du, y as f64 + dv);
                    let Some(c) = sample(scene, camera, scene_from_cam, uv) else {
                        continue;
                    };
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                    count += 1;
                }
            }
            let inv = if count > 0 { 1.0 / count as f32 } else { 0.0 };
            *px = expose(acc.map(|a| a * inv), exposure, x, y);
        }
    })
}

/// Quincunx: the corners first (`(w + 1) × (h + 1)`, at `(i − ½, j − ½)`), then each pixel's
/// centre, weighted 1/2 against 1/8 per corner (renormalised where a ray does not unproject).
fn render_quincunx(
    scene: &Scene,
    camera: &CameraModel,
    scene_from_cam: &IsometryMatrix3<f64>,
    exposure: &Exposure,
    with_truth: bool,
) -> (ImageBuf<[u8; 3]>, Option<LeftTruth>) {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let corners: Vec<Vec<Option<[f32; 3]>>> = (0..=h)
        .into_par_iter()
        .map(|j| {
            (0..=w)
                .map(|i| {
                    let uv = Point2::new(i as f64 - 0.5, j as f64 - 0.5);
                    sample(scene, camera, scene_from_cam, uv)
                })
                .collect()
        })
        .collect();
    let init = ([0u8; 3], NO_CENTRE_TRUTH);
    let both = ImageBuf::from_rows_par(camera.width, camera.height, init, |y, row| {
        let (above, below) = (corners.get(y), corners.get(y + 1));
        for (x, px) in row.iter_mut().enumerate() {
            let c = centre_sample(scene, camera, scene_from_cam, x, y);
            let mut acc = [0.0f32; 3];
            let mut weight = 0.0f32;
            if let Some((hit, dir)) = &c.hit {
                let col = shade(scene, hit, &dir.cast::<f32>());
                for k in 0..3 {
                    acc[k] += 0.5 * col[k];
                }
                weight += 0.5;
            }
            let four = [above, below]
                .into_iter()
                .flatten()
                .flat_map(|row| [row.get(x), row.get(x + 1)]);
            for col in four.flatten().flatten() {
                for k in 0..3 {
                    acc[k] += 0.125 * col[k];
                }
                weight += 0.125;
            }
            let inv = if weight > 0.0 { 1.0 / weight } else { 0.0 };
            *px = (
                expose(acc.map(|a| a * inv), exposure, x, y),
                (c.z_m, c.instance, c.ray_cam),
            );
        }
    });
    let truth = with_truth.then(|| left_truth_from_pixels(scene, &both.map(|p| p.1)));
    (both.map(|p| p.0), truth)
}
