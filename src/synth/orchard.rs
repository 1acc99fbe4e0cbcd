//! The orchard scene: leaves, fruit with calyxes, branches, wires and posts of a pergola canopy,
//! laid out from a seed.

use nalgebra::{Matrix3, Point3, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::SynthError;
use super::hash::{hash_keys, stream};
use super::scene::{Lighting, Material, ObjectClass, Scene, SceneBuilder, Sway};
use super::scene_config::SceneConfig;
use super::shape::Shape;

/// Where one fruit and its calyx are (scene frame, at rest).
#[derive(Clone, Copy, Debug)]
pub struct FruitTruth {
    /// The fruit's object index.
    pub fruit_object: u32,
    /// The calyx's object index.
    pub calyx_object: u32,
    /// The fruit's centre.
    pub centre_m: Point3<f64>,
    /// The calyx disc's centre.
    pub calyx_m: Point3<f64>,
    /// A radius that bounds the fruit around its centre.
    pub bound_radius_m: f64,
    /// The calyx radius.
    pub calyx_radius_m: f64,
}

/// An orchard scene and its fruit.
#[derive(Debug)]
pub struct Orchard {
    /// The scene.
    pub scene: Scene,
    /// Every fruit.
    pub fruits: Vec<FruitTruth>,
}

/// The most objects a scene may hold (16-bit instance ids).
const MAX_OBJECTS: f64 = 65_535.0;

fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    range[0] + (range[1] - range[0]) * rng.random::<f64>()
}

fn sway(rng: &mut ChaCha8Rng, amplitude_m: f64, freq_hz: [f64; 2], wind: bool) -> Sway {
    if !wind || amplitude_m <= 0.0 {
        return Sway::default();
    }
    let a = rng.random::<f64>() * std::f64::consts::TAU;
    let amp = amplitude_m * uniform(rng, [0.5, 1.0]);
    // Mostly horizontal, a little vertical.
    let dir = Vector3::new(a.cos(), a.sin(), 0.3 * (rng.random::<f64>() - 0.5));
    Sway {
        amplitude_m: (dir * amp).cast::<f32>(),
        omega_rad_s: (std::f64::consts::TAU * uniform(rng, freq_hz)) as f32,
        phase_rad: (rng.random::<f64>() * std::f64::consts::TAU) as f32,
    }
}

fn textured(albedo: [f64; 3], freq_per_m: f32, contrast: f32, rng: &mut ChaCha8Rng) -> Material {
    // Each object's colour varies by ±12 %.
    let k = 1.0 + 0.24 * (rng.random::<f64>() - 0.5);
    Material::Textured {
        albedo: albedo.map(|c| (c * k).clamp(0.0, 1.0) as f32),
        freq_per_m,
        contrast,
    }
}

fn p32(x: f64, y: f64, z: f64) -> Point3<f32> {
    Point3::new(x as f32, y as f32, z as f32)
}

/// A unit vector at `tilt` from `+z` (or `−z` when `down`) and azimuth `az`.
fn tilted(tilt: f64, az: f64, down: bool) -> Vector3<f64> {
    let v = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
    if down { -v } else { v }
}

