//! Camera images ray-cast through the rig's lens models: each sub-pixel sample is unprojected
//! with [`CameraModel::unproject`] (distortion included), cast into the scene, shaded, averaged
//! (supersampling), then exposed, given sensor noise and quantised to 8 bits.

use nalgebra::{IsometryMatrix3, Point2};
use rayon::prelude::*;

use super::hash::{hash_keys, normal_f64};
use super::scene::Scene;
use super::shading::shade;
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
    /// `n × n` samples per pixel.
    pub supersample: u32,
    /// Extra footprint on each side, pixels (blur).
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
    let (w, h) = (camera.width as usize, camera.height as usize);
    let n = exposure.supersample.max(1);
    let span = 1.0 + 2.0 * f64::from(exposure.blur_px.max(0.0));
    let origin = scene_from_cam.translation.vector.into();
    let rot = scene_from_cam.rotation;
    let mut data = vec![[0u8; 3]; w * h];
    data.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let mut acc = [0.0f32; 3];
                let mut count = 0u32;
                for j in 0..n {
                    for i in 0..n {
                        let du = ((f64::from(i) + 0.5) / f64::from(n) - 0.5) * span;
                        let dv = ((f64::from(j) + 0.5) / f64::from(n) - 0.5) * span;
                        let uv = Point2::new(x as f64 + du, y as f64 + dv);
                        let Ok(ray_cam) = camera.unproject(&uv) else {
                            continue;
                        };
                        let dir = rot * ray_cam.normalize();
                        let hit = scene.cast(&origin, &dir, 0.0, f64::INFINITY);
                        let c = shade(scene, &hit, &dir.cast::<f32>());
                        for k in 0..3 {
                            acc[k] += c[k];
                        }
                        count += 1;
                    }
                }
                let inv = if count > 0 { 1.0 / count as f32 } else { 0.0 };
                let mut out = [0u8; 3];
                for k in 0..3 {
                    let mut v = 255.0 * acc[k] * inv * exposure.gain;
                    if exposure.noise_sigma_dn > 0.0 {
                        let hk = hash_keys(exposure.noise_seed, &[x as u64, y as u64, k as u64]);
                        v += exposure.noise_sigma_dn * normal_f64(hk) as f32;
                    }
                    out[k] = v.round().clamp(0.0, 255.0) as u8;
                }
                *px = out;
            }
        });
    ImageBuf::from_vec(w as u32, h as u32, data)
        .unwrap_or_else(|| ImageBuf::filled(w as u32, h as u32, [0; 3]))
}
