//! Procedural textures: lattice value noise and its fractal sum, evaluated in each object's
//! rest frame so that a texture moves with its object. Stereo matchers need texture at the
//! pixel scale (about 2 mm at 1 m with the ZED 2i), so the finest octave is a few millimetres.

use super::hash::mix64;

/// Per-axis odd multipliers of the lattice hash (from splitmix/xxhash constants): the
/// corner's key is their wrapping combination, then one strong finaliser per corner.
const LATTICE_K: [u64; 3] = [
    0x9E37_79B9_7F4A_7C15,
    0xC2B2_AE3D_27D4_EB4F,
    0x1656_67B1_9E37_79F9,
];

/// `floor` as an integer without a libm call (baseline x86-64 has no `roundss`); exact for
/// every finite `f32` in `i64` range (beyond 2²⁴ every `f32` is an integer).
#[inline]
fn floor_i64(v: f32) -> i64 {
    let i = v as i64;
    i - i64::from((i as f32) > v)
}

/// A cheap bijective finaliser (xor-shift, multiply, xor-shift) for lattice keys.
#[inline]
fn lattice_mix(k: u64) -> u64 {
    let k = (k ^ (k >> 32)).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    k ^ (k >> 32)
}

/// Value noise in `[0, 1]` at a 3D point (lattice spacing 1), smooth (C¹) between lattice points.
#[must_use]
pub fn value_noise3(seed: u64, p: [f32; 3]) -> f32 {
    let i = p.map(floor_i64);
    let f = [p[0] - i[0] as f32, p[1] - i[1] as f32, p[2] - i[2] as f32];
    let s = f.map(|t| t * t * (3.0 - 2.0 * t));
    // Lattice coordinates as wrapping integers: scenes stay far below 2^31 lattice cells.
    let key = |axis: usize, d: u64| {
        (i[axis] as u64)
            .wrapping_add(d)
            .wrapping_mul(LATTICE_K[axis])
    };
    let (kx0, kx1) = (key(0, 0) ^ seed, key(0, 1) ^ seed);
    let (ky0, ky1) = (key(1, 0), key(1, 1));
    let (kz0, kz1) = (key(2, 0), key(2, 1));
    let corner = |kx: u64, kyz: u64| -> f32 {
        (lattice_mix(kx.wrapping_add(kyz)) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let (k00, k10, k01, k11) = (
        ky0.wrapping_add(kz0),
        ky1.wrapping_add(kz0),
        ky0.wrapping_add(kz1),
        ky1.wrapping_add(kz1),
    );
    let x00 = lerp(corner(kx0, k00), corner(kx1, k00), s[0]);
    let x10 = lerp(corner(kx0, k10), corner(kx1, k10), s[0]);
    let x01 = lerp(corner(kx0, k01), corner(kx1, k01), s[0]);
    let x11 = lerp(corner(kx0, k11), corner(kx1, k11), s[0]);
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