/// Builds the orchard for `captures` captures along +x. `wind` false gives every object a zero
/// sway.
///
/// # Errors
/// [`SynthError::BadConfig`] for a configuration that asks for more than 65 535 objects, or
/// non-finite / negative sizes.
pub fn build_orchard(
    cfg: &SceneConfig,
    seed: u64,
    captures: u32,
    wind: bool,
) -> Result<Orchard, SynthError> {
    let x0 = -cfg.half_extent_m;
    let x1 = cfg.half_extent_m + cfg.capture_spacing_m * f64::from(captures.saturating_sub(1));
    let (y0, y1) = (-cfg.half_extent_m, cfg.half_extent_m);
    let area = (x1 - x0) * (y1 - y0);
    let expected = area * (cfg.leaves_per_m2 + 2.0 * cfg.fruit_per_m2 + cfg.branches_per_m2);
    if !(area.is_finite() && area > 0.0 && expected.is_finite() && expected < MAX_OBJECTS - 2000.0)
    {
        return Err(SynthError::BadConfig {
            reason: format!(
                "the canopy of {area:.1} m² would hold {expected:.0} objects; at most {} fit \
                 in 16-bit instance ids (lower the densities or half_extent_m)",
                MAX_OBJECTS - 2000.0
            ),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(hash_keys(seed, &[stream::SCENE]));
    let mut b = SceneBuilder::default();
    let ch = cfg.canopy_height_m;
    let deg = f64::to_radians;

    // Leaves.
    let n_leaves = (area * cfg.leaves_per_m2).round() as usize;
    for _ in 0..n_leaves {
        let c = p32(
            uniform(&mut rng, [x0, x1]),
            uniform(&mut rng, [y0, y1]),
            ch + uniform(&mut rng, [-cfg.leaf_layer_below_m, cfg.leaf_layer_above_m]),
        );
        let tilt = deg(cfg.leaf_max_tilt_deg) * rng.random::<f64>().sqrt();
        let n = tilted(tilt, rng.random::<f64>() * std::f64::consts::TAU, false);
        let r = uniform(&mut rng, cfg.leaf_radius_m);
        let mat = textured([0.30, 0.46, 0.14], 45.0, 0.55, &mut rng);
        let s = sway(&mut rng, cfg.leaf_sway_m, cfg.sway_freq_hz, wind);
        let o = b.add_object(ObjectClass::Leaf, mat, s, 0.45)?;
        b.add_shape(
            o,
            Shape::Disc {
                centre: c,
                normal: n.cast::<f32>(),
                radius_m: r as f32,
            },
        );
    }

    // Fruit, kept apart on a grid so that they do not interpenetrate.
    let n_fruit = (area * cfg.fruit_per_m2).round() as usize;
    let min_gap = cfg.fruit_width_m * 1.15;
    let mut placed: Vec<(f64, f64)> = Vec::new();
    let cell = min_gap.max(1e-3);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    let mut fruits = Vec::new();
    let mut tries = 0usize;
    while fruits.len() < n_fruit && tries < n_fruit * 20 {
        tries += 1;
        let (x, y) = (uniform(&mut rng, [x0, x1]), uniform(&mut rng, [y0, y1]));
        let (gx, gy) = ((x / cell).floor() as i64, (y / cell).floor() as i64);
        let crowded = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                grid.get(&(gx + dx, gy + dy)).is_some_and(|list| {
                    list.iter().any(|&i| {
                        placed
                            .get(i)
                            .is_some_and(|&(px, py)| (px - x).hypot(py - y) < min_gap)
                    })
                })
            })
        });
        if crowded {
            continue;
        }
        grid.entry((gx, gy)).or_default().push(placed.len());
        placed.push((x, y));
        let k = 1.0 + cfg.fruit_size_rel_sd * super::hash::normal_f64(rng.random::<u64>());
        let k = k.clamp(0.7, 1.3);
        let (len, wid) = (cfg.fruit_length_m * k, cfg.fruit_width_m * k);
        let tilt = deg(cfg.fruit_max_tilt_deg) * rng.random::<f64>();
        let u = tilted(tilt, rng.random::<f64>() * std::f64::consts::TAU, true);
        let attach = Point3::new(x, y, ch - uniform(&mut rng, [0.0, 0.02]));
        let centre = attach + u * (len / 2.0);
        // Axes: two horizontal-ish ones orthogonal to the long axis u.
        let e1 = u
            .cross(&Vector3::y())
            .try_normalize(1e-9)
            .unwrap_or(Vector3::x());
        let e2 = u.cross(&e1);
        let axes = Matrix3::from_rows(&[e1.transpose(), e2.transpose(), u.transpose()]);
        let s = sway(&mut rng, cfg.fruit_sway_m, cfg.sway_freq_hz, wind);
        let fruit_mat = textured([0.47, 0.34, 0.19], 120.0, 0.45, &mut rng);
        let fo = b.add_object(ObjectClass::Fruit, fruit_mat, s, 0.35)?;
        b.add_shape(
            fo,
            Shape::Ellipsoid {
                centre: centre.cast::<f32>(),
                axes: axes.cast::<f32>(),
                radii_m: Vector3::new(wid / 2.0, wid / 2.0 * 0.95, len / 2.0).cast::<f32>(),
            },
        );
        // The calyx just beyond the fruit's tip (0.5 mm), facing down the long axis.
        let calyx = centre + u * (len / 2.0 + 0.0005);
        let calyx_mat = textured([0.10, 0.075, 0.05], 600.0, 0.4, &mut rng);
        let co = b.add_object(ObjectClass::Calyx, calyx_mat, s, 0.15)?;
        b.add_shape(
            co,
            Shape::Disc {
                centre: calyx.cast::<f32>(),
                normal: u.cast::<f32>(),
                radius_m: cfg.calyx_radius_m as f32,
            },
        );
        fruits.push(FruitTruth {
            fruit_object: fo,
            calyx_object: co,
            centre_m: centre,
            calyx_m: calyx,
            bound_radius_m: len / 2.0 + 0.001,
            calyx_radius_m: cfg.calyx_radius_m,
        });
    }

    // Branches: near-horizontal canes just above the wires.
    let n_branches = (area * cfg.branches_per_m2).round() as usize;
    for _ in 0..n_branches {
        let a = p32(
            uniform(&mut rng, [x0, x1]),
            uniform(&mut rng, [y0, y1]),
            ch + uniform(&mut rng, [0.0, 0.05]),
        );
        let az = rng.random::<f64>() * std::f64::consts::TAU;
        let len = uniform(&mut rng, cfg.branch_length_m);
        let slope = uniform(&mut rng, [-0.08, 0.08]);
        let d = Vector3::new(az.cos(), az.sin(), slope).normalize() * len;
        let r = uniform(&mut rng, cfg.branch_diameter_m) / 2.0;
        let mat = textured([0.36, 0.28, 0.20], 60.0, 0.5, &mut rng);
        let o = b.add_object(ObjectClass::Branch, mat, Sway::default(), 0.25)?;
        b.add_capsule_pieces(o, a, a + d.cast::<f32>(), r as f32, 0.25);
    }

    // Wires along x every wire_spacing_m, and cross wires along y at the post lines.
    if cfg.wire_spacing_m > 0.0 {
        let mut y = y0 + cfg.wire_spacing_m / 2.0;
        while y < y1 {
            let r = uniform(&mut rng, cfg.wire_diameter_m) / 2.0;
            let mat = textured([0.58, 0.58, 0.60], 150.0, 0.25, &mut rng);
            let o = b.add_object(ObjectClass::Wire, mat, Sway::default(), 0.6)?;
            b.add_capsule_pieces(o, p32(x0, y, ch), p32(x1, y, ch), r as f32, 0.4);
            y += cfg.wire_spacing_m;
        }
    }
    if cfg.post_spacing_m > 0.0 {
        let s = cfg.post_spacing_m;
        let mut x = (x0 / s).floor() * s;
        while x <= x1 {
            let mat = textured([0.58, 0.58, 0.60], 150.0, 0.25, &mut rng);
            let o = b.add_object(ObjectClass::Wire, mat, Sway::default(), 0.6)?;
            b.add_capsule_pieces(o, p32(x, y0, ch), p32(x, y1, ch), 0.002, 0.4);
            let mut y = (y0 / s).floor() * s + s / 2.0;
            while y <= y1 {
                let mat = textured([0.62, 0.60, 0.56], 30.0, 0.35, &mut rng);
                let o = b.add_object(ObjectClass::Post, mat, Sway::default(), 0.4)?;
                b.add_capsule_pieces(
                    o,
                    p32(x, y, 0.0),
                    p32(x, y, ch + 0.05),
                    (cfg.post_diameter_m / 2.0) as f32,
                    0.5,
                );
                y += s;
            }
            x += s;
        }
    }

    let sun_az = rng.random::<f64>() * std::f64::consts::TAU;
    let el = deg(cfg.sun_elevation_deg);
    let lighting = Lighting {
        sun_dir: Vector3::new(el.cos() * sun_az.cos(), el.cos() * sun_az.sin(), el.sin())
            .cast::<f32>(),
        ambient: 0.55,
        direct: 0.5,
        outdoor: true,
        lamp: None,
    };
    let texture_seed = hash_keys(seed, &[stream::TEXTURE]);
    Ok(Orchard {
        scene: b.build(lighting, texture_seed),
        fruits,
    })
}
