//! Surface colour: procedural texture × (ambient + Lambert), and the sky.

use nalgebra::Vector3;

use super::raycast::RayHit;
use super::scene::{Material, ObjectClass, Scene};
use super::texture::{fbm3, value_noise3};

/// Linear colour in `[0, 1]` (before exposure) seen along `dir` (unit, scene frame).
#[must_use]
pub fn shade(scene: &Scene, hit: &RayHit, dir: &Vector3<f32>) -> [f32; 3] {
    if hit.is_sky() {
        return sky(scene, dir);
    }
    let Some(obj) = scene.objects.get(usize::from(hit.instance_id) - 1) else {
        return [0.0; 3];
    };
    let seed = scene.texture_seed ^ u64::from(hit.instance_id).wrapping_mul(0x9E37_79B9);
    let p = hit.rest_point;
    let albedo = match obj.material {
        Material::Textured {
            albedo,
            freq_per_m,
            contrast,
        } => {
            let t = fbm3(seed, p.coords.into(), freq_per_m, 4, 0.6);
            let k = 1.0 + contrast * 2.0 * (t - 0.5);
            albedo.map(|c| (c * k).clamp(0.0, 1.0))
        }
        Material::Checker(pat) => {
            let q = pat.board_from_scene * p;
            // The printed face is z = 0 of the board frame; the edges and back are backing.
            let front = q.z.abs() < 1e-4;
            let grain = 0.03 * (value_noise3(seed, (q.coords * 400.0).into()) - 0.5);
            match (front, pat.is_black(q.x, q.y)) {
                (true, Some(true)) => [0.06 + grain; 3],
                (true, Some(false)) => [0.92 + grain; 3],
                _ => [0.80 + grain, 0.78 + grain, 0.74 + grain],
            }
        }
    };
    let n = hit.normal.cast::<f32>();
    let l = &scene.lighting;
    let ndl = n.dot(&l.sun_dir);
    // Leaves pass light through: their shaded side still glows a little.
    let direct = match obj.class {
        ObjectClass::Leaf => {
            if ndl > 0.0 {
                ndl
            } else {
                -0.45 * ndl
            }
        }
        _ => ndl.max(0.0),
    };
    // Sky light from above, ground bounce from below.
    let ambient = l.ambient * (0.7 + 0.3 * n.z);
    let mut light = ambient + l.direct * direct;
    if let Some((pos, strength)) = l.lamp {
        let to_lamp = pos - p;
        let d2 = to_lamp.norm_squared().max(1e-4);
        let cos = (n.dot(&to_lamp) / d2.sqrt()).max(0.0);
        light += strength * cos / d2;
    }
    albedo.map(|c| c * light)
}

/// The sky seen along `dir`: a gradient from the horizon to the zenith with clouds; indoors a
/// dim background.
#[must_use]
pub fn sky(scene: &Scene, dir: &Vector3<f32>) -> [f32; 3] {
    if !scene.lighting.outdoor {
        return [0.1, 0.1, 0.11];
    }
    let up = dir.z.max(0.0);
    let t = up.sqrt();
    let horizon = [0.86, 0.89, 0.93];
    let zenith = [0.58, 0.72, 0.96];
    let mut c = [0.0f32; 3];
    for i in 0..3 {
        c[i] = horizon[i] + (zenith[i] - horizon[i]) * t;
    }
    if dir.z > 0.02 {
        // Clouds on a plane 500 m up.
        let s = 500.0 / dir.z;
        let q = [dir.x * s / 400.0, dir.y * s / 400.0, 0.0];
        let cloud = fbm3(scene.texture_seed ^ 0xC10D, q, 1.0, 5, 0.55);
        let m = ((cloud - 0.45) / 0.2).clamp(0.0, 1.0);
        for ci in &mut c {
            *ci += (0.97 - *ci) * m;
        }
    }
    c
}
