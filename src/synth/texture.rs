//! Procedural textures: lattice value noise and its fractal sum, evaluated in each object's
//! rest frame so that a texture moves with its object. Stereo matchers need texture at the
//! pixel scale (about 2 mm at 1 m with the ZED 2i), so the finest octave is a few millimetres.

use super::hash::mix64;

/// Value noise in `[0, 1]` at a 3D point (lattice spacing 1), smooth (C¹) between lattice points.
#[must_use]
pub fn value_noise3(seed: u64, p: [f32; 3]) -> f32 {
    let fl = [p[0].floor(), p[1].floor(), p[2].floor()];
    let f = [p[0] - fl[0], p[1] - fl[1], p[2] - fl[2]];
    let s = f.map(|t| t * t * (3.0 - 2.0 * t));
    // Lattice coordinates as wrapping integers: scenes stay far below 2^31 lattice cells.
    let i = fl.map(|v| v as i64 as u64);
    let corner = |dx: u64, dy: u64, dz: u64| -> f32 {
        let h = mix64(
            seed ^ mix64(
                i[0].wrapping_add(dx) ^ mix64(i[1].wrapping_add(dy) ^ mix64(i[2].wrapping_add(dz))),
            ),
        );
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), s[0]);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), s[0]);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), s[0]);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), s[0]);
    lerp(lerp(x00, x10, s[1]), lerp(x01, x11, s[1]), s[2])
}

/// Fractal sum of `octaves` value-noise layers: the first at `base_freq` (cycles per metre),
/// each next at twice the frequency and `gain` times the weight. Result in `[0, 1]`.
#[must_use]
pub fn fbm3(seed: u64, p: [f32; 3], base_freq: f32, octaves: u32, gain: f32) -> f32 {
    let (mut sum, mut norm, mut amp, mut freq) = (0.0, 0.0, 1.0, base_freq);
    for o in 0..octaves {
        let q = p.map(|c| c * freq);
        sum += amp * value_noise3(mix64(seed ^ u64::from(o)), q);
        norm += amp;
        amp *= gain;
        freq *= 2.0;
    }
    if norm > 0.0 { sum / norm } else { 0.5 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_continuous_and_varied() {
        let mut min = f32::MAX;
        let mut max = f32::MIN;
        for i in 0..10_000 {
            let p = [
                i as f32 * 0.0137,
                (i % 97) as f32 * 0.31,
                -(i as f32) * 0.007,
            ];
            let v = value_noise3(3, p);
            min = min.min(v);
            max = max.max(v);
            // Continuity: a tiny step changes the value a little.
            let w = value_noise3(3, [p[0] + 1e-4, p[1], p[2]]);
            assert!((v - w).abs() < 1e-2);
        }
        assert!(min >= 0.0 && max <= 1.0);
        assert!(max - min > 0.7, "noise spans [{min}, {max}]");
        let f = fbm3(9, [0.1, 0.2, 0.3], 50.0, 4, 0.5);
        assert!((0.0..=1.0).contains(&f));
    }
}
