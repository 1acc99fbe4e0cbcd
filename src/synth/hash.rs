//! Counter-based randomness: every random value is a pure function of the seed and of *where*
//! it is used (pixel, point, object), so parallel code gives the same bytes at any thread count.

/// SplitMix64's finaliser: a bijective 64-bit mix with good avalanche.
#[must_use]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A hash of a seed and a list of keys (order matters).
#[must_use]
pub fn hash_keys(seed: u64, keys: &[u64]) -> u64 {
    keys.iter().fold(mix64(seed), |h, &k| mix64(h ^ k))
}

/// A uniform value in `[0, 1)` from a hash (53 bits).
#[must_use]
pub fn unit_f64(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal value from a hash (Box–Muller on two derived uniforms).
#[must_use]
pub fn normal_f64(h: u64) -> f64 {
    let u1 = unit_f64(mix64(h ^ 0x5151_5151)).max(1e-300);
    let u2 = unit_f64(mix64(h ^ 0xA3A3_A3A3));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Stream tags, so that the same (seed, index) gives unrelated values for different uses.
pub mod stream {
    /// Left camera sensor noise.
    pub const NOISE_LEFT: u64 = 0x11;
    /// Right camera sensor noise.
    pub const NOISE_RIGHT: u64 = 0x12;
    /// LiDAR range noise.
    pub const LIDAR_RANGE: u64 = 0x21;
    /// LiDAR mixed-pixel (tailing) position along the beam.
    pub const LIDAR_TAIL: u64 = 0x22;
    /// Camera poses of the captures.
    pub const POSE: u64 = 0x31;
    /// Scene layout.
    pub const SCENE: u64 = 0x41;
    /// Texture lattices.
    pub const TEXTURE: u64 = 0x51;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_and_normal_have_the_right_moments() {
        let n = 200_000u64;
        let (mut s, mut s2, mut u) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let h = hash_keys(7, &[i]);
            let z = normal_f64(h);
            s += z;
            s2 += z * z;
            u += unit_f64(h);
        }
        let nf = n as f64;
        assert!((s / nf).abs() < 0.01);
        assert!((s2 / nf - 1.0).abs() < 0.01);
        assert!((u / nf - 0.5).abs() < 0.005);
        assert_ne!(hash_keys(1, &[2, 3]), hash_keys(1, &[3, 2]));
    }
}
